"""`pifuzz summary`: run rows, per-mode means, and the data of Fig. 1 and Fig. 2, against hand-computed values."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from pifuzz_rllib.cli import EXIT_BAD_INPUT, main
from pifuzz_rllib.core.config import load_config, to_yaml
from pifuzz_rllib.core.errors import PifuzzError
from pifuzz_rllib.io.results import TestRecord, write_log
from pifuzz_rllib.io.runs import TRAIN_KIND, TRAIN_SCHEMA, read_train_log, write_table, write_train_log
from pifuzz_rllib.report import outside, per_interval, reward_edges, run_folders, summarise


def test_policies_fall_into_half_open_intervals_and_the_last_holds_its_upper_edge():
    edges = np.array([0.0, 0.5, 1.0])
    policies, mean_bugs = per_interval([0.1, 0.5, 0.9, 1.0, math.nan], [2, 4, 6, 8, 100], edges)
    assert policies.tolist() == [1, 3]  # 0.5 opens the second interval; NaN (untested reward) is left out
    assert mean_bugs.tolist() == [2.0, 6.0]  # (4 + 6 + 8) / 3


def test_an_interval_without_policies_has_no_mean():
    policies, mean_bugs = per_interval([0.1], [3], np.array([0.0, 0.5, 1.0]))
    assert policies.tolist() == [1, 0] and mean_bugs[0] == 3 and math.isnan(mean_bugs[1])


def test_a_reward_range_fixes_the_edges_and_leaves_out_the_policies_outside_it():
    edges = reward_edges([-2442.0, 10.0, 200.0], 2, span=(0.0, 100.0))
    assert edges.tolist() == [0.0, 50.0, 100.0]
    rewards = [-2442.0, 0.0, 49.0, 50.0, 100.0, 100.5, math.nan]
    policies, mean_bugs = per_interval(rewards, [90, 1, 3, 5, 7, 50, 60], edges)
    assert policies.tolist() == [2, 2] and mean_bugs.tolist() == [2.0, 6.0]  # (1 + 3) / 2, (5 + 7) / 2
    assert outside(rewards, edges) == 2  # -2442 and 100.5; NaN is untested, not outside
    for bad in [(1.0, 1.0), (2.0, 1.0), (math.nan, 1.0), (-math.inf, 1.0)]:
        with pytest.raises(PifuzzError, match="--reward-range needs finite LOW < HIGH"):
            reward_edges([0.0], 2, span=bad)


def test_reward_edges_span_the_tested_rewards():
    assert reward_edges([-1.0, 3.0, math.nan, 1.0], 4).tolist() == [-1.0, 0.0, 1.0, 2.0, 3.0]
    assert reward_edges([2.0, 2.0], 1).tolist() == [1.5, 2.5]  # one reward: an interval around it
    with pytest.raises(PifuzzError, match="no tested policy"):
        reward_edges([math.nan], 3)


def write_run(
    folder: Path, mode: str, seed: int, tests: list[tuple[float, int]], config: str = "configs/dynamic-obstacles.yaml"
) -> None:
    """A run folder as GuidedTraining writes it: config, train log (naming its mode and seed) and test log."""
    run = load_config(config, seed=seed)
    domain = run.domain.build()
    folder.mkdir(parents=True)
    (folder / "config.yaml").write_text(to_yaml(run))
    rows = [
        {
            "iteration": i,
            "env_steps": 100 * i,
            "episode_return_mean": 0.5,
            "ordinary_return_mean": 0.25 * i,
            "returns": [],
            "window": [],
            "p_star": 0.0,
            "bug_starts": 3 * (mode == "guided"),
            "bug_start_steps": 20 * (mode == "guided"),
            "c_unique": i,
            "c_total": 2 * i,
            "test_submitted": -1,
            "tests_collected": [],
            "tests_in_flight": 0,
            "seconds": 1.5,
            "test_wait_seconds": 0.0,
        }
        for i in (1, 2)
    ]
    write_train_log(folder / "train-log.parquet", rows, domain, mode=mode, seed=str(seed))
    by_verdict = {"return": [], "return_solved": [], "outcome": []}
    write_log(
        folder / "test-log.parquet",
        domain,
        [
            TestRecord(
                k, k + 1, 100 * (k + 1), r, 0.5, b, list(range(b)), {**by_verdict, "return": list(range(b))}, 5, 0, 1.0
            )
            for k, (r, b) in enumerate(tests)
        ],
    )
    assert len(read_train_log(folder / "train-log.parquet", domain)) == 2


def test_a_run_folder_is_summarised_from_its_logs(tmp_path):
    write_run(tmp_path / "r", "guided", 3, [(0.5, 4), (0.75, 1)])
    s = summarise(tmp_path / "r")
    assert (s.domain, s.mode, s.seed, s.iterations, s.env_steps) == ("dynamic-obstacles", "guided", 3, 2, 200)
    assert (s.ordinary_return, s.bug_starts, s.c_unique, s.c_total, s.seconds) == (0.5, 6, 2, 4, 3.0)
    assert s.bug_start_steps == 40  # 20 in each of the 2 iterations
    assert (s.rewards, s.bugs) == ((0.5, 0.75), (4, 1))


def test_a_train_log_of_another_schema_version_is_refused(capsys, tmp_path):
    write_run(tmp_path / "r", "guided", 3, [(0.5, 4)])
    domain = load_config("configs/dynamic-obstacles.yaml").domain.build()
    log = tmp_path / "r" / "train-log.parquet"
    write_table(log, read_train_log(log, domain), TRAIN_SCHEMA, TRAIN_KIND, domain, version=1, mode="guided", seed="3")
    assert main(["summary", str(tmp_path / "r")]) == EXIT_BAD_INPUT
    assert "train-log schema version 1; this pifuzz reads version 2 or 3" in capsys.readouterr().err


def test_a_sweep_folder_stands_for_the_runs_inside_it(tmp_path):
    write_run(tmp_path / "sweep" / "standard-seed1", "standard", 1, [(0.5, 2)])
    write_run(tmp_path / "sweep" / "guided-seed1", "guided", 1, [(0.5, 2)])
    (tmp_path / "sweep" / "tune").mkdir()  # Tune's own folder is not a run
    assert [p.name for p in run_folders([tmp_path / "sweep"])] == ["guided-seed1", "standard-seed1"]
    with pytest.raises(PifuzzError, match="holds none"):
        run_folders([tmp_path / "sweep" / "tune"])


def test_summary_prints_a_row_per_run_and_the_mean_over_seeds_per_mode(capsys, tmp_path):
    write_run(tmp_path / "s" / "guided-seed0", "guided", 0, [(0.2, 6), (0.8, 2)])
    write_run(tmp_path / "s" / "guided-seed1", "guided", 1, [(0.4, 5), (0.6, 4)])
    write_run(tmp_path / "s" / "standard-seed0", "standard", 0, [(0.3, 7), (0.7, 9)])
    assert main(["summary", str(tmp_path / "s"), "--intervals", "2"]) == 0
    out = capsys.readouterr().out
    assert "| dynamic-obstacles | guided | 1 | 2 (200) | 0.50 | 0.60 | 6 (20%) | 2 / 4 | 5, 4 | 3 |" in out
    assert "| dynamic-obstacles | standard | 0 | 2 (200) | 0.50 | 0.70 | 0 (0%) | 2 / 4 | 7, 9 | 3 |" in out
    # guided: last-test rewards 0.8, 0.6; last-test bugs 2, 4; all tests' bugs 6, 2, 5, 4 (sample SD)
    assert "| guided | 2 | 0.50 ± 0.00 | 0.70 ± 0.14 | 3.00 ± 1.41 | 4.25 ± 1.71 |" in out
    assert "| standard | 1 | 0.50 | 0.70 | 9.00 | 8.00 ± 1.41 |" in out
    # Fig. 1 and Fig. 2 as a table: rewards span [0.2, 0.8]; guided 0.2, 0.4 (bugs 6, 5) | 0.6, 0.8 (4, 2)
    assert "| [0.2, 0.5) | 2 | 5.50 | 1 | 7.00 |" in out and "| [0.5, 0.8] | 2 | 3.00 | 1 | 9.00 |" in out
    assert "outside" not in out

    # A fixed range: guided 0.4, 0.6 (bugs 5, 4) | none; 0.2 and 0.8 outside. standard 0.3 (7) | none; 0.7 out.
    assert main(["summary", str(tmp_path / "s"), "--intervals", "2", "--reward-range", "0.25", "0.65"]) == 0
    out = capsys.readouterr().out
    assert "| [0.25, 0.45) | 1 | 5.00 | 1 | 7.00 |" in out and "| [0.45, 0.65] | 1 | 4.00 | 0 | - |" in out
    assert "| outside, left out | 2 | - | 1 | - |" in out


def test_the_figure_is_written_and_a_bad_request_keeps_what_was_on_disk(capsys, tmp_path):
    write_run(tmp_path / "a", "guided", 0, [(0.2, 6), (0.8, 2)])
    write_run(tmp_path / "b", "standard", 0, [(0.3, 7)])
    figure = tmp_path / "fig.png"
    assert main(["summary", str(tmp_path / "a"), str(tmp_path / "b"), "--figure", str(figure)]) == 0
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    write_run(tmp_path / "c", "guided", 0, [(0.0, 1)], config="configs/goto-object.yaml")
    before = figure.read_bytes()
    for argv, fragment in [
        ([str(tmp_path / "a"), str(tmp_path / "c")], "one domain"),
        ([str(tmp_path / "a"), "--intervals", "0"], "--intervals"),
        ([str(tmp_path / "a"), "--reward-range", "1", "0"], "--reward-range"),
        ([str(tmp_path / "nothing")], "not a run folder"),
    ]:
        capsys.readouterr()
        assert main(["summary", *argv, "--figure", str(figure)]) == EXIT_BAD_INPUT
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and fragment in err and "Traceback" not in err
    assert figure.read_bytes() == before


def test_runs_whose_tests_had_no_reset_episodes_get_their_rows_but_no_interval_table(capsys, tmp_path):
    write_run(tmp_path / "r", "guided", 0, [(math.nan, 3)])  # oracle.reset_episodes: 0 leaves the reward NaN
    assert main(["summary", str(tmp_path / "r")]) == 0
    out = capsys.readouterr().out
    assert "| dynamic-obstacles | guided | 0 |" in out and "| expected reward |" not in out
