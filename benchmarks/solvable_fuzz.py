"""Solvable pools on lunar-lander: the plain search against the solvable one (``fuzz.search``), on the same seed.

    python benchmarks/solvable_fuzz.py [--pairs 1000] [--workers 2] [--seconds 900] [--milestones 200 1000]
        [--at 180 900] [--searches plain solvable] [--unfiltered] [--seed 0] [--out-dir DIR]

Each search fuzzes ``configs/lunar-lander.yaml`` with ``--solvable-by pifuzz_rllib.examples.heuristics:lunar_lander``
(3 runs per state, as ``pifuzz fuzz`` does) for ``--pairs`` pairs or ``--seconds`` seconds, whichever comes first,
on ``--workers`` Ray workers (1: in this process). ``--unfiltered`` adds π-fuzz as the paper ran it: the plain
search without the filter. For every pool it reports:

- ``solvable``: the share of s states that the heuristic lands from in at least 1 of 5 runs. Checked afterwards,
  by a plain Gymnasium loop here (not the fuzzer's filter, nor the oracle's runner) on 5 run seeds that the
  fuzzer's filter never used: restore s with the seed, step the heuristic until the episode ends, and count a
  landing when the last reward is LunarLander's +100 for coming to rest;
- pairs per second over the fuzz, the time to each of ``--milestones`` pairs (as the pairs are taken), and the pairs
  taken by each of ``--at`` seconds.

It prints one row per search (a Markdown table) and the load average; ``--json PATH`` also writes them, with the
commit, machine and command.

``--explore SECONDS`` instead compares search settings (``EXPLORE``: search, p_reference, the walk's FMB) one
``fuzzer.Search`` each, in this process, for SECONDS each: pairs, novel states and candidates, no check.

"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np
from provenance import write_json

from pifuzz_rllib.core.config import load_config
from pifuzz_rllib.core.fuzzer import Pool, fuzz
from pifuzz_rllib.distributed.fuzz_workers import fuzz_on_workers
from pifuzz_rllib.examples.heuristics import lunar_lander
from pifuzz_rllib.io.pool import write_pool

REFERENCE = "pifuzz_rllib.examples.heuristics:lunar_lander"
CHECK_RUNS = 5
CHECK_SEED = 20_261_222  # the check's run seeds: none of them is a seed the fuzzer's filter runs with
LANDED = 100.0  # LunarLander's last reward when the lander comes to rest


def lands(pool: Pool, runs: int = CHECK_RUNS) -> list[bool]:
    """Per s of ``pool``: whether the heuristic lands from it in at least one of ``runs`` runs."""
    env, out = pool.domain.make_env(), []
    for i, s in enumerate(pool.s):
        landed = False
        for run in range(runs):
            seed = int(np.random.SeedSequence([CHECK_SEED, i, run]).generate_state(1)[0])
            obs = pool.domain.restore(env, s, seed=seed)
            while True:
                obs, reward, term, trunc, _ = env.step(lunar_lander(obs))
                if term or trunc:
                    break
            if term and reward == LANDED:
                landed = True
                break
        out.append(landed)
    return out


# (name, search, p_reference, FMB of the walk): π-fuzz's plain search, then the solvable search's settings tried
EXPLORE = [
    ("plain", "plain", 0.0, 25),
    ("solvable seeds, random walks", "solvable", 0.0, 25),
    ("solvable, shallower walks", "solvable", 0.0, 15),
    ("solvable, deeper random walks", "solvable", 0.0, 50),
    ("solvable, reference 0.2", "solvable", 0.2, 25),
    ("solvable, reference 0.8", "solvable", 0.8, 25),
    ("solvable, reference 0.2, FMB 10", "solvable", 0.2, 10),
    ("solvable, reference 0.3, FMB 100", "solvable", 0.3, 100),
    ("solvable, reference 0.5, FMB 60 (the default)", "solvable", 0.5, 60),
    ("solvable, reference 0.6, FMB 150", "solvable", 0.6, 150),
]


def explore(seconds: float, seed: int) -> list[dict]:
    """Each of ``EXPLORE`` for ``seconds``: a search in rounds, counting pairs and novel states."""
    from pifuzz_rllib.core.fuzzer import Search
    from pifuzz_rllib.core.policies import batched

    rows = []
    for name, search, p_reference, fmb in EXPLORE:
        overrides = {"fuzz.solvable_by": REFERENCE, "fuzz.search": search, "fuzz.p_reference": p_reference}
        overrides.update({"fuzz.fmb": fmb} if search == "plain" else {"fuzz.solvable_fmb": fmb})
        config = load_config("lunar-lander", **overrides)
        s = Search(config.domain.build(), config.fuzz, seed, None, batched(lunar_lander))
        start, pairs = time.perf_counter(), 0
        while time.perf_counter() - start < seconds:
            pairs += len(s.run(100))
        c = s.counters
        rows.append({"settings": name, "pairs": pairs, "novel": s.novel.size - 1, "candidates": c.iterations})
        print(f"| {name} | {pairs} | {s.novel.size - 1} | {c.iterations} |", flush=True)
    return rows


def measure(search: str, args: argparse.Namespace, filtered: bool = True) -> dict:
    overrides = {"fuzz.pairs": args.pairs, "fuzz.seconds": args.seconds, "fuzz.search": search, "seed": args.seed}
    if filtered:
        overrides["fuzz.solvable_by"] = REFERENCE
    config = load_config("lunar-lander", **overrides)
    domain = config.domain.build()
    stamps: list[float] = []
    start = time.perf_counter()

    def progress(n: int) -> None:
        stamps.extend([time.perf_counter() - start] * (n - len(stamps)))

    reference = lunar_lander if filtered else None
    if args.workers == 1:
        batch = None if reference is None else lambda obs: np.asarray([reference(o) for o in obs])
        pool = fuzz(domain, config.fuzz, config.seed, progress=progress, reference=batch)
    else:
        pool = fuzz_on_workers(domain, config.fuzz, config.seed, args.workers, progress=progress, reference=reference)
    seconds = time.perf_counter() - start
    landed = lands(pool)
    name = search if filtered else "plain, unfiltered"
    if args.out_dir:
        write_pool(Path(args.out_dir) / f"lunar-{name.replace(', ', '-')}-{len(pool)}.parquet", pool)
    c = pool.fuzz["counters"]
    return {
        "search": name,
        "pairs": len(pool),
        "ended_by": pool.fuzz["ended_by"],
        "seconds": seconds,
        "pairs_per_s": len(pool) / seconds,
        "solvable": sum(landed) / max(1, len(landed)),
        "to_pairs": {m: stamps[m - 1] if len(stamps) >= m else None for m in args.milestones},
        "pairs_at": {t: sum(1 for stamp in stamps if stamp <= t) for t in args.at},
        "candidates": c["iterations"],
        "not_solvable": c["not_solvable"],
        "env_steps": c["env_steps"] + c["solvable_env_steps"],
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=1000)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seconds", type=float, default=900.0, help="time budget of each search")
    ap.add_argument("--milestones", type=int, nargs="+", default=[200, 1000], help="report the time to these pairs")
    ap.add_argument("--at", type=float, nargs="*", default=[], help="report the pairs taken by these seconds")
    ap.add_argument("--searches", nargs="+", default=["plain", "solvable"], choices=["plain", "solvable"])
    ap.add_argument("--unfiltered", action="store_true", help="also π-fuzz's plain search without the filter")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out-dir", help="keep the pools in this folder")
    ap.add_argument("--json", help="write the rows to this JSON file")
    ap.add_argument("--explore", type=float, metavar="SECONDS", help="compare search settings instead (EXPLORE)")
    args = ap.parse_args()
    if args.explore:
        load = os.getloadavg()
        print(f"lunar-lander, seed {args.seed}, {args.explore:g} s each, load before {load[0]:.1f} (1 min)")
        print("| settings | pairs | novel states | candidates |\n|---|---|---|---|")
        rows = explore(args.explore, args.seed)
        print(f"load after {os.getloadavg()[0]:.1f} (1 min)")
        write_json(args.json, args=vars(args), load_before=load, load_after=os.getloadavg(), rows=rows)
        return
    if args.workers > 1:
        from pifuzz_rllib.distributed.session import start_ray

        start_ray(None)
    load = os.getloadavg()
    runs = [(s, True) for s in args.searches] + ([("plain", False)] if args.unfiltered else [])
    rows = [measure(search, args, filtered) for search, filtered in runs]
    print(f"lunar-lander, seed {args.seed}, {args.workers} workers, load before {load[0]:.1f} (1 min)")
    print(
        "| search | pairs (ended by) | seconds | pairs/s | s solvable (1 of 5) | "
        + "".join(f"time to {m} | " for m in args.milestones)
        + "".join(f"pairs by {t:g} s | " for t in args.at).rstrip()
    )
    print("|---|---|---|---|---|" + "---|" * (len(args.milestones) + len(args.at)))
    for r in rows:
        to = "".join("- | " if r["to_pairs"][m] is None else f"{r['to_pairs'][m]:.0f} s | " for m in args.milestones)
        at = "".join(f"{r['pairs_at'][t]} | " for t in args.at)
        print(
            f"| {r['search']} | {r['pairs']} ({r['ended_by']}) | {r['seconds']:.0f} | {r['pairs_per_s']:.2f} | "
            f"{r['solvable']:.0%} | {to}{at}".rstrip()
        )
    print(f"load after {os.getloadavg()[0]:.1f} (1 min)")
    write_json(args.json, args=vars(args), load_before=load, load_after=os.getloadavg(), rows=rows)


if __name__ == "__main__":
    main()
