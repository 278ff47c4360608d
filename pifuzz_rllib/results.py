"""The committed comparison of guided against standard training: tables and figures regenerated from run logs.

A study folder (``results/``) holds one folder per domain with a ``study.yaml`` (the pool's SHA-256 and
command, the machine, and per run its folder, command, commit, date and wall time) and the run folders'
logs (``config.yaml``, ``train-log.parquet``, ``test-log.parquet``). ``RESULTS.md`` interleaves prose with
generated blocks::

    <!-- generated: lunar-lander/final -->
    | mode | runs | ... |
    <!-- end -->

``regenerate`` recomputes every block and figure from the logs and writes them; with ``check`` it writes
nothing and returns the blocks whose text no longer matches the logs (what CI runs).

Per run, under a verdict: the **final** policy is the last test's; its expected reward and bug count are the
run's final return and final bugs. The **fix rate** is, of all bug states any test of the run found, the share
the final policy no longer fails (NaN if no test found one). Between modes: mean ± SD over seeds, the
difference of the means with Welch's 95% confidence interval, and the two-sided Mann-Whitney U test.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Literal

import numpy as np
import pydantic
import yaml
from matplotlib.figure import Figure
from scipy import stats

from pifuzz_rllib.core.config import validate
from pifuzz_rllib.core.errors import PifuzzError
from pifuzz_rllib.io.atomic import atomic_path, write_text
from pifuzz_rllib.report import RunSummary, by_mode, interval_labels, reward_edges, summarise

BLOCK = re.compile(r"<!-- generated: (?P<name>[\w./-]+) -->\n(?P<body>.*?)<!-- end -->", re.DOTALL)


class Reproduction(pydantic.BaseModel):
    """A recorded run trained again with its recorded command (``pifuzz study reproduce``) and its logs compared."""

    model_config = pydantic.ConfigDict(extra="forbid")
    commit: str  # the code's commit that trained it again
    date: str
    wall_seconds: float
    equal: bool  # train and test logs equal row for row, wall-time columns aside
    difference: str | None = None  # the first differing row and column, if not equal


class StudyRun(pydantic.BaseModel):
    """A finished run, as ``pifuzz study run`` records it."""

    model_config = pydantic.ConfigDict(extra="forbid")
    folder: str  # relative to the domain's folder
    command: str
    commit: str  # the code's commits, one per segment if they differ (a run resumed on newer code)
    date: str
    wall_seconds: float  # summed over the run's segments (starts and resumes)
    load: tuple[float, float] | None = None  # the machine's 1-minute load average while it ran: lowest, highest
    segments: int = 1  # starts and resumes it took: more than 1 if it was resumed from a checkpoint
    reproductions: list[Reproduction] = pydantic.Field(default_factory=list)


class PlannedRun(pydantic.BaseModel):
    """A run the study plans: ``pifuzz train --mode MODE --seed SEED --verdict VERDICT`` on the study's pool."""

    model_config = pydantic.ConfigDict(extra="forbid")
    folder: str = pydantic.Field(pattern=r"^[\w.-]+$")
    mode: Literal["guided", "standard", "control"]
    seed: int = pydantic.Field(ge=0)
    verdict: Literal["return", "return_solved", "outcome"] = "return"
    config: str | None = None  # a shipped config's name or a path; default: the study's domain's shipped config
    options: list[str] = pydantic.Field(default_factory=list)  # more pifuzz train flags, e.g. [--iterations, "40"]


class Study(pydantic.BaseModel):
    """``results/<name>/study.yaml``: the name is the domain's unless ``name`` says otherwise (a second study of a
    domain, on another pool); it names the study's generated blocks, values and figures."""

    model_config = pydantic.ConfigDict(extra="forbid")
    domain: str
    name: str | None = None  # default: the domain
    pooled: bool = True  # counted in the across-domains line (at most one study per domain)
    pool: str  # the pool's file, beside study.yaml
    pool_sha256: str
    pool_command: str
    machine: str
    verdicts: list[str]  # the readings of the figures and tables, the run's own verdict first
    intervals: int = 5
    reward_range: tuple[float, float] | None = None
    plan: list[PlannedRun] = pydantic.Field(default_factory=list)
    runs: list[StudyRun] = pydantic.Field(default_factory=list)

    @property
    def key(self) -> str:
        """The study's name in RESULTS.md, its figures and its work folders."""
        return self.name or self.domain

    @pydantic.model_validator(mode="after")
    def _folders_unique(self) -> Study:
        for kind, folders in (("plan", [p.folder for p in self.plan]), ("runs", [r.folder for r in self.runs])):
            twice = sorted({f for f in folders if folders.count(f) > 1})
            if twice:
                raise ValueError(f"{kind}: folder(s) {twice} appear more than once")
        return self


def read_study(path: Path) -> tuple[Path, Study]:
    """(the study's folder, the validated study file) of ``path``: a study file or the folder holding one."""
    path = Path(path)
    if path.is_dir():
        path = path / "study.yaml"
    try:
        raw = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as e:
        raise PifuzzError(f"{path}: cannot read the study: {' '.join(str(e).split())}") from None
    return path.parent, validate(Study, raw, str(path))


def load_study(folder: Path) -> tuple[Study, list[RunSummary]]:
    """The study of ``folder`` and a summary of each finished run."""
    _, study = read_study(folder)
    runs = [summarise(folder / r.folder) for r in study.runs]
    if {r.domain for r in runs} - {study.domain}:
        raise PifuzzError(
            f"{folder / 'study.yaml'}: the runs are of {sorted({r.domain for r in runs})}, not {study.domain!r}"
        )
    return study, runs


# -- per run and between modes (pure) ----------------------------------------------------


def fix_rate(run: RunSummary, verdict: str) -> float:
    """Of all bug states any test of ``run`` found under ``verdict``, the share its final policy no longer fails."""
    if not run.bug_ids:
        return math.nan
    found = set().union(*(t[verdict] for t in run.bug_ids))
    if not found:
        return math.nan
    return len(found - set(run.bug_ids[-1][verdict])) / len(found)


def final(run: RunSummary, verdict: str) -> tuple[float, int]:
    """(expected reward, bugs under ``verdict``) of the run's last test."""
    if not run.bug_ids:
        raise PifuzzError(f"{run.path}: the run has no test")
    return run.rewards[-1], len(run.bug_ids[-1][verdict])


def mean_sd(values: list[float]) -> str:
    values = [v for v in values if math.isfinite(v)]
    if not values:
        return "-"
    if len(values) == 1:
        return f"{values[0]:.2f}"
    return f"{np.mean(values):.2f} ± {np.std(values, ddof=1):.2f}"


def welch_ci(a: list[float], b: list[float], level: float = 0.95) -> tuple[float, float, float]:
    """mean(a) − mean(b) and its Welch-Satterthwaite confidence interval."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    va, vb = a.var(ddof=1) / len(a), b.var(ddof=1) / len(b)
    diff = float(a.mean() - b.mean())
    if va + vb == 0:
        return diff, diff, diff
    dof = (va + vb) ** 2 / (va**2 / (len(a) - 1) + vb**2 / (len(b) - 1))
    half = float(stats.t.ppf(0.5 + level / 2, dof) * math.sqrt(va + vb))
    return diff, diff - half, diff + half


def mann_whitney(a: list[float], b: list[float]) -> float:
    """The two-sided Mann-Whitney U test's p-value (exact for small samples without ties)."""
    if len(set(a) | set(b)) == 1:
        return 1.0
    return float(stats.mannwhitneyu(a, b, alternative="two-sided").pvalue)


def p_text(p: float) -> str:
    """A p-value as text: two decimals, one significant digit below 0.01, and ``< 0.001`` below that (never
    ``0.00``)."""
    if p < 0.001:
        return "< 0.001"
    return f"{p:.1g}" if p < 0.01 else f"{p:.2f}"


def comparison(guided: list[float], standard: list[float]) -> str:
    """``difference [CI] (U test p)`` of guided − standard, or ``-`` with fewer than 2 runs in a mode."""
    if len(guided) < 2 or len(standard) < 2:
        return "-"
    diff, low, high = welch_ci(guided, standard)
    return f"{diff:+.2f} [{low:+.2f}, {high:+.2f}] (p = {p_text(mann_whitney(guided, standard))})"


# -- paired by seed (pure) ------------------------------------------------------------------


def paired_differences(a: dict[int, float], b: dict[int, float]) -> dict[int, float]:
    """``a[s] − b[s]`` by seed ``s``, in seed order, for the seeds in both (only seeds where both arms finished
    count; a NaN difference is left out)."""
    return {s: a[s] - b[s] for s in sorted(set(a) & set(b)) if math.isfinite(a[s] - b[s])}


def paired_ci(diffs: list[float], level: float = 0.95) -> tuple[float, float, float]:
    """The mean paired difference and its t-based confidence interval, mean ± t(n − 1) · SD / √n (n ≥ 2; the
    interval is the mean itself when every difference is the same)."""
    d = np.asarray(diffs, float)
    if len(d) < 2:
        raise ValueError(f"a paired confidence interval needs at least 2 differences, got {len(d)}")
    mean, sd = float(d.mean()), float(d.std(ddof=1))
    half = float(stats.t.ppf(0.5 + level / 2, len(d) - 1) * sd / math.sqrt(len(d)))
    return mean, mean - half, mean + half


def wilcoxon_p(diffs: list[float]) -> float:
    """The two-sided Wilcoxon signed-rank test's p-value of paired differences (``scipy.stats.wilcoxon``; zero
    differences are dropped, Wilcoxon's way; exact for small samples): 1.0 if every difference is zero, NaN if
    there is none."""
    if not diffs:
        return math.nan
    if all(x == 0 for x in diffs):
        return 1.0
    return float(stats.wilcoxon(diffs, zero_method="wilcox").pvalue)


def paired_comparison(diffs: list[float]) -> str:
    """``mean [95% CI] (Wilcoxon p, n seeds)`` of paired differences; one difference is given as it is, none is
    ``-``, and all zero says so."""
    if not diffs:
        return "-"
    if len(diffs) == 1:
        return f"{diffs[0]:+.2f} (1 seed: no CI)"
    if all(x == 0 for x in diffs):
        return f"+0.00 (all {len(diffs)} seeds equal)"
    mean, low, high = paired_ci(diffs)
    return f"{mean:+.2f} [{low:+.2f}, {high:+.2f}] (Wilcoxon p = {p_text(wilcoxon_p(diffs))}, {len(diffs)} seeds)"


def fewer(diffs: list[float]) -> str:
    """``k of n``: the seeds whose difference is negative (guided has fewer), of those paired."""
    return f"{sum(x < 0 for x in diffs)} of {len(diffs)}"


# -- across domains (pure) ------------------------------------------------------------------


def hedges_g(a: list[float], b: list[float]) -> tuple[float, float]:
    """Hedges' g of mean(a) − mean(b) and its variance (Borenstein et al., Introduction to Meta-Analysis, 2009,
    ch. 4): d = (mean(a) − mean(b)) / S, S² = ((n_a − 1) s_a² + (n_b − 1) s_b²) / (n_a + n_b − 2),
    V_d = (n_a + n_b) / (n_a n_b) + d² / (2 (n_a + n_b)), J = 1 − 3 / (4 (n_a + n_b − 2) − 1), g = J d and
    V_g = J² V_d. The arms are taken as independent groups. (NaN, NaN) if an arm has fewer than 2 values or
    neither arm varies (no scale to standardise by)."""
    x, y = np.asarray(a, float), np.asarray(b, float)
    na, nb = len(x), len(y)
    if na < 2 or nb < 2:
        return math.nan, math.nan
    pooled = ((na - 1) * x.var(ddof=1) + (nb - 1) * y.var(ddof=1)) / (na + nb - 2)
    if pooled == 0:
        return math.nan, math.nan
    d = float((x.mean() - y.mean()) / math.sqrt(pooled))
    j = 1 - 3 / (4 * (na + nb - 2) - 1)
    return j * d, j**2 * ((na + nb) / (na * nb) + d**2 / (2 * (na + nb)))


def dersimonian_laird(
    effects: list[float], variances: list[float], level: float = 0.95
) -> tuple[float, float, float, float]:
    """The random-effects pooled effect (DerSimonian and Laird, 1986) with its confidence interval and τ²:
    w_i = 1 / v_i, Q = Σ w_i (y_i − ȳ_w)² about the fixed-effect mean ȳ_w, τ² = max(0, (Q − (k − 1)) / C) with
    C = Σ w_i − Σ w_i² / Σ w_i (0 for k = 1), w*_i = 1 / (v_i + τ²), θ = Σ w*_i y_i / Σ w*_i, SE = 1 / √Σ w*_i
    and the interval θ ± z SE. Returns (θ, low, high, τ²)."""
    y, v = np.asarray(effects, float), np.asarray(variances, float)
    if len(y) == 0 or len(y) != len(v) or (v <= 0).any():
        raise ValueError("DerSimonian-Laird needs one positive variance per effect, and at least one effect")
    w = 1 / v
    tau2 = 0.0
    if len(y) > 1:
        q = float((w * (y - (w * y).sum() / w.sum()) ** 2).sum())
        tau2 = max(0.0, (q - (len(y) - 1)) / float(w.sum() - (w**2).sum() / w.sum()))
    ws = 1 / (v + tau2)
    theta, se = float((ws * y).sum() / ws.sum()), float(1 / math.sqrt(ws.sum()))
    z = float(stats.norm.ppf(0.5 + level / 2))
    return theta, theta - z * se, theta + z * se, tau2


# -- the generated blocks --------------------------------------------------------------


def final_table(runs: list[RunSummary], verdicts: list[str]) -> str:
    """Per mode: runs, final return, and per verdict the final bugs and the fix rate (mean ± SD over seeds);
    then guided − standard and guided − control, each with Welch's 95% CI and the U test's p."""
    groups = by_mode(runs)
    head = ["mode", "runs", "final return"]
    for v in verdicts:
        head += [f"final bugs ({v})", f"fix rate ({v})"]
    lines = ["| " + " | ".join(head) + " |", "|---" * len(head) + "|"]
    values: dict[str, dict[str, list[float]]] = {}
    for mode, group in groups.items():
        row = {"final return": [final(r, verdicts[0])[0] for r in group]}
        for v in verdicts:
            row[f"final bugs ({v})"] = [float(final(r, v)[1]) for r in group]
            row[f"fix rate ({v})"] = [fix_rate(r, v) for r in group]
        values[mode] = row
        lines.append(f"| {mode} | {len(group)} | " + " | ".join(mean_sd(row[k]) for k in head[2:]) + " |")
    for other in ("standard", "control"):
        if {"guided", other} <= set(values):
            cells = []
            for k in head[2:]:
                g = [x for x in values["guided"][k] if math.isfinite(x)]
                o = [x for x in values[other][k] if math.isfinite(x)]
                cells.append(comparison(g, o))
            lines.append(f"| guided − {other} | | " + " | ".join(cells) + " |")
    return "\n".join(lines)


RESUMED = (
    "*resumed*: the runner stopped and the run went on from its newest checkpoint; RLlib's checkpoint holds no "
    "episodes in progress, so its rows past that checkpoint are those of a resumed run, not of an uninterrupted one."
)
REPRODUCED = (
    "*reproduced*: trained again with its recorded command into a fresh folder (`pifuzz study reproduce`), its "
    "train and test logs compared row for row with the committed ones, wall-time columns aside."
)


def run_note(meta: StudyRun) -> str:
    """What the study file records beside a run's numbers: resumed (segments), and each reproduction's outcome."""
    notes = [f"resumed ({meta.segments} segments)"] if meta.segments > 1 else []
    for r in meta.reproductions:
        notes.append(f"reproduced at {r.commit}: " + ("equal" if r.equal else f"differs ({r.difference})"))
    return "; ".join(notes)


def runs_table(study: Study, runs: list[RunSummary]) -> str:
    """One row per run: seed, budget (iterations, env steps, wall time and the machine's load while it ran),
    final return and bugs under each reading, commit and a note (resumed, reproduced), explained below the table."""
    head = (
        "| mode | seed | iterations (env steps) | wall s | load | final return | "
        + " | ".join(f"final bugs ({v})" for v in study.verdicts)
        + " | commit | note |"
    )
    lines = [head, "|---" * (8 + len(study.verdicts)) + "|"]
    for meta, r in zip(study.runs, runs):
        bugs = " | ".join(str(final(r, v)[1]) for v in study.verdicts)
        load = "-" if meta.load is None else f"{meta.load[0]:.1f}-{meta.load[1]:.1f}"
        lines.append(
            f"| {r.mode} | {r.seed} | {r.iterations} ({r.env_steps}) | {meta.wall_seconds:.0f} | {load} "
            f"| {final(r, study.verdicts[0])[0]:.2f} | {bugs} | {meta.commit} | {run_note(meta)} |"
        )
    notes = [RESUMED] if any(m.segments > 1 for m in study.runs) else []
    notes += [REPRODUCED] if any(m.reproductions for m in study.runs) else []
    return "\n".join(lines + ([""] + notes if notes else []))


def seed_values(group: list[RunSummary], value) -> dict[int, float]:
    """``value(run)`` by seed for the runs of one arm (one run an arm and seed, or the pairing is ambiguous)."""
    seeds = [r.seed for r in group]
    if twice(seeds):
        raise PifuzzError(
            f"{group[0].path.parent}: {group[0].mode} has seed(s) {twice(seeds)} more than once; a paired "
            "comparison needs one run an arm and seed"
        )
    return {r.seed: value(r) for r in group}


def paired_by_seed(runs: list[RunSummary], verdicts: list[str]) -> dict[str, dict[str, dict[int, float]]]:
    """Per comparison (``standard``, ``control``: guided − it) and quantity (final return, final bugs under each
    verdict), the difference of each seed that finished in both arms."""
    groups = by_mode(runs)
    quantities = {"final return": lambda r: final(r, verdicts[0])[0]}
    quantities |= {f"final bugs ({v})": (lambda r, v=v: float(final(r, v)[1])) for v in verdicts}
    out: dict[str, dict[str, dict[int, float]]] = {}
    for other in ("standard", "control"):
        if {"guided", other} <= set(groups):
            out[other] = {}
            for k, f in quantities.items():
                out[other][k] = paired_differences(seed_values(groups["guided"], f), seed_values(groups[other], f))
    return out


def paired_table(runs: list[RunSummary], verdicts: list[str]) -> str:
    """Per seed that finished in guided and in the other arm: guided − standard and guided − control of the final
    return and of the final bugs under each verdict; then their mean with its t-based 95% CI and the Wilcoxon
    signed-rank p."""
    paired = paired_by_seed(runs, verdicts)
    if not any(d for by_q in paired.values() for d in by_q.values()):
        return "*No seed has finished in guided and in another arm yet.*"
    quantities = ["final return", *(f"final bugs ({v})" for v in verdicts)]
    lines = ["| guided − | seed | " + " | ".join(quantities) + " |", "|---" * (2 + len(quantities)) + "|"]
    for other, by_q in paired.items():
        for seed in sorted(set().union(*(d.keys() for d in by_q.values()))):
            cells = [
                f"{by_q[q][seed]:+.{2 if q == 'final return' else 0}f}" if seed in by_q[q] else "-" for q in quantities
            ]
            lines.append(f"| {other} | {seed} | " + " | ".join(cells) + " |")
        means = [paired_comparison(list(by_q[q].values())) for q in quantities]
        lines.append(f"| {other} | mean [95% CI] | " + " | ".join(means) + " |")
    return "\n".join(lines)


def intervals_table(study: Study, runs: list[RunSummary], verdict: str) -> str:
    """Fig. 1 and Fig. 2 as a table under ``verdict``: per expected-reward interval and mode, the policies
    (every test is one) and the median and mean of their bug counts."""
    read = [r.under(verdict) for r in runs]
    edges = reward_edges((x for r in read for x in r.rewards), study.intervals, study.reward_range)
    groups = by_mode(read)
    head = "| expected reward | " + " | ".join(f"{m}: policies | {m}: median bugs | {m}: mean bugs" for m in groups)
    lines = [head + " |", "|---" * (1 + 3 * len(groups)) + "|"]
    cells = {m: interval_bugs(g, edges) for m, g in groups.items()}
    for j, label in enumerate(interval_labels(edges)):
        row = []
        for m in groups:
            bugs = cells[m][j]
            row.append(f"{len(bugs)} | {np.median(bugs):.1f} | {np.mean(bugs):.2f}" if bugs else "0 | - | -")
        lines.append(f"| {label} | " + " | ".join(row) + " |")
    left_out = {m: sum(len(r.rewards) for r in g) - sum(len(b) for b in cells[m]) for m, g in groups.items()}
    if any(left_out.values()):
        lines.append("| outside, left out | " + " | ".join(f"{left_out[m]} | - | -" for m in groups) + " |")
    return "\n".join(lines)


def interval_bugs(runs: list[RunSummary], edges: np.ndarray) -> list[list[int]]:
    """The bug counts of the policies in each interval [e_j, e_{j+1}) (the last one closed)."""
    out: list[list[int]] = [[] for _ in range(len(edges) - 1)]
    for r in runs:
        for reward, bugs in zip(r.rewards, r.bugs):
            if math.isfinite(reward) and edges[0] <= reward <= edges[-1]:
                out[min(int(np.searchsorted(edges, reward, side="right")) - 1, len(out) - 1)].append(bugs)
    return out


def summary_table(found: list[tuple[Study, list[RunSummary]]]) -> str:
    """One row per domain, under its study's own verdict: finished runs per arm (of those planned), final return
    and final bugs per arm (mean ± SD), and guided − standard and guided − control of the final bugs: Welch's and
    the U test's, then paired by seed."""
    arms = ("standard", "guided", "control")
    head = ["domain", "verdict", "runs (s / g / c)"]
    head += [f"final return: {a}" for a in arms] + [f"final bugs: {a}" for a in arms]
    head += ["final bugs: guided − standard", "final bugs: guided − control"]
    head += ["paired: guided − standard", "paired: guided − control"]
    lines = ["| " + " | ".join(head) + " |", "|---" * len(head) + "|"]
    for study, runs in found:
        verdict = study.verdicts[0]
        groups = by_mode(runs)
        returns = {a: [final(r, verdict)[0] for r in groups.get(a, [])] for a in arms}
        bugs = {a: [float(final(r, verdict)[1]) for r in groups.get(a, [])] for a in arms}
        planned = {a: sum(p.mode == a for p in study.plan) for a in arms}
        counts = " / ".join(f"{len(groups.get(a, []))}" + (f" of {planned[a]}" if planned[a] else "") for a in arms)
        paired = paired_by_seed(runs, [verdict])
        cells = [study.key, verdict, counts]
        cells += [mean_sd(returns[a]) for a in arms] + [mean_sd(bugs[a]) for a in arms]
        cells += [comparison(bugs["guided"], bugs[a]) for a in ("standard", "control")]
        cells += [
            paired_comparison(list(paired[a][f"final bugs ({verdict})"].values())) if a in paired else "-"
            for a in ("standard", "control")
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def pooled_line(found: list[tuple[Study, list[RunSummary]]]) -> str:
    """One line across the domains: per domain, Hedges' g of guided − standard and of guided − control on the final
    bugs (each study's own verdict) with its standard error, and their DerSimonian-Laird random-effects pool with its
    95% CI. A domain without 2 runs of each arm, or whose final bugs vary in neither arm, is left out, and named.
    Only studies with ``pooled`` count: one a domain."""
    found = [(study, runs) for study, runs in found if study.pooled]
    parts = []
    for other in ("standard", "control"):
        kept: list[tuple[str, float, float]] = []
        left_out: list[str] = []
        for study, runs in found:
            groups, verdict = by_mode(runs), study.verdicts[0]
            bugs = {m: [float(final(r, verdict)[1]) for r in groups.get(m, [])] for m in ("guided", other)}
            g, v = hedges_g(bugs["guided"], bugs[other])
            if math.isfinite(g):
                kept.append((study.key, g, v))
            else:
                left_out.append(study.key)
        if kept:
            theta, low, high, tau2 = dersimonian_laird([g for _, g, _ in kept], [v for _, _, v in kept])
            each = ", ".join(f"{name} {g:+.2f} (SE {math.sqrt(v):.2f})" for name, g, v in kept)
            part = (
                f"guided − {other} **{theta:+.2f} [{low:+.2f}, {high:+.2f}]** over {len(kept)} domain(s) "
                f"({each}; τ² = {tau2:.2f})"
            )
        else:
            part = f"guided − {other}: no domain yet"
        if left_out:
            part += f", left out (fewer than 2 runs an arm, or final bugs that vary in neither): {', '.join(left_out)}"
        parts.append(part)
    return (
        "**Across domains**, the effect of guided training on final bugs (each study's own verdict) as Hedges' g "
        "(below 0: fewer bugs with guided training), per domain and pooled by DerSimonian-Laird random effects "
        "with a 95% CI: " + "; ".join(parts) + "."
    )


def blocks(study: Study, runs: list[RunSummary]) -> dict[str, str]:
    """Every generated block of one domain, by name (each a placeholder line while no run has finished)."""
    if not runs:
        names = ["runs", "final", "paired", *(f"intervals-{v}" for v in study.verdicts)]
        return {f"{study.key}/{n}": "*No run of this study has finished yet.*" for n in names}
    out = {f"{study.key}/runs": runs_table(study, runs), f"{study.key}/final": final_table(runs, study.verdicts)}
    out[f"{study.key}/paired"] = paired_table(runs, study.verdicts)
    for v in study.verdicts:
        out[f"{study.key}/intervals-{v}"] = intervals_table(study, runs, v)
    return out


# -- figures -----------------------------------------------------------------------------


def intervals_data(study: Study, runs: list[RunSummary], verdict: str) -> dict:
    """What Fig. 1 and Fig. 2 under ``verdict`` are drawn from: the interval edges, and per mode its runs and the
    bug counts of its policies in each interval."""
    read = [r.under(verdict) for r in runs]
    edges = reward_edges((x for r in read for x in r.rewards), study.intervals, study.reward_range)
    return {
        "edges": [float(e) for e in edges],
        "modes": {m: {"runs": len(g), "bugs": interval_bugs(g, edges)} for m, g in by_mode(read).items()},
    }


def fix_rate_data(study: Study, runs: list[RunSummary]) -> dict:
    """What the fix-rate figure is drawn from: per mode and verdict, each run's fix rate (runs without one left
    out)."""
    return {
        m: {v: [x for x in (fix_rate(r, v) for r in g) if math.isfinite(x)] for v in study.verdicts}
        for m, g in by_mode(runs).items()
    }


def figures(study: Study, runs: list[RunSummary]) -> dict[str, dict]:
    """The data of each figure of one domain, by the figure's file name without its suffix."""
    out = {f"{study.key}-{v}": intervals_data(study, runs, v) for v in study.verdicts}
    out[f"{study.key}-fix-rate"] = fix_rate_data(study, runs)
    return out


def plot_intervals(domain: str, verdict: str, data: dict, path: Path) -> None:
    """Fig. 1 (box plots of the bug counts per expected-reward interval, with every policy as a point) above
    Fig. 2 (policies per interval), the modes side by side (``intervals_data``)."""
    edges, modes = np.asarray(data["edges"]), data["modes"]
    fig = Figure(figsize=(8, 6.5))
    bugs_ax, count_ax = fig.subplots(2, 1, sharex=True)
    width = 0.8 / len(modes)
    rng = np.random.default_rng(0)  # jitter of the points only
    for k, (mode, m) in enumerate(modes.items()):
        cells = m["bugs"]
        x = np.arange(len(cells)) + (k - (len(modes) - 1) / 2) * width
        color = f"C{k}"
        filled = [j for j, c in enumerate(cells) if c]
        bugs_ax.boxplot(
            [cells[j] for j in filled],
            positions=x[filled],
            widths=width * 0.8,
            showfliers=False,
            boxprops={"color": color},
            medianprops={"color": color},
            whiskerprops={"color": color},
            capprops={"color": color},
        )
        for j in filled:
            bugs_ax.scatter(
                x[j] + rng.uniform(-width / 4, width / 4, len(cells[j])),
                cells[j],
                s=9,
                color=color,
                alpha=0.6,
                label=f"{mode} ({m['runs']} runs)" if j == filled[0] else None,
            )
        count_ax.bar(x, [len(c) for c in cells], width, color=color, label=mode)
    bugs_ax.set(ylabel=f"bugs per policy ({verdict})", title=f"{domain}: bugs per expected-reward interval")
    bugs_ax.legend()
    count_ax.set(ylabel="policies", xlabel="expected reward of the policy (greedy, from resets)")
    count_ax.set_xticks(np.arange(len(edges) - 1), interval_labels(edges), rotation=30, ha="right")
    fig.tight_layout()
    save(fig, path)


def plot_fix_rates(domain: str, verdicts: list[str], data: dict, path: Path) -> None:
    """Per verdict and mode, each run's fix rate (points) and their mean (bar) (``fix_rate_data``)."""
    fig = Figure(figsize=(2.5 + 2 * len(verdicts), 4))
    ax = fig.subplots()
    width = 0.8 / len(data)
    for k, (mode, by_verdict) in enumerate(data.items()):
        for i, v in enumerate(verdicts):
            rates = by_verdict[v]
            x = i + (k - (len(data) - 1) / 2) * width
            ax.bar(x, np.mean(rates) if rates else 0, width, color=f"C{k}", alpha=0.5, label=mode if i == 0 else None)
            ax.scatter([x] * len(rates), rates, color=f"C{k}", s=12)
    ax.set_xticks(range(len(verdicts)), verdicts)
    ax.set(ylim=(0, 1.05), ylabel="fix rate", title=f"{domain}: bug states the final policy no longer fails")
    ax.legend()
    fig.tight_layout()
    save(fig, path)


def save(fig: Figure, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110, metadata={"Software": None})  # no version stamp: stable bytes


def draw(study: Study, name: str, data: dict, folder: Path) -> None:
    """The figure ``name`` of ``study`` from its data, as ``folder/name.png``."""
    if name.endswith("-fix-rate"):
        plot_fix_rates(study.key, study.verdicts, data, folder / f"{name}.png")
    else:
        plot_intervals(study.key, name.removeprefix(f"{study.key}-"), data, folder / f"{name}.png")


# -- values stated in the prose ------------------------------------------------------------


def span(values: list[float], fmt: str = ".2f") -> str:
    """One value, or the lowest and highest of several (``140.0-156.7``); ``-`` for none."""
    values = [v for v in values if math.isfinite(v)]
    if not values:
        return "-"
    low, high = min(values), max(values)
    return f"{low:{fmt}}" if low == high else f"{low:{fmt}}-{high:{fmt}}"


def facts(study: Study, runs: list[RunSummary]) -> dict[str, str]:
    """The numbers RESULTS.md's prose may state, by name (``<!-- value: NAME -->...<!-- /value -->``), per mode:
    runs, final return (mean ± SD), final reset success (share of the last test's reset episodes), the final
    ordinary return, C's distinct / total states, the episodes and share of env steps started away from resets,
    the mean p*, and the policies tested; per domain, the tests, those in which the `return` and `return_solved`
    verdicts found different bug states, and per comparison (guided − standard, guided − control) the paired final
    bugs under the study's own verdict and the seeds in which guided has fewer (``k of n``)."""
    tests = [t for r in runs for t in r.bug_ids]
    differ = sum(set(t["return"]) != set(t["return_solved"]) for t in tests)
    out = {f"{study.key}/tests": str(len(tests)), f"{study.key}/return-differs-from-return_solved": str(differ)}
    verdict = study.verdicts[0]
    for other, by_q in paired_by_seed(runs, [verdict]).items():
        diffs = list(by_q[f"final bugs ({verdict})"].values())
        out[f"{study.key}/paired/guided-{other}/final-bugs"] = paired_comparison(diffs)
        out[f"{study.key}/paired/guided-{other}/fewer"] = fewer(diffs)
    for mode, group in by_mode(runs).items():
        k = f"{study.key}/{mode}"
        out[f"{k}/runs"] = str(len(group))
        out[f"{k}/final-return"] = mean_sd([r.rewards[-1] for r in group if r.rewards])
        out[f"{k}/final-success"] = span([100 * r.successes[-1] for r in group if r.successes], ".0f") + "%"
        out[f"{k}/ordinary-return"] = span([r.ordinary_return for r in group], ".1f")
        out[f"{k}/c"] = " / ".join(span([float(getattr(r, f)) for r in group], ".0f") for f in ("c_unique", "c_total"))
        out[f"{k}/start-episodes"] = span([float(r.bug_starts) for r in group], ".0f")
        out[f"{k}/start-share"] = span([100 * r.bug_start_steps / r.env_steps for r in group if r.env_steps], ".1f")
        out[f"{k}/p-star"] = span([r.p_star_mean for r in group], ".2f")
        out[f"{k}/policies"] = str(sum(len(r.rewards) for r in group))
    return out


# -- regenerate or check -----------------------------------------------------------------

VALUE = re.compile(r"<!-- value: (?P<name>[\w./-]+) -->(?P<body>.*?)<!-- /value -->")


def studies(results: Path) -> list[Path]:
    found = sorted(p.parent for p in results.glob("*/study.yaml"))
    if not found:
        raise PifuzzError(f"{results}: holds no <domain>/study.yaml")
    return found


def twice(names: list[str]) -> list[str]:
    return sorted({n for n in names if names.count(n) > 1})


def regenerate(results: Path, check: bool = False) -> list[str]:
    """Recompute every generated block, every value stated in the prose and every figure's data of
    ``results/RESULTS.md`` (and, unless ``check``, write them and draw the figures); returns what differs from
    the logs: blocks, values (``value NAME``) and figure data (``figures/NAME.json``), and names that are used
    twice or are not generated."""
    doc = results / "RESULTS.md"
    text = doc.read_text() if doc.exists() else ""
    found = [load_study(folder) for folder in studies(results)]
    if twice([study.key for study, _ in found]):
        raise PifuzzError(f"{results}: two studies named {twice([s.key for s, _ in found])}: give one a `name`")
    if twice([study.domain for study, _ in found if study.pooled]):
        several = twice([s.domain for s, _ in found if s.pooled])
        raise PifuzzError(f"{results}: more than one pooled study of {several}: set `pooled: false` on all but one")
    fresh: dict[str, str] = {"summary": summary_table(found), "pooled": pooled_line(found)}
    values: dict[str, str] = {}
    drawn: dict[str, tuple[Study, dict]] = {}
    for study, runs in found:
        fresh |= blocks(study, runs)
        values |= facts(study, runs)
        if runs:
            drawn |= {name: (study, data) for name, data in figures(study, runs).items()}
    blocks_in = [m["name"] for m in BLOCK.finditer(text)]
    values_in = [m["name"] for m in VALUE.finditer(text)]
    committed = {m["name"]: m["body"] for m in BLOCK.finditer(text)}
    stale = sorted(n for n in fresh if committed.get(n, "").strip() != fresh[n].strip())
    stale += [f"value {m['name']}" for m in VALUE.finditer(text) if values.get(m["name"], m["body"]) != m["body"]]
    stale += [f"figures/{n}.json" for n, (_, data) in drawn.items() if read_data(results, n) != canonical_json(data)]
    problems = [f"{n} (no such block is generated)" for n in sorted(set(committed) - set(fresh))]
    problems += [f"value {n} (no such value is generated)" for n in sorted(set(values_in) - set(values))]
    problems += [f"{n} (used twice)" for n in twice(blocks_in)]
    if not check:

        def put(m: re.Match) -> str:
            name = m["name"]
            return f"<!-- generated: {name} -->\n{fresh[name]}\n<!-- end -->" if name in fresh else m[0]

        def put_value(m: re.Match) -> str:
            name = m["name"]
            return f"<!-- value: {name} -->{values[name]}<!-- /value -->" if name in values else m[0]

        text = VALUE.sub(put_value, BLOCK.sub(put, text))
        missing = [n for n in fresh if n not in committed]
        if missing:
            text += "".join(f"\n<!-- generated: {n} -->\n{fresh[n]}\n<!-- end -->\n" for n in missing)
        write_text(doc, text)
        (results / "figures").mkdir(exist_ok=True)
        for name, (study, data) in drawn.items():
            write_text(results / "figures" / f"{name}.json", canonical_json(data))
            draw(study, name, data, results / "figures")
    return stale + problems


def canonical_json(data: dict) -> str:
    return json.dumps(data, indent=1, sort_keys=True) + "\n"


def read_data(results: Path, name: str) -> str | None:
    path = results / "figures" / f"{name}.json"
    return path.read_text() if path.exists() else None
