"""The bug multiset C on disk (Parquet) and as an Arrow table.

Schema version 1 (one row per distinct state, in insertion order):

================  ==========================  ==========================================
column            type                        meaning
================  ==========================  ==========================================
``state``         struct (domain state type)  s', the bug state
``multiplicity``  int64                       how often s' was found (>= 1)
``pair_id``       int64                       the pair of D where s' was first found
``first_test``    int64                       the test index where s' was first found
================  ==========================  ==========================================

File metadata (UTF-8): ``pifuzz.schema_version`` ("1"), ``pifuzz.kind``
("bug-multiset"), ``pifuzz.domain`` (name), ``pifuzz.domain_options`` (JSON).
Loading reads typed columns only; nothing in the file is executed.
"""

from __future__ import annotations

from pathlib import Path

import pyarrow as pa

from pifuzz_rllib.core.domains.base import Domain
from pifuzz_rllib.core.errors import PifuzzError
from pifuzz_rllib.core.multiset import BugMultiset
from pifuzz_rllib.io.files import check_domain, header, read_header, read_parquet, write_parquet

SCHEMA_VERSION = 1
KIND = "bug-multiset"


def multiset_schema(domain: Domain) -> pa.Schema:
    """The Arrow schema of ``domain``'s bug-multiset files (without metadata)."""
    return pa.schema(
        [
            pa.field("state", domain.state_type, nullable=False),
            pa.field("multiplicity", pa.int64(), nullable=False),
            pa.field("pair_id", pa.int64(), nullable=False),
            pa.field("first_test", pa.int64(), nullable=False),
        ]
    )


def bugs_table(c: BugMultiset) -> pa.Table:
    """C as a table of schema version 1, with its metadata."""
    schema = multiset_schema(c.domain).with_metadata(header(KIND, SCHEMA_VERSION, c.domain))
    states, *ints = c.entries()
    return pa.table([states, *(pa.array(v, type=pa.int64()) for v in ints)], schema=schema)


def bugs_from_table(domain: Domain, table: pa.Table, source: str = "table") -> BugMultiset:
    """C from the columns of ``table`` (its metadata is not checked; ``read_bugs`` does that)."""
    if not table.schema.remove_metadata().equals(multiset_schema(domain)):
        raise PifuzzError(f"{source}: columns do not match the {domain.name!r} bug-multiset schema v{SCHEMA_VERSION}")
    c = BugMultiset(domain)
    mult = table.column("multiplicity").to_pylist()
    if any(m < 1 for m in mult):
        raise PifuzzError(f"{source}: a multiplicity is below 1")
    rows = zip(
        table.column("state").to_pylist(),
        mult,
        table.column("pair_id").to_pylist(),
        table.column("first_test").to_pylist(),
    )
    for rec, m, pid, first in rows:
        c.add_entry(rec, m, pid, first)
    if c.unique != table.num_rows:
        raise PifuzzError(f"{source}: the same state occurs in more than one row")
    return c


def write_bugs(path: str | Path, c: BugMultiset) -> None:
    """Write C to ``path`` atomically (Parquet, schema version 1)."""
    write_parquet(path, bugs_table(c))


def read_bugs(path: str | Path, domain: Domain) -> BugMultiset:
    """C from a file written by ``write_bugs``; it must belong to ``domain`` with the same options."""
    path = Path(path)
    check_domain(path, read_header(path, KIND, SCHEMA_VERSION), domain)
    return bugs_from_table(domain, read_parquet(path, multiset_schema(domain)), source=str(path))
