"""The committed comparison (results/): fix rates, finals and the tests between modes by hand, and RESULTS.md
regenerated from the run logs, which `pifuzz results --check` holds it to."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy import stats
from test_report import write_run

from pifuzz_rllib.cli import EXIT_BAD_INPUT, main
from pifuzz_rllib.core.config import load_config
from pifuzz_rllib.core.errors import PifuzzError
from pifuzz_rllib.io.results import TestRecord, write_log
from pifuzz_rllib.report import summarise
from pifuzz_rllib.results import (
    comparison,
    dersimonian_laird,
    fewer,
    final_table,
    fix_rate,
    hedges_g,
    load_study,
    mann_whitney,
    p_text,
    paired_ci,
    paired_comparison,
    paired_table,
    pooled_line,
    regenerate,
    runs_table,
    summary_table,
    welch_ci,
    wilcoxon_p,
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
        "lunar-lander/paired",
        "lunar-lander/runs",
        "pooled",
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
    assert text.count("*No run of this study has finished yet.*") == 3 + len(raw["verdicts"])  # runs, final, paired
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


# -- paired by seed ------------------------------------------------------------------------


def test_the_paired_interval_is_the_mean_difference_plus_or_minus_t_times_its_standard_error():
    # goto-object's guided − standard final bugs by seed: 10 − 20, 22 − 43, 28 − 40
    diffs = [-10.0, -21.0, -12.0]
    # mean −43/3; SD² = (4.33² + 6.67² + 2.33²) / 2 = 103/3, so SE = √(103/9); t(0.975, 2 dof) = 4.302652729911275
    half = 4.302652729911275 * math.sqrt(103 / 9)
    assert paired_ci(diffs) == pytest.approx((-43 / 3, -43 / 3 - half, -43 / 3 + half))
    ci = stats.ttest_1samp(diffs, 0.0).confidence_interval(0.95)
    assert paired_ci(diffs)[1:] == pytest.approx((ci.low, ci.high))
    assert paired_ci([-2.0, -2.0]) == (-2.0, -2.0, -2.0)  # no spread: the interval is the mean
    with pytest.raises(ValueError, match="at least 2"):
        paired_ci([-2.0])


def test_the_wilcoxon_p_by_hand():
    # 3 negative differences: W+ = 0; of the 2^3 equally likely sign patterns, 1 has W+ <= 0: p = 2 * 1/8
    assert wilcoxon_p([-10.0, -21.0, -12.0]) == pytest.approx(0.25)
    # ranks 1..5, the one negative has rank 2: W- = 2; subsets of {1..5} summing to <= 2: {}, {1}, {2}: p = 2 * 3/32
    assert wilcoxon_p([1.0, -2.0, 3.0, 4.0, 5.0]) == pytest.approx(6 / 32)
    assert wilcoxon_p([0.0, -1.0, -2.0]) == pytest.approx(2 * 1 / 4)  # the zero is dropped: 2 negative of 2
    assert wilcoxon_p([0.0, 0.0, 0.0]) == 1.0  # no difference at all
    assert math.isnan(wilcoxon_p([]))


def test_a_paired_cell_says_plainly_when_there_is_no_interval():
    assert paired_comparison([]) == "-"
    assert paired_comparison([-3.0]) == "-3.00 (1 seed: no CI)"
    assert paired_comparison([0.0, 0.0, 0.0]) == "+0.00 (all 3 seeds equal)"
    assert paired_comparison([-10.0, -21.0, -12.0]) == "-14.33 [-28.89, +0.22] (Wilcoxon p = 0.25, 3 seeds)"
    # ten seeds, all one way: the exact two-sided p is 2 / 2^10, given as such, not as 0.00
    assert paired_comparison([-float(k) for k in range(1, 11)]).endswith("(Wilcoxon p = 0.002, 10 seeds)")
    assert [p_text(p) for p in (0.5, 0.012, 0.0098, 0.0021, 0.0004)] == ["0.50", "0.01", "0.01", "0.002", "< 0.001"]
    assert fewer([-1.0, 0.0, 2.0, -3.0]) == "2 of 4"


def test_the_paired_table_by_hand_and_only_seeds_finished_in_both_arms(tmp_path):
    extra = {("guided", 2): [(0.5, [7], [])]}  # seed 2 has no standard run: it is not paired
    _, runs = load_study(study(tmp_path, {**RUNS, **extra}) / "lunar-lander")
    lines = paired_table(runs, ["return", "return_solved"]).splitlines()
    assert lines[0] == "| guided − | seed | final return | final bugs (return) | final bugs (return_solved) |"
    # final returns 0.8, 1.0 against 0.6, 0.7; return bugs 1, 0 against 3, 2; return_solved 0, 0 against 1, 1
    assert lines[2:4] == ["| standard | 0 | +0.20 | -2 | -1 |", "| standard | 1 | +0.30 | -2 | -1 |"]
    half = 12.706204736174707 * math.sqrt(0.005) / math.sqrt(2)  # t(0.975, 1 dof) · SD / √2, SD² = 0.005
    assert lines[4] == (
        f"| standard | mean [95% CI] | +0.25 [{0.25 - half:+.2f}, {0.25 + half:+.2f}] (Wilcoxon p = 0.50, 2 seeds) "
        "| -2.00 [-2.00, -2.00] (Wilcoxon p = 0.50, 2 seeds) | -1.00 [-1.00, -1.00] (Wilcoxon p = 0.50, 2 seeds) |"
    )
    assert len(lines) == 5  # no control arm: no guided − control rows


def test_a_seed_run_twice_in_one_arm_cannot_be_paired(tmp_path, capsys):
    results = study(tmp_path, RUNS)
    path = results / "lunar-lander" / "study.yaml"
    raw = yaml.safe_load(path.read_text())
    raw["runs"].append({**raw["runs"][0], "folder": "guided-seed0"})
    raw["runs"][0]["folder"] = "guided-seed0-again"
    (results / "lunar-lander" / "guided-seed0").rename(results / "lunar-lander" / "guided-seed0-again")
    write_run(results / "lunar-lander" / "guided-seed0", "guided", 0, [(0.0, 0)], config="configs/lunar-lander.yaml")
    write_tests(results / "lunar-lander" / "guided-seed0", RUNS[("guided", 0)])
    path.write_text(yaml.safe_dump(raw))
    assert main(["results", str(results), "--check"]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "guided has seed(s) [0] more than once; a paired comparison needs one run an arm and seed" in err


# -- across domains ------------------------------------------------------------------------


def test_hedges_g_by_hand_and_on_a_textbook_example():
    # goto-object's final bugs, guided [10, 22, 28] against standard [20, 43, 40]: means 20 and 103/3, SDs² 84 and
    # 469/3, pooled S² = (2 · 84 + 2 · 469/3) / 4 = 721/6; d = (20 − 103/3) / √(721/6); J = 1 − 3/(4 · 4 − 1) = 0.8
    d = (20 - 103 / 3) / math.sqrt(721 / 6)
    g, v = hedges_g([10.0, 22.0, 28.0], [20.0, 43.0, 40.0])
    assert g == pytest.approx(0.8 * d) and v == pytest.approx(0.8**2 * (6 / 9 + d**2 / 12))
    # Borenstein et al. (2009), ch. 4: means 103 and 100, SDs 5.5 and 4.5, n = 50 each: d = 0.5970, V_d = 0.0418,
    # J = 0.9923, g = 0.5924, V_g = 0.0411 (as samples that have those means and SDs)
    a = 103 + 5.5 * np.sqrt(49 / 50) * np.tile([1.0, -1.0], 25)
    b = 100 + 4.5 * np.sqrt(49 / 50) * np.tile([1.0, -1.0], 25)
    g, v = hedges_g(list(a), list(b))
    assert (round(g, 4), round(v, 4)) == (0.5924, 0.0411)
    assert all(math.isnan(x) for x in hedges_g([1.0], [2.0, 3.0]))  # an arm of one run
    assert all(math.isnan(x) for x in hedges_g([0.0, 0.0], [0.0, 0.0]))  # no spread to standardise by


def test_dersimonian_laird_matches_published_results_on_the_bcg_trials():
    """The 13 BCG vaccine trials (Colditz et al. 1994; metafor's dat.bcg: TB cases and non-cases, vaccinated then
    not), as log risk ratios: metafor's test against Stata's metan gives the DL estimate -0.7141 [-1.0644, -0.3638]
    (tests/testthat/test_misc_metan_vs_rma.uni_with_dat.bcg.r)."""
    trials = [
        (4, 119, 11, 128), (6, 300, 29, 274), (3, 228, 11, 209), (62, 13536, 248, 12619), (33, 5036, 47, 5761),
        (180, 1361, 372, 1079), (8, 2537, 10, 619), (505, 87886, 499, 87892), (29, 7470, 45, 7232),
        (17, 1699, 65, 1600), (186, 50448, 141, 27197), (5, 2493, 3, 2338), (27, 16886, 29, 17825),
    ]  # fmt: skip
    a, b, c, d = np.asarray(trials, float).T
    y = np.log(a / (a + b) / (c / (c + d)))
    v = 1 / a - 1 / (a + b) + 1 / c - 1 / (c + d)
    theta, low, high, tau2 = dersimonian_laird(list(y), list(v))
    assert (round(theta, 4), round(low, 4), round(high, 4)) == (-0.7141, -1.0644, -0.3638)
    assert round(tau2, 4) == 0.3088


def test_dersimonian_laird_by_hand():
    # two effects 0 and 1 of variance 1: Q = 1/2 < k − 1 = 1, so τ² = 0 and the pool is the fixed-effect one
    assert dersimonian_laird([0.0, 1.0], [1.0, 1.0]) == pytest.approx(
        (0.5, 0.5 - 1.959964 / math.sqrt(2), 0.5 + 1.959964 / math.sqrt(2), 0.0), abs=1e-6
    )
    # effects 0 and 4 of variance 1: Q = 8, C = 2 − 2/2 = 1, τ² = 8 − 1 = 7; weights 1/8 each: SE = 2
    assert dersimonian_laird([0.0, 4.0], [1.0, 1.0]) == pytest.approx((2.0, 2 - 1.959964 * 2, 2 + 1.959964 * 2, 7.0))
    # one domain: its own effect and interval
    assert dersimonian_laird([-1.0], [0.25]) == pytest.approx((-1.0, -1 - 1.959964 / 2, -1 + 1.959964 / 2, 0.0))


def test_the_pooled_line_by_hand(tmp_path):
    _, runs = load_study(study(tmp_path, RUNS) / "lunar-lander")
    study_, _ = load_study(tmp_path / "results" / "lunar-lander")
    line = pooled_line([(study_, runs)])
    # return bugs, guided [1, 0] against standard [3, 2]: S² = 0.5, d = −2/√0.5; J = 1 − 3/7; V = J² (1 + d²/8)
    d = -2 / math.sqrt(0.5)
    g, se = 4 / 7 * d, 4 / 7 * math.sqrt(1 + d**2 / 8)
    low, high = g - 1.959964 * se, g + 1.959964 * se
    assert (
        f"guided − standard **{g:+.2f} [{low:+.2f}, {high:+.2f}]** over 1 domain(s) "
        f"(lunar-lander {g:+.2f} (SE {se:.2f}); τ² = 0.00)" in line
    )
    assert "guided − control: no domain yet, left out (fewer than 2 runs an arm" in line  # no control runs


def test_a_resumed_or_reproduced_run_says_so_in_the_runs_table(tmp_path):
    results = study(tmp_path, RUNS)
    path = results / "lunar-lander" / "study.yaml"
    raw = yaml.safe_load(path.read_text())
    raw["runs"][0]["segments"] = 2
    raw["runs"][1]["reproductions"] = [
        {"commit": "def5678", "date": "2026-12-20", "wall_seconds": 30.0, "equal": True},
        {"commit": "9abcdef", "date": "2026-12-21", "wall_seconds": 30.0, "equal": False, "difference": "row 3"},
    ]
    path.write_text(yaml.safe_dump(raw))
    study_, runs = load_study(results / "lunar-lander")
    lines = runs_table(study_, runs).splitlines()
    assert lines[2].endswith("| abc1234 | resumed (2 segments) |")
    assert lines[3].endswith("| reproduced at def5678: equal; reproduced at 9abcdef: differs (row 3) |")
    assert lines[4].endswith("| abc1234 |  |")
    assert lines[-2].startswith("*resumed*: ") and "not of an uninterrupted one" in lines[-2]
    assert lines[-1].startswith("*reproduced*: ")


def second_study(results, name: str | None, pooled: bool) -> None:
    """A copy of ``results``' lunar-lander study in another folder, with its own ``name`` and ``pooled``."""
    import shutil

    shutil.copytree(results / "lunar-lander", results / "lunar-second")
    path = results / "lunar-second" / "study.yaml"
    raw = yaml.safe_load(path.read_text()) | {"pooled": pooled} | ({"name": name} if name else {})
    path.write_text(yaml.safe_dump(raw))


def test_a_second_study_of_a_domain_gets_its_own_blocks_and_values_by_its_name(tmp_path):
    results = study(tmp_path, RUNS)
    second_study(results, "lunar-second", pooled=False)
    regenerate(results)
    text = (results / "RESULTS.md").read_text()
    for key in ("lunar-lander", "lunar-second"):
        assert f"<!-- generated: {key}/final -->" in text
        assert (results / "figures" / f"{key}-return.png").exists()
    assert "| lunar-second | return | 2 / 2 / 0 |" in text
    assert "over 1 domain(s) (lunar-lander " in text  # the unpooled study stays out of the across-domains line
    assert regenerate(results, check=True) == []


@pytest.mark.parametrize(
    "name, pooled, says",
    [(None, False, "two studies named ['lunar-lander']"), ("lunar-second", True, "more than one pooled study")],
)
def test_two_studies_that_would_share_a_name_or_the_pooled_line_are_refused(tmp_path, name, pooled, says):
    results = study(tmp_path, RUNS)
    second_study(results, name, pooled)
    with pytest.raises(PifuzzError, match=re.escape(says)):
        regenerate(results)
