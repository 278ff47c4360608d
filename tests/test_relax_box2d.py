"""LunarLander and BipedalWalker: relaxations change the terrain only, in the easier direction."""

from __future__ import annotations

import numpy as np
import pytest

from pifuzz_rllib.core import domains
from pifuzz_rllib.core.domains.bipedal import DEFAULT_ROUGHNESS, regenerate_terrain
from pifuzz_rllib.core.domains.lunar_lander import PAD, H
from pifuzz_rllib.core.errors import NotRelaxable

TERRAIN_FIELDS = {
    "lunar-lander": {"override_at", "helipad_y", "terrain_y"},
    "bipedal": {"override_at", "terrain_y", "terrain_from"},
}


def state_after(name: str, steps: int, seed: int = 0):
    d = domains.get(name)
    env = d.make_env()
    env.reset(seed=seed)
    env.action_space.seed(seed)
    for _ in range(steps):
        env.step(env.action_space.sample())
    return d, env, d.snapshot(env)


def changed_fields(a: dict, b: dict) -> set[str]:
    return {k for k in a if not np.array_equal(np.asarray(a[k], dtype=object), np.asarray(b[k], dtype=object))}


@pytest.mark.parametrize("name", ["lunar-lander", "bipedal"])
def test_relaxation_changes_only_the_terrain(name):
    d, _, s = state_after(name, 10)
    relaxed = d.relax(s, np.random.default_rng(0))
    assert changed_fields(s, relaxed) == TERRAIN_FIELDS[name]
    assert relaxed["override_at"] == len(s["actions"])


@pytest.mark.parametrize("seed", range(5))
def test_lunar_pad_is_lowered_and_no_surface_point_rises(seed):
    d, _, s = state_after("lunar-lander", 10)
    relaxed = d.relax(s, np.random.default_rng(seed))
    assert H / 12 <= relaxed["helipad_y"] <= s["helipad_y"] == H / 4
    assert np.all(np.asarray(relaxed["terrain_y"]) <= np.asarray(s["terrain_y"]))
    pad = np.asarray(relaxed["terrain_y"])[PAD.start + 1 : PAD.stop - 1]
    assert np.all(pad == pad[0])


def test_lunar_lander_is_not_moved_but_reads_higher_above_the_lowered_pad():
    d, env, s = state_after("lunar-lander", 10)
    relaxed = d.relax(s, np.random.default_rng(1))
    a, b = d.make_env(), d.make_env()
    obs, obs_relaxed = d.restore(a, s), d.restore(b, relaxed)
    assert a.unwrapped.lander.position == b.unwrapped.lander.position
    assert np.array_equal(np.delete(obs, 1), np.delete(obs_relaxed, 1))
    assert obs_relaxed[1] > obs[1]


def test_bipedal_terrain_under_and_behind_the_walker_is_kept():
    d, _, s = state_after("bipedal", 30)
    relaxed = d.relax(s, np.random.default_rng(0))
    start = relaxed["terrain_from"]
    assert start * 14 / 30 > s["hull_x"]
    assert np.array_equal(relaxed["terrain_y"][:start], np.asarray(s["terrain_y"])[:start])
    assert not np.array_equal(relaxed["terrain_y"][start:], np.asarray(s["terrain_y"])[start:])


def test_bipedal_regenerated_terrain_is_smoother_than_the_default():
    terrain = np.full(200, 5.0)
    slope = {
        r: np.mean(
            [
                np.abs(np.diff(regenerate_terrain(terrain, 10, r, np.random.default_rng(k))[10:])).mean()
                for k in range(50)
            ]
        )
        for r in (0.7, DEFAULT_ROUGHNESS)
    }
    assert slope[0.7] < slope[DEFAULT_ROUGHNESS]


@pytest.mark.parametrize("name", ["lunar-lander", "bipedal"])
def test_a_relaxed_state_is_not_relaxed_again(name):
    d, _, s = state_after(name, 3)
    with pytest.raises(NotRelaxable):
        d.relax(d.relax(s, np.random.default_rng(0)), np.random.default_rng(1))


def test_bipedal_replay_is_exact_in_a_later_episode_of_a_reused_env():
    d = domains.get("bipedal")
    env = d.make_env()
    env.reset(seed=0)
    env.action_space.seed(0)

    def gentle():  # small torques: the walker stays up for a while
        return 0.3 * env.action_space.sample()

    for _ in range(2):  # several episodes on one env, as env runners do
        done = False
        while not done:
            _, _, term, trunc, _ = env.step(gentle())
            done = term or trunc
        env.reset()
    for _ in range(10):
        env.step(gentle())
    fresh = d.make_env()
    d.restore(fresh, d.snapshot(env))
    for a in [gentle() for _ in range(100)]:
        (o1, r1, t1, u1, _), (o2, r2, t2, u2, _) = env.step(a), fresh.step(a)
        assert (o1.tobytes(), r1, t1, u1) == (o2.tobytes(), r2, t2, u2)
        if t1 or u1:
            break
