"""The ego-attention PPO module: order invariance, presence masking, RLlib training and the oracle's policy."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest
import torch
from ray.rllib.core.columns import Columns
from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig
from ray.rllib.core.rl_module.rl_module import RLModuleSpec

from pifuzz_rllib.attention import EgoAttentionPPOModule
from pifuzz_rllib.config import load_config
from pifuzz_rllib.errors import PifuzzError
from pifuzz_rllib.rllib_policy import build_policy, load_checkpoint, snapshot_from_algorithm

VEHICLES, FEATURES = 5, 5  # highway's Kinematics observation: 5 rows of presence, x, y, vx, vy


def _module(vf_share_layers: bool = False, inference_only: bool = False):
    model_config = dataclasses.asdict(DefaultModelConfig()) | {
        "fcnet_hiddens": [32, 32], "vf_share_layers": vf_share_layers,
        "ego_attention": {"features": FEATURES, "embed": 16, "heads": 2},
    }
    space = gym.spaces.Box(-1, 1, (VEHICLES * FEATURES,), np.float32)
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(0)
        return RLModuleSpec(module_class=EgoAttentionPPOModule, observation_space=space,
                            action_space=gym.spaces.Discrete(5), model_config=model_config,
                            inference_only=inference_only).build()


def _scenes(n: int = 8, present: int = VEHICLES) -> np.ndarray:
    rows = np.random.default_rng(0).uniform(-1, 1, (n, VEHICLES, FEATURES)).astype(np.float32)
    rows[..., 0] = (np.arange(VEHICLES) < present).astype(np.float32)
    return rows


def _logits(module, rows: np.ndarray) -> np.ndarray:
    with torch.no_grad():
        obs = torch.from_numpy(rows.reshape(len(rows), -1))
        return module.forward_inference({Columns.OBS: obs})[Columns.ACTION_DIST_INPUTS].numpy()


def test_the_order_of_the_other_vehicles_does_not_matter():
    module, rows = _module(), _scenes()
    shuffled = rows[:, [0, 3, 1, 4, 2]]  # the ego stays first
    np.testing.assert_allclose(_logits(module, shuffled), _logits(module, rows), atol=1e-5)
    ego_moved = rows[:, [1, 0, 2, 3, 4]]  # the ego is the query: moving it changes the scene
    assert not np.allclose(_logits(module, ego_moved), _logits(module, rows), atol=1e-3)


def test_absent_vehicles_are_masked_and_present_ones_are_read():
    module, rows = _module(), _scenes(present=3)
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


def test_ego_attention_is_for_ppo_and_needs_heads_that_divide_embed():
    with pytest.raises(PifuzzError, match="ego_attention is for PPO"):
        load_config("configs/goto-object.yaml", **{"train.ego_attention": {"features": 3}})
    with pytest.raises(PifuzzError, match="not a multiple of heads"):
        load_config("configs/highway.yaml", **{"train.ego_attention": {"features": 5, "embed": 15, "heads": 2}})


def test_a_ppo_run_with_ego_attention_trains_and_the_oracle_acts_as_its_module(ray_session, tmp_path):
    from pifuzz_rllib.training import algorithm_config, register_training_env

    run = load_config("configs/highway.yaml", **{
        "train.ego_attention": {"features": FEATURES}, "train.env_runners": 0, "train.envs_per_env_runner": 1,
        "train.hyperparameters.train_batch_size_per_learner": 32, "train.hyperparameters.minibatch_size": 16,
        "train.hyperparameters.num_epochs": 1,
    })
    domain = run.domain.build()
    algo = algorithm_config(run, register_training_env(domain, run.seed), callbacks=None).build_algo()
    try:
        before = snapshot_from_algorithm(algo).state
        algo.train()
        module = algo.get_module()
        assert isinstance(module, EgoAttentionPPOModule)
        after = snapshot_from_algorithm(algo)
        assert any(not np.array_equal(before[k], after.state[k]) for k in before)  # it trained
        env = domain.make_env()
        obs = np.stack([env.reset(seed=s)[0] for s in range(4)])
        greedy = _logits(module, obs.reshape(len(obs), VEHICLES, FEATURES)).argmax(axis=-1)
        np.testing.assert_array_equal(build_policy(after, env.action_space)(obs), greedy)
        algo.save_to_path(str(tmp_path))
        loaded = load_checkpoint(tmp_path, env.observation_space, env.action_space)
        np.testing.assert_array_equal(build_policy(loaded, env.action_space)(obs), greedy)
    finally:
        algo.stop()
