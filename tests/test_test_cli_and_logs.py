"""`pifuzz test`, oracle result files and the test log."""

from __future__ import annotations

from pathlib import Path

import pyarrow.parquet as pq
import pytest
import toy

from pifuzz_rllib.cli import EXIT_BAD_INPUT, main
from pifuzz_rllib.core import domains
from pifuzz_rllib.core.config import FuzzConfig
from pifuzz_rllib.core.errors import PifuzzError
from pifuzz_rllib.core.fuzzer import fuzz
from pifuzz_rllib.core.oracle import VERDICTS
from pifuzz_rllib.io.pool import write_pool
from pifuzz_rllib.io.results import TestRecord, read_log, write_log

GOTO_POLICIES = """
import numpy as np

def forward(obs):
    return 2

def done_at_once(obs):
    return 6

def out_of_range(obs):
    return 9

def crashes(obs):
    raise ValueError("no such layer")
"""


@pytest.fixture(scope="module")
def goto_pool(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("pool") / "goto.parquet"
    write_pool(path, fuzz(domains.get("goto-object"), FuzzConfig(pairs=10, ct=1.0, fmb=10), seed=0))
    return path


@pytest.fixture(scope="module")
def policies(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("policies") / "goto_policies.py"
    path.write_text(GOTO_POLICIES)
    return path


def run_test(capsys, pool, policy, out, *extra) -> tuple[int, str, str]:
    code = main(
        [
            "test",
            "--pool",
            str(pool),
            "--policy",
            policy,
            "--runs",
            "2",
            "--workers",
            "2",
            "--out",
            str(out),
            "--quiet",
            *extra,
        ]
    )
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_pifuzz_test_writes_one_row_per_pair_and_a_summary(ray_session, capsys, goto_pool, policies, tmp_path):
    out = tmp_path / "results.parquet"
    code, printed, _ = run_test(capsys, goto_pool, f"{policies}:forward", out, "--reset-episodes", "4")
    assert code == 0
    table = pq.read_table(out)
    assert table.num_rows == 10 and table.column("pair_id").to_pylist() == list(range(10))
    assert table.schema.metadata[b"pifuzz.kind"] == b"oracle-results"
    bugs = sum(table.column("bug").to_pylist())
    assert printed.startswith(f"10 pairs, {bugs} bugs (return verdict), ") and "env steps/s" in printed
    assert "expected reward" in printed
    rows = table.to_pylist()
    for row in rows:
        assert len(row["returns"]) == len(row["returns_relaxed"]) == len(row["seeds"]) == row["runs"] <= 2
        assert len(row["outcomes"]) == len(row["outcomes_relaxed"]) == row["runs"]
        assert row["bug"] == row["bug_return"]
    lines = printed.splitlines()
    by_verdict = {v: sum(r[f"bug_{v}"] for r in rows) for v in ("return", "return_solved", "outcome")}
    assert lines[1] == "bugs by verdict: " + ", ".join(f"{v} {n}" for v, n in by_verdict.items())
    from_s = [o for r in rows for o in r["outcomes"]]
    assert lines[2] == "runs from s: " + ", ".join(f"{from_s.count(o)} {o}" for o in ("success", "failure", "timeout"))
    assert lines[3].startswith("runs from s': ") and lines[4].startswith("episodes from resets: ")


@pytest.fixture(scope="module")
def disagreeing_pool(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("pool") / "disagreeing.parquet"
    write_pool(path, toy.disagreeing_pool())
    return path


@pytest.mark.parametrize("verdict", ["return_solved", "outcome"])  # the non-default ones; test_oracle has all
def test_the_verdict_flag_chooses_the_verdict_that_counts(ray_session, capsys, disagreeing_pool, tmp_path, verdict):
    out = tmp_path / "results.parquet"
    code, printed, _ = run_test(capsys, disagreeing_pool, "toy:descend", out, "--verdict", verdict, "--workers", "1")
    bugs = toy.DISAGREEING_BUGS
    assert code == 0 and printed.startswith(f"4 pairs, {len(bugs[verdict])} bugs ({verdict} verdict), ")
    assert printed.splitlines()[1] == "bugs by verdict: " + ", ".join(f"{v} {len(ids)}" for v, ids in bugs.items())
    rows = pq.read_table(out).to_pylist()
    assert [r["pair_id"] for r in rows if r["bug"]] == bugs[verdict]
    assert {v: [r["pair_id"] for r in rows if r[f"bug_{v}"]] for v in VERDICTS} == bugs


@pytest.mark.parametrize(
    "policy, fragment",
    [
        ("out_of_range", "policy action 9 is outside the action space Discrete(7) (actions 0 to 6)"),
        ("crashes", "raised ValueError: no such layer"),
    ],
)
def test_a_bad_policy_is_named_in_one_line(ray_session, capsys, goto_pool, policies, tmp_path, policy, fragment):
    code, _, err = run_test(capsys, goto_pool, f"{policies}:{policy}", tmp_path / "r.parquet")
    assert code == EXIT_BAD_INPUT
    assert len(err.strip().splitlines()) == 1 and fragment in err and f"{policies}:{policy}" in err
    assert not (tmp_path / "r.parquet").exists()


def test_a_missing_checkpoint_is_named(ray_session, capsys, goto_pool, tmp_path):
    code, _, err = run_test(capsys, goto_pool, str(tmp_path / "no-checkpoint"), tmp_path / "r.parquet")
    assert code == EXIT_BAD_INPUT and "no-checkpoint: checkpoint not found" in err


def test_zero_runs_is_refused(capsys, goto_pool, policies, tmp_path):
    code = main(
        [
            "test",
            "--pool",
            str(goto_pool),
            "--policy",
            f"{policies}:forward",
            "--runs",
            "0",
            "--out",
            str(tmp_path / "r.parquet"),
        ]
    )
    assert code == EXIT_BAD_INPUT
    assert "--runs: Input should be greater than or equal to 1 (got 0)" in capsys.readouterr().err


# -- the test log ---------------------------------------------------------------------


def record(test: int) -> TestRecord:
    return TestRecord(
        test=test,
        iteration=10 * test,
        env_steps=4000 * test,
        expected_reward=1.5,
        reset_success=0.25,
        bugs=2,
        bug_pair_ids=[3, 8],
        bug_pair_ids_by_verdict={"return": [3, 8], "return_solved": [8], "outcome": []},
        runs=40,
        oracle_env_steps=900,
        wall_time=2.5,
    )


def test_records_read_back_from_the_log_in_order(tmp_path):
    d, log = domains.get("goto-object"), tmp_path / "tests.parquet"
    write_log(log, d, [record(k) for k in range(3)])
    assert read_log(log, d) == [record(0), record(1), record(2)]
    assert pq.read_table(log).schema.metadata[b"pifuzz.kind"] == b"test-log"


def test_a_log_of_another_domain_is_refused(tmp_path):
    log = tmp_path / "tests.parquet"
    write_log(log, domains.get("goto-object"), [record(0)])
    with pytest.raises(PifuzzError, match="test-log of domain 'goto-object'"):
        read_log(log, domains.get("lunar-lander"))


def test_the_readme_job_tests_the_lander_heuristic(ray_session, capsys, tmp_path):
    pool = tmp_path / "lunar.parquet"
    write_pool(pool, fuzz(domains.get("lunar-lander"), FuzzConfig(pairs=6, ct=0.65, fmb=25), seed=0))
    code, printed, _ = run_test(capsys, pool, "pifuzz_rllib.examples.heuristics:lunar_lander", tmp_path / "r.parquet")
    assert code == 0 and printed.startswith("6 pairs, ")


def test_a_pool_with_non_default_options_is_tested_without_a_config(ray_session, capsys, policies, tmp_path):
    pool = tmp_path / "goto8.parquet"
    write_pool(pool, fuzz(domains.get("goto-object", size=8), FuzzConfig(pairs=4, ct=1.0, fmb=10), seed=0))
    code, printed, _ = run_test(capsys, pool, f"{policies}:forward", tmp_path / "r.parquet")
    assert code == 0 and printed.startswith("4 pairs, ")


def test_a_pool_that_does_not_match_the_given_config_is_refused(capsys, goto_pool, policies, tmp_path):
    config = Path(__file__).resolve().parent.parent / "configs" / "lunar-lander.yaml"
    code, _, err = run_test(capsys, goto_pool, f"{policies}:forward", tmp_path / "r.parquet", "--config", str(config))
    assert code == EXIT_BAD_INPUT and "pair-pool of domain 'goto-object'" in err
