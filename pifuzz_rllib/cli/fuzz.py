"""``pifuzz fuzz``: build a pair pool D with π-fuzz."""

from __future__ import annotations

import argparse
import time

from pifuzz_rllib.cli.common import FLAGS, TRUST_HELP, fuzz_pool, output_file, policy_source, set_options
from pifuzz_rllib.core.errors import PifuzzError

NEEDED = {"fuzz.pairs": "--pairs", "fuzz.ct": "--ct", "fuzz.fmb": "--fmb"}  # what a config would otherwise give


def _config(args: argparse.Namespace):
    """The run config: ``--config``, or ``--domain MODULE:CLASS`` (its default options) with the fuzz flags."""
    from pifuzz_rllib.core import domains
    from pifuzz_rllib.core.config import domain_config, load_config

    given = set_options(
        {
            "fuzz.pairs": args.pairs,
            "fuzz.ct": args.ct,
            "fuzz.fmb": args.fmb,
            "fuzz.workers": args.workers,
            "fuzz.search": args.search,
            "fuzz.seconds": args.seconds,
            "fuzz.solvable_by": args.solvable_by,
            "fuzz.solvable_runs": args.solvable_runs,
            "fuzz.guard": True if args.guard else None,
            "seed": args.seed,
        }
    )
    if (args.config is None) == (args.fuzz_domain is None):
        raise PifuzzError("pass either --config CONFIG or --domain MODULE:CLASS")
    if args.config is not None:
        return load_config(args.config, FLAGS, **given)
    if not domains.is_spec(args.fuzz_domain):
        raise PifuzzError(f"--domain {args.fuzz_domain!r}: expected MODULE:CLASS or path/to/file.py:CLASS")
    missing = [flag for key, flag in NEEDED.items() if key not in given]
    if missing:
        raise PifuzzError(f"--domain {args.fuzz_domain}: no config gives {', '.join(missing)}: pass them")
    return domain_config(args.fuzz_domain, flags=FLAGS, **given)


def _fuzz(args: argparse.Namespace) -> None:
    from pifuzz_rllib.core.fuzzer import FuzzStalled
    from pifuzz_rllib.io.pool import write_pool

    config = _config(args)
    domain = config.domain.build()
    output_file(args.out, args.force)
    policy = policy_source(args.policy, domain.make_env(), args.trust_pickled_checkpoint) if args.policy else None
    start = time.perf_counter()
    try:
        pool = fuzz_pool(config, policy, args.address, args.quiet, args.trust_pickled_checkpoint)
    except FuzzStalled as e:  # keep what was found, and say why the fuzz stopped
        if not len(e.partial):
            raise
        e.partial.fuzz["policy"] = args.policy
        write_pool(args.out, e.partial)
        raise PifuzzError(f"{e}; the {len(e.partial)} pairs found -> {args.out}") from None
    pool.fuzz["policy"] = args.policy
    write_pool(args.out, pool)
    c = pool.fuzz["counters"]
    print(
        f"{len(pool)} pairs for {domain.name} in {time.perf_counter() - start:.1f} s "
        f"({c['iterations']} iterations, {c['env_steps']} env steps) -> {args.out}"
    )
    if pool.fuzz["ended_by"] == "seconds":
        print(
            f"the time budget (--seconds {config.fuzz.seconds:g}) ended the fuzz: the pool has {len(pool)} of the "
            f"{config.fuzz.pairs} pairs asked for"
        )
    if config.fuzz.guard:
        print(f"guard: {c['guarded']} novel states refused")
    if config.fuzz.solvable_by:
        tried = len(pool) + c["not_solvable"]
        print(
            f"solvable by {config.fuzz.solvable_by}: kept {len(pool)} of {tried} novel states "
            f"({len(pool) / max(1, tried):.0%}; {config.fuzz.solvable_runs} runs each at most, "
            f"{c['solvable_env_steps']} env steps; {config.fuzz.search} search)"
        )


def add_parsers(sub) -> None:
    """``fuzz``."""
    f = sub.add_parser("fuzz", help="build a pair pool D with π-fuzz")
    f.add_argument("--config", help="run config: a shipped config's name (lunar-lander) or a path")
    f.add_argument(
        "--domain",
        dest="fuzz_domain",
        metavar="PLUGIN",
        help="instead of --config: a plugin domain (MODULE:CLASS or path/to/file.py:CLASS; imported, which runs "
        "its code) with its default options and the oracle's defaults; needs --pairs, --ct and --fmb",
    )
    f.add_argument("--pairs", type=int, help="pool size (overrides fuzz.pairs)")
    f.add_argument("--ct", type=float, help="CT, the novelty threshold (overrides fuzz.ct)")
    f.add_argument("--fmb", type=int, help="FMB: a mutation takes 1 to FMB-1 actions (overrides fuzz.fmb)")
    f.add_argument(
        "--search",
        choices=("plain", "solvable"),
        help="plain: π-fuzz's search; solvable: search from the states --solvable-by solves (fuzz.search)",
    )
    f.add_argument(
        "--seconds",
        type=float,
        help="time budget: end the fuzz after this many seconds with the pairs found so far (fuzz.seconds)",
    )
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
