"""π-fuzz's fuzzer (Eniser et al. 2022): builds the pair pool D.

The seed pool starts from one reset state. Each iteration (one *candidate*):

1. pick a pool seed (probability ``p_seed``) or a fresh reset state;
2. mutate it by 1..FMB-1 actions, each the policy's with probability
   ``p_policy`` when a policy is given, a random action otherwise (a
   weight snapshot samples its actions from a stream seeded by ``seed``);
3. drop the candidate if its episode ended during the walk;
4. keep it if the L2 distance from its observation to the nearest pool
   state's observation exceeds CT,
5. and, where asked, if it passes the domain's π-fuzz guard (``fuzz.guard``)
   and a reference policy succeeds from it in at least one of M runs
   (``fuzz.solvable_by``: a state nobody can solve cannot show a bug).

A novel, relaxable state s joins the seed pool; if it passes the filters of
step 5 it also becomes the pair (relax(s), s). So with ``fuzz.search: plain``
(π-fuzz) the filters choose which of π-fuzz's states become pairs without
changing where π-fuzz explores. ``fuzz.search: solvable`` (a departure from
π-fuzz, docs/method.md) mutates only the states that passed the filters (and
the first reset state), by longer walks (``solvable_fmb``) of which the
reference policy takes a share (``p_reference``); the novelty test (CT, against
every novel state) and the relaxation stay π-fuzz's.

The search runs in rounds of ``ROUND`` candidates (``Search.run``);
``PoolBuilder`` takes the rounds' pairs into D in a fixed order and ends the
fuzz: D full, a time budget (``fuzz.seconds``) over, or a stall. Everything
draws from one generator seeded by ``seed``, so the same seed gives the same
pool.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import time
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

from pifuzz_rllib.core.config import FuzzConfig
from pifuzz_rllib.core.domains.base import SEED_BOUND, SUCCESS, Domain, StateRecord
from pifuzz_rllib.core.errors import NotRelaxable, PifuzzError
from pifuzz_rllib.core.multiset import canonical, state_key
from pifuzz_rllib.core.oracle import LockstepRunner, OracleSettings, run_seed
from pifuzz_rllib.core.policies import BatchPolicy, Policy

ROUND = 100  # candidates a search tries between two looks at D (a worker's unit of work)
NOTICE_S = 60.0  # seconds without a new pair before the fuzz says why; and the window of its pair rate
SLOW_S = 3600.0  # a fuzz whose last window's rate needs longer than this for the rest of D says so


def novelty(obs: np.ndarray, pool_obs: np.ndarray) -> float:
    """L2 distance from ``obs`` to the nearest row of ``pool_obs``."""
    return float(np.sqrt(((pool_obs - obs) ** 2).sum(axis=1).min()))


@dataclasses.dataclass
class Pool:
    """A pair pool D: the domain it belongs to, its pairs and how it was made."""

    domain: Domain
    s_relaxed: list[StateRecord]
    s: list[StateRecord]
    obs: np.ndarray
    fuzz: dict[str, Any] = dataclasses.field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.s)


@dataclasses.dataclass
class FuzzCounters:
    """What the fuzzer did; stored with the pool."""

    iterations: int = 0
    ended: int = 0  # dropped: the episode ended during the mutation
    not_novel: int = 0  # dropped: within CT of a pool state
    not_relaxable: int = 0  # dropped: relax() had nothing to relax
    guarded: int = 0  # dropped: the domain's π-fuzz guard refused it
    not_solvable: int = 0  # dropped: the reference policy failed from it in every run
    env_steps: int = 0
    solvable_env_steps: int = 0  # spent by the reference policy


class _SeedPool:
    """The fuzzer's seed states with their observations, for nearest-distance lookups."""

    def __init__(self, state: dict, obs: np.ndarray):
        self.states = [state]
        self._obs = np.zeros((64, obs.size), dtype=np.float64)
        self._obs[0] = obs.ravel()
        self.size = 1

    @property
    def obs(self) -> np.ndarray:
        return self._obs[: self.size]

    def add(self, state: dict, obs: np.ndarray) -> None:
        if self.size == len(self._obs):
            self._obs = np.concatenate([self._obs, np.zeros_like(self._obs)])
        self._obs[self.size] = obs.ravel()
        self.states.append(state)
        self.size += 1


def state_seed(domain: Domain, state: StateRecord) -> int:
    """A seed of the state itself (from its canonical record), so a filter's runs from it are the same
    whenever and wherever it is judged: during fuzzing, in any shard, or after (``filter_pool``)."""
    return int(state_key(canonical(domain, [state])[0])[:15], 16)


class PairFilter:
    """``fuzz.guard`` and ``fuzz.solvable_by``: which novel states become pairs.

    ``reference``: the ``solvable_by`` policy as a batched ``obs batch -> actions`` (required when it is set).
    """

    def __init__(self, domain: Domain, settings: FuzzConfig, reference: BatchPolicy | None = None):
        if (reference is None) != (settings.solvable_by is None):
            raise PifuzzError("fuzz.solvable_by and the reference policy go together")
        self.domain, self.settings, self.checker = domain, settings, None
        if reference is not None:
            lockstep = OracleSettings(runs=1, batch=2)
            name = f"solvable_by policy {settings.solvable_by}"
            self.checker = LockstepRunner(domain, reference, lockstep, name=name)

    def drop(self, env: gym.Env, state: StateRecord, n: FuzzCounters) -> bool:
        """Whether to drop ``state`` (``env`` is in it), counting why in ``n``."""
        if self.settings.guard and not self.domain.guard(env):
            n.guarded += 1
            return True
        if self.checker is not None:
            base = state_seed(self.domain, state)
            runs = 1 if self.checker.repeats else self.settings.solvable_runs  # repeats: one episode each time
            for i in range(runs):  # run by run: the first success settles it
                _, outcomes, steps = self.checker.episodes([(state, run_seed(base, 0, i))])
                n.solvable_env_steps += steps
                if outcomes[0] == SUCCESS:
                    return False
            n.not_solvable += 1
            return True
        return False


def filter_pool(pool: Pool, settings: FuzzConfig, reference: BatchPolicy | None = None) -> Pool:
    """The pairs of ``pool`` whose s passes ``settings``' filters, in order: exactly the pairs the same filters
    keep while fuzzing (they do not change where the fuzzer explores), from a pool fuzzed without them."""
    keep, env, n = PairFilter(pool.domain, settings, reference), pool.domain.make_env(), FuzzCounters()
    kept = []
    for i, s in enumerate(pool.s):
        pool.domain.restore(env, s)
        if not keep.drop(env, s, n):
            kept.append(i)
    filters = {
        "guard": settings.guard,
        "solvable_by": settings.solvable_by,
        "solvable_runs": settings.solvable_runs,
        "from_pairs": len(pool),
        "guarded": n.guarded,
        "not_solvable": n.not_solvable,
        "solvable_env_steps": n.solvable_env_steps,
    }
    return Pool(
        domain=pool.domain,
        s_relaxed=[pool.s_relaxed[i] for i in kept],
        s=[pool.s[i] for i in kept],
        obs=pool.obs[kept],
        fuzz={**pool.fuzz, "filtered": filters},
    )


class FuzzStalled(PifuzzError):
    """The fuzz ended without its pairs: ``fuzz.stall_iterations`` candidates in a row gave no new pair (CT too
    high for the domain: bad input, exit code 2). ``partial``: the pool of the pairs found before."""

    def __init__(self, message: str, partial: Pool):
        super().__init__(message)
        self.partial = partial


@dataclasses.dataclass(frozen=True)
class Found:
    """A pair the search found: the number of its candidate in the search (from 1), (s', s), and s's observation."""

    candidate: int
    s_relaxed: StateRecord
    s: StateRecord
    obs: np.ndarray


class Search:
    """π-fuzz's search, resumable: ``run(n)`` tries n more candidates and returns the pairs they gave.

    ``policy``: ``obs -> action``, the policy of the p_policy mutations. ``reference``: the ``fuzz.solvable_by``
    policy as a batched ``obs batch -> actions``, required when that is set. With ``fuzz.search: solvable`` the
    seeds are the states that passed the pair filters (and the first reset state), a mutation takes 1 to
    ``solvable_fmb`` - 1 actions, and each is the reference policy's with probability ``p_reference``.
    """

    def __init__(
        self,
        domain: Domain,
        settings: FuzzConfig,
        seed: int,
        policy: Policy | None = None,
        reference: BatchPolicy | None = None,
    ):
        self.domain, self.settings = domain, settings
        self.rng = np.random.default_rng(seed)
        self.env = domain.make_env()
        self.keep = PairFilter(domain, settings, reference)
        obs, _ = self.env.reset(seed=int(self.rng.integers(SEED_BOUND)))
        # A private copy: some envs (highway-env) build a new, unseeded action space at every reset.
        self.actions = copy.deepcopy(self.env.action_space)
        self.actions.seed(int(self.rng.integers(SEED_BOUND)))
        self.novel = _SeedPool(domain.snapshot(self.env), np.asarray(obs, dtype=np.float64))  # CT's pool
        self.solvable = settings.search == "solvable"
        # The states mutated: π-fuzz's every novel state (the same list), or those that became pairs.
        self.seeds = [self.novel.states[0]] if self.solvable else self.novel.states
        self.policy = policy
        self.reference = functools.partial(_one, reference) if self.solvable else None
        self.fmb = (settings.solvable_fmb or settings.fmb) if self.solvable else settings.fmb
        self.counters = FuzzCounters()

    def _action(self, obs) -> Any:
        """A mutation action: the reference policy's (solvable search, with probability ``p_reference``), the
        policy's (with probability ``p_policy``, if given) or a random one."""
        rng, st = self.rng, self.settings
        if self.reference is not None and rng.random() < st.p_reference:
            return self.reference(obs)
        if self.policy is not None and rng.random() < st.p_policy:
            return self.policy(obs)
        return self.actions.sample()

    def run(self, candidates: int, pairs: int | None = None) -> list[Found]:
        """Try ``candidates`` more candidates, or fewer if ``pairs`` pairs are found first; the pairs found."""
        settings, domain, env, rng, n = self.settings, self.domain, self.env, self.rng, self.counters
        found: list[Found] = []
        for _ in range(candidates):
            if pairs is not None and len(found) >= pairs:
                break
            n.iterations += 1
            if rng.random() < settings.p_seed:
                obs = domain.restore(env, self.seeds[int(rng.integers(len(self.seeds)))])
            else:
                obs, _ = env.reset(seed=int(rng.integers(SEED_BOUND)))
            ended = False
            for _ in range(int(rng.integers(1, self.fmb))):
                obs, _, term, trunc, _ = env.step(self._action(obs))
                n.env_steps += 1
                if term or trunc:
                    ended = True
                    break
            if ended:
                n.ended += 1
                continue
            obs = np.asarray(obs, dtype=np.float64)
            if novelty(obs, self.novel.obs) <= settings.ct:
                n.not_novel += 1
                continue
            state = domain.snapshot(env)
            try:
                relaxed = domain.relax(state, rng)
            except NotRelaxable:
                n.not_relaxable += 1
                continue
            self.novel.add(state, obs)  # the filters choose the pairs; CT's pool stays π-fuzz's
            if self.keep.drop(env, state, n):
                continue
            if self.solvable:
                self.seeds.append(state)
            found.append(Found(n.iterations, relaxed, state, obs))
        return found


def _one(policy: BatchPolicy, obs) -> Any:
    """A batched policy's action on one observation."""
    return policy(np.asarray(obs)[None])[0]


class PoolBuilder:
    """Takes the pairs of the search's rounds into D, in the order given, and says when the fuzz ends: D has
    ``fuzz.pairs`` pairs; ``fuzz.seconds`` have passed (D holds the pairs so far); or ``fuzz.stall_iterations``
    candidates in a row, counted round by round, gave no pair (``stalled``). Rounds after the end are not taken,
    so where the fuzz ends depends on the rounds alone, not on when they came (a time budget aside).

    ``progress(n)`` is told the pairs taken; ``notice(line)`` once when no pair has come for ``NOTICE_S`` s
    (again after the next pair), and once when the pairs of the last ``NOTICE_S`` s came so slowly that the
    rest of D would take more than ``SLOW_S`` s (and the time budget, if any, ends later); ``meta()`` gives the
    pool's ``fuzz`` metadata.
    """

    def __init__(
        self,
        domain: Domain,
        settings: FuzzConfig,
        meta: Callable[[], dict],
        progress: Callable[[int], Any] | None = None,
        notice: Callable[[str], Any] | None = None,
    ):
        self.domain, self.settings, self.meta, self.progress, self.notice = domain, settings, meta, progress, notice
        self.s_relaxed: list[StateRecord] = []
        self.s: list[StateRecord] = []
        self.obs: list[np.ndarray] = []
        self.since = 0  # candidates taken since the last pair
        self.stalled = False
        self.start = self.last_pair_at = self.window_at = time.monotonic()
        self.window_pairs = 0  # pairs taken when the rate's window began
        self.noticed = self.told_slow = False

    def __len__(self) -> int:
        return len(self.s)

    @property
    def full(self) -> bool:
        return len(self.s) >= self.settings.pairs

    @property
    def over_budget(self) -> bool:
        seconds = self.settings.seconds
        return seconds is not None and time.monotonic() - self.start >= seconds

    def add(self, found: list[Found], start: int, end: int) -> None:
        """Take a round: the pairs ``found`` by the candidates ``start + 1`` to ``end`` of one search."""
        if self.full or self.stalled:
            return
        for f in found[: self.settings.pairs - len(self.s)]:
            self.s_relaxed.append(f.s_relaxed)
            self.s.append(f.s)
            self.obs.append(f.obs)
        if found:
            self.since, self.last_pair_at, self.noticed = end - found[-1].candidate, time.monotonic(), False
            if self.progress is not None:
                self.progress(len(self.s))
        else:
            self.since += end - start
        self.stalled = not self.full and self.since >= self.settings.stall_iterations

    def done(self) -> bool:
        """Whether the fuzz has ended: D is full, or over its time budget. Raises ``FuzzStalled`` if it stalled;
        tells ``notice`` if no pair has come for a while."""
        if self.stalled:
            raise FuzzStalled(
                f"fuzzer found {len(self)} of {self.settings.pairs} pairs, then none in {self.since} candidates "
                f"(CT={self.settings.ct} may be too high for {self.domain.name!r}; lower fuzz.ct)",
                self.pool(),
            )
        if self.full or self.over_budget:
            return True
        if self.notice is not None:
            self._tell(time.monotonic())
        return False

    def _tell(self, now: float) -> None:
        quiet, window = now - self.last_pair_at, now - self.window_at
        if not self.noticed and self.since and quiet >= NOTICE_S:
            self.noticed = True
            self.notice(self.why(f"no new pair in the last {self.since} candidates, {quiet:.0f} s"))
        elif window >= NOTICE_S:
            rate, left = (len(self) - self.window_pairs) / window, self.settings.pairs - len(self)
            budget = self.settings.seconds
            budget_left = float("inf") if budget is None else budget - (now - self.start)
            if not self.told_slow and rate > 0 and min(left / rate, budget_left) > SLOW_S:
                self.told_slow = True
                head = f"pairs come slowly: {len(self) - self.window_pairs} in the last {window:.0f} s, so the other"
                self.notice(self.why(f"{head} {left} take about {left / rate / 3600:.1f} h"))
            self.window_at, self.window_pairs = now, len(self)

    def why(self, head: str) -> str:
        """``head`` and why the fuzz's candidates were dropped, naming CT: what it tells when pairs stop coming."""
        c, st = self.meta()["counters"], self.settings
        tried = max(1, c["iterations"])
        why = {
            "not novel": c["not_novel"],
            "ended during the mutation": c["ended"],
            "not relaxable": c["not_relaxable"],
            "refused by the guard": c["guarded"],
            "not solvable": c["not_solvable"],
        }
        shares = ", ".join(f"{n / tried:.0%} {w}" for w, n in sorted(why.items(), key=lambda x: -x[1]) if n)
        top = max(why, key=why.get)
        hint = {
            "not novel": f"CT={st.ct} may be too large for {self.domain.name} (lower fuzz.ct)",
            "ended during the mutation": f"mutations of up to FMB-1={st.fmb - 1} actions end the episode "
            f"(lower fuzz.fmb; CT={st.ct})",
            "not solvable": f"few novel states are solvable (fuzz.search: solvable; CT={st.ct})",
        }.get(top, f"CT={st.ct}")
        return (
            f"{head} ({len(self)} of {st.pairs} pairs so far; all candidates: {shares}): {hint}; --seconds ends "
            "the fuzz with the pairs found"
        )

    def pool(self) -> Pool:
        """D as taken so far, with the ``fuzz`` metadata and how the fuzz ended."""
        ended = "pairs" if self.full else "stall" if self.stalled else "seconds"
        return Pool(
            domain=self.domain,
            s_relaxed=list(self.s_relaxed),
            s=list(self.s),
            obs=np.array(self.obs, dtype=np.float32) if self.obs else np.zeros((0, 1), dtype=np.float32),
            fuzz={**self.meta(), "ended_by": ended},
        )


def fuzz(
    domain: Domain,
    settings: FuzzConfig,
    seed: int,
    policy: Policy | None = None,
    progress: Callable[[int], Any] | None = None,
    reference: BatchPolicy | None = None,
    notice: Callable[[str], Any] | None = None,
) -> Pool:
    """Run π-fuzz until ``settings.pairs`` pairs are found, or ``settings.seconds`` have passed; raises
    ``FuzzStalled`` if ``settings.stall_iterations`` candidates in a row gave no pair.

    ``policy``: ``obs -> action``, the policy of the p_policy mutations. ``reference``: the
    ``fuzz.solvable_by`` policy as a batched ``obs batch -> actions``, required when that is set.
    ``progress(n)`` is told each new pair, ``notice(line)`` that pairs have stopped coming (``PoolBuilder``).
    """
    search = Search(domain, settings, seed, policy, reference)

    def meta() -> dict:
        c = dataclasses.asdict(search.counters)
        return {"settings": settings.model_dump(), "seed": seed, "policy": policy is not None, "counters": c}

    build = PoolBuilder(domain, settings, meta, progress, notice)
    while not build.done():
        start = search.counters.iterations
        found = search.run(ROUND, settings.pairs - len(build))
        build.add(found, start, search.counters.iterations)
    return build.pool()
