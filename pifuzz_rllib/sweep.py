"""Sweeps of ``pifuzz train`` runs with Ray Tune: modes × seeds, e.g. the paper's 5 trials per mode.

Each trial is one ``GuidedTraining`` run in ``OUT/<mode>-seed<S>/`` (the same files as
``pifuzz train --out``) and reports every iteration's train-log row to Tune. A trial
reserves a placement group with one bundle for its learner, one per env runner and
one per oracle worker, so its RLlib runners and oracle workers are scheduled inside
it and trials never starve each other; Tune runs as many trials at once as the
cluster holds. ``OUT`` must be on storage that every node can reach.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ray import tune

from pifuzz_rllib.core.config import RunConfig
from pifuzz_rllib.training import GuidedTraining

REPORTED = (
    "iteration",
    "env_steps",
    "episode_return_mean",
    "ordinary_return_mean",
    "p_star",
    "bug_starts",
    "bug_start_steps",
    "c_unique",
    "c_total",
    "tests_in_flight",
)


def trial_dir(out: Path, mode: str, seed: int) -> Path:
    return out / f"{mode}-seed{seed}"


def trial_resources(run: RunConfig, workers: int) -> list[dict[str, float]]:
    """The placement-group bundles of one trial: learner, env runners, oracle workers."""
    oracle = {"CPU": run.oracle.num_cpus, **run.oracle.resources}
    return [{"CPU": 1.0}] + [{"CPU": 1.0}] * run.train.env_runners + [oracle] * workers


def sweep(run: RunConfig, modes: list[str], seeds: list[int], pool: Path, out: Path, workers: int = 1):
    """Run every (mode, seed) trial with Tune; returns the ``ResultGrid``."""
    out = out.resolve()

    def trial(params: dict[str, Any]) -> None:
        config = run.model_copy(
            update={"seed": params["seed"], "oracle": run.oracle.model_copy(update={"workers": workers})}
        )
        training = GuidedTraining(config, params["mode"], trial_dir(out, params["mode"], params["seed"]), pool)
        try:
            training.train(lambda row, _: tune.report({k: row[k] for k in REPORTED}))
        finally:
            training.stop()

    resources = tune.PlacementGroupFactory(trial_resources(run, workers))
    tuner = tune.Tuner(
        tune.with_resources(trial, resources),
        param_space={"mode": tune.grid_search(modes), "seed": tune.grid_search(seeds)},
        run_config=tune.RunConfig(name="tune", storage_path=str(out), verbose=1),
    )
    return tuner.fit()
