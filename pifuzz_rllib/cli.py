"""The ``pifuzz`` command line.

Bad input (unknown domain, missing or corrupt file, bad config) is reported in
one line on stderr with exit code 2, without a traceback; outputs are written
atomically, so a failed run leaves what was on disk untouched.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from pifuzz_rllib.errors import PifuzzError

EXIT_BAD_INPUT = 2


def _fuzz(args: argparse.Namespace) -> None:
    from tqdm import tqdm

    from pifuzz_rllib.config import load_config
    from pifuzz_rllib.fuzzer import fuzz
    from pifuzz_rllib.policies import load_callable
    from pifuzz_rllib.pool import write_pool

    given = {"fuzz.pairs": args.pairs, "fuzz.workers": args.workers, "seed": args.seed}
    overrides = {k: v for k, v in given.items() if v is not None}
    config = load_config(args.config, **overrides)
    policy = load_callable(args.policy) if args.policy else None
    if not Path(args.out).parent.is_dir():
        raise PifuzzError(f"{args.out}: output folder does not exist")
    domain = config.domain.build()
    start = time.perf_counter()
    with tqdm(total=config.fuzz.pairs, desc=f"fuzz {domain.name}", unit="pair", disable=args.quiet) as bar:
        def progress(n: int) -> None:
            bar.update(n - bar.n)

        if config.fuzz.workers == 1 and not args.address:
            pool = fuzz(domain, config.fuzz, config.seed, policy, progress)
        else:
            from pifuzz_rllib.fuzz_workers import fuzz_on_workers
            from pifuzz_rllib.ray_session import start_ray

            start_ray(args.address)
            pool = fuzz_on_workers(domain, config.fuzz, config.seed, config.fuzz.workers, policy, progress)
    pool.fuzz["policy"] = args.policy
    write_pool(args.out, pool)
    c = pool.fuzz["counters"]
    print(
        f"{len(pool)} pairs for {domain.name} in {time.perf_counter() - start:.1f} s "
        f"({c['iterations']} iterations, {c['env_steps']} env steps) -> {args.out}"
    )


def _pool_info(args: argparse.Namespace) -> None:
    from pifuzz_rllib.pool import pool_info

    info = pool_info(args.pool)
    print(f"domain: {info['domain']}")
    print(f"pairs: {info['pairs']}")
    print(f"schema version: {info['schema_version']}")
    print(f"domain options: {info['domain_options']}")
    if info["fuzz"]:
        print(f"fuzzer: seed {info['fuzz'].get('seed')}, settings {info['fuzz'].get('settings')}")


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="pifuzz", description="Action-policy testing and testing-guided RL training")
    sub = p.add_subparsers(dest="command", required=True)

    f = sub.add_parser("fuzz", help="build a pair pool D with π-fuzz")
    f.add_argument("--config", required=True, help="run config, e.g. configs/lunar-lander.yaml")
    f.add_argument("--pairs", type=int, help="pool size (overrides fuzz.pairs)")
    f.add_argument("--seed", type=int, help="seed (overrides seed)")
    f.add_argument("--policy", help="MODULE:FUNCTION, a callable obs -> action used for p_policy of the mutations")
    f.add_argument("--workers", type=int, help="parallel fuzzer runs on Ray (overrides fuzz.workers)")
    f.add_argument("--address", help="Ray cluster to run the workers on (default: a local Ray)")
    f.add_argument("--out", required=True, help="output Parquet file")
    f.add_argument("--quiet", action="store_true", help="no progress bar")
    f.set_defaults(run=_fuzz)

    pool = sub.add_parser("pool", help="inspect pool files").add_subparsers(dest="pool_command", required=True)
    info = pool.add_parser("info", help="print a pool's domain, pair count and schema version")
    info.add_argument("pool", help="a pool Parquet file")
    info.set_defaults(run=_pool_info)
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        args.run(args)
    except PifuzzError as e:
        print(f"pifuzz: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("pifuzz: interrupted", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
