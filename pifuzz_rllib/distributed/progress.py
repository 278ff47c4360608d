"""Progress of Ray work: tasks count what they finish on a tiny actor; the driver polls it."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import ray
from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

from pifuzz_rllib.core.errors import PifuzzError


def on_driver_node() -> dict[str, Any]:
    """Actor options that keep a small helper actor of the driver (a counter, C) on the driver's node.

    An actor of ``num_cpus=0`` may otherwise land on any node, e.g. an oracle node that offers no CPU, and
    die when that node is lost.
    """
    return {"scheduling_strategy": NodeAffinitySchedulingStrategy(ray.get_runtime_context().get_node_id(), soft=False)}


@ray.remote(num_cpus=0)
class Counter:
    """A shared count (pairs found, pairs tested) for a driver's progress bar."""

    def __init__(self) -> None:
        self.n = 0

    def add(self, k: int = 1) -> None:
        self.n += k

    def get(self) -> int:
        return self.n


def gather(refs: list, counter=None, progress: Callable[[int], Any] | None = None, timeout: float | None = None):
    """``ray.get(refs)``, telling ``progress`` the counter's value meanwhile.

    A ``PifuzzError`` raised in a task reaches the caller as a plain one-line ``PifuzzError``.
    """
    pending = list(refs)
    while pending and progress is not None and counter is not None:
        _, pending = ray.wait(pending, num_returns=len(pending), timeout=0.5)
        progress(ray.get(counter.get.remote()))
    try:
        return ray.get(refs, timeout=timeout)
    except ray.exceptions.RayTaskError as e:
        if isinstance(e.cause, PifuzzError):
            raise PifuzzError(str(e.cause)) from None
        raise
