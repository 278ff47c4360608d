"""Where a policy's bugs lie in a pool: its returns from s and from s', bug pairs against the rest.

Reads a ``pifuzz test`` results file (best with ``--no-early-exit``, so every
pair has all N runs) and its pool, and prints, for the bug pairs and the other
pairs, the mean return from s and from s' and the gap between them; then the
same split by how deep each s lies in its fuzzing walk (the length of the
action prefix that replays it, for the domains that replay one). A policy that
scores well from ordinary resets but badly from both s and s' was tested on
states it cannot recover from: its bugs there are about the relaxation's effect
on a lost episode, not about a mistake training could remove.

    pifuzz test --pool lunar-200.parquet --policy RUN/checkpoints/iteration_000072 --no-early-exit \
        --out results.parquet
    python benchmarks/pair_returns.py --results results.parquet --pool lunar-200.parquet
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from pifuzz_rllib.errors import PifuzzError
from pifuzz_rllib.files import read_header, read_parquet
from pifuzz_rllib.pool import read_pool
from pifuzz_rllib.results import RESULTS_KIND, RESULTS_SCHEMA, SCHEMA_VERSION

DEPTHS = (0, 25, 50, 75, 100, 150, 10**9)


def mean_returns(rows: list[dict]) -> tuple[np.ndarray, np.ndarray]:
    """Per pair: the mean return over its runs from s, and from s'."""
    return (np.array([np.mean(r["returns"]) for r in rows]), np.array([np.mean(r["returns_relaxed"]) for r in rows]))


def line(name: str, rows: list[dict]) -> str:
    if not rows:
        return f"{name:>14}: no pairs"
    r, r_relaxed = mean_returns(rows)
    gap = r - r_relaxed
    return (f"{name:>14}: {len(rows):4d} pairs, return from s {r.mean():8.2f}, from s' {r_relaxed.mean():8.2f}, "
            f"gap s - s' median {np.median(gap):7.2f} (10%-90%: {np.quantile(gap, 0.1):.2f} to "
            f"{np.quantile(gap, 0.9):.2f})")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--results", required=True, help="a pifuzz test --out file")
    p.add_argument("--pool", required=True, help="the pool it tested")
    args = p.parse_args()
    read_header(args.results, RESULTS_KIND, SCHEMA_VERSION)
    results = read_parquet(args.results, RESULTS_SCHEMA).to_pylist()
    pool = read_pool(args.pool)
    depth = dict(enumerate(len(s.get("actions", ())) for s in pool.s))  # pair_id: 0..|D|-1
    if set(r["pair_id"] for r in results) - set(depth):
        raise PifuzzError(f"{args.results}: holds pairs that {args.pool} does not")
    print(line("bugs", [r for r in results if r["bug"]]))
    print(line("not bugs", [r for r in results if not r["bug"]]))
    if not any(depth.values()):
        return  # states saved without an action prefix: no depth to split by
    print("by the depth of s (actions from its reset):")
    for lo, hi in zip(DEPTHS, DEPTHS[1:]):
        inside = [r for r in results if lo <= depth[r["pair_id"]] < hi]
        if inside:
            bugs = sum(r["bug"] for r in inside)
            print(line(f"{lo}-{hi - 1 if hi < 10**9 else ''}", inside) + f", {bugs} bugs")


if __name__ == "__main__":
    try:
        main()
    except PifuzzError as e:
        sys.exit(f"pair_returns: {e}")
