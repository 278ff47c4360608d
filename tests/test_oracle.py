"""The test oracle: exact verdicts, common random numbers, early exit, batching."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import toy

from pifuzz_rllib import domains
from pifuzz_rllib.config import FuzzConfig
from pifuzz_rllib.errors import PifuzzError
from pifuzz_rllib.fuzzer import fuzz
from pifuzz_rllib.policies import batched
from pifuzz_rllib.oracle import LockstepRunner, OracleSettings, is_bug, run_seed, settles_not_bug

XS = list(range(0, 10))  # s at x = 0..9: s' is odd (a bug for odd_trap) exactly when x is even


def verdicts(policy, settings=OracleSettings(runs=4), xs=XS):
    return LockstepRunner(toy.Line(), policy, settings).test(toy.line_pairs(xs))


# -- the verdict, by hand ----------------------------------------------------------


@pytest.mark.parametrize(
    "relaxed, original, bug",
    [
        ([1.0, 2.0], [1.5, 2.5], True),  # every run from s' is worse
        ([1.0, 2.5], [1.5, 2.5], False),  # a tie is not worse
        ([1.0, 3.0], [1.5, 2.5], False),  # one run from s' is better
        ([-0.3], [0.9], True),
    ],
)
def test_a_bug_needs_every_run_from_s_relaxed_to_be_strictly_worse(relaxed, original, bug):
    assert is_bug(relaxed, original) is bug


def test_one_run_that_is_not_worse_settles_the_verdict():
    assert settles_not_bug(2.5, 2.5) and settles_not_bug(3.0, 2.5) and not settles_not_bug(2.0, 2.5)


def test_the_verdict_needs_paired_runs():
    with pytest.raises(ValueError):
        is_bug([1.0], [1.0, 2.0])


# -- policies with known flaws ---------------------------------------------------------


def test_the_flawed_policy_is_caught_exactly_in_its_flawed_states():
    bugs = [r.pair_id for r in verdicts(toy.odd_trap) if r.bug]
    assert bugs == [i for i, x in enumerate(XS) if (x + 1) % 2 == 1 and x + 1 < toy.GOAL]


def test_a_policy_without_the_flaw_has_no_bugs():
    assert not any(r.bug for r in verdicts(toy.forward))


def test_runs_from_s_and_s_relaxed_share_their_seeds():
    for r in verdicts(toy.odd_trap, OracleSettings(runs=3, seed=5)):
        assert r.seeds == [run_seed(5, r.pair_id, i) for i in range(r.runs)]


def test_a_bug_is_confirmed_by_all_n_runs_and_a_non_bug_stops_at_its_first_settling_run():
    for r in verdicts(toy.odd_trap, OracleSettings(runs=4)):
        if r.bug:
            assert r.runs == 4 and all(a < b for a, b in zip(r.returns_relaxed, r.returns))
        else:
            assert settles_not_bug(r.returns_relaxed[-1], r.returns[-1])
            assert not any(settles_not_bug(a, b) for a, b in zip(r.returns_relaxed[:-1], r.returns[:-1]))


def test_without_early_exit_every_pair_gets_n_runs_and_the_same_verdicts():
    early = verdicts(toy.odd_trap, OracleSettings(runs=4))
    full = verdicts(toy.odd_trap, OracleSettings(runs=4, early_exit=False))
    assert [r.runs for r in full] == [4] * len(XS)
    assert [r.bug for r in early] == [r.bug for r in full]
    assert sum(r.runs for r in early) < sum(r.runs for r in full)


def test_verdicts_do_not_depend_on_the_batch_size():
    small = verdicts(toy.odd_trap, OracleSettings(runs=3, batch=2))
    large = verdicts(toy.odd_trap, OracleSettings(runs=3, batch=64))
    outcomes = [[(r.bug, r.returns, r.returns_relaxed) for r in results] for results in (small, large)]
    assert outcomes[0] == outcomes[1]


def test_the_return_is_undiscounted_by_default_and_discounted_on_request():
    gamma = 0.9
    pairs = toy.line_pairs([6])
    plain = LockstepRunner(toy.Line(), toy.forward, OracleSettings(runs=1)).test(pairs)[0]
    discounted = LockstepRunner(toy.Line(), toy.forward, OracleSettings(runs=1, discount=gamma)).test(pairs)[0]
    d, env = toy.Line(), toy.LineWorld()
    d.restore(env, pairs[0][2], seed=plain.seeds[0])
    rewards, done = [], False
    while not done:
        _, r, term, trunc, _ = env.step(1)
        rewards.append(r)
        done = term or trunc
    assert plain.returns[0] == pytest.approx(sum(rewards), abs=1e-12)
    assert discounted.returns[0] == pytest.approx(sum(gamma**t * r for t, r in enumerate(rewards)), abs=1e-12)


def test_expected_reward_episodes_start_from_ordinary_resets():
    runner = LockstepRunner(toy.Line(), toy.forward, OracleSettings(batch=4))
    returns, steps = runner.reset_returns([1, 2, 3])
    env = toy.LineWorld()
    for seed, ret in zip([1, 2, 3], returns):
        env.reset(seed=seed)
        total, done = 0.0, False
        while not done:
            _, r, term, trunc, _ = env.step(1)
            total += r
            done = term or trunc
        assert ret == pytest.approx(total, abs=1e-12)
    assert steps > 0


# -- bad policies --------------------------------------------------------------------


def test_a_policy_that_raises_is_named_in_one_error():
    def broken(obs):
        raise RuntimeError("weights missing")

    with pytest.raises(PifuzzError, match="my-policy raised RuntimeError: weights missing"):
        LockstepRunner(toy.Line(), broken, OracleSettings(), name="my-policy").test(toy.line_pairs([1]))


@pytest.mark.parametrize("bad", [lambda o: np.full(len(o), 7), lambda o: np.ones((len(o), 2), dtype=np.int64),
                                 lambda o: np.full(len(o), 0.5)])
def test_actions_that_do_not_fit_the_action_space_are_refused(bad):
    with pytest.raises(PifuzzError, match="do not fit the action space Discrete"):
        LockstepRunner(toy.Line(), bad, OracleSettings(), name="p").test(toy.line_pairs([1]))


# -- every domain ------------------------------------------------------------------------


def linear_policy(env, seed: int):
    """A fixed random linear policy, one observation at a time: deterministic, valid for the space."""
    w = np.random.default_rng(seed).normal(size=(8, env.observation_space.shape[0])).astype(np.float32)
    space = env.action_space

    def policy(obs):
        z = w @ obs
        if isinstance(space, gym.spaces.Discrete):
            return int(np.argmax(z[: space.n]))
        return np.tanh(z[: space.shape[0]]).astype(np.float32)

    return batched(policy)


@pytest.mark.parametrize("name", domains.names())
def test_early_exit_gives_the_same_verdicts_on_every_domain(name):
    d = domains.get(name)
    slow = name in ("highway", "intersection")  # tens of ms a step
    pool = fuzz(d, FuzzConfig(pairs=2 if slow else 4, ct=0.0, fmb=3), seed=1)
    pairs = [(i, pool.s_relaxed[i], pool.s[i]) for i in range(len(pool))]
    policy = linear_policy(d.make_env(), seed=2)
    early = LockstepRunner(d, policy, OracleSettings(runs=2, batch=8)).test(pairs)
    full = LockstepRunner(d, policy, OracleSettings(runs=2, batch=8, early_exit=False)).test(pairs)
    assert [r.bug for r in early] == [r.bug for r in full]
    assert [r.returns[: r.runs] for r in early] == [f.returns[: r.runs] for r, f in zip(early, full)]
