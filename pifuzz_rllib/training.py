"""Testing-guided training, the paper's Algorithm 1, on an RLlib PPO or DQN learner.

One iteration (``GuidedTraining.iterate``):

1. ``algo.train()``: the env runners sample, starting each episode from a state
   of C with probability p* (``guided.BugStartWrapper``), and the learner updates.
2. Collect the returns of the ordinary-start episodes (the input of p*) and
   the number of bug-state starts (``guided.collect_runner_stats``).
3. Collect the test started L·f iterations ago (waiting for it if the oracle
   is behind): add its bug states s' to C (a state found again gains
   multiplicity) and append a record to the test log.
4. Every L·f iterations, hand the current weights to the oracle (``Oracle.submit``,
   asynchronous: training goes on for L·f iterations while the oracle tests D).
5. p* = α(1 − Δ) over the last k ordinary returns (``pstar.p_star``; always 0
   in ``standard`` mode), and a batch of states pre-sampled from C, are
   broadcast to every env runner (``guided.broadcast_starts``).

Outputs in the run folder: ``config.yaml`` (the full resolved config),
``train-log.parquet`` (one row per iteration: p*, |C|, bug starts, the returns
p* came from), ``test-log.parquet`` (one row per test: Fig. 1 and Fig. 2),
``bugs.parquet`` (C), ``tb/`` (TensorBoard events) and ``checkpoints/``.

A checkpoint (``checkpoints/iteration_NNNNNN/``) holds the Algorithm
(``algo.save_to_path``), DQN's replay buffer (``replay``) and the run's own
state: C, the p* window, both logs, the pool's path and digest, and the policy
of the test in flight (``in-flight/test_NNNNNN.parquet``: its weights and filter
stats). Its current policy is also kept as typed rows (``policy.parquet``), with
the resolved config it is rebuilt from: ``pifuzz test/fuzz --policy`` read those,
not RLlib's pickles. A checkpoint does not wait for that test: a resumed run resubmits it
and folds it in at the same iteration, so it neither loses nor repeats a bug or
a test record, and when checkpoints are written does not change the run.

Faults. C is held here, on the driver; the ``BugStore`` actor is a view of it
for other readers, checked every iteration and rebuilt from the driver's C if
it died, so a lost actor neither ends the run nor changes C. An RLlib iteration
in which the env runners sampled nothing (a runner died and is being restarted)
does not count: it is not an iteration of L, nor of L·f, and the next counted
iteration's ``empty_iterations`` says how many there were. A test of weights
that an earlier test of the run tested already does not add its bug states to
C again (``duplicate_of`` in the test log). A checkpoint that fails to be
written (a full disk) leaves no partial folder; one left by a killed run is
removed at the next start.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import os
import shutil
import time
from collections import deque
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import ray
from tensorboardX import SummaryWriter

from pifuzz_rllib.core.config import RunConfig, to_yaml
from pifuzz_rllib.core.errors import Incomplete, PifuzzError
from pifuzz_rllib.core.fuzzer import Pool
from pifuzz_rllib.core.multiset import BugMultiset
from pifuzz_rllib.core.pstar import p_star
from pifuzz_rllib.distributed.bug_store import get_or_create_bug_store
from pifuzz_rllib.distributed.oracle_workers import Oracle, PendingTest
from pifuzz_rllib.io.atomic import write_error, write_text
from pifuzz_rllib.io.bugs import bugs_table, read_bugs
from pifuzz_rllib.io.files import write_parquet
from pifuzz_rllib.io.pool import read_pool
from pifuzz_rllib.io.results import TestRecord, read_log, write_log
from pifuzz_rllib.io.runs import (
    ALGORITHM_IN_CHECKPOINT,
    BUGS,
    CONFIG,
    IN_FLIGHT,
    IN_FLIGHT_KIND,
    MODES,
    POLICY_IN_CHECKPOINT,
    POLICY_KIND,
    TEST_LOG,
    TRAIN_LOG,
    arrays_digest,
    file_digest,
    in_flight_path,
    in_flight_tests,
    latest_checkpoint,
    partial_checkpoints,
    read_state,
    read_train_log,
    write_state,
    write_tensors,
    write_train_log,
)
from pifuzz_rllib.rllib import callbacks as guided
from pifuzz_rllib.rllib.algo_config import algorithm_config, register_training_env
from pifuzz_rllib.rllib.policy import PolicySnapshot, snapshot_arrays, snapshot_from_algorithm, snapshot_from_arrays
from pifuzz_rllib.rllib.replay import restore_replay, save_replay

log = logging.getLogger("pifuzz")

# The train log's per-iteration figures that TensorBoard and a Tune sweep report.
SCALARS = (
    "episode_return_mean",
    "ordinary_return_mean",
    "p_star",
    "bug_starts",
    "bug_start_steps",
    "c_unique",
    "c_total",
)
STORE_TIMEOUT = 60.0  # seconds the C view may take to answer before it counts as lost


def _metric(result: dict, key: str, default: float) -> float:
    runners = result.get("env_runners", {})
    value = runners.get(key, result.get(key, default))
    return default if value is None else float(value)


def sampled_steps(result: dict, lifetime_before: int) -> float:
    """The env steps an RLlib iteration sampled (0 if none: RLlib reports NaN when no runner sampled), or, if
    the result does not say, the growth of the lifetime count since ``lifetime_before``."""
    if "num_env_steps_sampled" not in result.get("env_runners", {}):
        return _metric(result, "num_env_steps_sampled_lifetime", lifetime_before) - lifetime_before
    n = _metric(result, "num_env_steps_sampled", math.nan)
    return 0.0 if math.isnan(n) else n


def uniform_starts(states: list, k: int, seed: int) -> list:
    """``k`` of ``states`` drawn i.i.d. uniformly with replacement (``numpy.random.default_rng(seed)``): the
    control arm's starts, D's s states whatever the oracle says of them."""
    idx = np.random.default_rng(seed).integers(len(states), size=k)
    return [states[i] for i in idx]


@dataclasses.dataclass
class InFlight:
    test: int
    iteration: int
    env_steps: int
    pending: PendingTest
    policy: PolicySnapshot  # what the oracle tests: a checkpoint keeps it, so a resumed run can resubmit it
    digest: str = ""  # the policy's weights and filter stats (``arrays_digest``): a test of the same is a duplicate


class GuidedTraining:
    """One run of Algorithm 1 (``mode="guided"``), of ordinary training with the same tests (``"standard"``), or
    of the control arm (``"control"``: guided mode's p*, but episodes start at s states of D drawn uniformly)."""

    def __init__(
        self,
        run: RunConfig,
        mode: str,
        out: str | Path,
        pool_path: str | Path | None,
        resume: bool = False,
        callbacks: type | None = None,
    ):
        """``pool_path``: D (None when resuming: the checkpoint names it); ``callbacks``: see ``algorithm_config``."""
        if mode not in MODES:
            raise PifuzzError(f"mode must be one of {MODES}, got {mode!r}")
        if run.train is None:
            raise PifuzzError("the config has no train section")
        self.run, self.mode, self.out = run, mode, Path(out)
        self.domain = run.domain.build()
        self.t = run.train
        self.iteration, self.env_steps = 0, 0
        self.window: deque[float] = deque(maxlen=self.t.window)
        self.in_flight: list[InFlight] = []
        self.train_rows: list[dict[str, Any]] = []
        self.records: list[TestRecord] = []
        self.c = BugMultiset(self.domain)  # C itself; ``self.store`` is a view of it
        self.empty = 0  # RLlib iterations that sampled nothing since the last counted one
        self.store_rebuilds = 0  # times the view of C was found dead and rebuilt

        ckpt = latest_checkpoint(self.out) if resume else None
        if resume and ckpt is None:
            raise PifuzzError(f"{self.out}: no checkpoint to resume from")
        state = read_state(ckpt) if ckpt else None
        if state is not None:
            self._check_resumable(state, pool_path)
            pool_path = state["pool"]
        if pool_path is None:
            raise PifuzzError("no pool D given")
        self.pool_path = Path(pool_path)
        self.pool: Pool = read_pool(self.pool_path, expect=self.domain)
        self.pool_sha256 = file_digest(self.pool_path)
        if state is not None and state["pool_sha256"] != self.pool_sha256:
            raise PifuzzError(f"{self.pool_path}: the pool changed since the checkpoint {ckpt} was written")

        self.out.mkdir(parents=True, exist_ok=True)
        for partial in partial_checkpoints(self.out):  # left by a killed run: never complete, never resumed from
            shutil.rmtree(partial, ignore_errors=True)
        write_text(self.out / CONFIG, to_yaml(run))
        algo_config = algorithm_config(run, register_training_env(self.domain, run.seed), callbacks)
        self.store_name = f"pifuzz-bugs-{os.getpid()}-{id(self)}"
        self.store = get_or_create_bug_store(self.store_name, self.domain, lifetime=None)
        self.algo = algo_config.build_algo()
        self.oracle = Oracle.from_config(self.pool, run.oracle)
        self.settings = run.oracle.settings(run.seed)
        self.tb = SummaryWriter(str(self.out / "tb"))
        if ckpt is not None:
            try:
                self._restore(ckpt)
            except BaseException:  # a bad checkpoint file: free the algorithm, workers and store first
                self.stop()
                raise
        self._broadcast(self.c.unique)

    # -- Algorithm 1 ---------------------------------------------------------

    def iterate(self) -> dict[str, Any] | None:
        """One training iteration with Algorithm 1's bookkeeping; returns its train-log row, or None if the env
        runners sampled nothing (the iteration does not count: see the module's docstring)."""
        start = time.perf_counter()
        result = self.algo.train()
        returns, bug_starts, bug_start_steps = guided.collect_runner_stats(self.algo)
        self._check_view()
        if sampled_steps(result, self.env_steps) <= 0:
            return self._empty(returns)
        self.iteration += 1
        self.env_steps = int(_metric(result, "num_env_steps_sampled_lifetime", self.env_steps))
        self.window.extend(returns)
        checkpoint_due = self.iteration % self.t.checkpoint_every == 0 or self.iteration == self.t.iterations
        waited = time.perf_counter()
        # A test's result is folded in L·f iterations after it started, never "when ready": the run then
        # depends on its seed only, not on the oracle's speed (nor on when checkpoints are written).
        collected = self._collect(started_by=self.iteration - self.t.test_every)
        submitted = self._submit_test() if self.iteration % self.t.test_every == 0 else -1
        if self.iteration == self.t.iterations:  # the run's end: fold in the last test too
            collected += self._collect(started_by=self.iteration)
        waited = time.perf_counter() - waited
        unique, total = self.c.unique, self.c.total
        p = self._broadcast(unique)
        row = {
            "iteration": self.iteration,
            "env_steps": self.env_steps,
            "episode_return_mean": _metric(result, "episode_return_mean", math.nan),
            "ordinary_return_mean": float(np.mean(self.window)) if self.window else math.nan,
            "returns": returns,
            "window": list(self.window),
            "p_star": p,
            "bug_starts": bug_starts,
            "bug_start_steps": bug_start_steps,
            "c_unique": unique,
            "c_total": total,
            "test_submitted": submitted,
            "tests_collected": collected,
            "tests_in_flight": len(self.in_flight),
            "seconds": time.perf_counter() - start,
            "test_wait_seconds": waited,
            "empty_iterations": self.empty,
        }
        self.empty = 0
        self.train_rows.append(row)
        if collected:  # C and the test log change only when a test is folded in
            self._save(self.out)
        else:
            self._write_train_log(self.out)
        for key in SCALARS:
            self.tb.add_scalar(f"pifuzz/{key}", row[key], self.iteration)
        if checkpoint_due:
            self.checkpoint()
        return row

    def train(self, progress=None) -> None:
        """Iterate up to L iterations (checkpointing every ``checkpoint_every`` and at the end)."""
        while self.iteration < self.t.iterations:
            row = self.iterate()
            if progress is not None and row is not None:
                progress(row, self)

    def _empty(self, returns: list[float]) -> None:
        """An RLlib iteration that sampled nothing: not counted, logged; too many in a row end the run."""
        self.empty += 1
        self.window.extend(returns)  # none: no episode ended without a sample
        healthy = self.algo.env_runner_group.num_healthy_remote_workers()
        log.warning(
            "pifuzz: an RLlib iteration after iteration %d sampled no env steps (%d of %d env runners healthy); "
            "not counted (%d in a row)",
            self.iteration,
            healthy,
            self.t.env_runners,
            self.empty,
        )
        if self.empty >= self.t.max_empty_iterations:
            raise Incomplete(
                f"{self.out}: the env runners sampled nothing in {self.empty} RLlib iterations in a row after "
                f"iteration {self.iteration} ({healthy} of {self.t.env_runners} healthy); resume from the last "
                "checkpoint with --resume"
            )
        return None

    @property
    def last_bugs(self) -> int | None:
        """The number of bug states the last collected test found (None before the first)."""
        return self.records[-1].bugs if self.records else None

    def p_star(self) -> float:
        """p* from the current window (0 in standard mode)."""
        if self.mode == "standard":
            return 0.0
        return p_star(list(self.window), self.t.alpha, self.t.pstar_normalisation)

    def starts(self, unique: int, seed: int) -> list:
        """The batch of start states broadcast to the runners: ``starts_batch`` states of C, multiplicity-weighted
        (guided); as many s states of D drawn uniformly, bug or not (control), once C holds a state, so that the
        share of episodes started away from resets follows guided mode's rule; none in standard mode or while C
        is empty."""
        if self.mode == "standard" or unique == 0:
            return []
        if self.mode == "guided":
            return self.c.sample(self.t.starts_batch, seed)
        return uniform_starts(self.pool.s, self.t.starts_batch, seed)

    def _submit_test(self) -> int:
        test = len(self.records) + len(self.in_flight)
        self._start(test, self.iteration, self.env_steps, snapshot_from_algorithm(self.algo))
        return test

    def _start(self, test: int, iteration: int, env_steps: int, policy: PolicySnapshot) -> None:
        pending = self.oracle.submit(
            policy, self.settings, self.run.oracle.reset_episodes, name=f"iteration {iteration}"
        )
        self.in_flight.append(
            InFlight(test, iteration, env_steps, pending, policy, arrays_digest(snapshot_arrays(policy)))
        )

    def _tested_before(self, digest: str) -> int:
        """The first test of the run that tested these weights, or -1."""
        return next((r.test for r in self.records if r.policy_sha256 == digest), -1)

    def _collect(self, started_by: int) -> list[int]:
        """Fold the tests started at iteration ``started_by`` or before into C and the test log (waiting for them).

        A test of weights already tested adds nothing to C: its states' multiplicities would count one policy twice.
        """
        done = []
        while self.in_flight and self.in_flight[0].iteration <= started_by:
            job = self.in_flight.pop(0)
            result = job.pending.result()
            bugs, duplicate_of = result.bugs, self._tested_before(job.digest)
            if duplicate_of >= 0:
                log.warning(
                    "pifuzz: test %d (iteration %d) tested the weights of test %d again; its %d bug states are "
                    "not added to C again",
                    job.test,
                    job.iteration,
                    duplicate_of,
                    len(bugs),
                )
            elif bugs:
                self.add_bugs([self.pool.s_relaxed[i] for i in bugs], bugs, job.test)
            record = TestRecord.of(job.test, job.iteration, job.env_steps, result, job.digest, duplicate_of)
            self.records.append(record)
            self.tb.add_scalar("pifuzz/test_bugs", record.bugs, job.iteration)
            done.append(job.test)
        return done

    def _broadcast(self, unique: int) -> float:
        """Send p* and a batch of C's states (multiplicity-weighted; C holds ``unique`` states) to every env runner."""
        p = self.p_star()
        seed = int(np.random.SeedSequence([self.run.seed, self.iteration]).generate_state(1)[0])
        starts = self.starts(unique, seed)
        if starts:
            starts = ray.put(starts)  # the runners fetch it from the object store
        self.algo._pifuzz_broadcast = (starts, p)  # for on_env_runners_recreated
        guided.broadcast_starts(self.algo, starts, p)
        return p

    # -- C and its view ------------------------------------------------------

    def add_bugs(self, states: list, pair_ids: list[int], test: int) -> None:
        """Add the bug states of test ``test`` to C (``BugMultiset.add``), and to its view."""
        self.c.add(states, pair_ids, test)
        self._view(lambda store: store.add.remote(states, pair_ids, test))

    def _view(self, call) -> None:
        """``call(store)`` on the view of C; a dead view is rebuilt from C (it then holds C already)."""
        try:
            ray.get(call(self.store), timeout=STORE_TIMEOUT)
        except (ray.exceptions.RayActorError, ray.exceptions.GetTimeoutError) as e:
            self._rebuild_view(e)

    def _check_view(self) -> None:
        """Once an iteration: the view of C must answer and agree with C, or it is rebuilt."""
        try:
            counts = ray.get(self.store.counts.remote(), timeout=STORE_TIMEOUT)
        except (ray.exceptions.RayActorError, ray.exceptions.GetTimeoutError) as e:
            self._rebuild_view(e)
            return
        if tuple(counts) != (self.c.unique, self.c.total):
            ray.get(self.store.replace.remote(bugs_table(self.c)), timeout=STORE_TIMEOUT)

    def _rebuild_view(self, e: Exception) -> None:
        self.store_rebuilds += 1
        log.warning(
            "pifuzz: the bug multiset actor %s was lost (%s); rebuilt from the run's C (%d distinct, %d total)",
            self.store_name,
            type(e).__name__,
            self.c.unique,
            self.c.total,
        )
        ray.kill(self.store)
        self.store_name = f"{self.store_name.split('~')[0]}~{self.store_rebuilds}"  # a new name: never the dead one
        self.store = get_or_create_bug_store(self.store_name, self.domain, lifetime=None)
        ray.get(self.store.replace.remote(bugs_table(self.c)), timeout=STORE_TIMEOUT)

    # -- checkpoints -----------------------------------------------------------

    def checkpoint(self) -> Path:
        """Write ``checkpoints/iteration_NNNNNN`` atomically, with the policies of the tests in flight.

        If the write fails (a full disk), nothing of it is left and the error is a one-line ``WriteError``; the
        older checkpoints are untouched.
        """
        final = self.out / "checkpoints" / f"iteration_{self.iteration:06d}"
        tmp = final.with_name(f".{final.name}.tmp")
        shutil.rmtree(tmp, ignore_errors=True)
        try:
            self._write_checkpoint(tmp)
            if final.exists():
                shutil.rmtree(final)
            os.replace(tmp, final)
        except BaseException as e:
            shutil.rmtree(tmp, ignore_errors=True)
            if isinstance(e, OSError):
                raise write_error(final, e, "checkpoint not written") from e
            raise
        return final

    def _write_checkpoint(self, tmp: Path) -> None:
        tmp.mkdir(parents=True)
        self.algo.save_to_path(str((tmp / ALGORITHM_IN_CHECKPOINT).resolve()))
        save_replay(self.algo, tmp, self.domain)  # DQN: RLlib's checkpoint leaves the replay buffer out
        write_text(tmp / CONFIG, to_yaml(self.run))  # with the policy's rows: the policy, readable without pickle
        write_tensors(
            tmp / POLICY_IN_CHECKPOINT, snapshot_arrays(snapshot_from_algorithm(self.algo)), POLICY_KIND, self.domain
        )
        self._save(tmp)
        if self.in_flight:
            (tmp / IN_FLIGHT).mkdir()
        for job in self.in_flight:
            write_tensors(
                in_flight_path(tmp, job.test),
                snapshot_arrays(job.policy),
                IN_FLIGHT_KIND,
                self.domain,
                test=str(job.test),
                iteration=str(job.iteration),
                env_steps=str(job.env_steps),
            )
        state = {
            "mode": self.mode,
            "seed": self.run.seed,
            "pool": str(self.pool_path.resolve()),
            "pool_sha256": self.pool_sha256,
        }
        write_state(tmp, state, self.domain)

    def _check_resumable(self, state: dict[str, Any], pool_path) -> None:
        if state["mode"] != self.mode or state["seed"] != self.run.seed:
            raise PifuzzError(
                f"{self.out}: the checkpoint is of a {state['mode']} run with seed {state['seed']}, "
                f"not {self.mode} with seed {self.run.seed}"
            )
        if pool_path is not None and Path(pool_path).resolve() != Path(state["pool"]):
            raise PifuzzError(f"{self.out}: the checkpoint was trained on the pool {state['pool']}, not {pool_path}")

    def _save(self, folder: Path, c: pa.Table | None = None) -> None:
        """C (``c``, or the store's), the test log and the train log into ``folder``."""
        write_parquet(folder / BUGS, bugs_table(self.c) if c is None else c)
        write_log(folder / TEST_LOG, self.domain, self.records)
        self._write_train_log(folder)

    def _write_train_log(self, folder: Path) -> None:
        """The train log, whose header also names the run's mode and seed (a run is readable before its
        first checkpoint)."""
        write_train_log(folder / TRAIN_LOG, self.train_rows, self.domain, mode=self.mode, seed=str(self.run.seed))

    def _restore(self, ckpt: Path) -> None:
        self.algo.restore_from_path(str((ckpt / ALGORITHM_IN_CHECKPOINT).resolve()))
        restore_replay(self.algo, ckpt, self.domain)
        self.c = read_bugs(ckpt / BUGS, self.domain)
        c = bugs_table(self.c)
        self._view(lambda store: store.replace.remote(c))
        self.records = read_log(ckpt / TEST_LOG, self.domain)
        self.train_rows = read_train_log(ckpt / TRAIN_LOG, self.domain)
        last = self.train_rows[-1]  # a checkpoint follows an iteration
        self.iteration, self.env_steps = last["iteration"], last["env_steps"]
        self.window.extend(last["window"])
        like = snapshot_from_algorithm(self.algo)  # the restored module: the saved weights must fit it
        for test, iteration, env_steps, arrays, path in in_flight_tests(ckpt, self.domain):
            policy = snapshot_from_arrays(like, arrays, str(path))
            if test != len(self.records) + len(self.in_flight):
                raise PifuzzError(f"{ckpt}: its test in flight {test} does not follow its test log")
            self._start(test, iteration, env_steps, policy)  # the same policy and settings: the same result
        # The live files may hold rows written after this checkpoint: the resumed run redoes them.
        self._save(self.out, c)

    def stop(self) -> None:
        """Free the algorithm, the oracle workers and the bug store."""
        self.tb.close()
        self.algo.stop()
        self.oracle.shutdown()
        ray.kill(self.store)
