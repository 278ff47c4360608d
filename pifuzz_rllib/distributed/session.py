"""Starting or joining Ray for a pifuzz command.

A local Ray that pifuzz starts listens on every interface (Ray binds its GCS, raylet, worker and driver ports
to ``*``; ``_node_ip_address`` does not change that), so it is protected by Ray's token authentication
instead: ``RAY_AUTH_MODE=token`` with a fresh random token for this Ray alone, in ``RAY_AUTH_TOKEN``. Ray's
own processes inherit it; a client without it (another user, another host, or a process of this user that
reads ``~/.ray/auth_token``) is refused. Nothing is written to ``~/.ray``. Joining a cluster (``--address``,
``RAY_ADDRESS``) leaves authentication to the cluster's settings: the client needs that cluster's token.

A local Ray also gets a watchdog (``distributed.watchdog``): if the pifuzz process is killed without stopping
Ray (SIGKILL), the watchdog stops that Ray's processes, its agents included, at once.
"""

from __future__ import annotations

import os
import secrets
import subprocess
import sys

import ray
from ray._raylet import AuthenticationMode, AuthenticationTokenLoader, Config, get_authentication_mode

from pifuzz_rllib.core import domains
from pifuzz_rllib.core.errors import PifuzzError

AUTH_MODE, AUTH_TOKEN, AUTH_TOKEN_PATH = "RAY_AUTH_MODE", "RAY_AUTH_TOKEN", "RAY_AUTH_TOKEN_PATH"


def cluster_address(address: str | None = None) -> str | None:
    """The cluster to join: ``address``, else ``RAY_ADDRESS`` (set inside a Ray job); None means a new local Ray."""
    return address or os.environ.get("RAY_ADDRESS")


def local_auth_env() -> dict[str, str]:
    """The environment of a new local Ray: token authentication with a fresh 256-bit token."""
    return {AUTH_MODE: "token", AUTH_TOKEN: secrets.token_hex(32)}


def use_local_auth() -> None:
    """Token authentication with a fresh token for the Ray this process is about to start, in its environment
    (the Ray processes inherit it) and in Ray's config of this process, which read ``RAY_AUTH_MODE`` when Ray was
    imported."""
    os.environ.pop(AUTH_TOKEN_PATH, None)
    os.environ.update(local_auth_env())
    Config.initialize("")  # RayConfig again from the environment (ray._raylet: Ray's own test helpers do this)
    AuthenticationTokenLoader.instance().reset_cache()
    if get_authentication_mode() != AuthenticationMode.TOKEN:
        raise PifuzzError("cannot enable Ray's token authentication for a local Ray (RAY_AUTH_MODE=token)")


def start_ray(address: str | None = None, num_cpus: int | None = None) -> None:
    """Join the cluster at ``address`` (or at ``RAY_ADDRESS``, as inside a Ray job), or start a new
    local single-node Ray (all cores by default), never an unrelated Ray that happens to run here.

    A new local Ray gets token authentication with its own token (``local_auth_env``), set in this
    process's environment before Ray starts, whatever ``RAY_AUTH_MODE`` said. The plugin domains named so
    far are shipped to the workers (``ship_plugins``).
    """
    ship_plugins()
    if ray.is_initialized():
        return
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    address = cluster_address(address)
    try:
        if address:
            ray.init(address=address, log_to_driver=True)
        else:  # "local": without it ray.init() joins any Ray it finds running on this machine
            use_local_auth()
            ray.init(address="local", num_cpus=num_cpus, include_dashboard=False, log_to_driver=True)
            start_watchdog()
    except (ConnectionError, ValueError, RuntimeError) as e:
        raise PifuzzError(f"cannot start or join Ray at {address or 'a local node'}: {e}") from None


def ship_plugins() -> None:
    """Pickle the classes of the plugin domains named in this process by value, so Ray workers need not be able
    to import their modules (a ``path/to/file.py:CLASS`` is on no worker's path)."""
    for module in domains.plugin_modules():
        ray.cloudpickle.register_pickle_by_value(module)


def local_ray_pids() -> list[int]:
    """The processes of the local Ray this process started (GCS, raylet, monitors), as Ray's node lists them."""
    node = getattr(ray._private.worker, "_global_node", None)
    infos = [] if node is None else [i for infos in node.all_processes.values() for i in infos]
    return [i.process.pid for i in infos if getattr(i, "process", None) is not None]


def start_watchdog() -> subprocess.Popen | None:
    """Start the watchdog of this process's local Ray (in a session of its own, so that a signal to the
    terminal's process group does not stop it first); None if Ray lists no processes."""
    pids = local_ray_pids()
    if not pids:
        return None
    return subprocess.Popen(
        [sys.executable, "-m", "pifuzz_rllib.distributed.watchdog", str(os.getpid()), *map(str, pids)],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
