"""What the ``pifuzz`` commands share: exit codes, the flags behind config overrides, output checks, and
the policy and pool sources."""

from __future__ import annotations

import errno
import sys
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
    "fuzz.search": "--search",
    "fuzz.seconds": "--seconds",
    "fuzz.ct": "--ct",
    "fuzz.fmb": "--fmb",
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


DOMAIN_HELP = (
    "a plugin domain (MODULE:CLASS or path/to/file.py:CLASS) whose files to read: it is imported, which runs its "
    "code; pifuzz never imports one that a file names (repeatable)"
)


def add_domain_option(p) -> None:
    """``--domain PLUGIN``, for commands that read files of a plugin domain without a config naming it."""
    p.add_argument("--domain", action="append", metavar="PLUGIN", help=DOMAIN_HELP)


def name_domains(specs: list[str] | None) -> None:
    """Import the plugin domains the user named with ``--domain``, so that files of theirs can be read."""
    from pifuzz_rllib.core import domains

    for spec in specs or []:
        if not domains.is_spec(spec):
            raise PifuzzError(f"--domain {spec!r}: expected MODULE:CLASS or path/to/file.py:CLASS")
        domains.domain_class(spec)


def set_options(options: dict) -> dict:
    """The config overrides the user gave: options left unset on the command line are dropped."""
    return {k: v for k, v in options.items() if v is not None}


def output_file(path: str, force: bool = False) -> None:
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


def output_folder(path: str | Path) -> None:
    """Refuse, before any work, an output folder (or where it would be created) that takes no writes."""
    from pifuzz_rllib.io.atomic import check_writable, existing_folder

    check_writable(existing_folder(path))


def policy_source(spec: str, env, trust: bool = False):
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


def fuzz_pool(config, policy, address: str | None, quiet: bool, trust: bool = False):
    """π-fuzz with a progress bar: in this process, or on Ray workers (``fuzz.workers``, ``address``). A line on
    stderr says so when pairs stop coming (``fuzzer.PoolBuilder``)."""
    from tqdm import tqdm

    domain = config.domain.build()
    spec = config.fuzz.solvable_by
    reference = None if spec is None else policy_source(spec, domain.make_env(), trust)
    with tqdm(total=config.fuzz.pairs, desc=f"fuzz {domain.name}", unit="pair", disable=quiet) as bar:

        def progress(n: int) -> None:
            bar.update(n - bar.n)

        def notice(line: str) -> None:
            tqdm.write(f"pifuzz fuzz: {line}", file=sys.stderr)

        if config.fuzz.workers == 1 and not address:
            return _fuzz_here(domain, config, policy, progress, reference, notice)
        from pifuzz_rllib.distributed.fuzz_workers import fuzz_on_workers
        from pifuzz_rllib.distributed.session import start_ray

        start_ray(address)
        fuzz = config.fuzz
        return fuzz_on_workers(domain, fuzz, config.seed, fuzz.workers, policy, progress, reference, notice)


def _fuzz_here(domain, config, policy, progress, reference, notice):
    """π-fuzz in this process; RLlib is imported only if a policy is a checkpoint's weights."""
    from pifuzz_rllib.core.fuzzer import fuzz
    from pifuzz_rllib.core.policies import batched

    if all(p is None or callable(p) for p in (policy, reference)):
        judge = None if reference is None else batched(reference)
        return fuzz(domain, config.fuzz, config.seed, policy, progress, judge, notice)
    from pifuzz_rllib.distributed.fuzz_workers import fuzz_from

    return fuzz_from(domain, config.fuzz, config.seed, policy, progress, reference, notice)
