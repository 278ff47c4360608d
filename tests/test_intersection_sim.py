"""The batched intersection simulator is highway-env's intersection-v0: the same observations, rewards, crashes,
ends and states, bit for bit.

Each check steps highway-env's own env (the reference) and the simulator side by side from the same state with
the same actions, and compares everything each step returns and the whole state record after it (vehicles,
routes, yielding flags, counters and the RNG that spawns draw from). The default run covers a few hundred steps;
``-m slow`` runs the issue's 10,000 steps over 100 reset seeds and 100 restored states.
"""

from __future__ import annotations

import numpy as np
import pytest
import traffic_checks
from traffic_checks import plain

from pifuzz_rllib.core import domains
from pifuzz_rllib.core.domains.intersection_sim import IntersectionSim
from pifuzz_rllib.core.oracle import LockstepRunner, OracleSettings

SLOWER, IDLE, FASTER = 0, 1, 2


def reference():
    return domains.get("intersection", sim="highway-env")


def simulator(size: int) -> IntersectionSim:
    d = reference()
    env = d.make_env()
    env.reset(seed=0)
    return IntersectionSim(env, size, d)


def side_by_side(states: list[dict], actions, steps: int = 14) -> int:
    """Step both to the episodes' ends (at most 13 steps here), asserting every step equal; the steps compared."""
    return traffic_checks.side_by_side(reference(), simulator(len(states)), states, actions, steps)


def reset_states(seeds) -> list[dict]:
    return traffic_checks.reset_states(reference(), seeds)


def walked_states(seeds, relax: bool) -> list[dict]:
    return traffic_checks.walked_states(reference(), seeds, relax)


def random_actions(seed: int):
    rng = np.random.default_rng(seed)
    return lambda obs, step: rng.integers(3, size=len(obs))


def constant(action: int):
    return lambda obs, step: np.full(len(obs), action)


def test_numpy_arctan2_on_arrays_equals_the_scalar_call_of_highway_envs_circular_lanes():
    """``CircularLane.local_coordinates`` calls ``np.arctan2`` on scalars; the simulator on arrays."""
    rng = np.random.default_rng(0)
    y, x = rng.uniform(-60, 60, (2, 20000))
    assert np.array_equal(np.arctan2(y, x), [np.arctan2(np.float64(a), np.float64(b)) for a, b in zip(y, x)])


def test_a_reset_places_the_vehicles_as_highway_envs_own_reset():
    """The simulated ``_make_vehicles`` (spawns, 3 s of traffic, challenger, ego): the same record, draw for draw."""
    d = reference()
    env = d.make_env()
    sim = simulator(2)
    for seed in range(12):
        obs = env.reset(seed=seed)[0]
        assert plain(sim.reset_state(np.random.default_rng(seed))) == plain(d.snapshot(env))
        assert np.array_equal(sim.reset(seed % 2, seed), obs)
        assert plain(sim.snapshot(seed % 2)) == plain(d.snapshot(env))


def test_a_reset_without_a_seed_goes_on_with_the_slots_rng_as_highway_env_does():
    d = reference()
    env = d.make_env()
    sim = simulator(1)
    env.reset(seed=5)
    sim.reset(0, 5)
    for _ in range(3):
        env.step(FASTER)
        sim.step(np.array([0]), np.array([FASTER]))
    assert np.array_equal(env.reset()[0], sim.reset(0, None))
    assert plain(sim.snapshot(0)) == plain(d.snapshot(env))


def test_steps_from_reset_seeds_equal_highway_env_with_random_actions():
    assert side_by_side(reset_states(range(8)), random_actions(0)) > 60


def test_steps_from_reset_seeds_equal_highway_env_when_the_ego_drives_through():
    """Always FASTER: the ego crosses (priorities, yielding traffic) and arrives or crashes."""
    assert side_by_side(reset_states(range(10, 15)), constant(FASTER)) > 30


def test_steps_from_restored_and_relaxed_pool_states_equal_highway_env():
    states = walked_states(range(3), relax=False) + walked_states(range(3, 6), relax=True)
    assert side_by_side(states, random_actions(1)) > 30


def test_a_crashed_ego_keeps_stepping_as_in_highway_env():
    """After the ego's crash highway-env keeps simulating (the oracle stops there; a stepping user may not)."""
    d = reference()
    env = d.make_env()
    for seed in range(40):
        env.reset(seed=seed)
        ended = False
        while not ended:
            ended = any(env.step(FASTER)[2:4])
        if env.unwrapped.vehicle.crashed:
            break
    assert env.unwrapped.vehicle.crashed
    crashed = d.snapshot(env)
    sim = simulator(1)
    sim.restore(0, crashed)
    for _ in range(3):
        o_ref = env.step(IDLE)[0]
        assert np.array_equal(o_ref, sim.step(np.array([0]), np.array([IDLE]))[0][0])
        assert plain(d.snapshot(env)) == plain(sim.snapshot(0))


def test_a_state_outside_the_simulated_scope_is_refused_in_one_line():
    sim = simulator(1)
    state = reset_states([0])[0]
    odd = {**state, "vehicles": [dict(v) for v in state["vehicles"]]}
    odd["vehicles"][0]["lane_index"] = {"from": "0", "to": "1", "id": 0}
    with pytest.raises(ValueError, match=r"^the batched intersection simulator cannot hold this state: vehicle 0"):
        sim.load(0, odd)
    with pytest.raises(ValueError, match="sim must be one of highway-env, batched"):
        domains.get("intersection", sim="jax")


def test_an_env_with_other_observation_options_is_refused_in_one_line():
    d = domains.get("intersection", sim="highway-env", absolute=False)
    env = d.make_env()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"^the batched intersection simulator does not cover: observation"):
        IntersectionSim(env, 1, d)


def test_oracle_verdicts_are_the_same_with_either_simulator():
    d_ref, d_sim = reference(), domains.get("intersection", sim="batched")
    s = walked_states(range(20, 23), relax=False)
    rng = np.random.default_rng(0)
    pairs = [(i, d_ref.relax(state, rng), state) for i, state in enumerate(s)]
    settings = OracleSettings(runs=2, batch=8, early_exit=False)

    def policy(obs):
        return np.full(len(obs), FASTER)

    policy.batched = True
    a = LockstepRunner(d_ref, policy, settings).test(pairs)
    b = LockstepRunner(d_sim, policy, settings).test(pairs)
    assert [(r.returns, r.returns_relaxed, r.outcomes, r.outcomes_relaxed, r.verdicts) for r in a] == [
        (r.returns, r.returns_relaxed, r.outcomes, r.outcomes_relaxed, r.verdicts) for r in b
    ]


@pytest.mark.slow
def test_ten_thousand_steps_over_a_hundred_seeds_and_a_hundred_restored_states_equal_highway_env():
    compared = 0
    for block in range(10):
        seeds = range(10 * block, 10 * block + 10)
        restored = walked_states(seeds, relax=False)[:5] + walked_states(seeds, relax=True)[5:]
        for states in (reset_states(seeds), restored):
            policies = (random_actions(block), random_actions(100 + block), random_actions(200 + block), noisy(block))
            for actions in policies + (constant(SLOWER), constant(IDLE), constant(FASTER)):
                compared += side_by_side(states, actions)
    assert compared >= 10_000


def noisy(seed: int):
    """FASTER with one action in three random."""
    rng = np.random.default_rng(seed)
    return lambda obs, step: np.where(rng.random(len(obs)) < 1 / 3, rng.integers(3, size=len(obs)), FASTER)


def test_the_batched_vector_env_starts_and_autoresets_as_a_sync_vector_env_of_bug_start_wrappers():
    """Training on ``sim: batched``: an env runner's sub-envs in one call, resets (highway-env's own) and
    bug-state starts as a ``SyncVectorEnv`` of ``BugStartWrapper``s gives them."""
    d_sim = domains.get("intersection", sim="batched")
    bug_starts = traffic_checks.vector_envs_in_lockstep(reference(), d_sim, 2, walked_states(range(30, 32), True), 45)
    assert bug_starts >= 1


def test_the_fuzzer_builds_the_same_pool_on_either_simulator():
    """With ``sim: batched`` the domain's ``make_env`` is a one-slot simulator (``SimEnv``): π-fuzz's walks,
    snapshots and relaxations give the pool highway-env gives, state for state."""
    traffic_checks.same_pool(reference(), domains.get("intersection", sim="batched"), "intersection", 8)


def test_a_simulated_env_renders_its_state_with_highway_env():
    traffic_checks.same_frames(reference(), domains.get("intersection", sim="batched"), FASTER)
