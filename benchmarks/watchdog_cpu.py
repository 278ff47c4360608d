"""The CPU that a local Ray's watchdog (``distributed.watchdog``) takes while its driver lives.

    python benchmarks/watchdog_cpu.py --seconds 30 [--json out.json]

Starts a local Ray as ``pifuzz`` does (``start_ray``, which starts the watchdog), with a few idle actors so the
Ray has workers to note, holds it for ``--seconds`` and reads the watchdog's CPU seconds (user + system) from
psutil. Run it with ``PYTHONPATH`` set to two checkouts in turn to compare them.
"""

from __future__ import annotations

import argparse
import time

import psutil
import ray
from provenance import write_json

from pifuzz_rllib.distributed.session import start_ray


@ray.remote(num_cpus=0)
class Idle:
    def ping(self) -> int:
        return 1


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seconds", type=float, default=30.0)
    p.add_argument("--actors", type=int, default=4)
    p.add_argument("--json")
    args = p.parse_args()
    start_ray(num_cpus=2)
    actors = [Idle.remote() for _ in range(args.actors)]
    ray.get([a.ping.remote() for a in actors])
    [dog] = [c for c in psutil.Process().children() if "pifuzz_rllib.distributed.watchdog" in " ".join(c.cmdline())]
    before = sum(dog.cpu_times()[:2])
    time.sleep(args.seconds)
    cpu = sum(dog.cpu_times()[:2]) - before
    processes = len(psutil.pids())
    print(
        f"watchdog: {cpu:.2f} CPU s in {args.seconds:.0f} s ({100 * cpu / args.seconds:.1f}% of a core), "
        f"{processes} processes on the machine"
    )
    write_json(args.json, seconds=args.seconds, cpu_seconds=cpu, processes=processes)
    ray.shutdown()


if __name__ == "__main__":
    main()
