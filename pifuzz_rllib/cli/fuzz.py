"""``pifuzz fuzz``: build a pair pool D with π-fuzz."""

from __future__ import annotations

import argparse
import time

from pifuzz_rllib.cli.common import FLAGS, TRUST_HELP, fuzz_pool, output_file, policy_source, set_options


def _fuzz(args: argparse.Namespace) -> None:
    from pifuzz_rllib.core.config import load_config
    from pifuzz_rllib.io.pool import write_pool

    config = load_config(
        args.config,
        FLAGS,
        **set_options(
            {
                "fuzz.pairs": args.pairs,
                "fuzz.workers": args.workers,
                "fuzz.solvable_by": args.solvable_by,
                "fuzz.solvable_runs": args.solvable_runs,
                "fuzz.guard": True if args.guard else None,
                "seed": args.seed,
            }
        ),
    )
    domain = config.domain.build()
    output_file(args.out, args.force)
    policy = policy_source(args.policy, domain.make_env(), args.trust_pickled_checkpoint) if args.policy else None
    start = time.perf_counter()
    pool = fuzz_pool(config, policy, args.address, args.quiet, args.trust_pickled_checkpoint)
    pool.fuzz["policy"] = args.policy
    write_pool(args.out, pool)
    c = pool.fuzz["counters"]
    print(
        f"{len(pool)} pairs for {domain.name} in {time.perf_counter() - start:.1f} s "
        f"({c['iterations']} iterations, {c['env_steps']} env steps) -> {args.out}"
    )
    if config.fuzz.guard:
        print(f"guard: {c['guarded']} novel states refused")
    if config.fuzz.solvable_by:
        tried = len(pool) + c["not_solvable"]
        print(
            f"solvable by {config.fuzz.solvable_by}: kept {len(pool)} of {tried} novel states "
            f"({len(pool) / tried:.0%}; {config.fuzz.solvable_runs} runs each, {c['solvable_env_steps']} env steps)"
        )


def add_parsers(sub) -> None:
    """``fuzz``."""
    f = sub.add_parser("fuzz", help="build a pair pool D with π-fuzz")
    f.add_argument("--config", required=True, help="run config: a shipped config's name (lunar-lander) or a path")
    f.add_argument("--pairs", type=int, help="pool size (overrides fuzz.pairs)")
    f.add_argument("--seed", type=int, help="seed (overrides seed)")
    f.add_argument(
        "--policy",
        help="the policy of the p_policy mutations: a checkpoint folder (its actions are sampled; "
        "see --trust-pickled-checkpoint) or MODULE:FUNCTION (obs -> action)",
    )
    f.add_argument("--workers", type=int, help="parallel fuzzer runs on Ray (overrides fuzz.workers)")
    f.add_argument(
        "--solvable-by",
        metavar="POLICY",
        help="keep a state only if this policy (MODULE:FUNCTION or "
        "checkpoint, greedy) succeeds from it in one of --solvable-runs runs (fuzz.solvable_by)",
    )
    f.add_argument(
        "--solvable-runs", type=int, metavar="M", help="runs per state for --solvable-by (fuzz.solvable_runs)"
    )
    f.add_argument(
        "--guard",
        action="store_true",
        help="apply the domain's π-fuzz guard (fuzz.guard; lunar-lander: the lander at least H/6 above the pad)",
    )
    f.add_argument("--address", help="Ray cluster to run the workers on (default: a local Ray)")
    f.add_argument("--out", required=True, help="output Parquet file (refused if it exists, unless --force)")
    f.add_argument("--force", action="store_true", help="replace an existing --out")
    f.add_argument("--trust-pickled-checkpoint", action="store_true", help=TRUST_HELP)
    f.add_argument("--quiet", action="store_true", help="no progress bar")
    f.set_defaults(run=_fuzz)
