"""The committed comparison (results/): fix rates, finals and the tests between modes by hand, and RESULTS.md
regenerated from the run logs, which `pifuzz results --check` holds it to."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy import stats
from test_report import write_run

from pifuzz_rllib.cli import EXIT_BAD_INPUT, main
from pifuzz_rllib.core.config import load_config
from pifuzz_rllib.io.results import TestRecord, write_log
from pifuzz_rllib.report import summarise
from pifuzz_rllib.results import (
    comparison,
    final_table,
    fix_rate,
    load_study,
    mann_whitney,
    regenerate,
    summary_table,
    welch_ci,
)


def write_tests(folder, tests):
    """Replace a run's test log: ``tests`` are (expected reward, return bug ids, return_solved bug ids)."""
    domain = load_config(folder / "config.yaml").domain.build()
    records = [
        TestRecord(
            k,
            k + 1,
            100 * (k + 1),
            r,
            0.5,
            len(a),
            list(a),
            {"return": list(a), "return_solved": list(b), "outcome": []},
            5,
            0,
            1.0,
        )
        for k, (r, a, b) in enumerate(tests)
    ]
    write_log(folder / "test-log.parquet", domain, records)


def test_the_fix_rate_is_the_share_of_found_bugs_the_final_policy_no_longer_fails(tmp_path):
    write_run(tmp_path / "r", "guided", 0, [(0.1, 0)])
    write_tests(tmp_path / "r", [(0.1, [1, 2, 3], [1]), (0.5, [2, 4], []), (0.9, [4], [1])])
    run = summarise(tmp_path / "r")
    assert fix_rate(run, "return") == 3 / 4  # found {1, 2, 3, 4}; the final policy still fails 4
    assert fix_rate(run, "return_solved") == 0.0  # found {1}; still failed at the end
    assert math.isnan(fix_rate(run, "outcome"))  # nothing found


def test_welch_interval_and_u_test_against_scipys_own():
    a, b = [1.0, 2.0, 3.0, 5.0], [4.0, 6.0, 7.0, 8.0, 9.0]
    diff, low, high = welch_ci(a, b)
    ci = stats.ttest_ind(a, b, equal_var=False).confidence_interval(0.95)
    assert diff == pytest.approx(np.mean(a) - np.mean(b)) and (low, high) == pytest.approx((ci.low, ci.high))
    # U = 1 (only 5 > 4); of the C(9, 4) = 126 equally likely splits, U <= 1 in 2: p = 2 * 2 / 126
    assert mann_whitney(a, b) == pytest.approx(4 / 126)
    assert comparison([1.0], [2.0, 3.0]) == "-"


def study(tmp_path, tests_by_run):
    """A results folder with one lunar-lander study of the given runs."""
    folder = tmp_path / "results" / "lunar-lander"
    folder.mkdir(parents=True)
    runs = []
    for (mode, seed), tests in tests_by_run.items():
        name = f"{mode}-seed{seed}"
        write_run(folder / name, mode, seed, [(0.0, 0)], config="configs/lunar-lander.yaml")
        write_tests(folder / name, tests)
        runs.append(
            {
                "folder": name,
                "command": f"pifuzz train --config lunar-lander --mode {mode} --seed {seed}",
                "commit": "abc1234",
                "date": "2026-12-17",
                "wall_seconds": 60.0 * (seed + 1),
            }
        )
    (folder / "study.yaml").write_text(
        yaml.safe_dump(
            {
                "domain": "lunar-lander",
                "pool": "lunar.parquet",
                "pool_sha256": "0" * 64,
                "pool_command": "pifuzz fuzz",
                "machine": "2 cores",
                "verdicts": ["return", "return_solved"],
                "intervals": 2,
                "reward_range": [0.0, 1.0],
                "runs": runs,
            }
        )
    )
    return tmp_path / "results"


RUNS = {
    ("guided", 0): [(0.2, [1, 2], [1]), (0.8, [2], [])],
    ("guided", 1): [(0.4, [3], [3]), (1.0, [], [])],
    ("standard", 0): [(0.1, [1, 2, 3], [1, 2]), (0.6, [1, 2, 3], [2])],
    ("standard", 1): [(0.3, [4], []), (0.7, [4, 5], [5])],
}


def test_the_final_table_by_hand(tmp_path):
    _, runs = load_study(study(tmp_path, RUNS) / "lunar-lander")
    lines = final_table(runs, ["return", "return_solved"]).splitlines()
    # guided finals: return 0.8, 1.0; bugs 1, 0; fix rates 1/2, 1; return_solved: bugs 0, 0; fix rates 1, 1
    assert lines[2] == "| guided | 2 | 0.90 ± 0.14 | 0.50 ± 0.71 | 0.75 ± 0.35 | 0.00 ± 0.00 | 1.00 ± 0.00 |"
    # standard finals: return 0.6, 0.7; bugs 3, 2; fix rates 0, 0; return_solved: bugs 1, 1; fix 1/2, 0
    assert lines[3] == "| standard | 2 | 0.65 ± 0.07 | 2.50 ± 0.71 | 0.00 ± 0.00 | 1.00 ± 0.00 | 0.25 ± 0.35 |"
    assert lines[4].startswith("| guided − standard | | +0.25 [") and lines[4].count("(p = ") == 5


def test_results_md_is_regenerated_from_the_logs_and_checked_against_them(tmp_path, capsys):
    results = study(tmp_path, RUNS)
    (results / "RESULTS.md").write_text(
        "# Results\n\nProse stays.\n\n<!-- generated: lunar-lander/final -->\nold\n<!-- end -->\n"
    )
    assert regenerate(results, check=True) == [
        "lunar-lander/final",
        "lunar-lander/intervals-return",
        "lunar-lander/intervals-return_solved",
        "lunar-lander/runs",
        "summary",
        "figures/lunar-lander-return.json",  # the data of each figure, not yet written
        "figures/lunar-lander-return_solved.json",
        "figures/lunar-lander-fix-rate.json",
    ]
    assert regenerate(results) != []  # it was stale when written
    text = (results / "RESULTS.md").read_text()
    assert text.startswith("# Results\n\nProse stays.\n") and "| guided | 2 | 0.90 ± 0.14 |" in text
    assert {p.name for p in (results / "figures").iterdir()} == {
        f"lunar-lander-{name}.{suffix}"
        for name in ("return", "return_solved", "fix-rate")
        for suffix in ("png", "json")
    }
    assert regenerate(results, check=True) == []
    assert main(["results", str(results), "--check"]) == 0

    (results / "RESULTS.md").write_text(text.replace("| guided | 2 | 0.90 ± 0.14 |", "| guided | 2 | 0.95 ± 0.14 |"))
    capsys.readouterr()
    assert main(["results", str(results), "--check"]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "does not match its logs in: lunar-lander/final" in err


def test_a_study_whose_runs_are_of_another_domain_is_refused(tmp_path, capsys):
    results = study(tmp_path, {("guided", 0): RUNS[("guided", 0)]})
    path = results / "lunar-lander" / "study.yaml"
    path.write_text(path.read_text().replace("domain: lunar-lander", "domain: goto-object"))
    assert main(["results", str(results), "--check"]) == EXIT_BAD_INPUT
    assert "the runs are of ['lunar-lander'], not 'goto-object'" in capsys.readouterr().err


def test_the_committed_results_match_their_logs(capsys):
    """results/RESULTS.md's tables are what the committed run logs give: the write-up cannot drift from the data."""
    results = Path(__file__).resolve().parent.parent / "results"
    assert main(["results", str(results), "--check"]) == 0, capsys.readouterr().err
    assert "matches its logs" in capsys.readouterr().out


def test_guided_is_compared_with_control_too_and_the_summary_reads_each_arm(tmp_path):
    control = {("control", 0): [(0.2, [1], [1]), (0.5, [1, 2], [])], ("control", 1): [(0.3, [], []), (0.4, [6], [])]}
    results = study(tmp_path, {**RUNS, **control})
    study_, runs = load_study(results / "lunar-lander")
    lines = final_table(runs, ["return"]).splitlines()
    assert [line.split(" | ")[0] for line in lines[2:]] == [
        "| guided",
        "| standard",
        "| control",
        "| guided − standard",
        "| guided − control",
    ]
    # guided against control: final returns 0.8, 1.0 against 0.5, 0.4; final bugs 1, 0 against 2, 1
    assert lines[6].startswith("| guided − control | | +0.45 [") and "| -1.00 [" in lines[6]
    [row] = summary_table([(study_, runs)]).splitlines()[2:]
    cells = row.strip("| ").split(" | ")
    assert cells[:3] == ["lunar-lander", "return", "2 / 2 / 2"]  # standard / guided / control (none planned)
    assert cells[3:6] == ["0.65 ± 0.07", "0.90 ± 0.14", "0.45 ± 0.07"]  # final returns: 0.6, 0.7 / 0.8, 1.0 / 0.5, 0.4
    assert cells[6:9] == ["2.50 ± 0.71", "0.50 ± 0.71", "1.50 ± 0.71"]  # final return bugs: 3, 2 / 1, 0 / 2, 1


def test_a_planned_study_without_finished_runs_gets_placeholders(tmp_path):
    results = study(tmp_path, {})
    path = results / "lunar-lander" / "study.yaml"
    raw = yaml.safe_load(path.read_text())
    raw["plan"] = [{"folder": "guided-seed0", "mode": "guided", "seed": 0}]
    path.write_text(yaml.safe_dump(raw))
    regenerate(results)
    text = (results / "RESULTS.md").read_text()
    assert "| lunar-lander | return | 0 / 0 of 1 / 0 |" in text
    assert text.count("*No run of this study has finished yet.*") == 2 + len(raw["verdicts"])  # runs, final, intervals
    assert regenerate(results, check=True) == []


def test_every_value_in_the_prose_and_every_figure_s_data_is_held_to_the_logs(tmp_path, capsys):
    results = study(tmp_path, RUNS)
    (results / "RESULTS.md").write_text(
        "Guided reached <!-- value: lunar-lander/guided/final-return --><!-- /value --> over "
        "<!-- value: lunar-lander/guided/runs --><!-- /value --> seeds.\n"
    )
    regenerate(results)
    text = (results / "RESULTS.md").read_text()
    assert "Guided reached <!-- value: lunar-lander/guided/final-return -->0.90 ± 0.14<!-- /value --> over" in text
    assert "<!-- value: lunar-lander/guided/runs -->2<!-- /value -->" in text
    assert regenerate(results, check=True) == []

    def stale_after(edit) -> list[str]:
        before = {p: p.read_bytes() for p in [results / "RESULTS.md", *(results / "figures").glob("*.json")]}
        edit()
        try:
            return regenerate(results, check=True)
        finally:
            for p, data in before.items():
                p.write_bytes(data)

    doc = results / "RESULTS.md"
    value = "<!-- value: lunar-lander/guided/final-return -->0.90 ± 0.14<!-- /value -->"
    assert stale_after(lambda: doc.write_text(text.replace(value, value.replace("0.90", "0.95")))) == [
        "value lunar-lander/guided/final-return"
    ]
    assert stale_after(lambda: doc.write_text(text + "<!-- value: lunar-lander/guided/luck --><!-- /value -->\n")) == [
        "value lunar-lander/guided/luck (no such value is generated)"
    ]
    block = text[text.index("<!-- generated: lunar-lander/final -->") :]
    block = block[: block.index("<!-- end -->") + len("<!-- end -->")]
    assert stale_after(lambda: doc.write_text(text + "\n" + block + "\n")) == ["lunar-lander/final (used twice)"]
    data = results / "figures" / "lunar-lander-return.json"
    assert stale_after(lambda: data.write_text(data.read_text().replace("2", "3", 1))) == [
        "figures/lunar-lander-return.json"
    ]
    assert stale_after(lambda: data.unlink()) == ["figures/lunar-lander-return.json"]
