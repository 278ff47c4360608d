"""A shipped-config standard run's wall time, with its tests and with the oracle all but off (one test, at the end).

    python benchmarks/train_wall.py --config lunar-lander --pool POOL --json out.json

Runs ``pifuzz train --mode standard --seed S`` twice, one after the other in this process's machine: as shipped
(a test every L·f iterations) and with ``--test-frequency 1`` (one test, after the last iteration). The second
bounds from below what any speed-up of the oracle can give a standard run: training alone, beside nothing.
Both runs' training columns (env steps, returns) must be equal, since the oracle does not feed standard
training; the script checks it. Reports each run's wall time, the sum of its iterations' seconds, and the time
it waited for tests.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pyarrow.parquet as pq
from provenance import write_json

TRAINING = ("iteration", "env_steps", "episode_return_mean", "ordinary_return_mean", "returns", "p_star")


def run(config: str, pool: str, seed: int, out: Path, frequency: float | None) -> dict:
    cmd = [sys.executable, "-m", "pifuzz_rllib.cli", "train", "--config", config, "--mode", "standard"]
    cmd += ["--seed", str(seed), "--pool", pool, "--out", str(out), "--quiet"]
    if frequency is not None:
        cmd += ["--test-frequency", str(frequency)]
    load = os.getloadavg()[0]
    start = time.perf_counter()
    subprocess.run(cmd, check=True)
    wall = time.perf_counter() - start
    log = pq.read_table(out / "train-log.parquet")
    return {
        "test_frequency": frequency,
        "wall_seconds": wall,
        "iteration_seconds": sum(log.column("seconds").to_pylist()),
        "test_wait_seconds": sum(log.column("test_wait_seconds").to_pylist()),
        "load_at_start": load,
        "load_at_end": os.getloadavg()[0],
        "training": {c: log.column(c).to_pylist() for c in TRAINING if c in log.schema.names},
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--config", required=True, help="a shipped config's name")
    p.add_argument("--pool", required=True)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", help="also write the results, with commit, machine and date, to this file")
    args = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        shipped = run(args.config, args.pool, args.seed, Path(tmp) / "shipped", None)
        alone = run(args.config, args.pool, args.seed, Path(tmp) / "alone", 1.0)
    same = shipped.pop("training") == alone.pop("training")
    for name, r in (("as shipped", shipped), ("one test, at the end", alone)):
        print(
            f"{name}: {r['wall_seconds']:.0f} s wall, {r['iteration_seconds']:.0f} s of iterations, "
            f"{r['test_wait_seconds']:.0f} s waiting for tests (load {r['load_at_start']:.1f}-{r['load_at_end']:.1f})"
        )
    print(f"one test / as shipped: {alone['wall_seconds'] / shipped['wall_seconds']:.2f} of the wall time")
    print(f"training columns equal: {same}")
    write_json(args.json, config=args.config, seed=args.seed, shipped=shipped, alone=alone, same=same)


if __name__ == "__main__":
    main()
