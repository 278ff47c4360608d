"""User-facing errors: each one is printed as a single line by the CLI."""


class PifuzzError(Exception):
    """A problem with the user's input (file, config, domain, policy).

    The message is one line that names what is wrong and, where it helps,
    what to do. The CLI prints it without a traceback and exits with
    ``exit_code`` (2: bad input).
    """

    exit_code = 2


class Incomplete(PifuzzError):
    """Work that could not be finished although the input was good: a write that failed (a full disk), or a test
    whose oracle workers died more often than its retry budget allows. One line, exit code 1."""

    exit_code = 1


class WriteError(Incomplete):
    """A file or checkpoint could not be written (``OSError``: no space, read-only, not permitted); its cause is
    the ``OSError``. What was on disk before is untouched."""


class NotRelaxable(ValueError):
    """Raised by ``Domain.relax`` when a state has nothing to relax.

    For example a GoToObject state with no distractor left, or a traffic
    state with no other vehicle. The fuzzer drops such candidates.
    """
