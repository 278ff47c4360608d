"""Every domain: exact snapshot/restore, Parquet round trip, flat observations."""

from __future__ import annotations

import copy

import gymnasium as gym
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from pifuzz_rllib.core import domains
from pifuzz_rllib.io.domain_check import play

NAMES = ["goto-object", "dynamic-obstacles", "lunar-lander", "bipedal", "intersection", "highway"]
REPLAY = 50


def seeded_actions(env, seed: int) -> gym.Space:
    """A private, seeded copy of the action space (highway-env rebuilds its own at each reset)."""
    space = copy.deepcopy(env.action_space)
    space.seed(seed)
    return space


def walk(d, env, depth: int, rng: np.random.Generator, seed: int):
    """Reset, then take ``depth`` random actions, resetting if an episode ends."""
    obs, _ = env.reset(seed=seed)
    space = seeded_actions(env, seed)
    for _ in range(depth):
        obs, _, term, trunc, _ = env.step(space.sample())
        if term or trunc:
            obs, _ = env.reset(seed=int(rng.integers(2**31)))
    return obs


def via_parquet(d, state, tmp_path) -> dict:
    path = tmp_path / "states.parquet"
    pq.write_table(pa.table({"s": pa.array([state], type=d.state_type)}), path)
    return pq.read_table(path).column("s").to_pylist()[0]


def test_the_six_domains_are_registered():
    assert domains.names() == NAMES


@pytest.mark.parametrize("name", NAMES)
def test_observation_is_a_flat_box(name):
    d = domains.get(name)
    env = d.make_env()
    obs, _ = env.reset(seed=0)
    assert isinstance(env.observation_space, gym.spaces.Box)
    assert len(env.observation_space.shape) == 1
    assert env.observation_space.contains(np.asarray(obs, dtype=env.observation_space.dtype))


def assert_replays_identically(d, depth: int) -> None:
    """A state ``depth`` random steps in restores to its observation and replays step for step."""
    env = d.make_env()
    space = seeded_actions(env, 100 + depth)
    obs = walk(d, env, depth, np.random.default_rng(depth), seed=depth)
    state = d.snapshot(env)
    fresh = d.make_env()
    assert np.array_equal(d.restore(fresh, state), obs)
    actions = [space.sample() for _ in range(REPLAY)]
    original = play(env, actions)
    assert play(fresh, actions) == original


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("depth", [0, 7, 30])
def test_restore_replays_identically(name, depth):
    assert_replays_identically(domains.get(name), depth)


@pytest.mark.parametrize("depth", [0, 7])
def test_restore_replays_identically_with_connected_lane_traffic(depth):
    assert_replays_identically(domains.get("intersection", neighbour_vehicles_connected_lanes=True), depth)


@pytest.mark.parametrize("name", NAMES)
def test_snapshot_after_restore_is_the_same_state(name):
    d = domains.get(name)
    env = d.make_env()
    space = seeded_actions(env, 101)
    walk(d, env, 5, np.random.default_rng(1), seed=1)
    state = d.snapshot(env)
    fresh = d.make_env()
    d.restore(fresh, state)
    actions = [space.sample() for _ in range(5)]
    play(env, actions)
    play(fresh, actions)
    again, other = d.make_env(), d.make_env()
    d.restore(again, d.snapshot(env))
    d.restore(other, d.snapshot(fresh))
    more = [space.sample() for _ in range(REPLAY)]
    assert play(again, more) == play(other, more)


@pytest.mark.parametrize("name", NAMES)
def test_parquet_round_trip_gives_the_same_episode(name, tmp_path):
    d = domains.get(name)
    env = d.make_env()
    space = seeded_actions(env, 102)
    walk(d, env, 12, np.random.default_rng(2), seed=2)
    state = d.snapshot(env)
    loaded = via_parquet(d, state, tmp_path)
    a, b = d.make_env(), d.make_env()
    assert np.array_equal(d.restore(a, state), d.restore(b, loaded))
    actions = [space.sample() for _ in range(REPLAY)]
    assert play(a, actions) == play(b, actions) == play(env, actions)


@pytest.mark.parametrize("name", NAMES)
def test_relaxed_state_restores_exactly_and_round_trips(name, tmp_path):
    d = domains.get(name)
    env = d.make_env()
    space = seeded_actions(env, 103)
    walk(d, env, 4, np.random.default_rng(3), seed=3)
    relaxed = d.relax(d.snapshot(env), np.random.default_rng(0))
    loaded = via_parquet(d, relaxed, tmp_path)
    a, b = d.make_env(), d.make_env()
    assert np.array_equal(d.restore(a, relaxed), d.restore(b, loaded))
    actions = [space.sample() for _ in range(REPLAY)]
    assert play(a, actions) == play(b, actions)


@pytest.mark.parametrize("name", NAMES)
def test_relax_is_pure_and_seeded(name):
    d = domains.get(name)
    env = d.make_env()
    walk(d, env, 3, np.random.default_rng(4), seed=4)
    state = d.snapshot(env)
    before = pa.array([state], type=d.state_type)
    r1 = d.relax(state, np.random.default_rng(7))
    r2 = d.relax(state, np.random.default_rng(7))
    assert pa.array([state], type=d.state_type).equals(before)
    assert pa.array([r1], type=d.state_type).equals(pa.array([r2], type=d.state_type))
    assert not pa.array([r1], type=d.state_type).equals(before)


# Domains whose steps draw from the RNG after a restore (docs/method.md, "Domains"): the balls' moves, the
# engines' dispersion, the vehicles spawned each step. The others draw only at reset (the layout, the terrain,
# the traffic's placement and IDM/MOBIL parameters) and are deterministic after a restore.
RANDOM_AFTER_RESTORE = {"dynamic-obstacles", "lunar-lander", "intersection"}


@pytest.mark.parametrize("name", NAMES)
def test_restore_with_a_seed_is_reproducible_and_another_seed_differs_where_the_dynamics_are_random(name):
    d = domains.get(name)
    env = d.make_env()
    space = seeded_actions(env, 105)
    walk(d, env, 6, np.random.default_rng(5), seed=5)
    state = d.snapshot(env)
    actions = [space.sample() for _ in range(REPLAY)]
    a, b, other = d.make_env(), d.make_env(), d.make_env()
    assert np.array_equal(d.restore(a, state, seed=11), d.restore(b, state, seed=11))
    d.restore(other, state, seed=12)
    run = play(a, actions)
    assert play(b, actions) == run
    # where the dynamics are random, a seed that changed nothing would make the oracle's N runs one run
    assert (play(other, actions) != run) is (name in RANDOM_AFTER_RESTORE)
    assert d.random_after_restore is (name in RANDOM_AFTER_RESTORE)  # the oracle runs a greedy policy once if not


def test_unknown_domain_names_the_known_ones():
    with pytest.raises(domains.PifuzzError, match="unknown domain 'pong'.*lunar-lander"):
        domains.get("pong")


@pytest.mark.parametrize("name", NAMES)
def test_restore_into_a_used_env_equals_restore_into_a_fresh_one(name):
    d = domains.get(name)
    env = d.make_env()
    space = seeded_actions(env, 106)
    walk(d, env, 9, np.random.default_rng(6), seed=6)
    first = d.snapshot(env)
    walk(d, env, 20, np.random.default_rng(7), seed=7)
    second = d.snapshot(env)
    used, fresh = d.make_env(), d.make_env()
    d.restore(used, first)
    play(used, [space.sample() for _ in range(15)])
    assert np.array_equal(d.restore(used, second), d.restore(fresh, second))
    actions = [space.sample() for _ in range(REPLAY)]
    assert play(used, actions) == play(fresh, actions)


def test_goto_object_target_mask_marks_the_target_cell_of_the_view_only():
    d = domains.get("goto-object", size=8, num_objs=4)
    env = d.make_env()
    u = env.unwrapped
    seen = 0
    for seed in range(40):
        obs, _ = env.reset(seed=seed)
        for _ in range(int(np.random.default_rng(seed).integers(4))):
            obs, *_ = env.step(u.actions.left)
        mask = obs[-49:].reshape(7, 7)
        view = u.relative_coords(*u.target_pos)
        visible = view is not None and u.gen_obs_grid()[1][view]
        expected = np.zeros((7, 7))
        if visible:
            expected[view] = 1.0
            seen += 1
        assert np.array_equal(mask, expected), seed
    assert 0 < seen < 40


def test_goto_object_navigation_actions_are_minigrids_left_right_forward_done():
    from pifuzz_rllib.core.domains.goto_object import NAVIGATION

    nav = domains.get("goto-object", navigation_only=True).make_env()
    full = domains.get("goto-object").make_env()
    assert nav.action_space == gym.spaces.Discrete(4)
    assert [int(a) for a in NAVIGATION] == [0, 1, 2, 6]
    rng = np.random.default_rng(0)
    for seed in range(20):
        nav.reset(seed=seed)
        full.reset(seed=seed)
        actions = rng.integers(4, size=12)
        assert play(nav, actions) == play(full, [int(NAVIGATION[a]) for a in actions])
