"""A study's planned runs, run to the end however often the runner is stopped (``pifuzz study run``).

A study file (``results/<domain>/study.yaml``, ``results.Study``) plans its runs (``plan``: folder, mode, seed,
verdict, config) and records the finished ones (``runs``). The runner starts every planned run that is not
finished as a ``pifuzz train`` process of its own, ``--parallel`` at a time, in ``WORK/<folder>/``; a run with a
checkpoint there is resumed from its newest one (``--resume``). When a run finishes it

1. copies the run's ``config.yaml``, ``train-log.parquet``, ``test-log.parquet`` and its final policy
   (``policy.parquet`` of the last checkpoint, typed rows: ``pifuzz score STUDY_DIR/FOLDER`` scores it) into the
   study folder (a temporary folder renamed into place),
2. appends the run to the study file's ``runs`` (written atomically): command, commits, date, wall time and the
   machine's 1-minute load average while it ran (from ``WORK/.ledger/<folder>.yaml``, updated as it runs),
3. regenerates the tables and figures of the results folder (``results.regenerate``), and with ``commit`` commits
   the study folder, RESULTS.md and the figures with git.

Stopping. A finished run is one in the study file's ``runs``: nothing else counts, so a run stopped at any
moment is at worst partial, and is resumed, never recorded. SIGINT or SIGTERM stop the runs (SIGINT: each
``pifuzz train`` stops its Ray) and wait for them; on Linux each run also dies with the runner
(``PR_SET_PDEATHSIG``), SIGKILL included, so a restarted runner never meets a run of the old one still writing.
A run killed before its first checkpoint starts again from nothing; one killed later loses the iterations since
its newest checkpoint. The rows up to that checkpoint are kept exactly; RLlib's checkpoint does not hold the
env runners' episodes in progress, so the resumed run samples fresh episodes from there (its later rows are
those of a resumed run, not of an uninterrupted one).
"""

from __future__ import annotations

import contextlib
import ctypes
import dataclasses
import datetime
import fcntl
import os
import shlex
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import yaml

import pifuzz_rllib
from pifuzz_rllib.core.config import load_config
from pifuzz_rllib.core.domains import domain_class
from pifuzz_rllib.core.errors import PifuzzError
from pifuzz_rllib.io.atomic import write_text
from pifuzz_rllib.io.runs import (
    CONFIG,
    POLICY_IN_CHECKPOINT,
    TEST_LOG,
    TRAIN_LOG,
    file_digest,
    latest_checkpoint,
    read_train_log,
)
from pifuzz_rllib.results import PlannedRun, Study, read_study, regenerate

COPIED = (CONFIG, TRAIN_LOG, TEST_LOG)
LEDGER = ".ledger"
HEARTBEAT = 15.0  # seconds between ledger updates of a running run (the wall time a SIGKILL can lose)
POLL = 2.0


@dataclasses.dataclass
class RunState:
    """Where a planned run stands: ``done`` (recorded in the study file), ``partial`` (iteration i of L, newest
    checkpoint) or ``not started``."""

    planned: PlannedRun
    status: str
    iteration: int = 0
    iterations: int = 0
    checkpoint: str | None = None

    def line(self) -> str:
        p = self.planned
        head = f"{p.folder}: {p.mode} seed {p.seed} ({p.verdict})"
        if self.status == "partial":
            ckpt = self.checkpoint or "none yet: it starts again from iteration 0"
            return f"{head}: partial, iteration {self.iteration} of {self.iterations}, last checkpoint {ckpt}"
        return f"{head}: {self.status}"


def run_state(study_dir: Path, study: Study, work: Path, planned: PlannedRun) -> RunState:
    """The state of one planned run, read from the study file and the run's work folder."""
    if any(r.folder == planned.folder for r in study.runs):
        return RunState(planned, "done")
    out = work / planned.folder
    if not (out / TRAIN_LOG).exists() and latest_checkpoint(out) is None:
        return RunState(planned, "not started")
    config = load_config(out / CONFIG, import_plugins=False)
    rows = read_train_log(out / TRAIN_LOG, config.domain.build()) if (out / TRAIN_LOG).exists() else []
    ckpt = latest_checkpoint(out)
    return RunState(
        planned,
        "partial",
        rows[-1]["iteration"] if rows else 0,
        config.train.iterations,
        None if ckpt is None else ckpt.name,
    )


def status(study_path: Path, work: Path | None = None) -> list[RunState]:
    """One ``RunState`` per planned run, in the plan's order."""
    study_dir, study = read_study(study_path)
    work = default_work(study) if work is None else work
    return [run_state(study_dir, study, work, p) for p in study.plan]


def default_work(study: Study) -> Path:
    return Path("runs") / "study" / study.domain


def pool_of(study_dir: Path, study: Study) -> Path:
    """The study's pool beside its study file, checked against the recorded SHA-256."""
    pool = study_dir / study.pool
    if not pool.is_file():
        raise PifuzzError(f"{pool}: the study's pool is missing; make it with: {study.pool_command}")
    digest = file_digest(pool)
    if digest != study.pool_sha256:
        raise PifuzzError(f"{pool}: SHA-256 {digest[:12]}… is not the study's {study.pool_sha256[:12]}…")
    return pool


def train_command(planned: PlannedRun, config: str, pool: str, out: str) -> list[str]:
    """The ``pifuzz train`` arguments of a planned run (without ``--resume``)."""
    return [
        "pifuzz",
        "train",
        "--config",
        config,
        "--mode",
        planned.mode,
        "--seed",
        str(planned.seed),
        "--verdict",
        planned.verdict,
        "--pool",
        pool,
        "--out",
        out,
        "--quiet",
        *planned.options,
    ]


def code_commit() -> str:
    """The git commit of the code that runs (``-dirty`` if the package or configs differ from it), or the
    package's version outside a git checkout."""
    root = Path(pifuzz_rllib.__file__).resolve().parent.parent
    try:
        head = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(root), "status", "--porcelain", "--", "pifuzz_rllib", "configs"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return f"pifuzz-rllib {pifuzz_rllib.__version__}"
    return head + ("-dirty" if dirty else "")


# -- the ledger of a run: wall time and load, as it runs --------------------------------


def read_ledger(path: Path) -> dict:
    if not path.exists():
        return {"segments": []}
    return yaml.safe_load(path.read_text()) or {"segments": []}


def write_ledger(path: Path, ledger: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    write_text(path, yaml.safe_dump(ledger, sort_keys=False))


@dataclasses.dataclass
class Running:
    planned: PlannedRun
    proc: subprocess.Popen
    ledger_path: Path
    ledger: dict
    started: float
    beat: float = 0.0

    def heartbeat(self, force: bool = False) -> None:
        now = time.monotonic()
        if not force and now - self.beat < HEARTBEAT:
            return
        self.beat = now
        segment = self.ledger["segments"][-1]
        segment["seconds"] = round(now - self.started, 1)
        load = os.getloadavg()[0]
        segment["load"] = [round(min(segment["load"][0], load), 2), round(max(segment["load"][1], load), 2)]
        write_ledger(self.ledger_path, self.ledger)


def die_with_parent() -> None:
    """In the child, before exec: die when the runner dies (Linux ``prctl(PR_SET_PDEATHSIG, SIGKILL)``)."""
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)


# -- the runner ----------------------------------------------------------------------------------


@contextlib.contextmanager
def locked(work: Path) -> Iterator[None]:
    """One runner per work folder."""
    work.mkdir(parents=True, exist_ok=True)
    with open(work / ".lock", "w") as f:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise PifuzzError(f"{work}: another pifuzz study run is using this work folder") from None
        yield


class StudyRunner:
    """Runs the unfinished runs of one study (see the module's docstring)."""

    def __init__(
        self,
        study_path: Path,
        work: Path | None = None,
        parallel: int = 1,
        address: str | None = None,
        commit: bool = False,
        log=print,
    ):
        if parallel < 1:
            raise PifuzzError(f"--parallel must be at least 1, got {parallel}")
        self.study_path = Path(study_path)
        self.study_dir, study = read_study(self.study_path)
        self.work = (default_work(study) if work is None else Path(work)).resolve()
        self.pool = pool_of(self.study_dir, study).resolve()
        self.parallel, self.address, self.commit, self.log = parallel, address, commit, log
        self.code = code_commit()
        self.stopping = False
        self._import_domains()

    def _import_domains(self) -> None:
        """Read every planned run's config and every study's domain of the results folder now: their modules are
        imported at the start, so a run finishing hours later meets the code the runner started with, not a
        checkout changed meanwhile (and a bad config fails before any run)."""
        for planned in self.study.plan:
            load_config(planned.config or self.study_config())
        for path in sorted(self.study_dir.parent.glob("*/study.yaml")):
            with contextlib.suppress(PifuzzError):  # another study's problems are its own runner's
                domain_class(read_study(path)[1].domain)

    def run(self) -> list[str]:
        """Run until every planned run is finished (or failed); returns the folders that failed."""
        with locked(self.work):
            previous = {s: signal.signal(s, self._stop) for s in (signal.SIGINT, signal.SIGTERM)}
            try:
                return self._loop()
            finally:
                for s, handler in previous.items():
                    signal.signal(s, handler)

    def _stop(self, signum, frame) -> None:
        self.stopping = True

    def _loop(self) -> list[str]:
        _, study = read_study(self.study_path)
        todo = [p for p in study.plan if run_state(self.study_dir, study, self.work, p).status != "done"]
        self.log(f"{self.study_path}: {len(study.plan) - len(todo)} of {len(study.plan)} planned runs done")
        for planned in [p for p in todo if self._finished(p)]:  # finished, but the runner stopped before recording
            todo.remove(planned)
            self._record(planned, read_ledger(self.work / LEDGER / f"{planned.folder}.yaml"))
        running: list[Running] = []
        failed: list[str] = []
        while (todo or running) and not self.stopping:
            while todo and len(running) < self.parallel:
                running.append(self._start(todo.pop(0)))
            time.sleep(POLL)
            for r in list(running):
                r.heartbeat()
                if r.proc.poll() is None:
                    continue
                running.remove(r)
                r.heartbeat(force=True)
                if r.proc.returncode == 0 and self._finished(r.planned):
                    self._record(r.planned, r.ledger)
                else:
                    failed.append(r.planned.folder)
                    self.log(
                        f"{r.planned.folder}: pifuzz train exited with {r.proc.returncode}; see "
                        f"{self.work / LEDGER / (r.planned.folder + '.out')} (it is resumed at the next start)"
                    )
        if self.stopping:
            self._stop_all(running)
            raise KeyboardInterrupt
        return failed

    def _start(self, planned: PlannedRun) -> Running:
        out = self.work / planned.folder
        ckpt = latest_checkpoint(out)
        if ckpt is None and out.exists():  # killed before its first checkpoint: nothing to resume
            shutil.rmtree(out)
        args = train_command(planned, planned.config or self.study_config(), str(self.pool), str(out))
        args += ["--resume"] if ckpt is not None else []
        args += ["--address", self.address] if self.address else []
        ledger_path = self.work / LEDGER / f"{planned.folder}.yaml"
        ledger = read_ledger(ledger_path) if ckpt is not None else {"segments": []}
        load = round(os.getloadavg()[0], 2)
        ledger["segments"].append(
            {"commit": self.code, "date": datetime.date.today().isoformat(), "seconds": 0.0, "load": [load, load]}
        )
        write_ledger(ledger_path, ledger)
        self.log(f"{planned.folder}: {'resumed from ' + ckpt.name if ckpt else 'started'}")
        output = open(self.work / LEDGER / f"{planned.folder}.out", "ab")  # the child's stdout and stderr
        cmd = [sys.executable, "-m", "pifuzz_rllib.cli", *args[1:]]
        proc = subprocess.Popen(cmd, stdout=output, stderr=subprocess.STDOUT, preexec_fn=die_with_parent)
        output.close()
        return Running(planned, proc, ledger_path, ledger, time.monotonic())

    def study_config(self) -> str:
        _, study = read_study(self.study_path)
        return study.domain

    def _finished(self, planned: PlannedRun) -> bool:
        """Whether the run's work folder holds all of it: the train log's last row is iteration L (written after the
        run's last test was folded in) and the newest checkpoint is L's."""
        out = self.work / planned.folder
        if not (out / TRAIN_LOG).exists() or not (out / CONFIG).exists():
            return False
        config = load_config(out / CONFIG, import_plugins=False)
        rows = read_train_log(out / TRAIN_LOG, config.domain.build())
        ckpt, last = latest_checkpoint(out), config.train.iterations
        return bool(rows) and rows[-1]["iteration"] == last and getattr(ckpt, "name", "") == f"iteration_{last:06d}"

    def _record(self, planned: PlannedRun, ledger: dict) -> None:
        out = self.work / planned.folder
        target = self.study_dir / planned.folder
        tmp = self.study_dir / f".{planned.folder}.tmp"
        shutil.rmtree(tmp, ignore_errors=True)
        tmp.mkdir()
        for name in COPIED:
            shutil.copy2(out / name, tmp / name)
        shutil.copy2(latest_checkpoint(out) / POLICY_IN_CHECKPOINT, tmp / POLICY_IN_CHECKPOINT)  # the final policy
        if target.exists():
            shutil.rmtree(target)
        os.replace(tmp, target)
        segments = ledger["segments"]
        command = train_command(planned, planned.config or self.study_config(), self.study.pool, planned.folder)
        entry = {
            "folder": planned.folder,
            "command": shlex.join(command),
            "commit": ", ".join(dict.fromkeys(s["commit"] for s in segments)),
            "date": segments[-1]["date"],
            "wall_seconds": round(sum(s["seconds"] for s in segments), 1),
            "load": [min(s["load"][0] for s in segments), max(s["load"][1] for s in segments)],
            "segments": len(segments),
        }
        raw = yaml.safe_load(self.study_path.read_text())
        raw["runs"] = [x for x in raw.get("runs", []) if x["folder"] != planned.folder] + [entry]
        write_text(self.study_path, yaml.safe_dump(raw, sort_keys=False, allow_unicode=True))
        self.log(
            f"{planned.folder}: finished in {entry['wall_seconds']:.0f} s over {len(segments)} segment(s), "
            f"load {entry['load'][0]}-{entry['load'][1]}"
        )
        results = self.study_dir.parent
        try:
            regenerate(results)
        except PifuzzError as e:
            self.log(f"{results}: tables not regenerated: {e}")
        if self.commit:
            self._git_commit(planned, results)

    @property
    def study(self) -> Study:
        return read_study(self.study_path)[1]

    def _git_commit(self, planned: PlannedRun, results: Path) -> None:
        paths = [str(p.resolve()) for p in (self.study_dir, results / "RESULTS.md", results / "figures")]  # any cwd
        message = f"results/{self.study.domain}: {planned.folder} finished ({planned.mode}, seed {planned.seed})"
        for cmd in (["git", "add", "--", *paths], ["git", "commit", "-q", "-m", message, "--", *paths]):
            done = subprocess.run(cmd, cwd=results, capture_output=True, text=True)
            if done.returncode != 0:
                self.log(f"git: {' '.join(cmd[:2])} failed: {' '.join(done.stderr.split())[:200]}")
                return

    def _stop_all(self, running: list[Running], grace: float = 60.0) -> None:
        """SIGINT to every run (each stops its own Ray), then SIGKILL what is left after ``grace`` seconds."""
        for r in running:
            with contextlib.suppress(ProcessLookupError):
                r.proc.send_signal(signal.SIGINT)
        deadline = time.monotonic() + grace
        for r in running:
            try:
                r.proc.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                r.proc.kill()
                r.proc.wait()
            r.heartbeat(force=True)
            self.log(f"{r.planned.folder}: stopped; resumed from its newest checkpoint at the next start")
