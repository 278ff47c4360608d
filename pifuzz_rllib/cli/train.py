"""``pifuzz train`` (one run of Algorithm 1, or of standard training with the same tests) and ``pifuzz sweep``
(a Ray Tune sweep of such runs)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pifuzz_rllib.cli.common import FLAGS, fuzz_pool, output_folder, set_options
from pifuzz_rllib.core.errors import PifuzzError


def train_options(p: argparse.ArgumentParser, pool: str, config_required: bool = True) -> None:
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


def train_pool(config, out: Path, given: str | None, address: str | None, quiet: bool) -> Path:
    """The pool D of a run: ``--pool``, else ``train.pool``, else one fuzzed into ``out/pool.parquet``."""
    from pifuzz_rllib.io.pool import write_pool

    path = given or config.train.pool
    if path is not None:
        return Path(path)
    path = out / "pool.parquet"
    if path.exists():  # fuzzed by an earlier start of this run
        return path
    print(f"no pool given: fuzzing {config.fuzz.pairs} pairs for {config.domain.name} into {path}", file=sys.stderr)
    write_pool(path, fuzz_pool(config, None, address, quiet))
    return path


def train_config(args: argparse.Namespace, **options):
    """The run config of ``pifuzz train`` / ``sweep``, which must have a train section."""
    from pifuzz_rllib.core.config import load_config
    from pifuzz_rllib.rllib.algo_config import check_model

    given = {
        "train.iterations": args.iterations,
        "train.test_frequency": args.test_frequency,
        "oracle.verdict": args.verdict,
        **options,
    }
    config = load_config(args.config, FLAGS, **set_options(given))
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
    output_folder(out)


def _train(args: argparse.Namespace) -> None:
    from tqdm import tqdm

    from pifuzz_rllib.distributed.session import start_ray
    from pifuzz_rllib.training import GuidedTraining

    config = train_config(args, seed=args.seed, **{"train.pool": args.pool})
    out = Path(args.out)
    _check_run_folder(out, args.resume)
    start_ray(args.address)
    out.mkdir(parents=True, exist_ok=True)
    pool = None if args.resume else train_pool(config, out, args.pool, args.address, args.quiet)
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
    config = train_config(args, **{"train.env_runners": args.env_runners})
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
    output_folder(storage)
    start_ray(args.address)
    if cluster_address(args.address) is None:  # a cluster may grow; a local Ray does not
        _check_trial_fits(plan.run, plan.workers)
    if not args.resume:
        storage.mkdir(parents=True, exist_ok=True)
        pool = Path(args.pool) if args.pool else None
        if pool is not None and args.smoke:
            pool = _smoke_pool(pool, storage)
        plan.pool = train_pool(plan.run, storage, pool and str(pool), args.address, quiet=False).resolve()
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


def add_parsers(sub) -> None:
    """``train`` and ``sweep``."""
    from pifuzz_rllib.io.runs import MODES

    r = sub.add_parser(
        "train", help="testing-guided training (Algorithm 1), standard training with the same tests, or the control arm"
    )
    train_options(r, pool="pair pool D (default: train.pool, else fuzz one into OUT/pool.parquet)")
    r.add_argument("--out", required=True, help="run folder: checkpoints, logs, TensorBoard events, config")
    r.add_argument(
        "--mode",
        choices=MODES,
        default="guided",
        help="guided: Algorithm 1; standard: p* = 0, same tests; control: guided's p*, but episodes start at s "
        "states of D drawn uniformly (bug or not) instead of states of C",
    )
    r.add_argument("--seed", type=int, help="seed (overrides seed)")
    r.add_argument("--resume", action="store_true", help="continue from the last checkpoint in --out")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.set_defaults(run=_train)

    w = sub.add_parser("sweep", help="a Ray Tune sweep of pifuzz train runs: modes x seeds")
    train_options(w, pool="pair pool D shared by all trials (default: as for pifuzz train)", config_required=False)
    w.add_argument(
        "--storage",
        "--out",
        required=True,
        help="sweep folder, on storage every node mounts: one run folder per trial, and Tune's state (tune/)",
    )
    w.add_argument("--modes", nargs="+", choices=MODES, help="default: guided standard")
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
