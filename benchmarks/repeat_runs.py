"""One run per pair where a greedy policy's runs repeat, against all N runs, side by side in one run.

    python benchmarks/repeat_runs.py --pool results/highway/pool.parquet \
        --policy results/highway/standard-seed0 [--pairs 200] [--runs 5] [--rounds 2] [--json out.json]

For a domain whose dynamics draw no random numbers after a restore (goto-object, bipedal, highway), the
oracle runs each pair of a greedy policy once (``Domain.random_after_restore = False``). This script tests
the first ``--pairs`` pairs of the pool with the policy twice per round on one worker, in this process:

(a) the domain as it is: one run per pair;
(b) the same domain taken for one with random dynamics: every bug confirmed by all N runs.

It prints runs, env steps and seconds of each, the ratios (b)/(a), and whether the verdicts are the same
(they must be: the N runs of (b) repeat one episode). Rounds alternate (a) and (b), so that the load of a
shared machine falls on both.
"""

from __future__ import annotations

import argparse
import time

from provenance import write_json

from pifuzz_rllib.cli.common import policy_source
from pifuzz_rllib.core.oracle import LockstepRunner, OracleSettings
from pifuzz_rllib.io.pool import read_pool
from pifuzz_rllib.rllib.policy import resolve


def all_runs(domain):
    """``domain`` as a domain whose runs differ by their seed: the oracle then does every run of a bug."""
    cls = type(f"{type(domain).__name__}AllRuns", (type(domain),), {"random_after_restore": True})
    return cls(**domain.options())


def timed(domain, policy, settings, pairs) -> dict:
    start = time.perf_counter()
    results = LockstepRunner(domain, policy, settings).test(pairs)
    seconds = time.perf_counter() - start
    return {
        "seconds": seconds,
        "runs": sum(r.runs for r in results),
        "env_steps": sum(r.env_steps for r in results),
        "bugs": sum(r.bug for r in results),
        "verdicts": [r.verdicts for r in results],
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--pool", required=True)
    p.add_argument("--policy", required=True, help="a pifuzz train run or checkpoint folder, or MODULE:FUNCTION")
    p.add_argument("--pairs", type=int, default=200, help="the first K pairs of the pool")
    p.add_argument("--runs", type=int, default=5, help="N")
    p.add_argument("--batch", type=int, default=64)
    p.add_argument("--rounds", type=int, default=2)
    p.add_argument("--json", help="write the figures here")
    args = p.parse_args()

    pool = read_pool(args.pool)
    domain, env = pool.domain, pool.domain.make_env()
    if domain.random_after_restore:
        raise SystemExit(
            f"repeat_runs: {domain.name}'s dynamics draw random numbers after a restore: nothing to compare"
        )
    policy = resolve(policy_source(args.policy, env, False), env.observation_space, env.action_space, True, 0)
    pairs = [(i, pool.s_relaxed[i], pool.s[i]) for i in range(min(args.pairs, len(pool)))]
    settings = OracleSettings(runs=args.runs, batch=args.batch)
    rounds = []
    for k in range(args.rounds):
        a = timed(domain, policy, settings, pairs)
        b = timed(all_runs(domain), policy, settings, pairs)
        same = a.pop("verdicts") == b.pop("verdicts")
        rounds.append({"one_run": a, "all_runs": b, "same_verdicts": same})
        print(
            f"round {k + 1}: (a) one run: {a['runs']} runs, {a['env_steps']} env steps, {a['seconds']:.1f} s; "
            f"(b) all N runs: {b['runs']} runs, {b['env_steps']} env steps, {b['seconds']:.1f} s; "
            f"(b)/(a): runs {b['runs'] / a['runs']:.2f}, env steps {b['env_steps'] / a['env_steps']:.2f}, "
            f"seconds {b['seconds'] / a['seconds']:.2f}; bugs {a['bugs']} and {b['bugs']}; "
            f"verdicts {'the same' if same else 'DIFFER'}"
        )
    write_json(args.json, pool=args.pool, policy=args.policy, pairs=len(pairs), runs=args.runs, rounds=rounds)


if __name__ == "__main__":
    main()
