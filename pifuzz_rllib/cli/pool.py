"""``pifuzz pool info`` and ``pifuzz pool filter``."""

from __future__ import annotations

import argparse
import time

from pifuzz_rllib.cli.common import add_domain_option, output_file, policy_source
from pifuzz_rllib.core.errors import PifuzzError


def _pool_filter(args: argparse.Namespace) -> None:
    from pifuzz_rllib.core.config import FuzzConfig, validate
    from pifuzz_rllib.core.fuzzer import filter_pool
    from pifuzz_rllib.core.policies import batched
    from pifuzz_rllib.io.pool import read_pool, write_pool

    if not args.guard and not args.solvable_by:
        raise PifuzzError("pool filter: give --guard, --solvable-by POLICY, or both")
    output_file(args.out, args.force)
    pool = read_pool(args.pool)
    fuzz_settings = {**pool.fuzz.get("settings", {}), "guard": args.guard, "solvable_by": args.solvable_by}
    if args.solvable_runs is not None:
        fuzz_settings["solvable_runs"] = args.solvable_runs
    settings = validate(FuzzConfig, fuzz_settings, "the pool's fuzz settings with the given filters")
    if settings.guard and not pool.domain.has_guard:
        raise PifuzzError(f"--guard: domain {pool.domain.name!r} has no π-fuzz guard")
    reference = None
    if args.solvable_by:
        source = policy_source(args.solvable_by, pool.domain.make_env())
        if callable(source):
            reference = batched(source)
        else:
            from pifuzz_rllib.rllib.policy import resolve

            env = pool.domain.make_env()
            reference = resolve(source, env.observation_space, env.action_space, greedy=True)
    start = time.perf_counter()
    kept = filter_pool(pool, settings, reference)
    write_pool(args.out, kept)
    f = kept.fuzz["filtered"]
    print(
        f"kept {len(kept)} of {len(pool)} pairs ({f['guarded']} refused by the guard, {f['not_solvable']} not "
        f"solvable) in {time.perf_counter() - start:.1f} s -> {args.out}"
    )


def _pool_info(args: argparse.Namespace) -> None:
    from pifuzz_rllib.io.pool import pool_info

    info = pool_info(args.pool)
    print(f"domain: {info['domain']}")
    print(f"pairs: {info['pairs']}")
    print(f"schema version: {info['schema_version']}")
    print(f"domain options: {info['domain_options']}")
    if info["fuzz"]:
        print(f"fuzzer: seed {info['fuzz'].get('seed')}, settings {info['fuzz'].get('settings')}")


def add_parsers(sub) -> None:
    """``pool info`` and ``pool filter``."""
    pool = sub.add_parser("pool", help="inspect pool files").add_subparsers(dest="pool_command", required=True)
    info = pool.add_parser("info", help="print a pool's domain, pair count and schema version")
    info.add_argument("pool", help="a pool Parquet file")
    info.set_defaults(run=_pool_info)
    filt = pool.add_parser(
        "filter",
        help="keep the pairs whose s passes --guard and/or --solvable-by (the pairs "
        "the same filters keep while fuzzing)",
    )
    filt.add_argument("pool", help="a pool Parquet file")
    filt.add_argument(
        "--guard",
        action="store_true",
        help="the domain's π-fuzz guard (lunar-lander: the lander at least H/6 above the pad)",
    )
    filt.add_argument(
        "--solvable-by",
        metavar="POLICY",
        help="keep s only if this policy (MODULE:FUNCTION or checkpoint, greedy) succeeds from it in one of M runs",
    )
    filt.add_argument("--solvable-runs", type=int, metavar="M", help="runs per state (default: the pool's setting)")
    filt.add_argument("--out", required=True, help="output Parquet file (refused if it exists, unless --force)")
    filt.add_argument("--force", action="store_true", help="replace an existing --out")
    add_domain_option(filt)
    filt.set_defaults(run=_pool_filter)
