"""RLlib RLModules as batched numpy policies: PPO (Discrete, Box) and DQN, live and from checkpoints."""

from __future__ import annotations

import dataclasses
import logging
import pickle

import gymnasium as gym
import numpy as np
import pyarrow as pa
import pytest
import torch
from ray.rllib.core.columns import Columns

from pifuzz_rllib.core.errors import PifuzzError
from pifuzz_rllib.io.files import read_parquet, write_parquet
from pifuzz_rllib.io.runs import TENSOR_SCHEMA, tensor_table, tensors
from pifuzz_rllib.rllib.policy import (
    build_policy,
    load_checkpoint,
    per_observation,
    snapshot_arrays,
    snapshot_from_algorithm,
    snapshot_from_arrays,
)


def snapshot_table(snapshot):
    return tensor_table(snapshot_arrays(snapshot))


def snapshot_from_table(like, table, where):
    return snapshot_from_arrays(like, tensors(table, where), where)


B = 16


def _build(config_cls, env: str, **env_runners):
    config = (
        config_cls()
        .environment(env)
        .env_runners(num_env_runners=0, **env_runners)
        .rl_module(model_config={"fcnet_hiddens": [16, 16]})
    )
    if config_cls.__name__ == "PPOConfig":
        config = config.training(train_batch_size_per_learner=64, minibatch_size=32, num_epochs=1)
    return config.build_algo()


@pytest.fixture(scope="module")
def ppo_cartpole(ray_session):
    from ray.rllib.algorithms.ppo import PPOConfig

    algo = _build(PPOConfig, "CartPole-v1")
    yield algo
    algo.stop()


@pytest.fixture(scope="module")
def ppo_pendulum(ray_session):
    from ray.rllib.algorithms.ppo import PPOConfig

    algo = _build(PPOConfig, "Pendulum-v1")
    yield algo
    algo.stop()


@pytest.fixture(scope="module")
def dqn_cartpole(ray_session):
    from ray.rllib.algorithms.dqn import DQNConfig

    algo = _build(DQNConfig, "CartPole-v1")
    yield algo
    algo.stop()


def _obs(space: gym.Space, seed: int = 0) -> np.ndarray:
    """B observations of moderate size (CartPole's bounds are too wide to sample from)."""
    return np.random.default_rng(seed).normal(size=(B, *space.shape)).astype(np.float32)


def _forward(algo, obs: np.ndarray) -> dict:
    with torch.no_grad():
        return algo.get_module().forward_inference({Columns.OBS: torch.from_numpy(obs)})


def _logits_argmax(algo, obs):
    return _forward(algo, obs)[Columns.ACTION_DIST_INPUTS].numpy().argmax(axis=-1)


def test_ppo_discrete_greedy_is_argmax_of_logits(ppo_cartpole):
    space = ppo_cartpole.get_module().action_space
    obs = _obs(ppo_cartpole.get_module().observation_space)
    actions = build_policy(snapshot_from_algorithm(ppo_cartpole), space)(obs)
    assert actions.dtype == np.int64 and actions.shape == (B,)
    np.testing.assert_array_equal(actions, _logits_argmax(ppo_cartpole, obs))


def test_ppo_box_greedy_is_unsquashed_mean(ppo_pendulum):
    from ray.rllib.utils.spaces.space_utils import unsquash_action

    space = ppo_pendulum.get_module().action_space
    obs = _obs(ppo_pendulum.get_module().observation_space) * 3  # some means fall outside [-1, 1]
    actions = build_policy(snapshot_from_algorithm(ppo_pendulum), space)(obs)
    mean = _forward(ppo_pendulum, obs)[Columns.ACTION_DIST_INPUTS].numpy()[:, :1]
    assert actions.dtype == np.float32 and actions.shape == (B, 1)
    np.testing.assert_allclose(actions, unsquash_action(mean, space), rtol=1e-6)
    assert all(space.contains(a) for a in actions)


def test_ppo_box_stochastic_is_seeded(ppo_pendulum):
    space = ppo_pendulum.get_module().action_space
    snapshot = snapshot_from_algorithm(ppo_pendulum)
    obs = _obs(ppo_pendulum.get_module().observation_space)
    first = build_policy(snapshot, space, greedy=False, seed=1)
    a1 = first(obs)
    np.testing.assert_array_equal(a1, build_policy(snapshot, space, greedy=False, seed=1)(obs))
    assert not np.allclose(a1, build_policy(snapshot, space, greedy=False, seed=2)(obs))
    assert not np.allclose(a1, first(obs)), "each call draws new noise"
    assert not np.allclose(a1, build_policy(snapshot, space)(obs))
    assert all(space.contains(a) for a in a1)


def test_the_fuzzers_policy_moves_sample_the_policy_one_observation_at_a_time(ppo_cartpole):
    module = ppo_cartpole.get_module()
    snapshot = snapshot_from_algorithm(ppo_cartpole)
    obs = _obs(module.observation_space)
    move = per_observation(snapshot, module.observation_space, module.action_space, seed=4)
    batch = build_policy(snapshot, module.action_space, greedy=False, seed=4)
    assert [move(o) for o in obs] == [batch(o[None])[0] for o in obs]  # the same seeded stream, row by row
    assert {int(move(obs[0])) for _ in range(60)} == {0, 1}, "sampled, not the argmax"
    assert per_observation(len, module.observation_space, module.action_space, seed=4) is len  # callables as given


def test_policy_leaves_torch_global_rng_alone(ppo_pendulum):
    torch.manual_seed(0)
    expected = torch.rand(3)
    torch.manual_seed(0)
    module = ppo_pendulum.get_module()
    policy = build_policy(snapshot_from_algorithm(ppo_pendulum), module.action_space, greedy=False)
    policy(_obs(module.observation_space))
    assert torch.equal(torch.rand(3), expected)


def test_dqn_actions_are_the_modules_argmax_q(dqn_cartpole):
    space = dqn_cartpole.get_module().action_space
    obs = _obs(dqn_cartpole.get_module().observation_space)
    snapshot = snapshot_from_algorithm(dqn_cartpole)
    assert snapshot.algorithm == "DQN"
    expected = _forward(dqn_cartpole, obs)[Columns.ACTIONS].numpy()
    np.testing.assert_array_equal(build_policy(snapshot, space)(obs), expected)
    np.testing.assert_array_equal(build_policy(snapshot, space, greedy=False, seed=3)(obs), expected)


@pytest.mark.parametrize("algo_name", ["ppo_cartpole", "ppo_pendulum", "dqn_cartpole"])
@pytest.mark.parametrize("greedy", [True, False])
def test_batch_gives_one_valid_action_per_observation(request, algo_name, greedy):
    algo = request.getfixturevalue(algo_name)
    space = algo.get_module().action_space
    actions = build_policy(snapshot_from_algorithm(algo), space, greedy=greedy, seed=0)(
        _obs(algo.get_module().observation_space)
    )
    assert len(actions) == B
    assert all(space.contains(a) for a in actions)


def test_snapshot_after_training_has_the_new_weights(ppo_cartpole):
    space = ppo_cartpole.get_module().action_space
    obs = _obs(ppo_cartpole.get_module().observation_space)
    before = snapshot_from_algorithm(ppo_cartpole)
    ppo_cartpole.train()
    after = snapshot_from_algorithm(ppo_cartpole)
    assert any(not np.array_equal(before.state[k], after.state[k]) for k in before.state)
    fresh = build_policy(pickle.loads(pickle.dumps(after)), space)
    np.testing.assert_array_equal(fresh(obs), _logits_argmax(ppo_cartpole, obs))


@pytest.mark.parametrize("algo_name", ["ppo_cartpole", "ppo_pendulum", "dqn_cartpole"])
def test_checkpoint_round_trip(request, tmp_path, algo_name):
    algo = request.getfixturevalue(algo_name)
    module = algo.get_module()
    obs = _obs(module.observation_space)
    algo.save_to_path(str(tmp_path))
    live = build_policy(snapshot_from_algorithm(algo), module.action_space)(obs)
    loaded = load_checkpoint(tmp_path, module.observation_space, module.action_space, trust_pickle=True)
    assert loaded.spec.inference_only and set(loaded.state) == set(module.get_state())
    np.testing.assert_array_equal(build_policy(loaded, module.action_space)(obs), live)
    module_dir = tmp_path / "learner_group" / "learner" / "rl_module" / "default_policy"
    bare = load_checkpoint(module_dir, trust_pickle=True)
    np.testing.assert_array_equal(build_policy(bare, module.action_space)(obs), live)


def test_missing_checkpoint_is_a_one_line_error(tmp_path):
    missing = tmp_path / "no_such_checkpoint"
    with pytest.raises(PifuzzError, match="checkpoint not found") as err:
        load_checkpoint(missing)
    assert str(missing) in str(err.value) and "\n" not in str(err.value)


def test_checkpoint_on_other_spaces_is_a_one_line_error(ppo_cartpole, tmp_path):
    ppo_cartpole.save_to_path(str(tmp_path))
    bipedal_obs = gym.spaces.Box(-np.inf, np.inf, (24,), np.float32)
    with pytest.raises(PifuzzError) as err:
        load_checkpoint(tmp_path, observation_space=bipedal_obs, trust_pickle=True)
    message = str(err.value)
    assert str(tmp_path) in message and "\n" not in message
    assert "(4,)" in message and "(24,)" in message
    assert "Algorithm checkpoint" not in message  # it is one; the filter hint is for bare modules


@pytest.fixture(scope="module")
def ppo_pendulum_filtered(ray_session):
    """PPO whose env runner normalises observations with RLlib's MeanStdFilter (stats from one iteration)."""
    from ray.rllib.algorithms.ppo import PPOConfig

    from pifuzz_rllib.rllib.algo_config import mean_std_filter

    algo = _build(PPOConfig, "Pendulum-v1", env_to_module_connector=mean_std_filter)
    algo.train()
    yield algo
    algo.stop()


def _rllib_filtered(algo, obs: np.ndarray) -> np.ndarray:
    """``obs`` through the runner's own MeanStdFilter connector, frozen."""
    (connector,) = [c for c in algo.env_runner._env_to_module.connectors if type(c).__name__ == "MeanStdFilter"]
    return connector._filters[None](obs, update=False)


def test_filtered_policy_normalises_observations_as_the_runner_does(ppo_pendulum_filtered):
    from ray.rllib.utils.spaces.space_utils import unsquash_action

    algo = ppo_pendulum_filtered
    space = algo.get_module().action_space
    snapshot = snapshot_from_algorithm(algo)
    assert snapshot.obs_filter["running_stats"][0]["num_pushes"] >= 64
    obs = _obs(gym.spaces.Box(-1, 1, (3,))) * 2
    normalised = _rllib_filtered(algo, obs)
    assert not np.allclose(normalised, obs)
    mean = _forward(algo, normalised)[Columns.ACTION_DIST_INPUTS].numpy()[:, :1]
    actions = build_policy(pickle.loads(pickle.dumps(snapshot)), space)(obs)
    np.testing.assert_array_equal(actions, np.asarray(unsquash_action(mean, space), dtype=np.float32))
    unfiltered = dataclasses.replace(snapshot, obs_filter=None)
    assert not np.allclose(build_policy(unfiltered, space)(obs), actions)


def test_filtered_policy_keeps_its_stats_frozen(ppo_pendulum_filtered):
    algo = ppo_pendulum_filtered
    snapshot = snapshot_from_algorithm(algo)
    policy = build_policy(snapshot, algo.get_module().action_space)
    obs = _obs(gym.spaces.Box(-1, 1, (3,)))
    first = policy(obs)
    policy(obs * 50)  # observations far from the training stats would move updated stats
    np.testing.assert_array_equal(policy(obs), first)


def test_filtered_checkpoint_round_trip(ppo_pendulum_filtered, tmp_path):
    algo = ppo_pendulum_filtered
    space = algo.get_module().action_space
    obs = _obs(gym.spaces.Box(-1, 1, (3,))) * 2
    algo.save_to_path(str(tmp_path))
    env_space = gym.make("Pendulum-v1").observation_space  # the env's raw space, as the CLI passes it
    loaded = load_checkpoint(tmp_path, env_space, space, trust_pickle=True)
    assert loaded.obs_filter is not None
    live = build_policy(snapshot_from_algorithm(algo), space)(obs)
    np.testing.assert_array_equal(build_policy(loaded, space)(obs), live)


def test_bare_module_of_a_filtered_run_points_to_the_algorithm_checkpoint(ppo_pendulum_filtered, tmp_path):
    algo = ppo_pendulum_filtered
    algo.save_to_path(str(tmp_path))
    env_space = gym.make("Pendulum-v1").observation_space
    module_dir = tmp_path / "learner_group" / "learner" / "rl_module" / "default_policy"
    with pytest.raises(PifuzzError, match="load its Algorithm checkpoint") as err:
        load_checkpoint(module_dir, env_space, algo.get_module().action_space, trust_pickle=True)
    assert "\n" not in str(err.value)


def test_unfiltered_snapshots_carry_no_filter(ppo_cartpole, dqn_cartpole, tmp_path):
    assert snapshot_from_algorithm(ppo_cartpole).obs_filter is None
    assert snapshot_from_algorithm(dqn_cartpole).obs_filter is None
    dqn_cartpole.save_to_path(str(tmp_path))
    assert load_checkpoint(tmp_path, trust_pickle=True).obs_filter is None


def test_an_unknown_observation_connector_is_refused(ray_session):
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.connectors.env_to_module import FlattenObservations

    algo = _build(
        PPOConfig, "CartPole-v1", env_to_module_connector=lambda env, spaces=None, device=None: FlattenObservations()
    )
    try:
        with pytest.raises(PifuzzError, match="FlattenObservations.*not supported"):
            snapshot_from_algorithm(algo)
    finally:
        algo.stop()


@pytest.mark.parametrize("name", ["ppo_pendulum_filtered", "ppo_cartpole", "dqn_cartpole"])
def test_a_snapshot_on_disk_acts_as_the_live_one(request, tmp_path, name):
    """A checkpoint keeps the policy of a test in flight as typed rows: read back, it is the same policy."""
    algo = request.getfixturevalue(name)
    live = snapshot_from_algorithm(algo)
    write_parquet(tmp_path / "s.parquet", snapshot_table(live))
    like = _zeroed(live)  # a snapshot of the same module and filter, with other values
    assert any(not np.array_equal(like.state[k], live.state[k]) for k in live.state)
    read = snapshot_from_table(like, read_parquet(tmp_path / "s.parquet", TENSOR_SCHEMA), "s.parquet")
    assert read.state.keys() == live.state.keys()
    assert all(np.array_equal(read.state[k], live.state[k]) for k in live.state)
    assert read.obs_filter == live.obs_filter  # RLlib's running stats, encoded back as RLlib encodes them
    if name == "ppo_pendulum_filtered":  # the stats came from the file, not from ``like``
        assert live.obs_filter is not None and like.obs_filter != live.obs_filter
    space = algo.get_module().action_space
    obs = _obs(algo.get_module().observation_space) * 0.5
    np.testing.assert_array_equal(build_policy(read, space)(obs), build_policy(live, space)(obs))


def _zeroed(snapshot):
    """``snapshot`` with zero weights and zero filter stats."""
    from ray.rllib.utils.filter import _deserialize_ndarray, _serialize_ndarray

    obs_filter = snapshot.obs_filter and {
        **snapshot.obs_filter,
        "running_stats": [
            {
                k: 0 if k.startswith("num") else _serialize_ndarray(np.zeros_like(_deserialize_ndarray(v)))
                for k, v in stat.items()
            }
            for stat in snapshot.obs_filter["running_stats"]
        ],
    }
    state = {k: np.zeros_like(v) for k, v in snapshot.state.items()}
    return dataclasses.replace(snapshot, state=state, obs_filter=obs_filter)


def test_a_snapshot_of_another_module_is_refused_in_one_line(ppo_cartpole, dqn_cartpole, ppo_pendulum_filtered):
    table = snapshot_table(snapshot_from_algorithm(ppo_cartpole))
    for like in (snapshot_from_algorithm(dqn_cartpole), snapshot_from_algorithm(ppo_pendulum_filtered)):
        with pytest.raises(PifuzzError, match="does not fit the run's module") as err:
            snapshot_from_table(like, table, "s.parquet")
        assert "\n" not in str(err.value)
    extra = pa.concat_tables([table, snapshot_table(snapshot_from_algorithm(dqn_cartpole))])
    with pytest.raises(PifuzzError, match="belongs to no array"):
        snapshot_from_table(snapshot_from_algorithm(ppo_cartpole), extra, "s.parquet")
    rows = table.to_pylist()
    for dtype in ("|O", "no such dtype"):
        rows[0]["dtype"] = dtype
        with pytest.raises(PifuzzError, match="only numeric arrays are read"):
            snapshot_from_table(snapshot_from_algorithm(ppo_cartpole), pa.Table.from_pylist(rows, TENSOR_SCHEMA), "s")


def test_rllibs_own_rlmodule_config_notice_is_dropped_and_other_notices_kept():
    from ray._common.deprecation import deprecation_warning
    from ray.rllib.algorithms.ppo.torch.default_ppo_torch_rl_module import DefaultPPOTorchRLModule
    from ray.rllib.core.rl_module.rl_module import RLModuleSpec

    import pifuzz_rllib.rllib  # noqa: F401  (installs the filter)

    seen: list[str] = []
    handler = logging.Handler()
    handler.emit = lambda record: seen.append(record.getMessage())
    logger = logging.getLogger("ray._common.deprecation")
    logger.addHandler(handler)
    try:
        spec = RLModuleSpec(
            module_class=DefaultPPOTorchRLModule,
            observation_space=gym.spaces.Box(-1.0, 1.0, (3,)),
            action_space=gym.spaces.Discrete(2),
            model_config={"fcnet_hiddens": [8]},
        )
        spec.build()
        deprecation_warning(old="some_other_api")
    finally:
        logger.removeHandler(handler)
    assert not any("RLModuleConfig" in m for m in seen)
    assert any("some_other_api" in m for m in seen)
