"""RLlib RLModules (PPO, DQN) as batched numpy policies ``obs_batch -> actions``.

A :class:`PolicySnapshot` (module spec + numpy weights) is taken from a live
Algorithm or loaded from a checkpoint, shipped to the oracle workers (it
pickles), and turned into a policy there by :func:`build_policy`. The policy
does one ``forward_inference`` per call for the whole batch, reads the actions
as RLlib's module-to-env connector pipeline does (``GetActions``), and maps
Box actions to the env's bounds like ``NormalizeAndClipActions`` with RLlib's
defaults (``normalize_actions=True``, ``clip_actions=False``).

Not covered: recurrent modules, env-to-module connectors that change
observations (e.g. ``MeanStdFilter``, flattening), and non-default
``normalize_actions``/``clip_actions`` settings.

Globals: nothing here changes torch's settings or draws from its global RNG.
Torch uses all cores by default; a caller that runs one worker per core may
call ``torch.set_num_threads(1)`` in each worker.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from ray.rllib.algorithms.dqn.default_dqn_rl_module import DefaultDQNRLModule
from ray.rllib.algorithms.ppo.default_ppo_rl_module import DefaultPPORLModule
from ray.rllib.core import (
    COMPONENT_LEARNER,
    COMPONENT_LEARNER_GROUP,
    COMPONENT_RL_MODULE,
    DEFAULT_MODULE_ID,
)
from ray.rllib.core.columns import Columns
from ray.rllib.core.rl_module.rl_module import RLModule, RLModuleSpec
from ray.rllib.utils.spaces.space_utils import unsquash_action

from pifuzz_rllib.errors import PifuzzError

# Where `Algorithm.save_to_path()` puts the (learner's) single-agent RLModule.
_MODULE_IN_ALGORITHM = Path(COMPONENT_LEARNER_GROUP, COMPONENT_LEARNER, COMPONENT_RL_MODULE, DEFAULT_MODULE_ID)


@dataclasses.dataclass(frozen=True)
class PolicySnapshot:
    """An RLModule's spec and weights: what the oracle workers rebuild the policy from."""

    spec: RLModuleSpec  # picklable; builds an inference-only module
    state: dict  # module.get_state() of the inference module: numpy arrays
    algorithm: str  # "PPO" or "DQN": decides how actions are read


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _algorithm_of(module: RLModule) -> str:
    if isinstance(module, DefaultPPORLModule):
        return "PPO"
    if isinstance(module, DefaultDQNRLModule):
        return "DQN"
    raise PifuzzError(f"RLModule {type(module).__name__}: only PPO and DQN modules are supported")


def _snapshot_of(module: RLModule) -> PolicySnapshot:
    """The inference-only part of a module; the spec comes from the module's constructor arguments."""
    _, kwargs = module.get_ctor_args_and_kwargs()
    spec = RLModuleSpec(module_class=type(module), **{**kwargs, "inference_only": True})
    state = module.get_state(inference_only=True)
    return PolicySnapshot(spec=spec, state=state, algorithm=_algorithm_of(module))


def snapshot_from_algorithm(algo) -> PolicySnapshot:
    """The current policy of a built Algorithm (new API stack), e.g. after ``algo.train()``.

    Uses the local EnvRunner's inference-only module, which RLlib syncs with
    the learner's weights after every training step.
    """
    module = algo.get_module(DEFAULT_MODULE_ID)
    if module is None:
        raise PifuzzError(f"algorithm {type(algo).__name__} has no module {DEFAULT_MODULE_ID!r}")
    return _snapshot_of(module)


def _module_dir(path: Path) -> Path:
    """The single-agent RLModule checkpoint in an Algorithm, MultiRLModule or RLModule checkpoint."""
    for candidate in (path / _MODULE_IN_ALGORITHM, path / DEFAULT_MODULE_ID):
        if candidate.is_dir():
            return candidate
    return path


def _check_spaces(path, module: RLModule, observation_space, action_space) -> None:
    built = (module.observation_space, module.action_space)
    wanted = (
        module.observation_space if observation_space is None else observation_space,
        module.action_space if action_space is None else action_space,
    )
    if wanted != built:
        raise PifuzzError(
            _one_line(
                f"{path}: the checkpoint's module was built for observation space {built[0]} and "
                f"action space {built[1]}, but the environment has observation space {wanted[0]} "
                f"and action space {wanted[1]}"
            )
        )


def load_checkpoint(path, observation_space=None, action_space=None) -> PolicySnapshot:
    """The policy in an Algorithm checkpoint (``algo.save_to_path()``) or an RLModule checkpoint dir.

    If spaces are given, they must equal the ones the module was built for.
    Every failure is a one-line :class:`PifuzzError` naming ``path``.
    """
    if not Path(path).exists():
        raise PifuzzError(f"{path}: checkpoint not found")
    try:
        module = RLModule.from_checkpoint(str(_module_dir(Path(path)).resolve()))
    except Exception as e:  # RLlib raises many kinds (pickle, pyarrow, torch, ValueError)
        raise PifuzzError(_one_line(f"{path}: not an RLlib checkpoint: {type(e).__name__}: {e}")) from None
    _check_spaces(path, module, observation_space, action_space)
    return _snapshot_of(module)


class _SeededSampler:
    """Samples torch distributions from a private seeded stream, leaving torch's global RNG as it was."""

    def __init__(self, seed: int | None):
        generator = torch.Generator()
        if seed is None:
            generator.seed()
        else:
            generator.manual_seed(seed)
        self._rng_state = generator.get_state()

    def sample(self, dist) -> torch.Tensor:
        with torch.random.fork_rng(devices=[]):
            torch.set_rng_state(self._rng_state)
            actions = dist.sample()
            self._rng_state = torch.get_rng_state()
        return actions


def _build_module(snapshot: PolicySnapshot) -> RLModule:
    with torch.random.fork_rng(devices=[]):  # the weight init would draw from torch's global RNG
        module = dataclasses.replace(snapshot.spec, inference_only=True).build()
    if module.is_stateful():
        raise PifuzzError(f"RLModule {type(module).__name__}: recurrent modules are not supported")
    module.set_state(snapshot.state)  # TorchRLModule.set_state loads with strict=False
    module.eval()
    return module


def build_policy(
    snapshot: PolicySnapshot, action_space: gym.Space, greedy: bool = True, seed: int | None = None
) -> Callable[[np.ndarray], np.ndarray]:
    """A batched policy: float32 observations (B, obs_dim) -> B actions valid in ``action_space``.

    The module is built inference-only, on CPU. PPO: greedy takes the mode of
    the module's inference action distribution (argmax of the logits, or the
    Gaussian mean); ``greedy=False`` samples its exploration distribution from
    a stream seeded by ``seed``. DQN: the module's argmax-Q actions, whatever
    ``greedy`` is (epsilon-greedy exploration is part of the training, not of
    the DQN policy). Box actions are unsquashed (and clipped) to the bounds of
    ``action_space``, as RLlib does before stepping the env; Discrete actions
    are int64 (B,), Box actions float32 (B, *shape).
    """
    if not isinstance(action_space, (gym.spaces.Discrete, gym.spaces.Box)):
        raise PifuzzError(f"action space {action_space}: only Discrete and Box are supported")
    module = _build_module(snapshot)
    sampler = None if greedy else _SeededSampler(seed)

    def module_actions(obs: torch.Tensor) -> torch.Tensor:
        out = module.forward_inference({Columns.OBS: obs})
        if snapshot.algorithm == "DQN":
            return out[Columns.ACTIONS]
        inputs = out[Columns.ACTION_DIST_INPUTS]
        if sampler is None:  # the mode of RLlib's inference distribution, without building it
            if isinstance(action_space, gym.spaces.Discrete):
                return inputs.argmax(dim=-1)  # TorchCategorical.to_deterministic()
            return inputs[:, : inputs.shape[-1] // 2]  # TorchDiagGaussian.to_deterministic(): the mean
        return sampler.sample(module.get_exploration_action_dist_cls().from_logits(inputs))

    def policy(obs_batch: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            actions = module_actions(torch.from_numpy(np.asarray(obs_batch, dtype=np.float32))).numpy()
        if isinstance(action_space, gym.spaces.Discrete):
            return actions.astype(np.int64)
        return np.asarray(unsquash_action(actions, action_space), dtype=np.float32)

    policy.min_batch = _row_exact_from(module_actions, snapshot.spec.observation_space)
    return policy


PROBE_SIZES = (16, 17, 31, 32, 33, 48, 63, 64, 65, 100, 127, 128, 200, 256)


def _row_exact_from(module_actions, observation_space) -> int:
    """The smallest batch from which each row's output is independent of the batch's size.

    A matmul's float result for a row can depend on how many rows it is given
    (BLAS picks kernels by shape). The oracle pads smaller batches up to this
    size, so every episode gets the same actions whatever else is in its batch.
    If the probe finds no such size, a huge value makes the oracle pad every
    batch to its full width.
    """
    rng = np.random.default_rng(0)
    x = torch.from_numpy(rng.normal(size=(PROBE_SIZES[-1], *observation_space.shape)).astype(np.float32))
    with torch.no_grad():
        full = module_actions(x)
        shuffled = torch.flip(x, dims=[0])
        consistent = torch.equal(module_actions(shuffled), torch.flip(full, dims=[0])) and all(
            torch.equal(module_actions(x[:m]), full[:m]) for m in PROBE_SIZES
        )
    return PROBE_SIZES[0] if consistent else 2**31
