"""π-fuzz's fuzzer (Eniser et al. 2022): builds the pair pool D.

The seed pool starts from one reset state. Each iteration:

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
step 5 it also becomes the pair (relax(s), s). So the filters choose which of
π-fuzz's states become pairs without changing where π-fuzz explores.
Everything draws from one generator seeded by ``seed``, so the same seed gives
the same pool.
"""

from __future__ import annotations

import copy
import dataclasses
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
            lockstep = OracleSettings(runs=1, batch=max(2, settings.solvable_runs))
            name = f"solvable_by policy {settings.solvable_by}"
            self.checker = LockstepRunner(domain, reference, lockstep, name=name)

    def drop(self, env: gym.Env, state: StateRecord, n: FuzzCounters) -> bool:
        """Whether to drop ``state`` (``env`` is in it), counting why in ``n``."""
        if self.settings.guard and not self.domain.guard(env):
            n.guarded += 1
            return True
        if self.checker is not None:
            base = state_seed(self.domain, state)
            seeds = [run_seed(base, 0, i) for i in range(self.settings.solvable_runs)]
            _, outcomes, steps = self.checker.episodes([(state, s) for s in seeds])
            n.solvable_env_steps += steps
            if SUCCESS not in outcomes:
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


def fuzz(
    domain: Domain,
    settings: FuzzConfig,
    seed: int,
    policy: Policy | None = None,
    progress: Callable[[int], Any] | None = None,
    reference: BatchPolicy | None = None,
) -> Pool:
    """Run π-fuzz until ``settings.pairs`` pairs are found; ``progress(n)`` is told each new pair.

    ``policy``: ``obs -> action``, the policy of the p_policy mutations. ``reference``: the
    ``fuzz.solvable_by`` policy as a batched ``obs batch -> actions``, required when that is set.
    """
    rng = np.random.default_rng(seed)
    env = domain.make_env()
    keep = PairFilter(domain, settings, reference)
    obs, _ = env.reset(seed=int(rng.integers(SEED_BOUND)))
    # A private copy: some envs (highway-env) build a new, unseeded action space at every reset.
    actions = copy.deepcopy(env.action_space)
    actions.seed(int(rng.integers(SEED_BOUND)))
    seeds = _SeedPool(domain.snapshot(env), np.asarray(obs, dtype=np.float64))
    s, s_relaxed, found_obs = [], [], []
    n = FuzzCounters()
    last_found = 0  # iteration of the last new pair
    while len(s) < settings.pairs:
        if n.iterations - last_found >= settings.stall_iterations:
            raise PifuzzError(
                f"fuzzer found {len(s)} of {settings.pairs} pairs, then none in {settings.stall_iterations} "
                f"iterations (CT={settings.ct} may be too high for {domain.name!r}; lower fuzz.ct)"
            )
        n.iterations += 1
        if rng.random() < settings.p_seed:
            obs = domain.restore(env, seeds.states[int(rng.integers(seeds.size))])
        else:
            obs, _ = env.reset(seed=int(rng.integers(SEED_BOUND)))
        ended = False
        for _ in range(int(rng.integers(1, settings.fmb))):
            use_policy = policy is not None and rng.random() < settings.p_policy
            action = policy(obs) if use_policy else actions.sample()
            obs, _, term, trunc, _ = env.step(action)
            n.env_steps += 1
            if term or trunc:
                ended = True
                break
        if ended:
            n.ended += 1
            continue
        obs = np.asarray(obs, dtype=np.float64)
        if novelty(obs, seeds.obs) <= settings.ct:
            n.not_novel += 1
            continue
        state = domain.snapshot(env)
        try:
            relaxed = domain.relax(state, rng)
        except NotRelaxable:
            n.not_relaxable += 1
            continue
        seeds.add(state, obs)  # the filters choose the pairs; exploration stays π-fuzz's
        if keep.drop(env, state, n):
            continue
        last_found = n.iterations
        s.append(state)
        s_relaxed.append(relaxed)
        found_obs.append(obs)
        if progress is not None:
            progress(len(s))
    return Pool(
        domain=domain,
        s_relaxed=s_relaxed,
        s=s,
        obs=np.array(found_obs, dtype=np.float32),
        fuzz={
            "settings": settings.model_dump(),
            "seed": seed,
            "policy": policy is not None,
            "counters": dataclasses.asdict(n),
        },
    )
