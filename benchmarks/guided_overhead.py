"""Env steps per second of guided against standard training, on the same budget and machine.

Runs the two modes of ``pifuzz train`` back to back (``--repeats`` times,
interleaved, so drift of a shared machine hits both), each for the same
number of iterations with the same tests. Reports per mode:

- training env steps per second over the iterations' wall time, without the
  time they wait for tests (the last iteration waits for the last test);
- bug-state starts (the guided mode's extra restores);
- the oracle's time, apart: the summed wall time of its tests, which run
  beside training on their own workers, and the wait for them;
- the final ordinary-start return (mean of the p* window).

    python benchmarks/guided_overhead.py --config configs/lunar-lander.yaml --pool lunar-200.parquet \
        --iterations 20 --test-frequency 0.1
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from provenance import write_json

from pifuzz_rllib.core.config import load_config
from pifuzz_rllib.distributed.session import start_ray
from pifuzz_rllib.training import GuidedTraining


def run_mode(config, mode: str, pool: str) -> dict:
    with tempfile.TemporaryDirectory() as out:
        run = GuidedTraining(config, mode, Path(out), pool)
        try:
            start = time.perf_counter()
            run.train()
            wall = time.perf_counter() - start
        finally:
            run.stop()
    rows = run.train_rows
    waits = sum(r["test_wait_seconds"] for r in rows)
    train_seconds = sum(r["seconds"] for r in rows) - waits
    return {
        "mode": mode,
        "env_steps": run.env_steps,
        "train_seconds": train_seconds,
        "wall": wall,
        "waits": waits,
        "steps_per_s": run.env_steps / train_seconds,
        "bug_starts": sum(r["bug_starts"] for r in rows),
        "tests": len(run.records),
        "oracle_seconds": sum(r.wall_time for r in run.records),
        "return": rows[-1]["ordinary_return_mean"],
        "c_unique": rows[-1]["c_unique"],
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--config", default="configs/lunar-lander.yaml")
    p.add_argument("--pool", required=True)
    p.add_argument("--iterations", type=int, default=20)
    p.add_argument("--test-frequency", type=float, default=0.1)
    p.add_argument("--repeats", type=int, default=1)
    p.add_argument("--json", help="also write the results, with commit, machine and date, to this file")
    args = p.parse_args()
    config = load_config(
        args.config,
        **{
            "train.iterations": args.iterations,
            "train.test_frequency": args.test_frequency,
            "train.checkpoint_every": args.iterations,
        },
    )
    start_ray()
    results = [run_mode(config, mode, args.pool) for _ in range(args.repeats) for mode in ("standard", "guided")]
    print(
        f"{'mode':9} {'env steps':>9} {'train s':>8} {'steps/s':>8} {'bug starts':>10} {'tests':>5} "
        f"{'oracle s':>8} {'waited s':>8} {'|C|':>5} {'return':>8}"
    )
    for r in results:
        print(
            f"{r['mode']:9} {r['env_steps']:9d} {r['train_seconds']:8.1f} {r['steps_per_s']:8.0f} "
            f"{r['bug_starts']:10d} {r['tests']:5d} {r['oracle_seconds']:8.1f} {r['waits']:8.1f} {r['c_unique']:5d} "
            f"{r['return']:8.2f}"
        )
    rate = {m: sum(r["steps_per_s"] for r in results if r["mode"] == m) / args.repeats for m in ("standard", "guided")}
    print(f"guided / standard env steps per second: {rate['guided'] / rate['standard']:.2f}")
    write_json(
        args.json,
        config=args.config,
        pool=args.pool,
        iterations=args.iterations,
        runs=results,
        guided_over_standard=rate["guided"] / rate["standard"],
    )


if __name__ == "__main__":
    main()
