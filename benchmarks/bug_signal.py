"""Do bug counts tell a good policy from a bad one? Each verdict, on one pool, for policies of known quality.

    python benchmarks/bug_signal.py --config configs/lunar-lander.yaml --pool POOL \
        [--heuristic pifuzz_rllib.examples.heuristics:lunar_lander] [--run RUN_DIR] [--json OUT]

Tests, with no early exit (every pair gets all N runs, so all three verdicts are exact):

- a do-nothing policy (always action 0) and a uniformly random one (seeded);
- ``--heuristic``: a hand-written controller (lunar-lander: Gymnasium's, about 270 from resets);
- ``--run``: every checkpoint of a ``pifuzz train`` run (best a standard run: its policies improve
  with training and nothing but training steers them).

For each policy it prints the expected reward (greedy, from ordinary resets), the share of those
episodes that succeeded, and the bug count under each verdict (``return``: the paper's; ``return_solved``;
``outcome``), with how many of those bugs are *doomed* pairs: the policy fails from s and from s' in every
run. Then the rank correlation (Spearman) between expected reward and bug count, per verdict, over the
checkpoints, and over all the tests of the run's own test log (which records every verdict).

A meaningful verdict gives few bugs to good policies and many to bad ones that are still able to solve
the pool's states; a verdict that flags doomed states gives every policy the same count.
Writes a JSON (with commit, machine and date) when ``--json`` is given.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np
import pandas as pd
from provenance import write_json

from pifuzz_rllib.core.config import load_config
from pifuzz_rllib.core.domains.base import FAILURE, TIMEOUT
from pifuzz_rllib.core.errors import PifuzzError
from pifuzz_rllib.core.oracle import VERDICTS, TestResult
from pifuzz_rllib.distributed.oracle_workers import Oracle
from pifuzz_rllib.distributed.session import start_ray
from pifuzz_rllib.examples.heuristics import constant
from pifuzz_rllib.io.pool import read_pool
from pifuzz_rllib.io.results import read_log


def uniform(n: int, seed: int):
    rng = np.random.default_rng(seed)

    def policy(obs):
        return rng.integers(n, size=len(obs))

    policy.batched = True
    return policy


@dataclasses.dataclass
class Row:
    policy: str
    expected_reward: float
    reset_success: float
    bugs: dict[str, int]
    doomed: dict[str, int]  # of those bugs: pairs failed from s and from s' in every run


def doomed(result: TestResult, verdict: str) -> int:
    failed = {FAILURE, TIMEOUT}
    return sum(
        1
        for r in result.results
        if r.verdicts[verdict] and set(r.outcomes) <= failed and set(r.outcomes_relaxed) <= failed
    )


def row(name: str, result: TestResult) -> Row:
    return Row(
        name,
        result.expected_reward,
        result.reset_success,
        {v: len(result.bugs_by(v)) for v in VERDICTS},
        {v: doomed(result, v) for v in VERDICTS},
    )


def spearman(x, y) -> float:
    """Spearman's rank correlation (NaN when either side is constant)."""
    return float(pd.Series(list(x)).corr(pd.Series(list(y)), method="spearman"))


def table(rows: list[Row]) -> str:
    head = "| policy | expected reward | success | " + " | ".join(f"{v} bugs (doomed)" for v in VERDICTS) + " |"
    lines = [head, "|" + "---|" * (3 + len(VERDICTS))]
    for r in rows:
        cells = " | ".join(f"{r.bugs[v]} ({r.doomed[v]})" for v in VERDICTS)
        lines.append(f"| {r.policy} | {r.expected_reward:.2f} | {r.reset_success:.0%} | {cells} |")
    return "\n".join(lines)


def correlation_line(label: str, rewards, counts: dict[str, list[int]]) -> str:
    cells = ", ".join(f"{v} {spearman(rewards, counts[v]):+.2f}" for v in VERDICTS)
    return f"Spearman (expected reward, bugs) over {label}: {cells}"


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--config", required=True, help="the domain's run config (its oracle section: N, reset episodes)")
    p.add_argument("--pool", required=True)
    p.add_argument("--heuristic", help="a hand-written policy, MODULE:FUNCTION")
    p.add_argument("--run", help="a pifuzz train run folder: its checkpoints are tested, its test log correlated")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--reset-episodes", type=int, help="episodes from resets per policy (default: the config's)")
    p.add_argument("--json", help="write the rows and correlations here")
    args = p.parse_args(argv)

    from pifuzz_rllib.cli.common import policy_source as _policy_source

    config = load_config(args.config)
    domain = config.domain.build()
    pool = read_pool(args.pool, expect=domain)
    env = domain.make_env()
    settings = config.oracle.model_copy(update={"early_exit": False}).settings(config.seed)
    episodes = args.reset_episodes if args.reset_episodes is not None else config.oracle.reset_episodes
    policies = [("do nothing", constant(0)), ("random", uniform(int(env.action_space.n), config.seed))]
    if args.heuristic:
        policies.append((args.heuristic.rpartition(":")[2], _policy_source(args.heuristic, env)))
    checkpoints = sorted((Path(args.run) / "checkpoints").glob("iteration_*")) if args.run else []
    policies += [(f"{Path(args.run).name} {c.name}", _policy_source(str(c), env)) for c in checkpoints]

    start_ray(None)
    oracle = Oracle(pool, workers=args.workers)
    rows = []
    try:
        for name, source in policies:
            result = oracle.test(source, settings, episodes, name=name)
            rows.append(row(name, result))
            print(f"{name}: {rows[-1].bugs} in {result.seconds:.0f} s", file=sys.stderr)
    finally:
        oracle.shutdown()

    print(
        f"{domain.name}, {len(pool)} pairs ({args.pool}), N = {settings.runs}, no early exit, "
        f"{episodes} episodes from resets per policy\n"
    )
    print(table(rows))
    correlations = {}
    trained = [r for r in rows if r.policy.startswith(f"{Path(args.run).name} ")] if args.run else []
    if len(trained) >= 3:
        counts = {v: [r.bugs[v] for r in trained] for v in VERDICTS}
        rewards = [r.expected_reward for r in trained]
        print("\n" + correlation_line(f"the {len(trained)} checkpoints", rewards, counts))
        correlations["checkpoints"] = {v: spearman(rewards, counts[v]) for v in VERDICTS}
    if args.run:
        log = read_log(Path(args.run) / "test-log.parquet", domain)
        counts = {v: [len(t.bug_pair_ids_by_verdict[v]) for t in log] for v in VERDICTS}
        rewards = [t.expected_reward for t in log]
        print(correlation_line(f"the run's {len(log)} tests (its own test log, early exit)", rewards, counts))
        correlations["test_log"] = {v: spearman(rewards, counts[v]) for v in VERDICTS}
    write_json(
        args.json,
        domain=domain.name,
        pool=args.pool,
        pairs=len(pool),
        runs=settings.runs,
        reset_episodes=episodes,
        rows=[dataclasses.asdict(r) for r in rows],
        correlations=correlations,
    )


if __name__ == "__main__":
    try:
        main()
    except PifuzzError as e:
        sys.exit(f"bug_signal: {e}")
