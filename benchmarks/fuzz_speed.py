"""Fuzzer speed per domain: pairs per second, and the time a full pool takes here.

    python benchmarks/fuzz_speed.py [--seconds 120] [--domains lunar-lander highway ...]
    python benchmarks/fuzz_speed.py --workers-pairs 100 --domains lunar-lander highway

Each domain's fuzzer runs from its config (``configs/<domain>.yaml``, seed 0)
until its full pool is found or ``--seconds`` pass. A pool found in the budget
is timed as is. Otherwise the full time is projected: keeping a state gets
harder as the pool fills, so the time to the n-th pair is fitted as a power
law t = a n^b over the second half of the run and extrapolated to the pool
size; a straight-line projection from the mean rate, which can only be lower,
is printed beside it.

With ``--workers-pairs N`` it instead times a pool of N pairs built by one
local fuzzer and by one Ray worker per core, side by side. The searches of a
parallel run each hold about 1/K of the pool (CT holds within a search), where
states are easier to keep, so the ratio can exceed the core count.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np
from provenance import write_json

from pifuzz_rllib.core import domains
from pifuzz_rllib.core.config import load_config
from pifuzz_rllib.core.fuzzer import fuzz
from pifuzz_rllib.distributed.fuzz_workers import fuzz_on_workers
from pifuzz_rllib.distributed.session import start_ray

CONFIGS = Path(__file__).resolve().parent.parent / "configs"


class _Budget(Exception):
    """Raised from the progress callback when the time budget is spent."""


def measure(name: str, seconds: float) -> dict:
    config = load_config(CONFIGS / f"{name}.yaml")
    domain, target = config.domain.build(), config.fuzz.pairs
    start = time.perf_counter()
    stamps: list[float] = []

    def progress(n: int) -> None:
        stamps.append(time.perf_counter() - start)
        if stamps[-1] > seconds and n < target:
            raise _Budget

    try:
        fuzz(domain, config.fuzz, config.seed, progress=progress)
    except _Budget:
        pass
    found, elapsed = len(stamps), stamps[-1]
    row = {"domain": name, "target": target, "found": found, "seconds": elapsed, "rate": found / elapsed}
    if found == target:
        row["full"] = row["linear"] = elapsed
    else:
        n = np.arange(1, found + 1)[found // 2 :]
        b, log_a = np.polyfit(np.log(n), np.log(np.asarray(stamps[found // 2 :])), 1)
        row["full"] = float(np.exp(log_a) * target**b)
        row["linear"] = target / row["rate"]
    return row


def compare_workers(name: str, pairs: int, workers: int) -> dict:
    config = load_config(CONFIGS / f"{name}.yaml", **{"fuzz.pairs": pairs})
    domain = config.domain.build()
    start = time.perf_counter()
    fuzz(domain, config.fuzz, config.seed)
    one = time.perf_counter() - start
    start = time.perf_counter()
    fuzz_on_workers(domain, config.fuzz, config.seed, workers)
    many = time.perf_counter() - start
    return {"domain": name, "pairs": pairs, "one": one, "many": many}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seconds", type=float, default=120.0, help="time budget per domain")
    p.add_argument("--domains", nargs="+", default=domains.names(), choices=domains.names())
    p.add_argument("--workers-pairs", type=int, help="time N pairs with 1 worker against one per core")
    p.add_argument("--json", help="also write the results, with commit, machine and date, to this file")
    args = p.parse_args()
    rows = []
    if args.workers_pairs:
        workers = os.cpu_count()
        start_ray(num_cpus=workers)
        print(f"| domain | pairs | 1 local fuzzer (s) | {workers} Ray workers (s) | speed-up |")
        print("|---|---|---|---|---|")
        for name in args.domains:
            r = compare_workers(name, args.workers_pairs, workers)
            speedup = r["one"] / r["many"]
            print(f"| {name} | {r['pairs']} | {r['one']:.1f} | {r['many']:.1f} | {speedup:.2f} |", flush=True)
            rows.append({**r, "speedup": speedup})
        write_json(args.json, workers=workers, rows=rows)
        return
    print("| domain | pool size | pairs found | in (s) | pairs/s | full pool (s) | straight-line (s) |")
    print("|---|---|---|---|---|---|---|")
    for name in args.domains:
        r = measure(name, args.seconds)
        measured = "measured" if r["found"] == r["target"] else "projected"
        print(
            f"| {r['domain']} | {r['target']} | {r['found']} | {r['seconds']:.0f} | {r['rate']:.2f} "
            f"| {r['full']:.0f} ({measured}) | {r['linear']:.0f} |",
            flush=True,
        )
        rows.append({**r, "measured": measured == "measured"})
    write_json(args.json, seconds=args.seconds, rows=rows)


if __name__ == "__main__":
    main()
