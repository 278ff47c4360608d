"""Oracle speed on lunar-lander, side by side in one run.

    python benchmarks/oracle_speed.py [--pool lunar-200.parquet] [--pairs 200] [--runs 5]
        [--policy pifuzz_rllib.examples.heuristics:lunar_lander]

Policy: an RLlib PPO RLModule of the default size (MLP 256x256), greedy,
trained for 40 iterations of 4000 steps (about 2 minutes here; return about
200), or loaded with ``--checkpoint``, or a plain callable (``--policy
MODULE:FUNCTION``, e.g. Gymnasium's lunar-lander heuristic). An untrained policy crashes within a
few steps, so its episodes are shorter than the replay that restores their
start state, and it measures the restore, not the oracle. Measured on the
same pool and machine, one after the other:

(a) a plain sequential oracle, as π-fuzz does it: one episode at a time, one
    forward pass per step, all N runs of every pair;
(b) this oracle (batched lockstep episodes, early exit) on 1 Ray worker;
(c) the same on 2 Ray workers;
(d) raw env steps per second with random actions and no policy: the ceiling;
(e) the time of one policy call on 16 observations; (f) for an RLlib policy, RLlib's
    ``forward_inference`` against the ``_forward_inference`` the policy calls, alternated in one process.

It prints the ratios (b)/(a), (c)/(b), the longest worker's time against the
mean worker's in (c) (where the code records it), and the oracle's env steps per second
against (d), and checks that (a), (b) and (c) give the same verdicts. (b)
and (c) are timed on their second test, with warm workers, as in training,
where the workers and their envs persist from test to test. To compare two
commits side by side, run this script from one checkout with ``PYTHONPATH``
set to each in turn, interleaved (the script only uses what both have).
Without ``--pool`` it first fuzzes a pool of ``--pairs`` pairs (a few minutes).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
from provenance import write_json
from ray.rllib.algorithms.ppo import PPOConfig
from ray.rllib.core.columns import Columns
from ray.tune.registry import register_env

from pifuzz_rllib.core import domains
from pifuzz_rllib.core.config import load_config
from pifuzz_rllib.core.oracle import OracleSettings, is_bug, run_seed
from pifuzz_rllib.distributed.fuzz_workers import fuzz_on_workers
from pifuzz_rllib.distributed.oracle_workers import Oracle
from pifuzz_rllib.distributed.session import start_ray
from pifuzz_rllib.io.pool import read_pool, write_pool
from pifuzz_rllib.rllib.policy import (
    PolicySnapshot,
    _build_module,
    load_checkpoint,
    policy_template,
    resolve,
    snapshot_from_algorithm,
)

CONFIGS = Path(__file__).resolve().parent.parent / "configs"


def trained_ppo_snapshot(domain, iterations: int = 40):
    """PPO with RLlib's default model on lunar-lander, trained briefly; its weights."""
    register_env("bench-lunar", lambda cfg: domain.make_env())
    algo = (
        PPOConfig()
        .environment("bench-lunar")
        .env_runners(num_env_runners=1, num_envs_per_env_runner=4)
        .training(
            train_batch_size_per_learner=4000,
            minibatch_size=128,
            num_epochs=6,
            lr=3e-4,
            gamma=0.99,
            lambda_=0.98,
            entropy_coeff=0.01,
        )
        .build_algo()
    )
    for _ in range(iterations):
        result = algo.train()
    print(f"trained PPO: return {result['env_runners']['episode_return_mean']:.0f} after {iterations} iterations")
    snapshot = snapshot_from_algorithm(algo)
    algo.stop()
    return snapshot


def sequential_oracle(domain, pool, policy, settings: OracleSettings) -> tuple[list[bool], int]:
    """(a): one episode at a time, one forward per step, all N runs (no early exit)."""
    env = domain.make_env()
    verdicts, steps = [], 0
    for pid in range(len(pool)):
        returns = {False: [], True: []}
        for run in range(settings.runs):
            seed = run_seed(settings.seed, pid, run)
            for relaxed in (False, True):
                obs = domain.restore(env, pool.s_relaxed[pid] if relaxed else pool.s[pid], seed=seed)
                total, done = 0.0, False
                while not done:
                    action = policy(np.asarray(obs, dtype=np.float32)[None])[0]
                    obs, r, term, trunc, _ = env.step(action)
                    total += float(r)
                    steps += 1
                    done = term or trunc
                returns[relaxed].append(total)
        verdicts.append(is_bug(returns[True], returns[False]))
    return verdicts, steps


def raw_steps_per_second(domain, seconds: float = 10.0) -> float:
    """(d): env steps per second with random actions, no policy, one core."""
    env = domain.make_env()
    env.reset(seed=0)
    space = env.action_space
    space.seed(0)
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        _, _, term, trunc, _ = env.step(space.sample())
        steps += 1
        if term or trunc:
            env.reset()
    return steps / (time.perf_counter() - start)


def policy_call_us(policy, obs, seconds: float = 3.0) -> float:
    """(e): microseconds per call of ``policy`` on the batch ``obs``."""
    obs = np.asarray(obs, dtype=np.float32)
    policy(obs)
    calls, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        policy(obs)
        calls += 1
    return 1e6 * (time.perf_counter() - start) / calls


def forward_paths_us(snapshot, obs, rounds: int = 5, seconds: float = 1.0) -> tuple[float, float]:
    """(f): microseconds per call of an RLModule's ``forward_inference`` (which sets eval mode on every
    submodule first) and of its ``_forward_inference`` (what the policy calls), alternated, in this process."""
    module = _build_module(snapshot)
    batch = {Columns.OBS: torch.from_numpy(np.asarray(obs, dtype=np.float32))}
    paths = (module.forward_inference, module._forward_inference)
    assert all(torch.equal(next(iter(f(batch).values())), next(iter(paths[0](batch).values()))) for f in paths)
    totals = [0.0, 0.0]
    for _ in range(rounds):
        for i, f in enumerate(paths):
            with torch.no_grad():
                totals[i] += policy_call_us(lambda _, f=f: f(batch), obs, seconds)
    return totals[0] / rounds, totals[1] / rounds


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--pool", help="a lunar-lander pool (default: fuzz one)")
    p.add_argument("--pairs", type=int, default=200)
    p.add_argument("--runs", type=int, default=5)
    p.add_argument("--checkpoint", help="an RLlib lunar-lander checkpoint (default: train PPO briefly)")
    p.add_argument("--policy", help="MODULE:FUNCTION, a plain callable obs -> action, instead of PPO")
    p.add_argument(
        "--fresh-config",
        help="instead of PPO: this config's RLlib module with fresh weights (no training; it crashes early, so "
        "it measures the restores and the policy calls more than the episodes)",
    )
    p.add_argument("--json", help="also write the results, with commit, machine and date, to this file")
    args = p.parse_args()

    start_ray(num_cpus=2)
    domain = domains.get("lunar-lander")
    if args.pool:
        pool = read_pool(args.pool, expect=domain)
    else:
        config = load_config(CONFIGS / "lunar-lander.yaml", **{"fuzz.pairs": args.pairs})
        pool = fuzz_on_workers(domain, config.fuzz, config.seed, workers=2)
        path = Path(tempfile.gettempdir()) / f"lunar-{args.pairs}.parquet"
        write_pool(path, pool)
        print(f"fuzzed {len(pool)} pairs -> {path}")
    settings = OracleSettings(runs=args.runs, seed=0)
    env = domain.make_env()
    if args.policy:
        source = args.policy
    elif args.fresh_config:
        torch.manual_seed(0)  # the same fresh weights in every run (they are drawn from torch's global RNG)
        source = policy_template(load_config(args.fresh_config), domain)
    elif args.checkpoint:
        source = load_checkpoint(args.checkpoint, env.observation_space, env.action_space)
    else:
        source = trained_ppo_snapshot(domain)

    torch.set_num_threads(1)
    policy = resolve(source, env.observation_space, env.action_space)
    start = time.perf_counter()
    verdicts_a, steps_a = sequential_oracle(domain, pool, policy, settings)
    t_a = time.perf_counter() - start

    timed, timed_runs, spread = {}, {}, None
    for k in (1, 2):
        oracle = Oracle(pool, workers=k)
        oracle.test(source, settings)  # warm-up: workers build their envs and policy once
        result = oracle.test(source, settings)
        timed[k] = (result.seconds, result.env_steps, [r.bug for r in result.results])
        timed_runs[k] = [r.runs for r in result.results]
        worker_seconds = getattr(result, "worker_seconds", None)  # recorded since pairs are dealt as tests run
        if k == 2 and worker_seconds:
            spread = max(worker_seconds) / (sum(worker_seconds) / len(worker_seconds))
        oracle.shutdown()
    raw = raw_steps_per_second(domain)
    call_us = policy_call_us(policy, pool.obs[:16])
    paths_us = forward_paths_us(source, pool.obs[:16]) if isinstance(source, PolicySnapshot) else None

    (t_b, steps_b, verdicts_b), (t_c, _, verdicts_c) = timed[1], timed[2]
    runs_b = timed_runs[1]
    replayed = sum(
        runs * (len(pool.s[pid]["actions"]) + len(pool.s_relaxed[pid]["actions"])) for pid, runs in enumerate(runs_b)
    )
    print("| measure | value |\n|---|---|")
    print(f"| (a) sequential, all N runs | {t_a:.1f} s, {steps_a / t_a:.0f} env steps/s |")
    print(f"| (b) batched + early exit, 1 worker | {t_b:.1f} s, {steps_b / t_b:.0f} env steps/s |")
    print(f"| (c) batched + early exit, 2 workers | {t_c:.1f} s |")
    print(f"| (d) raw env, random actions, 1 core | {raw:.0f} env steps/s |")
    print(f"| (e) one policy call on 16 observations, in this process | {call_us:.0f} µs |")
    if paths_us is not None:
        forward, direct = paths_us
        print(f"| (f) forward_inference / _forward_inference, 16 observations | {forward:.0f} / {direct:.0f} µs |")
    print(f"| (b)/(a) speed-up | {t_a / t_b:.2f} |")
    print(f"| (c)/(b) speed-up | {t_b / t_c:.2f} |")
    if spread is not None:
        print(f"| (c) longest worker / mean worker | {spread:.3f} |")
    print(f"| (b) env steps/s against (d) | {100 * steps_b / t_b / raw:.0f}% |")
    print(
        f"| (b) steps replayed to restore start states | {replayed} (episodes: {steps_b}); "
        f"with them, {100 * (steps_b + replayed) / t_b / raw:.0f}% of (d) |"
    )
    print(
        f"| verdicts identical (a) = (b) = (c) | {verdicts_a == verdicts_b == verdicts_c} "
        f"({sum(verdicts_b)} bugs of {len(pool)}) |"
    )
    write_json(
        args.json,
        pool=args.pool,
        pairs=len(pool),
        runs=args.runs,
        sequential_s=t_a,
        one_worker_s=t_b,
        two_workers_s=t_c,
        raw_steps_per_s=raw,
        episode_steps=steps_b,
        replayed_steps=replayed,
        identical=verdicts_a == verdicts_b == verdicts_c,
        policy=args.policy or args.checkpoint or args.fresh_config or "PPO trained here",
        policy_call_us=call_us,
        forward_paths_us=paths_us,
        two_workers_longest_over_mean=spread,
    )


if __name__ == "__main__":
    main()
