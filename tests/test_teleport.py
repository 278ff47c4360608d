"""Box2D restores without replay (``restore_by: teleport``): near replay, records in the pool, replay fallbacks."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from pifuzz_rllib.core import domains
from pifuzz_rllib.core.config import DomainConfig
from pifuzz_rllib.core.domains import teleport
from pifuzz_rllib.core.domains.teleport import Box2DTeleport, teleport_fields, teleport_works
from pifuzz_rllib.core.errors import PifuzzError
from pifuzz_rllib.core.fuzzer import Pool
from pifuzz_rllib.io.pool import read_pool, to_table, write_pool

NAMES = ["lunar-lander", "bipedal"]


@pytest.fixture(autouse=True)
def fresh_check():
    """Each test runs the start-up check anew (it is cached per process)."""
    teleport_works.cache_clear()
    yield
    teleport_works.cache_clear()


def state_after(d, steps: int, seed: int = 0, action=None):
    """``d``'s env after ``steps`` actions from a reset (``action``, or seeded random ones), its record and its
    observation."""
    env = d.make_env()
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(seed)
    for _ in range(steps):
        obs = env.step(env.action_space.sample() if action is None else action)[0]
    return env, d.snapshot(env), obs


def observations(env, actions) -> np.ndarray:
    return np.array([env.step(a)[0] for a in actions])


def restored(d, state, seed: int = 7):
    """A fresh env of ``d`` reset elsewhere, then restored into ``state``, and the observation there."""
    env = d.make_env()
    env.reset(seed=seed)
    return env, d.restore(env, state)


def test_a_free_flight_lander_teleports_to_within_float32_rounding_of_replay():
    d = domains.get("lunar-lander", restore_by="teleport")
    original, state, obs = state_after(d, 15, action=2)  # main engine: up, away from the ground
    env, teleported = restored(d, state)
    assert d.replay_steps(state) == 0
    assert np.array_equal(teleported, obs)  # every observed value is written exactly
    actions = [2, 0, 1, 3, 0] * 10
    a, b = observations(original, actions), observations(env, actions)
    assert np.max(np.abs(a - b)) < 1e-4


@pytest.mark.parametrize("name", NAMES)
def test_the_teleported_observation_is_the_replayed_one(name):
    replay, tele = domains.get(name), domains.get(name, restore_by="teleport")
    _, state, _ = state_after(tele, 25)
    assert np.array_equal(restored(tele, state)[1], restored(replay, state)[1])


@pytest.mark.parametrize("name", NAMES)
def test_a_snapshot_after_a_teleport_is_the_record(name):
    d = domains.get(name, restore_by="teleport")
    _, state, _ = state_after(d, 25)
    env, _ = restored(d, state)
    again = d.snapshot(env)
    assert json.dumps(again, default=np.ndarray.tolist) == json.dumps(state, default=np.ndarray.tolist)


@pytest.mark.parametrize("name", NAMES)
def test_a_relaxed_state_teleports_onto_the_relaxed_terrain_as_replay_restores_it(name):
    d = domains.get(name, restore_by="teleport")
    _, state, _ = state_after(d, 25)
    relaxed = d.relax(state, np.random.default_rng(0))
    assert np.array_equal(restored(d, relaxed)[1], restored(domains.get(name), relaxed)[1])
    assert d.replay_steps(relaxed) == 0


@pytest.mark.parametrize("name", NAMES)
def test_replay_records_leave_the_teleport_fields_null(name):
    _, state, _ = state_after(domains.get(name), 10)
    assert all(state[k] is None for k in teleport_fields(domains.domain_class(name).env_attributes))


@pytest.mark.parametrize("name", NAMES)
def test_records_round_trip_through_the_pool_file_and_still_teleport(name, tmp_path):
    d = domains.get(name, restore_by="teleport")
    _, state, _ = state_after(d, 25)
    relaxed = d.relax(state, np.random.default_rng(0))
    write_pool(tmp_path / "pool.parquet", Pool(d, [relaxed], [state], np.zeros((1, 1), np.float32)))
    back = read_pool(tmp_path / "pool.parquet", expect=d)
    assert back.s[0]["bodies"] == list(state["bodies"]) and back.s[0]["np_random"] == state["np_random"]
    assert d.replay_steps(back.s[0]) == 0
    assert np.array_equal(restored(d, back.s[0])[1], restored(d, state)[1])


def without_teleport_fields(table: pa.Table, d) -> pa.Table:
    """``table`` as a pool file written before the teleport fields existed."""
    new = set(teleport_fields(d.env_attributes))

    def old(column):
        c = column.combine_chunks()
        keep = [f for f in c.type if f.name not in new]
        return pa.StructArray.from_arrays([c.field(f.name) for f in keep], fields=keep)

    columns = [old(table[n]) if n in ("s", "s_relaxed") else table[n] for n in table.column_names]
    schema = pa.schema([f.with_type(c.type) for f, c in zip(table.schema, columns)], metadata=table.schema.metadata)
    return pa.Table.from_arrays(columns, schema=schema)


@pytest.mark.parametrize("name", NAMES)
def test_an_old_pool_without_the_fields_reads_and_restores_by_replay(name, tmp_path):
    d = domains.get(name, restore_by="teleport")
    original, state, _ = state_after(d, 25)
    pool = Pool(d, [d.relax(state, np.random.default_rng(0))], [state], np.zeros((1, 1), np.float32))
    pq.write_table(without_teleport_fields(to_table(pool), d), tmp_path / "old.parquet")
    back = read_pool(tmp_path / "old.parquet", expect=d).s[0]
    assert back["bodies"] is None and d.replay_steps(back) == len(state["actions"])
    env, obs = restored(d, back)
    space = original.action_space
    actions = [space.sample() for _ in range(30)]
    assert np.array_equal(observations(env, actions), observations(original, actions))  # replay is exact


def test_a_failing_start_up_check_warns_once_and_restores_by_replay(monkeypatch):
    def lost_write(self, u, state):
        raise AttributeError("'LunarLander' object has no attribute 'prev_shaping'")

    monkeypatch.setattr(Box2DTeleport, "_write_attributes", lost_write)
    d, replay = domains.get("lunar-lander", restore_by="teleport"), domains.get("lunar-lander")
    original, state, _ = state_after(d, 25)
    with pytest.warns(RuntimeWarning, match="restore_by teleport does not work.*restoring by replay"):
        env, obs = restored(d, state)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        other, _ = restored(d, state)
    assert d.replay_steps(state) == len(state["actions"])
    twin, twin_obs = restored(replay, state)
    assert np.array_equal(obs, twin_obs)
    actions = [0, 2, 1, 3] * 10
    assert np.array_equal(observations(env, actions), observations(twin, actions))
    assert np.array_equal(observations(other, actions), observations(original, actions))


def test_the_start_up_check_finds_a_teleport_whose_attributes_are_not_written(monkeypatch):
    monkeypatch.setattr(Box2DTeleport, "_write_attributes", lambda self, u, state: None)
    d = domains.get("lunar-lander", restore_by="teleport")
    assert teleport.teleport_error(d, 0) is not None
    assert teleport.teleport_error(domains.get("bipedal", restore_by="teleport"), 1) is not None


@pytest.mark.parametrize("name", NAMES)
def test_the_start_up_check_passes_here(name):
    assert teleport_works(domains.get(name, restore_by="teleport"))


def test_the_option_is_recorded_in_the_pool_header_and_a_pool_is_used_with_its_own(tmp_path):
    d = domains.get("bipedal", restore_by="teleport")
    _, state, _ = state_after(d, 10)
    write_pool(tmp_path / "pool.parquet", Pool(d, [state], [state], np.zeros((1, 1), np.float32)))
    meta = pq.read_schema(tmp_path / "pool.parquet").metadata
    assert json.loads(meta[b"pifuzz.domain_options"])["restore_by"] == "teleport"
    with pytest.raises(PifuzzError, match="restore_by"):
        read_pool(tmp_path / "pool.parquet", expect=domains.get("bipedal"))


def test_the_option_comes_from_the_config_and_other_values_are_refused():
    assert DomainConfig(name="lunar-lander", options={"restore_by": "teleport"}).build().restore_by == "teleport"
    assert domains.get("lunar-lander").restore_by == "replay"
    with pytest.raises(ValueError, match="restore_by must be one of replay, teleport"):
        domains.get("bipedal", restore_by="copy")
