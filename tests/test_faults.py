"""Disk faults injected for real: a full filesystem (a small tmpfs, filled up) and a read-only one (a read-only bind
mount). Where this process may not mount (not root), a full disk is a real file-size limit (RLIMIT_FSIZE: EFBIG)
and a read-only folder a real permission (mode 0555)."""

from __future__ import annotations

import contextlib
import errno
import os
import resource
import shutil
import signal
import subprocess
from pathlib import Path

import pytest

from pifuzz_rllib.cli import main
from pifuzz_rllib.core.config import load_config
from pifuzz_rllib.core.errors import WriteError
from pifuzz_rllib.core.fuzzer import fuzz
from pifuzz_rllib.distributed import session
from pifuzz_rllib.io.pool import read_pool, write_pool
from pifuzz_rllib.io.results import read_log
from pifuzz_rllib.io.runs import latest_checkpoint, partial_checkpoints
from pifuzz_rllib.training import GuidedTraining

CONFIG = "configs/dynamic-obstacles.yaml"
SMALL = {
    "train.iterations": 4,
    "train.test_frequency": 0.5,
    "train.checkpoint_every": 2,
    "train.envs_per_env_runner": 2,
    "train.hyperparameters.train_batch_size_per_learner": 256,
    "train.hyperparameters.minibatch_size": 64,
    "train.hyperparameters.num_epochs": 1,
    "oracle.runs": 2,
    "oracle.reset_episodes": 2,
    "oracle.workers": 1,
    "fuzz.pairs": 20,
}


def _mount(*args: str) -> bool:
    return subprocess.run(["mount", *args], capture_output=True).returncode == 0


def _umount(path: Path) -> None:
    subprocess.run(["umount", "-l", str(path)], capture_output=True, check=False)


def fill(folder: Path) -> Path:
    """Write a filler file into ``folder`` until its filesystem has no space left."""
    filler = folder / "filler"
    with open(filler, "wb", buffering=0) as f:
        try:
            while True:
                f.write(b"\0" * 4096)
        except OSError as e:
            assert e.errno == errno.ENOSPC, e
    return filler


@contextlib.contextmanager
def file_size_limit(limit: int):
    """Writes past ``limit`` bytes fail with EFBIG in this process (SIGXFSZ ignored), until the block ends."""
    old_limit, old_handler = resource.getrlimit(resource.RLIMIT_FSIZE), signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (limit, old_limit[1]))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, old_limit)
        signal.signal(signal.SIGXFSZ, old_handler)


class Disk:
    """A folder whose filesystem can be filled up: a tmpfs of ``size`` (or, without mount rights, a size limit)."""

    def __init__(self, folder: Path, size: str):
        self.folder = folder
        folder.mkdir()
        self.mounted = _mount("-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(folder))

    @contextlib.contextmanager
    def full(self):
        """The filesystem has no space left inside the block (the filler file is removed after it)."""
        if not self.mounted:
            with file_size_limit(1024):
                yield
            return
        filler = fill(self.folder)
        try:
            yield
        finally:
            filler.unlink()

    @property
    def message(self) -> str:
        return os.strerror(errno.ENOSPC if self.mounted else errno.EFBIG)

    def close(self) -> None:
        if self.mounted:
            _umount(self.folder)


@pytest.fixture
def disk(tmp_path):
    d = Disk(tmp_path / "disk", "64M")
    yield d
    d.close()


@pytest.fixture
def full_disk(tmp_path):
    d = Disk(tmp_path / "full", "2M")
    (d.folder / "kept.parquet").write_bytes(b"precious")  # written before the disk filled up
    yield d
    d.close()


@pytest.fixture
def read_only(tmp_path):
    """A folder holding ``kept.parquet`` that takes no writes: a read-only bind mount, else mode 0555."""
    src, folder = tmp_path / "src", tmp_path / "ro"
    src.mkdir()
    folder.mkdir()
    (src / "kept.parquet").write_bytes(b"precious")
    if _mount("--bind", "-o", "ro", str(src), str(folder)):
        yield folder, os.strerror(errno.EROFS)
        _umount(folder)
        return
    if os.geteuid() == 0:
        pytest.skip("cannot make a read-only folder: mounting is not permitted, and root ignores file modes")
    shutil.rmtree(folder)
    src.chmod(0o555)
    yield src, os.strerror(errno.EACCES)
    src.chmod(0o755)


@pytest.fixture(scope="module")
def goto_pool(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("pool") / "goto.parquet"
    config = load_config("goto-object")
    write_pool(path, fuzz(config.domain.build(), config.fuzz.model_copy(update={"pairs": 5}), seed=0))
    return path


def test_a_write_to_a_full_disk_is_one_line_and_keeps_the_old_file(full_disk, goto_pool):
    target, pool = full_disk.folder / "kept.parquet", read_pool(goto_pool)
    with full_disk.full(), pytest.raises(WriteError) as err:
        write_pool(target, pool)
    assert str(err.value) == f"{target}: cannot write: {full_disk.message}"
    assert isinstance(err.value.__cause__, OSError)
    assert target.read_bytes() == b"precious"
    assert [p.name for p in full_disk.folder.iterdir()] == ["kept.parquet"]  # no temp file left


def test_a_write_to_a_read_only_folder_names_the_real_error(read_only, goto_pool):
    folder, message = read_only
    with pytest.raises(WriteError) as err:  # the temp file's removal fails there too: it must not hide this
        write_pool(folder / "kept.parquet", read_pool(goto_pool))
    assert str(err.value) == f"{folder / 'kept.parquet'}: cannot write: {message}"
    assert (folder / "kept.parquet").read_bytes() == b"precious"


COMMANDS = {
    "fuzz": lambda out, pool: ["fuzz", "--config", "goto-object", "--pairs", "3", "--out", f"{out}/pool.parquet"],
    "test": lambda out, pool: [
        "test",
        "--pool",
        str(pool),
        "--policy",
        "pifuzz_rllib.examples.heuristics:lunar_lander",
        "--out",
        f"{out}/results.parquet",
    ],
    "train": lambda out, pool: ["train", "--config", "dynamic-obstacles", "--out", f"{out}/run"],
}


@pytest.mark.parametrize("command", sorted(COMMANDS))
@pytest.mark.parametrize("fault", ["full", "read-only"])
def test_commands_refuse_an_out_that_takes_no_writes_before_any_work(
    request, capsys, monkeypatch, goto_pool, command, fault
):
    if fault == "full":
        d = request.getfixturevalue("full_disk")
        folder, message, fault_on = d.folder, d.message, d.full()
    else:
        (folder, message), fault_on = request.getfixturevalue("read_only"), contextlib.nullcontext()

    def no_ray(*args, **kwargs):
        raise AssertionError("Ray was started before the output was checked")

    monkeypatch.setattr(session, "start_ray", no_ray)
    before = sorted(p.name for p in folder.iterdir())
    with fault_on:
        code = main(COMMANDS[command](folder, goto_pool))
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert err == f"pifuzz: error: {folder}: cannot write there: {message}"
    assert sorted(p.name for p in folder.iterdir()) == before


def test_a_checkpoint_that_fails_on_a_full_disk_leaves_nothing_partial_and_the_run_resumes(ray_session, disk):
    config = load_config(CONFIG, **{**SMALL, "train.iterations": 3})  # a test at 2, checkpoints at 2 and 3
    pool = disk.folder / "pool.parquet"
    write_pool(pool, fuzz(config.domain.build(), config.fuzz, seed=0))
    out = disk.folder / "run"
    run = GuidedTraining(config, "guided", out, pool)
    try:
        run.iterate()
        run.iterate()  # the checkpoint after iteration 2 is written
        written = sorted(p.relative_to(out) for p in (out / "checkpoints" / "iteration_000002").rglob("*"))
        with disk.full(), pytest.raises(WriteError) as err:
            run.checkpoint()  # it again, on a full disk: the complete one must survive the failed rewrite
        assert str(err.value).startswith(f"{out / 'checkpoints' / 'iteration_000002'}: checkpoint not written: ")
        assert "\n" not in str(err.value) and disk.message in str(err.value)
        assert partial_checkpoints(out) == [] and latest_checkpoint(out).name == "iteration_000002"
        assert sorted(p.relative_to(out) for p in (out / "checkpoints" / "iteration_000002").rglob("*")) == written
    finally:
        run.stop()
    # A run killed while writing a checkpoint leaves a partial one: it neither blocks a start nor is resumed from.
    (out / "checkpoints" / ".iteration_000003.tmp" / "algorithm").mkdir(parents=True)
    resumed = GuidedTraining(config, "guided", out, None, resume=True)
    try:
        assert resumed.iteration == 2 and partial_checkpoints(out) == []
        resumed.train()
    finally:
        resumed.stop()
    assert latest_checkpoint(out).name == "iteration_000003"
    assert [r.iteration for r in read_log(out / "test-log.parquet", config.domain.build())] == [2]
