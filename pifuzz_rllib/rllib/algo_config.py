"""The RLlib AlgorithmConfig of a run: PPO or DQN with explicit resources, the run's seed, our callbacks and
the training env (the domain's env under a ``BugStartWrapper``, or a ``BatchVectorEnv`` of a batched domain),
registered with RLlib by name."""

from __future__ import annotations

import dataclasses
import itertools
from typing import Any

from ray.rllib.algorithms.dqn import DQNConfig
from ray.rllib.algorithms.ppo import PPOConfig
from ray.rllib.connectors.env_to_module import MeanStdFilter
from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig
from ray.rllib.core.rl_module.rl_module import RLModuleSpec
from ray.tune.registry import register_env

from pifuzz_rllib.core.config import RunConfig
from pifuzz_rllib.core.domains.base import Domain
from pifuzz_rllib.core.errors import PifuzzError
from pifuzz_rllib.rllib import callbacks as guided
from pifuzz_rllib.rllib.attention import MODULES
from pifuzz_rllib.rllib.batch_env import BatchVectorEnv
from pifuzz_rllib.rllib.callbacks import GuidedAlgorithmCallbacks


def check_model(model: dict[str, Any]) -> None:
    """Refuse ``train.model`` keys that are not fields of RLlib's ``DefaultModelConfig``, in one line."""
    unknown = sorted(set(model) - {f.name for f in dataclasses.fields(DefaultModelConfig)})
    if unknown:
        raise PifuzzError(f"train.model: unknown RLlib model option(s) {unknown}; see DefaultModelConfig")


def env_name(domain: Domain) -> str:
    return f"pifuzz-{domain.name}"


def register_training_env(domain: Domain, seed: int) -> str:
    """Register the domain's training env (with a ``BugStartWrapper``) with RLlib; returns its name."""
    made = itertools.count()  # numbers the sub-envs a runner process makes, in order

    def creator(ctx) -> guided.BugStartWrapper | BatchVectorEnv:
        if domain.batched() and "num_envs" in ctx:  # RLlib's vector_entry_point call (see algorithm_config)
            return BatchVectorEnv(domain, domain.batch(int(ctx["num_envs"])), seed)
        return guided.make_training_env(domain, seed, getattr(ctx, "worker_index", 0), next(made))

    register_env(env_name(domain), creator)
    return env_name(domain)


def mean_std_filter(env=None, spaces=None, device=None):
    """RLlib's running mean/std observation filter, as an env-to-module connector (``train.mean_std_filter``)."""
    return MeanStdFilter()


def algorithm_config(run: RunConfig, env: str, callbacks: type | None = None):
    """The RLlib AlgorithmConfig of ``run.train``: explicit resources, our callbacks, the run's seed.

    ``callbacks``: a subclass of ``GuidedAlgorithmCallbacks`` to use instead of it.
    """
    check_model(run.train.model)
    t = run.train
    config = (PPOConfig() if t.algorithm == "PPO" else DQNConfig()).environment(env)
    # Explicit runners: PPO's default of 2 runners (3 CPUs) stays pending on a 2-CPU machine.
    # No sample timeout: at RLlib's 60 s a slow env on a loaded machine (intersection, highway) has
    # its batch dropped, so the iteration trains on fewer steps and the run no longer follows its seed.
    config = config.env_runners(
        num_env_runners=t.env_runners, num_envs_per_env_runner=t.envs_per_env_runner, sample_timeout_s=None
    )
    if run.domain.build().batched():  # the runner's sub-envs step in one call (rllib/batch_env.py)
        config = config.env_runners(gym_env_vectorize_mode="vector_entry_point")
    if t.mean_std_filter:
        config = config.env_runners(env_to_module_connector=mean_std_filter)
    config = config.learners(num_learners=0).callbacks(callbacks or GuidedAlgorithmCallbacks).debugging(seed=run.seed)
    if t.ego_attention is not None:
        config = config.rl_module(rl_module_spec=RLModuleSpec(module_class=MODULES[t.algorithm]))
    model = dict(t.model) | ({"ego_attention": t.ego_attention.model_dump()} if t.ego_attention else {})
    try:
        config = config.training(**t.hyperparameters).rl_module(model_config=model)
    except (TypeError, ValueError) as e:
        raise PifuzzError(f"train.hyperparameters / train.model: {' '.join(str(e).split())}") from None
    return config
