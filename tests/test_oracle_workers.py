"""The oracle on Ray workers: same verdicts on any number of workers, asynchronous, fault tolerant."""

from __future__ import annotations

import time

import numpy as np
import pytest
import toy

from pifuzz_rllib.core import domains
from pifuzz_rllib.core.config import FuzzConfig
from pifuzz_rllib.core.errors import PifuzzError
from pifuzz_rllib.core.fuzzer import Pool, fuzz
from pifuzz_rllib.core.oracle import OracleSettings
from pifuzz_rllib.distributed.oracle_workers import Oracle

SETTINGS = OracleSettings(runs=3, seed=1, batch=8)


def line_pool(xs=range(10)) -> Pool:
    pairs = toy.line_pairs(xs)
    return Pool(
        domain=toy.Line(),
        s_relaxed=[p[1] for p in pairs],
        s=[p[2] for p in pairs],
        obs=np.zeros((len(pairs), 2), dtype=np.float32),
    )


slow_trap = toy.slow_trap


def verdicts(result):
    return [(r.pair_id, r.bug, r.returns, r.returns_relaxed, r.seeds) for r in result.results]


@pytest.fixture(scope="module")
def line_oracles(ray_session):
    one, two = Oracle(line_pool(), workers=1, num_cpus=0.25), Oracle(line_pool(), workers=2, num_cpus=0.25)
    yield one, two
    one.shutdown()
    two.shutdown()


def test_one_and_two_workers_give_identical_verdicts(line_oracles):
    one, two = line_oracles
    a, b = one.test(toy.odd_trap, SETTINGS), two.test(toy.odd_trap, SETTINGS)
    assert verdicts(a) == verdicts(b)
    assert a.bugs == [i for i in range(10) if i % 2 == 0 and i + 1 < toy.GOAL]


def test_a_test_runs_asynchronously_and_is_collected_when_ready(line_oracles):
    _, two = line_oracles
    pending = two.submit(slow_trap, SETTINGS)
    assert not pending.ready()
    result = pending.result(timeout=60)
    assert pending.ready() and result.bugs


def test_a_worker_killed_mid_test_is_restarted_and_its_shard_retried(line_oracles):
    import ray

    _, two = line_oracles
    reference = two.test(slow_trap, SETTINGS)
    pending = two.submit(slow_trap, SETTINGS)
    time.sleep(0.3)
    ray.kill(two.workers[0], no_restart=False)
    result = pending.result(timeout=120)
    assert verdicts(result) == verdicts(reference)
    assert [r.pair_id for r in result.results] == list(range(10))  # nothing counted twice
    assert result.runs == reference.runs


def test_a_policy_error_in_a_worker_reaches_the_caller_as_one_line(line_oracles):
    def broken(obs):
        raise KeyError("layer_3")

    _, two = line_oracles
    with pytest.raises(PifuzzError, match=r"^p raised KeyError: 'layer_3'$"):
        two.test(broken, SETTINGS, name="p")


def test_expected_reward_comes_from_ordinary_reset_episodes(line_oracles):
    one, two = line_oracles
    a, b = one.test(toy.forward, SETTINGS, reset_episodes=6), two.test(toy.forward, SETTINGS, reset_episodes=6)
    assert len(a.reset_returns) == 6
    assert sorted(a.reset_returns) == sorted(b.reset_returns)
    assert a.expected_reward == pytest.approx(np.mean(a.reset_returns))


def test_workers_go_where_their_custom_resource_is(ray_session):
    oracle = Oracle(line_pool(), workers=2, num_cpus=0, resources={"oracle": 1})
    assert oracle.test(toy.odd_trap, SETTINGS).bugs == [0, 2, 4, 6, 8]
    oracle.shutdown()


def test_workers_that_cannot_be_placed_are_an_error_not_a_hang(ray_session):
    expected = (
        r"only [0-2] of 3 oracle workers started in 2 s: "
        r"each needs 0 CPU and \{'oracle': 1\}; the cluster has .*'oracle': 2"
    )
    with pytest.raises(PifuzzError, match=expected):
        Oracle(line_pool(), workers=3, num_cpus=0, resources={"oracle": 1}, start_timeout=2)


def test_the_pool_is_put_in_the_object_store_once(ray_session, monkeypatch):
    import ray

    puts = []
    real_put = ray.put
    monkeypatch.setattr(ray, "put", lambda value, **kw: puts.append(value) or real_put(value, **kw))
    oracle = Oracle(line_pool(), workers=2, num_cpus=0.25)
    first = oracle.test(toy.forward, SETTINGS)
    oracle.test(toy.odd_trap, SETTINGS)
    oracle.shutdown()
    assert len(puts) == 1 and len(puts[0][1]) == len(first.results)  # D, once; the tests put nothing


@pytest.mark.parametrize("name", ["lunar-lander", "bipedal"])
def test_rllib_policies_give_identical_verdicts_on_one_and_two_workers(ray_session, name, tmp_path):
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.tune.registry import register_env

    from pifuzz_rllib.rllib.policy import snapshot_from_algorithm

    d = domains.get(name)
    register_env(f"test-{name}", lambda cfg: d.make_env())
    algo = (
        PPOConfig()
        .environment(f"test-{name}")
        .env_runners(num_env_runners=0)
        .rl_module(model_config={"fcnet_hiddens": [16, 16]})
        .build_algo()
    )
    snapshot = snapshot_from_algorithm(algo)
    algo.stop()
    pool = fuzz(d, FuzzConfig(pairs=6, ct=0.0, fmb=5), seed=0)
    one, two = Oracle(pool, workers=1, num_cpus=0.25), Oracle(pool, workers=2, num_cpus=0.25)
    settings = OracleSettings(runs=2, seed=0, batch=8)
    assert verdicts(one.test(snapshot, settings)) == verdicts(two.test(snapshot, settings))
    one.shutdown()
    two.shutdown()
