"""The pair pool D on disk: one Parquet file, one row per pair (s', s).

Schema version 1 (see README, "Pool files"):

==============  ==========================  ===========================================
column          type                        meaning
==============  ==========================  ===========================================
``pair_id``     int64                       0..|D|-1, stable id of the pair
``s_relaxed``   struct (domain state type)  s', the relaxed state
``s``           struct (domain state type)  s, the state the fuzzer found
``obs``         list<float32>               the policy's observation at s
==============  ==========================  ===========================================

File metadata (UTF-8): ``pifuzz.schema_version`` ("1"), ``pifuzz.domain``
(name), ``pifuzz.domain_options`` (JSON), ``pifuzz.fuzz`` (JSON: settings,
seed and the fuzzer's counters). Loading a pool reads typed columns only;
nothing in the file is executed.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from pifuzz_rllib import domains
from pifuzz_rllib.atomic import atomic_path
from pifuzz_rllib.domains.base import Domain, StateRecord
from pifuzz_rllib.errors import PifuzzError

SCHEMA_VERSION = 1
_META = "pifuzz."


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


def pool_schema(domain: Domain) -> pa.Schema:
    """The Arrow schema of ``domain``'s pool files (without metadata)."""
    return pa.schema(
        [
            pa.field("pair_id", pa.int64(), nullable=False),
            pa.field("s_relaxed", domain.state_type, nullable=False),
            pa.field("s", domain.state_type, nullable=False),
            pa.field("obs", pa.list_(pa.float32()), nullable=False),
        ]
    )


def to_table(pool: Pool) -> pa.Table:
    meta = {
        "schema_version": str(SCHEMA_VERSION),
        "domain": pool.domain.name,
        "domain_options": json.dumps(pool.domain.options(), sort_keys=True),
        "fuzz": json.dumps(pool.fuzz, sort_keys=True),
    }
    schema = pool_schema(pool.domain).with_metadata({_META + k: v for k, v in meta.items()})
    t = pool.domain.state_type
    return pa.table(
        [
            pa.array(np.arange(len(pool), dtype=np.int64)),
            pa.array(pool.s_relaxed, type=t),
            pa.array(pool.s, type=t),
            pa.array(list(np.asarray(pool.obs, dtype=np.float32)), type=pa.list_(pa.float32())),
        ],
        schema=schema,
    )


def write_pool(path: str | Path, pool: Pool) -> None:
    """Write ``pool`` to ``path`` atomically (a reader never sees half a file)."""
    with atomic_path(path) as tmp:
        pq.write_table(to_table(pool), tmp)


def _metadata(path: Path) -> dict[str, str]:
    try:
        schema = pq.read_schema(path)
    except FileNotFoundError:
        raise PifuzzError(f"{path}: pool file not found") from None
    except (pa.ArrowInvalid, OSError) as e:
        raise PifuzzError(f"{path}: not a readable Parquet file (truncated or corrupt?): {e}") from None
    raw = schema.metadata or {}
    meta = {k.decode()[len(_META):]: v.decode() for k, v in raw.items() if k.startswith(_META.encode())}
    if "schema_version" not in meta:
        raise PifuzzError(f"{path}: not a pifuzz pool (no pifuzz.schema_version in its metadata)")
    if meta["schema_version"] != str(SCHEMA_VERSION):
        raise PifuzzError(
            f"{path}: pool schema version {meta['schema_version']}; this pifuzz reads version {SCHEMA_VERSION}"
        )
    return meta


def pool_info(path: str | Path) -> dict[str, Any]:
    """Domain, pair count and schema version of a pool file, from its footer only."""
    path = Path(path)
    meta = _metadata(path)
    return {
        "domain": meta["domain"],
        "pairs": pq.ParquetFile(path).metadata.num_rows,
        "schema_version": int(meta["schema_version"]),
        "domain_options": json.loads(meta["domain_options"]),
        "fuzz": json.loads(meta.get("fuzz", "{}")),
    }


def read_pool(path: str | Path, expect: Domain | None = None) -> Pool:
    """Load a pool; with ``expect``, it must belong to that domain with the same options."""
    path = Path(path)
    meta = _metadata(path)
    if meta["domain"] not in domains.names():
        raise PifuzzError(f"{path}: pool of unknown domain {meta['domain']!r}")
    domain = domains.get(meta["domain"], **json.loads(meta["domain_options"]))
    if expect is not None and (expect.name, expect.options()) != (domain.name, domain.options()):
        raise PifuzzError(
            f"{path}: pool belongs to domain {domain.name!r} with options {domain.options()}, "
            f"not {expect.name!r} with options {expect.options()}"
        )
    try:
        table = pq.read_table(path)
    except (pa.ArrowInvalid, OSError) as e:
        raise PifuzzError(f"{path}: not a readable Parquet file (truncated or corrupt?): {e}") from None
    want = pool_schema(domain)
    if not table.schema.remove_metadata().equals(want):
        raise PifuzzError(f"{path}: columns do not match the {domain.name!r} pool schema v{SCHEMA_VERSION}")
    return Pool(
        domain=domain,
        s_relaxed=table.column("s_relaxed").to_pylist(),
        s=table.column("s").to_pylist(),
        obs=np.array(table.column("obs").to_pylist(), dtype=np.float32),
        fuzz=json.loads(meta.get("fuzz", "{}")),
    )
