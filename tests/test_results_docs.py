"""docs/results/: the bug-signal tables state what the committed JSON of benchmarks/bug_signal.py holds."""

from __future__ import annotations

import json
import math
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SIGNAL = ROOT / "results" / "bug-signal"
VERDICTS = ("return", "return_solved", "outcome")


def number(x: float, digits: int = 2) -> str:
    return f"{x:.{digits}f}".replace("-", "−")


def table(doc: Path, head: str) -> list[list[str]]:
    """The body rows (cells) of the first Markdown table in ``doc`` whose header starts with ``head``."""
    lines = doc.read_text().splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(head))
    rows = []
    for line in lines[start + 2 :]:
        if not line.startswith("|"):
            break
        rows.append([c.strip() for c in line.strip("|").split("|")])
    return rows


def signal(name: str) -> dict:
    return json.loads((SIGNAL / f"{name}.json").read_text())


def bugs_cells(row: dict) -> list[str]:
    """``return (doomed)``, ``return_solved``, ``outcome`` of one policy, as the tables write them."""
    return [f"{row['bugs']['return']} ({row['doomed']['return']})", str(row["bugs"]["return_solved"])] + [
        str(row["bugs"]["outcome"])
    ]


def rho(x: float) -> str:
    return "undefined (all 0)" if math.isnan(x) else number(x)


def test_the_lunar_lander_table_is_the_json_of_both_pools():
    full, guard = signal("lunar-lander-200"), signal("lunar-lander-guard")
    assert (full["pairs"], guard["pairs"]) == (200, 102)
    rows = table(ROOT / "docs" / "results" / "lunar-lander.md", "| policy | expected reward | reset success |")
    assert len(rows) == len(full["rows"]) == len(guard["rows"])
    for cells, a, b in zip(rows, full["rows"], guard["rows"]):
        rewards = {number(a["expected_reward"]), number(b["expected_reward"])}
        assert cells[1] in (" / ".join(sorted(rewards, reverse=True)), next(iter(rewards))), cells
        assert cells[2] == f"{a['reset_success']:.0%}" == f"{b['reset_success']:.0%}", cells
        assert cells[3:] == bugs_cells(a) + bugs_cells(b), cells


def test_the_lunar_lander_correlations_are_the_json_s():
    full, guard = signal("lunar-lander-200"), signal("lunar-lander-guard")
    rows = table(ROOT / "docs" / "results" / "lunar-lander.md", "| verdict | Spearman")
    for cells, v in zip(rows, VERDICTS):
        assert cells[0] == f"`{v}`"
        expected = [rho(full["correlations"]["checkpoints"][v]), rho(guard["correlations"]["checkpoints"][v])]
        assert cells[1:3] == expected and cells[3] == rho(guard["correlations"]["test_log"][v]), cells


def test_the_dynamic_obstacles_table_and_correlations_are_the_json_s():
    dyn = signal("dynamic-obstacles-100")
    doc = ROOT / "docs" / "results" / "dynamic-obstacles.md"
    rows = table(doc, "| policy | expected reward | reset success |")
    single, merged = rows[:-1], rows[-1]  # the last row joins the checkpoints with equal counts
    for cells, r in zip(single, dyn["rows"]):
        assert cells[1:] == [number(r["expected_reward"]), f"{r['reset_success']:.0%}", *bugs_cells(r)], cells
    rest = dyn["rows"][len(single) :]
    low, high = min(r["expected_reward"] for r in rest), max(r["expected_reward"] for r in rest)
    assert merged[1] == f"{number(low)}-{number(high)}" and len({tuple(bugs_cells(r)) for r in rest}) == 1
    assert merged[2:] == [f"{rest[0]['reset_success']:.0%}", *bugs_cells(rest[0])]
    for cells, v in zip(table(doc, "| verdict | Spearman"), VERDICTS):
        assert cells[1:] == [rho(dyn["correlations"]["checkpoints"][v]), rho(dyn["correlations"]["test_log"][v])]
