"""Where a training run's time goes: CPU seconds per kind of process, and what each of its tests cost.

    python benchmarks/run_profile.py --config dynamic-obstacles --pool dyn.parquet --iterations 12 \
        --test-frequency 0.25 --json out.json

Runs ``pifuzz train`` (``GuidedTraining``, standard mode unless ``--mode``) in this process on a local Ray, and
reads every process's CPU time (user + system, psutil) when training starts and when it ends:

- the driver, which holds RLlib's local learner (``num_learners=0``): its CPU during ``algo.train()`` (the
  learner's updates and RLlib's coordination of the env runners) and the rest (pifuzz's own bookkeeping:
  submitting and collecting tests, logs, checkpoints);
- the env runners, the oracle workers, and Ray's own processes (GCS, raylet, agents, idle workers);
- the whole machine, so that what other processes took meanwhile is known too.

Per test: the longest worker's wall time, the oracle workers' CPU time in their test calls, the oracle's env steps
split into episode steps and steps replayed to restore start states, restores, policy calls and their mean batch
(``oracle.Work``). ``--oracle-profile`` then tests the final policy once more in this process under
cProfile (one ``LockstepRunner``, one core) and splits its time into env steps, restores, policy calls, the
observations' copies and the rest of the lockstep loop.
"""

from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import tempfile
import time
from pathlib import Path

import numpy as np
import psutil
import ray
import torch
from provenance import write_json

from pifuzz_rllib.core.config import load_config
from pifuzz_rllib.core.oracle import LockstepRunner
from pifuzz_rllib.distributed.session import start_ray
from pifuzz_rllib.rllib.policy import build_policy, snapshot_from_algorithm
from pifuzz_rllib.training import GuidedTraining


def cpu_seconds(pids) -> dict[int, float]:
    """User + system CPU seconds of each live process in ``pids``."""
    out = {}
    for pid in pids:
        try:
            t = psutil.Process(pid).cpu_times()
        except psutil.NoSuchProcess:
            continue
        out[pid] = t.user + t.system
    return out


def machine_busy() -> float:
    """CPU seconds the whole machine has been busy (all cores, every process)."""
    t = psutil.cpu_times()
    return t.user + t.nice + t.system + t.irq + t.softirq + getattr(t, "steal", 0.0)


def ray_processes() -> list[int]:
    """The driver's descendants: every process of the local Ray it started."""
    return [p.pid for p in psutil.Process().children(recursive=True)]


def profile_test(run: GuidedTraining, snapshot) -> dict[str, float]:
    """One test of ``snapshot`` on the run's pool by one ``LockstepRunner`` in this process, under cProfile: its
    seconds split by where they went (cumulative times; the loop is what is left)."""
    torch.set_num_threads(1)
    domain, pool = run.domain, run.pool
    env = domain.make_env()
    policy = build_policy(snapshot, env.action_space, run.settings.greedy, run.settings.seed)
    runner = LockstepRunner(domain, policy, run.settings)
    pairs = [(i, pool.s_relaxed[i], pool.s[i]) for i in range(len(pool))]
    runner.test(pairs)  # warm: the envs are built
    runner.work = type(runner.work)()
    profiler = cProfile.Profile()
    start = time.perf_counter()
    profiler.enable()
    runner.test(pairs)
    profiler.disable()
    total = time.perf_counter() - start
    stats = pstats.Stats(profiler).stats

    def cum(match) -> float:
        return sum(v[3] for k, v in stats.items() if match(k))

    def code(f):
        c = f.__code__
        return lambda k: k == (c.co_filename, c.co_firstlineno, c.co_name)

    parts = {
        "env steps": cum(code(type(env).step)),
        "restores (reset + replay)": cum(code(type(domain).restore)),
        "policy calls": cum(code(policy)),
        "checks of the actions": cum(code(type(runner)._act)) - cum(code(policy)),
        "observation copies (np.stack)": cum(lambda k: k[2] == "stack" and "shape_base" in k[0]),
    }
    parts["lockstep loop, the rest"] = total - sum(parts.values())
    work = runner.work
    return {
        "seconds": total,
        **parts,
        "episode_steps": work.episode_steps,
        "replay_steps": work.replay_steps,
        "policy_calls": work.policy_calls,
        "mean_batch": work.mean_batch,
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--config", required=True, help="a shipped config's name or a path")
    p.add_argument("--pool", required=True)
    p.add_argument("--iterations", type=int, required=True, help="L")
    p.add_argument("--test-frequency", type=float, help="f (default: the config's)")
    p.add_argument("--mode", default="standard", choices=("standard", "guided"))
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--oracle-profile", action="store_true", help="also profile one test in this process")
    p.add_argument("--json", help="also write the results, with commit, machine and date, to this file")
    args = p.parse_args()
    overrides = {"train.iterations": args.iterations, "train.checkpoint_every": args.iterations, "seed": args.seed}
    if args.test_frequency is not None:
        overrides["train.test_frequency"] = args.test_frequency
    config = load_config(args.config, **overrides)
    start_ray()

    with tempfile.TemporaryDirectory() as out:
        run = GuidedTraining(config, args.mode, Path(out), args.pool)
        try:
            pending, learner_cpu = [], [0.0]
            submit, train = run.oracle.submit, run.algo.train
            me = psutil.Process()

            def submit_and_keep(*a, **kw):
                pending.append(submit(*a, **kw))
                return pending[-1]

            def timed_train():
                before = sum(me.cpu_times()[:2])
                result = train()
                learner_cpu[0] += sum(me.cpu_times()[:2]) - before
                return result

            run.oracle.submit, run.algo.train = submit_and_keep, timed_train
            runners = set(run.algo.env_runner_group.foreach_env_runner(lambda _: os.getpid(), local_env_runner=False))
            oracle_pids = set(ray.get([w.pid.remote() for w in run.oracle.workers]))
            pids = [os.getpid(), *ray_processes()]
            before, busy = cpu_seconds(pids), machine_busy()
            start = time.perf_counter()
            run.train()
            wall = time.perf_counter() - start
            pids = set(pids) | set(ray_processes())
            oracle_pids |= set(ray.get([w.pid.remote() for w in run.oracle.workers]))  # replacements too
            runners |= set(run.algo.env_runner_group.foreach_env_runner(lambda _: os.getpid(), local_env_runner=False))
            after, busy = cpu_seconds(pids), machine_busy() - busy
            results = [t.result() for t in pending]
            profiled = profile_test(run, snapshot_from_algorithm(run.algo)) if args.oracle_profile else None
        finally:
            run.stop()

    used = {pid: after[pid] - before.get(pid, 0.0) for pid in after}
    driver = used.pop(os.getpid())
    cpu = {
        "learner (driver, in algo.train)": learner_cpu[0],
        "driver, the rest": driver - learner_cpu[0],
        "env runners": sum(v for k, v in used.items() if k in runners),
        "oracle workers": sum(v for k, v in used.items() if k in oracle_pids),
        "Ray's own processes": sum(v for k, v in used.items() if k not in runners | oracle_pids),
    }
    cpu["all of this run"] = sum(cpu.values())
    cpu["other processes on the machine"] = busy - cpu["all of this run"]
    print(f"{args.config}, {args.mode}, L = {args.iterations}, {len(results)} tests, wall {wall:.1f} s\n")
    print("| process | CPU s | share of the run |\n|---|---:|---:|")
    for k, v in cpu.items():
        share = f"{100 * v / cpu['all of this run']:.0f}%" if k != "other processes on the machine" else ""
        print(f"| {k} | {v:.1f} | {share} |")
    tests = [
        {
            "worker_wall_s": max(r.worker_seconds),
            "worker_cpu_s": r.cpu_seconds,
            "episode_steps": r.work.episode_steps,
            "replay_steps": r.work.replay_steps,
            "restores": r.work.restores,
            "policy_calls": r.work.policy_calls,
            "mean_batch": r.work.mean_batch,
        }
        for r in results
    ]
    print(
        "\n| test | longest worker s | worker CPU s | episode steps | replay steps |"
        " restores | policy calls | mean batch | env steps / worker CPU s |\n"
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|"
    )
    for i, t in enumerate(tests):
        rate = (t["episode_steps"] + t["replay_steps"]) / t["worker_cpu_s"]
        print(
            f"| {i} | {t['worker_wall_s']:.1f} | {t['worker_cpu_s']:.1f} | {t['episode_steps']} | "
            f"{t['replay_steps']} | "
            f"{t['restores']} | {t['policy_calls']} | {t['mean_batch']:.1f} | {rate:.0f} |"
        )
    if profiled:
        print(f"\none test in this process under cProfile: {profiled['seconds']:.1f} s\n")
        print("| part | s | share |\n|---|---:|---:|")
        for k in list(profiled)[1:7]:
            print(f"| {k} | {profiled[k]:.2f} | {100 * profiled[k] / profiled['seconds']:.0f}% |")
    write_json(
        args.json,
        config=args.config,
        pool=args.pool,
        mode=args.mode,
        iterations=args.iterations,
        wall_s=wall,
        cpu_s=cpu,
        tests=tests,
        oracle_profile=profiled,
        mean_env_steps=float(np.mean([t["episode_steps"] for t in tests])) if tests else None,
    )


if __name__ == "__main__":
    main()
