"""The ``pifuzz`` command line.

Bad input (unknown domain, missing or corrupt file, bad config) is reported in
one line on stderr with exit code 2, without a traceback; outputs are written
atomically, so a failed run leaves what was on disk untouched.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time
from pathlib import Path

from pifuzz_rllib.errors import PifuzzError

EXIT_BAD_INPUT = 2
FIGURE_FORMATS = ("png", "pdf", "svg")
CONFIGS = Path(__file__).resolve().parent.parent / "configs"


def _given(options: dict) -> dict:
    """The config overrides the user gave: options left unset on the command line are dropped."""
    return {k: v for k, v in options.items() if v is not None}


def _fuzz_pool(config, policy, address: str | None, quiet: bool):
    """π-fuzz with a progress bar: in this process, or on Ray workers (``fuzz.workers``, ``address``)."""
    from tqdm import tqdm

    from pifuzz_rllib.fuzzer import fuzz

    domain = config.domain.build()
    spec = config.fuzz.solvable_by
    reference = None if spec is None else _policy_source(spec, domain.make_env())
    with tqdm(total=config.fuzz.pairs, desc=f"fuzz {domain.name}", unit="pair", disable=quiet) as bar:
        def progress(n: int) -> None:
            bar.update(n - bar.n)

        if config.fuzz.workers == 1 and not address:
            return fuzz(domain, config.fuzz, config.seed, policy, progress, reference)
        from pifuzz_rllib.fuzz_workers import fuzz_on_workers
        from pifuzz_rllib.ray_session import start_ray

        start_ray(address)
        return fuzz_on_workers(domain, config.fuzz, config.seed, config.fuzz.workers, policy, progress, reference)


def _fuzz(args: argparse.Namespace) -> None:
    from pifuzz_rllib.config import load_config
    from pifuzz_rllib.pool import write_pool

    config = load_config(args.config, **_given({"fuzz.pairs": args.pairs, "fuzz.workers": args.workers,
                                                "fuzz.solvable_by": args.solvable_by,
                                                "fuzz.solvable_runs": args.solvable_runs,
                                                "fuzz.guard": True if args.guard else None, "seed": args.seed}))
    domain = config.domain.build()
    policy = _policy_source(args.policy, domain.make_env()) if args.policy else None
    if not Path(args.out).parent.is_dir():
        raise PifuzzError(f"{args.out}: output folder does not exist")
    start = time.perf_counter()
    pool = _fuzz_pool(config, policy, args.address, args.quiet)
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
        print(f"solvable by {config.fuzz.solvable_by}: kept {len(pool)} of {tried} novel states "
              f"({len(pool) / tried:.0%}; {config.fuzz.solvable_runs} runs each, {c['solvable_env_steps']} env steps)")


def _policy_source(spec: str, env):
    """What the oracle or fuzzer workers get for ``--policy``: a weight snapshot or a callable."""
    from pifuzz_rllib.policies import is_checkpoint, load_callable

    if is_checkpoint(spec):
        from pifuzz_rllib.rllib_policy import load_checkpoint

        return load_checkpoint(spec, env.observation_space, env.action_space)
    import ray

    fn = load_callable(spec)
    ray.cloudpickle.register_pickle_by_value(sys.modules[fn.__module__])  # workers need not import it
    return fn


def _test(args: argparse.Namespace) -> None:
    from tqdm import tqdm

    from pifuzz_rllib.config import OracleConfig, load_config, validate
    from pifuzz_rllib.oracle_workers import Oracle
    from pifuzz_rllib.pool import read_pool
    from pifuzz_rllib.ray_session import start_ray
    from pifuzz_rllib.results import write_results

    if not Path(args.out).parent.is_dir():
        raise PifuzzError(f"{args.out}: output folder does not exist")
    given = {"oracle.runs": args.runs, "oracle.batch": args.batch, "oracle.discount": args.discount,
             "oracle.workers": args.workers, "oracle.reset_episodes": args.reset_episodes,
             "oracle.verdict": args.verdict, "seed": args.seed}
    given.update({"oracle.greedy": False} if args.stochastic else {})
    given.update({"oracle.early_exit": False} if args.no_early_exit else {})
    given = _given(given)
    if args.config:  # the user's config: the pool must be of its domain
        config = load_config(args.config, **given)
        pool = read_pool(args.pool, expect=config.domain.build())
    else:  # only the oracle section of the domain's shipped config, if there is one
        pool = read_pool(args.pool)
        default = CONFIGS / f"{pool.domain.name}.yaml"
        config = load_config(default, **given) if default.exists() else None
    if config is not None:
        oracle_config, seed = config.oracle, config.seed
    else:  # installed without the repo's configs/: the built-in defaults
        seed = given.pop("seed", 0)
        oracle_config = validate(OracleConfig, {k.removeprefix("oracle."): v for k, v in given.items()}, "options")
    settings = oracle_config.settings(seed)
    source = _policy_source(args.policy, pool.domain.make_env())
    start_ray(args.address)
    oracle = Oracle(pool, workers=oracle_config.workers, num_cpus=oracle_config.num_cpus,
                    resources=oracle_config.resources)
    with tqdm(total=len(pool), desc=f"test {pool.domain.name}", unit="pair", disable=args.quiet) as bar:
        pending = oracle.submit(source, settings, oracle_config.reset_episodes, name=f"policy {args.policy}",
                                progress=True)
        result = pending.result(progress=lambda n: bar.update(n - bar.n))
    from pifuzz_rllib.oracle import VERDICTS

    summary = {"pairs": len(result.results), "bugs": len(result.bugs), "runs": result.runs,
               "env_steps": result.env_steps, "seconds": result.seconds, "expected_reward": result.expected_reward,
               "bugs_by_verdict": {v: len(result.bugs_by(v)) for v in VERDICTS}, "outcomes": result.outcome_counts()}
    write_results(args.out, result, pool.domain, {"policy": args.policy, "pool": str(args.pool),
                                                   "workers": len(oracle.workers),
                                                   "settings": dataclasses.asdict(settings), "summary": summary})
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


def _train_pool(config, out: Path, given: str | None, address: str | None, quiet: bool) -> Path:
    """The pool D of a run: ``--pool``, else ``train.pool``, else one fuzzed into ``out/pool.parquet``."""
    from pifuzz_rllib.pool import write_pool

    path = given or config.train.pool
    if path is not None:
        return Path(path)
    path = out / "pool.parquet"
    if path.exists():  # fuzzed by an earlier start of this run
        return path
    print(f"no pool given: fuzzing {config.fuzz.pairs} pairs for {config.domain.name} into {path}", file=sys.stderr)
    write_pool(path, _fuzz_pool(config, None, address, quiet))
    return path


def _train_config(args: argparse.Namespace, **options):
    """The run config of ``pifuzz train`` / ``sweep``, which must have a train section."""
    from pifuzz_rllib.config import load_config

    given = {"train.iterations": args.iterations, "train.test_frequency": args.test_frequency, **options}
    config = load_config(args.config, **_given(given))
    if config.train is None:
        raise PifuzzError(f"{args.config}: no train section")
    return config


def _train(args: argparse.Namespace) -> None:
    from tqdm import tqdm

    from pifuzz_rllib.ray_session import start_ray
    from pifuzz_rllib.training import GuidedTraining

    config = _train_config(args, seed=args.seed, **{"train.pool": args.pool})
    out = Path(args.out)
    if out.exists() and not args.resume and (out / "checkpoints").exists():
        raise PifuzzError(f"{out}: holds a run already; pass --resume to continue it, or choose another --out")
    start_ray(args.address)
    out.mkdir(parents=True, exist_ok=True)
    pool = None if args.resume else _train_pool(config, out, args.pool, args.address, args.quiet)
    run = GuidedTraining(config, args.mode, out, pool, resume=args.resume)
    t = config.train
    try:
        with tqdm(total=t.iterations, initial=run.iteration, desc=f"train {args.mode} {config.domain.name}",
                  unit="it", disable=args.quiet) as bar:
            def progress(row, run) -> None:
                bugs = "-" if run.last_bugs is None else run.last_bugs
                bar.set_postfix_str(f"return {row['ordinary_return_mean']:.2f} p* {row['p_star']:.3f} "
                                    f"|C| {row['c_unique']}/{row['c_total']} last test bugs {bugs}", refresh=False)
                bar.update(row["iteration"] - bar.n)

            run.train(progress)
    finally:
        run.stop()
    last = run.records[-1] if run.records else None
    tail = f", last test: {last.bugs} bugs, expected reward {last.expected_reward:.2f}" if last else ""
    print(f"{run.iteration} iterations, {run.env_steps} env steps, {len(run.records)} tests, "
          f"|C| {run.train_rows[-1]['c_unique']} distinct / {run.train_rows[-1]['c_total']} total{tail} -> {out}")


def _check_trial_fits(config, workers: int) -> None:
    """On a local Ray, a trial that needs more CPUs than the machine has would stay pending forever."""
    import ray

    from pifuzz_rllib.sweep import trial_resources

    need, have = sum(b.get("CPU", 0) for b in trial_resources(config, workers)), ray.cluster_resources().get("CPU", 0)
    if need > have:
        raise PifuzzError(f"a trial needs {need:g} CPUs (learner, {config.train.env_runners} env runners, {workers} "
                          f"oracle workers) but this machine's Ray has {have:g}; pass --env-runners 0 "
                          "(the learner then samples) or fewer --workers")


def _sweep(args: argparse.Namespace) -> None:
    from pifuzz_rllib.ray_session import cluster_address, start_ray
    from pifuzz_rllib.sweep import sweep, trial_dir

    config = _train_config(args, **{"train.env_runners": args.env_runners})
    out = Path(args.out)
    taken = [trial_dir(out, m, s) for m in args.modes for s in args.seeds if trial_dir(out, m, s).exists()]
    if taken:
        raise PifuzzError(f"{taken[0]}: exists already; choose another --out")
    start_ray(args.address)
    if cluster_address(args.address) is None:  # a cluster may grow; a local Ray does not
        _check_trial_fits(config, args.workers)
    out.mkdir(parents=True, exist_ok=True)
    pool = _train_pool(config, out, args.pool, args.address, quiet=False).resolve()
    grid = sweep(config, args.modes, args.seeds, pool, out, workers=args.workers)
    failed = [r for r in grid if r.error is not None]
    for r in grid:
        m = r.metrics or {}
        print(f"{r.config['mode']:8} seed {r.config['seed']}: {m.get('iteration', 0)} iterations, "
              f"return {m.get('ordinary_return_mean', float('nan')):.2f}, |C| {m.get('c_unique', 0)}"
              f"{' FAILED: ' + str(r.error).splitlines()[0] if r.error else ''}")
    if failed:
        raise PifuzzError(f"{len(failed)} of {len(grid)} trials failed; their folders are under {out}")


def _summary(args: argparse.Namespace) -> None:
    from pifuzz_rllib.report import (checked_span, has_rewards, interval_table, markdown_table, plot_figures,
                                     run_folders, summarise)

    if args.figure is not None and Path(args.figure).suffix.lstrip(".") not in FIGURE_FORMATS:
        raise PifuzzError(f"{args.figure}: the figure must end in one of .{', .'.join(FIGURE_FORMATS)}")
    if args.intervals < 1:
        raise PifuzzError(f"--intervals must be at least 1, got {args.intervals}")
    span = None if args.reward_range is None else checked_span(args.reward_range)
    runs = [summarise(folder) for folder in run_folders(args.runs)]
    print(markdown_table(runs))
    if has_rewards(runs):
        print(f"\n{interval_table(runs, args.intervals, span)}")
    if args.figure is not None:
        plot_figures(runs, args.figure, args.intervals, span)
        print(f"Fig. 1 and Fig. 2 -> {args.figure}")


def _pool_info(args: argparse.Namespace) -> None:
    from pifuzz_rllib.pool import pool_info

    info = pool_info(args.pool)
    print(f"domain: {info['domain']}")
    print(f"pairs: {info['pairs']}")
    print(f"schema version: {info['schema_version']}")
    print(f"domain options: {info['domain_options']}")
    if info["fuzz"]:
        print(f"fuzzer: seed {info['fuzz'].get('seed')}, settings {info['fuzz'].get('settings')}")


def _train_options(p: argparse.ArgumentParser, pool: str, out: str) -> None:
    """The options ``pifuzz train`` and ``pifuzz sweep`` share."""
    p.add_argument("--config", required=True, help="run config with a train section, e.g. configs/lunar-lander.yaml")
    p.add_argument("--iterations", type=int, help="L: training iterations (train.iterations)")
    p.add_argument("--test-frequency", type=float, help="f: test every L·f iterations (train.test_frequency)")
    p.add_argument("--pool", help=pool)
    p.add_argument("--out", required=True, help=out)
    p.add_argument("--address", help="Ray cluster to join (default: a local single-node Ray)")


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="pifuzz", description="Action-policy testing and testing-guided RL training")
    sub = p.add_subparsers(dest="command", required=True)

    f = sub.add_parser("fuzz", help="build a pair pool D with π-fuzz")
    f.add_argument("--config", required=True, help="run config, e.g. configs/lunar-lander.yaml")
    f.add_argument("--pairs", type=int, help="pool size (overrides fuzz.pairs)")
    f.add_argument("--seed", type=int, help="seed (overrides seed)")
    f.add_argument("--policy", help="the policy of the p_policy mutations: an RLlib checkpoint directory (its "
                   "actions are sampled) or MODULE:FUNCTION (obs -> action)")
    f.add_argument("--workers", type=int, help="parallel fuzzer runs on Ray (overrides fuzz.workers)")
    f.add_argument("--solvable-by", metavar="POLICY", help="keep a state only if this policy (MODULE:FUNCTION or "
                   "checkpoint, greedy) succeeds from it in one of --solvable-runs runs (fuzz.solvable_by)")
    f.add_argument("--solvable-runs", type=int, metavar="M",
                   help="runs per state for --solvable-by (fuzz.solvable_runs)")
    f.add_argument("--guard", action="store_true",
                   help="apply the domain's π-fuzz guard (fuzz.guard; lunar-lander: the lander at least H/6 "
                        "above the pad)")
    f.add_argument("--address", help="Ray cluster to run the workers on (default: a local Ray)")
    f.add_argument("--out", required=True, help="output Parquet file")
    f.add_argument("--quiet", action="store_true", help="no progress bar")
    f.set_defaults(run=_fuzz)

    t = sub.add_parser("test", help="test a policy on a pool with the oracle")
    t.add_argument("--pool", required=True, help="a pool Parquet file (pifuzz fuzz)")
    t.add_argument("--policy", required=True, help="an RLlib checkpoint directory, or MODULE:FUNCTION (obs -> action)")
    t.add_argument("--config", help="run config whose oracle section gives the defaults "
                                     "(default: configs/<the pool's domain>.yaml)")
    t.add_argument("--runs", type=int, help="N: paired runs from s and s' per pair (oracle.runs)")
    t.add_argument("--workers", type=int,
                   help="oracle workers (oracle.workers; default: as many as the free CPUs hold)")
    t.add_argument("--seed", type=int, help="seeds the runs (seed)")
    t.add_argument("--discount", type=float, help="γ of the return (oracle.discount; 1: undiscounted)")
    t.add_argument("--stochastic", action="store_true", help="sample actions instead of the greedy action")
    t.add_argument("--no-early-exit", action="store_true", help="do all N runs of every pair")
    t.add_argument("--verdict", choices=["return", "return_solved", "outcome"],
                   help="the verdict that counts (oracle.verdict): the paper's return comparison, that with the run "
                        "from s solved, or π-fuzz's success-versus-failure")
    t.add_argument("--batch", type=int, help="live episodes per worker (oracle.batch)")
    t.add_argument("--reset-episodes", type=int, help="episodes from resets for the expected reward")
    t.add_argument("--address", help="Ray cluster to join (default: a local Ray)")
    t.add_argument("--out", required=True, help="output Parquet file, one row per pair")
    t.add_argument("--quiet", action="store_true", help="no progress bar")
    t.set_defaults(run=_test)

    r = sub.add_parser("train", help="testing-guided training (Algorithm 1) or standard training with the same tests")
    _train_options(r, pool="pair pool D (default: train.pool, else fuzz one into OUT/pool.parquet)",
                   out="run folder: checkpoints, logs, TensorBoard events, config")
    r.add_argument("--mode", choices=["guided", "standard"], default="guided",
                   help="guided: Algorithm 1; standard: p* = 0, same tests")
    r.add_argument("--seed", type=int, help="seed (overrides seed)")
    r.add_argument("--resume", action="store_true", help="continue from the last checkpoint in --out")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.set_defaults(run=_train)

    w = sub.add_parser("sweep", help="a Ray Tune sweep of pifuzz train runs: modes x seeds")
    _train_options(w, pool="pair pool D shared by all trials (default: as for pifuzz train)",
                   out="sweep folder (shared storage on a cluster): one run folder per trial")
    w.add_argument("--modes", nargs="+", choices=["guided", "standard"], default=["guided", "standard"])
    w.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2, 3, 4], help="one trial per mode and seed")
    w.add_argument("--env-runners", type=int, help="env runners per trial (train.env_runners)")
    w.add_argument("--workers", type=int, default=1, help="oracle workers per trial")
    w.set_defaults(run=_sweep)

    s = sub.add_parser("summary", help="a table of training runs (and the paper's Fig. 1 and Fig. 2)")
    s.add_argument("runs", nargs="+", help="run folders (pifuzz train --out), or sweep folders holding them")
    s.add_argument("--figure", help="write Fig. 1 (mean bugs per policy per expected-reward interval) and "
                                    f"Fig. 2 (policies per interval) to this file (.{', .'.join(FIGURE_FORMATS)})")
    s.add_argument("--intervals", type=int, default=5, help="expected-reward intervals of the figures")
    s.add_argument("--reward-range", type=float, nargs=2, metavar=("LOW", "HIGH"),
                   help="the intervals span [LOW, HIGH] (default: all expected rewards); policies outside "
                        "are left out, and counted")
    s.set_defaults(run=_summary)

    pool = sub.add_parser("pool", help="inspect pool files").add_subparsers(dest="pool_command", required=True)
    info = pool.add_parser("info", help="print a pool's domain, pair count and schema version")
    info.add_argument("pool", help="a pool Parquet file")
    info.set_defaults(run=_pool_info)
    return p


def main(argv: list[str] | None = None) -> int:
    try:
        args = parser().parse_args(argv)
        args.run(args)
    except PifuzzError as e:
        print(f"pifuzz: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("pifuzz: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # stdout closed early (`pifuzz summary ... | head`): stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # so the exit flush cannot fail
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
