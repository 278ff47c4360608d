"""The test oracle (the paper's bug definition, and two stricter verdicts), run batched with early exit.

For a pair (s', s) of the pool D and a policy π, π runs N times from s and N
times from s'; the i-th run from s and the i-th run from s' use the same
environment seed (common random numbers). Each run ends with a return r
(undiscounted; a discount is an option) and an outcome o (success, failure
or time-out: ``Domain.outcome``), at the environment's own limits. s' is a
**bug state** iff every run i *witnesses* it, under the verdict:

- ``return`` (the paper): r(τ'_i) < r(τ_i);
- ``return_solved``: r(τ'_i) < r(τ_i) and o(τ_i) = success. The policy solves
  the harder state and does worse on the easier one; a doomed s, from which
  the policy fails whatever it does, cannot witness a bug;
- ``outcome`` (π-fuzz's binary oracle): o(τ_i) = success and o(τ'_i) ≠ success.

A run that does not witness settles "not a bug" for its verdict. The oracle
gives all three verdicts on every pair; with early exit a pair stops at the
first run by which all three are settled (the verdicts are the same as
without it). A greedy policy in a domain whose dynamics draw no random
numbers after a restore (``Domain.random_after_restore``: goto-object,
bipedal, highway) would repeat one episode N times, so there early exit
stops every pair after its first run. ``oracle.verdict`` chooses the one
that counts: the bugs of a test, and what enters C.

``LockstepRunner`` steps many (pair, run, side) episodes at once and calls
the policy once per step on the whole batch; a pair's run i+1 starts only
when run i is finished and did not settle the verdict, and freed slots are
refilled at once, so the batch stays full while early-exited pairs drop out.

Exactness: every episode's return is the same whatever else is in the batch,
so verdicts do not depend on early exit, the number of workers or the order
of pairs. A matmul's float result for one row can depend on the number of
rows, so a policy may set ``min_batch``: smaller batches are padded with
zeros up to it (RLModule policies probe the smallest batch size from which
their rows are exact, or ask for the full ``batch``). A sampled policy
(``oracle.greedy: false``) draws each episode's actions from that episode's
own stream, seeded by its (pair, side, run) (``action_seed``), so sampled
verdicts do not depend on the dealing either.
"""

from __future__ import annotations

import dataclasses
from collections import deque
from collections.abc import Callable, Iterable, Sequence

import gymnasium as gym
import numpy as np

from pifuzz_rllib.core.domains.base import OUTCOMES, SUCCESS, BatchEnvs, Domain, StateRecord
from pifuzz_rllib.core.errors import PifuzzError
from pifuzz_rllib.core.policies import BatchPolicy

VERDICTS = ("return", "return_solved", "outcome")
ACTIONS = 0x5A4D  # keeps the action seeds apart from every env seed


def witnesses(
    verdict: str, return_relaxed: float, ret: float, outcome_relaxed: str | None = None, outcome: str | None = None
) -> bool:
    """Whether run i (r(τ'_i), r(τ_i), o(τ'_i), o(τ_i)) is evidence that s' is a bug under ``verdict``."""
    if verdict == "return":
        return return_relaxed < ret
    if verdict == "return_solved":
        return return_relaxed < ret and outcome == SUCCESS
    if verdict == "outcome":
        return outcome == SUCCESS and outcome_relaxed != SUCCESS
    raise ValueError(f"verdict must be one of {VERDICTS}, got {verdict!r}")


def is_bug(
    returns_relaxed: Sequence[float],
    returns: Sequence[float],
    verdict: str = "return",
    outcomes_relaxed: Sequence[str] | None = None,
    outcomes: Sequence[str] | None = None,
) -> bool:
    """s' is a bug iff every run i witnesses it under ``verdict`` (``return``: r(τ'_i) < r(τ_i) for all i)."""
    n = len(returns)
    if len(returns_relaxed) != n or not n:
        raise ValueError("the verdict needs the same, non-zero number of runs from s and s'")
    if verdict != "return" and (
        outcomes is None or outcomes_relaxed is None or len(outcomes) != n or len(outcomes_relaxed) != n
    ):
        raise ValueError(f"the {verdict!r} verdict needs the outcome of every run from s and s'")
    outcomes_relaxed, outcomes = outcomes_relaxed or [None] * n, outcomes or [None] * n
    return all(witnesses(verdict, *run) for run in zip(returns_relaxed, returns, outcomes_relaxed, outcomes))


def run_seed(seed: int, pair_id: int, run: int) -> int:
    """The env seed of run ``run`` of pair ``pair_id``, shared by s and s' (common random numbers)."""
    return int(np.random.SeedSequence([seed, pair_id, run]).generate_state(1)[0])


def action_seed(env_seed: int, side: int) -> int:
    """The seed of a sampled policy's actions in one episode: its env seed (for a pair's run, from (seed, pair,
    run)) and its side (0: from s, or from a reset; 1: from s'). Each episode samples from its own stream, so its
    actions do not depend on the episodes beside it, their order or the worker that runs them."""
    return int(np.random.SeedSequence([env_seed, side, ACTIONS]).generate_state(1)[0])


def reset_seeds(seed: int, episodes: int) -> list[int]:
    """The env seeds of the episodes from ordinary resets that estimate a policy's expected reward."""
    return [int(s.generate_state(1)[0]) for s in np.random.SeedSequence(seed).spawn(episodes)]


@dataclasses.dataclass(frozen=True)
class OracleSettings:
    """How the oracle tests a policy."""

    runs: int = 5  # N: paired runs per pair
    seed: int = 0  # seeds the runs (see run_seed)
    discount: float = 1.0  # γ of the return r; 1.0: undiscounted
    greedy: bool = True  # the policy's greedy action, or a sampled one
    early_exit: bool = True  # stop a pair once every verdict is settled
    batch: int = 64  # live episodes per worker
    verdict: str = "return"  # the verdict that counts (see VERDICTS)

    def __post_init__(self):
        if self.verdict not in VERDICTS:
            raise ValueError(f"verdict must be one of {VERDICTS}, got {self.verdict!r}")
        if self.runs < 1:
            raise ValueError(f"runs must be at least 1, got {self.runs}")
        if not 0.0 < self.discount <= 1.0:
            raise ValueError(f"discount must be in (0, 1], got {self.discount}")
        if self.batch < 2:
            raise ValueError(f"batch must be at least 2 (one run is two episodes), got {self.batch}")


@dataclasses.dataclass
class PairResult:
    """The verdicts on one pair, with every run that was done."""

    pair_id: int
    bug: bool  # under the settings' verdict
    verdicts: dict[str, bool]  # every verdict of VERDICTS
    returns: list[float]  # r(τ_i) from s, for the runs done
    returns_relaxed: list[float]  # r(τ'_i) from s'
    outcomes: list[str]  # o(τ_i) from s
    outcomes_relaxed: list[str]  # o(τ'_i) from s'
    seeds: list[int]
    env_steps: int

    @property
    def runs(self) -> int:
        return len(self.returns)


@dataclasses.dataclass
class _Pair:
    pair_id: int
    s_relaxed: StateRecord
    s: StateRecord
    returns: list[float] = dataclasses.field(default_factory=list)
    returns_relaxed: list[float] = dataclasses.field(default_factory=list)
    outcomes: list[str] = dataclasses.field(default_factory=list)
    outcomes_relaxed: list[str] = dataclasses.field(default_factory=list)
    seeds: list[int] = dataclasses.field(default_factory=list)
    pending: dict[bool, tuple[float, str]] = dataclasses.field(default_factory=dict)  # relaxed? -> the run in flight
    unsettled: set[str] = dataclasses.field(default_factory=lambda: set(VERDICTS))  # witnessed by every run so far
    env_steps: int = 0


@dataclasses.dataclass
class _Episode:
    tag: object  # what the scheduler needs to book the return
    obs: np.ndarray
    ret: float = 0.0
    scale: float = 1.0  # γ^t
    steps: int = 0
    outcome: str = ""
    rng: np.random.Generator | None = None  # a sampled policy's stream for this episode (action_seed)


class _PairScheduler:
    """Hands out the episodes of the oracle's runs and books their returns."""

    width = 2  # episodes per run: from s and from s'

    def __init__(
        self,
        pairs: Iterable[tuple[int, StateRecord, StateRecord]],
        st: OracleSettings,
        on_verdict: Callable[[PairResult], None] | None = None,
        hold: int | None = None,
        repeats: bool = False,
    ):
        """``pairs`` is read only as slots free up: an iterator may fetch them as the test runs. ``hold``: at most
        this many pairs read and not settled at once (None: as many as the batch has slots for). ``repeats``: every
        run of a pair is the same episode, so with early exit the first run settles it."""
        if hold is not None and hold < 1:
            raise ValueError(f"hold must be at least 1, got {hold}")
        self.st, self.on_verdict, self.hold, self.repeats = st, on_verdict, hold, repeats
        self.pairs = iter(pairs)
        self.todo: deque[tuple[_Pair, int]] = deque()  # (pair, run) of started pairs, not started
        self.order: list[int] = []  # pair ids in the order they were read
        self.done: dict[int, PairResult] = {}

    def next_run(self) -> list[tuple[StateRecord, int, int, object]] | None:
        """The two episodes (start state, env seed, action seed, tag) of the next run, or None."""
        if not self.todo:
            if self.hold is not None and len(self.order) - len(self.done) >= self.hold:
                return None  # every unsettled pair has its run in flight: the next pair waits for one to settle
            pid, s_relaxed, s = next(self.pairs, (None, None, None))
            if pid is None:
                return None
            self.order.append(pid)
            self.todo.append((_Pair(pid, s_relaxed, s), 0))
        pair, run = self.todo.popleft()
        seed = run_seed(self.st.seed, pair.pair_id, run)
        pair.seeds.append(seed)
        return [
            (pair.s, seed, action_seed(seed, 0), (pair, False)),
            (pair.s_relaxed, seed, action_seed(seed, 1), (pair, True)),
        ]

    def finished(self, tag: tuple[_Pair, bool], ep: _Episode) -> None:
        pair, relaxed = tag
        pair.pending[relaxed] = (ep.ret, ep.outcome)
        pair.env_steps += ep.steps
        if len(pair.pending) < 2:
            return
        (r, o), (rr, orr) = pair.pending.pop(False), pair.pending.pop(True)
        pair.returns.append(r)
        pair.returns_relaxed.append(rr)
        pair.outcomes.append(o)
        pair.outcomes_relaxed.append(orr)
        pair.unsettled = {v for v in pair.unsettled if witnesses(v, rr, r, orr, o)}
        settled = not pair.unsettled or self.repeats
        if (self.st.early_exit and settled) or len(pair.returns) == self.st.runs:
            verdicts = {
                v: is_bug(pair.returns_relaxed, pair.returns, v, pair.outcomes_relaxed, pair.outcomes) for v in VERDICTS
            }
            result = PairResult(
                pair.pair_id,
                verdicts[self.st.verdict],
                verdicts,
                pair.returns,
                pair.returns_relaxed,
                pair.outcomes,
                pair.outcomes_relaxed,
                pair.seeds,
                pair.env_steps,
            )
            self.done[pair.pair_id] = result
            if self.on_verdict is not None:
                self.on_verdict(result)
        else:
            self.todo.appendleft((pair, len(pair.returns)))  # finish started pairs first


class _StartScheduler:
    """Single episodes from given starts (state, seed): ``env.reset(seed)`` for a state of None (the expected
    reward), else the state restored with that seed."""

    width = 1

    def __init__(self, starts: Sequence[tuple[StateRecord | None, int]]):
        self.todo = deque(enumerate(starts))
        self.done: dict[int, tuple[float, str]] = {}
        self.env_steps = 0

    def next_run(self) -> list[tuple[StateRecord | None, int, int, object]] | None:
        if not self.todo:
            return None
        i, (state, seed) = self.todo.popleft()
        return [(state, seed, action_seed(seed, 0), i)]

    def finished(self, tag: int, ep: _Episode) -> None:
        self.done[tag] = (ep.ret, ep.outcome)
        self.env_steps += ep.steps


def check_actions(actions: np.ndarray, space: gym.Space, n: int) -> None:
    """Raise if a batch of ``n`` policy actions does not fit ``space``, naming the value that does not."""
    actions = np.asarray(actions)
    want = (n,) if isinstance(space, gym.spaces.Discrete) else (n, *space.shape)
    if actions.shape != want:
        raise PifuzzError(
            f"policy actions of shape {actions.shape} and dtype {actions.dtype} do not fit "
            f"the action space {space} (expected shape {want}: {n} of them)"
        )
    if isinstance(space, gym.spaces.Discrete):
        if not np.issubdtype(actions.dtype, np.integer):
            raise PifuzzError(f"policy actions of dtype {actions.dtype} are not integers, as {space} needs")
        low, high = int(space.start), int(space.start + space.n - 1)
        bad = actions[(actions < low) | (actions > high)]
        if bad.size:
            raise PifuzzError(
                f"policy action {bad.flat[0]} is outside the action space {space} (actions {low} to {high})"
            )
    elif not np.all(np.isfinite(actions)):
        bad = actions[~np.all(np.isfinite(actions.reshape(n, -1)), axis=1)][0]
        raise PifuzzError(f"policy action {bad.tolist()} is not finite ({space})")


def probe_policy(policy: BatchPolicy, observations: np.ndarray, space: gym.Space, name: str, domain: str) -> None:
    """Refuse, before any test, a policy that fails on ``observations`` (of ``domain``): it raises, or returns
    actions outside ``space``, or it declares (``policy.domains``, a tuple of domain names) other domains."""
    declared = getattr(policy, "domains", None)
    if declared is not None and domain not in declared:
        raise PifuzzError(f"{name} is written for {', '.join(declared)}, not for this pool's domain {domain}")
    obs = np.asarray(observations, dtype=np.float32)
    try:
        actions = np.asarray(policy(obs))
    except PifuzzError as e:
        raise PifuzzError(f"{name} on {len(obs)} observations of {domain}: {e}") from None
    except Exception as e:
        raise PifuzzError(f"{name} on {len(obs)} observations of {domain} raised {type(e).__name__}: {e}") from None
    try:
        check_actions(actions, space, len(obs))
    except PifuzzError as e:
        raise PifuzzError(f"{name} does not fit domain {domain}: {e}") from None


@dataclasses.dataclass
class Work:
    """What a runner's tests cost, counted as they run: env steps of the episodes, env steps replayed to restore
    their start states (``Domain.replay_steps``), and policy calls with the observations they were given (padding
    not counted)."""

    episode_steps: int = 0
    restores: int = 0
    replay_steps: int = 0
    policy_calls: int = 0
    policy_rows: int = 0

    def add(self, other: Work) -> Work:
        """The sum of ``self`` and ``other``."""
        return Work(*(a + b for a, b in zip(dataclasses.astuple(self), dataclasses.astuple(other))))

    @property
    def mean_batch(self) -> float:
        """Observations per policy call (NaN before the first)."""
        return self.policy_rows / self.policy_calls if self.policy_calls else float("nan")


class EnvLoop:
    """``BatchEnvs`` over ``make_env`` envs, one per slot, stepped one after another (a domain without a batched
    simulator). ``envs`` is grown as slots are used and may be shared across runners (an oracle worker's)."""

    def __init__(self, domain: Domain, envs: list[gym.Env]):
        self.domain, self.envs = domain, envs
        self._last: dict[int, tuple[float, bool, bool, dict]] = {}  # slot -> its last step's (r, term, trunc, info)

    @property
    def size(self) -> int:
        return len(self.envs)

    def _env(self, slot: int) -> gym.Env:
        while len(self.envs) <= slot:
            self.envs.append(self.domain.make_env())
        return self.envs[slot]

    @property
    def observation_space(self) -> gym.Space:
        return self._env(0).observation_space

    @property
    def action_space(self) -> gym.Space:
        return self._env(0).action_space

    def reset(self, slot: int, seed: int | None) -> np.ndarray:
        return self._env(slot).reset(seed=seed)[0]

    def restore(self, slot: int, state: StateRecord, seed: int | None = None) -> np.ndarray:
        return self.domain.restore(self._env(slot), state, seed=seed)

    def step(self, slots: np.ndarray, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        obs, rewards, terms, truncs = [], [], [], []
        for k, action in zip(slots.tolist(), actions):
            o, r, term, trunc, info = self.envs[k].step(action)
            self._last[k] = (float(r), bool(term), bool(trunc), info)
            obs.append(np.asarray(o, dtype=np.float32))
            rewards.append(float(r))
            terms.append(bool(term))
            truncs.append(bool(trunc))
        return np.stack(obs), np.array(rewards), np.array(terms), np.array(truncs)

    def outcomes(self, slots: np.ndarray, terminated: np.ndarray) -> list[str]:
        """``Domain.outcome`` of each slot's env after the step that ended its episode."""
        return [self.domain.outcome(self.envs[k], *self._last[k]) for k in np.asarray(slots).tolist()]

    def snapshot(self, slot: int) -> StateRecord:
        return self.domain.snapshot(self.envs[slot])


class LockstepRunner:
    """Runs the oracle on pairs with one batched policy call per env step; ``work`` counts what it costs."""

    def __init__(
        self,
        domain: Domain,
        policy: BatchPolicy,
        settings: OracleSettings,
        name: str = "policy",
        envs: list[gym.Env] | None = None,
    ):
        """``envs``: a list of the domain's envs to reuse (grown as needed), e.g. across tests."""
        self.domain, self.policy, self.settings, self.name = domain, policy, settings, name
        self._envs = [] if envs is None else envs
        self._sim: BatchEnvs | None = None  # the domain's batched simulator, or an EnvLoop over _envs
        self.work = Work()

    def test(
        self,
        pairs: Iterable[tuple[int, StateRecord, StateRecord]],
        on_verdict: Callable[[PairResult], None] | None = None,
        hold: int | None = None,
    ) -> list[PairResult]:
        """Verdicts on ``pairs`` given as (pair_id, s', s), in the order given.

        ``pairs`` may be an iterator: the next pair is read when a slot of the batch is free and fewer than
        ``hold`` pairs read are unsettled (None: whenever a slot is free). ``on_verdict`` sees each verdict as
        it settles.
        """
        scheduler = _PairScheduler(pairs, self.settings, on_verdict, hold, repeats=self.repeats)
        self._run(scheduler)
        return [scheduler.done[pid] for pid in scheduler.order]

    @property
    def repeats(self) -> bool:
        """Whether a pair's N runs are one episode N times: a greedy policy where the dynamics draw no random
        numbers after a restore (``Domain.random_after_restore``)."""
        return not getattr(self.policy, "sampled", False) and not self.domain.random_after_restore

    def episodes(self, starts: Sequence[tuple[StateRecord | None, int]]) -> tuple[list[float], list[str], int]:
        """Return and outcome of one episode per start (state, seed), and the env steps spent.

        A state of None starts at ``env.reset(seed=seed)``.
        """
        scheduler = _StartScheduler(starts)
        self._run(scheduler)
        done = [scheduler.done[i] for i in range(len(starts))]
        return [r for r, _ in done], [o for _, o in done], scheduler.env_steps

    def reset_returns(self, seeds: Sequence[int]) -> tuple[list[float], list[str], int]:
        """Returns and outcomes of one episode from ``env.reset(seed=k)`` per seed, and the env steps spent."""
        return self.episodes([(None, seed) for seed in seeds])

    def _run(self, scheduler) -> None:
        """Step every live episode in lockstep until the scheduler has no more: one policy call and one step of
        the domain's batched simulator (or of each slot's env, ``EnvLoop``) per env step."""
        if self._sim is None:
            self._sim = self.domain.batch(self.settings.batch) or EnvLoop(self.domain, self._envs)
        sim, st = self._sim, self.settings
        sampled = getattr(self.policy, "sampled", False)
        live: dict[int, _Episode] = {}  # slot -> episode
        free = list(range(st.batch))[::-1]

        def refill() -> None:
            while len(free) >= scheduler.width:
                run = scheduler.next_run()
                if run is None:
                    return
                for state, seed, actions_seed, tag in run:
                    slot = free.pop()
                    if state is None:
                        obs = sim.reset(slot, seed)
                    else:
                        obs = sim.restore(slot, state, seed=seed)
                        self.work.restores += 1
                        self.work.replay_steps += self.domain.replay_steps(state)
                    rng = np.random.default_rng(actions_seed) if sampled else None
                    live[slot] = _Episode(tag, np.asarray(obs, dtype=np.float32), rng=rng)

        refill()
        while live:
            slots = np.array(list(live))
            actions = self._act(np.stack([live[k].obs for k in slots]), [live[k].rng for k in slots], sim.action_space)
            obs, rewards, term, trunc = sim.step(slots, actions)
            ended = term | trunc
            outcomes = dict(zip(slots[ended].tolist(), sim.outcomes(slots[ended], term[ended])))
            for j, k in enumerate(slots.tolist()):
                ep = live[k]
                ep.ret += ep.scale * float(rewards[j])
                ep.scale *= st.discount
                ep.steps += 1
                self.work.episode_steps += 1
                if ended[j]:
                    ep.outcome = outcomes[k]
                    del live[k]
                    free.append(k)
                    scheduler.finished(ep.tag, ep)
                else:
                    ep.obs = np.asarray(obs[j], dtype=np.float32)
            refill()

    def _act(self, obs: np.ndarray, rngs: list[np.random.Generator | None], action_space: gym.Space) -> np.ndarray:
        """The policy's actions on ``obs``; a sampled policy (``policy.sampled``) draws row i with ``rngs[i]``."""
        n = len(obs)
        self.work.policy_calls += 1
        self.work.policy_rows += n
        pad_to = min(getattr(self.policy, "min_batch", 0), self.settings.batch)
        if n < pad_to:  # a matmul's result for a row can depend on the batch's shape: see min_batch
            obs = np.concatenate([obs, np.zeros((pad_to - n, *obs.shape[1:]), obs.dtype)])
        try:
            if getattr(self.policy, "sampled", False):
                actions = self.policy(obs, rngs=rngs + [np.random.default_rng(0)] * (len(obs) - n))  # pads: any
            else:
                actions = self.policy(obs)
        except PifuzzError:
            raise
        except Exception as e:
            raise PifuzzError(f"{self.name} raised {type(e).__name__}: {e}") from None
        try:
            actions = np.asarray(actions)[:n]
            check_actions(actions, action_space, n)
        except PifuzzError as e:
            raise PifuzzError(f"{self.name}: {e}") from None
        return actions


@dataclasses.dataclass
class TestResult:
    """One test of a policy on D: the verdict on every pair, and what it cost."""

    __test__ = False  # not a pytest class

    results: list[PairResult]  # in pair id order
    reset_returns: list[float]  # returns from ordinary initial states
    reset_outcomes: list[str]  # and their outcomes
    env_steps: int  # oracle episodes' steps (restores not counted)
    seconds: float  # wall time of the whole test
    worker_nodes: list[str] = dataclasses.field(default_factory=list)  # the node of each shard's worker
    shards_moved: int = 0  # shards taken over by another worker after theirs was lost with its node
    work: Work = dataclasses.field(default_factory=Work)  # what the workers' runners counted (reset episodes too)
    cpu_seconds: float = 0.0  # CPU time of the workers' test calls (their processes' own time)
    worker_seconds: list[float] = dataclasses.field(default_factory=list)  # wall time of each worker's test call

    @property
    def bugs(self) -> list[int]:
        """Pair ids whose s' is a bug state (under the test's verdict)."""
        return [r.pair_id for r in self.results if r.bug]

    def bugs_by(self, verdict: str) -> list[int]:
        """Pair ids whose s' is a bug state under ``verdict`` (one of ``oracle.VERDICTS``)."""
        return [r.pair_id for r in self.results if r.verdicts[verdict]]

    def outcome_counts(self) -> dict[str, dict[str, int]]:
        """How the runs ended: {"s": {outcome: runs}, "s_relaxed": ..., "reset": ...}."""
        runs = {
            "s": [o for r in self.results for o in r.outcomes],
            "s_relaxed": [o for r in self.results for o in r.outcomes_relaxed],
            "reset": self.reset_outcomes,
        }
        return {side: {o: outcomes.count(o) for o in OUTCOMES} for side, outcomes in runs.items()}

    @property
    def runs(self) -> int:
        return sum(r.runs for r in self.results)

    @property
    def reset_success(self) -> float:
        """The share of episodes from ordinary initial states that succeeded (NaN if none were run)."""
        return self.reset_outcomes.count(SUCCESS) / len(self.reset_outcomes) if self.reset_outcomes else float("nan")

    @property
    def expected_reward(self) -> float:
        """Mean return over episodes from ordinary initial states (NaN if none were run)."""
        return float(np.mean(self.reset_returns)) if self.reset_returns else float("nan")
