"""``pifuzz summary`` (a table of runs, Fig. 1 and Fig. 2) and ``pifuzz results`` (a study's RESULTS.md)."""

from __future__ import annotations

import argparse
from pathlib import Path

from pifuzz_rllib.cli.common import FIGURE_FORMATS, add_domain_option, output_folder
from pifuzz_rllib.core.errors import PifuzzError


def _summary(args: argparse.Namespace) -> None:
    from pifuzz_rllib.report import (
        checked_span,
        has_rewards,
        interval_table,
        markdown_table,
        plot_figures,
        run_folders,
        summarise,
    )

    if args.figure is not None and Path(args.figure).suffix.lstrip(".") not in FIGURE_FORMATS:
        raise PifuzzError(f"{args.figure}: the figure must end in one of .{', .'.join(FIGURE_FORMATS)}")
    if args.intervals < 1:
        raise PifuzzError(f"--intervals must be at least 1, got {args.intervals}")
    span = None if args.reward_range is None else checked_span(args.reward_range)
    if args.figure is not None:
        output_folder(Path(args.figure).parent)
    runs = [summarise(folder) for folder in run_folders(args.runs)]
    if args.verdict is not None:
        runs = [r.under(args.verdict) for r in runs]
    print(markdown_table(runs))
    if has_rewards(runs):
        print(f"\n{interval_table(runs, args.intervals, span)}")
    if args.figure is not None:
        plot_figures(runs, args.figure, args.intervals, span)
        print(f"Fig. 1 and Fig. 2 -> {args.figure}")


def _results(args: argparse.Namespace) -> None:
    from pifuzz_rllib.results import regenerate

    stale = regenerate(Path(args.results), check=args.check)
    if args.check and stale:
        raise PifuzzError(f"{args.results}/RESULTS.md does not match its logs in: {', '.join(stale)}")
    print(
        f"{args.results}/RESULTS.md " + ("matches its logs" if args.check else "and figures regenerated from the logs")
    )


def add_parsers(sub) -> None:
    """``summary`` and ``results``."""
    s = sub.add_parser("summary", help="a table of training runs (and the paper's Fig. 1 and Fig. 2)")
    s.add_argument("runs", nargs="+", help="run folders (pifuzz train --out), or sweep folders holding them")
    add_domain_option(s)
    s.add_argument(
        "--figure",
        help="write Fig. 1 (mean bugs per policy per expected-reward interval) and "
        f"Fig. 2 (policies per interval) to this file (.{', .'.join(FIGURE_FORMATS)})",
    )
    s.add_argument("--intervals", type=int, default=5, help="expected-reward intervals of the figures")
    s.add_argument(
        "--reward-range",
        type=float,
        nargs=2,
        metavar=("LOW", "HIGH"),
        help="the intervals span [LOW, HIGH] (default: all expected rewards); policies outside "
        "are left out, and counted",
    )
    s.add_argument(
        "--verdict",
        choices=["return", "return_solved", "outcome"],
        help="count bugs under this verdict (default: each run's own oracle.verdict; tests record all)",
    )
    s.set_defaults(run=_summary)

    o = sub.add_parser("results", help="regenerate RESULTS.md's tables and the figures of a study from its run logs")
    o.add_argument("results", help="a study folder (results/): <domain>/study.yaml and the runs' logs")
    o.add_argument("--check", action="store_true", help="write nothing; fail if RESULTS.md differs from the logs")
    o.set_defaults(run=_results)
