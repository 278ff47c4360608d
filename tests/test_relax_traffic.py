"""intersection and highway: relaxation removes ``remove`` observed non-ego vehicles, nothing else."""

from __future__ import annotations

import functools

import numpy as np
import pyarrow as pa
import pytest

from pifuzz_rllib.core import domains
from pifuzz_rllib.core.domains.traffic import VEHICLE_TYPE
from pifuzz_rllib.core.errors import NotRelaxable

NAMES = ["intersection", "highway"]


@functools.cache
def _state(name: str, remove: int = 2, seed: int = 0):
    d = domains.get(name, remove=remove)
    env = d.make_env()
    env.reset(seed=seed)
    for _ in range(3):
        env.step(1)  # IDLE: the ego keeps going, the scene stays populated
    return d, d.snapshot(env)


def plain(vehicle: dict) -> dict:
    """A vehicle record as plain Python values, comparable with ``==``."""
    return pa.array([vehicle], type=VEHICLE_TYPE).to_pylist()[0]


def vehicles(s) -> list[dict]:
    return [plain(v) for v in s["vehicles"]]


def egos(s) -> list[dict]:
    return [plain(s["vehicles"][i]) for i in s["controlled"]]


def others(s) -> list[dict]:
    return [plain(v) for i, v in enumerate(s["vehicles"]) if i not in set(s["controlled"])]


def relaxed(name: str, seed: int = 0, remove: int = 2):
    d, s = _state(name, remove)
    return d, s, d.relax(s, np.random.default_rng(seed))


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("remove", [1, 2, 3])
def test_exactly_remove_other_vehicles_vanish(name, remove):
    _, s, r = relaxed(name, remove=remove)
    assert len(others(s)) > remove
    assert len(others(r)) == len(others(s)) - remove


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("seed", range(3))
def test_remaining_vehicles_are_unchanged_and_in_order(name, seed):
    _, s, r = relaxed(name, seed)
    original, kept = vehicles(s), vehicles(r)
    it = iter(original)
    assert all(any(v == w for w in it) for v in kept)  # kept is a subsequence of original


@pytest.mark.parametrize("name", NAMES)
def test_ego_is_unchanged(name):
    _, s, r = relaxed(name)
    assert egos(r) == egos(s)


@pytest.mark.parametrize("name", NAMES)
def test_counters_and_rng_are_unchanged(name):
    d, s, r = relaxed(name)
    rest = [k for k in d.state_type.names if k not in ("vehicles", "controlled")]
    assert {k: r[k] for k in rest} == {k: s[k] for k in rest}


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("seed", range(3))
def test_removed_vehicles_are_ones_the_ego_observes(name, seed):
    d, s, r = relaxed(name, seed)
    observed = [plain(s["vehicles"][i]) for i in d.observed_others(s)]
    removed = [v for v in others(s) if v not in others(r)]
    assert removed and all(v in observed for v in removed)


@pytest.mark.parametrize("name", NAMES)
def test_relaxation_changes_what_the_ego_sees(name):
    d, s, r = relaxed(name)
    env = d.make_env()
    before = np.asarray(d.restore(env, s)).copy()
    after = np.asarray(d.restore(env, r))
    assert not np.array_equal(before, after)


@pytest.mark.parametrize("name", NAMES)
def test_only_the_ego_left_is_not_relaxable(name):
    d, s = _state(name)
    ego_only = {
        **s,
        "vehicles": [s["vehicles"][i] for i in s["controlled"]],
        "controlled": list(range(len(s["controlled"]))),
    }
    with pytest.raises(NotRelaxable):
        d.relax(ego_only, np.random.default_rng(0))


@pytest.mark.parametrize("name", NAMES)
def test_relaxing_down_to_the_ego_then_raises(name):
    d, s = _state(name)
    rng = np.random.default_rng(0)
    for _ in range(len(s["vehicles"])):
        try:
            s = d.relax(s, rng)
        except NotRelaxable:
            break
    else:
        pytest.fail("relax never raised NotRelaxable")
    assert others(s) == []


def test_intersection_constants_do_not_leak_into_idm_vehicle():
    from highway_env.vehicle.behavior import IDMVehicle

    from pifuzz_rllib.core.domains.intersection import IntersectionIDMVehicle

    _state("intersection")
    assert (IDMVehicle.DISTANCE_WANTED, IDMVehicle.COMFORT_ACC_MAX, IDMVehicle.COMFORT_ACC_MIN) == (10.0, 3.0, -5.0)
    assert (IntersectionIDMVehicle.DISTANCE_WANTED, IntersectionIDMVehicle.COMFORT_ACC_MAX) == (7, 6)


def test_relative_coordinates_are_the_absolute_ones_minus_the_egos():
    _, s = _state("intersection", seed=1)
    absolute = domains.get("intersection")
    relative = domains.get("intersection", absolute=False)
    a = absolute.restore(absolute.make_env(), s).reshape(15, 7)
    r = relative.restore(relative.make_env(), s).reshape(15, 7)
    present = a[1:, 0] == 1
    expected = a[1:, 1:5] - a[0, 1:5]  # x, y, vx, vy, normalised by the same ranges
    unclipped = present[:, None] & (np.abs(expected) < 0.99)
    assert present.sum() >= 5 and unclipped.sum() >= 15
    assert np.allclose(r[1:, 1:5][unclipped], expected[unclipped], atol=1e-6)
    assert np.array_equal(r[0], a[0])  # the ego's own row stays absolute
    assert np.array_equal(r[1:, 5:], a[1:, 5:])  # headings are not shifted


def test_see_behind_observes_and_relaxes_more_vehicles():
    _, s = _state("intersection", seed=5)
    ahead, behind = domains.get("intersection"), domains.get("intersection", see_behind=True)
    assert set(ahead.observed_others(s)) < set(behind.observed_others(s))
    assert ahead.restore(ahead.make_env(), s)[::7].sum() < behind.restore(behind.make_env(), s)[::7].sum()


def test_observe_intentions_adds_where_each_observed_vehicle_goes():
    _, s = _state("intersection", seed=1)
    plain_domain, intentions = domains.get("intersection"), domains.get("intersection", observe_intentions=True)
    env = intentions.make_env()
    obs = intentions.restore(env, s).reshape(15, 9)
    assert np.array_equal(obs[:, :7], plain_domain.restore(plain_domain.make_env(), s).reshape(15, 7))
    u = env.unwrapped
    observed = [u.vehicle] + [u.road.vehicles[i] for i in intentions.observed_others(s)]
    expected = np.array([v.destination_direction for v in observed], dtype=np.float32)
    present = obs[:, 0] == 1
    assert present.sum() == len(observed) >= 5
    rows = obs[present, 7:]
    assert np.allclose(np.linalg.norm(rows, axis=1), 1.0, atol=1e-5)  # unit vectors, not the zeros of "off"
    assert np.allclose(rows[np.lexsort(rows.T)], expected[np.lexsort(expected.T)], atol=1e-6)
    assert np.all(obs[~present] == 0)


def test_connected_lanes_let_traffic_see_leaders_on_the_next_segment():
    off, on = domains.get("intersection"), domains.get("intersection", neighbour_vehicles_connected_lanes=True)
    seen_across = 0
    for seed in range(4):
        _, s = _state("intersection", seed=seed)
        env_off, env_on = off.make_env(), on.make_env()
        off.restore(env_off, s)
        on.restore(env_on, s)
        road_off, road_on = env_off.unwrapped.road, env_on.unwrapped.road
        assert not road_off.neighbour_vehicles_connected_lanes and road_on.neighbour_vehicles_connected_lanes
        for v_off, v_on in zip(road_off.vehicles, road_on.vehicles):
            front_off, front_on = road_off.neighbour_vehicles(v_off)[0], road_on.neighbour_vehicles(v_on)[0]
            if front_off is not None:  # a leader on the vehicle's own segment is still the leader
                assert front_on is not None and road_on.vehicles.index(front_on) == road_off.vehicles.index(front_off)
            elif front_on is not None:  # a leader only the connected search finds: on a segment that follows
                net = road_on.network
                assert not net.get_lane(v_on.lane_index).on_lane(front_on.position, margin=1)
                assert any(
                    lane.on_lane(front_on.position, margin=1)
                    for lanes in net.graph[v_on.lane_index[1]].values()
                    for lane in lanes
                )
                seen_across += 1
    assert seen_across >= 1, seen_across
