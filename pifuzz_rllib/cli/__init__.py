"""The ``pifuzz`` command line: one module per command family, each adding its parsers.

Bad input (unknown domain, missing or corrupt file, bad config or flag, an existing or unwritable ``--out``) is
reported in one line on stderr with exit code 2, without a traceback, before any work starts; work that could not
be finished (a write that failed on a full disk, oracle workers lost beyond a test's retry budget) in one line
with exit code 1. Outputs are written atomically, so a failed run leaves what was on disk untouched.
"""

from __future__ import annotations

import argparse
import os
import sys

from pifuzz_rllib.cli import domains, evaluate, fuzz, pool, results, study, testing, train
from pifuzz_rllib.cli.common import DISK_ERRNOS, EXIT_BAD_INPUT, EXIT_INCOMPLETE, name_domains
from pifuzz_rllib.core.errors import PifuzzError

__all__ = ["EXIT_BAD_INPUT", "EXIT_INCOMPLETE", "main", "parser"]
FAMILIES = (fuzz, testing, train, study, results, evaluate, pool, domains)


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="pifuzz", description="Action-policy testing and testing-guided RL training")
    sub = p.add_subparsers(dest="command", required=True)
    for family in FAMILIES:
        family.add_parsers(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    try:
        args = parser().parse_args(argv)
        name_domains(getattr(args, "domain", None))
        args.run(args)
    except PifuzzError as e:
        print(f"pifuzz: error: {e}", file=sys.stderr)
        return e.exit_code
    except KeyboardInterrupt:
        print("pifuzz: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # stdout closed early (`pifuzz summary ... | head`): stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # so the exit flush cannot fail
        return 1
    except OSError as e:  # a write outside pifuzz's own writers (RLlib's checkpoint, TensorBoard) on a full disk
        from pifuzz_rllib.io.atomic import os_errno, reason

        if os_errno(e) not in DISK_ERRNOS:
            raise
        print(f"pifuzz: error: {e.filename or 'a write failed'}: {reason(e)}", file=sys.stderr)
        return EXIT_INCOMPLETE
    return 0
