"""Sweeps of ``pifuzz train`` runs with Ray Tune: modes × seeds, e.g. the paper's 5 trials per mode.

Each trial is one ``GuidedTraining`` run in ``STORAGE/<mode>-seed<S>/`` (the same files as
``pifuzz train --out``) and reports every iteration's train-log row to Tune, which keeps
the sweep's own state in ``STORAGE/tune/``. A trial reserves a placement group with one
bundle for its learner, one per env runner and one per oracle worker, so its RLlib runners
and oracle workers are scheduled inside it and trials never starve each other; Tune runs as
many trials at once as the cluster holds. ``STORAGE`` must be a folder every node can reach
(shared storage on a cluster).

An interrupted sweep resumes through Tune's restore (``resume=True``): finished trials are
not run again, and a trial that was cut short continues from its newest checkpoint.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import yaml
from ray import tune

from pifuzz_rllib.core.config import RunConfig, validate
from pifuzz_rllib.core.errors import PifuzzError
from pifuzz_rllib.io.atomic import write_text
from pifuzz_rllib.io.runs import latest_checkpoint
from pifuzz_rllib.training import SCALARS, GuidedTraining

TUNE_FOLDER = "tune"  # Tune's experiment state, inside the sweep's storage folder
SWEEP_FILE = "sweep.yaml"  # what the sweep runs, so --resume runs the same
SMOKE_PAIRS = 20
REPORTED = ("iteration", "env_steps", *SCALARS, "tests_in_flight")
# --smoke caps these hyperparameters where a config sets them (PPO's batch and epochs; DQN's learning start).
SMOKE_CAPS = {
    "train_batch_size_per_learner": 256,
    "minibatch_size": 64,
    "num_epochs": 1,
    "num_steps_sampled_before_learning_starts": 256,
}


@dataclasses.dataclass
class Sweep:
    """What a sweep runs: the run config of its trials (seed aside), modes × seeds, workers per trial, D."""

    run: RunConfig
    modes: list[str]
    seeds: list[int]
    workers: int
    pool: Path

    def write(self, storage: Path) -> None:
        raw = {
            "modes": self.modes,
            "seeds": self.seeds,
            "workers": self.workers,
            "pool": str(self.pool),
            "config": self.run.model_dump(mode="json"),
        }
        write_text(storage / SWEEP_FILE, yaml.safe_dump(raw, sort_keys=False))

    @classmethod
    def read(cls, storage: Path) -> Sweep:
        path = storage / SWEEP_FILE
        if not path.is_file() or not (storage / TUNE_FOLDER).is_dir():
            raise PifuzzError(f"{storage}: holds no sweep to resume (no {SWEEP_FILE} and {TUNE_FOLDER}/)")
        try:
            raw = yaml.safe_load(path.read_text())
            run = validate(RunConfig, raw["config"], str(path))
            return cls(run, list(raw["modes"]), [int(x) for x in raw["seeds"]], int(raw["workers"]), Path(raw["pool"]))
        except (yaml.YAMLError, KeyError, TypeError, ValueError) as e:
            raise PifuzzError(f"{path}: not a sweep file ({type(e).__name__}: {e})") from None


def trial_dir(out: Path, mode: str, seed: int) -> Path:
    return out / f"{mode}-seed{seed}"


def trial_resources(run: RunConfig, workers: int) -> list[dict[str, float]]:
    """The placement-group bundles of one trial: learner, env runners, oracle workers."""
    oracle = {"CPU": run.oracle.num_cpus, **run.oracle.resources}
    return [{"CPU": 1.0}] + [{"CPU": 1.0}] * run.train.env_runners + [oracle] * workers


def smoke(run: RunConfig) -> RunConfig:
    """``run`` shrunk to check a sweep's whole path in a minute or two: 2 iterations with a test and a
    checkpoint after each, small batches, a pool of at most ``SMOKE_PAIRS`` pairs, N = 2."""
    t, o = run.train, run.oracle
    hp = {k: min(v, SMOKE_CAPS[k]) if k in SMOKE_CAPS else v for k, v in t.hyperparameters.items()}
    train = t.model_copy(
        update={
            "iterations": 2,
            "test_frequency": 0.5,
            "checkpoint_every": 1,
            "envs_per_env_runner": min(t.envs_per_env_runner, 2),
            "hyperparameters": hp,
        }
    )
    oracle = o.model_copy(
        update={"runs": min(o.runs, 2), "reset_episodes": min(o.reset_episodes, 2), "batch": min(o.batch, 16)}
    )
    fuzz = run.fuzz.model_copy(update={"pairs": min(run.fuzz.pairs, SMOKE_PAIRS)})
    return run.model_copy(update={"train": train, "oracle": oracle, "fuzz": fuzz})


def sweep(plan: Sweep, storage: Path, resume: bool = False):
    """Run every (mode, seed) trial of ``plan`` with Tune, or resume the sweep in ``storage``; returns the
    ``ResultGrid``."""
    storage = storage.resolve()
    run, workers = plan.run, plan.workers

    def trial(params: dict[str, Any]) -> None:
        config = run.model_copy(
            update={"seed": params["seed"], "oracle": run.oracle.model_copy(update={"workers": workers})}
        )
        out = trial_dir(storage, params["mode"], params["seed"])
        again = latest_checkpoint(out) is not None  # a trial cut short: continue from its newest checkpoint
        training = GuidedTraining(config, params["mode"], out, None if again else plan.pool, resume=again)
        try:
            if training.iteration >= config.train.iterations and training.train_rows:  # it had finished
                tune.report({k: training.train_rows[-1][k] for k in REPORTED})
            training.train(lambda row, _: tune.report({k: row[k] for k in REPORTED}))
        finally:
            training.stop()

    trainable = tune.with_resources(trial, tune.PlacementGroupFactory(trial_resources(run, workers)))
    if resume:
        tuner = tune.Tuner.restore(str(storage / TUNE_FOLDER), trainable, resume_unfinished=True, resume_errored=True)
    else:
        plan.write(storage)
        tuner = tune.Tuner(
            trainable,
            param_space={"mode": tune.grid_search(plan.modes), "seed": tune.grid_search(plan.seeds)},
            run_config=tune.RunConfig(name=TUNE_FOLDER, storage_path=str(storage), verbose=1),
        )
    return tuner.fit()
