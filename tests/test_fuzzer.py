"""π-fuzz's fuzzer: novelty threshold, dropped candidates, determinism, policy mutations."""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
from pathlib import Path
from typing import ClassVar

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import toy

from pifuzz_rllib.core import domains, fuzzer
from pifuzz_rllib.core.config import FuzzConfig
from pifuzz_rllib.core.domains import lunar_lander as lunar
from pifuzz_rllib.core.fuzzer import FuzzStalled, Search, filter_pool, fuzz, novelty
from pifuzz_rllib.io.pool import to_table

SMALL = FuzzConfig(pairs=40, ct=1.0, fmb=10)


@pytest.fixture(scope="module")
def goto():
    return domains.get("goto-object")


def test_novelty_is_the_distance_to_the_nearest_pool_observation():
    pool = np.array([[0.0, 0.0], [3.0, 4.0], [1.0, 1.0]])
    assert novelty(np.array([3.0, 0.0]), pool) == pytest.approx(np.sqrt(5.0))
    assert novelty(np.array([3.0, 4.0]), pool) == 0.0


def test_the_same_seed_gives_an_identical_pool(goto):
    a, b = to_table(fuzz(goto, SMALL, seed=3)), to_table(fuzz(goto, SMALL, seed=3))
    assert a.equals(b) and a.schema.metadata == b.schema.metadata


def test_another_seed_gives_another_pool(goto):
    assert not to_table(fuzz(goto, SMALL, seed=3)).equals(to_table(fuzz(goto, SMALL, seed=4)))


def test_every_kept_state_is_farther_than_ct_from_all_earlier_ones(goto):
    pool = fuzz(goto, SMALL, seed=5)
    assert len(pool) == SMALL.pairs
    for i in range(1, len(pool)):
        assert novelty(pool.obs[i].astype(np.float64), pool.obs[:i].astype(np.float64)) > SMALL.ct


def test_pairs_are_relaxations_of_the_kept_states(goto):
    pool = fuzz(goto, SMALL, seed=6)
    rng_free = [{k: v for k, v in s.items() if k != "grid"} for s in pool.s]
    assert rng_free == [{k: v for k, v in s.items() if k != "grid"} for s in pool.s_relaxed]
    assert all(not np.array_equal(a["grid"], b["grid"]) for a, b in zip(pool.s, pool.s_relaxed))


def test_the_observation_stored_is_the_one_at_the_kept_state(goto):
    pool = fuzz(goto, SMALL, seed=7)
    env = goto.make_env()
    for obs, s in zip(pool.obs, pool.s):
        assert np.array_equal(goto.restore(env, s), obs)


def test_candidates_whose_episode_ended_are_dropped_and_counted(goto):
    pool = fuzz(goto, SMALL, seed=8)
    c = pool.fuzz["counters"]
    assert c["ended"] > 0
    assert c["iterations"] == SMALL.pairs + c["ended"] + c["not_novel"] + c["not_relaxable"]
    assert c["guarded"] == c["not_solvable"] == 0  # neither filter was asked for


def test_policy_actions_are_used_with_probability_p_policy(goto):
    calls = []

    def policy(obs):
        calls.append(obs)
        return 2  # forward

    always = FuzzConfig(pairs=10, ct=1.0, fmb=10, p_policy=1.0)
    pool = fuzz(goto, always, seed=9, policy=policy)
    assert len(calls) == pool.fuzz["counters"]["env_steps"]
    never = FuzzConfig(pairs=10, ct=1.0, fmb=10, p_policy=0.0)
    calls.clear()
    fuzz(goto, never, seed=9, policy=policy)
    assert calls == []


def test_solvable_by_keeps_only_states_the_reference_policy_solves():
    # odd_trap reaches the goal from every even cell and from no odd one
    settings = FuzzConfig(pairs=6, ct=0.5, fmb=4, solvable_by="toy:odd_trap", solvable_runs=2)
    pool = fuzz(toy.Line(), settings, seed=1, reference=toy.odd_trap)
    assert len(pool) == 6 and all(int(s["x"]) % 2 == 0 for s in pool.s)
    c = pool.fuzz["counters"]
    assert c["not_solvable"] > 0 and c["solvable_env_steps"] > 0
    assert c["iterations"] == 6 + c["ended"] + c["not_novel"] + c["not_relaxable"] + c["not_solvable"]
    everything = fuzz(toy.Line(), settings.model_copy(update={"solvable_by": None}), seed=1)
    assert any(int(s["x"]) % 2 for s in everything.s)  # without the filter, odd cells are kept too


def test_filtering_a_pool_afterwards_keeps_exactly_the_pairs_the_filter_keeps_while_fuzzing():
    settings = FuzzConfig(pairs=4, ct=0.5, fmb=4, solvable_by="toy:odd_trap", solvable_runs=2)
    during = fuzz(toy.Line(), settings, seed=1, reference=toy.odd_trap)
    unfiltered = fuzz(toy.Line(), settings.model_copy(update={"pairs": 20, "solvable_by": None}), seed=1)
    after = filter_pool(unfiltered, settings, toy.odd_trap)
    assert after.s[:4] == during.s and after.s_relaxed[:4] == during.s_relaxed
    assert after.fuzz["filtered"]["not_solvable"] == 20 - len(after) > 0
    lunar_lander = domains.get("lunar-lander")
    guarded = FuzzConfig(pairs=4, ct=0.2, fmb=40, p_seed=0.9, guard=True)
    during = fuzz(lunar_lander, guarded, seed=2)
    after = filter_pool(fuzz(lunar_lander, guarded.model_copy(update={"pairs": 12, "guard": False}), seed=2), guarded)
    assert len(after) >= 4 and [s["actions"] for s in after.s[:4]] == [s["actions"] for s in during.s]


@dataclasses.dataclass(frozen=True)
class SureLineAllRuns(toy.SureLine):
    """The sure line, taken for a domain whose runs differ: the check does all its runs."""

    random_after_restore: ClassVar[bool] = True


def test_solvable_by_checks_once_where_the_runs_repeat_with_the_same_pool():
    settings = FuzzConfig(pairs=5, ct=0.5, fmb=4, solvable_by="toy:odd_trap", solvable_runs=3)
    once = fuzz(toy.SureLine(), settings, seed=1, reference=toy.odd_trap)
    every = fuzz(SureLineAllRuns(), settings, seed=1, reference=toy.odd_trap)
    assert once.s == every.s and once.s_relaxed == every.s_relaxed
    a, b = once.fuzz["counters"], every.fuzz["counters"]
    assert a["not_solvable"] == b["not_solvable"] > 0
    assert a["solvable_env_steps"] < b["solvable_env_steps"]  # a state it fails from: one episode, not three


def test_solvable_by_needs_its_reference_policy():
    with pytest.raises(domains.PifuzzError, match="solvable_by"):
        fuzz(toy.Line(), FuzzConfig(pairs=1, ct=0.5, fmb=4, solvable_by="toy:odd_trap"), seed=1)


def test_the_lunar_guard_keeps_only_landers_at_least_h_over_6_above_the_pad():
    d = domains.get("lunar-lander")
    settings = FuzzConfig(pairs=12, ct=0.2, fmb=40, p_seed=0.9, guard=True)  # walks deep enough to fall low
    pool = fuzz(d, settings, seed=2)
    env = d.make_env()
    heights = []
    for s in pool.s:
        d.restore(env, s)
        heights.append(env.unwrapped.lander.position.y - env.unwrapped.helipad_y)
    assert min(heights) >= lunar.H / 6 and pool.fuzz["counters"]["guarded"] > 0
    unguarded = fuzz(d, settings.model_copy(update={"guard": False}), seed=2)
    low = []
    for s in unguarded.s:
        d.restore(env, s)
        low.append(env.unwrapped.lander.position.y - env.unwrapped.helipad_y < lunar.H / 6)
    assert any(low)


def test_a_guard_on_a_domain_without_one_is_refused():
    from pifuzz_rllib.core.config import load_config

    with pytest.raises(domains.PifuzzError, match="fuzz.guard: domain 'goto-object' has no π-fuzz guard"):
        load_config(Path(__file__).resolve().parent.parent / "configs" / "goto-object.yaml", **{"fuzz.guard": True})


def test_an_unreachable_ct_stops_with_a_clear_error(goto):
    with pytest.raises(FuzzStalled, match="found 0 of 5 pairs.*lower fuzz.ct"):
        fuzz(goto, FuzzConfig(pairs=5, ct=1e9, fmb=10, stall_iterations=20), seed=0)


def test_a_stalled_fuzz_keeps_the_pairs_it_found():
    # the corridor's observation is x alone: about 40 cells can be reached, so 100 pairs never come
    from domain_plugins import Corridor

    with pytest.raises(FuzzStalled, match=r"found (\d+) of 100 pairs, then none in \d+ candidates") as e:
        fuzz(Corridor(), FuzzConfig(pairs=100, ct=0.5, fmb=3, stall_iterations=300), seed=0)
    partial = e.value.partial
    assert 0 < len(partial) < 100 and partial.fuzz["ended_by"] == "stall"
    assert f"found {len(partial)} of 100" in str(e.value)


def test_when_pairs_stop_coming_the_fuzz_says_why_naming_ct(goto, monkeypatch):
    monkeypatch.setattr(fuzzer, "NOTICE_S", 0.0)
    lines = []
    with pytest.raises(FuzzStalled):
        fuzz(goto, FuzzConfig(pairs=5, ct=1e9, fmb=3, stall_iterations=300), seed=0, notice=lines.append)
    assert len(lines) == 1  # once, until the next pair
    assert lines[0].startswith("no new pair in the last 100 candidates, ")
    assert "all candidates: 61% not novel, 39% ended during the mutation" in lines[0]  # the most common first
    assert "CT=1000000000.0 may be too large for goto-object (lower fuzz.ct)" in lines[0]


def test_when_pairs_come_too_slowly_for_the_pool_the_fuzz_says_so_naming_ct(goto, monkeypatch):
    monkeypatch.setattr(fuzzer, "NOTICE_S", 0.2)
    monkeypatch.setattr(fuzzer, "SLOW_S", 0.5)  # below the time budget left: the budget ends it later
    lines = []
    fuzz(goto, FuzzConfig(pairs=10**6, ct=3.0, fmb=10, seconds=1.5), seed=0, notice=lines.append)
    slow = [line for line in lines if line.startswith("pairs come slowly: ")]
    assert len(slow) == 1 and " h (" in slow[0] and "pairs so far; all candidates: " in slow[0]
    assert "CT=3.0" in slow[0]


def test_a_time_budget_ends_the_fuzz_with_the_pairs_found_so_far(goto):
    pool = fuzz(goto, FuzzConfig(pairs=10**6, ct=0.0, fmb=3, seconds=0.5), seed=0)
    assert 0 < len(pool) < 10**6 and pool.fuzz["ended_by"] == "seconds"
    assert len(pool.obs) == len(pool.s) == len(pool.s_relaxed)


def test_the_default_stall_limit_is_reached_within_a_minute_or_two_on_a_cheap_domain():
    # the MountainCar at CT 0.05 ran on for more than 10 minutes at 500,000 candidates
    assert FuzzConfig.model_fields["stall_iterations"].default <= 100_000


def test_the_solvable_search_mutates_only_the_states_that_passed_the_filter():
    settings = FuzzConfig(pairs=6, ct=0.5, fmb=4, solvable_by="toy:odd_trap", solvable_runs=2, search="solvable")
    search = Search(toy.Line(), settings, seed=1, reference=toy.odd_trap)
    found = search.run(300)
    assert search.seeds == [search.novel.states[0]] + [f.s for f in found]
    assert search.counters.not_solvable > 0 and search.novel.size > len(search.seeds)  # CT's pool: every novel state
    assert all(int(s["x"]) % 2 == 0 for s in search.seeds[1:])
    a, b = (to_table(fuzz(toy.Line(), settings, seed=1, reference=toy.odd_trap)) for _ in range(2))
    assert a.equals(b)
    plain = fuzz(toy.Line(), settings.model_copy(update={"search": "plain"}), seed=1, reference=toy.odd_trap)
    assert not to_table(plain).equals(a)


def test_the_solvable_search_walks_up_to_solvable_fmb_with_the_reference_policy_taking_p_reference():
    calls = []

    def reference(obs):
        calls.append(len(obs))
        return toy.odd_trap(obs)

    settings = FuzzConfig(
        pairs=4, ct=0.5, fmb=2, solvable_fmb=6, p_reference=1.0, solvable_by="r", solvable_runs=2, search="solvable"
    )
    search = Search(toy.Line(), settings, seed=1, reference=reference)
    search.run(50)
    c = search.counters
    assert sum(calls) == c.env_steps + c.solvable_env_steps  # every move and every step of the check
    assert c.env_steps > c.iterations  # walks longer than fmb's single action
    calls.clear()
    plain = Search(toy.Line(), settings.model_copy(update={"search": "plain"}), seed=1, reference=reference)
    plain.run(50)
    assert sum(calls) == plain.counters.solvable_env_steps and plain.counters.env_steps == plain.counters.iterations


def test_the_solvable_search_needs_solvable_by():
    with pytest.raises(ValueError, match="fuzz.search: solvable searches from the states a policy solves"):
        FuzzConfig(pairs=1, ct=0.5, fmb=4, search="solvable")


def test_pool_table_has_one_row_per_pair(goto):
    table = to_table(fuzz(goto, SMALL, seed=10))
    assert table.num_rows == SMALL.pairs
    assert table.column("pair_id").to_pylist() == list(range(SMALL.pairs))
    assert table.schema.field("s").type == goto.state_type == table.schema.field("s_relaxed").type
    assert table.schema.field("obs").type == pa.list_(pa.float32())


def test_the_same_seed_gives_an_identical_pool_in_another_process(tmp_path):
    # highway-env rebuilds its action space (with a fresh, unseeded RNG) at every reset.
    config = Path(__file__).resolve().parent.parent / "configs" / "intersection.yaml"
    for run in ("a", "b"):
        subprocess.run(
            [
                sys.executable,
                "-m",
                "pifuzz_rllib.cli",
                "fuzz",
                "--config",
                str(config),
                "--pairs",
                "4",
                "--out",
                str(tmp_path / f"{run}.parquet"),
                "--quiet",
            ],
            check=True,
            capture_output=True,
            env={**os.environ, "PYTHONHASHSEED": {"a": "1", "b": "2"}[run]},
        )
    assert pq.read_table(tmp_path / "a.parquet").equals(pq.read_table(tmp_path / "b.parquet"))
