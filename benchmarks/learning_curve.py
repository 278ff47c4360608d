"""How far a config's learner gets: RLlib alone (no tests, C empty), its greedy policy scored every K iterations.

    python benchmarks/learning_curve.py --config highway --iterations 200 --every 20 [--set KEY=VALUE ...]
    python benchmarks/learning_curve.py --config highway --constants

Each score is the greedy policy's mean return over ``--episodes`` episodes from ordinary resets, on the seeds
``pifuzz score --episodes E`` uses (``reset_seeds(config seed, E)``), with its standard error and the failures
among the episodes. ``--constants`` scores each constant action instead (for a discrete action space): the bar a
learned policy has to clear. ``--set`` overrides config keys (``train.envs_per_env_runner=16``).
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
import yaml
from provenance import write_json

from pifuzz_rllib.core.config import load_config
from pifuzz_rllib.core.oracle import LockstepRunner, OracleSettings, reset_seeds
from pifuzz_rllib.examples.heuristics import constant


def score(domain, policy, seed: int, episodes: int) -> tuple[float, float, int]:
    runner = LockstepRunner(domain, policy, OracleSettings(seed=seed, batch=max(2, min(64, episodes))))
    returns, outcomes, _ = runner.reset_returns(reset_seeds(seed, episodes))
    return float(np.mean(returns)), float(np.std(returns, ddof=1) / np.sqrt(len(returns))), outcomes.count("failure")


def constants(run, episodes: int) -> list[dict]:
    domain = run.domain.build()
    n = domain.make_env().action_space.n
    rows = []
    print("| action | return ± sem | failures |\n|---|---|---|")
    for a in range(n):
        mean, sem, failures = score(domain, constant(a), run.seed, episodes)
        print(f"| {a} | {mean:.2f} ± {sem:.2f} | {failures} of {episodes} |")
        rows.append({"action": a, "return": mean, "sem": sem, "failures": failures})
    return rows


def curve(run, iterations: int, every: int, episodes: int) -> list[dict]:
    import ray

    from pifuzz_rllib.rllib.algo_config import algorithm_config, register_training_env
    from pifuzz_rllib.rllib.policy import resolve, snapshot_from_algorithm

    ray.init(num_cpus=2, include_dashboard=False, object_store_memory=500 * 2**20)
    domain = run.domain.build()
    env = domain.make_env()
    algo = algorithm_config(run, register_training_env(domain, run.seed)).build_algo()
    rows, start = [], time.perf_counter()
    print("| iteration | env steps | wall s | greedy return ± sem | failures |\n|---|---|---|---|---|")
    try:
        for i in range(1, iterations + 1):
            result = algo.train()
            if i % every and i != iterations:
                continue
            policy = resolve(snapshot_from_algorithm(algo), env.observation_space, env.action_space, True, run.seed)
            mean, sem, failures = score(domain, policy, run.seed, episodes)
            steps = int(result["num_env_steps_sampled_lifetime"])
            wall = time.perf_counter() - start
            print(f"| {i} | {steps} | {wall:.0f} | {mean:.2f} ± {sem:.2f} | {failures} of {episodes} |", flush=True)
            rows.append({"iteration": i, "env_steps": steps, "seconds": wall, "return": mean, "sem": sem})
    finally:
        algo.stop()
        ray.shutdown()
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", required=True, help="a shipped config's name or a path")
    ap.add_argument("--iterations", type=int, default=100, help="training iterations")
    ap.add_argument("--every", type=int, default=10, help="score every K iterations (and after the last)")
    ap.add_argument("--episodes", type=int, default=30, help="episodes per score")
    ap.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE", help="config overrides (YAML values)")
    ap.add_argument("--constants", action="store_true", help="score each constant action instead of training")
    ap.add_argument("--json", help="also write the figures here")
    args = ap.parse_args()
    overrides = {k: yaml.safe_load(v) for k, v in (item.split("=", 1) for item in args.set)}
    run = load_config(args.config, **overrides)
    print(f"load average at start: {os.getloadavg()[0]:.2f}")
    rows = constants(run, args.episodes) if args.constants else curve(run, args.iterations, args.every, args.episodes)
    print(f"load average at end: {os.getloadavg()[0]:.2f}")
    write_json(args.json, config=args.config, overrides=overrides, rows=rows)


if __name__ == "__main__":
    main()
