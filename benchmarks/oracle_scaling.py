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
``--project-pairs`` pairs from (a)'s per-pair costs: a model, not a measurement. Its rows deal the pairs
as ``Oracle`` does (``chunks`` of ``heaviest_first``), keyed by the steps a run replays (an oracle's first
test), (i) by the same costs (a policy that did not change between tests: the upper bound) and (ii) by the
costs of another policy on the same pool (the lunar-lander config's PPO module with fresh, seeded
weights: a policy that changed entirely), and, for comparison, in pool order (the chunks alone), in the
equal chunks of pool order dealt before, and in fixed interleaved shards. A worker's load is its pairs'
episode steps plus their replayed restore steps, these weighed by their CPU time against an episode
step's (measured here, in the driver; the keys count both alike, as ``pair_costs`` does).

The policy is Gymnasium's lunar-lander heuristic (a Python callable), or an RLlib checkpoint. The bytes of
the weights a training run sends per test are those of the lunar-lander config's PPO module (built, not
trained: the size is the same).
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np
import ray
import torch
from provenance import write_json

from pifuzz_rllib.core import domains
from pifuzz_rllib.core.oracle import LockstepRunner, OracleSettings
from pifuzz_rllib.distributed.loopback import LoopbackCluster
from pifuzz_rllib.distributed.oracle_workers import (
    CHUNKS_PER_WORKER,
    Oracle,
    chunks,
    heaviest_first,
    pair_costs,
    replay_per_run,
)
from pifuzz_rllib.examples import heuristics
from pifuzz_rllib.io.pool import read_pool
from pifuzz_rllib.rllib.policy import load_checkpoint, resolve

SETUPS = {"a": ({"A": 1}, 1), "b": ({"A": 1}, 2), "c": ({"oracle": 1}, 2)}
NAMES = {"a": "(a) 1 worker, one node", "b": "(b) 2 workers, one node", "c": "(c) 1 + 1 workers, two nodes"}
DEALINGS = {  # the projection's rows: dealing, key of heaviest_first
    "fixed shards": ("fixed", None),
    "pool order, equal chunks (before)": ("before", None),
    "pool order, shrinking chunks": ("pool", None),
    "heaviest first by replay steps (a first test)": ("heaviest", "replay"),
    "heaviest first by the same costs (i)": ("heaviest", "pair_costs"),
    "heaviest first by another policy's costs (ii)": ("heaviest", "other_costs"),
}


def nbytes(value) -> int:
    return len(ray.cloudpickle.dumps(value))


def timed_test(pool, policy, settings, resources, workers) -> dict:
    oracle = Oracle(pool, workers=workers, num_cpus=0, resources=resources, start_timeout=120)
    try:
        oracle.test(policy, settings)  # warm-up: the workers fetch D and build their envs; it keys the order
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
        "pair_costs": list(pair_costs(result.results, replay_per_run(pool)).values()),  # in pool order
        "results_bytes": nbytes(result.results),
        "worker_seconds": result.worker_seconds,
    }


def projection(
    a: dict,
    loads: list[float],
    key: list[float] | None,
    pool_bytes: int,
    weights_bytes: int,
    pairs: int,
    scale: float,
    workers: int,
    dealing: str,
) -> dict:
    """A model of a test of ``scale`` times (a)'s pool on ``workers`` workers, one per core, from (a)'s costs:
    the work divides as the workers' ``loads`` do (the busiest worker decides; ``imbalance``), until a worker
    is down to its heaviest pair (at (a)'s seconds per load); the driver's gather grows with the pool, not
    the workers."""
    work = (a["seconds"] - a["gather_s"]) * scale  # one worker's compute for the whole pool
    longest = max(loads) * (a["seconds"] - a["gather_s"]) / sum(loads)
    skew = imbalance(loads, round(pairs * scale), workers, dealing, key)
    seconds = max(work / workers * skew, longest) + a["gather_s"] * scale
    return {
        "workers": workers,
        "pairs_per_worker": pairs * scale / workers,
        "pairs_per_s": pairs * scale / seconds,
        "speed_up": work / seconds,
        "imbalance": skew,
        "first_test_bytes": pool_bytes * scale * workers,
        "bytes_per_test": weights_bytes * workers + a["results_bytes"] * scale,
    }


def equal_chunks(pair_ids: list[int], workers: int) -> list[list[int]]:
    """The chunks ``Oracle`` dealt before they shrank: about ``workers * CHUNKS_PER_WORKER`` of equal size."""
    size = max(1, math.ceil(len(pair_ids) / (workers * CHUNKS_PER_WORKER)))
    return [pair_ids[i : i + size] for i in range(0, len(pair_ids), size)]


def imbalance(loads: list[float], pairs: int, workers: int, dealing: str, key: list[float] | None = None) -> float:
    """The busiest worker's load over the mean worker's, for ``pairs`` pairs: the measured pairs (``loads``,
    in pool order) themselves, or for more pairs a resample of them. ``dealing``: "fixed", ``workers`` fixed
    interleaved shards; else chunks, each to the worker that is free first: "before", ``equal_chunks`` in
    pool order; "pool", ``chunks`` in pool order; "heaviest", ``chunks`` of
    ``heaviest_first`` by ``key`` (per measured pair), as ``Oracle`` deals.
    ``workers`` / imbalance bounds the speed-up, however free the cores."""
    picks = list(range(len(loads))) if pairs == len(loads) else np.random.default_rng(0).choice(len(loads), pairs)
    load = [loads[i] for i in picks]
    if dealing == "fixed":
        busy = [sum(load[i::workers]) for i in range(workers)]
    else:
        ids = list(range(pairs))
        if dealing == "heaviest":
            ids = heaviest_first(ids, {j: key[i] for j, i in enumerate(picks)})
        busy = [0.0] * workers
        for chunk in equal_chunks(ids, workers) if dealing == "before" else chunks(ids, workers):
            busy[busy.index(min(busy))] += sum(load[i] for i in chunk)
    return max(busy) / (sum(busy) / workers)


def replay_weight(domain, pool, policy, settings) -> float:
    """The CPU time of a replayed restore step over an episode step's (its policy call's share with it), both
    measured here in one thread: every start state of ``pool`` restored once, then one test of ``policy``."""
    torch.set_num_threads(1)  # a policy module's work stays in this thread
    env, states = domain.make_env(), [*pool.s, *pool.s_relaxed]
    start = time.thread_time()
    for state in states:
        domain.restore(env, state, seed=0)
    per_replay = (time.thread_time() - start) / sum(map(domain.replay_steps, states))
    runner = LockstepRunner(domain, resolve(policy, env.observation_space, env.action_space), settings)
    start = time.thread_time()
    runner.test((i, a, b) for i, (a, b) in enumerate(zip(pool.s_relaxed, pool.s)))
    cpu = time.thread_time() - start
    per_episode = (cpu - runner.work.replay_steps * per_replay) / runner.work.episode_steps
    return per_replay / per_episode


def other_costs(pool, settings) -> list[int]:
    """Per pair, in pool order, what another policy costs: the lunar-lander config's PPO module with fresh
    weights (seeded, as ``oracle_speed.py --fresh-config`` builds it), tested once on one worker of node A."""
    from pifuzz_rllib.core.config import load_config
    from pifuzz_rllib.rllib.policy import policy_template

    torch.manual_seed(0)  # the same fresh weights in every run (drawn from torch's global RNG)
    fresh = policy_template(load_config("lunar-lander"), pool.domain)
    oracle = Oracle(pool, workers=1, num_cpus=0, resources={"A": 1}, start_timeout=120)
    try:
        results = oracle.test(fresh, settings).results
    finally:
        oracle.shutdown()
    return list(pair_costs(results, replay_per_run(pool)).values())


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
            other = other_costs(pool, settings)
        finally:
            ray.shutdown()
    weight = replay_weight(domain, pool, policy, settings)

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
    keys = {"replay": replay_per_run(pool), "pair_costs": a["pair_costs"], "other_costs": other}

    def loads_at(w: float) -> list[float]:
        """(a)'s loads with a replayed step weighed ``w`` episode steps."""
        return [s + w * (c - s) for s, c in zip(a["pair_steps"], a["pair_costs"])]

    loads = loads_at(weight)
    print(f"a replayed restore step takes {weight:.2f} x an episode step's CPU time (measured here): the loads")
    print(f"per pair: mean {statistics.mean(loads):.0f}, largest {max(loads):.0f}; the other policy's costs against")
    print(f"these: Pearson r {np.corrcoef(a['pair_costs'], other)[0, 1]:.2f}\n")
    print(f"Projection to {args.project_pairs} pairs (a model from (a)'s costs, one worker per core; not measured):\n")
    for how, (dealing, by) in DEALINGS.items():
        two = imbalance(loads, len(pool), 2, dealing, keys.get(by))
        print(f"2 workers, {how}, on this pool: the busier has {two:.3f} x the mean's load (bound {2 / two:.2f})")
    print()
    print(
        "| workers | dealing | pairs per worker | busiest worker / mean | pair-tests/s | speed-up | D moved once "
        "| per test |\n|---|---|---|---|---|---|---|---|"
    )
    projected = []
    for k in (8, 16, 64):
        for how, (dealing, by) in DEALINGS.items():
            q = projection(a, loads, keys.get(by), pool_bytes, weights, len(pool), scale, k, dealing)
            projected.append({**q, "dealing": how})
            print(
                f"| {k} | {how} | {q['pairs_per_worker']:.1f} | {q['imbalance']:.3f} | {q['pairs_per_s']:.1f} "
                f"| {q['speed_up']:.1f} | {q['first_test_bytes'] / 1e6:.1f} MB | {q['bytes_per_test'] / 1e6:.2f} MB |"
            )
    print("\n64 workers with a replayed step weighed 0 (episode steps only) or 1 episode step:")
    sensitivity = {}
    for w in (0.0, 1.0):
        row = {
            how: projection(a, loads_at(w), keys.get(by), pool_bytes, weights, len(pool), scale, 64, dealing)
            for how, (dealing, by) in DEALINGS.items()
        }
        sensitivity[w] = {how: q["speed_up"] for how, q in row.items()}
        print(f"  {w:g}: " + "; ".join(f"{how} {s:.1f}x" for how, s in sensitivity[w].items()))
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
        replay_weight=weight,
        other_costs=other,
        projection=projected,
        sensitivity_64=sensitivity,
    )


if __name__ == "__main__":
    main()
