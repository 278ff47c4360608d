"""``pifuzz study run`` (a study's planned runs, to the end, however often stopped) and ``pifuzz study status``."""

from __future__ import annotations

import argparse
from pathlib import Path

from pifuzz_rllib.core.errors import PifuzzError


def _run(args: argparse.Namespace) -> None:
    from pifuzz_rllib.study import StudyRunner

    runner = StudyRunner(
        Path(args.study),
        Path(args.work) if args.work else None,
        parallel=args.parallel,
        address=args.address,
        commit=args.commit,
        log=lambda line: print(f"pifuzz study: {line}", flush=True),
    )
    failed = runner.run()
    if failed:
        raise PifuzzError(
            f"{len(failed)} run(s) failed: {', '.join(failed)}; start pifuzz study run again to resume them"
        )


def _status(args: argparse.Namespace) -> None:
    from pifuzz_rllib.study import status

    states = status(Path(args.study), Path(args.work) if args.work else None)
    for s in states:
        print(s.line())
    done = sum(s.status == "done" for s in states)
    print(f"{done} of {len(states)} planned runs done")


def add_parsers(sub) -> None:
    """``study run`` and ``study status``."""
    study = sub.add_parser("study", help="run a study's planned training runs, or show where they stand")
    commands = study.add_subparsers(dest="study_command", required=True)
    run = commands.add_parser(
        "run",
        help="run every planned run not finished (resuming partial ones from their newest checkpoint); record each "
        "finished run in the study file and regenerate the results' tables and figures",
    )
    status = commands.add_parser("status", help="one line a planned run: done, partial (iteration i of L), not started")
    for p in (run, status):
        p.add_argument("study", help="a study file (results/<domain>/study.yaml) or the folder holding it")
        p.add_argument("--work", help="where the runs train (default: runs/study/<domain>)")
    run.add_argument("--parallel", type=int, default=1, help="runs at a time")
    run.add_argument("--address", help="Ray cluster the runs join (default: each run starts a local Ray)")
    run.add_argument(
        "--commit", action="store_true", help="git-commit the study folder, RESULTS.md and figures as each run finishes"
    )
    run.set_defaults(run=_run)
    status.set_defaults(run=_status)
