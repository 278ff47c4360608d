"""``pifuzz check-domain``: check a domain's snapshot, restore, relaxation and outcomes (``io.domain_check``)."""

from __future__ import annotations

import argparse
import json
import time


def _check_domain(args: argparse.Namespace) -> None:
    from pifuzz_rllib.core import domains
    from pifuzz_rllib.core.errors import PifuzzError
    from pifuzz_rllib.io.domain_check import ChecksFailed, check_domain

    for flag, value in (("--states", args.states), ("--depth", args.depth)):
        if value < 1:
            raise PifuzzError(f"{flag} must be at least 1, got {value}")
    try:
        options = json.loads(args.options)
    except json.JSONDecodeError:
        raise PifuzzError(f"--options: not valid JSON: {args.options!r}") from None
    if not isinstance(options, dict):
        raise PifuzzError("--options: a JSON object of the domain's options, e.g. '{\"remove\": 1}'")
    domain = domains.get(args.name, **options)
    policy, name = None, "a random policy"
    if args.policy:
        from pifuzz_rllib.rllib.policy import resolve

        env = domain.make_env()
        policy, name = resolve(args.policy, env.observation_space, env.action_space, seed=args.seed), args.policy
    start = time.perf_counter()
    checks = check_domain(domain, args.states, args.seed, args.depth, policy, name)
    for c in checks:
        print(c.line())
    failed = [c.name for c in checks if not c.passed]
    print(
        f"{domain.name}: {len(checks) - len(failed)} of {len(checks)} checks passed in "
        f"{time.perf_counter() - start:.1f} s"
    )
    if failed:
        raise ChecksFailed(f"domain {args.name!r} failed: {', '.join(failed)}")


def add_parsers(sub) -> None:
    """``check-domain``."""
    c = sub.add_parser(
        "check-domain",
        help="check that a domain's restore is exact, its records plain data, its relaxation pure and easier, "
        "its outcomes complete and its fuzzing deterministic",
    )
    c.add_argument(
        "name", metavar="NAME", help="a domain name, or a plugin: MODULE:CLASS or path/to/file.py:CLASS (imported)"
    )
    c.add_argument("--options", default="{}", help="the domain's options as a JSON object (default: none)")
    c.add_argument("--states", type=int, default=8, help="K: states to check (default 8)")
    c.add_argument("--depth", type=int, default=30, help="random steps from a reset to the deepest state (default 30)")
    c.add_argument("--seed", type=int, default=0, help="seeds the walks, the runs and the fuzzer (default 0)")
    c.add_argument(
        "--policy",
        help="the reference policy of the relax check: MODULE:FUNCTION (obs -> action) or a pifuzz train "
        "checkpoint (default: random actions)",
    )
    c.set_defaults(run=_check_domain)
