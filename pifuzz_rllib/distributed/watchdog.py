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

POLL = 1.0  # seconds between looks at the driver (each reads the whole process table)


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


def process_table() -> dict[int, tuple[int, float]]:
    """pid -> (parent pid, start time) of every running process (zombies are gone), from one pass over the
    process table."""
    return {
        p.pid: (p.info["ppid"], p.info["create_time"])
        for p in psutil.process_iter(["ppid", "create_time", "status"])
        if p.info["status"] != psutil.STATUS_ZOMBIE
    }


def descendants(roots: set[int], table: dict[int, tuple[int, float]]) -> set[tuple[int, float]]:
    """The (pid, start time) of every descendant of the pids ``roots`` in ``table``."""
    children: dict[int, list[int]] = {}
    for pid, (ppid, _) in table.items():
        children.setdefault(ppid, []).append(pid)
    found, todo = set(), list(roots)
    while todo:
        for child in children.get(todo.pop(), ()):
            if (child, table[child][1]) not in found:
                found.add((child, table[child][1]))
                todo.append(child)
    return found


def watch(driver: int, pids: list[int], poll: float = POLL) -> int:
    """Wait for ``driver`` to end, noting ``pids`` and their children meanwhile; then kill what is left of them.
    Returns how many processes it killed."""
    driver_id = _identity(driver)
    noted = {i for i in map(_identity, pids) if i is not None}
    while driver_id is not None:
        table = process_table()  # one look a poll: the machine's processes, not one call per noted process
        if table.get(driver, (0, None))[1] != driver_id[1]:
            break
        noted = {(pid, t) for pid, t in noted if table.get(pid, (0, None))[1] == t}  # a process gone stays gone
        noted |= descendants({pid for pid, _ in noted}, table)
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
