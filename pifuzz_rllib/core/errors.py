"""User-facing errors: each one is printed as a single line by the CLI."""


class PifuzzError(Exception):
    """A problem with the user's input (file, config, domain, policy).

    The message is one line that names what is wrong and, where it helps,
    what to do. The CLI prints it without a traceback and exits non-zero.
    """


class NotRelaxable(ValueError):
    """Raised by ``Domain.relax`` when a state has nothing to relax.

    For example a GoToObject state with no distractor left, or a traffic
    state with no other vehicle. The fuzzer drops such candidates.
    """
