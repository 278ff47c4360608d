"""The traffic domains' numpy Kinematics observation equals highway-env's, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
from highway_env.envs.common.observation import KinematicObservation

from pifuzz_rllib.core import domains
from pifuzz_rllib.core.domains.kinematics import NumpyKinematics

CASES = [
    ("highway", {"sim": "highway-env"}),  # features_range left to highway-env's lane-based default
    ("intersection", {}),  # absolute coordinates, padding rows (15 slots)
    ("intersection", {"absolute": False, "see_behind": True, "observe_intentions": True}),
]


def steps(name: str, options: dict, episodes: int):
    """(env, observation) after every step of ``episodes`` episodes of uniform random actions."""
    env = domains.get(name, **options).make_env()
    rng = np.random.default_rng(0)
    for seed in range(episodes):
        env.reset(seed=seed)
        done = False
        while not done:
            obs, _, terminated, truncated, _ = env.step(int(rng.integers(env.action_space.n)))
            done = terminated or truncated
            yield env, obs


@pytest.mark.parametrize(("name", "options"), CASES)
def test_observation_equals_highway_envs_at_every_step(name, options):
    n = 0
    for env, obs in steps(name, options, episodes=4):
        obs_type = env.unwrapped.observation_type
        assert type(obs_type) is NumpyKinematics
        library = KinematicObservation.observe(obs_type)
        ours = obs_type.observe()
        assert ours.dtype == library.dtype == np.float32
        assert np.array_equal(ours, library)
        assert np.array_equal(obs, library.ravel())  # what the policy sees
        n += 1
    assert n >= 20


def test_shuffled_order_is_left_to_highway_env():
    env = domains.get("highway", sim="highway-env").make_env()
    env.reset(seed=0)
    obs_type = env.unwrapped.observation_type
    obs_type.order = "shuffled"
    assert not obs_type.covers()
    state = env.unwrapped.np_random.bit_generator.state
    ours = obs_type.observe()
    env.unwrapped.np_random.bit_generator.state = state
    assert np.array_equal(ours, KinematicObservation.observe(obs_type))
