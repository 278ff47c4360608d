"""The batched highway simulator is highway-env: the same observations, rewards, crashes and states, bit for bit.

Each check steps highway-env's own env (the reference) and the simulator side by side from the same state with
the same actions, and compares everything each step returns and the whole state record after it. The default
run covers a few hundred steps; ``-m slow`` runs the issue's 10,000 steps over 100 reset seeds and 100 restored
states (``benchmarks/highway_sim.py`` prints the same figures with its speed).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import traffic_checks
from traffic_checks import plain

from pifuzz_rllib.core import domains
from pifuzz_rllib.core.domains.highway_sim import HighwaySim, reset_state
from pifuzz_rllib.core.oracle import LockstepRunner, OracleSettings
from pifuzz_rllib.examples.heuristics import highway as careful
from pifuzz_rllib.io.files import check_domain


def side_by_side(states: list[dict], actions, steps: int) -> int:
    d = domains.get("highway", sim="highway-env")
    return traffic_checks.side_by_side(d, HighwaySim(_reset(d.make_env()), len(states)), states, actions, steps)


def _reset(env):
    env.reset(seed=0)
    return env


def reset_states(seeds) -> list[dict]:
    return traffic_checks.reset_states(domains.get("highway", sim="highway-env"), seeds)


def walked_states(seeds, relax: bool) -> list[dict]:
    return traffic_checks.walked_states(domains.get("highway", sim="highway-env"), seeds, relax)


def random_actions(seed: int):
    rng = np.random.default_rng(seed)
    return lambda obs, step: rng.integers(5, size=len(obs))


def test_numpy_elementwise_functions_equal_the_scalar_calls_of_highway_env():
    """The ground of the simulator's exactness, on this machine's numpy: array ufuncs equal scalar calls."""
    rng = np.random.default_rng(0)
    x = rng.uniform(-3, 3, 20000)
    for f in (np.sin, np.cos, np.tan, np.arctan, np.sqrt):
        v = f(np.abs(x)) if f is np.sqrt else f(x)
        assert np.array_equal(v, [f(np.float64(abs(t) if f is np.sqrt else t)) for t in x]), f.__name__
    assert np.array_equal(np.arcsin(x / 3), [np.arcsin(np.float64(t / 3)) for t in x])
    d = rng.uniform(3.5, 4.5, len(x))
    assert np.array_equal(np.power(np.abs(x), d), [np.power(abs(a), b) for a, b in zip(x, d)])
    assert np.array_equal(np.power(x, 2), [np.power(np.float64(a), 2) for a in x])
    assert np.array_equal((x + np.pi) % (2 * np.pi), [(np.float64(a) + math.pi) % (2 * math.pi) for a in x])
    a, b = rng.normal(size=(len(x), 2)) * 30, rng.normal(size=(len(x), 2))
    assert np.array_equal(a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1], [np.dot(p, q) for p, q in zip(a, b)])
    assert np.array_equal(np.sqrt(a[:, 0] * a[:, 0] + a[:, 1] * a[:, 1]), [np.linalg.norm(p) for p in a])


def test_a_reset_places_the_vehicles_as_highway_envs_own_reset():
    d = domains.get("highway", sim="highway-env")
    env = d.make_env()
    sim = HighwaySim(_reset(d.make_env()), 2)
    for seed in range(20):
        obs = env.reset(seed=seed)[0]
        assert plain(reset_state(env.unwrapped.config, env.unwrapped.action_type.target_speeds, seed)) == plain(
            d.snapshot(env)
        )
        assert np.array_equal(sim.reset(seed % 2, seed), obs)
        assert plain(sim.snapshot(seed % 2)) == plain(d.snapshot(env))


def test_steps_from_reset_seeds_equal_highway_env_with_random_actions():
    assert side_by_side(reset_states(range(6)), random_actions(0), steps=30) > 40


def test_steps_from_reset_seeds_equal_highway_env_with_a_policy_that_survives():
    assert side_by_side(reset_states(range(6, 9)), lambda obs, step: careful(obs), steps=30) >= 60


def test_steps_from_restored_pool_states_equal_highway_env():
    states = walked_states(range(4), relax=False) + walked_states(range(4, 8), relax=True)
    assert side_by_side(states, random_actions(1), steps=12) > 40


def test_a_crashed_ego_keeps_stepping_as_in_highway_env():
    """After the ego's crash highway-env keeps simulating (the oracle stops there; a stepping user may not)."""
    d = domains.get("highway", sim="highway-env")
    env = d.make_env()
    env.reset(seed=3)
    while not env.step(0)[2]:  # LANE_LEFT until it crashes
        pass
    assert side_by_side([d.snapshot(env)], random_actions(2), steps=4) == 1  # the episode has ended
    crashed = d.snapshot(env)
    assert crashed["vehicles"][crashed["controlled"][0]]["crashed"]
    sim = HighwaySim(_reset(d.make_env()), 1)
    sim.restore(0, crashed)
    for _ in range(3):
        o_ref = env.step(1)[0]
        assert np.array_equal(o_ref, sim.step(np.array([0]), np.array([1]))[0][0])
        assert plain(d.snapshot(env)) == plain(sim.snapshot(0))


def test_oracle_verdicts_are_the_same_with_either_simulator():
    d_ref, d_sim = domains.get("highway", sim="highway-env"), domains.get("highway", sim="batched")
    s = walked_states(range(20, 24), relax=False)
    rng = np.random.default_rng(0)
    pairs = [(i, d_ref.relax(state, rng), state) for i, state in enumerate(s)]
    settings = OracleSettings(runs=2, batch=8, early_exit=False)
    a = LockstepRunner(d_ref, careful, settings).test(pairs)
    b = LockstepRunner(d_sim, careful, settings).test(pairs)
    assert [(r.returns, r.returns_relaxed, r.outcomes, r.outcomes_relaxed, r.verdicts) for r in a] == [
        (r.returns, r.returns_relaxed, r.outcomes, r.outcomes_relaxed, r.verdicts) for r in b
    ]
    ref_resets = LockstepRunner(d_ref, careful, settings).reset_returns([5, 6])
    assert ref_resets == LockstepRunner(d_sim, careful, settings).reset_returns([5, 6])


def test_the_simulator_option_does_not_change_which_pools_a_domain_accepts(tmp_path):
    meta = {"kind": "pool", "domain": "highway", "domain_options": '{"remove": 2, "sim": "highway-env"}'}
    check_domain(tmp_path / "pool.parquet", meta, domains.get("highway", sim="batched"))
    with pytest.raises(Exception, match="options"):
        check_domain(tmp_path / "pool.parquet", meta, domains.get("highway", remove=1, sim="batched"))


def test_a_state_outside_the_simulated_scope_is_refused_in_one_line():
    d = domains.get("highway", sim="highway-env")
    sim = HighwaySim(_reset(d.make_env()), 1)
    state = reset_states([0])[0]
    routed = {**state, "vehicles": [dict(v) for v in state["vehicles"]]}
    routed["vehicles"][1]["route"] = [{"from": "0", "to": "1", "id": 0}]
    with pytest.raises(ValueError, match=r"^the batched highway simulator cannot hold this state: vehicle 1 has a"):
        sim.load(0, routed)
    with pytest.raises(ValueError, match="sim must be one of highway-env, batched"):
        domains.get("highway", sim="jax")


def test_a_wrapped_simulated_env_snapshots_restores_and_reseeds_as_a_bare_one():
    """Gymnasium wrappers forward no attributes, so the domain finds the simulator under them (``unwrapped``)."""
    import gymnasium as gym

    d = domains.get("highway", sim="batched")
    state = walked_states([3], relax=False)[0]
    bare, wrapped = d.make_env(), gym.Wrapper(d.make_env())
    assert np.array_equal(d.restore(bare, state), d.restore(wrapped, state))
    d.reseed(bare, 7)
    d.reseed(wrapped, 7)
    for _ in range(3):
        bare.step(1)
        wrapped.step(1)
    assert plain(d.snapshot(wrapped)) == plain(d.snapshot(bare)) != plain(state)


@pytest.mark.slow
def test_ten_thousand_steps_over_a_hundred_seeds_and_a_hundred_restored_states_equal_highway_env():
    compared = 0
    for block in range(10):
        seeds = range(10 * block, 10 * block + 10)
        restored = walked_states(seeds, relax=False)[:5] + walked_states(seeds, relax=True)[5:]
        for states in (reset_states(seeds), restored):
            compared += side_by_side(states, random_actions(block), steps=30)
            compared += side_by_side(states, lambda obs, step: careful(obs), steps=30)
            compared += side_by_side(states, noisy(block), steps=30)
    assert compared >= 10_000


def noisy(seed: int):
    """The cautious policy with one action in five random: lane changes and crashes, in long episodes."""
    rng = np.random.default_rng(seed)
    return lambda obs, step: np.where(rng.random(len(obs)) < 0.2, rng.integers(5, size=len(obs)), careful(obs))


def test_the_batched_vector_env_starts_and_autoresets_as_a_sync_vector_env_of_bug_start_wrappers():
    d_ref, d_sim = domains.get("highway", sim="highway-env"), domains.get("highway", sim="batched")
    bug_starts = traffic_checks.vector_envs_in_lockstep(d_ref, d_sim, 3, walked_states(range(30, 32), True), 60)
    assert bug_starts >= 2


def test_ppo_trains_to_the_same_weights_with_either_simulator(ray_session):
    """Sampling on the batched simulator (one call per step for the runner's sub-envs) is sampling on
    highway-env: a remote runner with two sub-envs, a PPO iteration, bit-identical weights."""
    from pifuzz_rllib.core.config import load_config
    from pifuzz_rllib.rllib.algo_config import algorithm_config, register_training_env
    from pifuzz_rllib.rllib.policy import snapshot_from_algorithm

    weights, vector_envs = [], []
    for sim in ("highway-env", "batched"):
        run = load_config(
            "highway",
            **{
                "domain.options.sim": sim,
                "train.env_runners": 1,
                "train.envs_per_env_runner": 2,
                "train.hyperparameters.train_batch_size_per_learner": 64,
                "train.hyperparameters.minibatch_size": 32,
                "train.hyperparameters.num_epochs": 1,
            },
        )
        env = register_training_env(run.domain.build(), run.seed)
        algo = algorithm_config(run, env).build_algo()
        try:
            algo.train()
            weights.append(snapshot_from_algorithm(algo).state)
            vector_envs.append(
                algo.env_runner_group.foreach_env_runner(
                    lambda r: type(r.env.unwrapped).__name__, local_env_runner=False
                )
            )
        finally:
            algo.stop()
    assert vector_envs == [["SyncVectorEnv"], ["BatchVectorEnv"]]
    assert weights[0].keys() == weights[1].keys()
    assert all(np.array_equal(weights[0][k], weights[1][k]) for k in weights[0])


def test_the_fuzzer_builds_the_same_pool_on_either_simulator():
    """With ``sim: batched`` the domain's ``make_env`` is a one-slot simulator (``SimEnv``): π-fuzz's walks,
    snapshots and relaxations give the pool highway-env gives, state for state."""
    d_ref, d_sim = domains.get("highway", sim="highway-env"), domains.get("highway", sim="batched")
    traffic_checks.same_pool(d_ref, d_sim, "highway", 12)


def test_a_simulated_env_renders_its_state_with_highway_env():
    traffic_checks.same_frames(domains.get("highway", sim="highway-env"), domains.get("highway", sim="batched"), 3)
