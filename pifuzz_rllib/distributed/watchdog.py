"""Stops the processes of a local Ray when the pifuzz process that started it dies without stopping it.

Ray's reaper stops the GCS and raylet of a driver killed by SIGKILL, but the raylet's dashboard and runtime-env
agents notice only about a minute later, and listen on their ports meanwhile. ``start_ray`` runs this module as a
small process of its own session: while the driver lives it notes the processes of the driver's Ray (the head's
processes, and the raylet's children as they appear), each with its start time; once the driver is gone it kills
those still running, and only those (a pid reused by another process has another start time).

    python -m pifuzz_rllib.distributed.watchdog DRIVER_PID PID...
"""

from __future__ import annotations

import sys
import time

import psutil

POLL = 0.5  # seconds between looks at the driver


def _identity(pid: int) -> tuple[int, float] | None:
    try:
        return pid, psutil.Process(pid).create_time()
    except psutil.Error:
        return None


def _alive(identity: tuple[int, float]) -> psutil.Process | None:
    pid, created = identity
    try:
        p = psutil.Process(pid)
        return p if p.create_time() == created else None
    except psutil.Error:
        return None


def watch(driver: int, pids: list[int], poll: float = POLL) -> int:
    """Wait for ``driver`` to end, noting ``pids`` and their children meanwhile; then kill what is left of them.
    Returns how many processes it killed."""
    driver_id = _identity(driver)
    noted = {i for i in map(_identity, pids) if i is not None}
    while driver_id is not None and _alive(driver_id) is not None:
        for identity in list(noted):
            p = _alive(identity)
            if p is not None:
                try:
                    noted.update(i for i in map(_identity, (c.pid for c in p.children(recursive=True))) if i)
                except psutil.Error:
                    pass
        time.sleep(poll)
    killed = 0
    for identity in noted:
        p = _alive(identity)
        if p is not None:
            try:
                p.kill()
                killed += 1
            except psutil.Error:
                pass
    return killed


if __name__ == "__main__":
    watch(int(sys.argv[1]), [int(a) for a in sys.argv[2:]])
