"""A training run's folder on disk: its logs, its checkpoints' own files, and policies as typed rows.

A run folder (``pifuzz train --out``) holds ``config.yaml`` (the resolved run config),
``train-log.parquet``, ``test-log.parquet`` (``io.results``), ``bugs.parquet`` (C, ``io.bugs``),
``tb/`` (TensorBoard events) and ``checkpoints/iteration_NNNNNN/``. A checkpoint holds RLlib's
``algorithm/`` (``Algorithm.save_to_path``), DQN's ``replay/`` (``rllib.replay``), the same three
Parquet files and ``config.yaml`` as of that iteration, ``state.parquet`` (mode, seed, the pool's
path and SHA-256), ``policy.parquet`` (the current policy's weights and observation-filter stats)
and ``in-flight/test_NNNNNN.parquet`` (the policy of each test still in flight).

``train-log`` (schema v3; v2 is read), one row per iteration: see ``TRAIN_SCHEMA``; the header also names the
run's ``mode`` and ``seed``. ``run-state`` (v1): one row of ``STATE_SCHEMA``. ``policy`` and
``in-flight-test`` (v1): ``TENSOR_SCHEMA`` rows, one per array (name, numeric dtype, shape, bytes);
an in-flight test's header also holds its ``test``, ``iteration`` and ``env_steps``. Nothing in these
files is executed when read; dtypes other than numeric ones are refused.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from pifuzz_rllib.core.domains.base import Domain
from pifuzz_rllib.core.errors import PifuzzError
from pifuzz_rllib.io.files import check_domain, header, read_header, read_parquet, write_parquet

MODES = ("guided", "standard", "control")  # control: p* as guided, starts drawn from D, not C
TRAIN_KIND, STATE_KIND, IN_FLIGHT_KIND, POLICY_KIND, SCHEMA_VERSION = (
    "train-log",
    "run-state",
    "in-flight-test",
    "policy",
    1,
)
TRAIN_LOG_VERSION = 3  # (version 1 lacked bug_start_steps, version 2 empty_iterations)
TRAIN_LOG, TEST_LOG, BUGS = "train-log.parquet", "test-log.parquet", "bugs.parquet"  # run folder and checkpoints
IN_FLIGHT, CONFIG = "in-flight", "config.yaml"  # checkpoints only; the run's resolved config (also in the run folder)
ALGORITHM_IN_CHECKPOINT, POLICY_IN_CHECKPOINT, STATE_IN_CHECKPOINT = "algorithm", "policy.parquet", "state.parquet"

TRAIN_SCHEMA = pa.schema(
    [
        ("iteration", pa.int64()),
        ("env_steps", pa.int64()),  # training env steps so far
        ("episode_return_mean", pa.float64()),  # RLlib's smoothed mean over all starts (NaN before the first episode)
        ("ordinary_return_mean", pa.float64()),  # mean of the window: ordinary starts only (NaN if none yet)
        ("returns", pa.list_(pa.float64())),  # ordinary-start returns finished in this iteration
        ("window", pa.list_(pa.float64())),  # the last k ordinary returns: p* is computed from these
        ("p_star", pa.float64()),  # broadcast after this iteration (0 in standard mode)
        ("bug_starts", pa.int64()),  # episodes of this iteration started away from a reset (C; control: D)
        ("bug_start_steps", pa.int64()),  # env steps of this iteration sampled in those episodes
        ("c_unique", pa.int64()),
        ("c_total", pa.int64()),
        ("test_submitted", pa.int64()),  # the test started after this iteration, or -1
        ("tests_collected", pa.list_(pa.int64())),  # tests whose result came back after this iteration
        ("tests_in_flight", pa.int64()),
        ("seconds", pa.float64()),  # wall time of the iteration, testing bookkeeping included
        ("test_wait_seconds", pa.float64()),  # of which collecting tests (waiting for the oracle, if it is behind)
        ("empty_iterations", pa.int64()),  # RLlib iterations before this one that sampled nothing (not counted)
    ]
)
TRAIN_TIMING = frozenset({"seconds", "test_wait_seconds"})  # wall times: two runs of one command differ only here
TRAIN_SCHEMA_V2 = pa.schema([f for f in TRAIN_SCHEMA if f.name != "empty_iterations"])

STATE_SCHEMA = pa.schema(  # the iteration, the p* window and the test count are the logs' last rows
    [
        ("mode", pa.string()),
        ("seed", pa.int64()),
        ("pool", pa.string()),
        ("pool_sha256", pa.string()),
    ]
)

TENSOR_SCHEMA = pa.schema(
    [
        ("name", pa.string()),  # e.g. module/<parameter>, or filter/<i>/<RunningStat field>
        ("dtype", pa.string()),  # a numeric numpy dtype
        ("shape", pa.list_(pa.int64())),
        ("data", pa.binary()),  # the array's bytes, C order
    ]
)


def file_digest(path: Path) -> str:
    """SHA-256 of the file at ``path``."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def write_table(
    path: Path,
    rows: list[dict],
    schema: pa.Schema,
    kind: str,
    domain: Domain,
    version: int = SCHEMA_VERSION,
    **extra: str,
) -> None:
    meta = header(kind, version, domain, **extra)
    write_parquet(path, pa.Table.from_pylist(rows, schema=schema.with_metadata(meta)))


def write_train_log(path: Path, rows: list[dict], domain: Domain, **extra: str) -> None:
    write_table(path, rows, TRAIN_SCHEMA, TRAIN_KIND, domain, version=TRAIN_LOG_VERSION, **extra)


def read_train_log(path: str | Path, domain: Domain) -> list[dict]:
    """The rows of a run's ``train-log.parquet`` (a version 2 log reads with ``empty_iterations`` 0)."""
    path = Path(path)
    meta = read_header(path, TRAIN_KIND, (2, TRAIN_LOG_VERSION))
    check_domain(path, meta, domain)
    if meta["schema_version"] == "2":
        return [{**row, "empty_iterations": 0} for row in read_parquet(path, TRAIN_SCHEMA_V2).to_pylist()]
    return read_parquet(path, TRAIN_SCHEMA).to_pylist()


def train_log_run(path: str | Path) -> tuple[str, int]:
    """(mode, seed) from a train log's header."""
    path = Path(path)
    meta = read_header(path, TRAIN_KIND, (2, TRAIN_LOG_VERSION))
    try:
        return meta["mode"], int(meta["seed"])
    except (KeyError, ValueError):
        raise PifuzzError(f"{path}: the train log's header lacks the run's mode or seed") from None


# -- arrays as typed rows ---------------------------------------------------------


def arrays_digest(arrays: dict[str, Any]) -> str:
    """SHA-256 of named arrays (names, dtypes, shapes and bytes, in name order): equal iff the arrays are."""
    h = hashlib.sha256()
    for name in sorted(arrays):
        a = np.asarray(arrays[name], order="C")
        h.update(f"{name}\0{a.dtype.str}\0{a.shape}\0".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def tensor_table(arrays: dict[str, Any]) -> pa.Table:
    """Named numeric arrays (or scalars) as ``TENSOR_SCHEMA`` rows."""
    rows = []
    for name, array in arrays.items():
        a = np.asarray(array, order="C")  # (ascontiguousarray would make a scalar 1-D)
        rows.append({"name": name, "dtype": a.dtype.str, "shape": list(a.shape), "data": a.tobytes()})
    return pa.Table.from_pylist(rows, schema=TENSOR_SCHEMA)


def _tensor(row: dict, where: str) -> np.ndarray:
    try:
        dtype = np.dtype(row["dtype"])
    except TypeError:
        dtype = np.dtype(object)  # refused below
    if dtype.kind not in "biuf":
        raise PifuzzError(f"{where}: {row['name']} has dtype {row['dtype']}; only numeric arrays are read")
    try:
        return np.frombuffer(row["data"], dtype=dtype).reshape(row["shape"]).copy()
    except ValueError:
        raise PifuzzError(f"{where}: {row['name']} does not hold {row['shape']} values of {row['dtype']}") from None


def tensors(table: pa.Table, where: str) -> dict[str, np.ndarray]:
    """The named arrays of ``TENSOR_SCHEMA`` rows (numeric dtypes only)."""
    return {row["name"]: _tensor(row, where) for row in table.to_pylist()}


def write_tensors(path: Path, arrays: dict[str, Any], kind: str, domain: Domain, **extra: str) -> None:
    write_parquet(path, tensor_table(arrays).replace_schema_metadata(header(kind, SCHEMA_VERSION, domain, **extra)))


def read_tensors(path: Path, kind: str, domain: Domain) -> tuple[dict[str, str], dict[str, np.ndarray]]:
    """The header and the named arrays of a ``policy`` or ``in-flight-test`` file of ``domain``."""
    meta = read_header(path, kind, SCHEMA_VERSION)
    check_domain(path, meta, domain)
    return meta, tensors(read_parquet(path, TENSOR_SCHEMA), str(path))


def in_flight_path(ckpt: Path, test: int) -> Path:
    return ckpt / IN_FLIGHT / f"test_{test:06d}.parquet"


def in_flight_tests(ckpt: Path, domain: Domain) -> list[tuple[int, int, int, dict[str, np.ndarray], Path]]:
    """(test, iteration, env steps, arrays, path) of each test a checkpoint had in flight, in test order."""
    found = []
    for path in sorted((ckpt / IN_FLIGHT).glob("test_*.parquet")):
        meta, arrays = read_tensors(path, IN_FLIGHT_KIND, domain)
        try:
            numbers = [int(meta[k]) for k in ("test", "iteration", "env_steps")]
        except (KeyError, ValueError):
            raise PifuzzError(f"{path}: the header lacks the test's number, iteration or env steps") from None
        found.append((*numbers, arrays, path))
    return found


# -- checkpoints ------------------------------------------------------------------------


CHECKPOINTS = "checkpoints"
# What a run folder holds (``pifuzz train --out``): a folder holding anything else is not a run.
RUN_ENTRIES = frozenset({CONFIG, "pool.parquet", TRAIN_LOG, TEST_LOG, BUGS, "tb", CHECKPOINTS})


def latest_checkpoint(out: Path) -> Path | None:
    """The newest complete checkpoint of the run folder ``out`` (partial ones are dot-named, and ignored)."""
    found = sorted(p for p in (Path(out) / CHECKPOINTS).glob("iteration_*") if p.is_dir())
    return found[-1] if found else None


def policy_path(spec: str | Path) -> Path:
    """What a policy argument names on disk: a run folder's newest checkpoint, else the path as given."""
    path = Path(spec)
    if (path / CHECKPOINTS).is_dir():
        return latest_checkpoint(path) or path
    return path


def partial_checkpoints(out: Path) -> list[Path]:
    """The dot-named folders of checkpoints whose writing did not finish (a full disk, a killed run)."""
    return sorted((Path(out) / CHECKPOINTS).glob(".iteration_*.tmp"))


def foreign_entries(out: Path) -> list[str]:
    """The entries of the folder ``out`` that no run writes (dot-named temp files aside): if there are any, ``out``
    is not a run folder."""
    return sorted(p.name for p in Path(out).iterdir() if p.name not in RUN_ENTRIES and not p.name.startswith("."))


def write_state(ckpt: Path, state: dict[str, Any], domain: Domain) -> None:
    write_table(ckpt / STATE_IN_CHECKPOINT, [state], STATE_SCHEMA, STATE_KIND, domain)


def read_state(ckpt: Path) -> dict[str, Any]:
    path = ckpt / STATE_IN_CHECKPOINT
    read_header(path, STATE_KIND, SCHEMA_VERSION)
    rows = read_parquet(path, STATE_SCHEMA).to_pylist()
    if len(rows) != 1:
        raise PifuzzError(f"{path}: a run state holds one row, found {len(rows)}")
    return rows[0]
