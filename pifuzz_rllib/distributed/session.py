"""Starting or joining Ray for a pifuzz command."""

from __future__ import annotations

import os

import ray

from pifuzz_rllib.core.errors import PifuzzError


def cluster_address(address: str | None = None) -> str | None:
    """The cluster to join: ``address``, else ``RAY_ADDRESS`` (set inside a Ray job); None means a new local Ray."""
    return address or os.environ.get("RAY_ADDRESS")


def start_ray(address: str | None = None, num_cpus: int | None = None) -> None:
    """Join the cluster at ``address`` (or at ``RAY_ADDRESS``, as inside a Ray job), or start a new
    local single-node Ray (all cores by default), never an unrelated Ray that happens to run here."""
    if ray.is_initialized():
        return
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    address = cluster_address(address)
    try:
        if address:
            ray.init(address=address, log_to_driver=True)
        else:  # "local": without it ray.init() joins any Ray it finds running on this machine
            ray.init(address="local", num_cpus=num_cpus, include_dashboard=False, log_to_driver=True)
    except (ConnectionError, ValueError, RuntimeError) as e:
        raise PifuzzError(f"cannot start or join Ray at {address or 'a local node'}: {e}") from None
