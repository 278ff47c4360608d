"""``pifuzz replay`` (a pair's runs, rendered) and ``pifuzz score`` (a policy from ordinary resets)."""

from __future__ import annotations

import argparse
from pathlib import Path

from pifuzz_rllib.cli.common import TRUST_HELP, add_domain_option, output_file, policy_source
from pifuzz_rllib.core.errors import PifuzzError


def _replay_pair(path: str, pair: int):
    """(domain, s', s) of pair ``pair`` of a pool file, or (domain, s', None) of the bug state of a bug-multiset
    file first found on that pair (C holds no s)."""
    from pifuzz_rllib.io.bugs import KIND as BUGS_KIND
    from pifuzz_rllib.io.bugs import SCHEMA_VERSION as BUGS_VERSION
    from pifuzz_rllib.io.bugs import read_bugs
    from pifuzz_rllib.io.files import file_domain, file_kind, read_header
    from pifuzz_rllib.io.pool import read_pool

    if file_kind(path) == BUGS_KIND:
        domain = file_domain(Path(path), read_header(path, BUGS_KIND, BUGS_VERSION))
        states, _, pair_ids, _ = read_bugs(path, domain).entries()
        if pair not in pair_ids:
            raise PifuzzError(f"{path}: no bug state of C was found on pair {pair} (pairs: {sorted(pair_ids)[:10]}...)")
        return domain, states[pair_ids.index(pair)].as_py(), None
    pool = read_pool(path)
    if not 0 <= pair < len(pool):
        raise PifuzzError(f"{path}: no pair {pair}; the pool has pairs 0 to {len(pool) - 1}")
    return pool.domain, pool.s_relaxed[pair], pool.s[pair]


def _replay(args: argparse.Namespace) -> None:
    from pifuzz_rllib.core.config import load_config
    from pifuzz_rllib.core.oracle import run_seed
    from pifuzz_rllib.render import render_pair, write_movie
    from pifuzz_rllib.rllib.policy import resolve

    if Path(args.out).suffix not in (".gif", ".mp4"):
        raise PifuzzError(f"{args.out}: the output must end in .gif or .mp4")
    output_file(args.out, force=True)  # a movie is replaced
    if args.every < 1 or args.fps < 1:
        raise PifuzzError("--every and --fps must be at least 1")
    domain, s_relaxed, s = _replay_pair(args.pool, args.pair)
    seed = load_config(args.config or domain.name).seed if args.seed is None else args.seed
    env = domain.make_env()
    source = policy_source(args.policy, env, args.trust_pickled_checkpoint)
    policy = resolve(source, env.observation_space, env.action_space, greedy=True)
    env_seed = run_seed(seed, args.pair, args.run_index)
    pictures, runs = render_pair(domain, s_relaxed, s, env_seed, policy, args.every)
    write_movie(args.out, pictures, args.fps)
    print(
        f"pair {args.pair}, run {args.run_index} (env seed {env_seed}): "
        + "; ".join(f"from {side} return {r.ret:.2f}, {r.outcome} after {r.steps} steps" for side, r in runs.items())
        + f" -> {args.out}"
    )


def _scored_policy(args: argparse.Namespace):
    """(run config, policy source, name) of ``pifuzz score``'s POLICY: a run folder (its newest checkpoint), a
    checkpoint, or MODULE:FUNCTION; the config is the checkpoint's own unless ``--config`` is given."""
    from pifuzz_rllib.core.config import load_config
    from pifuzz_rllib.io.runs import CONFIG, policy_path

    spec = policy_path(args.policy)
    if args.config:
        config = load_config(args.config)
    elif (spec / CONFIG).is_file():
        config = load_config(spec / CONFIG, import_plugins=False)
    else:
        raise PifuzzError(f"{args.policy}: names no run config of its own; pass --config (e.g. --config lunar-lander)")
    policy = str(spec) if spec.exists() else args.policy
    return config, policy_source(policy, config.domain.build().make_env(), args.trust_pickled_checkpoint), policy


def _score(args: argparse.Namespace) -> None:
    import numpy as np

    from pifuzz_rllib.core.domains.base import OUTCOMES
    from pifuzz_rllib.core.oracle import LockstepRunner, OracleSettings, reset_seeds
    from pifuzz_rllib.rllib.policy import resolve

    if args.episodes < 1:
        raise PifuzzError(f"--episodes must be at least 1, got {args.episodes}")
    config, source, name = _scored_policy(args)
    domain = config.domain.build()
    env = domain.make_env()
    seed = config.seed if args.seed is None else args.seed
    policy = resolve(source, env.observation_space, env.action_space, greedy=not args.stochastic, seed=seed)
    runner = LockstepRunner(
        domain, policy, OracleSettings(seed=seed, batch=max(2, min(64, args.episodes))), name=f"policy {name}"
    )
    returns, outcomes, steps = runner.reset_returns(reset_seeds(seed, args.episodes))
    sem = np.std(returns, ddof=1) / np.sqrt(len(returns)) if len(returns) > 1 else float("nan")
    print(
        f"{name}: {args.episodes} episodes from {domain.name} resets (seed {seed}, "
        f"{'sampled' if args.stochastic else 'greedy'} actions): return {np.mean(returns):.2f} ± {sem:.2f} (sem), "
        + ", ".join(f"{outcomes.count(o)} {o}" for o in OUTCOMES)
        + f", {steps / len(returns):.1f} steps each"
    )


def add_parsers(sub) -> None:
    """``replay`` and ``score``."""
    y = sub.add_parser("replay", help="render the runs of a policy from s and from s' of one pair, side by side")
    y.add_argument("--pool", required=True, help="a pool file, or a bug-multiset file (bugs.parquet: s' alone)")
    y.add_argument("--pair", type=int, required=True, help="the pair id (in a bugs file: the pair C found it on)")
    y.add_argument("--policy", required=True, help="an RLlib or pifuzz train checkpoint directory, or MODULE:FUNCTION")
    y.add_argument("--run", dest="run_index", type=int, default=0, help="which of the oracle's N runs (its env seed)")
    y.add_argument("--seed", type=int, help="the oracle's seed (default: the shipped config's, as pifuzz test uses)")
    y.add_argument("--config", help="run config whose seed to use (default: the shipped config of the domain)")
    y.add_argument("--every", type=int, default=1, help="keep every K-th frame (long episodes)")
    y.add_argument("--fps", type=int, default=25, help="frames per second of the movie")
    y.add_argument("--out", required=True, help="output .gif, or .mp4 (through imageio's ffmpeg)")
    y.add_argument("--trust-pickled-checkpoint", action="store_true", help=TRUST_HELP)
    add_domain_option(y)
    y.set_defaults(run=_replay)

    c = sub.add_parser(
        "score",
        help="a policy's return and outcomes from ordinary resets (the oracle's expected reward, with the same seeds)",
    )
    c.add_argument("policy", help="a pifuzz train run folder (its newest checkpoint), a checkpoint, or MODULE:FUNCTION")
    c.add_argument(
        "--episodes", type=int, default=20, help="episodes (a test's oracle.reset_episodes gives its expected reward)"
    )
    c.add_argument("--seed", type=int, help="seeds the episodes (default: the run config's seed)")
    c.add_argument("--config", help="run config naming the domain (default: the checkpoint's own config.yaml)")
    c.add_argument("--stochastic", action="store_true", help="sample actions instead of the greedy action")
    c.add_argument("--trust-pickled-checkpoint", action="store_true", help=TRUST_HELP)
    add_domain_option(c)
    c.set_defaults(run=_score)
