"""A study's planned runs, run to the end however often the runner is stopped (``pifuzz study run``), and
recorded runs trained again and compared with their logs (``pifuzz study reproduce``, ``Reproducer`` below).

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
import math
import os
import shlex
import shutil
import signal
import statistics
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pyarrow.parquet as pq
import yaml

import pifuzz_rllib
from pifuzz_rllib.core.config import load_config
from pifuzz_rllib.core.domains import domain_class
from pifuzz_rllib.core.errors import PifuzzError
from pifuzz_rllib.io.atomic import atomic_path, write_text
from pifuzz_rllib.io.results import TEST_TIMING, read_log
from pifuzz_rllib.io.runs import (
    CONFIG,
    POLICY_IN_CHECKPOINT,
    TEST_LOG,
    TRAIN_LOG,
    TRAIN_TIMING,
    file_digest,
    latest_checkpoint,
    read_train_log,
)
from pifuzz_rllib.results import PlannedRun, Study, StudyRun, read_study, regenerate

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


def remaining_seconds(states: list[RunState], study: Study) -> dict[str, float] | None:
    """Run time left per mode: each run not done costs the median wall time of the study's finished runs of its
    mode (of all its finished runs if none of that mode has finished), a partial run only its share of iterations
    still to go. ``None`` if runs remain and none has finished."""
    mode_of = {p.folder: p.mode for p in study.plan}
    walls = [(mode_of.get(r.folder), r.wall_seconds) for r in study.runs]
    left: dict[str, float] = {}
    for s in states:
        if s.status == "done":
            continue
        mode = s.planned.mode
        known = [w for m, w in walls if m == mode] or [w for _, w in walls]
        if not known:
            return None
        todo = 1.0 - s.iteration / s.iterations if s.status == "partial" and s.iterations else 1.0
        left[mode] = left.get(mode, 0.0) + statistics.median(known) * todo
    return left


def default_work(study: Study) -> Path:
    return Path("runs") / "study" / study.key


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
    job: PlannedRun | StudyRun  # a planned run (pifuzz study run) or a recorded one (pifuzz study reproduce)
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
    """Runs the unfinished runs of one study (see the module's docstring).

    A job is a run to train into ``WORK/<job.folder>``: here a planned run. The hooks ``_todo``, ``_args``,
    ``_new_ledger`` and ``_record`` say which jobs, with which ``pifuzz train`` arguments, and what happens when one
    finishes; ``resumes`` whether a job stopped after a checkpoint goes on from it or starts again."""

    resumes = True
    again = "it is resumed from its newest checkpoint at the next start"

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
        self.work = (self.default_work(study) if work is None else Path(work)).resolve()
        self.pool = pool_of(self.study_dir, study).resolve()
        self.parallel, self.address, self.commit, self.log = parallel, address, commit, log
        self.code = code_commit()
        self.stopping = False
        self._import_domains()

    @staticmethod
    def default_work(study: Study) -> Path:
        return default_work(study)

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
        """Run until every job is finished (or failed); returns the folders that failed."""
        with locked(self.work):
            previous = {s: signal.signal(s, self._stop) for s in (signal.SIGINT, signal.SIGTERM)}
            try:
                return self._loop()
            finally:
                for s, handler in previous.items():
                    signal.signal(s, handler)

    def _stop(self, signum, frame) -> None:
        self.stopping = True

    def _todo(self) -> list[PlannedRun]:
        """The planned runs not recorded as finished, in the plan's order."""
        _, study = read_study(self.study_path)
        todo = [p for p in study.plan if run_state(self.study_dir, study, self.work, p).status != "done"]
        self.log(f"{self.study_path}: {len(study.plan) - len(todo)} of {len(study.plan)} planned runs done")
        return todo

    def _args(self, planned: PlannedRun, out: Path) -> list[str]:
        return train_command(planned, planned.config or self.study_config(), str(self.pool), str(out))

    def _new_ledger(self, job) -> dict:
        return {"segments": []}

    def _loop(self) -> list[str]:
        todo = self._todo()
        for job in [j for j in todo if self._finished(j)]:  # finished, but the runner stopped before recording
            todo.remove(job)
            self._record(job, read_ledger(self.work / LEDGER / f"{job.folder}.yaml"))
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
                if r.proc.returncode == 0 and self._finished(r.job):
                    self._record(r.job, r.ledger)
                else:
                    failed.append(r.job.folder)
                    self.log(
                        f"{r.job.folder}: pifuzz train exited with {r.proc.returncode}; see "
                        f"{self.work / LEDGER / (r.job.folder + '.out')} ({self.again})"
                    )
        if self.stopping:
            self._stop_all(running)
            raise KeyboardInterrupt
        return failed

    def _start(self, job) -> Running:
        out = self.work / job.folder
        ckpt = latest_checkpoint(out) if self.resumes else None
        if ckpt is None and out.exists():  # killed before its first checkpoint (or never resumed): start afresh
            shutil.rmtree(out)
        args = self._args(job, out)
        args += ["--resume"] if ckpt is not None else []
        args += ["--address", self.address] if self.address else []
        ledger_path = self.work / LEDGER / f"{job.folder}.yaml"
        ledger = read_ledger(ledger_path) if ckpt is not None else self._new_ledger(job)
        load = round(os.getloadavg()[0], 2)
        ledger["segments"].append(
            {"commit": self.code, "date": datetime.date.today().isoformat(), "seconds": 0.0, "load": [load, load]}
        )
        write_ledger(ledger_path, ledger)
        self.log(f"{job.folder}: {'resumed from ' + ckpt.name if ckpt else 'started'}")
        output = open(self.work / LEDGER / f"{job.folder}.out", "ab")  # the child's stdout and stderr
        cmd = [sys.executable, "-m", "pifuzz_rllib.cli", *args[1:]]
        proc = subprocess.Popen(cmd, stdout=output, stderr=subprocess.STDOUT, preexec_fn=die_with_parent)
        output.close()
        return Running(job, proc, ledger_path, ledger, time.monotonic())

    def study_config(self) -> str:
        _, study = read_study(self.study_path)
        return study.domain

    def _finished(self, job) -> bool:
        """Whether the job's work folder holds all of it: the train log's last row is iteration L (written after the
        run's last test was folded in) and the newest checkpoint is L's."""
        out = self.work / job.folder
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
        # the config names the pool as the recorded command does (beside study.yaml), not by this machine's path
        text = (tmp / CONFIG).read_text()
        (tmp / CONFIG).write_text(text.replace(f"pool: {self.pool}", f"pool: {self.study.pool}"))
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
        self._regenerate()
        if self.commit:
            self._git_commit(planned, self.study_dir.parent)

    def _regenerate(self) -> None:
        results = self.study_dir.parent
        try:
            regenerate(results)
        except PifuzzError as e:
            self.log(f"{results}: tables not regenerated: {e}")

    @property
    def study(self) -> Study:
        return read_study(self.study_path)[1]

    def _git_commit(self, planned: PlannedRun, results: Path) -> None:
        message = f"results/{self.study.key}: {planned.folder} finished ({planned.mode}, seed {planned.seed})"
        self._commit_results(message)

    def _commit_results(self, message: str) -> None:
        """git-commit the study folder, RESULTS.md and the figures (whatever the study path is relative to)."""
        results = self.study_dir.parent
        paths = [str(p.resolve()) for p in (self.study_dir, results / "RESULTS.md", results / "figures")]  # any cwd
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
            self.log(f"{r.job.folder}: stopped; {self.again}")


# -- reproducing a recorded run ------------------------------------------------------------------

TIMING = {TRAIN_LOG: TRAIN_TIMING, TEST_LOG: TEST_TIMING}  # wall-time columns: the only ones equal runs may differ in
ROWS = "(rows)"


def default_reproduce_work(study: Study) -> Path:
    return Path("runs") / "reproduce" / study.key


def rerun_command(command: str, pool: str, out: str) -> list[str]:
    """A recorded ``pifuzz train`` command with its pool and its output folder replaced (and no ``--resume`` or
    ``--address``: a reproduction trains from nothing, on its own Ray)."""
    try:
        args = shlex.split(command)
    except ValueError as e:
        raise PifuzzError(f"cannot read the recorded command {command!r}: {e}") from None
    if args[:2] != ["pifuzz", "train"]:
        raise PifuzzError(f"the recorded command {command!r} is not a pifuzz train command")
    kept, rest = [], args[2:]
    while rest:
        arg = rest.pop(0)
        if arg in ("--pool", "--out", "--address"):
            rest = rest[1:]
        elif arg != "--resume" and not arg.startswith(("--pool=", "--out=", "--address=")):
            kept.append(arg)
    return ["pifuzz", "train", *kept, "--pool", pool, "--out", out]


def same(a, b) -> bool:
    """Equal, NaN equal to NaN, inside lists and mappings too."""
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    return a == b


@dataclasses.dataclass(frozen=True)
class Difference:
    """The first place two logs differ: row ``row`` (0-based) of ``log`` in ``column``, or their row counts
    (``column`` is ``ROWS``, after ``row`` equal rows)."""

    log: str
    row: int
    column: str
    recorded: object
    reproduced: object

    def line(self) -> str:
        if self.column == ROWS:
            return (
                f"{self.log}: {self.recorded} rows recorded, {self.reproduced} reproduced (the first {self.row} equal)"
            )
        return (
            f"{self.log} row {self.row}, column {self.column}: recorded {shorten(self.recorded)}, "
            f"reproduced {shorten(self.reproduced)}"
        )


def shorten(value, width: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= width else text[: width - 1] + "…"


def first_difference(log: str, recorded: list[dict], reproduced: list[dict], columns: list[str]) -> Difference | None:
    """The first row and column (in ``columns``' order) where ``reproduced`` differs from ``recorded``, or the row
    counts if one is a prefix of the other; None if they are equal."""
    for i, (a, b) in enumerate(zip(recorded, reproduced)):
        for c in columns:
            if not same(a[c], b[c]):
                return Difference(log, i, c, a[c], b[c])
    if len(recorded) != len(reproduced):
        return Difference(log, min(len(recorded), len(reproduced)), ROWS, len(recorded), len(reproduced))
    return None


def log_rows(folder: Path, name: str) -> tuple[list[dict], list[str]]:
    """The rows of a run folder's train or test log, read with the run's own domain, and the columns its file
    holds (an older schema holds fewer; the readers fill them with defaults)."""
    path = folder / name
    if not path.is_file() or not (folder / CONFIG).is_file():
        raise PifuzzError(f"{folder}: lacks {name if not path.is_file() else CONFIG}; it cannot be compared")
    domain = load_config(folder / CONFIG, import_plugins=False).domain.build()
    if name == TRAIN_LOG:
        return read_train_log(path, domain), pq.read_schema(path).names
    return [dataclasses.asdict(r) for r in read_log(path, domain)], pq.read_schema(path).names


def compare_logs(recorded: Path, reproduced: Path) -> Difference | None:
    """The first difference of the run folder ``reproduced`` from ``recorded``: the train logs, then the test logs,
    row for row in every column the recorded log holds except the wall-time ones (``TIMING``); None if equal."""
    for name, timing in TIMING.items():
        theirs, columns = log_rows(recorded, name)
        ours, _ = log_rows(reproduced, name)
        found = first_difference(name, theirs, ours, [c for c in columns if c not in timing])
        if found is not None:
            return found
    return None


def config_differences(recorded: Path, reproduced: Path) -> list[str]:
    """``key: recorded → reproduced`` for each dotted key of the two runs' resolved configs that differs (the pool's
    path aside): where to look first when their logs differ."""

    def flat(node: dict, prefix: str = "") -> dict:
        out = {}
        for k, v in node.items():
            out |= flat(v, f"{prefix}{k}.") if isinstance(v, dict) else {f"{prefix}{k}": v}
        return out

    a, b = (flat(load_config(f / CONFIG, import_plugins=False).model_dump(mode="json")) for f in (recorded, reproduced))
    keys = sorted(k for k in set(a) | set(b) if k != "train.pool" and a.get(k) != b.get(k))
    return [f"{k}: {a.get(k)!r} → {b.get(k)!r}" for k in keys]


class Reproducer(StudyRunner):
    """Trains recorded runs of a study again with their recorded commands (``pifuzz study reproduce``).

    Each run trains from nothing into ``WORK/<folder>`` (a reproduction is never resumed: a resumed run's later rows
    are not an uninterrupted run's); the recorded files are only read while it runs. When it finishes, its train and
    test logs are compared row for row with the recorded ones (``compare_logs``), the outcome is appended to the
    run's ``reproductions`` in the study file (commit, date, wall time, equal or the first difference), and, if the
    logs are equal and the recorded run lacks its final policy, the reproduced ``policy.parquet`` is added to the
    run's folder (atomically). Then RESULTS.md is regenerated (and, with ``commit``, committed)."""

    resumes = False
    again = "it starts again from nothing at the next start: a reproduction is never resumed"

    def __init__(self, study_path: Path, folders: list[str], work: Path | None = None, parallel: int = 1, **kwargs):
        super().__init__(study_path, work, parallel, **kwargs)
        recorded = {r.folder: r for r in self.study.runs}
        unknown = [f for f in folders if f not in recorded]
        if unknown or not folders:
            raise PifuzzError(
                f"{self.study_path}: {', '.join(unknown) or 'no folder given'}: not a recorded run "
                f"(recorded: {', '.join(recorded) or 'none'})"
            )
        self.jobs = [recorded[f] for f in dict.fromkeys(folders)]
        self.outcomes: dict[str, Difference | None] = {}
        study_dir = self.study_dir.resolve()
        if self.work == study_dir or study_dir in self.work.parents or self.work in study_dir.parents:
            raise PifuzzError(f"{self.work}: the work folder holds or is inside the study folder; give a fresh --work")
        for job in self.jobs:
            rerun_command(job.command, str(self.pool), job.folder)  # a bad recorded command fails before any run
            for name in COPIED:
                if not (self.study_dir / job.folder / name).is_file():
                    raise PifuzzError(f"{self.study_dir / job.folder}: lacks {name}; there is nothing to compare")
            out, ledger = self.work / job.folder, read_ledger(self.work / LEDGER / f"{job.folder}.yaml")
            if out.exists() and ledger.get("reproduces") != job.command:
                raise PifuzzError(f"{out}: exists and is not a reproduction of {job.folder}; give a fresh --work")

    @staticmethod
    def default_work(study: Study) -> Path:
        return default_reproduce_work(study)

    def _todo(self) -> list[StudyRun]:
        self.log(f"{self.study_path}: reproducing {len(self.jobs)} recorded run(s) in {self.work}")
        for job in self.jobs:
            if job.segments > 1:
                self.log(
                    f"{job.folder}: recorded in {job.segments} segments (resumed from a checkpoint): its rows past "
                    "that checkpoint are not an uninterrupted run's, so an uninterrupted reproduction differs there"
                )
        return list(self.jobs)

    def _args(self, job: StudyRun, out: Path) -> list[str]:
        return rerun_command(job.command, str(self.pool), str(out))

    def _new_ledger(self, job: StudyRun) -> dict:
        return {"reproduces": job.command, "segments": []}

    def _record(self, job: StudyRun, ledger: dict) -> None:
        out, target = self.work / job.folder, self.study_dir / job.folder
        found = compare_logs(target, out)
        for line in config_differences(target, out):
            self.log(f"{job.folder}: the configs differ in {line}")
        policy = target / POLICY_IN_CHECKPOINT
        added = found is None and not policy.exists()
        if added:
            with atomic_path(policy) as tmp:
                shutil.copyfile(latest_checkpoint(out) / POLICY_IN_CHECKPOINT, tmp)
        segments = ledger["segments"]
        entry = {
            "commit": ", ".join(dict.fromkeys(s["commit"] for s in segments)),
            "date": segments[-1]["date"],
            "wall_seconds": round(sum(s["seconds"] for s in segments), 1),
            "equal": found is None,
        }
        if found is not None:
            entry["difference"] = found.line()
        raw = yaml.safe_load(self.study_path.read_text())
        for run in raw["runs"]:
            if run["folder"] == job.folder:
                run["reproductions"] = [*run.get("reproductions", []), entry]
        write_text(self.study_path, yaml.safe_dump(raw, sort_keys=False, allow_unicode=True))
        self.outcomes[job.folder] = found
        if found is None:
            self.log(
                f"{job.folder}: reproduced in {entry['wall_seconds']:.0f} s: train and test logs equal to the recorded "
                f"ones row for row" + (f"; its final policy added as {policy}" if added else "")
            )
        else:
            self.log(f"{job.folder}: reproduced in {entry['wall_seconds']:.0f} s: differs at {found.line()}")
        self._regenerate()
        if self.commit:
            verdict = "equal" if found is None else "differs"
            self._commit_results(f"results/{self.study.key}: {job.folder} reproduced at {self.code} ({verdict})")
