"""Starting or joining Ray for a pifuzz command."""

from __future__ import annotations

import os

from pifuzz_rllib.errors import PifuzzError


def start_ray(address: str | None = None, num_cpus: int | None = None) -> None:
    """Join the cluster at ``address``, or start a local single-node Ray (all cores by default)."""
    import ray

    if ray.is_initialized():
        return
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    try:
        if address:
            ray.init(address=address, log_to_driver=True)
        else:
            ray.init(num_cpus=num_cpus, include_dashboard=False, log_to_driver=True)
    except (ConnectionError, ValueError, RuntimeError) as e:
        raise PifuzzError(f"cannot start or join Ray at {address or 'a local node'}: {e}") from None
