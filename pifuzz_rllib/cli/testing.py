"""``pifuzz test``: test a policy on a pool with the oracle."""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

from pifuzz_rllib.cli.common import (
    FLAGS,
    TRUST_HELP,
    add_domain_option,
    output_file,
    output_folder,
    policy_source,
    set_options,
)


def _test(args: argparse.Namespace) -> None:
    from tqdm import tqdm

    from pifuzz_rllib.core import domains
    from pifuzz_rllib.core.config import domain_config, load_config
    from pifuzz_rllib.core.oracle import probe_policy
    from pifuzz_rllib.core.policies import batched
    from pifuzz_rllib.distributed.oracle_workers import Oracle, TestIncomplete
    from pifuzz_rllib.distributed.session import start_ray
    from pifuzz_rllib.io.pool import read_pool

    output_file(args.out, args.force)
    if args.report:
        output_folder(args.report)
    given = {
        "oracle.runs": args.runs,
        "oracle.batch": args.batch,
        "oracle.discount": args.discount,
        "oracle.workers": args.workers,
        "oracle.reset_episodes": args.reset_episodes,
        "oracle.verdict": args.verdict,
        "seed": args.seed,
    }
    given.update({"oracle.greedy": False} if args.stochastic else {})
    given.update({"oracle.early_exit": False} if args.no_early_exit else {})
    given = set_options(given)
    if args.config:  # the user's config: the pool must be of its domain
        config = load_config(args.config, FLAGS, **given)
        pool = read_pool(args.pool, expect=config.domain.build())
    else:
        pool = read_pool(args.pool)
        spec = domains.import_spec(pool.domain)
        if spec is None:  # the oracle section of the shipped config of the pool's domain (whatever its options)
            config = load_config(pool.domain.name, FLAGS, **given)
        else:  # a plugin (named by --domain): the oracle's defaults, the pool's domain options and fuzz settings
            config = domain_config(spec, pool.domain.options(), pool.fuzz.get("settings"), FLAGS, **given)
    oracle_config = config.oracle
    settings = oracle_config.settings(config.seed)
    env = pool.domain.make_env()
    source = policy_source(args.policy, env, args.trust_pickled_checkpoint)
    if callable(source):  # a checkpoint's module was checked against the pool's spaces when it was read
        probe_policy(batched(source), pool.obs[:64], env.action_space, f"policy {args.policy}", pool.domain.name)
    start_ray(args.address)
    oracle = Oracle.from_config(pool, oracle_config)
    try:
        with tqdm(total=len(pool), desc=f"test {pool.domain.name}", unit="pair", disable=args.quiet) as bar:
            pending = oracle.submit(
                source, settings, oracle_config.reset_episodes, name=f"policy {args.policy}", progress=True
            )
            try:
                result, incomplete = pending.result(progress=lambda n: bar.update(n - bar.n)), None
            except TestIncomplete as e:  # workers lost beyond the test's budget: keep what was tested
                result, incomplete = e.partial, e
    finally:  # the workers hold CPUs of a Ray that may outlive this command (a cluster, or a caller's own)
        workers = len(oracle.workers)
        oracle.shutdown()
    _write_test_results(args, pool, workers, settings, result, incomplete)
    if incomplete is not None:
        raise incomplete.with_output(args.out)
    if args.report:
        from pifuzz_rllib.render import write_report
        from pifuzz_rllib.rllib.policy import resolve

        policy = resolve(source, env.observation_space, env.action_space, settings.greedy, settings.seed)
        report = write_report(Path(args.report), result, pool, policy, settings, f"policy {args.policy}")
        print(f"report -> {report}", file=sys.stderr)
    summary = _summary_of(result)
    expected = f", expected reward {result.expected_reward:.2f}" if result.reset_returns else ""
    print(
        f"{summary['pairs']} pairs, {summary['bugs']} bugs ({settings.verdict} verdict), {result.runs} runs, "
        f"{result.env_steps} env steps in {result.seconds:.1f} s ({result.env_steps / result.seconds:.0f} env "
        f"steps/s){expected} -> {args.out}"
    )
    print("bugs by verdict: " + ", ".join(f"{v} {n}" for v, n in summary["bugs_by_verdict"].items()))
    for side, label in (("s", "runs from s"), ("s_relaxed", "runs from s'"), ("reset", "episodes from resets")):
        counts = summary["outcomes"][side]
        if sum(counts.values()):
            print(f"{label}: " + ", ".join(f"{n} {o}" for o, n in counts.items()))


def _summary_of(result) -> dict:
    from pifuzz_rllib.core.oracle import VERDICTS

    return {
        "pairs": len(result.results),
        "bugs": len(result.bugs),
        "runs": result.runs,
        "env_steps": result.env_steps,
        "seconds": result.seconds,
        "expected_reward": result.expected_reward,
        "bugs_by_verdict": {v: len(result.bugs_by(v)) for v in VERDICTS},
        "outcomes": result.outcome_counts(),
    }


def _write_test_results(args, pool, workers: int, settings, result, incomplete) -> None:
    """The results file of ``pifuzz test``: every pair tested (all of D, or those tested before the workers were
    lost: the header's ``untested_pairs`` lists the others)."""
    from pifuzz_rllib.io.results import write_results

    summary = _summary_of(result)
    if incomplete is not None:
        summary["untested_pairs"] = incomplete.untested
    info = {
        "policy": args.policy,
        "pool": str(args.pool),
        "workers": workers,
        "worker_nodes": result.worker_nodes,
        "shards_moved": result.shards_moved,
        "settings": dataclasses.asdict(settings),
        "summary": summary,
    }
    write_results(args.out, result, pool.domain, info)


def add_parsers(sub) -> None:
    """``test``."""
    t = sub.add_parser("test", help="test a policy on a pool with the oracle")
    t.add_argument("--pool", required=True, help="a pool Parquet file (pifuzz fuzz)")
    t.add_argument(
        "--policy",
        required=True,
        help="a pifuzz train checkpoint folder, an RLlib checkpoint folder (with --trust-pickled-checkpoint), "
        "or MODULE:FUNCTION (obs -> action)",
    )
    t.add_argument(
        "--config",
        help="run config whose oracle section gives the defaults (default: the shipped config of the pool's domain)",
    )
    t.add_argument("--runs", type=int, help="N: paired runs from s and s' per pair (oracle.runs)")
    t.add_argument(
        "--workers", type=int, help="oracle workers (oracle.workers; default: as many as the free CPUs hold)"
    )
    t.add_argument("--seed", type=int, help="seeds the runs (seed)")
    t.add_argument("--discount", type=float, help="γ of the return (oracle.discount; 1: undiscounted)")
    t.add_argument("--stochastic", action="store_true", help="sample actions instead of the greedy action")
    t.add_argument("--no-early-exit", action="store_true", help="do all N runs of every pair")
    t.add_argument(
        "--verdict",
        choices=["return", "return_solved", "outcome"],
        help="the verdict that counts (oracle.verdict): the paper's return comparison, that with the run "
        "from s solved, or π-fuzz's success-versus-failure",
    )
    t.add_argument("--batch", type=int, help="live episodes per worker (oracle.batch)")
    t.add_argument("--reset-episodes", type=int, help="episodes from resets for the expected reward")
    t.add_argument("--address", help="Ray cluster to join (default: a local Ray)")
    t.add_argument(
        "--out", required=True, help="output Parquet file, one row per pair (refused if it exists, unless --force)"
    )
    t.add_argument("--force", action="store_true", help="replace an existing --out")
    t.add_argument("--trust-pickled-checkpoint", action="store_true", help=TRUST_HELP)
    t.add_argument(
        "--report",
        metavar="DIR",
        help="also write DIR/report.md: the counts and the worst bugs, each with a GIF of its runs from s and s'",
    )
    add_domain_option(t)
    t.add_argument("--quiet", action="store_true", help="no progress bar")
    t.set_defaults(run=_test)
