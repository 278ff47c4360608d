"""The guided-training glue without Ray: the wrapper's start choice and the callbacks' bookkeeping."""

from __future__ import annotations

import types

import numpy as np
import pytest
from ray.rllib.env.single_agent_episode import SingleAgentEpisode
from scipy import stats

from pifuzz_rllib.core import domains
from pifuzz_rllib.rllib.callbacks import BUG_START, GuidedCallbacks, make_training_env, runner_stats
from pifuzz_rllib.training import GuidedTraining, uniform_starts


def test_an_episode_cut_by_sample_counts_its_whole_return():
    first = SingleAgentEpisode()
    first.add_env_reset(observation=np.zeros(2))
    for r in (1.0, 2.0):
        first.add_env_step(observation=np.zeros(2), action=0, reward=r)
    second = first.cut()  # RLlib continues an episode in a new chunk at every sample() boundary
    second.add_env_step(observation=np.zeros(2), action=0, reward=4.0, terminated=True)
    runner = types.SimpleNamespace()
    GuidedCallbacks().on_episode_end(episode=second, env_runner=runner, prev_episode_chunks=[first])
    assert runner_stats(runner)["returns"] == [7.0]


def test_bug_starts_are_counted_at_the_start_and_their_returns_are_left_out():
    episode = SingleAgentEpisode()
    episode.custom_data[BUG_START] = True
    episode.add_env_reset(observation=np.zeros(2))
    episode.add_env_step(observation=np.zeros(2), action=0, reward=1.0, terminated=True)
    runner, callbacks = types.SimpleNamespace(), GuidedCallbacks()
    callbacks.on_episode_start(episode=episode, env_runner=runner)
    callbacks.on_episode_end(episode=episode, env_runner=runner, prev_episode_chunks=[])
    assert runner_stats(runner) == {"returns": [], "bug_starts": 1, "bug_start_steps": 0}


def chunk(steps: int, bug_start: bool) -> SingleAgentEpisode:
    episode = SingleAgentEpisode()
    episode.custom_data[BUG_START] = bug_start
    episode.add_env_reset(observation=np.zeros(2))
    for _ in range(steps):
        episode.add_env_step(observation=np.zeros(2), action=0, reward=0.0)
    return episode


def test_the_env_steps_of_episodes_from_c_are_counted_per_sample_including_continued_chunks():
    runner, callbacks = types.SimpleNamespace(), GuidedCallbacks()
    bug, ordinary = chunk(3, True), chunk(5, False)
    callbacks.on_sample_end(env_runner=runner, samples=[bug, ordinary, chunk(2, True)])
    assert runner_stats(runner)["bug_start_steps"] == 3 + 2
    later = bug.cut()  # the next sample() continues the episode in a new chunk that inherits custom_data
    for _ in range(4):
        later.add_env_step(observation=np.zeros(2), action=0, reward=0.0)
    callbacks.on_sample_end(env_runner=runner, samples=[later, ordinary.cut()])
    assert runner_stats(runner)["bug_start_steps"] == 5 + 4


@pytest.fixture
def wrapper():
    domain = domains.get("goto-object")
    env = make_training_env(domain, seed=0, worker_index=1, env_number=0)
    env.reset(seed=5)
    return domain, env


def test_the_wrapper_restores_the_armed_state(wrapper):
    domain, env = wrapper
    env.step(2)
    state = domain.snapshot(env.env)
    expected = domain.restore(domain.make_env(), state)
    env.set_starts([state], p_star=1.0)
    assert env.toss()
    obs, info = env.reset()
    assert info == {BUG_START: True} and np.array_equal(obs, expected) and env.start_state is state


def test_the_coin_comes_up_with_probability_p_star(wrapper):
    domain, env = wrapper
    env.set_starts([domain.snapshot(env.env)], p_star=0.3)
    heads = sum(env.toss() for _ in range(20_000))
    assert abs(heads / 20_000 - 0.3) < 5 * np.sqrt(0.3 * 0.7 / 20_000)


def test_without_states_or_with_p_star_zero_the_env_resets_normally(wrapper):
    domain, env = wrapper
    env.set_starts([], p_star=1.0)
    assert not env.toss()
    env.set_starts([domain.snapshot(env.env)], p_star=0.0)
    assert not any(env.toss() for _ in range(1000))
    _, info = env.reset(seed=5)
    assert BUG_START not in info and env.start_state is None


def test_states_are_drawn_uniformly_from_the_broadcast_batch(wrapper):
    domain, env = wrapper
    batch = []
    for _ in range(3):
        env.step(0)
        batch.append(domain.snapshot(env.env))
    env.set_starts(batch, p_star=1.0)
    counts = np.zeros(3)
    for _ in range(9000):
        env.toss()
        counts[[i for i, s in enumerate(batch) if s is env.choice._armed][0]] += 1
    assert np.all(np.abs(counts / 9000 - 1 / 3) < 5 * np.sqrt(2 / 9 / 9000))


def some_states(domain, n=3, steps=2):
    """``n`` states a few random steps after seeded resets (what C could hold)."""
    env = domain.make_env()
    env.action_space.seed(0)
    states = []
    for k in range(n):
        env.reset(seed=100 + k)
        for _ in range(steps):
            env.step(env.action_space.sample())
        states.append(domain.snapshot(env))
    return states


def ordinary_starts(domain, states, p_star, n):
    """The first observations of a sub-env's first ``n`` ordinary starts, as RLlib drives it (a seeded first
    reset, then unseeded ones, the coin tossed before each); and the number of bug-state starts between."""
    env = make_training_env(domain, seed=3, worker_index=1, env_number=0)
    env.set_starts(states, p_star)
    env.action_space.seed(1)
    ordinary, bug_starts, seed = [], 0, 11
    while len(ordinary) < n:
        from_c = env.toss()
        obs, _ = env.reset(seed=seed)
        seed = None
        if from_c:
            bug_starts += 1
        else:
            ordinary.append(np.asarray(obs))
        env.step(env.action_space.sample())  # the episode runs on: its steps must not matter either
    return ordinary, bug_starts


@pytest.mark.parametrize("name", domains.names())
def test_ordinary_starts_are_the_same_whatever_bug_state_starts_came_between(name):
    domain = domains.get(name)
    standard, none = ordinary_starts(domain, [], 0.0, n=10)
    guided, bug_starts = ordinary_starts(domain, some_states(domain), 0.5, n=10)
    assert none == 0 and bug_starts > 0
    assert all(np.array_equal(g, s) for g, s in zip(guided, standard))  # (a) in order
    distinct = len({o.tobytes() for o in standard})
    assert len({o.tobytes() for o in guided}) == distinct >= 5  # (b) as diverse as at p* = 0


def test_control_starts_are_uniform_over_d_and_follow_the_seed():
    states = [{"i": i} for i in range(4)]
    draws = uniform_starts(states, 40_000, seed=3)
    counts = np.bincount([s["i"] for s in draws], minlength=4)
    assert stats.chisquare(counts).pvalue > 1e-3  # uniform, whatever a state's multiplicity in C would be
    assert uniform_starts(states, 50, seed=3) == draws[:50]  # the seed decides the batch
    assert uniform_starts(states, 50, seed=4) != draws[:50]


@pytest.mark.parametrize("mode", ["guided", "standard", "control"])
def test_each_mode_draws_its_starts_from_its_own_source(mode):
    c = types.SimpleNamespace(sample=lambda k, seed: [{"from": "C"}] * k)  # BugMultiset.sample: tests/test_multiset.py
    d = [{"from": "D", "pair": 0}, {"from": "D", "pair": 1}]
    run = types.SimpleNamespace(
        mode=mode, c=c, pool=types.SimpleNamespace(s=d), t=types.SimpleNamespace(starts_batch=64)
    )
    starts = GuidedTraining.starts(run, unique=1, seed=0)
    assert len(starts) == (0 if mode == "standard" else 64)
    assert {s["from"] for s in starts} == {"guided": {"C"}, "standard": set(), "control": {"D"}}[mode]
    if mode == "control":
        assert {s["pair"] for s in starts} == {0, 1}
    assert GuidedTraining.starts(run, unique=0, seed=0) == []  # none while C is empty, in every mode
