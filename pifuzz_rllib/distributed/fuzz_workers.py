"""π-fuzz on Ray: K independent fuzzer runs, one per worker, merged into one pool D.

Shard k fuzzes ``pairs / K`` pairs (rounded so they sum to ``pairs``) from its
own seed, spawned from the run's seed by ``numpy.random.SeedSequence``; the
shards are concatenated in worker order. So the same (seed, K) gives the same
pool, and K = 1 gives exactly the pool of ``fuzzer.fuzz``. CT is enforced
within each shard, not across shards: D is the union of K π-fuzz runs.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import ray
import torch

from pifuzz_rllib.core.config import FuzzConfig
from pifuzz_rllib.core.domains.base import Domain
from pifuzz_rllib.core.fuzzer import Pool, fuzz
from pifuzz_rllib.distributed.progress import Counter, gather, on_driver_node
from pifuzz_rllib.rllib.policy import per_observation, resolve


def fuzz_from(
    domain: Domain,
    settings: FuzzConfig,
    seed: int,
    policy: Any | None = None,
    progress: Callable[[int], Any] | None = None,
    reference: Any | None = None,
) -> Pool:
    """``fuzzer.fuzz`` with its policies given as the user gives them (a callable, ``MODULE:FUNCTION``, a
    checkpoint or a ``PolicySnapshot``): the p_policy moves sample ``policy`` on a stream seeded by ``seed``;
    the ``fuzz.solvable_by`` ``reference`` acts greedily."""
    env = domain.make_env()
    mover = None if policy is None else per_observation(policy, env.observation_space, env.action_space, seed)
    judge = None if reference is None else resolve(reference, env.observation_space, env.action_space, True, seed)
    return fuzz(domain, settings, seed, mover, progress, judge)


def shard_sizes(pairs: int, workers: int) -> list[int]:
    """Split ``pairs`` into ``workers`` near-equal shard sizes, largest first."""
    return [pairs // workers + (k < pairs % workers) for k in range(workers)]


def shard_seeds(seed: int, workers: int) -> list[int]:
    """One independent seed per shard, spawned from ``seed``."""
    if workers == 1:
        return [seed]
    return [int(s.generate_state(1)[0]) for s in np.random.SeedSequence(seed).spawn(workers)]


@ray.remote(num_cpus=1)
def _shard(domain: Domain, settings: FuzzConfig, seed: int, policy: Any | None, found, reference=None) -> Pool:
    torch.set_num_threads(1)  # one shard per core
    return fuzz_from(domain, settings, seed, policy, lambda _: found.add.remote(), reference)


def merge(pools: list[Pool], settings: FuzzConfig, seed: int, seeds: list[int]) -> Pool:
    """Concatenate shard pools in order; counters are summed."""
    counters = {k: sum(p.fuzz["counters"][k] for p in pools) for k in pools[0].fuzz["counters"]}
    return Pool(
        domain=pools[0].domain,
        s_relaxed=[s for p in pools for s in p.s_relaxed],
        s=[s for p in pools for s in p.s],
        obs=np.concatenate([p.obs for p in pools]),
        fuzz={
            "settings": settings.model_dump(),
            "seed": seed,
            "workers": len(pools),
            "shard_seeds": seeds,
            "policy": pools[0].fuzz["policy"],
            "counters": counters,
        },
    )


def fuzz_on_workers(
    domain: Domain,
    settings: FuzzConfig,
    seed: int,
    workers: int,
    policy: Any | None = None,
    progress: Callable[[int], Any] | None = None,
    reference: Any | None = None,
) -> Pool:
    """Run π-fuzz as ``workers`` Ray tasks (Ray must be initialised) and merge their pools.

    ``policy``, ``reference``: as ``fuzz_from`` takes them.
    """
    seeds = shard_seeds(seed, workers)
    found = Counter.options(**on_driver_node()).remote()
    refs = [
        _shard.remote(domain, settings.model_copy(update={"pairs": n}), s, policy, found, reference)
        for n, s in zip(shard_sizes(settings.pairs, workers), seeds)
    ]
    try:
        pools = gather(refs, found, progress)
    finally:
        ray.kill(found)
    return merge(pools, settings, seed, seeds)
