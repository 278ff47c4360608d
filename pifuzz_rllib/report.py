"""Summaries of training runs: one row per run, per-mode means, and the paper's Fig. 1 and Fig. 2.

A run folder is what ``pifuzz train --out`` (or one trial of ``pifuzz sweep``) writes. Each test in
its test log is one policy: the weights at that iteration, with their expected reward and their
bug count. Over all runs of one domain, the expected rewards are cut into equal intervals
(spanning all of them, or a given range: policies outside it are left out and counted):

- Fig. 1: the mean number of bugs of the policies in each interval, per mode;
- Fig. 2: the number of policies in each interval, per mode (how many policies each bar of
  Fig. 1 stands on).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from pifuzz_rllib.core.config import load_config
from pifuzz_rllib.core.errors import PifuzzError
from pifuzz_rllib.core.oracle import VERDICTS
from pifuzz_rllib.io.atomic import atomic_path
from pifuzz_rllib.io.results import read_log
from pifuzz_rllib.io.runs import MODES, TEST_LOG, TRAIN_LOG, read_train_log, train_log_run


@dataclasses.dataclass(frozen=True)
class RunSummary:
    """What one run folder holds, reduced to the numbers a comparison of modes needs."""

    path: Path
    domain: str
    mode: str  # from the train log's header
    seed: int
    iterations: int
    env_steps: int
    ordinary_return: float  # the p* window's mean after the last iteration
    bug_starts: int
    bug_start_steps: int  # env steps in episodes from C
    c_unique: int
    c_total: int
    seconds: float
    rewards: tuple[float, ...]  # expected reward of each tested policy, in test order
    bugs: tuple[int, ...]  # bug count of each tested policy, under ``verdict``
    verdict: str  # the verdict ``bugs`` counts under (the run's own ``oracle.verdict`` unless re-read)
    bug_ids: tuple[dict[str, tuple[int, ...]], ...]  # per test: the bug pair ids under every verdict
    successes: tuple[float, ...] = ()  # per test: the share of its reset episodes that succeeded
    p_star_mean: float = math.nan  # p* broadcast, averaged over the run's iterations

    def under(self, verdict: str) -> RunSummary:
        """The same run with its bug counts read under ``verdict`` (every test records all of them)."""
        if verdict not in VERDICTS:
            raise PifuzzError(f"verdict must be one of {', '.join(VERDICTS)}, got {verdict!r}")
        return dataclasses.replace(self, verdict=verdict, bugs=tuple(len(t[verdict]) for t in self.bug_ids))


def run_folders(paths: Iterable[str | Path]) -> list[Path]:
    """Each path that is a run folder, or else the run folders directly inside it (a sweep folder)."""
    found = []
    for p in map(Path, paths):
        if (p / TRAIN_LOG).exists():
            found.append(p)
            continue
        inside = sorted(q for q in p.glob("*") if (q / TRAIN_LOG).exists()) if p.is_dir() else []
        if not inside:
            raise PifuzzError(f"{p}: not a run folder, and holds none (no {TRAIN_LOG})")
        found += inside
    return found


def summarise(folder: Path) -> RunSummary:
    run = load_config(folder / "config.yaml", import_plugins=False)
    domain = run.domain.build()
    rows = read_train_log(folder / TRAIN_LOG, domain)
    if not rows:
        raise PifuzzError(f"{folder / TRAIN_LOG}: no iterations logged yet")
    # A test of weights already tested is the same policy again: Fig. 1 and Fig. 2 count each policy once.
    tests = [t for t in read_log(folder / TEST_LOG, domain) if t.duplicate_of < 0]
    mode, seed = train_log_run(folder / TRAIN_LOG)
    last = rows[-1]
    return RunSummary(
        path=folder,
        domain=domain.name,
        mode=mode,
        seed=seed,
        iterations=last["iteration"],
        env_steps=last["env_steps"],
        ordinary_return=last["ordinary_return_mean"],
        bug_starts=sum(r["bug_starts"] for r in rows),
        bug_start_steps=sum(r["bug_start_steps"] for r in rows),
        c_unique=last["c_unique"],
        c_total=last["c_total"],
        seconds=sum(r["seconds"] for r in rows),
        rewards=tuple(t.expected_reward for t in tests),
        bugs=tuple(t.bugs for t in tests),
        verdict=run.oracle.verdict,
        bug_ids=tuple({v: tuple(ids) for v, ids in t.bug_pair_ids_by_verdict.items()} for t in tests),
        successes=tuple(t.reset_success for t in tests),
        p_star_mean=float(np.mean([r["p_star"] for r in rows])),
    )


def starts_cell(r: RunSummary) -> str:
    """Bug-state starts, and the share of the run's env steps sampled in those episodes where it is known."""
    if r.env_steps == 0:
        return str(r.bug_starts)
    return f"{r.bug_starts} ({r.bug_start_steps / r.env_steps:.0%})"


# -- the figures' data (pure) ----------------------------------------------------


def checked_span(span: tuple[float, float]) -> tuple[float, float]:
    low, high = span
    if not (math.isfinite(low) and math.isfinite(high) and low < high):
        raise PifuzzError(f"--reward-range needs finite LOW < HIGH, got {low:g} {high:g}")
    return low, high


def reward_edges(rewards: Iterable[float], intervals: int, span: tuple[float, float] | None = None) -> np.ndarray:
    """``intervals`` equal expected-reward intervals spanning ``span`` (low, high), or all finite ``rewards``."""
    if span is not None:
        return np.linspace(*checked_span(span), intervals + 1)
    finite = [r for r in rewards if math.isfinite(r)]
    if not finite:
        raise PifuzzError("no tested policy has an expected reward to bin")
    low, high = min(finite), max(finite)
    if low == high:
        low, high = low - 0.5, high + 0.5
    return np.linspace(low, high, intervals + 1)


def per_interval(rewards: Iterable[float], bugs: Iterable[int], edges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(policies, mean bugs) in each interval [e_j, e_{j+1}); the last interval also holds its upper edge.

    An interval without policies has mean NaN. Rewards outside [e_0, e_n] are left out (see ``outside``).
    """
    rewards, bugs = np.asarray(list(rewards), float), np.asarray(list(bugs), float)
    keep = (rewards >= edges[0]) & (rewards <= edges[-1])  # NaN fails both
    index = np.clip(np.searchsorted(edges, rewards[keep], side="right") - 1, 0, len(edges) - 2)
    policies = np.bincount(index, minlength=len(edges) - 1)
    total = np.bincount(index, weights=bugs[keep], minlength=len(edges) - 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return policies, np.where(policies > 0, total / policies, np.nan)


def outside(rewards: Iterable[float], edges: np.ndarray) -> int:
    """How many finite rewards lie outside [e_0, e_n]: the policies the intervals leave out."""
    rewards = np.asarray(list(rewards), float)
    return int(np.sum(np.isfinite(rewards) & ((rewards < edges[0]) | (rewards > edges[-1]))))


def by_mode(runs: list[RunSummary]) -> dict[str, list[RunSummary]]:
    order = [m for m in MODES if any(r.mode == m for r in runs)] + sorted({r.mode for r in runs} - set(MODES))
    return {m: [r for r in runs if r.mode == m] for m in order}


# -- output ----------------------------------------------------------------------


def markdown_table(runs: list[RunSummary]) -> str:
    """One row per run (the README's training table), then the mean ± sample SD over the runs of each mode."""
    lines = [
        "| domain | mode | seed | iterations (env steps) | ordinary return | expected reward, last test "
        "| bug-state starts (share of env steps) | C distinct / total | bugs per test (first → last) | wall s |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in runs:
        last = f"{r.rewards[-1]:.2f}" if r.rewards else "-"
        lines.append(
            f"| {r.domain} | {r.mode} | {r.seed} | {r.iterations} ({r.env_steps}) | {r.ordinary_return:.2f} "
            f"| {last} | {starts_cell(r)} | {r.c_unique} / {r.c_total} | {', '.join(map(str, r.bugs))} "
            f"| {r.seconds:.0f} |"
        )
    lines.append("")
    lines.append("| mode | runs | ordinary return | expected reward, last test | bugs, last test | bugs per test |")
    lines.append("|---|---|---|---|---|---|")
    for mode, group in by_mode(runs).items():
        tested = [r for r in group if r.bugs]
        lines.append(
            f"| {mode} | {len(group)} | {_mean_sd([r.ordinary_return for r in group])} "
            f"| {_mean_sd([r.rewards[-1] for r in tested])} | {_mean_sd([r.bugs[-1] for r in tested])} "
            f"| {_mean_sd([b for r in tested for b in r.bugs])} |"
        )
    return "\n".join(lines)


def _mean_sd(values: list[float]) -> str:
    values = [v for v in values if math.isfinite(v)]
    if not values:
        return "-"
    return f"{np.mean(values):.2f} ± {np.std(values, ddof=1):.2f}" if len(values) > 1 else f"{values[0]:.2f}"


def has_rewards(runs: list[RunSummary]) -> bool:
    """Whether the runs are of one domain and some tested policy has an expected reward (the figures' input)."""
    return len({r.domain for r in runs}) == 1 and any(math.isfinite(x) for r in runs for x in r.rewards)


def figure_data(
    runs: list[RunSummary], intervals: int, span: tuple[float, float] | None = None
) -> tuple[np.ndarray, dict[str, tuple[np.ndarray, np.ndarray, int]]]:
    """The reward edges, and per mode (policies, mean bugs) per interval (Fig. 2 and Fig. 1) and the number
    of its policies outside the edges."""
    domains = {r.domain for r in runs}
    if len(domains) != 1:
        raise PifuzzError(f"the figures bin expected rewards of one domain; these runs are of {sorted(domains)}")
    edges = reward_edges((x for r in runs for x in r.rewards), intervals, span)
    data = {}
    for mode, group in by_mode(runs).items():
        rewards = [x for r in group for x in r.rewards]
        data[mode] = (*per_interval(rewards, (b for r in group for b in r.bugs), edges), outside(rewards, edges))
    return edges, data


def interval_labels(edges: np.ndarray) -> list[str]:
    closing = [")"] * (len(edges) - 2) + ["]"]
    return [f"[{a:.3g}, {b:.3g}{c}" for a, b, c in zip(edges, edges[1:], closing)]


def interval_table(runs: list[RunSummary], intervals: int, span: tuple[float, float] | None = None) -> str:
    """Fig. 1 and Fig. 2 as a table: per expected-reward interval and mode, the policies and their mean bugs
    (and a last row with the policies outside the intervals, if some are)."""
    edges, data = figure_data(runs, intervals, span)
    head = "| expected reward | " + " | ".join(f"{m}: policies | {m}: mean bugs" for m in data) + " |"
    lines = [head, "|---" * (1 + 2 * len(data)) + "|"]
    for j, label in enumerate(interval_labels(edges)):
        cells = [
            f"{policies[j]} | {'-' if policies[j] == 0 else f'{mean_bugs[j]:.2f}'}"
            for policies, mean_bugs, _ in data.values()
        ]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    if any(left_out for *_, left_out in data.values()):
        lines.append("| outside, left out | " + " | ".join(f"{left_out} | -" for *_, left_out in data.values()) + " |")
    return "\n".join(lines)


def plot_figures(
    runs: list[RunSummary], path: str | Path, intervals: int, span: tuple[float, float] | None = None
) -> None:
    """Fig. 1 (mean bugs per interval) above Fig. 2 (policies per interval), one bar per mode, to ``path``."""
    path = Path(path)
    edges, data = figure_data(runs, intervals, span)
    groups = by_mode(runs)
    width = 0.8 / len(data)
    fig = Figure(figsize=(7, 6))  # no pyplot: no global figure state, no GUI backend
    bugs_ax, count_ax = fig.subplots(2, 1, sharex=True)
    for k, (mode, (policies, mean_bugs, left_out)) in enumerate(data.items()):
        x = np.arange(intervals) + (k - (len(data) - 1) / 2) * width
        runs_label = f"{len(groups[mode])} run{'s' if len(groups[mode]) > 1 else ''}"
        runs_label += f", {left_out} polic{'y' if left_out == 1 else 'ies'} outside the range" if left_out else ""
        bugs_ax.bar(x, np.nan_to_num(mean_bugs), width, label=f"{mode} ({runs_label})")
        count_ax.bar(x, policies, width, label=mode)
    bugs_ax.set(ylabel="mean bugs per policy", title=f"{runs[0].domain}: bugs per expected-reward interval")
    bugs_ax.legend()
    count_ax.set(ylabel="policies", xlabel="expected reward")
    count_ax.set_xticks(np.arange(intervals), interval_labels(edges), rotation=30, ha="right")
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=path.suffix.lstrip(".") or "png")
