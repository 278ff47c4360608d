"""The oracle on Ray: K worker actors test a policy on the shared pool D, taking its pairs as they go.

The pool is put in the object store once (``ray.put``) and every worker reads
it from there on its first test; a test sends only the policy (a weight snapshot
is put once per test). Pairs are dealt as the test runs: the test's pair ids
wait on a ``Dealer`` in chunks, heaviest first by their cost in the oracle's
last completed test (before the first, by their restores' replay steps), the
chunks shrinking toward the end; a worker takes the next chunk whenever a slot
of its batch is free, so a test lasts about as long as the mean worker's share,
not the largest fixed shard, and verdicts are those of any other split or order
(a pair's runs depend on its seeds, not on its worker or its turn).
``Oracle.submit`` returns at once with a ``PendingTest``; training keeps going
and collects the result when ``ready()``. ``resources`` (e.g. ``{"oracle": 1}``) places the workers on the
cluster nodes that offer it, so oracle capacity scales apart from the learners;
each worker's node is recorded in the test's result.

Faults. Each test has its own retry budget (``retries``, ``oracle.retries``): a
worker that dies during a test (killed, out of memory, its node lost) is
replaced by a new worker, which fetches D again; the chunks the dead worker had
taken go back to the dealer and are tested again from the start; a worker's
result is taken once, so nothing is counted twice and the verdicts are those of
a test without the fault. A worker lost with its node is not replaced (Ray may
find no capacity for it): it is dropped, and its part (its chunks, its reset
episodes) moves to a worker still alive; with none left the test ends as below.
A test whose workers die
more often than its budget allows, or in which no pair is settled for
``stall_timeout`` seconds (a worker that hangs, or cannot be placed again), ends
with ``TestIncomplete``: one line naming the pairs that were not tested, with
the result of the workers that finished (``partial``). Worker deaths in one test
do not use up the budget of the next.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
import time
from collections import deque
from collections.abc import Callable
from typing import Any

import ray
import torch

from pifuzz_rllib.core.config import OracleConfig
from pifuzz_rllib.core.domains.base import Domain
from pifuzz_rllib.core.errors import Incomplete, PifuzzError
from pifuzz_rllib.core.fuzzer import Pool
from pifuzz_rllib.core.oracle import LockstepRunner, OracleSettings, PairResult, TestResult, Work, reset_seeds
from pifuzz_rllib.distributed.progress import Counter, on_driver_node
from pifuzz_rllib.rllib.policy import PolicySnapshot, resolve

RETRIES = 3  # worker deaths one test survives
STALL_TIMEOUT = 900.0  # seconds without a settled pair after which a test is given up
SHOWN_PAIRS = 30  # untested pair ids named in the error line
CHUNKS_PER_WORKER = 8  # each chunk dealt is 1 / (K x this) of the test's pairs not yet cut
MIN_HOLD = 4  # pairs a worker may hold unsettled at least (8 episodes a policy call)
PLACE_GRACE_S = 10.0  # how long, after a node was lost, a replacement may take to be placed before its shard moves
# What a lost worker (killed, out of memory, its node gone) looks like to the driver.
LOST = (
    ray.exceptions.RayActorError,
    ray.exceptions.ObjectLostError,
    ray.exceptions.WorkerCrashedError,
    ray.exceptions.NodeDiedError,
    ray.exceptions.OutOfMemoryError,
)


@ray.remote(concurrency_groups={"control": 1})
class OracleWorker:
    """Tests policies on pairs of its Oracle's pool D (fetched once); keeps D and its envs across tests.

    ``pid`` answers in its own concurrency group, also while a test runs.
    """

    def __init__(self, domain: Domain):
        torch.set_num_threads(1)  # one worker per core
        self.domain = domain
        self.pool: tuple[list, list] | None = None
        self.envs: list = []

    def test(
        self,
        pool: list,
        source: Any,
        dealer: Any,
        part: tuple[int, int],
        hold: int | None,
        settings: OracleSettings,
        reset_starts: list[tuple[int, int]],
        name: str,
        counter=None,
    ) -> dict:
        """Test the pairs of the chunks this worker takes from ``dealer`` for ``part`` (test id, part index)
        until none is left, then the reset episodes ``reset_starts`` ((index, seed) pairs). It takes the next
        chunk once fewer than ``hold`` of its pairs are unsettled (None: whenever a slot of its batch is free), so
        that, beside other workers, it holds no more than it needs and the pairs it has not started stay theirs.

        ``pool``: [the ObjectRef of D], fetched from the object store on the first test only.
        """
        if self.pool is None:
            self.pool = ray.get(pool[0])
        s_relaxed, s = self.pool

        def dealt():
            while chunk := ray.get(dealer.take.remote(*part)):
                yield from ((pid, s_relaxed[pid], s[pid]) for pid in chunk)

        env = self.envs[0] if self.envs else self.domain.make_env()
        self.envs[:1] = [env]
        policy = resolve(source, env.observation_space, env.action_space, settings.greedy, settings.seed)
        runner = LockstepRunner(self.domain, policy, settings, name=name, envs=self.envs)
        start, cpu = time.perf_counter(), time.process_time()
        tell = None if counter is None else (lambda _: counter.add.remote())
        results = runner.test(dealt(), tell, hold)
        reset_returns, reset_outcomes, reset_steps = runner.reset_returns([seed for _, seed in reset_starts])
        return {
            "results": results,
            "reset_index": [i for i, _ in reset_starts],
            "reset_returns": reset_returns,
            "reset_outcomes": reset_outcomes,
            "reset_steps": reset_steps,
            "seconds": time.perf_counter() - start,
            "cpu_seconds": time.process_time() - cpu,
            "work": runner.work,
            "node_id": ray.get_runtime_context().get_node_id(),
        }

    @ray.method(concurrency_group="control")
    def pid(self) -> int:
        return os.getpid()

    @ray.method(concurrency_group="control")
    def node_id(self) -> str:
        return ray.get_runtime_context().get_node_id()


def chunks(pair_ids: list[int], workers: int, per_worker: int = CHUNKS_PER_WORKER) -> list[list[int]]:
    """``pair_ids`` in order, cut into chunks that shrink as guided self-scheduling's do: each holds
    1 / (``workers * per_worker``) of the pairs not yet cut, rounded up, so the first are a
    ``workers * per_worker``-th of the pool and the last are single pairs."""
    cut, start = [], 0
    while start < len(pair_ids):
        size = math.ceil((len(pair_ids) - start) / (workers * per_worker))
        cut.append(pair_ids[start : start + size])
        start += size
    return cut


def replay_per_run(pool: Pool) -> list[int]:
    """Per pair of ``pool``, the env steps one run replays to restore its s and s' (``Domain.replay_steps``)."""
    return [pool.domain.replay_steps(a) + pool.domain.replay_steps(b) for a, b in zip(pool.s_relaxed, pool.s)]


def pair_costs(results: list[PairResult], replay: list[int]) -> dict[int, int]:
    """Pair id -> what the pair cost its worker, in env steps: its episodes' steps plus its runs' replayed
    restores (``replay``: ``replay_per_run`` of the pool)."""
    return {r.pair_id: r.env_steps + r.runs * replay[r.pair_id] for r in results}


def heaviest_first(pair_ids: list[int], costs: dict[int, float]) -> list[int]:
    """``pair_ids`` by their ``costs`` (every pair's), heaviest first, ties in their given order: the last
    pairs dealt are the lightest."""
    return sorted(pair_ids, key=lambda i: -costs[i])


@ray.remote(num_cpus=0)
class Dealer:
    """The chunks of pair ids of an oracle's tests in flight, handed out as workers ask for them."""

    def __init__(self) -> None:
        self.todo: dict[int, deque[list[int]]] = {}  # test -> chunks nobody has taken
        self.taken: dict[tuple[int, int], list[list[int]]] = {}  # (test, part) -> the chunks it took

    def deal(self, test: int, chunks: list[list[int]]) -> None:
        self.todo[test] = deque(chunks)

    def take(self, test: int, part: int) -> list[int]:
        """The next chunk of ``test`` for worker part ``part``, or [] when none is left."""
        todo = self.todo.get(test)
        if not todo:
            return []
        chunk = todo.popleft()
        self.taken.setdefault((test, part), []).append(chunk)
        return chunk

    def give_back(self, test: int, part: int) -> None:
        """Put back, first in line, the chunks that ``part`` took (its worker was lost: they are tested again)."""
        self.todo.setdefault(test, deque()).extendleft(reversed(self.taken.pop((test, part), [])))

    def forget(self, test: int) -> None:
        self.todo.pop(test, None)
        self.taken = {k: v for k, v in self.taken.items() if k[0] != test}


def pair_list(ids: list[int], shown: int = SHOWN_PAIRS) -> str:
    """Pair ids for an error line: runs as ``a-b``, the first ``shown`` ids at most."""
    ids = sorted(ids)
    runs: list[list[int]] = []
    for i in ids[:shown]:
        if runs and i == runs[-1][1] + 1:
            runs[-1][1] = i
        else:
            runs.append([i, i])
    text = ", ".join(str(a) if a == b else f"{a}-{b}" for a, b in runs)
    return text + (f" and {len(ids) - shown} more" if len(ids) > shown else "")


class TestIncomplete(Incomplete):
    """A test that could not be finished: ``untested`` pair ids, and ``partial``, the result of the pairs that
    were tested (``TestResult`` of those shards)."""

    __test__ = False  # not a pytest class

    def __init__(self, message: str, partial: TestResult, untested: list[int]):
        super().__init__(message)
        self.partial, self.untested = partial, untested

    def with_output(self, path) -> Incomplete:
        """The same line, ending with where the tested pairs were written."""
        return Incomplete(f"{self}; the {len(self.partial.results)} pairs tested -> {path}")


@dataclasses.dataclass
class _Shard:
    """One worker's part of a test: the chunks it takes from the dealer, and a share of the reset episodes."""

    index: int
    worker: Any  # the worker handle it runs on
    reset_starts: list[tuple[int, int]]  # (index, seed) of its reset episodes
    ref: Any = None  # the ObjectRef of the running attempt
    since: float = 0.0  # when that attempt was submitted (time.monotonic)
    part: dict | None = None  # the result, once taken


class PendingTest:
    """A test in flight; ``ready()`` polls it, ``result()`` gathers it (retrying shards of lost workers).

    ``order``: the pair ids in the order they are dealt.
    """

    def __init__(
        self, oracle: Oracle, args: tuple, shards: list[_Shard], order: list[int], name: str, counter, retries: int
    ):
        self._oracle, self._args, self._shards, self._name = oracle, args, shards, name
        self.order = order
        self._counter, self._retries, self.deaths, self.moved = counter, retries, 0, 0
        self._started = time.perf_counter()
        self._progress_at, self._base = time.monotonic(), self._count()
        self._settled = self._base
        for shard in shards:
            self._run(shard)

    def _count(self) -> int | None:
        """The oracle's count of settled pairs (shared by its tests), or None if its counter is lost."""
        if self._counter is None:
            return None
        try:
            return ray.get(self._counter.get.remote(), timeout=30)
        except (ray.exceptions.RayError, TimeoutError):
            self._oracle.lost_counter(self._counter)
            self._counter = None  # progress unknown: only finished shards count as progress now
            return None

    def _move(self, shard: _Shard) -> None:
        """Run ``shard`` on a started worker that is left (its own was lost with its node)."""
        live = self._oracle.started_workers()
        if not live:
            if self._oracle.workers:  # only workers still being placed: wait for them
                shard.worker = self._oracle.workers[shard.index % len(self._oracle.workers)]
                self._run(shard)
                return
            raise self._incomplete(self._oracle.no_workers_left())
        shard.worker = live[shard.index % len(live)]
        self.moved += 1
        self._run(shard)

    def _unstick(self) -> None:
        """Move the running shards whose worker was lost with its node, or waits since a node was lost for a
        replacement that finds no capacity (for ``PLACE_GRACE_S``)."""
        self._oracle.drop_lost_workers()
        for shard in self._shards:
            if shard.part is not None:
                continue
            if shard.worker not in self._oracle.workers:  # replaced by another test, or lost with its node
                new = self._oracle.successor(shard.worker)
                if new is None:
                    self._move(shard)
                else:
                    shard.worker = new
                    self._run(shard)
            elif (
                self._oracle.lost_nodes
                and not self._oracle.started(shard.worker)
                and time.monotonic() - shard.since > PLACE_GRACE_S
            ):
                self._oracle.drop(shard.worker)
                self._move(shard)

    def _run(self, shard: _Shard) -> None:
        pool, source, dealer, test, hold, settings, name = self._args
        if shard.ref is not None:  # its last worker was lost: the chunks it took are tested again
            ray.get(dealer.give_back.remote(test, shard.index))
        shard.since = time.monotonic()
        shard.ref = shard.worker.test.remote(
            pool, source, dealer, (test, shard.index), hold, settings, shard.reset_starts, name, self._counter
        )

    def _poll(self, timeout: float) -> bool:
        """Take the shards that finished within ``timeout`` s; True when all have."""
        self._unstick()
        running = [s for s in self._shards if s.part is None]
        if running:
            refs = [s.ref for s in running]
            done, _ = ray.wait(refs, num_returns=1, timeout=timeout)
            if done:  # and whatever else is done by now
                done, _ = ray.wait(refs, num_returns=len(refs), timeout=0)
            for shard in running:
                if shard.ref in done:
                    self._take(shard)
        return all(s.part is not None for s in self._shards)

    def _take(self, shard: _Shard) -> None:
        try:
            shard.part = ray.get(shard.ref)
            self._progress_at = time.monotonic()
        except LOST as e:  # the worker died: a new one tests the shard again
            self.deaths += 1
            if self.deaths > self._retries:
                raise self._incomplete(
                    f"oracle workers died {self.deaths} times (retry budget {self._retries} per test; "
                    f"last: {type(e).__name__})"
                ) from None
            self._oracle.drop_lost_workers()
            new = self._oracle.successor(shard.worker)
            if new is None:  # lost with its node
                self._move(shard)
            else:
                shard.worker = new
                self._run(shard)
            self._progress_at = time.monotonic()
        except ray.exceptions.RayTaskError as e:
            if isinstance(e.cause, PifuzzError):  # the policy or the input, not a fault: retrying would not help
                raise PifuzzError(str(e.cause)) from None
            raise

    def _settled_now(self) -> int | None:
        """Pairs settled since the test started (by any test of the oracle running meanwhile, too)."""
        n = self._count()
        if n is None or self._base is None:
            return None
        if n != self._settled:
            self._settled, self._progress_at = n, time.monotonic()
        return n - self._base

    def ready(self) -> bool:
        return self._poll(0)

    @property
    def tested(self) -> list[int]:
        """The pair ids whose worker's result has come back so far."""
        return sorted(r.pair_id for s in self._shards if s.part is not None for r in s.part["results"])

    def result(
        self,
        timeout: float | None = None,
        progress: Callable[[int], Any] | None = None,
        stall_timeout: float | None = None,
    ) -> TestResult:
        """Wait for the test; ``progress(n)`` is told the number of pairs with a verdict meanwhile.

        Raises ``TestIncomplete`` if workers die more often than the retry budget allows, if no pair is settled
        for ``stall_timeout`` s (default: the Oracle's), or if the test is not done within ``timeout`` s.
        """
        stall = self._oracle.stall_timeout if stall_timeout is None else stall_timeout
        deadline = None if timeout is None else time.monotonic() + timeout
        while not self._poll(0.5):
            n = self._settled_now()
            if progress is not None and n is not None:
                progress(min(n, len(self.order)))
            now = time.monotonic()
            if now - self._progress_at > stall:
                raise self._incomplete(f"no pair was settled for {stall:g} s (a worker hangs or cannot be placed)")
            if deadline is not None and now > deadline:
                raise self._incomplete(f"not done within {timeout:g} s")
        self._forget()
        merged = self._merged()
        self._oracle.remember(merged.results)
        return merged

    def _forget(self) -> None:
        _, _, dealer, test, _, _, _ = self._args
        dealer.forget.remote(test)

    def _merged(self) -> TestResult:
        parts = [s.part for s in self._shards if s.part is not None]
        results = sorted((r for p in parts for r in p["results"]), key=lambda r: r.pair_id)
        resets = sorted(
            (i, r, o) for p in parts for i, r, o in zip(p["reset_index"], p["reset_returns"], p["reset_outcomes"])
        )
        return TestResult(
            results=results,
            reset_returns=[r for _, r, _ in resets],
            reset_outcomes=[o for _, _, o in resets],
            env_steps=sum(r.env_steps for r in results) + sum(p["reset_steps"] for p in parts),
            seconds=time.perf_counter() - self._started,
            worker_nodes=[p["node_id"] for p in parts],
            shards_moved=self.moved,
            work=functools.reduce(Work.add, (p["work"] for p in parts), Work()),
            cpu_seconds=sum(p["cpu_seconds"] for p in parts),
            worker_seconds=[p["seconds"] for p in parts],
        )

    def _incomplete(self, why: str) -> TestIncomplete:
        self._forget()
        untested = sorted(set(self.order) - set(self.tested))
        total = len(self.order)
        return TestIncomplete(
            f"test of {self._name}: {why}; {len(untested)} of {total} pairs not tested: {pair_list(untested)}",
            self._merged(),
            untested,
        )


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
        retries: int = RETRIES,
        stall_timeout: float = STALL_TIMEOUT,
    ):
        """``num_cpus``/``resources`` per worker; raises if the workers cannot be placed in ``start_timeout`` s.
        ``retries``: worker deaths each test survives; ``stall_timeout``: seconds without a settled pair after
        which a test is given up."""
        self.pool, self.retries, self.stall_timeout = pool, retries, stall_timeout
        self.pair_ids = list(range(len(pool)))
        self._replay = replay_per_run(pool)
        # Pair id -> its cost in the last completed test (pair_costs). Before the first: the steps a run replays,
        # known from the state records and the least a pair costs; on lunar-lander they rank the pairs well
        # enough to beat pool order (docs/performance.md), and where restores copy they leave pool order.
        self.costs: dict[int, int] = dict(enumerate(self._replay))
        self._pool_ref = ray.put((pool.s_relaxed, pool.s))
        # Ray does not restart a worker: a test replaces a dead one itself, so that deaths count per test.
        self._options = {"num_cpus": num_cpus, "resources": resources or {}, "max_restarts": 0}
        self._counter = Counter.options(**on_driver_node()).remote()  # pairs settled, by all tests: progress, stalls
        self._dealer = Dealer.options(**on_driver_node()).remote()  # the pairs of the tests in flight
        self._tests = 0  # tests submitted
        self._needs = f"each needs {num_cpus} CPU and {resources or 'no custom resources'}"
        self.replaced = 0  # workers replaced after a death, over the oracle's life
        self._replaced_by: dict = {}  # a dead worker -> the one that took its place
        self._starting: dict = {}  # a replacement -> the ref of its node id, until it has started
        k = workers or default_workers(num_cpus)
        self.workers = [OracleWorker.options(**self._options).remote(pool.domain) for _ in range(k)]
        nodes = [w.node_id.remote() for w in self.workers]
        started, _ = ray.wait(nodes, num_returns=k, timeout=start_timeout)
        if len(started) < k:
            self.shutdown()
            raise PifuzzError(
                f"only {len(started)} of {k} oracle workers started in {start_timeout:.0f} s: {self._needs}; "
                f"the cluster has {_compute(ray.cluster_resources())}"
            )
        self.nodes: dict = dict(zip(self.workers, ray.get(nodes)))  # where each worker runs (None: not known yet)
        self.lost_nodes: set[str] = set()

    @classmethod
    def from_config(cls, pool: Pool, config: OracleConfig) -> Oracle:
        """The oracle a run config's ``oracle`` section describes."""
        return cls(
            pool,
            workers=config.workers,
            num_cpus=config.num_cpus,
            resources=config.resources,
            retries=config.retries,
            stall_timeout=config.stall_timeout_s,
            start_timeout=config.start_timeout,
        )

    def successor(self, dead):
        """The worker in the place of ``dead``: a new one (or the one another test made already), or None if
        ``dead`` was lost with its node."""
        if dead in self._replaced_by:
            new = self._replaced_by[dead]
            return new if new in self.workers else None
        if dead not in self.workers:
            return None
        slot = self.workers.index(dead)
        ray.kill(dead)  # frees its resources at once if Ray has not noticed the death yet
        self.nodes.pop(dead, None)
        new = OracleWorker.options(**self._options).remote(self.pool.domain)
        self.workers[slot], self._replaced_by[dead] = new, new
        self.nodes[new], self._starting[new] = None, new.node_id.remote()
        self.replaced += 1
        return new

    def started(self, worker) -> bool:
        """Whether ``worker`` has been placed and started (its node is then known)."""
        if self.nodes.get(worker) is not None:
            return True
        ref = self._starting.get(worker)
        if ref is None or not ray.wait([ref], timeout=0)[0]:
            return False
        try:
            self.nodes[worker] = ray.get(ref)
        except LOST:
            return False
        del self._starting[worker]
        return True

    def started_workers(self) -> list:
        return [w for w in self.workers if self.started(w)]

    def drop(self, worker) -> None:
        """Kill ``worker`` and take it out of the oracle."""
        ray.kill(worker, no_restart=True)
        self.workers = [w for w in self.workers if w is not worker]
        self.nodes.pop(worker, None)
        self._starting.pop(worker, None)

    def drop_lost_workers(self) -> set:
        """Kill and drop the workers whose node has died (Ray may find no capacity to restart them); returns them."""
        alive = {n["NodeID"] for n in ray.nodes() if n["Alive"]}
        lost = [w for w in self.workers if self.nodes.get(w) is not None and self.nodes[w] not in alive]
        for w in lost:
            self.lost_nodes.add(self.nodes[w])
            self.drop(w)
        return set(lost)

    def no_workers_left(self) -> str:
        lost = ", ".join(sorted(n[:12] for n in self.lost_nodes))
        return (
            f"the oracle lost every worker with its node ({lost}) and none is left: {self._needs}; "
            f"the cluster now has {_compute(ray.cluster_resources())}"
        )

    def lost_counter(self, counter) -> None:
        """A new counter for the next tests, unless another test has replaced the lost one already."""
        if self._counter is counter:
            ray.kill(counter)
            self._counter = Counter.options(**on_driver_node()).remote()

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
        The pairs are dealt heaviest first by ``costs`` (``PendingTest.order``); the result lists them in pool
        order. Workers count the pairs they settle on the oracle's counter: ``PendingTest.result`` tells its
        ``progress`` callback and notices a stall (``progress`` is kept for callers that set it; the count is
        always kept).
        """
        del progress
        source = ray.put(policy) if isinstance(policy, PolicySnapshot) else policy
        self.drop_lost_workers()
        k = len(self.workers)
        if k == 0:
            raise PifuzzError(self.no_workers_left())
        starts = list(enumerate(reset_seeds(settings.seed, reset_episodes)))
        test, self._tests = self._tests, self._tests + 1
        dealt = chunks(heaviest_first(self.pair_ids, self.costs), k)
        ray.get(self._dealer.deal.remote(test, dealt))  # dealt before a worker asks
        shards = [_Shard(i, w, starts[i::k]) for i, w in enumerate(self.workers)]
        # D travels as a ref inside a list: a worker fetches it once, a new worker again. A worker holds about a
        # chunk (the first, the largest): on one core its pairs advance together, so holding more would only
        # keep them from the others.
        hold = None if k == 1 or not dealt else max(len(dealt[0]), MIN_HOLD)
        args = ([self._pool_ref], source, self._dealer, test, hold, settings, name)
        order = [i for chunk in dealt for i in chunk]  # as the dealer holds them
        return PendingTest(self, args, shards, order, name, self._counter, self.retries)

    def remember(self, results: list[PairResult]) -> None:
        """Keep the cost of each pair of a completed test: the next test deals the heaviest first."""
        self.costs.update(pair_costs(results, self._replay))

    def test(self, policy: Any, settings: OracleSettings, reset_episodes: int = 0, name: str = "policy") -> TestResult:
        """Test ``policy`` and wait for the result."""
        return self.submit(policy, settings, reset_episodes, name).result()

    def shutdown(self) -> None:
        for w in self.workers:
            ray.kill(w)
        ray.kill(self._counter)
        ray.kill(self._dealer)
