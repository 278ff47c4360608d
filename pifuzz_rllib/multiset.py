"""The bug multiset C of testing-guided training, in memory, on disk and as a Ray actor.

Every few training iterations the oracle tests the policy on the pair pool D;
each bug state s' it finds is added to C. A state found again gains weight:
its *multiplicity* grows by 1. At an episode start, training begins with
probability p* from a state drawn from C with probability multiplicity / total
(``BugMultiset.sample``); choosing between C and the env's own reset (the p*
coin) is the trainer's business, not this module's.

File schema version 1 (one row per distinct state, in insertion order):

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

import hashlib
import json
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import ray

from pifuzz_rllib.domains.base import Domain, StateRecord
from pifuzz_rllib.errors import PifuzzError
from pifuzz_rllib.files import check_domain, header, read_header, read_parquet, write_parquet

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


def canonical(domain: Domain, states: list[StateRecord]) -> list[StateRecord]:
    """``states`` as read back from Arrow: numpy arrays become lists of the typed values."""
    return pa.array(states, type=domain.state_type).to_pylist()


def state_key(record: StateRecord) -> str:
    """The identity of a canonical record: sha256 of its sorted-key JSON."""
    text = json.dumps(record, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


class BugMultiset:
    """The paper's bug multiset C: distinct bug states s' with their multiplicities.

    Entries keep insertion order, so the same contents and seed always give
    the same draw. Each entry remembers the pair id of D and the test index
    where its state was first found.
    """

    def __init__(self, domain: Domain) -> None:
        self.domain = domain
        self._index: dict[str, int] = {}  # state key -> entry position
        self._states: list[StateRecord] = []  # canonical records
        self._mult: list[int] = []
        self._pair: list[int] = []
        self._first: list[int] = []
        self._arrow: pa.Array | None = None  # self._states as Arrow, rebuilt after a new entry

    @property
    def unique(self) -> int:
        """The number of distinct states in C."""
        return len(self._states)

    @property
    def total(self) -> int:
        """|C| counted with multiplicity."""
        return sum(self._mult)

    def multiplicities(self) -> list[tuple[int, int]]:
        """(first pair id, multiplicity) of each entry, in insertion order."""
        return list(zip(self._pair, self._mult))

    def add(self, states: list[StateRecord], pair_ids: list[int], test: int) -> None:
        """Add the bug states s' found by test ``test``, each on the pair ``pair_ids[i]``.

        A state already in C gains multiplicity 1 (also when it occurs twice
        in ``states``); a new one enters with multiplicity 1.
        """
        if len(states) != len(pair_ids):
            raise ValueError(f"{len(states)} states but {len(pair_ids)} pair ids")
        if not states:
            return
        for rec, pid in zip(canonical(self.domain, states), pair_ids):
            self._add_one(rec, 1, int(pid), int(test))

    def _add_one(self, rec: StateRecord, mult: int, pair_id: int, first_test: int) -> None:
        key = state_key(rec)
        i = self._index.get(key)
        if i is not None:
            self._mult[i] += mult
            return
        self._index[key] = len(self._states)
        self._states.append(rec)
        self._mult.append(mult)
        self._pair.append(pair_id)
        self._first.append(first_test)
        self._arrow = None

    def _state_array(self) -> pa.Array:
        if self._arrow is None:
            self._arrow = pa.array(self._states, type=self.domain.state_type)
        return self._arrow

    def sample(self, k: int, seed: int) -> list[StateRecord]:
        """``k`` states of C drawn i.i.d. with replacement, each with probability multiplicity / total.

        Uses ``numpy.random.default_rng(seed)``. The records returned are
        fresh copies (Python lists, not numpy arrays); ``Domain.restore``
        accepts them.
        """
        if not self._states:
            raise ValueError("cannot sample from an empty bug multiset C (no bug state has been added)")
        if k < 0:
            raise ValueError(f"cannot draw {k} states")
        p = np.asarray(self._mult, dtype=np.float64)
        idx = np.random.default_rng(seed).choice(len(p), size=k, replace=True, p=p / p.sum())
        return self._state_array().take(pa.array(idx, type=pa.int64())).to_pylist()

    # -- Arrow and Parquet ---------------------------------------------------

    def to_table(self) -> pa.Table:
        """C as a table of schema version 1, with its metadata."""
        schema = multiset_schema(self.domain).with_metadata(header(KIND, SCHEMA_VERSION, self.domain))
        ints = [pa.array(c, type=pa.int64()) for c in (self._mult, self._pair, self._first)]
        return pa.table([self._state_array(), *ints], schema=schema)

    @classmethod
    def from_table(cls, domain: Domain, table: pa.Table, source: str = "table") -> BugMultiset:
        """C from the columns of ``table`` (its metadata is not checked; ``load`` does that)."""
        if not table.schema.remove_metadata().equals(multiset_schema(domain)):
            raise PifuzzError(
                f"{source}: columns do not match the {domain.name!r} bug-multiset schema v{SCHEMA_VERSION}"
            )
        c = cls(domain)
        mult = table.column("multiplicity").to_pylist()
        if any(m < 1 for m in mult):
            raise PifuzzError(f"{source}: a multiplicity is below 1")
        rows = zip(table.column("state").to_pylist(), mult, table.column("pair_id").to_pylist(),
                   table.column("first_test").to_pylist())
        for rec, m, pid, first in rows:
            c._add_one(rec, m, pid, first)
        if c.unique != table.num_rows:
            raise PifuzzError(f"{source}: the same state occurs in more than one row")
        return c

    def save(self, path: str | Path) -> None:
        """Write C to ``path`` atomically (Parquet, schema version 1)."""
        write_parquet(path, self.to_table())

    @classmethod
    def load(cls, path: str | Path, domain: Domain) -> BugMultiset:
        """C from a file written by ``save``; it must belong to ``domain`` with the same options."""
        path = Path(path)
        check_domain(path, read_header(path, KIND, SCHEMA_VERSION), domain)
        return cls.from_table(domain, read_parquet(path, multiset_schema(domain)), source=str(path))


# -- the shared C of a training run, as a Ray actor ---------------------------


@ray.remote(num_cpus=0)  # outside the trial's placement group: it must not hold a CPU
class BugStore:
    """C as a named Ray actor shared by the tester and the env runners (see ``BugMultiset``)."""

    def __init__(self, domain: Domain) -> None:
        self._c = BugMultiset(domain)

    def add(self, states: list[StateRecord], pair_ids: list[int], test: int) -> tuple[int, int]:
        """``BugMultiset.add``; returns the new ``counts()``."""
        self._c.add(states, pair_ids, test)
        return self.counts()

    def sample(self, k: int, seed: int) -> list[StateRecord]:
        return self._c.sample(k, seed)

    def counts(self) -> tuple[int, int]:
        """(unique, total) of C."""
        return self._c.unique, self._c.total

    def multiplicities(self) -> list[tuple[int, int]]:
        return self._c.multiplicities()

    def domain_key(self) -> tuple[str, dict[str, Any]]:
        return self._c.domain.name, self._c.domain.options()

    def save(self, path: str) -> None:
        """Write C to ``path`` (a path on the actor's node)."""
        self._c.save(path)

    def load(self, path: str) -> tuple[int, int]:
        """Replace C by the file at ``path`` (on the actor's node); returns the new ``counts()``."""
        self._c = BugMultiset.load(path, self._c.domain)
        return self.counts()

    def table(self) -> pa.Table:
        """C as an Arrow table (``BugMultiset.to_table``), for a caller on another node to save."""
        return self._c.to_table()

    def replace(self, table: pa.Table) -> tuple[int, int]:
        """Replace C by the contents of ``table`` (``BugMultiset.from_table``); returns the new ``counts()``."""
        self._c = BugMultiset.from_table(self._c.domain, table)
        return self.counts()


def get_or_create_bug_store(
    name: str,
    domain: Domain,
    namespace: str | None = None,
    lifetime: str | None = "detached",
    timeout: float = 120.0,
) -> ray.actor.ActorHandle:
    """The ``BugStore`` actor called ``name``, created (empty, for ``domain``) if there is none yet.

    Detached by default, so C outlives the process that happened to create it;
    an existing store of another domain or options raises ``PifuzzError``, and
    so does a store that does not answer within ``timeout`` seconds.
    """
    opts: dict[str, Any] = {"name": name, "get_if_exists": True, "lifetime": lifetime}
    if namespace is not None:
        opts["namespace"] = namespace
    store = BugStore.options(**opts).remote(domain)
    try:
        have = ray.get(store.domain_key.remote(), timeout=timeout)
    except ray.exceptions.GetTimeoutError:
        raise PifuzzError(f"bug store {name!r} did not start within {timeout:g} s") from None
    if have != (domain.name, domain.options()):
        raise PifuzzError(f"bug store {name!r} holds domain {have[0]!r} with options {have[1]}, "
                          f"not {domain.name!r} with options {domain.options()}")
    return store
