"""``pifuzz study run`` (a study's planned runs, to the end, however often stopped), ``pifuzz study status`` and
``pifuzz study reproduce`` (recorded runs trained again and their logs compared with the committed ones)."""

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
    from pifuzz_rllib.results import read_study
    from pifuzz_rllib.study import remaining_seconds, status

    if args.parallel < 1:
        raise PifuzzError(f"--parallel must be at least 1, got {args.parallel}")
    states = status(Path(args.study), Path(args.work) if args.work else None)
    for s in states:
        print(s.line())
    done = sum(s.status == "done" for s in states)
    print(f"{done} of {len(states)} planned runs done")
    if done == len(states):
        return
    left = remaining_seconds(states, read_study(Path(args.study))[1])
    if left is None:
        print("time left: not known until a run of this study has finished")
        return
    per_mode = ", ".join(f"{mode} {_hours(t)}" for mode, t in sorted(left.items()))
    total = sum(left.values())
    print(
        f"time left: about {_hours(total / args.parallel)} at --parallel {args.parallel} ({_hours(total)} of runs: "
        f"{per_mode}), by the median wall time of the finished runs of each mode"
    )


def _hours(seconds: float) -> str:
    return f"{seconds / 3600:.1f} h" if seconds >= 3600 else f"{seconds / 60:.0f} min"


def _reproduce(args: argparse.Namespace) -> None:
    from pifuzz_rllib.study import Reproducer

    runner = Reproducer(
        Path(args.study),
        args.folders,
        Path(args.work) if args.work else None,
        parallel=args.parallel,
        commit=args.commit,
        log=lambda line: print(f"pifuzz study: {line}", flush=True),
    )
    failed = runner.run()
    differ = [f for f, d in runner.outcomes.items() if d is not None]
    problems = [f"{len(differ)} reproduction(s) differ from the recorded logs: {', '.join(differ)}"] if differ else []
    problems += [f"{len(failed)} run(s) failed: {', '.join(failed)}; start it again to retrain them"] if failed else []
    if problems:
        raise PifuzzError("; ".join(problems))
    print(f"{len(runner.outcomes)} reproduction(s) equal to the recorded logs")


def add_parsers(sub) -> None:
    """``study run``, ``study status`` and ``study reproduce``."""
    study = sub.add_parser("study", help="run a study's planned training runs, or show where they stand")
    commands = study.add_subparsers(dest="study_command", required=True)
    run = commands.add_parser(
        "run",
        help="run every planned run not finished (resuming partial ones from their newest checkpoint); record each "
        "finished run in the study file and regenerate the results' tables and figures",
    )
    status = commands.add_parser("status", help="one line a planned run: done, partial (iteration i of L), not started")
    reproduce = commands.add_parser(
        "reproduce",
        help="train recorded runs again with their recorded command into a fresh work folder, compare their train and "
        "test logs row for row with the recorded ones (wall times aside), record the outcome in the study file, and "
        "add the final policy to a recorded run that lacks one when the logs are equal",
    )
    for p in (run, status, reproduce):
        p.add_argument("study", help="a study file (results/<domain>/study.yaml) or the folder holding it")
    reproduce.add_argument("folders", nargs="+", metavar="FOLDER", help="recorded runs (their folders in the study)")
    for p in (run, status):
        p.add_argument("--work", help="where the runs train (default: runs/study/<domain>)")
    reproduce.add_argument("--work", help="a fresh folder where the runs train (default: runs/reproduce/<domain>)")
    for p in (run, reproduce):
        p.add_argument("--parallel", type=int, default=1, help="runs at a time")
    status.add_argument("--parallel", type=int, default=1, help="runs at a time, for the estimate of the time left")
    run.add_argument("--address", help="Ray cluster the runs join (default: each run starts a local Ray)")
    run.add_argument(
        "--commit", action="store_true", help="git-commit the study folder, RESULTS.md and figures as each run finishes"
    )
    reproduce.add_argument(
        "--commit", action="store_true", help="git-commit the study folder, RESULTS.md and figures after each run"
    )
    run.set_defaults(run=_run)
    status.set_defaults(run=_status)
    reproduce.set_defaults(run=_reproduce)
