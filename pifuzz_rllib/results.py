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


class StudyRun(pydantic.BaseModel):
    """A finished run, as ``pifuzz study run`` records it."""

    model_config = pydantic.ConfigDict(extra="forbid")
    folder: str  # relative to the domain's folder
    command: str
    commit: str  # the code's commits, one per segment if they differ (a run resumed on newer code)
    date: str
    wall_seconds: float  # summed over the run's segments (starts and resumes)
    load: tuple[float, float] | None = None  # the machine's 1-minute load average while it ran: lowest, highest
    segments: int = 1  # starts and resumes it took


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
    """``results/<domain>/study.yaml``."""

    model_config = pydantic.ConfigDict(extra="forbid")
    domain: str
    pool: str  # the pool's file, beside study.yaml
    pool_sha256: str
    pool_command: str
    machine: str
    verdicts: list[str]  # the readings of the figures and tables, the run's own verdict first
    intervals: int = 5
    reward_range: tuple[float, float] | None = None
    plan: list[PlannedRun] = pydantic.Field(default_factory=list)
    runs: list[StudyRun] = pydantic.Field(default_factory=list)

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


def comparison(guided: list[float], standard: list[float]) -> str:
    """``difference [CI] (U test p)`` of guided − standard, or ``-`` with fewer than 2 runs in a mode."""
    if len(guided) < 2 or len(standard) < 2:
        return "-"
    diff, low, high = welch_ci(guided, standard)
    return f"{diff:+.2f} [{low:+.2f}, {high:+.2f}] (p = {mann_whitney(guided, standard):.2f})"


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


def runs_table(study: Study, runs: list[RunSummary]) -> str:
    """One row per run: seed, budget (iterations, env steps, wall time and the machine's load while it ran),
    final return and bugs under each reading."""
    head = (
        "| mode | seed | iterations (env steps) | wall s | load | final return | "
        + " | ".join(f"final bugs ({v})" for v in study.verdicts)
        + " | commit |"
    )
    lines = [head, "|---" * (7 + len(study.verdicts)) + "|"]
    for meta, r in zip(study.runs, runs):
        bugs = " | ".join(str(final(r, v)[1]) for v in study.verdicts)
        load = "-" if meta.load is None else f"{meta.load[0]:.1f}-{meta.load[1]:.1f}"
        lines.append(
            f"| {r.mode} | {r.seed} | {r.iterations} ({r.env_steps}) | {meta.wall_seconds:.0f} | {load} "
            f"| {final(r, study.verdicts[0])[0]:.2f} | {bugs} | {meta.commit} |"
        )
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
    and final bugs per arm (mean ± SD), and guided − standard and guided − control of the final bugs."""
    arms = ("standard", "guided", "control")
    head = ["domain", "verdict", "runs (s / g / c)"]
    head += [f"final return: {a}" for a in arms] + [f"final bugs: {a}" for a in arms]
    head += ["final bugs: guided − standard", "final bugs: guided − control"]
    lines = ["| " + " | ".join(head) + " |", "|---" * len(head) + "|"]
    for study, runs in found:
        verdict = study.verdicts[0]
        groups = by_mode(runs)
        returns = {a: [final(r, verdict)[0] for r in groups.get(a, [])] for a in arms}
        bugs = {a: [float(final(r, verdict)[1]) for r in groups.get(a, [])] for a in arms}
        planned = {a: sum(p.mode == a for p in study.plan) for a in arms}
        counts = " / ".join(f"{len(groups.get(a, []))}" + (f" of {planned[a]}" if planned[a] else "") for a in arms)
        cells = [study.domain, verdict, counts]
        cells += [mean_sd(returns[a]) for a in arms] + [mean_sd(bugs[a]) for a in arms]
        cells += [comparison(bugs["guided"], bugs[a]) for a in ("standard", "control")]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def blocks(study: Study, runs: list[RunSummary]) -> dict[str, str]:
    """Every generated block of one domain, by name (each a placeholder line while no run has finished)."""
    if not runs:
        names = ["runs", "final", *(f"intervals-{v}" for v in study.verdicts)]
        return {f"{study.domain}/{n}": "*No run of this study has finished yet.*" for n in names}
    out = {f"{study.domain}/runs": runs_table(study, runs), f"{study.domain}/final": final_table(runs, study.verdicts)}
    for v in study.verdicts:
        out[f"{study.domain}/intervals-{v}"] = intervals_table(study, runs, v)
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
    out = {f"{study.domain}-{v}": intervals_data(study, runs, v) for v in study.verdicts}
    out[f"{study.domain}-fix-rate"] = fix_rate_data(study, runs)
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
        plot_fix_rates(study.domain, study.verdicts, data, folder / f"{name}.png")
    else:
        plot_intervals(study.domain, name.removeprefix(f"{study.domain}-"), data, folder / f"{name}.png")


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
    the mean p*, and the policies tested; per domain, the tests, and those in which the `return` and
    `return_solved` verdicts found different bug states."""
    tests = [t for r in runs for t in r.bug_ids]
    differ = sum(set(t["return"]) != set(t["return_solved"]) for t in tests)
    out = {f"{study.domain}/tests": str(len(tests)), f"{study.domain}/return-differs-from-return_solved": str(differ)}
    for mode, group in by_mode(runs).items():
        k = f"{study.domain}/{mode}"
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
    fresh: dict[str, str] = {"summary": summary_table(found)}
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
