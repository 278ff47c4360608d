"""The bug multiset C of testing-guided training (in memory; ``io.bugs`` keeps it on disk, and
``distributed.bug_store`` shares it as a Ray actor).

Every few training iterations the oracle tests the policy on the pair pool D;
each bug state s' it finds is added to C. A state found again gains weight:
its *multiplicity* grows by 1. At an episode start, training begins with
probability p* from a state drawn from C with probability multiplicity / total
(``BugMultiset.sample``); choosing between C and the env's own reset (the p*
coin) is the trainer's business, not this module's.
"""

from __future__ import annotations

import hashlib
import json

import numpy as np
import pyarrow as pa

from pifuzz_rllib.core.domains.base import Domain, StateRecord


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
            self.add_entry(rec, 1, int(pid), int(test))

    def add_entry(self, rec: StateRecord, mult: int, pair_id: int, first_test: int) -> None:
        """Add the canonical record ``rec`` with multiplicity ``mult`` (to its entry, if it has one)."""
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

    def entries(self) -> tuple[pa.Array, list[int], list[int], list[int]]:
        """The distinct states (as Arrow, of the domain's state type), their multiplicities, first pair
        ids and first tests, in insertion order."""
        return self._state_array(), list(self._mult), list(self._pair), list(self._first)
