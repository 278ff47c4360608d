"""π-fuzz on Ray: K searches, one per worker, taken into one pool D round by round.

Worker k runs its own π-fuzz search (``fuzzer.Search``) from its own seed,
spawned from the run's seed by ``numpy.random.SeedSequence``, in rounds of
``fuzzer.ROUND`` candidates, without waiting for the others (it has its next
round queued). The driver takes round 1 of worker 0, 1, ..., K-1, then round 2
of each, and so on, until D is full: every worker searches until the end, so
none sits idle while another's share is unfinished, and the rounds it tried
beyond D's last pair are dropped. A round's pairs depend on the worker's seed
and its round number alone, so the same (seed, K) gives the same pool, and K = 1
gives exactly the pool of ``fuzzer.fuzz``. CT is enforced within each search,
not across searches: D is the union of K π-fuzz runs.
"""

from __future__ import annotations

import dataclasses
from collections import deque
from collections.abc import Callable
from typing import Any

import numpy as np
import ray
import torch

from pifuzz_rllib.core.config import FuzzConfig
from pifuzz_rllib.core.domains.base import Domain
from pifuzz_rllib.core.errors import PifuzzError
from pifuzz_rllib.core.fuzzer import ROUND, Found, Pool, PoolBuilder, Search, fuzz
from pifuzz_rllib.rllib.policy import per_observation, resolve

AHEAD = 2  # rounds queued on each worker, so that it never waits for the driver


def _policies(domain: Domain, seed: int, policy: Any | None, reference: Any | None) -> tuple:
    """The p_policy mover (``obs -> action``, sampling ``policy`` on a stream seeded by ``seed``) and the
    ``fuzz.solvable_by`` judge (batched, greedy), from the policies as the user gives them."""
    env = domain.make_env()
    mover = None if policy is None else per_observation(policy, env.observation_space, env.action_space, seed)
    judge = None if reference is None else resolve(reference, env.observation_space, env.action_space, True, seed)
    return mover, judge


def search_from(
    domain: Domain, settings: FuzzConfig, seed: int, policy: Any | None = None, reference: Any | None = None
) -> Search:
    """``fuzzer.Search`` with its policies given as the user gives them (a callable, ``MODULE:FUNCTION``, a
    checkpoint or a ``PolicySnapshot``): the p_policy moves sample ``policy`` on a stream seeded by ``seed``;
    the ``fuzz.solvable_by`` ``reference`` acts greedily."""
    return Search(domain, settings, seed, *_policies(domain, seed, policy, reference))


def fuzz_from(
    domain: Domain,
    settings: FuzzConfig,
    seed: int,
    policy: Any | None = None,
    progress: Callable[[int], Any] | None = None,
    reference: Any | None = None,
    notice: Callable[[str], Any] | None = None,
) -> Pool:
    """``fuzzer.fuzz`` with its policies given as ``search_from`` takes them."""
    mover, judge = _policies(domain, seed, policy, reference)
    return fuzz(domain, settings, seed, mover, progress, judge, notice)


def worker_seeds(seed: int, workers: int) -> list[int]:
    """One independent search seed per worker, spawned from ``seed`` (``seed`` itself for one worker)."""
    if workers == 1:
        return [seed]
    return [int(s.generate_state(1)[0]) for s in np.random.SeedSequence(seed).spawn(workers)]


@ray.remote(num_cpus=1)
class FuzzWorker:
    """One π-fuzz search, run a round at a time."""

    def __init__(self, domain: Domain, settings: FuzzConfig, seed: int, policy: Any | None, reference: Any | None):
        torch.set_num_threads(1)  # one worker per core
        self.search = search_from(domain, settings, seed, policy, reference)

    def round(self, candidates: int) -> tuple[list[Found], int, int, dict]:
        """The pairs of the next ``candidates`` candidates, the search's candidate count before and after them,
        and its counters."""
        start = self.search.counters.iterations
        found = self.search.run(candidates)
        return found, start, self.search.counters.iterations, dataclasses.asdict(self.search.counters)


def _get(ref):
    try:
        return ray.get(ref)
    except ray.exceptions.RayTaskError as e:
        if isinstance(e.cause, PifuzzError):
            raise PifuzzError(str(e.cause)) from None
        raise


def fuzz_on_workers(
    domain: Domain,
    settings: FuzzConfig,
    seed: int,
    workers: int,
    policy: Any | None = None,
    progress: Callable[[int], Any] | None = None,
    reference: Any | None = None,
    notice: Callable[[str], Any] | None = None,
) -> Pool:
    """Run π-fuzz on ``workers`` Ray actors (Ray must be initialised) and take their rounds into one pool.

    ``policy``, ``reference``: as ``search_from`` takes them; ``progress``, ``notice`` and the endings (D full,
    ``fuzz.seconds``, ``FuzzStalled``): as ``fuzzer.fuzz``. At the end of a time budget D holds the pairs of
    every round returned, in round order.
    """
    seeds = worker_seeds(seed, workers)
    actors = [FuzzWorker.remote(domain, settings, s, policy, reference) for s in seeds]
    taken: list[dict | None] = [None] * workers  # each worker's counters at its last round taken
    candidates = [0] * workers  # candidates of its rounds taken

    def meta() -> dict:
        counted = [c for c in taken if c is not None]
        counters = {k: sum(c[k] for c in counted) for k in counted[0]} if counted else {}
        return {
            "settings": settings.model_dump(),
            "seed": seed,
            "workers": workers,
            "worker_seeds": seeds,
            "worker_candidates": list(candidates),
            "policy": policy is not None,
            "counters": counters,
        }

    build = PoolBuilder(domain, settings, meta, progress, notice)

    def take(k: int, result: tuple) -> None:
        found, start, end, counters = result
        if build.full or build.stalled:
            return
        build.add(found, start, end)
        taken[k], candidates[k] = counters, end

    running: dict = {}  # round ref -> its worker
    returned: list[deque] = [deque() for _ in range(workers)]  # rounds back, not taken yet
    try:
        for k, actor in enumerate(actors):
            for _ in range(AHEAD):
                running[actor.round.remote(ROUND)] = k
        while not build.done():
            ready, _ = ray.wait(list(running), num_returns=1, timeout=0.5)
            for ref in ready:
                k = running.pop(ref)
                returned[k].append(_get(ref))
                running[actors[k].round.remote(ROUND)] = k
            while all(returned) and not (build.full or build.stalled):
                for k in range(workers):
                    take(k, returned[k].popleft())
        if not build.full:  # the time budget: the pairs of every round back, round by round
            while any(returned):
                for k in range(workers):
                    if returned[k]:
                        take(k, returned[k].popleft())
    finally:
        for actor in actors:
            ray.kill(actor)
    return build.pool()
