"""The ``pifuzz`` command line.

Bad input (unknown domain, missing or corrupt file, bad config or flag, an existing or unwritable ``--out``) is
reported in one line on stderr with exit code 2, without a traceback, before any work starts; work that could not
be finished (a write that failed on a full disk, oracle workers lost beyond a test's retry budget) in one line
with exit code 1. Outputs are written atomically, so a failed run leaves what was on disk untouched.
"""

from __future__ import annotations

import argparse
import dataclasses
import errno
import os
import sys
import time
from pathlib import Path

from pifuzz_rllib.core.errors import PifuzzError

EXIT_BAD_INPUT = 2
EXIT_INCOMPLETE = 1
FIGURE_FORMATS = ("png", "pdf", "svg")
# The flag behind each config override, so that a bad value names the flag, not the config file.
FLAGS = {
    "seed": "--seed",
    "fuzz.pairs": "--pairs",
    "fuzz.workers": "--workers",
    "fuzz.solvable_by": "--solvable-by",
    "fuzz.solvable_runs": "--solvable-runs",
    "fuzz.guard": "--guard",
    "oracle.runs": "--runs",
    "oracle.batch": "--batch",
    "oracle.discount": "--discount",
    "oracle.workers": "--workers",
    "oracle.reset_episodes": "--reset-episodes",
    "oracle.verdict": "--verdict",
    "oracle.greedy": "--stochastic",
    "oracle.early_exit": "--no-early-exit",
    "train.iterations": "--iterations",
    "train.test_frequency": "--test-frequency",
    "train.pool": "--pool",
    "train.env_runners": "--env-runners",
}
# errno values of a disk that refuses writes: reported in one line, wherever the write happened.
DISK_ERRNOS = frozenset({errno.ENOSPC, errno.EROFS, errno.EDQUOT, errno.EFBIG})
TRUST_HELP = (
    "also load RLlib Algorithm/RLModule checkpoints, which RLlib reads by unpickling: that runs whatever code the "
    "checkpoint's files hold, so pass it only for checkpoints you made or trust (pifuzz train checkpoints never "
    "need it: they are read as typed data)"
)


def _given(options: dict) -> dict:
    """The config overrides the user gave: options left unset on the command line are dropped."""
    return {k: v for k, v in options.items() if v is not None}


def _output_file(path: str, force: bool = False) -> None:
    """Refuse, before any work, an output file that cannot be written, or one that exists (unless ``force``)."""
    from pifuzz_rllib.io.atomic import check_writable

    out = Path(path)
    if out.is_dir():
        raise PifuzzError(f"{out}: is a folder; --out names a file")
    if not out.parent.is_dir():
        raise PifuzzError(f"{out}: output folder does not exist")
    if out.exists() and not force:
        raise PifuzzError(f"{out}: exists already; pass --force to replace it, or choose another --out")
    check_writable(out.parent)


def _output_folder(path: str | Path) -> None:
    """Refuse, before any work, an output folder (or where it would be created) that takes no writes."""
    from pifuzz_rllib.io.atomic import check_writable, existing_folder

    check_writable(existing_folder(path))


def _fuzz_pool(config, policy, address: str | None, quiet: bool, trust: bool = False):
    """π-fuzz with a progress bar: in this process, or on Ray workers (``fuzz.workers``, ``address``)."""
    from tqdm import tqdm

    domain = config.domain.build()
    spec = config.fuzz.solvable_by
    reference = None if spec is None else _policy_source(spec, domain.make_env(), trust)
    with tqdm(total=config.fuzz.pairs, desc=f"fuzz {domain.name}", unit="pair", disable=quiet) as bar:

        def progress(n: int) -> None:
            bar.update(n - bar.n)

        if config.fuzz.workers == 1 and not address:
            return _fuzz_here(domain, config, policy, progress, reference)
        from pifuzz_rllib.distributed.fuzz_workers import fuzz_on_workers
        from pifuzz_rllib.distributed.session import start_ray

        start_ray(address)
        return fuzz_on_workers(domain, config.fuzz, config.seed, config.fuzz.workers, policy, progress, reference)


def _fuzz_here(domain, config, policy, progress, reference):
    """π-fuzz in this process; RLlib is imported only if a policy is a checkpoint's weights."""
    from pifuzz_rllib.core.fuzzer import fuzz
    from pifuzz_rllib.core.policies import batched

    if all(p is None or callable(p) for p in (policy, reference)):
        judge = None if reference is None else batched(reference)
        return fuzz(domain, config.fuzz, config.seed, policy, progress, judge)
    from pifuzz_rllib.distributed.fuzz_workers import fuzz_from

    return fuzz_from(domain, config.fuzz, config.seed, policy, progress, reference)


def _fuzz(args: argparse.Namespace) -> None:
    from pifuzz_rllib.core.config import load_config
    from pifuzz_rllib.io.pool import write_pool

    config = load_config(
        args.config,
        FLAGS,
        **_given(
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
    _output_file(args.out, args.force)
    policy = _policy_source(args.policy, domain.make_env(), args.trust_pickled_checkpoint) if args.policy else None
    start = time.perf_counter()
    pool = _fuzz_pool(config, policy, args.address, args.quiet, args.trust_pickled_checkpoint)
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


def _policy_source(spec: str, env, trust: bool = False):
    """What the oracle or fuzzer workers get for ``--policy``: a weight snapshot or a callable (a pickled RLlib
    checkpoint only with ``trust``: ``--trust-pickled-checkpoint``)."""
    from pifuzz_rllib.core.policies import is_checkpoint, load_callable

    if is_checkpoint(spec):
        from pifuzz_rllib.rllib.policy import load_checkpoint

        return load_checkpoint(spec, env.observation_space, env.action_space, trust_pickle=trust)
    import ray

    fn = load_callable(spec)
    ray.cloudpickle.register_pickle_by_value(sys.modules[fn.__module__])  # workers need not import it
    return fn


def _test(args: argparse.Namespace) -> None:
    from tqdm import tqdm

    from pifuzz_rllib.core.config import load_config
    from pifuzz_rllib.core.oracle import probe_policy
    from pifuzz_rllib.core.policies import batched
    from pifuzz_rllib.distributed.oracle_workers import Oracle, TestIncomplete
    from pifuzz_rllib.distributed.session import start_ray
    from pifuzz_rllib.io.pool import read_pool

    _output_file(args.out, args.force)
    if args.report:
        _output_folder(args.report)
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
    given = _given(given)
    if args.config:  # the user's config: the pool must be of its domain
        config = load_config(args.config, FLAGS, **given)
        pool = read_pool(args.pool, expect=config.domain.build())
    else:  # the oracle section of the shipped config of the pool's domain (whatever the pool's domain options)
        pool = read_pool(args.pool)
        config = load_config(pool.domain.name, FLAGS, **given)
    oracle_config = config.oracle
    settings = oracle_config.settings(config.seed)
    env = pool.domain.make_env()
    source = _policy_source(args.policy, env, args.trust_pickled_checkpoint)
    if callable(source):  # a checkpoint's module was checked against the pool's spaces when it was read
        probe_policy(batched(source), pool.obs[:64], env.action_space, f"policy {args.policy}", pool.domain.name)
    start_ray(args.address)
    oracle = Oracle(
        pool,
        workers=oracle_config.workers,
        num_cpus=oracle_config.num_cpus,
        resources=oracle_config.resources,
        retries=oracle_config.retries,
        stall_timeout=oracle_config.stall_timeout_s,
        start_timeout=oracle_config.start_timeout,
    )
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


def _train_pool(config, out: Path, given: str | None, address: str | None, quiet: bool) -> Path:
    """The pool D of a run: ``--pool``, else ``train.pool``, else one fuzzed into ``out/pool.parquet``."""
    from pifuzz_rllib.io.pool import write_pool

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
    from pifuzz_rllib.core.config import load_config
    from pifuzz_rllib.rllib.algo_config import check_model

    given = {
        "train.iterations": args.iterations,
        "train.test_frequency": args.test_frequency,
        "oracle.verdict": args.verdict,
        **options,
    }
    config = load_config(args.config, FLAGS, **_given(given))
    if config.train is None:
        raise PifuzzError(f"{args.config}: no train section")
    check_model(config.train.model)  # before Ray starts
    return config


def _check_run_folder(out: Path, resume: bool) -> None:
    """Refuse, before Ray starts, a ``--out`` that is not a run folder, one that holds a run (without
    ``--resume``), one without a checkpoint (with it), and one that takes no writes. Partial checkpoints (dot-named:
    a write that failed or was killed) count for nothing."""
    from pifuzz_rllib.io.runs import foreign_entries, latest_checkpoint

    if out.exists() and not out.is_dir():
        raise PifuzzError(f"{out}: is a file; --out names a run folder")
    foreign = foreign_entries(out) if out.is_dir() else []
    if foreign:
        raise PifuzzError(
            f"{out}: exists and is not a pifuzz train run folder (it holds {', '.join(foreign[:3])}"
            f"{', ...' if len(foreign) > 3 else ''}); choose another --out"
        )
    ckpt = latest_checkpoint(out)
    if resume and ckpt is None:
        raise PifuzzError(f"{out}: no checkpoint to resume from")
    if not resume and ckpt is not None:
        raise PifuzzError(f"{out}: holds a run already; pass --resume to continue it, or choose another --out")
    _output_folder(out)


def _train(args: argparse.Namespace) -> None:
    from tqdm import tqdm

    from pifuzz_rllib.distributed.session import start_ray
    from pifuzz_rllib.training import GuidedTraining

    config = _train_config(args, seed=args.seed, **{"train.pool": args.pool})
    out = Path(args.out)
    _check_run_folder(out, args.resume)
    start_ray(args.address)
    out.mkdir(parents=True, exist_ok=True)
    pool = None if args.resume else _train_pool(config, out, args.pool, args.address, args.quiet)
    run = GuidedTraining(config, args.mode, out, pool, resume=args.resume)
    t = config.train
    try:
        with tqdm(
            total=t.iterations,
            initial=run.iteration,
            desc=f"train {args.mode} {config.domain.name}",
            unit="it",
            disable=args.quiet,
        ) as bar:

            def progress(row, run) -> None:
                bugs = "-" if run.last_bugs is None else run.last_bugs
                bar.set_postfix_str(
                    f"return {row['ordinary_return_mean']:.2f} p* {row['p_star']:.3f} "
                    f"|C| {row['c_unique']}/{row['c_total']} last test bugs {bugs}",
                    refresh=False,
                )
                bar.update(row["iteration"] - bar.n)

            run.train(progress)
    finally:
        run.stop()
    last = run.records[-1] if run.records else None
    tail = f", last test: {last.bugs} bugs, expected reward {last.expected_reward:.2f}" if last else ""
    print(
        f"{run.iteration} iterations, {run.env_steps} env steps, {len(run.records)} tests, "
        f"|C| {run.train_rows[-1]['c_unique']} distinct / {run.train_rows[-1]['c_total']} total{tail} -> {out}"
    )


def _check_trial_fits(config, workers: int) -> None:
    """On a local Ray, a trial that needs more CPUs than the machine has would stay pending forever."""
    import ray

    from pifuzz_rllib.sweep import trial_resources

    need, have = sum(b.get("CPU", 0) for b in trial_resources(config, workers)), ray.cluster_resources().get("CPU", 0)
    if need > have:
        raise PifuzzError(
            f"a trial needs {need:g} CPUs (learner, {config.train.env_runners} env runners, {workers} "
            f"oracle workers) but this machine's Ray has {have:g}; pass --env-runners 0 "
            "(the learner then samples) or fewer --workers"
        )


def _sweep_plan(args: argparse.Namespace, storage: Path):
    """The sweep that ``pifuzz sweep`` starts (``--config`` and the flags), or, with ``--resume``, the one that
    ``storage`` holds."""
    from pifuzz_rllib.sweep import TUNE_FOLDER, Sweep, smoke, trial_dir

    defining = {"--config": args.config, "--pool": args.pool, "--modes": args.modes, "--seeds": args.seeds}
    defining.update({"--smoke": args.smoke or None, "--workers": args.workers, "--env-runners": args.env_runners})
    defining.update({"--iterations": args.iterations, "--test-frequency": args.test_frequency})
    if args.resume:
        given = [flag for flag, value in defining.items() if value is not None]
        if given:
            raise PifuzzError(f"--resume continues the sweep in {storage} as it was started; drop {', '.join(given)}")
        return Sweep.read(storage)
    if args.config is None:
        raise PifuzzError("--config is required (unless --resume)")
    modes, seeds = args.modes or ["guided", "standard"], args.seeds or [0, 1, 2, 3, 4]
    if (storage / TUNE_FOLDER).exists():
        raise PifuzzError(f"{storage}: holds a sweep; pass --resume to continue it, or choose another --storage")
    taken = [trial_dir(storage, m, s) for m in modes for s in seeds if trial_dir(storage, m, s).exists()]
    if taken:
        raise PifuzzError(f"{taken[0]}: exists already; choose another --storage")
    config = _train_config(args, **{"train.env_runners": args.env_runners})
    return Sweep(smoke(config) if args.smoke else config, modes, seeds, args.workers or 1, Path())


def _smoke_pool(path: Path, storage: Path) -> Path:
    """The first ``SMOKE_PAIRS`` pairs of the pool at ``path``, as ``storage/pool.parquet``."""
    from pifuzz_rllib.core.fuzzer import Pool
    from pifuzz_rllib.io.pool import read_pool, write_pool
    from pifuzz_rllib.sweep import SMOKE_PAIRS

    pool = read_pool(path)
    n = min(len(pool), SMOKE_PAIRS)
    cut = storage / "pool.parquet"
    write_pool(cut, Pool(pool.domain, pool.s_relaxed[:n], pool.s[:n], pool.obs[:n], pool.fuzz))
    return cut


def _sweep(args: argparse.Namespace) -> None:
    from pifuzz_rllib.distributed.session import cluster_address, start_ray
    from pifuzz_rllib.sweep import sweep

    if "://" in args.storage:
        raise PifuzzError(f"{args.storage}: --storage takes a folder every node mounts (e.g. NFS), not a URI")
    storage = Path(args.storage).resolve()
    plan = _sweep_plan(args, storage)
    _output_folder(storage)
    start_ray(args.address)
    if cluster_address(args.address) is None:  # a cluster may grow; a local Ray does not
        _check_trial_fits(plan.run, plan.workers)
    if not args.resume:
        storage.mkdir(parents=True, exist_ok=True)
        pool = Path(args.pool) if args.pool else None
        if pool is not None and args.smoke:
            pool = _smoke_pool(pool, storage)
        plan.pool = _train_pool(plan.run, storage, pool and str(pool), args.address, quiet=False).resolve()
    grid = sweep(plan, storage, resume=args.resume)
    failed = [r for r in grid if r.error is not None]
    last = plan.run.train.iterations
    unfinished = [r for r in grid if r.error is None and (r.metrics or {}).get("iteration", 0) < last]
    for r in grid:
        m = r.metrics or {}
        print(
            f"{r.config['mode']:8} seed {r.config['seed']}: {m.get('iteration', 0)} iterations, "
            f"return {m.get('ordinary_return_mean', float('nan')):.2f}, |C| {m.get('c_unique', 0)}"
            f"{' FAILED: ' + str(r.error).splitlines()[0] if r.error else ''}"
        )
    if unfinished:
        print(
            f"{len(unfinished)} of {len(grid)} trials unfinished; continue the sweep with "
            f"pifuzz sweep --resume --storage {storage}",
            file=sys.stderr,
        )
        raise KeyboardInterrupt
    if failed:
        raise PifuzzError(f"{len(failed)} of {len(grid)} trials failed; their folders are under {storage}")


def _summary(args: argparse.Namespace) -> None:
    from pifuzz_rllib.report import (
        checked_span,
        has_rewards,
        interval_table,
        markdown_table,
        plot_figures,
        run_folders,
        summarise,
    )

    if args.figure is not None and Path(args.figure).suffix.lstrip(".") not in FIGURE_FORMATS:
        raise PifuzzError(f"{args.figure}: the figure must end in one of .{', .'.join(FIGURE_FORMATS)}")
    if args.intervals < 1:
        raise PifuzzError(f"--intervals must be at least 1, got {args.intervals}")
    span = None if args.reward_range is None else checked_span(args.reward_range)
    if args.figure is not None:
        _output_folder(Path(args.figure).parent)
    runs = [summarise(folder) for folder in run_folders(args.runs)]
    if args.verdict is not None:
        runs = [r.under(args.verdict) for r in runs]
    print(markdown_table(runs))
    if has_rewards(runs):
        print(f"\n{interval_table(runs, args.intervals, span)}")
    if args.figure is not None:
        plot_figures(runs, args.figure, args.intervals, span)
        print(f"Fig. 1 and Fig. 2 -> {args.figure}")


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
    _output_file(args.out, force=True)  # a movie is replaced
    if args.every < 1 or args.fps < 1:
        raise PifuzzError("--every and --fps must be at least 1")
    domain, s_relaxed, s = _replay_pair(args.pool, args.pair)
    seed = load_config(args.config or domain.name).seed if args.seed is None else args.seed
    env = domain.make_env()
    source = _policy_source(args.policy, env, args.trust_pickled_checkpoint)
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
    from pifuzz_rllib.io.runs import CONFIG, latest_checkpoint

    spec = Path(args.policy)
    if (spec / "checkpoints").is_dir():
        spec = latest_checkpoint(spec) or spec
    if args.config:
        config = load_config(args.config)
    elif (spec / CONFIG).is_file():
        config = load_config(spec / CONFIG)
    else:
        raise PifuzzError(f"{args.policy}: names no run config of its own; pass --config (e.g. --config lunar-lander)")
    policy = str(spec) if spec.exists() else args.policy
    return config, _policy_source(policy, config.domain.build().make_env(), args.trust_pickled_checkpoint), policy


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


def _results(args: argparse.Namespace) -> None:
    from pifuzz_rllib.study import regenerate

    stale = regenerate(Path(args.results), check=args.check)
    if args.check and stale:
        raise PifuzzError(f"{args.results}/RESULTS.md does not match its logs in: {', '.join(stale)}")
    print(
        f"{args.results}/RESULTS.md " + ("matches its logs" if args.check else "and figures regenerated from the logs")
    )


def _pool_filter(args: argparse.Namespace) -> None:
    from pifuzz_rllib.core.config import FuzzConfig, validate
    from pifuzz_rllib.core.fuzzer import filter_pool
    from pifuzz_rllib.core.policies import batched
    from pifuzz_rllib.io.pool import read_pool, write_pool

    if not args.guard and not args.solvable_by:
        raise PifuzzError("pool filter: give --guard, --solvable-by POLICY, or both")
    _output_file(args.out, args.force)
    pool = read_pool(args.pool)
    fuzz_settings = {**pool.fuzz.get("settings", {}), "guard": args.guard, "solvable_by": args.solvable_by}
    if args.solvable_runs is not None:
        fuzz_settings["solvable_runs"] = args.solvable_runs
    settings = validate(FuzzConfig, fuzz_settings, "the pool's fuzz settings with the given filters")
    if settings.guard and not pool.domain.has_guard:
        raise PifuzzError(f"--guard: domain {pool.domain.name!r} has no π-fuzz guard")
    reference = None
    if args.solvable_by:
        source = _policy_source(args.solvable_by, pool.domain.make_env())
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


def _train_options(p: argparse.ArgumentParser, pool: str, config_required: bool = True) -> None:
    """The options ``pifuzz train`` and ``pifuzz sweep`` share."""
    p.add_argument(
        "--config",
        required=config_required,
        help="run config with a train section: a shipped config's name (lunar-lander) or a path",
    )
    p.add_argument("--iterations", type=int, help="L: training iterations (train.iterations)")
    p.add_argument("--test-frequency", type=float, help="f: test every L·f iterations (train.test_frequency)")
    p.add_argument(
        "--verdict",
        choices=["return", "return_solved", "outcome"],
        help="the verdict whose bug states enter C (oracle.verdict; tests record all three)",
    )
    p.add_argument("--pool", help=pool)
    p.add_argument("--address", help="Ray cluster to join (default: a local single-node Ray)")


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="pifuzz", description="Action-policy testing and testing-guided RL training")
    sub = p.add_subparsers(dest="command", required=True)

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
    t.add_argument("--quiet", action="store_true", help="no progress bar")
    t.set_defaults(run=_test)

    r = sub.add_parser("train", help="testing-guided training (Algorithm 1) or standard training with the same tests")
    _train_options(r, pool="pair pool D (default: train.pool, else fuzz one into OUT/pool.parquet)")
    r.add_argument("--out", required=True, help="run folder: checkpoints, logs, TensorBoard events, config")
    r.add_argument(
        "--mode",
        choices=["guided", "standard"],
        default="guided",
        help="guided: Algorithm 1; standard: p* = 0, same tests",
    )
    r.add_argument("--seed", type=int, help="seed (overrides seed)")
    r.add_argument("--resume", action="store_true", help="continue from the last checkpoint in --out")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.set_defaults(run=_train)

    w = sub.add_parser("sweep", help="a Ray Tune sweep of pifuzz train runs: modes x seeds")
    _train_options(w, pool="pair pool D shared by all trials (default: as for pifuzz train)", config_required=False)
    w.add_argument(
        "--storage",
        "--out",
        required=True,
        help="sweep folder, on storage every node mounts: one run folder per trial, and Tune's state (tune/)",
    )
    w.add_argument("--modes", nargs="+", choices=["guided", "standard"], help="default: guided standard")
    w.add_argument("--seeds", nargs="+", type=int, help="one trial per mode and seed (default: 0 1 2 3 4)")
    w.add_argument("--env-runners", type=int, help="env runners per trial (train.env_runners)")
    w.add_argument("--workers", type=int, help="oracle workers per trial (default: 1)")
    w.add_argument(
        "--smoke",
        action="store_true",
        help="every trial shrunk (2 iterations, small batches, a pool of at most 20 pairs, N = 2) to check "
        "the sweep's whole path in a minute or two",
    )
    w.add_argument(
        "--resume",
        action="store_true",
        help="continue the interrupted sweep in --storage (Tune's restore): finished trials are not run again",
    )
    w.set_defaults(run=_sweep)

    s = sub.add_parser("summary", help="a table of training runs (and the paper's Fig. 1 and Fig. 2)")
    s.add_argument("runs", nargs="+", help="run folders (pifuzz train --out), or sweep folders holding them")
    s.add_argument(
        "--figure",
        help="write Fig. 1 (mean bugs per policy per expected-reward interval) and "
        f"Fig. 2 (policies per interval) to this file (.{', .'.join(FIGURE_FORMATS)})",
    )
    s.add_argument("--intervals", type=int, default=5, help="expected-reward intervals of the figures")
    s.add_argument(
        "--reward-range",
        type=float,
        nargs=2,
        metavar=("LOW", "HIGH"),
        help="the intervals span [LOW, HIGH] (default: all expected rewards); policies outside "
        "are left out, and counted",
    )
    s.add_argument(
        "--verdict",
        choices=["return", "return_solved", "outcome"],
        help="count bugs under this verdict (default: each run's own oracle.verdict; tests record all)",
    )
    s.set_defaults(run=_summary)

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
    c.set_defaults(run=_score)

    o = sub.add_parser("results", help="regenerate RESULTS.md's tables and the figures of a study from its run logs")
    o.add_argument("results", help="a study folder (results/): <domain>/study.yaml and the runs' logs")
    o.add_argument("--check", action="store_true", help="write nothing; fail if RESULTS.md differs from the logs")
    o.set_defaults(run=_results)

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
    filt.set_defaults(run=_pool_filter)
    return p


def main(argv: list[str] | None = None) -> int:
    try:
        args = parser().parse_args(argv)
        args.run(args)
    except PifuzzError as e:
        print(f"pifuzz: error: {e}", file=sys.stderr)
        return e.exit_code
    except KeyboardInterrupt:
        print("pifuzz: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # stdout closed early (`pifuzz summary ... | head`): stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # so the exit flush cannot fail
        return 1
    except OSError as e:  # a write outside pifuzz's own writers (RLlib's checkpoint, TensorBoard) on a full disk
        from pifuzz_rllib.io.atomic import os_errno, reason

        if os_errno(e) not in DISK_ERRNOS:
            raise
        print(f"pifuzz: error: {e.filename or 'a write failed'}: {reason(e)}", file=sys.stderr)
        return EXIT_INCOMPLETE
    return 0


if __name__ == "__main__":
    sys.exit(main())
