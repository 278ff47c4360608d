"""Oracle scaling on lunar-lander, measured side by side on loopback nodes, then projected.

    python benchmarks/oracle_scaling.py --pool lunar-100.parquet [--runs 5] [--repeats 3] [--checkpoint CKPT]

One Ray cluster of `ray start` nodes on 127.0.0.1 (``distributed/loopback.py``): a head that offers no CPU
(the driver), node A offering {"A": 2, "oracle": 1} and node B offering {"oracle": 1}. Measured, in turn,
for ``--repeats`` rounds:

(a) 1 worker on node A ({A: 1});
(b) 2 workers on node A;
(c) 1 + 1 workers across the two nodes ({oracle: 1}).

Each is timed on its second test (warm workers, as in training). Printed: pair-tests per second, the
ratios (b)/(a) and (c)/(a), the slowest shard against the mean (imbalance), the bytes a test moves (D once
per worker, the policy once per test, the results back) and the driver's gather time (from the moment every
shard is done to the assembled result). Then a projection to 8, 16 and 64 workers from those costs: a
model, not a measurement.

The policy is Gymnasium's lunar-lander heuristic (a Python callable), or an RLlib checkpoint (its weights
are then what a test sends).
"""

from __future__ import annotations

import argparse
import statistics
import time

import ray
from provenance import write_json

from pifuzz_rllib.core import domains
from pifuzz_rllib.core.oracle import OracleSettings
from pifuzz_rllib.distributed.loopback import LoopbackCluster
from pifuzz_rllib.distributed.oracle_workers import Oracle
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
            time.sleep(0.005)
        done = time.perf_counter()
        result = pending.result()
        gather = time.perf_counter() - done
    finally:
        oracle.shutdown()
    shards = [len(result.results[i::workers]) for i in range(workers)]
    return {
        "seconds": result.seconds,
        "pairs_per_s": len(result.results) / result.seconds,
        "gather_s": gather,
        "nodes": len(set(result.worker_nodes)),
        "env_steps": result.env_steps,
        "max_pair_steps": max(r.env_steps for r in result.results),
        "results_bytes": nbytes(result.results),
        "shards": shards,
    }


def projection(a: dict, pool_bytes: int, policy_bytes: int, pairs: int, workers: int) -> dict:
    """A model of a test on ``workers`` workers, one per core, from (a)'s costs: the work divides until a
    shard is down to its slowest pair (at (a)'s cost per env step); the driver's gather does not divide."""
    work = a["seconds"] - a["gather_s"]  # one worker's compute for the whole pool
    longest = a["max_pair_steps"] * work / a["env_steps"]
    seconds = max(work / workers, longest) + a["gather_s"]
    return {
        "workers": workers,
        "pairs_per_worker": pairs / workers,
        "pairs_per_s": pairs / seconds,
        "speed_up": a["seconds"] / seconds,
        "first_test_bytes": pool_bytes * workers,
        "bytes_per_test": policy_bytes * workers + a["results_bytes"],
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--pool", required=True, help="a lunar-lander pool (pifuzz fuzz --config lunar-lander)")
    p.add_argument("--runs", type=int, default=5, help="N")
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
    settings = OracleSettings(runs=args.runs, seed=0)
    pool_bytes, policy_bytes = nbytes((pool.s_relaxed, pool.s)), nbytes(policy)

    runs: dict[str, list[dict]] = {k: [] for k in SETUPS}
    with LoopbackCluster() as cluster:
        cluster.start_head(num_cpus=0)
        cluster.add_node(num_cpus=0, resources={"A": 2, "oracle": 1})
        cluster.add_node(num_cpus=0, resources={"oracle": 1})
        ray.init(address=cluster.address, log_to_driver=False)
        ray.cloudpickle.register_pickle_by_value(heuristics)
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
    print(f"\n{len(pool)} pairs, N = {args.runs}, {args.repeats} rounds; policy: {args.checkpoint or 'heuristic'}\n")
    print("| setup | pair-tests/s | test s | driver gather s | nodes |\n|---|---|---|---|---|")
    for key in SETUPS:
        nodes = runs[key][0]["nodes"]
        row = [span(key, "pairs_per_s"), span(key, "seconds", "{:.1f}"), span(key, "gather_s", "{:.3f}"), nodes]
        print(f"| {NAMES[key]} | " + " | ".join(map(str, row)) + " |")
    for k in ("b", "c"):
        r = ratio[k]
        print(f"| {NAMES[k][:3]}/(a) | {min(r):.2f}-{max(r):.2f} (median {statistics.median(r):.2f}) | | | |")
    a = min(runs["a"], key=lambda r: r["seconds"])  # the least disturbed one-worker test
    print(f"\nbytes per test: D {pool_bytes} once per worker (first test), the policy {policy_bytes} per test,")
    print(f"the results {a['results_bytes']} back to the driver\n")
    print("Projection (a model from (a)'s costs, one worker per core; not measured):\n")
    print("| workers | pairs per worker | pair-tests/s | speed-up | first test: D moved | then per test |")
    print("|---|---|---|---|---|---|")
    projected = [projection(a, pool_bytes, policy_bytes, len(pool), k) for k in (8, 16, 64)]
    for q in projected:
        print(
            f"| {q['workers']} | {q['pairs_per_worker']:.1f} | {q['pairs_per_s']:.1f} | {q['speed_up']:.1f} "
            f"| {q['first_test_bytes'] / 1e6:.1f} MB | {q['bytes_per_test'] / 1e6:.2f} MB |"
        )
    write_json(
        args.json,
        pool=args.pool,
        pairs=len(pool),
        runs=args.runs,
        measured=runs,
        ratios=ratio,
        pool_bytes=pool_bytes,
        policy_bytes=policy_bytes,
        projection=projected,
    )


if __name__ == "__main__":
    main()
