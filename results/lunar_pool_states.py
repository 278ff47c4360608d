"""Where a lunar-lander study's pool states lie, and which of them its bugs are: near touchdown or above
π-fuzz's guard.

    python results/lunar_pool_states.py results/lunar-lander-solvable [--test RESULTS.parquet ...]

Restores every pair's s and s' of the study's pool (``pool`` in its ``study.yaml``) and measures the lander's
height above the pad's level (world units, H = 13.3: the hull is about 0.6 above it when the legs stand on the
pad, below it over lower ground beside the pad), and whether s passes π-fuzz's guard (at least H/6 = 2.2 above
the pad). Then splits bugs by it: those of each run's final test and of any test (its test log), and those of
each ``--test`` file (a ``pifuzz test`` results file on the same pool). Prints Markdown.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from pifuzz_rllib.core.errors import PifuzzError
from pifuzz_rllib.core.oracle import VERDICTS
from pifuzz_rllib.io.pool import read_pool
from pifuzz_rllib.io.results import read_log
from pifuzz_rllib.results import read_study


def heights(pool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per pair: the lander's height above the pad at s and at s', and whether s passes the guard."""
    domain, env = pool.domain, pool.domain.make_env()
    above, above_relaxed, guarded = [], [], []
    for s, s_relaxed in zip(pool.s, pool.s_relaxed):
        domain.restore(env, s, seed=0)
        u = env.unwrapped
        above.append(u.lander.position.y - u.helipad_y)
        guarded.append(domain.guard(env))
        domain.restore(env, s_relaxed, seed=0)
        above_relaxed.append(env.unwrapped.lander.position.y - env.unwrapped.helipad_y)
    return np.array(above), np.array(above_relaxed), np.array(guarded)


def split(ids, guarded: np.ndarray) -> str:
    ids = set(ids)
    return f"{len(ids)} ({sum(bool(guarded[i]) for i in ids)} guarded)"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("study_folder", help="results/lunar-lander-solvable: study.yaml, its pool and run folders")
    p.add_argument("--test", nargs="*", default=[], help="pifuzz test results files on the same pool")
    args = p.parse_args()
    try:
        report(Path(args.study_folder), args.test)
    except PifuzzError as e:
        raise SystemExit(f"lunar_pool_states: {e}") from None


def report(study_folder: Path, tests: list[str]) -> None:
    folder, study = read_study(study_folder)
    pool = read_pool(folder / study.pool)
    above, above_relaxed, guarded = heights(pool)
    q = np.quantile(above, [0.1, 0.25, 0.5, 0.75, 0.9])
    spread = ", ".join(f"{v:.2f}" for v in q)
    print(f"{len(above)} pairs; height of s above the pad, deciles 1, quartiles, decile 9: {spread}")
    print(f"s within 1.0 of the pad: {int((above < 1).sum())}; s passing the guard: {int(guarded.sum())}")
    print(f"median height at s / s': {np.median(above):.2f} / {np.median(above_relaxed):.2f}\n")
    print("| run | final test: " + " | final test: ".join(VERDICTS) + " | any test: return_solved |")
    print("|---|" + "---|" * (len(VERDICTS) + 1))
    for run in sorted(f for f in folder.iterdir() if (f / "test-log.parquet").is_file()):
        log = read_log(run / "test-log.parquet", pool.domain)
        final = log[-1].bug_pair_ids_by_verdict
        ever = set().union(*(t.bug_pair_ids_by_verdict["return_solved"] for t in log))
        cells = " | ".join(split(final[v], guarded) for v in VERDICTS)
        print(f"| {run.name} | {cells} | {split(ever, guarded)} |")
    for path in tests:
        t = pq.read_table(path, columns=["pair_id", *(f"bug_{v}" for v in VERDICTS)]).to_pydict()
        cells = " | ".join(split([i for i, b in zip(t["pair_id"], t[f"bug_{v}"]) if b], guarded) for v in VERDICTS)
        print(f"| {Path(path).name} | {cells} | - |")


if __name__ == "__main__":
    main()
