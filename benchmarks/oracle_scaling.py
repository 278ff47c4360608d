"""Oracle scaling on lunar-lander, measured side by side on loopback nodes, then projected.

    python benchmarks/oracle_scaling.py --pool lunar-100.parquet [--runs 5] [--no-early-exit] [--repeats 3]
        [--checkpoint CKPT] [--project-pairs 1000]

One Ray cluster of `ray start` nodes on 127.0.0.1 (``distributed/loopback.py``): a head that offers no CPU
(the driver), node A offering {"A": 2, "oracle": 1} and node B offering {"oracle": 1}. Measured, in turn,
for ``--repeats`` rounds:

(a) 1 worker on node A ({A: 1});
(b) 2 workers on node A;
(c) 1 + 1 workers across the two nodes ({oracle: 1}).

Each is timed on its second test (warm workers, as in training). Printed: pair-tests per second, the
ratios (b)/(a) and (c)/(a), the slowest shard against the mean (imbalance), the bytes a test moves (D once
per worker, the policy once per test, the results back) and the driver's gather time (from the moment every
shard is done to the assembled result). Then a projection to 8, 16 and 64 workers on a pool of
``--project-pairs`` pairs from those costs, with pairs dealt as the test runs (as ``Oracle`` does) and, for
comparison, with fixed interleaved shards: a model, not a measurement.

The policy is Gymnasium's lunar-lander heuristic (a Python callable), or an RLlib checkpoint. The bytes of
the weights a training run sends per test are those of the lunar-lander config's PPO module (built, not
trained: the size is the same).
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import ray
from provenance import write_json

from pifuzz_rllib.core import domains
from pifuzz_rllib.core.oracle import OracleSettings
from pifuzz_rllib.distributed.loopback import LoopbackCluster
from pifuzz_rllib.distributed.oracle_workers import Oracle, chunks
from pifuzz_rllib.examples import heuristics
from pifuzz_rllib.io.pool import read_pool
from pifuzz_rllib.rllib.policy import load_checkpoint

SETUPS = {"a": ({"A": 1}, 1), "b": ({"A": 1}, 2), "c": ({"oracle": 1}, 2)}
NAMES = {"a": "(a) 1 worker, one node", "b": "(b) 2 workers, one node", "c": "(c) 1 + 1 workers, two nodes"}


def nbytes(value) -> int:
    return len(ray.cloudpickle.dumps(value))


def timed_test(pool, policy, settings, resources, workers) -> dict:
    oracle = Oracle(pool, workers=workers, num_cpus=0, resources=resources, start_timeout=120)
    try:
        oracle.test(policy, settings)  # warm-up: the workers fetch D and build their envs
        pending = oracle.submit(policy, settings)
        while not pending.ready():
            time.sleep(0.02)
        done = time.perf_counter()
        result = pending.result()
        gather = time.perf_counter() - done
    finally:
        oracle.shutdown()
    return {
        "seconds": result.seconds,
        "pairs_per_s": len(result.results) / result.seconds,
        "gather_s": gather,
        "nodes": len(set(result.worker_nodes)),
        "env_steps": result.env_steps,
        "max_pair_steps": max(r.env_steps for r in result.results),
        "pair_steps": [r.env_steps for r in result.results],
        "results_bytes": nbytes(result.results),
        "worker_seconds": result.worker_seconds,
    }


def projection(
    a: dict, pool_bytes: int, weights_bytes: int, pairs: int, scale: float, workers: int, dealt: bool = True
) -> dict:
    """A model of a test of ``scale`` times (a)'s pool on ``workers`` workers, one per core, from (a)'s costs:
    the work divides as the workers' env steps do (the busiest worker decides), until a worker is down to
    its slowest pair (at (a)'s cost per env step); the driver's gather grows with the pool, not the workers.
    ``dealt``: pairs dealt as the test runs (``Oracle``), else fixed interleaved shards (as before)."""
    work = (a["seconds"] - a["gather_s"]) * scale  # one worker's compute for the whole pool
    longest = a["max_pair_steps"] * (a["seconds"] - a["gather_s"]) / a["env_steps"]
    skew = imbalance(a["pair_steps"], round(pairs * scale), workers, dealt)
    seconds = max(work / workers * skew, longest) + a["gather_s"] * scale
    return {
        "workers": workers,
        "dealt": dealt,
        "pairs_per_worker": pairs * scale / workers,
        "pairs_per_s": pairs * scale / seconds,
        "speed_up": work / seconds,
        "imbalance": skew,
        "first_test_bytes": pool_bytes * scale * workers,
        "bytes_per_test": weights_bytes * workers + a["results_bytes"] * scale,
    }


def imbalance(pair_steps: list[int], pairs: int, workers: int, dealt: bool = True) -> float:
    """The busiest worker's env steps over the mean worker's, for ``pairs`` pairs: the measured pairs
    themselves, or for more pairs a resample of their steps. ``dealt``: in ``chunks`` as ``Oracle`` deals
    them, each to the worker that is free first; else in ``workers`` fixed interleaved shards.
    ``workers`` / imbalance bounds the speed-up, however free the cores."""
    steps = pair_steps if pairs == len(pair_steps) else np.random.default_rng(0).choice(pair_steps, pairs).tolist()
    if not dealt:
        loads = [sum(steps[i::workers]) for i in range(workers)]
    else:
        loads = [0] * workers
        for chunk in chunks(list(range(pairs)), workers):
            free = loads.index(min(loads))
            loads[free] += sum(steps[i] for i in chunk)
    return max(loads) / (sum(loads) / workers)


def weights_bytes() -> int:
    """The bytes of a weight snapshot of the lunar-lander config's PPO module, as a test sends it."""
    from pifuzz_rllib.core.config import load_config
    from pifuzz_rllib.rllib.algo_config import algorithm_config, register_training_env
    from pifuzz_rllib.rllib.policy import snapshot_from_algorithm

    run = load_config("lunar-lander", **{"train.env_runners": 0})
    algo = algorithm_config(run, register_training_env(run.domain.build(), run.seed)).build_algo()
    try:
        return nbytes(snapshot_from_algorithm(algo))
    finally:
        algo.stop()


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--pool", required=True, help="a lunar-lander pool (pifuzz fuzz --config lunar-lander)")
    p.add_argument("--runs", type=int, default=5, help="N")
    p.add_argument("--no-early-exit", action="store_true", help="all N runs of every pair (longer tests)")
    p.add_argument("--project-pairs", type=int, default=1000, help="the pool size of the projection")
    p.add_argument("--repeats", type=int, default=3, help="rounds of (a), (b), (c)")
    p.add_argument("--checkpoint", help="an RLlib lunar-lander checkpoint (default: the heuristic)")
    p.add_argument("--json", help="also write the results, with commit, machine and date, to this file")
    args = p.parse_args()

    domain = domains.get("lunar-lander")
    pool = read_pool(args.pool, expect=domain)
    env = domain.make_env()
    policy = (
        load_checkpoint(args.checkpoint, env.observation_space, env.action_space)
        if args.checkpoint
        else heuristics.lunar_lander
    )
    policy_name = args.checkpoint or "heuristic"
    settings = OracleSettings(runs=args.runs, seed=0, early_exit=not args.no_early_exit)
    pool_bytes, policy_bytes = nbytes((pool.s_relaxed, pool.s)), nbytes(policy)

    runs: dict[str, list[dict]] = {k: [] for k in SETUPS}
    with LoopbackCluster() as cluster:
        cluster.start_head(num_cpus=0)
        cluster.add_node(num_cpus=0, resources={"A": 2, "oracle": 1})
        cluster.add_node(num_cpus=0, resources={"oracle": 1})
        ray.init(address=cluster.address, log_to_driver=False)
        ray.cloudpickle.register_pickle_by_value(heuristics)
        weights = weights_bytes()
        try:
            for _ in range(args.repeats):
                for key, (resources, workers) in SETUPS.items():
                    runs[key].append(timed_test(pool, policy, settings, resources, workers))
                    print(f"{NAMES[key]}: {runs[key][-1]['pairs_per_s']:.2f} pair-tests/s", flush=True)
        finally:
            ray.shutdown()

    def span(key, field, fmt="{:.2f}"):
        values = [r[field] for r in runs[key]]
        return f"{fmt.format(min(values))}-{fmt.format(max(values))}"

    ratio = {k: [r["pairs_per_s"] / a["pairs_per_s"] for r, a in zip(runs[k], runs["a"])] for k in ("b", "c")}
    exits = "without" if args.no_early_exit else "with"
    print(f"\n{len(pool)} pairs, N = {args.runs} {exits} early exit, {args.repeats} rounds; policy: {policy_name}\n")
    print("| setup | pair-tests/s | test s | driver gather s | nodes |\n|---|---|---|---|---|")
    for key in SETUPS:
        nodes = runs[key][0]["nodes"]
        row = [span(key, "pairs_per_s"), span(key, "seconds", "{:.1f}"), span(key, "gather_s", "{:.3f}"), nodes]
        print(f"| {NAMES[key]} | " + " | ".join(map(str, row)) + " |")
    for k in ("b", "c"):
        r = ratio[k]
        print(f"| {NAMES[k][:3]}/(a) | {min(r):.2f}-{max(r):.2f} (median {statistics.median(r):.2f}) | | | |")
    a = min(runs["a"], key=lambda r: r["seconds"])  # the least disturbed one-worker test
    print(f"\nbytes: D {pool_bytes} once per worker (first test); per test the policy {policy_bytes} (the lunar-lander")
    print(f"config's PPO weights: {weights}) to each node, the results {a['results_bytes']} back to the driver\n")
    scale = args.project_pairs / len(pool)
    print(f"Projection to {args.project_pairs} pairs (a model from (a)'s costs, one worker per core; not measured):\n")
    for dealt, how in ((False, "2 fixed shards"), (True, "2 workers, pairs dealt as the test runs")):
        two = imbalance(a["pair_steps"], len(pool), 2, dealt)
        print(f"{how} on this pool: the busier has {two:.3f} x the mean's env steps (speed-up bound {2 / two:.2f})")
    print()
    print(
        "| workers | pairs | pairs per worker | busiest worker / mean | pair-tests/s | speed-up | D moved once "
        "| per test |\n|---|---|---|---|---|---|---|---|"
    )
    projected = [projection(a, pool_bytes, weights, len(pool), scale, k, d) for k in (8, 16, 64) for d in (False, True)]
    for q in projected:
        print(
            f"| {q['workers']} | {'dealt as the test runs' if q['dealt'] else 'fixed shards'} "
            f"| {q['pairs_per_worker']:.1f} | {q['imbalance']:.3f} | {q['pairs_per_s']:.1f} | {q['speed_up']:.1f} "
            f"| {q['first_test_bytes'] / 1e6:.1f} MB | {q['bytes_per_test'] / 1e6:.2f} MB |"
        )
    write_json(
        args.json,
        pool=args.pool,
        pairs=len(pool),
        runs=args.runs,
        measured=runs,
        ratios=ratio,
        early_exit=not args.no_early_exit,
        pool_bytes=pool_bytes,
        policy_bytes=policy_bytes,
        weights_bytes=weights,
        projection=projected,
    )


if __name__ == "__main__":
    main()
