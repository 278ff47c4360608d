"""The ego-attention PPO and DQN modules: order invariance, presence masking, RLlib training and the oracle's policy."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest
import torch
from ray.rllib.algorithms.dqn.dqn_learner import QF_PREDS
from ray.rllib.core.columns import Columns
from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig
from ray.rllib.core.rl_module.rl_module import RLModuleSpec

from pifuzz_rllib.core.config import load_config
from pifuzz_rllib.core.errors import PifuzzError
from pifuzz_rllib.rllib.attention import EgoAttentionDQNModule, EgoAttentionPPOModule
from pifuzz_rllib.rllib.policy import build_policy, load_checkpoint, snapshot_from_algorithm

VEHICLES, FEATURES = 5, 5  # highway's Kinematics observation: 5 rows of presence, x, y, vx, vy


def _module(vf_share_layers: bool = False, inference_only: bool = False, dqn: bool = False):
    if dqn:
        from ray.rllib.algorithms.dqn import DQNConfig
        from ray.rllib.algorithms.dqn.dqn_catalog import DQNCatalog

        defaults, catalog = DQNConfig().model_config, {"catalog_class": DQNCatalog}
    else:
        defaults, catalog = dataclasses.asdict(DefaultModelConfig()), {}
    model_config = defaults | {
        "fcnet_hiddens": [32, 32],
        "vf_share_layers": vf_share_layers,
        "ego_attention": {"features": FEATURES, "embed": 16, "heads": 2},
    }
    space = gym.spaces.Box(-1, 1, (VEHICLES * FEATURES,), np.float32)
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(0)
        return RLModuleSpec(
            module_class=EgoAttentionDQNModule if dqn else EgoAttentionPPOModule,
            observation_space=space,
            action_space=gym.spaces.Discrete(5),
            model_config=model_config,
            inference_only=inference_only,
            **catalog,
        ).build()


def _scenes(n: int = 8, present: int = VEHICLES) -> np.ndarray:
    rows = np.random.default_rng(0).uniform(-1, 1, (n, VEHICLES, FEATURES)).astype(np.float32)
    rows[..., 0] = (np.arange(VEHICLES) < present).astype(np.float32)
    return rows


def _logits(module, rows: np.ndarray) -> np.ndarray:
    """PPO's action logits, or DQN's Q-values."""
    with torch.no_grad():
        obs = torch.from_numpy(rows.reshape(len(rows), -1))
        if isinstance(module, EgoAttentionDQNModule):
            return module.compute_q_values({Columns.OBS: obs})[QF_PREDS].numpy()
        return module.forward_inference({Columns.OBS: obs})[Columns.ACTION_DIST_INPUTS].numpy()


@pytest.mark.parametrize("dqn", [False, True], ids=["ppo", "dqn"])
def test_the_order_of_the_other_vehicles_does_not_matter(dqn):
    module, rows = _module(dqn=dqn), _scenes()
    shuffled = rows[:, [0, 3, 1, 4, 2]]  # the ego stays first
    np.testing.assert_allclose(_logits(module, shuffled), _logits(module, rows), atol=1e-5)
    ego_moved = rows[:, [1, 0, 2, 3, 4]]  # the ego is the query: moving it changes the scene
    assert not np.allclose(_logits(module, ego_moved), _logits(module, rows), atol=1e-3)


@pytest.mark.parametrize("dqn", [False, True], ids=["ppo", "dqn"])
def test_absent_vehicles_are_masked_and_present_ones_are_read(dqn):
    module, rows = _module(dqn=dqn), _scenes(present=3)
    junk = rows.copy()
    junk[:, 3:, 1:] = 7.0  # features of the two absent rows (presence 0)
    np.testing.assert_allclose(_logits(module, junk), _logits(module, rows), atol=1e-6)
    moved = rows.copy()
    moved[:, 2, 1:] += 0.5  # a present vehicle
    assert not np.allclose(_logits(module, moved), _logits(module, rows), atol=1e-4)


@pytest.mark.parametrize("vf_share_layers", [False, True])
def test_inference_only_module_holds_exactly_the_learners_inference_weights(vf_share_layers):
    learner, inference = _module(vf_share_layers), _module(vf_share_layers, inference_only=True)
    weights = learner.get_state(inference_only=True)
    assert set(weights) == set(inference.get_state())
    assert any(k.startswith("encoder.critic_encoder") for k in learner.get_state()) == (not vf_share_layers)
    inference.set_state(weights)
    rows = _scenes()
    np.testing.assert_array_equal(_logits(inference, rows), _logits(learner, rows))


def test_ego_attention_needs_heads_that_divide_embed():
    with pytest.raises(PifuzzError, match="not a multiple of heads"):
        load_config("configs/highway.yaml", **{"train.ego_attention": {"features": 5, "embed": 15, "heads": 2}})


ALGORITHMS = {
    "PPO": {"train_batch_size_per_learner": 32, "minibatch_size": 16, "num_epochs": 1},
    "DQN": {
        "train_batch_size_per_learner": 16,
        "num_steps_sampled_before_learning_starts": 16,
        "target_network_update_freq": 8,
    },
}


@pytest.mark.parametrize("algorithm", sorted(ALGORITHMS))
def test_a_run_with_ego_attention_trains_and_the_oracle_acts_as_its_module(ray_session, tmp_path, algorithm):
    from pifuzz_rllib.rllib.algo_config import algorithm_config, register_training_env

    run = load_config(
        "configs/highway.yaml",
        **{
            "train.algorithm": algorithm,
            "train.ego_attention": {"features": FEATURES},
            "train.env_runners": 0,
            "train.envs_per_env_runner": 1,
            "train.hyperparameters": ALGORITHMS[algorithm],
        },
    )
    domain = run.domain.build()
    config = algorithm_config(run, register_training_env(domain, run.seed))
    algo = config.reporting(min_sample_timesteps_per_iteration=32).build_algo()  # DQN's default: 1000 steps
    try:
        before = snapshot_from_algorithm(algo).state
        algo.train()
        module = algo.get_module()
        assert type(module) is {"PPO": EgoAttentionPPOModule, "DQN": EgoAttentionDQNModule}[algorithm]
        after = snapshot_from_algorithm(algo)
        assert any(not np.array_equal(before[k], after.state[k]) for k in before)  # it trained
        env = domain.make_env()
        obs = np.stack([env.reset(seed=s)[0] for s in range(4)])
        greedy = _logits(module, obs.reshape(len(obs), VEHICLES, FEATURES)).argmax(axis=-1)
        np.testing.assert_array_equal(build_policy(after, env.action_space)(obs), greedy)
        algo.save_to_path(str(tmp_path))
        loaded = load_checkpoint(tmp_path, env.observation_space, env.action_space, trust_pickle=True)
        np.testing.assert_array_equal(build_policy(loaded, env.action_space)(obs), greedy)
    finally:
        algo.stop()


def test_dqn_modules_have_one_attention_encoder_and_its_target_copy():
    learner, inference = _module(dqn=True), _module(dqn=True, inference_only=True)
    learner.make_target_networks()
    assert (learner.encoder, learner._target_encoder) in learner.get_target_network_pairs()
    target = learner._target_encoder.state_dict()
    assert any(k.startswith("net.attention.") for k in target)
    assert all(torch.equal(v, learner.encoder.state_dict()[k]) for k, v in target.items())
    assert set(learner.get_state(inference_only=True)) == set(inference.get_state())
    inference.set_state(learner.get_state(inference_only=True))
    rows = _scenes()
    np.testing.assert_array_equal(_logits(inference, rows), _logits(learner, rows))
