"""The test oracle: exact verdicts, common random numbers, early exit, batching."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import toy

from pifuzz_rllib.core import domains
from pifuzz_rllib.core.config import FuzzConfig
from pifuzz_rllib.core.domains.base import FAILURE, SUCCESS, TIMEOUT
from pifuzz_rllib.core.errors import PifuzzError
from pifuzz_rllib.core.fuzzer import fuzz
from pifuzz_rllib.core.oracle import VERDICTS, LockstepRunner, OracleSettings, is_bug, run_seed, witnesses
from pifuzz_rllib.core.policies import batched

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


def test_one_run_that_is_not_worse_settles_the_return_verdict():
    assert not witnesses("return", 2.5, 2.5) and not witnesses("return", 3.0, 2.5) and witnesses("return", 2.0, 2.5)


S, F, T = SUCCESS, FAILURE, TIMEOUT


@pytest.mark.parametrize(
    "relaxed, original, o_relaxed, o, verdict, bug",
    [
        # a doomed s: the lander crashes from s and, harder, from s' in every run
        ([-150.0, -160.0], [-100.0, -110.0], [F, F], [F, F], "return", True),
        ([-150.0, -160.0], [-100.0, -110.0], [F, F], [F, F], "return_solved", False),
        ([-150.0, -160.0], [-100.0, -110.0], [F, F], [F, F], "outcome", False),
        # solved from s, worse from s' (still solved): a bug by the returns, not by the outcomes
        ([180.0, 190.0], [250.0, 240.0], [S, S], [S, S], "return_solved", True),
        ([180.0, 190.0], [250.0, 240.0], [S, S], [S, S], "outcome", False),
        # one run from s not solved: no return_solved bug
        ([180.0, -90.0], [250.0, -80.0], [S, F], [S, F], "return_solved", False),
        # solved from s, failed or timed out from s' in every run: an outcome bug, whatever the returns
        ([-20.0, 300.0], [250.0, 240.0], [F, T], [S, S], "outcome", True),
        ([-20.0, 300.0], [250.0, 240.0], [F, T], [S, S], "return", False),
        # one run solved from s' too: no outcome bug
        ([-20.0, 200.0], [250.0, 240.0], [F, S], [S, S], "outcome", False),
    ],
)
def test_each_verdict_by_hand(relaxed, original, o_relaxed, o, verdict, bug):
    assert is_bug(relaxed, original, verdict, o_relaxed, o) is bug


def test_the_verdict_needs_paired_runs_and_the_outcome_verdicts_need_outcomes():
    with pytest.raises(ValueError):
        is_bug([1.0], [1.0, 2.0])
    with pytest.raises(ValueError, match="outcome"):
        is_bug([1.0], [2.0], "return_solved")
    with pytest.raises(ValueError, match="verdict must be one of"):
        witnesses("margin", 1.0, 2.0)


# -- policies with known flaws ---------------------------------------------------------


def test_the_flawed_policy_is_caught_exactly_in_its_flawed_states():
    bugs = [r.pair_id for r in verdicts(toy.odd_trap) if r.bug]
    assert bugs == [i for i, x in enumerate(XS) if (x + 1) % 2 == 1 and x + 1 < toy.GOAL]


def test_a_policy_without_the_flaw_has_no_bugs():
    assert not any(r.bug for r in verdicts(toy.forward))


def test_runs_from_s_and_s_relaxed_share_their_seeds():
    for r in verdicts(toy.odd_trap, OracleSettings(runs=3, seed=5)):
        assert r.seeds == [run_seed(5, r.pair_id, i) for i in range(r.runs)]


def settled_by(r, i: int) -> set[str]:
    """The verdicts that run i of a pair's result settles as "not a bug"."""
    return {
        v
        for v in VERDICTS
        if not witnesses(v, r.returns_relaxed[i], r.returns[i], r.outcomes_relaxed[i], r.outcomes[i])
    }


def test_a_bug_is_confirmed_by_all_n_runs_and_a_non_bug_stops_once_every_verdict_is_settled():
    for r in verdicts(toy.odd_trap, OracleSettings(runs=4)):
        settled = [settled_by(r, i) for i in range(r.runs)]
        if any(r.verdicts.values()):
            assert r.runs == 4
        else:
            assert set().union(*settled) == set(VERDICTS)
            assert set().union(*settled[:-1]) != set(VERDICTS)  # the run before did not settle them all
        assert r.bug is r.verdicts["return"]


def test_the_toy_flaw_is_a_bug_under_every_verdict():
    # odd_trap: from an even s it reaches the goal; from the odd s' it oscillates until the time limit
    results = verdicts(toy.odd_trap, OracleSettings(runs=3, verdict="outcome"))
    assert [r.pair_id for r in results if r.bug] == [i for i, x in enumerate(XS) if x % 2 == 0 and x + 1 < toy.GOAL]
    for r in results:
        assert r.verdicts == dict.fromkeys(VERDICTS, r.bug)
        if r.bug:
            assert r.outcomes == [SUCCESS] * 3 and r.outcomes_relaxed == [TIMEOUT] * 3


@pytest.mark.parametrize("verdict", VERDICTS)
def test_the_verdict_that_counts_chooses_among_verdicts_that_disagree(verdict):
    pool = toy.disagreeing_pool()
    pairs = [(i, pool.s_relaxed[i], pool.s[i]) for i in range(len(pool))]
    results = LockstepRunner(pool.domain, toy.descend, OracleSettings(runs=3, verdict=verdict)).test(pairs)
    assert {v: [r.pair_id for r in results if r.verdicts[v]] for v in VERDICTS} == toy.DISAGREEING_BUGS
    assert [r.pair_id for r in results if r.bug] == toy.DISAGREEING_BUGS[verdict]


def test_without_early_exit_every_pair_gets_n_runs_and_the_same_verdicts():
    early = verdicts(toy.odd_trap, OracleSettings(runs=4))
    full = verdicts(toy.odd_trap, OracleSettings(runs=4, early_exit=False))
    assert [r.runs for r in full] == [4] * len(XS)
    assert [r.verdicts for r in early] == [r.verdicts for r in full]
    assert sum(r.runs for r in early) < sum(r.runs for r in full)


def test_where_the_runs_repeat_one_episode_a_greedy_policy_runs_each_pair_once_with_the_verdicts_of_n_runs():
    sure = toy.SureLine()
    pairs = toy.line_pairs(XS)
    once = LockstepRunner(sure, toy.odd_trap, OracleSettings(runs=4)).test(pairs)
    full = LockstepRunner(sure, toy.odd_trap, OracleSettings(runs=4, early_exit=False)).test(pairs)
    assert [r.runs for r in once] == [1] * len(XS)
    assert all(len(set(r.returns)) == 1 and len(set(r.returns_relaxed)) == 1 for r in full)  # one episode, 4 times
    assert [r.verdicts for r in once] == [r.verdicts for r in full]
    assert [r.pair_id for r in once if r.bug] == [i for i, x in enumerate(XS) if x % 2 == 0]
    # where the dynamics draw random numbers, a bug still needs all N runs
    slipping = LockstepRunner(toy.Line(), toy.odd_trap, OracleSettings(runs=4)).test(pairs)
    assert {r.runs for r in slipping if r.bug} == {4}


def test_verdicts_do_not_depend_on_the_batch_size():
    small = verdicts(toy.odd_trap, OracleSettings(runs=3, batch=2))
    large = verdicts(toy.odd_trap, OracleSettings(runs=3, batch=64))
    outcomes = [
        [(r.verdicts, r.returns, r.returns_relaxed, r.outcomes, r.outcomes_relaxed) for r in results]
        for results in (small, large)
    ]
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
    returns, outcomes, steps = runner.reset_returns([1, 2, 3])
    env = toy.LineWorld()
    for seed, ret, outcome in zip([1, 2, 3], returns, outcomes):
        env.reset(seed=seed)
        total, done = 0.0, False
        while not done:
            _, r, term, trunc, _ = env.step(1)
            total += r
            done = term or trunc
        assert ret == pytest.approx(total, abs=1e-12)
        assert outcome == (SUCCESS if term else TIMEOUT)
    assert steps > 0


# -- bad policies --------------------------------------------------------------------


def test_a_policy_that_raises_is_named_in_one_error():
    def broken(obs):
        raise RuntimeError("weights missing")

    with pytest.raises(PifuzzError, match="my-policy raised RuntimeError: weights missing"):
        LockstepRunner(toy.Line(), broken, OracleSettings(), name="my-policy").test(toy.line_pairs([1]))


@pytest.mark.parametrize(
    "bad, message",
    [
        (
            lambda o: np.full(len(o), 7),
            r"^p: policy action 7 is outside the action space Discrete\(2\) \(actions 0 to 1\)$",
        ),
        (lambda o: np.ones((len(o), 2), dtype=np.int64), "do not fit the action space Discrete"),
        (
            lambda o: np.full(len(o), 0.5),
            r"^p: policy actions of dtype float64 are not integers, as Discrete\(2\) needs$",
        ),
    ],
)
def test_actions_that_do_not_fit_the_action_space_are_refused(bad, message):
    with pytest.raises(PifuzzError, match=message):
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
    assert [r.verdicts for r in early] == [r.verdicts for r in full]
    assert [r.returns[: r.runs] for r in early] == [f.returns[: r.runs] for r, f in zip(early, full)]
    assert all(set(r.outcomes + r.outcomes_relaxed) <= {SUCCESS, FAILURE, TIMEOUT} for r in full)
    if not d.random_after_restore:  # the runs of a pair repeat one episode, so the first settles it
        assert [r.runs for r in early] == [1] * len(pairs)
        assert all(len(set(f.returns)) == 1 and len(set(f.returns_relaxed)) == 1 for f in full)


def test_pairs_given_as_an_iterator_are_read_as_slots_free_up_with_the_same_verdicts():
    read, seen_at_first_verdict = [], []

    def pairs():
        for pair in toy.line_pairs(XS):
            read.append(pair[0])
            yield pair

    settings = OracleSettings(runs=4, batch=4)  # two pairs' runs at a time
    runner = LockstepRunner(toy.Line(), toy.odd_trap, settings)
    lazy = runner.test(pairs(), lambda r: seen_at_first_verdict.append(len(read)))
    assert seen_at_first_verdict[0] < len(XS)  # not read all at once
    eager = LockstepRunner(toy.Line(), toy.odd_trap, settings).test(toy.line_pairs(XS))
    assert [(r.pair_id, r.bug, r.returns, r.returns_relaxed) for r in lazy] == [
        (r.pair_id, r.bug, r.returns, r.returns_relaxed) for r in eager
    ]


def test_a_runner_that_holds_h_pairs_reads_the_next_only_when_fewer_are_unsettled():
    read, settled, most = [], [], [0]

    def pairs():
        for pair in toy.line_pairs(XS):
            most[0] = max(most[0], len(read) + 1 - len(settled))  # unsettled once this one is read
            read.append(pair[0])
            yield pair

    settings = OracleSettings(runs=4, batch=16)  # room for 8 pairs' runs
    held = LockstepRunner(toy.Line(), toy.odd_trap, settings).test(pairs(), settled.append, hold=2)
    assert most[0] == 2
    free = LockstepRunner(toy.Line(), toy.odd_trap, settings).test(toy.line_pairs(XS))
    assert [(r.pair_id, r.bug, r.returns) for r in held] == [(r.pair_id, r.bug, r.returns) for r in free]
