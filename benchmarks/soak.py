"""Soak: a guided run that tests the policy after every iteration for a fixed time, recording memory and |C|.

Every ``--sample-every`` seconds it records the resident memory (RSS) of the driver and of each Ray process of
the run (env runners, oracle workers, the bug multiset actor, the progress counters; a replaced process shows
up under its own pid), with the iteration, the tests folded in and |C|. At the end it prints the samples and,
per process kind, the RSS after the warm-up, at the end, and the least-squares slope over the time after the
warm-up; memory is called flat when no kind grows by more than ``--tolerance-mb`` from the warm-up's end to the
run's end.

    python benchmarks/soak.py --config dynamic-obstacles --minutes 10 --json soak.json
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import threading
import time
from collections import defaultdict
from pathlib import Path

import numpy as np
import psutil
from provenance import write_json

from pifuzz_rllib.core.config import load_config
from pifuzz_rllib.core.fuzzer import fuzz
from pifuzz_rllib.distributed.session import local_ray_pids, start_ray
from pifuzz_rllib.io.pool import write_pool
from pifuzz_rllib.training import GuidedTraining

MB = 1024**2


def ray_processes() -> dict[str, float]:
    """RSS in MB of this process's Ray worker processes, keyed by "name pid" (``ray::OracleWorker 1234``)."""
    found = {}
    for pid in local_ray_pids():
        try:
            children = psutil.Process(pid).children(recursive=True)
        except psutil.Error:
            continue
        for p in children:
            try:
                name = (p.cmdline() or [p.name()])[0].split(".")[0]
                if name.startswith("ray::"):
                    found[f"{name} {p.pid}"] = p.memory_info().rss / MB
            except psutil.Error:
                pass
    return found


class Sampler(threading.Thread):
    def __init__(self, training: GuidedTraining, every: float):
        super().__init__(daemon=True)
        self.training, self.every, self.samples, self.done = training, every, [], threading.Event()
        self.start_time = time.monotonic()

    def sample(self) -> None:
        run = self.training
        self.samples.append(
            {
                "seconds": time.monotonic() - self.start_time,
                "iteration": run.iteration,
                "tests": len(run.records),
                "c_unique": run.c.unique,
                "c_total": run.c.total,
                "rss_mb": {"driver": psutil.Process().memory_info().rss / MB, **ray_processes()},
            }
        )

    def run(self) -> None:
        while not self.done.wait(self.every):
            self.sample()


def kind(key: str) -> str:
    return key.rsplit(" ", 1)[0]


def summary(samples: list[dict], warmup: float, tolerance: float) -> tuple[list[dict], bool]:
    """Per process kind: RSS (MB, summed over its processes) at the warm-up's end and at the end, and the slope."""
    by_kind: dict[str, list[tuple[float, float]]] = defaultdict(list)
    for s in samples:
        totals: dict[str, float] = defaultdict(float)
        for key, mb in s["rss_mb"].items():
            totals[kind(key)] += mb
        for k, mb in totals.items():
            by_kind[k].append((s["seconds"], mb))
    rows, flat = [], True
    for k, points in sorted(by_kind.items()):
        after = [(t, mb) for t, mb in points if t >= warmup] or points
        n = max(1, len(after) // 5)
        first, last = statistics.median(mb for _, mb in after[:n]), statistics.median(mb for _, mb in after[-n:])
        t, mb = np.array([p[0] for p in after]), np.array([p[1] for p in after])
        slope = float(np.polyfit(t / 60, mb, 1)[0]) if len(after) > 2 else float("nan")
        grows = last - first > tolerance
        flat = flat and not grows
        rows.append({"kind": k, "after_warmup_mb": first, "end_mb": last, "slope_mb_per_min": slope, "grows": grows})
    return rows, flat


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--config", default="dynamic-obstacles")
    p.add_argument("--pool", help="pool D (default: fuzz --pairs pairs first)")
    p.add_argument("--pairs", type=int, default=200)
    p.add_argument("--minutes", type=float, default=10.0)
    p.add_argument("--sample-every", type=float, default=15.0, help="seconds between memory samples")
    p.add_argument("--warmup", type=float, default=120.0, help="seconds left out of the flatness check")
    p.add_argument("--tolerance-mb", type=float, default=50.0, help="growth per process kind still called flat")
    p.add_argument("--mode", choices=["guided", "standard"], default="guided")
    p.add_argument("--json", help="also write the samples and summary, with commit, machine and date, to this file")
    args = p.parse_args()

    huge = 10**6  # L: the run ends by time; f = 1/L: a test after every iteration
    config = load_config(
        args.config,
        **{
            "train.iterations": huge,
            "train.test_frequency": 1 / huge,
            "oracle.workers": 1,
            "fuzz.pairs": args.pairs,
        },
    )
    start_ray()
    with tempfile.TemporaryDirectory() as tmp:
        pool = args.pool
        if pool is None:
            pool = Path(tmp) / "pool.parquet"
            write_pool(pool, fuzz(config.domain.build(), config.fuzz, seed=config.seed))
        run = GuidedTraining(config, args.mode, Path(tmp) / "run", pool)
        sampler = Sampler(run, args.sample_every)
        sampler.sample()
        sampler.start()
        deadline = time.monotonic() + 60 * args.minutes
        try:
            while time.monotonic() < deadline:
                run.iterate()
        finally:
            sampler.done.set()
            sampler.join()
            sampler.sample()
            run.stop()
    samples = sampler.samples
    rows, flat = summary(samples, args.warmup, args.tolerance_mb)
    kinds = sorted({kind(k) for s in samples for k in s["rss_mb"]})
    print(f"| s | iteration | tests | C distinct / total | {' | '.join(f'{k} MB' for k in kinds)} |")
    for s in samples:
        totals: dict[str, float] = defaultdict(float)
        for key, mb in s["rss_mb"].items():
            totals[kind(key)] += mb
        cells = " | ".join(f"{totals[k]:.0f}" if k in totals else "-" for k in kinds)
        print(f"| {s['seconds']:.0f} | {s['iteration']} | {s['tests']} | {s['c_unique']} / {s['c_total']} | {cells} |")
    print("\n| process | RSS after warm-up MB | RSS at end MB | slope MB/min | grows |")
    for r in rows:
        print(
            f"| {r['kind']} | {r['after_warmup_mb']:.0f} | {r['end_mb']:.0f} | {r['slope_mb_per_min']:.2f} "
            f"| {'yes' if r['grows'] else 'no'} |"
        )
    print(f"\nmemory {'flat' if flat else 'GROWS'} (tolerance {args.tolerance_mb:g} MB per process kind)")
    if args.json:
        write_json(args.json, samples=samples, summary=rows, flat=flat)


if __name__ == "__main__":
    main()
