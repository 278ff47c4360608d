"""The oracle on Ray: K worker actors test a policy on shards of the shared pool D.

The pool is put in the object store once (``ray.put``) and every worker reads
it from there on its first test; a test sends only the policy (a weight snapshot
is put once per test) and each worker's pair ids. ``Oracle.submit`` returns at
once with a ``PendingTest``; training keeps going and collects the result when
``ready()``. Workers are restarted by Ray if they die, and their shard is
retried (``max_restarts`` / ``max_task_retries``): a shard's result is
returned once, so nothing is counted twice. ``resources`` (e.g.
``{"oracle": 1}``) places the workers on the cluster nodes that offer it, so
oracle capacity scales apart from the learners. A worker lost with its node
(whose restart may find no capacity left) is dropped, and its shard moves to
a worker still alive; a test with no worker left fails in one line.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from typing import Any

import ray
import torch

from pifuzz_rllib.core.domains.base import Domain
from pifuzz_rllib.core.errors import PifuzzError
from pifuzz_rllib.core.fuzzer import Pool
from pifuzz_rllib.core.oracle import LockstepRunner, OracleSettings, TestResult, reset_seeds
from pifuzz_rllib.distributed.progress import Counter, gather, on_driver_node
from pifuzz_rllib.rllib.policy import PolicySnapshot, resolve

RETRIES = 3
NODE_POLL_S = 1.0  # how often a test in flight checks that its workers' nodes are alive


@ray.remote
class OracleWorker:
    """Tests policies on pairs of its Oracle's pool D (fetched once); keeps D and its envs across tests."""

    def __init__(self, domain: Domain):
        torch.set_num_threads(1)  # one worker per core
        self.domain = domain
        self.pool: tuple[list, list] | None = None
        self.envs: list = []

    def test(
        self,
        pool: list,
        source: Any,
        pair_ids: list[int],
        settings: OracleSettings,
        reset_seeds: list[int],
        name: str,
        counter=None,
    ) -> dict:
        """``pool``: [the ObjectRef of D], fetched from the object store on the first test only."""
        if self.pool is None:
            self.pool = ray.get(pool[0])
        s_relaxed, s = self.pool

        env = self.envs[0] if self.envs else self.domain.make_env()
        self.envs[:1] = [env]
        policy = resolve(source, env.observation_space, env.action_space, settings.greedy, settings.seed)
        runner = LockstepRunner(self.domain, policy, settings, name=name, envs=self.envs)
        start = time.perf_counter()
        tell = None if counter is None else (lambda _: counter.add.remote())
        results = runner.test([(pid, s_relaxed[pid], s[pid]) for pid in pair_ids], tell)
        reset_returns, reset_outcomes, reset_steps = runner.reset_returns(reset_seeds)
        return {
            "results": results,
            "reset_returns": reset_returns,
            "reset_outcomes": reset_outcomes,
            "reset_steps": reset_steps,
            "seconds": time.perf_counter() - start,
            "node_id": self.node_id(),
        }

    def pid(self) -> int:
        return os.getpid()

    def node_id(self) -> str:
        return ray.get_runtime_context().get_node_id()


class PendingTest:
    """A test in flight, one shard per worker; ``result()`` gathers it."""

    def __init__(self, oracle: Oracle, shards: list[tuple], started: float, counter=None):
        """``shards``: the arguments of ``OracleWorker.test`` per shard, in the order of ``oracle.workers``."""
        self._oracle, self._shards, self._started, self._counter = oracle, shards, started, counter
        self._workers = list(oracle.workers)
        self._refs = [w.test.remote(*args) for w, args in zip(self._workers, shards)]
        self._moved = 0

    def ready(self) -> bool:
        done, _ = ray.wait(self._refs, num_returns=len(self._refs), timeout=0)
        return len(done) == len(self._refs)

    def result(self, timeout: float | None = None, progress: Callable[[int], Any] | None = None) -> TestResult:
        """Wait for the test; ``progress(n)`` is told the number of pairs with a verdict meanwhile."""
        deadline = None if timeout is None else time.monotonic() + timeout
        parts: dict[int, dict] = {}  # fetched as each shard ends: a node lost later cannot take them along
        while len(parts) < len(self._refs):
            running = [ref for i, ref in enumerate(self._refs) if i not in parts]
            done, _ = ray.wait(running, num_returns=len(running), timeout=NODE_POLL_S)
            for i in [self._refs.index(ref) for ref in done]:
                try:
                    parts[i] = gather([self._refs[i]])[0]
                except ray.exceptions.ObjectLostError:  # lost with its worker's node: moved once that is seen dead
                    time.sleep(NODE_POLL_S)
            self._move_lost_shards(parts)
            if progress is not None and self._counter is not None:
                progress(min(len(self._oracle.pair_ids), ray.get(self._counter.get.remote())))
            if deadline is not None and time.monotonic() > deadline and len(parts) < len(self._refs):
                raise ray.exceptions.GetTimeoutError(f"the test was not done within {timeout:g} s")
        parts = [parts[i] for i in range(len(self._refs))]
        for worker, part in zip(self._workers, parts):  # Ray may have restarted a worker on another node
            if worker in self._oracle.nodes:
                self._oracle.nodes[worker] = part["node_id"]
        results = sorted((r for p in parts for r in p["results"]), key=lambda r: r.pair_id)
        return TestResult(
            results=results,
            reset_returns=[x for p in parts for x in p["reset_returns"]],
            reset_outcomes=[x for p in parts for x in p["reset_outcomes"]],
            env_steps=sum(r.env_steps for r in results) + sum(p["reset_steps"] for p in parts),
            seconds=time.perf_counter() - self._started,
            worker_nodes=[p["node_id"] for p in parts],
            shards_moved=self._moved,
        )

    def _move_lost_shards(self, parts: dict[int, dict]) -> None:
        """Resubmit the shards without a result whose worker was lost with its node to the workers left.

        The lost worker is killed first, so its shard's result can never also arrive: each pair is
        counted once.
        """
        lost = self._oracle.drop_lost_workers()
        left = self._oracle.workers
        for i, worker in enumerate(self._workers):
            if i not in parts and (worker in lost or worker not in left):
                if not left:
                    raise PifuzzError(self._oracle.no_workers_left())
                self._workers[i] = left[i % len(left)]
                self._refs[i] = self._workers[i].test.remote(*self._shards[i])
                self._moved += 1


def _compute(resources: dict[str, float]) -> dict[str, float]:
    """CPUs, GPUs and custom resources (no memory, no node ids)."""
    return {k: v for k, v in resources.items() if "memory" not in k and not k.startswith("node:")}


def default_workers(num_cpus: float = 1.0) -> int:
    """As many workers as the cluster's free CPUs hold (at least one)."""
    free = ray.available_resources().get("CPU", 0.0)
    return max(1, int(free // num_cpus) if num_cpus > 0 else int(free))


class Oracle:
    """K oracle workers sharing the pool D through the object store."""

    def __init__(
        self,
        pool: Pool,
        workers: int | None = None,
        num_cpus: float = 1.0,
        resources: dict[str, float] | None = None,
        start_timeout: float = 120.0,
    ):
        """``num_cpus``/``resources`` per worker; raises if the workers cannot be placed in ``start_timeout`` s."""
        self.pool = pool
        self.pair_ids = list(range(len(pool)))
        self._pool_ref = ray.put((pool.s_relaxed, pool.s))
        options = {
            "num_cpus": num_cpus,
            "resources": resources or {},
            "max_restarts": RETRIES,
            "max_task_retries": RETRIES,
        }
        self._needs = f"each needs {num_cpus} CPU and {resources or 'no custom resources'}"
        k = workers or default_workers(num_cpus)
        self.workers = [OracleWorker.options(**options).remote(pool.domain) for _ in range(k)]
        nodes = [w.node_id.remote() for w in self.workers]
        started, _ = ray.wait(nodes, num_returns=k, timeout=start_timeout)
        if len(started) < k:
            self.shutdown()
            raise PifuzzError(
                f"only {len(started)} of {k} oracle workers started in {start_timeout:.0f} s: {self._needs}; "
                f"the cluster has {_compute(ray.cluster_resources())}"
            )
        self.nodes = dict(zip(self.workers, ray.get(nodes)))  # where each worker started
        self.lost_nodes: set[str] = set()

    def submit(
        self,
        policy: Any,
        settings: OracleSettings,
        reset_episodes: int = 0,
        name: str = "policy",
        progress: bool = False,
    ) -> PendingTest:
        """Start testing ``policy`` on every pair of D; returns at once.

        ``policy``: a callable, ``MODULE:FUNCTION``, a checkpoint path or a
        ``PolicySnapshot``. ``reset_episodes`` episodes from ordinary initial
        states (seeds spawned from ``settings.seed``) estimate the expected reward.
        With ``progress``, workers count the pairs they settle (see ``PendingTest.result``).
        """
        source = ray.put(policy) if isinstance(policy, PolicySnapshot) else policy
        self.drop_lost_workers()
        k = len(self.workers)
        seeds = reset_seeds(settings.seed, reset_episodes)
        if k == 0:
            raise PifuzzError(self.no_workers_left())
        counter = Counter.options(**on_driver_node()).remote() if progress else None
        # D travels as a ref inside a list: a worker fetches it once, a restarted worker again.
        shards = [
            ([self._pool_ref], source, self.pair_ids[i::k], settings, seeds[i::k], name, counter) for i in range(k)
        ]
        return PendingTest(self, shards, time.perf_counter(), counter)

    def test(self, policy: Any, settings: OracleSettings, reset_episodes: int = 0, name: str = "policy") -> TestResult:
        """Test ``policy`` and wait for the result."""
        return self.submit(policy, settings, reset_episodes, name).result()

    def drop_lost_workers(self) -> set:
        """Kill and drop the workers whose node has died (Ray may find no capacity to restart them); returns them."""
        alive = {n["NodeID"] for n in ray.nodes() if n["Alive"]}
        lost = {w for w in self.workers if self.nodes[w] not in alive}
        for w in lost:
            self.lost_nodes.add(self.nodes.pop(w))
            ray.kill(w, no_restart=True)
        self.workers = [w for w in self.workers if w not in lost]
        return lost

    def no_workers_left(self) -> str:
        lost = ", ".join(sorted(n[:12] for n in self.lost_nodes))
        return (
            f"the oracle lost every worker with its node ({lost}) and none is left: {self._needs}; "
            f"the cluster now has {_compute(ray.cluster_resources())}"
        )

    def shutdown(self) -> None:
        for w in self.workers:
            ray.kill(w)
