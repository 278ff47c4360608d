"""The shared bug multiset C of a training run, as a named Ray actor (see ``core.multiset``).

``GuidedTraining`` holds C itself and keeps a ``BugStore`` as a view of it for other readers, rebuilt from its
own C if the actor is lost."""

from __future__ import annotations

import os
from typing import Any

import pyarrow as pa
import ray

from pifuzz_rllib.core.domains.base import Domain, StateRecord
from pifuzz_rllib.core.errors import PifuzzError
from pifuzz_rllib.core.multiset import BugMultiset
from pifuzz_rllib.distributed.progress import on_driver_node
from pifuzz_rllib.io.bugs import bugs_from_table, bugs_table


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

    def pid(self) -> int:
        return os.getpid()

    def domain_key(self) -> tuple[str, dict[str, Any]]:
        return self._c.domain.name, self._c.domain.options()

    def table(self) -> pa.Table:
        """C as an Arrow table (``io.bugs.bugs_table``), for a caller on another node to save."""
        return bugs_table(self._c)

    def replace(self, table: pa.Table) -> tuple[int, int]:
        """Replace C by the contents of ``table`` (``io.bugs.bugs_from_table``); returns the new ``counts()``."""
        self._c = bugs_from_table(self._c.domain, table)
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
    opts: dict[str, Any] = {"name": name, "get_if_exists": True, "lifetime": lifetime, **on_driver_node()}
    if namespace is not None:
        opts["namespace"] = namespace
    store = BugStore.options(**opts).remote(domain)
    try:
        have = ray.get(store.domain_key.remote(), timeout=timeout)
    except ray.exceptions.GetTimeoutError:
        raise PifuzzError(f"bug store {name!r} did not start within {timeout:g} s") from None
    if have != (domain.name, domain.options()):
        raise PifuzzError(
            f"bug store {name!r} holds domain {have[0]!r} with options {have[1]}, "
            f"not {domain.name!r} with options {domain.options()}"
        )
    return store
