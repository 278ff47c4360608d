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

File metadata (UTF-8): ``pifuzz.kind`` ("pair-pool"),
``pifuzz.schema_version`` ("1"), ``pifuzz.domain`` (name),
``pifuzz.domain_options`` (JSON), ``pifuzz.fuzz`` (JSON: settings, seed and
the fuzzer's counters). Loading a pool reads typed columns only;
nothing in the file is executed.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from pifuzz_rllib.core.domains.base import Domain
from pifuzz_rllib.core.fuzzer import Pool
from pifuzz_rllib.io.files import (
    check_domain,
    file_domain,
    header,
    header_options,
    read_header,
    read_parquet,
    write_parquet,
)

SCHEMA_VERSION = 1
KIND = "pair-pool"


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
    schema = pool_schema(pool.domain).with_metadata(
        header(KIND, SCHEMA_VERSION, pool.domain, fuzz=json.dumps(pool.fuzz, sort_keys=True))
    )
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
    write_parquet(path, to_table(pool))


def pool_info(path: str | Path) -> dict[str, Any]:
    """Domain, pair count and schema version of a pool file, from its footer only."""
    path = Path(path)
    meta = read_header(path, KIND, SCHEMA_VERSION)
    return {
        "domain": meta.get("domain"),
        "pairs": pq.ParquetFile(path).metadata.num_rows,
        "schema_version": int(meta["schema_version"]),
        "domain_options": header_options(path, meta),
        "fuzz": json.loads(meta.get("fuzz", "{}")),
    }


def read_pool(path: str | Path, expect: Domain | None = None) -> Pool:
    """Load a pool; with ``expect``, it must belong to that domain with the same options (and then ``expect`` is
    its domain: a plugin the caller already holds need not be found from the header)."""
    path = Path(path)
    meta = read_header(path, KIND, SCHEMA_VERSION)
    if expect is not None:
        check_domain(path, meta, expect)
    domain = file_domain(path, meta) if expect is None else expect
    table = read_parquet(path, pool_schema(domain))
    return Pool(
        domain=domain,
        s_relaxed=table.column("s_relaxed").to_pylist(),
        s=table.column("s").to_pylist(),
        obs=np.array(table.column("obs").to_pylist(), dtype=np.float32),
        fuzz=json.loads(meta.get("fuzz", "{}")),
    )
