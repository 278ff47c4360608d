"""The watchdog of a local Ray: what it notes while the driver lives, and what it kills once the driver is gone."""

from __future__ import annotations

import subprocess
import time

import psutil

from pifuzz_rllib.distributed.watchdog import descendants, watch


def gone(p: psutil.Process) -> bool:
    try:
        return not p.is_running() or p.status() == psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return True


def test_descendants_are_children_and_their_children_only():
    table = {1: (0, 1.0), 2: (1, 2.0), 3: (2, 3.0), 4: (0, 4.0), 5: (4, 5.0)}
    assert descendants({1}, table) == {(2, 2.0), (3, 3.0)}
    assert descendants({2, 4}, table) == {(3, 3.0), (5, 5.0)}
    assert descendants({3}, table) == set()


def test_once_the_driver_is_gone_it_kills_the_noted_processes_and_their_children_and_nothing_else():
    driver = subprocess.Popen(["sleep", "2"])
    noted = subprocess.Popen(["bash", "-c", "sleep 60 & sleep 60 & wait"])  # its children appear after the start
    other = subprocess.Popen(["sleep", "60"])
    try:
        deadline = time.monotonic() + 10
        while len(psutil.Process(noted.pid).children()) < 2:
            assert time.monotonic() < deadline
            time.sleep(0.05)
        children = psutil.Process(noted.pid).children()
        assert watch(driver.pid, [noted.pid], poll=0.1) == 3
        noted.wait(timeout=10)
        deadline = time.monotonic() + 10  # SIGKILL is sent; the processes end a moment later
        while not all(gone(c) for c in children):
            assert time.monotonic() < deadline, [c.status() for c in children if not gone(c)]
            time.sleep(0.05)
        assert other.poll() is None
    finally:
        for p in (driver, noted, other):
            p.kill()
            p.wait()
