"""The oracle on Ray workers: same verdicts on any number of workers, asynchronous, fault tolerant."""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import time

import numpy as np
import pytest
import ray
import toy

from pifuzz_rllib.core import domains
from pifuzz_rllib.core.config import FuzzConfig
from pifuzz_rllib.core.errors import PifuzzError
from pifuzz_rllib.core.fuzzer import Pool, fuzz
from pifuzz_rllib.core.oracle import OracleSettings, PairResult
from pifuzz_rllib.distributed.oracle_workers import (
    Oracle,
    TestIncomplete,
    chunks,
    heaviest_first,
    pair_costs,
)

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
    assert a.reset_returns == b.reset_returns  # in seed order, however many workers ran them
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
    puts = []
    real_put = ray.put
    monkeypatch.setattr(ray, "put", lambda value, **kw: puts.append(value) or real_put(value, **kw))
    oracle = Oracle(line_pool(), workers=2, num_cpus=0.25)
    first = oracle.test(toy.forward, SETTINGS)
    oracle.test(toy.odd_trap, SETTINGS)
    oracle.shutdown()
    assert len(puts) == 1 and len(puts[0][1]) == len(first.results)  # D, once; the tests put nothing


# bipedal is opt-in (-m slow): lunar-lander checks the same Box2D replay and RLlib module path in the default run
@pytest.mark.parametrize("name", ["lunar-lander", pytest.param("bipedal", marks=pytest.mark.slow)])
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


def test_a_sampled_policy_gives_the_same_verdicts_on_any_workers_and_in_any_order(line_oracles):
    """Sampled actions (``oracle.greedy: false``) come from each episode's own stream, seeded by its (pair, side,
    run): 1, 2 or 3 workers, dealing heaviest first, and one runner taking the pairs in reverse all agree."""
    from ray.rllib.algorithms.ppo import PPOConfig

    from pifuzz_rllib.core.oracle import LockstepRunner
    from pifuzz_rllib.rllib.policy import resolve, snapshot_template

    pool, env = line_pool(), toy.LineWorld()
    config = PPOConfig().rl_module(model_config={"fcnet_hiddens": [8]})
    snapshot = snapshot_template(config, env.observation_space, env.action_space)
    sampled = dataclasses.replace(SETTINGS, greedy=False, early_exit=False)
    three = Oracle(pool, workers=3, num_cpus=0.25)
    try:
        # the second test of each oracle deals by the costs of its first
        found = [verdicts(oracle.test(snapshot, sampled)) for oracle in (*line_oracles, three) for _ in range(2)]
    finally:
        three.shutdown()

    def alone(greedy: bool, order) -> list:
        policy = resolve(snapshot, env.observation_space, env.action_space, greedy, seed=1)
        runner = LockstepRunner(pool.domain, policy, dataclasses.replace(sampled, greedy=greedy))
        results = runner.test((i, pool.s_relaxed[i], pool.s[i]) for i in order)
        return [
            (r.pair_id, r.bug, r.returns, r.returns_relaxed, r.seeds) for r in sorted(results, key=lambda r: r.pair_id)
        ]

    assert all(v == found[0] for v in found) and alone(False, reversed(range(len(pool)))) == found[0]
    assert alone(True, range(len(pool))) != found[0]  # the actions are sampled


def rollout(domain, policy, state, seed: int) -> tuple[float, str]:
    """Return and outcome of one episode of ``policy`` from ``state``, one observation at a time."""
    env, done = domain.make_env(), False
    obs, ret = domain.restore(env, state, seed=seed), 0.0
    while not done:
        obs, r, term, trunc, info = env.step(policy(np.asarray(obs, dtype=np.float32)[None])[0])
        ret, done = ret + r, term or trunc
    return ret, domain.outcome(env, r, term, trunc, info)


def test_a_continuous_action_rllib_policy_on_the_workers_takes_the_actions_it_takes_alone(ray_session):
    """An untrained PPO module with a Box(-1, 3) action (the drift world, whose env refuses an action outside
    it, and whose return, -0.01 a² a step, traces every action): each run on the workers has the return and
    outcome of the same policy stepped by hand."""
    from ray.rllib.algorithms.ppo import PPOConfig

    from pifuzz_rllib.rllib.policy import build_policy, snapshot_template

    pool, env = toy.drift_pool(range(0, 8, 2)), toy.DriftWorld()
    config = PPOConfig().rl_module(model_config={"fcnet_hiddens": [8]})
    snapshot = snapshot_template(config, env.observation_space, env.action_space)
    oracle = Oracle(pool, workers=1, num_cpus=0.25)
    try:
        results = oracle.test(snapshot, dataclasses.replace(SETTINGS, early_exit=False)).results
    finally:
        oracle.shutdown()
    policy = build_policy(snapshot, env.action_space)
    for r in results:
        for side, state, returns, outcomes in (
            ("s", pool.s[r.pair_id], r.returns, r.outcomes),
            ("s'", pool.s_relaxed[r.pair_id], r.returns_relaxed, r.outcomes_relaxed),
        ):
            alone = [rollout(pool.domain, policy, state, seed) for seed in r.seeds]
            assert [o for _, o in alone] == outcomes, (r.pair_id, side)
            assert returns == pytest.approx([ret for ret, _ in alone], rel=1e-6, abs=1e-9), (r.pair_id, side)
    assert len({r.returns[0] for r in results}) == len(pool)  # the actions differ from pair to pair


# -- faults: each test has its own retry budget ---------------------------------------


def kill(worker) -> None:
    """SIGKILL a worker's process (its pid answers in its own concurrency group, also while it tests)."""
    os.kill(ray.get(worker.pid.remote(), timeout=120), signal.SIGKILL)


def test_workers_killed_in_test_after_test_never_end_the_oracle(line_oracles):
    """A worker killed mid-test is replaced and its shard redone: the verdicts of no fault, nothing counted twice.
    More deaths than one test's budget, one per test, never end the oracle: each test has its own budget."""
    _, two = line_oracles
    reference = two.test(slow_trap, SETTINGS)
    replaced, budget, two.retries = two.replaced, two.retries, 1
    try:
        for _ in range(2):  # the same slot each time: its replacement too
            pending = two.submit(slow_trap, SETTINGS)
            time.sleep(0.3)
            kill(two.workers[0])
            result = pending.result(timeout=300)
            assert pending.deaths == 1
            assert verdicts(result) == verdicts(reference) and result.runs == reference.runs
            assert [r.pair_id for r in result.results] == list(range(10))
    finally:
        two.retries = budget
    assert two.replaced == replaced + 2


def test_a_test_whose_workers_die_beyond_its_budget_names_the_pairs_not_tested(line_oracles):
    _, oracle = line_oracles
    other = ray.get(oracle.workers[1].pid.remote(), timeout=120)
    budget, oracle.retries = oracle.retries, 1
    os.kill(other, signal.SIGSTOP)  # worker 1 takes no pair: worker 0 and its replacements are the ones to fail
    try:
        pending = oracle.submit(slow_trap, SETTINGS)
        first = oracle.workers[0]
        time.sleep(0.3)
        kill(first)
        deadline = time.monotonic() + 300
        while oracle.workers[0] is first:  # the death seen, a replacement started on the pairs given back
            assert time.monotonic() < deadline
            pending.ready()
            time.sleep(0.1)
        kill(oracle.workers[0])
        with pytest.raises(TestIncomplete) as err:
            pending.result(timeout=300)
    finally:
        oracle.retries = budget
        os.kill(other, signal.SIGCONT)
    message = str(err.value)
    assert message.startswith("test of policy: oracle workers died 2 times (retry budget 1 per test; last: ")
    assert message.endswith("; 10 of 10 pairs not tested: 0-9") and "\n" not in message
    assert err.value.untested == list(range(10)) and err.value.partial.results == []


def test_a_worker_that_is_free_takes_the_pairs_a_busy_one_has_not_started(line_oracles):
    """Pairs are dealt as the test runs: with worker 0 frozen from the start, worker 1 tests every pair (fixed
    shards would leave worker 0's half waiting); the verdicts are those of one worker."""
    one, _ = line_oracles
    reference = one.test(toy.odd_trap, SETTINGS)
    two = Oracle(line_pool(), workers=2, num_cpus=0.25)  # its own: the tests above leave dead workers behind
    frozen = ray.get(two.workers[0].pid.remote(), timeout=120)
    os.kill(frozen, signal.SIGSTOP)
    try:
        pending = two.submit(toy.odd_trap, SETTINGS)
        deadline = time.monotonic() + 120
        while pending.tested != list(range(10)):
            assert time.monotonic() < deadline, f"tested {pending.tested} while worker 0 is frozen"
            pending.ready()
            time.sleep(0.1)
    finally:
        os.kill(frozen, signal.SIGCONT)
    try:
        assert verdicts(pending.result(timeout=120)) == verdicts(reference)
    finally:
        two.shutdown()


def test_chunks_keep_the_order_and_shrink_to_single_pairs():
    """Each chunk is 1 / (K x 8) of the pairs left, rounded up: 1,000 pairs on 64 workers are 244 chunks of 2
    (while more than 512 are left), then 512 single pairs."""
    assert [len(c) for c in chunks(list(range(20)), 1, per_worker=4)] == [5, 4, 3, 2, 2, 1, 1, 1, 1]
    ids = list(range(1000))
    dealt = chunks(ids, 64)
    assert [i for c in dealt for i in c] == ids
    assert [len(c) for c in dealt] == [2] * 244 + [1] * 512
    assert chunks(list(range(10)), 2) == [[i] for i in range(10)]


def test_heaviest_first_orders_by_cost_ties_in_the_given_order():
    costs = {0: 10, 1: 30, 2: 10, 3: 60, 4: 50, 5: 30}
    assert heaviest_first([0, 1, 2, 3, 4, 5], costs) == [3, 4, 1, 5, 0, 2]
    assert heaviest_first([5, 4, 3, 2, 1, 0], costs) == [3, 4, 5, 1, 2, 0]


def test_a_pairs_cost_is_its_episode_steps_and_its_runs_replayed_restores():
    def result(pair_id, runs, env_steps):
        return PairResult(pair_id, False, {}, [0.0] * runs, [0.0] * runs, [], [], list(range(runs)), env_steps)

    assert pair_costs([result(1, 3, 40), result(0, 1, 12)], replay=[5, 7]) == {1: 40 + 3 * 7, 0: 12 + 5}


def replay_line_pool() -> Pool:
    """``line_pool``'s pairs restored as if by replay: pair i at time t = 3i mod 7, so a run replays 2t steps."""
    d, pairs = toy.ReplayLine(), toy.line_pairs(range(10))
    s = [{**p[2], "t": 3 * i % 7} for i, p in enumerate(pairs)]
    return Pool(domain=d, s_relaxed=[d.relax(x, None) for x in s], s=s, obs=np.zeros((10, 2), dtype=np.float32))


def test_tests_deal_the_heaviest_pairs_first_with_the_results_of_pool_order(ray_session):
    """The first test deals by the steps a run replays (t = 0, 3, 6, 2, 5, 1, 4, 0, 3, 6), the second by the
    first's costs (episode steps + runs x 2t); every per-pair result, in pool order, is that of one runner
    testing the pairs in pool order."""
    from pifuzz_rllib.core.oracle import LockstepRunner
    from pifuzz_rllib.rllib.policy import resolve

    pool = replay_line_pool()
    alone = LockstepRunner(pool.domain, resolve(toy.odd_trap), SETTINGS).test(
        (i, a, b) for i, (a, b) in enumerate(zip(pool.s_relaxed, pool.s))
    )
    oracle = Oracle(pool, workers=2, num_cpus=0.25)
    try:
        first_test = oracle.submit(toy.odd_trap, SETTINGS)
        first = first_test.result(timeout=120)
        second_test = oracle.submit(toy.odd_trap, SETTINGS)
        second = second_test.result(timeout=120)
    finally:
        oracle.shutdown()
    assert first_test.order == [2, 9, 4, 6, 1, 8, 3, 5, 0, 7]
    cost = [r.env_steps + r.runs * 2 * (3 * r.pair_id % 7) for r in first.results]
    by_cost = sorted(range(10), key=lambda i: -cost[i])
    assert second_test.order == by_cost and by_cost != first_test.order
    assert first.results == second.results == alone
    assert [r.pair_id for r in second.results] == list(range(10))


def test_a_worker_that_hangs_is_given_up_after_the_stall_timeout(line_oracles):
    one, _ = line_oracles
    pid = ray.get(one.workers[0].pid.remote())
    os.kill(pid, signal.SIGSTOP)  # a frozen process: alive to Ray, but it settles nothing
    try:
        start = time.monotonic()
        with pytest.raises(TestIncomplete) as err:
            one.submit(toy.forward, SETTINGS).result(stall_timeout=3)
        assert time.monotonic() - start < 60
    finally:
        os.kill(pid, signal.SIGCONT)
    assert str(err.value) == (
        "test of policy: no pair was settled for 3 s (a worker hangs or cannot be placed); "
        "10 of 10 pairs not tested: 0-9"
    )


SLOW_GOTO = """
import os
import time

def slow(obs):
    open(os.path.join({pids!r}, str(os.getpid())), "w").close()  # where it runs
    time.sleep(0.05)
    return 2
"""


def test_pifuzz_test_writes_the_pairs_tested_when_its_workers_are_lost(ray_session, capsys, tmp_path):
    import threading

    import pyarrow.parquet as pq
    import yaml

    from pifuzz_rllib.cli import main
    from pifuzz_rllib.core.config import load_config
    from pifuzz_rllib.io.pool import write_pool

    pids = tmp_path / "pids"
    pids.mkdir()
    (tmp_path / "slow_goto.py").write_text(SLOW_GOTO.format(pids=str(pids)))
    config = load_config("goto-object")
    write_pool(tmp_path / "pool.parquet", fuzz(config.domain.build(), config.fuzz.model_copy(update={"pairs": 8}), 0))
    raw = yaml.safe_load(config.model_dump_json())
    raw["oracle"].update(retries=0, runs=2, batch=4, num_cpus=0.25)
    (tmp_path / "no-retries.yaml").write_text(yaml.safe_dump(raw))
    killed, done = [], threading.Event()

    def killer() -> None:  # the first worker seen running the policy (not this process, where it is probed)
        while not killed and not done.is_set():
            for p in pids.iterdir():
                if int(p.name) != os.getpid():
                    os.kill(int(p.name), signal.SIGKILL)
                    killed.append(int(p.name))
                    break
            time.sleep(0.05)

    thread = threading.Thread(target=killer)
    thread.start()
    out = tmp_path / "results.parquet"
    argv = ["test", "--pool", str(tmp_path / "pool.parquet"), "--policy", f"{tmp_path / 'slow_goto.py'}:slow"]
    argv += ["--config", str(tmp_path / "no-retries.yaml"), "--workers", "2", "--out", str(out), "--quiet"]
    try:
        code = main(argv)
    finally:
        done.set()
        thread.join()
    err = capsys.readouterr().err.strip()
    assert killed and code == 1, err
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert "oracle workers died 1 times (retry budget 0 per test" in err and f"pairs tested -> {out}" in err
    table = pq.read_table(out)
    tested = table.column("pair_id").to_pylist()
    untested = json.loads(table.schema.metadata[b"pifuzz.test"])["summary"]["untested_pairs"]
    assert sorted(tested + untested) == list(range(8)) and untested
    assert f"{len(untested)} of 8 pairs not tested" in err
