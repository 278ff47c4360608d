"""RLlib RLModules (PPO, DQN) as batched numpy policies ``obs_batch -> actions``.

A :class:`PolicySnapshot` (module spec + numpy weights) is taken from a live
Algorithm or loaded from a checkpoint, shipped to the oracle workers (it
pickles), and turned into a policy there by :func:`build_policy`. The policy
does one ``forward_inference`` per call for the whole batch, reads the actions
as RLlib's module-to-env connector pipeline does (``GetActions``), and maps
Box actions to the env's bounds like ``NormalizeAndClipActions`` with RLlib's
defaults (``normalize_actions=True``, ``clip_actions=False``).

If the env runners filter observations with RLlib's ``MeanStdFilter``
env-to-module connector, the snapshot carries the filter's running stats as
they were when it was taken (the local runner's, merged from all runners), and
the policy applies them frozen, with RLlib's own filter code, before the
module. Any other connector that the env-to-module pipeline adds to RLlib's
defaults is refused.

A snapshot's weights and filter stats also go to disk as typed rows
(:func:`snapshot_arrays`, :func:`snapshot_from_arrays`, ``io.runs``): a
checkpoint keeps its policy, and the policy of a test still in flight, that way,
without pickle; :func:`read_run_policy` rebuilds such a policy from the run's
config.

:func:`resolve` turns whatever the user gave (a callable, ``MODULE:FUNCTION``,
a checkpoint, a snapshot) into a batched policy; :func:`per_observation` into
the fuzzer's ``obs -> action``.

Not covered: recurrent modules, and non-default
``normalize_actions``/``clip_actions`` settings.

Globals: nothing here changes torch's settings or draws from its global RNG.
Torch uses all cores by default; a caller that runs one worker per core may
call ``torch.set_num_threads(1)`` in each worker.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
import tree
from ray.rllib.algorithms.dqn.default_dqn_rl_module import DefaultDQNRLModule
from ray.rllib.algorithms.ppo.default_ppo_rl_module import DefaultPPORLModule
from ray.rllib.connectors.connector_v2 import ConnectorV2
from ray.rllib.core import (
    COMPONENT_ENV_RUNNER,
    COMPONENT_ENV_TO_MODULE_CONNECTOR,
    COMPONENT_LEARNER,
    COMPONENT_LEARNER_GROUP,
    COMPONENT_RL_MODULE,
    DEFAULT_MODULE_ID,
)
from ray.rllib.core.columns import Columns
from ray.rllib.core.distribution.torch.torch_distribution import TorchCategorical, TorchDiagGaussian
from ray.rllib.core.rl_module.rl_module import RLModule, RLModuleSpec
from ray.rllib.env import INPUT_ENV_SINGLE_SPACES
from ray.rllib.utils.filter import MeanStdFilter, RunningStat, _deserialize_ndarray, _serialize_ndarray
from ray.rllib.utils.spaces.space_utils import unsquash_action

from pifuzz_rllib.core.config import RunConfig, load_config
from pifuzz_rllib.core.domains.base import Domain
from pifuzz_rllib.core.errors import PifuzzError
from pifuzz_rllib.core.policies import BatchPolicy, Policy, batched, is_checkpoint, load_callable
from pifuzz_rllib.io.runs import ALGORITHM_IN_CHECKPOINT, CONFIG, POLICY_IN_CHECKPOINT, POLICY_KIND, read_tensors
from pifuzz_rllib.rllib.algo_config import algorithm_config, env_name

# Where `Algorithm.save_to_path()` puts the (learner's) single-agent RLModule.
_MODULE_IN_ALGORITHM = Path(COMPONENT_LEARNER_GROUP, COMPONENT_LEARNER, COMPONENT_RL_MODULE, DEFAULT_MODULE_ID)
# ... and the env runner's env-to-module connector pipeline.
_ENV_TO_MODULE_IN_ALGORITHM = Path(COMPONENT_ENV_RUNNER, COMPONENT_ENV_TO_MODULE_CONNECTOR)
# The connectors of RLlib's default env-to-module pipeline: none changes an observation's values.
_DEFAULT_ENV_TO_MODULE = frozenset(
    {
        "AddObservationsFromEpisodesToBatch",
        "AddTimeDimToBatchAndZeroPad",
        "AddStatesFromEpisodesToBatch",
        "AgentToModuleMapping",
        "BatchIndividualItems",
        "NumpyToTensor",
    }
)


@dataclasses.dataclass(frozen=True)
class PolicySnapshot:
    """An RLModule's spec and weights: what the oracle workers rebuild the policy from."""

    spec: RLModuleSpec  # picklable; builds an inference-only module
    state: dict  # module.get_state() of the inference module: numpy arrays
    algorithm: str  # "PPO" or "DQN": decides how actions are read
    obs_filter: dict | None = None  # RLlib MeanStdFilter connector state (agent None's), if the runners filter


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _algorithm_of(module: RLModule) -> str:
    if isinstance(module, DefaultPPORLModule):
        return "PPO"
    if isinstance(module, DefaultDQNRLModule):
        return "DQN"
    raise PifuzzError(f"RLModule {type(module).__name__}: only PPO and DQN modules are supported")


def _snapshot_of(module: RLModule, obs_filter: dict | None = None) -> PolicySnapshot:
    """The inference-only part of a module; the spec comes from the module's constructor arguments."""
    _, kwargs = module.get_ctor_args_and_kwargs()
    spec = RLModuleSpec(module_class=type(module), **{**kwargs, "inference_only": True})
    state = module.get_state(inference_only=True)
    return PolicySnapshot(spec=spec, state=state, algorithm=_algorithm_of(module), obs_filter=obs_filter)


def _obs_filter_of(pipeline, where: str) -> dict | None:
    """The MeanStdFilter state in an env-to-module connector pipeline, or None if it has no filter."""
    names = [type(c).__name__ for c in pipeline.connectors]
    unknown = sorted(set(names) - _DEFAULT_ENV_TO_MODULE - {"MeanStdFilter"})
    if unknown:
        raise PifuzzError(f"{where}: env-to-module connector(s) {unknown} are not supported; only MeanStdFilter is")
    if "MeanStdFilter" not in names:
        return None
    return pipeline.get_state()["MeanStdFilter"][None]


def _mean_std_filter(state: dict) -> MeanStdFilter:
    """RLlib's filter object with the connector's running stats (as ``MeanStdFilter.set_state`` builds it)."""
    f = MeanStdFilter(
        state["shape"], demean=state["de_mean_to_zero"], destd=state["de_std_to_one"], clip=state["clip_by_value"]
    )
    f.running_stats = tree.unflatten_as(f.shape, [RunningStat.from_state(r) for r in state["running_stats"]])
    return f


def snapshot_from_algorithm(algo) -> PolicySnapshot:
    """The current policy of a built Algorithm (new API stack), e.g. after ``algo.train()``.

    Uses the local EnvRunner's inference-only module, which RLlib syncs with
    the learner's weights after every training step.
    """
    module = algo.get_module(DEFAULT_MODULE_ID)
    if module is None:
        raise PifuzzError(f"algorithm {type(algo).__name__} has no module {DEFAULT_MODULE_ID!r}")
    # The local runner's pipeline: RLlib merges every runner's filter stats into it after each iteration.
    pipeline = dict(algo.env_runner.get_checkpointable_components())[COMPONENT_ENV_TO_MODULE_CONNECTOR]
    return _snapshot_of(module, _obs_filter_of(pipeline, f"algorithm {type(algo).__name__}"))


# -- snapshots as typed rows (``io.runs.TENSOR_SCHEMA``) ---------------------------------

# A RunningStat's state (RLlib's ``to_state``) holds its counts and four arrays, the arrays as RLlib's
# base64 npy strings: the rows hold them decoded, and reading encodes them back with RLlib's own codec.
_STAT_COUNTS = ("num_pushes", "num_pushes_delta")
_STAT_ARRAYS = ("mean_array", "mean_delta_array", "sum_sq_diff_array", "sum_sq_diff_delta_array")


def snapshot_arrays(snapshot: PolicySnapshot) -> dict[str, np.ndarray]:
    """A snapshot's weights and MeanStdFilter stats as named arrays (its spec is the run's, not stored)."""
    arrays = {f"module/{k}": v for k, v in snapshot.state.items()}
    for i, stat in enumerate(snapshot.obs_filter["running_stats"] if snapshot.obs_filter else []):
        arrays |= {f"filter/{i}/{k}": np.int64(stat[k]) for k in _STAT_COUNTS}
        arrays |= {f"filter/{i}/{k}": _deserialize_ndarray(stat[k]) for k in _STAT_ARRAYS}
    return arrays


def snapshot_from_arrays(like: PolicySnapshot, arrays: dict[str, np.ndarray], where: str) -> PolicySnapshot:
    """``like`` (a snapshot of the same run's module) with the weights and filter stats of ``arrays``.

    Every array must have ``like``'s name, shape and dtype: arrays of another module or filter are refused.
    """
    arrays = dict(arrays)

    def take(name: str, want) -> np.ndarray:
        got, want = arrays.pop(name, None), np.asarray(want)
        if got is None or got.shape != want.shape or got.dtype != want.dtype:
            raise PifuzzError(f"{where}: {name} is missing or does not fit the run's module and filter")
        return got

    state = {k: take(f"module/{k}", v) for k, v in like.state.items()}
    obs_filter = None
    if like.obs_filter is not None:
        stats = [
            {
                **{k: int(take(f"filter/{i}/{k}", np.int64(old[k]))) for k in _STAT_COUNTS},
                **{k: _serialize_ndarray(take(f"filter/{i}/{k}", _deserialize_ndarray(old[k]))) for k in _STAT_ARRAYS},
            }
            for i, old in enumerate(like.obs_filter["running_stats"])
        ]
        obs_filter = {**like.obs_filter, "running_stats": stats}
    if arrays:
        raise PifuzzError(f"{where}: {sorted(arrays)[0]} belongs to no array of the run's module or filter")
    return dataclasses.replace(like, state=state, obs_filter=obs_filter)


def policy_template(run: RunConfig, domain: Domain) -> PolicySnapshot:
    """The policy that ``run``'s env runners build (``domain`` is ``run``'s), with fresh weights: what its
    saved policies must fit."""
    env = domain.make_env()
    return snapshot_template(algorithm_config(run, env_name(domain)), env.observation_space, env.action_space)


def read_run_policy(ckpt: Path) -> PolicySnapshot:
    """The policy of a ``pifuzz train`` checkpoint, from its typed rows and the run's config (nothing is
    unpickled)."""
    run = load_config(ckpt / CONFIG, import_plugins=False)
    domain, path = run.domain.build(), ckpt / POLICY_IN_CHECKPOINT
    _, arrays = read_tensors(path, POLICY_KIND, domain)
    return snapshot_from_arrays(policy_template(run, domain), arrays, str(path))


def _module_dir(path: Path) -> Path:
    """The single-agent RLModule checkpoint in an Algorithm, MultiRLModule or RLModule checkpoint."""
    for candidate in (path / _MODULE_IN_ALGORITHM, path / DEFAULT_MODULE_ID):
        if candidate.is_dir():
            return candidate
    return path


def _filtered_space(observation_space: gym.spaces.Box, obs_filter: dict) -> gym.spaces.Box:
    """What RLlib's MeanStdFilter connector makes of the env's observation space (the module's input)."""
    clip = obs_filter["clip_by_value"]
    if not clip:
        return observation_space
    return gym.spaces.Box(-clip, clip, shape=observation_space.shape, dtype=observation_space.dtype)


def _check_spaces(path, snapshot: PolicySnapshot, observation_space, action_space, bare: bool) -> None:
    built, obs_filter = (snapshot.spec.observation_space, snapshot.spec.action_space), snapshot.obs_filter
    if observation_space is not None and obs_filter is not None:
        observation_space = _filtered_space(observation_space, obs_filter)
    wanted = (
        built[0] if observation_space is None else observation_space,
        built[1] if action_space is None else action_space,
    )
    if wanted != built:
        # A bare RLModule checkpoint of a filtered run lacks the filter's stats, and with them its output space.
        hint = (
            "; if the run filtered observations (train.mean_std_filter), load its Algorithm checkpoint"
            if bare and wanted[0] != built[0]
            else ""
        )
        raise PifuzzError(
            _one_line(
                f"{path}: the checkpoint's module was built for observation space {built[0]} and "
                f"action space {built[1]}, but the environment has observation space {wanted[0]} "
                f"and action space {wanted[1]}{hint}"
            )
        )


PICKLE_REFUSED = (
    "is an RLlib checkpoint, which RLlib's loader reads by unpickling (that runs any code its files hold); "
    "refused unless you trust it: pass --trust-pickled-checkpoint (trust_pickle=True) for a checkpoint you made "
    "or trust, or give a pifuzz train checkpoint (RUN/checkpoints/iteration_NNNNNN, read as typed data)"
)


def load_checkpoint(path, observation_space=None, action_space=None, trust_pickle: bool = False) -> PolicySnapshot:
    """The policy in a ``pifuzz train`` checkpoint, an Algorithm checkpoint (``algo.save_to_path()``) or an
    RLModule checkpoint dir.

    A ``pifuzz train`` checkpoint is read from its typed files (``policy.parquet``, ``config.yaml``): no
    pickle. RLlib's own checkpoints (and ``pifuzz train`` ones written before it kept ``policy.parquet``)
    go through RLlib's loader, which unpickles (``class_and_ctor_args.pkl`` and others): they are refused
    unless ``trust_pickle`` is set, and nothing in the folder is read before that.
    If spaces are given, they must equal the ones the module was built for.
    An Algorithm checkpoint also gives the env runner's MeanStdFilter stats,
    if it filtered observations; a bare RLModule checkpoint holds none.
    Every failure is a one-line :class:`PifuzzError` naming ``path``.
    """
    if not Path(path).exists():
        raise PifuzzError(f"{path}: checkpoint not found")
    if (Path(path) / POLICY_IN_CHECKPOINT).is_file():
        snapshot = read_run_policy(Path(path))
        _check_spaces(path, snapshot, observation_space, action_space, bare=False)
        return snapshot
    if not trust_pickle:
        raise PifuzzError(f"{path}: {PICKLE_REFUSED}")
    if (Path(path) / ALGORITHM_IN_CHECKPOINT).is_dir():
        path = Path(path) / ALGORITHM_IN_CHECKPOINT
    connectors = Path(path) / _ENV_TO_MODULE_IN_ALGORITHM
    try:
        module = RLModule.from_checkpoint(str(_module_dir(Path(path)).resolve()))
        pipeline = ConnectorV2.from_checkpoint(str(connectors.resolve())) if connectors.is_dir() else None
    except Exception as e:  # RLlib raises many kinds (pickle, pyarrow, torch, ValueError)
        raise PifuzzError(_one_line(f"{path}: not an RLlib checkpoint: {type(e).__name__}: {e}")) from None
    snapshot = _snapshot_of(module, None if pipeline is None else _obs_filter_of(pipeline, str(path)))
    _check_spaces(path, snapshot, observation_space, action_space, bare=pipeline is None)
    return snapshot


def snapshot_template(algo_config, observation_space: gym.Space, action_space: gym.Space) -> PolicySnapshot:
    """The policy that an env runner of ``algo_config`` builds for an env of these spaces, with fresh weights
    and filter stats: what a snapshot on disk of such a run must fit (``snapshot_from_arrays``).

    Built as ``SingleAgentEnvRunner`` builds its pipeline and module, without Ray or an env.
    """
    spaces = {INPUT_ENV_SINGLE_SPACES: (observation_space, action_space)}
    pipeline = algo_config.build_env_to_module_connector(spaces=spaces)
    spaces[DEFAULT_MODULE_ID] = (pipeline.observation_space, action_space)
    spec = algo_config.get_rl_module_spec(spaces=spaces, inference_only=True)
    return _snapshot_of(_built(spec), _obs_filter_of(pipeline, "the run's env-to-module connectors"))


def sample_rows(dist_cls: type, inputs: np.ndarray, rngs: list[np.random.Generator]) -> np.ndarray:
    """One action per row of ``inputs`` (the module's action-distribution inputs), drawn from RLlib's exploration
    distribution ``dist_cls`` with that row's generator in ``rngs``: each row alone, in Python floats, so a row's
    action depends on its inputs and its generator only, never on the other rows of the batch.

    Categorical: the inverse CDF of softmax(logits) at a uniform draw; diagonal Gaussian: mean + std · a normal draw.
    """
    rows = np.asarray(inputs, dtype=np.float64)
    if issubclass(dist_cls, TorchCategorical):
        out = np.empty(len(rows), dtype=np.int64)
        for i, (logits, rng) in enumerate(zip(rows.tolist(), rngs)):
            top = max(logits)
            weights = [math.exp(x - top) for x in logits]
            u, cdf = rng.random() * math.fsum(weights), 0.0
            out[i] = len(weights) - 1
            for a, w in enumerate(weights):
                cdf += w
                if u < cdf:
                    out[i] = a
                    break
        return out
    if issubclass(dist_cls, TorchDiagGaussian):
        half = rows.shape[1] // 2
        noise = [rng.standard_normal(half).tolist() for rng in rngs]
        return np.array(
            [[m + math.exp(s) * z for m, s, z in zip(r[:half], r[half:], n)] for r, n in zip(rows.tolist(), noise)],
            dtype=np.float32,
        )
    raise PifuzzError(f"sampled actions from a {dist_cls.__name__} distribution are not supported")


def _built(spec: RLModuleSpec) -> RLModule:
    with torch.random.fork_rng(devices=[]):  # the weight init would draw from torch's global RNG
        return spec.build()


def _build_module(snapshot: PolicySnapshot) -> RLModule:
    module = _built(dataclasses.replace(snapshot.spec, inference_only=True))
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
    Gaussian mean); ``greedy=False`` samples its exploration distribution,
    each row with its generator in ``rngs`` (the oracle's: one per episode), or
    all rows from one stream seeded by ``seed`` (``sample_rows``). DQN: the module's argmax-Q actions, whatever
    ``greedy`` is (epsilon-greedy exploration is part of the training, not of
    the DQN policy). Box actions are unsquashed (and clipped) to the bounds of
    ``action_space``, as RLlib does before stepping the env; Discrete actions
    are int64 (B,), Box actions float32 (B, *shape).
    """
    if not isinstance(action_space, (gym.spaces.Discrete, gym.spaces.Box)):
        raise PifuzzError(f"action space {action_space}: only Discrete and Box are supported")
    module = _build_module(snapshot)
    sampled = not greedy and snapshot.algorithm != "DQN"
    own = np.random.default_rng(seed)  # the rows' stream when the caller gives no generators
    dist_cls = module.get_exploration_action_dist_cls() if sampled else None
    obs_filter = None if snapshot.obs_filter is None else _mean_std_filter(snapshot.obs_filter)

    def module_actions(obs: torch.Tensor) -> torch.Tensor:
        # RLlib's forward_inference walks every submodule to set eval mode on each call (a quarter of a small
        # MLP's call); the module is in eval mode from the start, so its _forward_inference runs the same ops.
        out = module._forward_inference({Columns.OBS: obs})
        if snapshot.algorithm == "DQN":
            return out[Columns.ACTIONS]
        inputs = out[Columns.ACTION_DIST_INPUTS]
        if sampled:
            return inputs
        if isinstance(action_space, gym.spaces.Discrete):  # the mode of RLlib's inference distribution
            return inputs.argmax(dim=-1)  # TorchCategorical.to_deterministic()
        return inputs[:, : inputs.shape[-1] // 2]  # TorchDiagGaussian.to_deterministic(): the mean

    def policy(obs_batch: np.ndarray, rngs: list[np.random.Generator] | None = None) -> np.ndarray:
        obs = np.asarray(obs_batch, dtype=np.float32)
        if obs_filter is not None:  # frozen: the oracle does not update the training stats
            obs = obs_filter(obs, update=False)
        with torch.no_grad():
            actions = module_actions(torch.from_numpy(obs)).numpy()
        if sampled:
            actions = sample_rows(dist_cls, actions, [own] * len(obs) if rngs is None else rngs)
        if isinstance(action_space, gym.spaces.Discrete):
            return actions.astype(np.int64)
        return np.asarray(unsquash_action(actions, action_space), dtype=np.float32)

    policy.min_batch = _row_exact_from(module_actions, snapshot.spec.observation_space)
    policy.sampled = sampled  # it takes one generator per row (``rngs``): see oracle.action_seed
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


def per_observation(source: Any, observation_space, action_space, seed: int) -> Policy:
    """``obs -> action`` for the fuzzer's policy moves: a callable as is; weights (``PolicySnapshot``) sample
    the policy's exploration distribution from a stream seeded by ``seed`` (π-fuzz's policy moves are stochastic).
    A checkpoint path is read as ``resolve`` reads it (no pickled checkpoint).
    """
    if callable(source):
        return source
    batch = resolve(source, observation_space, action_space, greedy=False, seed=seed)
    return lambda obs: batch(np.asarray(obs)[None])[0]


def resolve(
    source: Any,
    observation_space=None,
    action_space=None,
    greedy: bool = True,
    seed: int | None = None,
    trust_pickle: bool = False,
) -> BatchPolicy:
    """A batched policy (obs batch -> action batch) from what the user gave.

    ``source`` is a callable, a ``MODULE:FUNCTION`` string, a checkpoint
    directory (``load_checkpoint``: a pickled RLlib one only with ``trust_pickle``),
    or a ``PolicySnapshot`` (weights from a learner).
    """
    if callable(source):
        return batched(source)
    if isinstance(source, str) and not is_checkpoint(source):
        return batched(load_callable(source))
    if isinstance(source, (str, Path)):
        source = load_checkpoint(source, observation_space, action_space, trust_pickle)
    return build_policy(source, action_space, greedy=greedy, seed=seed)
