"""Ego-attention PPO and DQN RLModules for highway-env's Kinematics observations (``train.ego_attention``).

The architecture of Leurent & Mercat, "Social Attention for Autonomous
Decision-Making in Dense Traffic" (2019), as rl-agents configures it for
intersection-v0: every vehicle's feature row (the ego first) goes through a
shared embedding MLP; the ego's embedding queries all present vehicles with
multi-head attention (``torch.nn.MultiheadAttention``); the result, averaged
with the ego's embedding, is the latent that RLlib's heads read. An MLP
sees a fixed slot order and must learn every slot's role; attention is
invariant to the order of the other vehicles.

Each is RLlib's default module with the encoder swapped: PPO's laid out as
RLlib's actor-critic encoders are (``encoder.actor_encoder`` and
``encoder.critic_encoder``), DQN's one encoder that RLlib's target network
copies (rl-agents trains DQN with it on intersection-v0). So inference-only
modules, weight sync, target networks, checkpoints and the oracle's policies
work unchanged. The flat observation is
reshaped to (vehicles, features); a vehicle whose first feature (highway-env's
``presence``) is below 0.5 is masked out, the ego never.
"""

from __future__ import annotations

import torch
from ray.rllib.algorithms.dqn.torch.default_dqn_torch_rl_module import DefaultDQNTorchRLModule
from ray.rllib.algorithms.ppo.torch.default_ppo_torch_rl_module import DefaultPPOTorchRLModule
from ray.rllib.core.columns import Columns
from ray.rllib.core.models.base import ACTOR, CRITIC, ENCODER_OUT
from torch import nn


class EgoAttention(nn.Module):
    """Flat Kinematics observation (..., vehicles * features) -> latent (..., out_dim)."""

    def __init__(self, features: int, embed: int, heads: int, out_dim: int):
        super().__init__()
        self.features = features
        self.embedding = nn.Sequential(nn.Linear(features, embed), nn.ReLU(), nn.Linear(embed, embed), nn.ReLU())
        self.attention = nn.MultiheadAttention(embed, heads, bias=False, batch_first=True)
        self.output = nn.Sequential(nn.Linear(embed, out_dim), nn.ReLU())

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        vehicles = obs.reshape(-1, obs.shape[-1] // self.features, self.features)
        absent = vehicles[..., 0] < 0.5
        absent = torch.cat([torch.zeros_like(absent[:, :1]), absent[:, 1:]], dim=1)  # the ego always attends
        e = self.embedding(vehicles)
        ego = e[:, :1]
        attended, _ = self.attention(ego, e, e, key_padding_mask=absent, need_weights=False)
        latent = self.output((attended[:, 0] + ego[:, 0]) / 2)
        return latent.reshape(*obs.shape[:-1], -1)


class _Branch(nn.Module):
    """One encoder of the pair, with RLlib's encoder interface: batch -> {ENCODER_OUT: latent}."""

    def __init__(self, **kwargs):
        super().__init__()
        self.net = EgoAttention(**kwargs)

    def forward(self, batch: dict) -> dict:
        return {ENCODER_OUT: self.net(batch[Columns.OBS])}


class _ActorCriticEgoAttention(nn.Module):
    """RLlib's ActorCriticEncoder layout: one shared ``encoder``, or an ``actor_encoder`` and, when
    training, a ``critic_encoder`` (``vf_share_layers``, False for PPO)."""

    def __init__(self, shared: bool, inference_only: bool, **kwargs):
        super().__init__()
        if shared:
            self.encoder = _Branch(**kwargs)
            return
        self.actor_encoder = _Branch(**kwargs)
        if not inference_only:
            self.critic_encoder = _Branch(**kwargs)

    def forward(self, batch: dict) -> dict:
        if hasattr(self, "encoder"):
            latent = self.encoder(batch)[ENCODER_OUT]
            return {ENCODER_OUT: {ACTOR: latent, CRITIC: latent}}
        out = {ACTOR: self.actor_encoder(batch)[ENCODER_OUT]}
        if hasattr(self, "critic_encoder"):
            out[CRITIC] = self.critic_encoder(batch)[ENCODER_OUT]
        return {ENCODER_OUT: out}


def _attention_options(module) -> dict:
    """EgoAttention's arguments from ``model_config["ego_attention"]``, its output sized for RLlib's heads."""
    return {**module.model_config["ego_attention"], "out_dim": module.catalog.latent_dims[0]}


class EgoAttentionPPOModule(DefaultPPOTorchRLModule):
    """PPO with ego-attention encoders; ``model_config["ego_attention"]`` = {features, embed, heads}."""

    def setup(self):
        super().setup()  # RLlib's heads, sized for the catalog's latent (fcnet_hiddens[-1])
        self.encoder = _ActorCriticEgoAttention(
            shared=bool(self.model_config.get("vf_share_layers")),
            inference_only=self.inference_only,
            **_attention_options(self),
        )


class EgoAttentionDQNModule(DefaultDQNTorchRLModule):
    """DQN with an ego-attention encoder under RLlib's Q (and dueling value) heads."""

    def setup(self):
        super().setup()  # RLlib's heads, sized for the catalog's latent (fcnet_hiddens[-1])
        self.encoder = _Branch(**_attention_options(self))


MODULES = {"PPO": EgoAttentionPPOModule, "DQN": EgoAttentionDQNModule}  # train.algorithm -> its module
