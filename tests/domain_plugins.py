"""Plugin domains for the tests: a corridor written on ``ReplayDomain``, and two with planted defects.

Corridor: the agent stands at an integer x (0, 1 or 2 at reset) and must reach the goal (x >= 6) within 30
steps. Action 1 moves +1, action 0 moves -1; with probability 0.2 (drawn from the env's RNG) a move slips and
does nothing. The observation is x alone; the relaxation lowers the goal, an attribute of the env.

- ``DropsLastAction``: its restore replays every action but the last (an inexact restore).
- ``HarderRelax``: its "relaxation" raises the goal out of reach (a relaxation that makes the task harder).

``MountainCarHigherGoal``: Gymnasium's MountainCar-v0 as a new user would first write it, with a "relaxation"
that raises the goal from 0.5 to 0.55. ``pump`` (push the way the car moves) still reaches it from s and s' in
time, so the outcome is success from both; but from s' it takes longer, so the return is lower in every run.
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
import pyarrow as pa
from gymnasium.envs.classic_control.mountain_car import MountainCarEnv

from pifuzz_rllib.core.domains.base import SUCCESS, TIMEOUT
from pifuzz_rllib.core.domains.replay import ReplayDomain, replay_state_type


class CorridorEnv(gym.Env):
    observation_space = gym.spaces.Box(-100.0, 100.0, shape=(1,), dtype=np.float32)
    action_space = gym.spaces.Discrete(2)
    goal = 6

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.x = int(self.np_random.integers(0, 3))
        return np.array([self.x], dtype=np.float32), {}

    def step(self, action):
        if self.np_random.random() >= 0.2:
            self.x += 1 if int(action) == 1 else -1
        done = self.x >= self.goal
        return np.array([self.x], dtype=np.float32), (1.0 if done else -0.01), done, False, {}


@dataclasses.dataclass(frozen=True)
class Corridor(ReplayDomain):
    name: ClassVar[str] = "corridor"
    state_type: ClassVar[pa.StructType] = replay_state_type(pa.int64(), goal=pa.int64())

    def make_base_env(self) -> gym.Env:
        return gym.wrappers.TimeLimit(CorridorEnv(), max_episode_steps=30)

    def outcome(self, env, reward, terminated, truncated, info) -> str:
        return SUCCESS if terminated else TIMEOUT

    def relax(self, state: dict, rng: np.random.Generator) -> dict:
        return {**state, "override_at": len(state["actions"]), "goal": int(state["goal"]) - 2}


@dataclasses.dataclass(frozen=True)
class DropsLastAction(Corridor):
    name: ClassVar[str] = "drops-last-action"

    def _replay(self, env: gym.Env, actions: list, obs: Any) -> Any:
        return super()._replay(env, actions[:-1], obs)


@dataclasses.dataclass(frozen=True)
class SaysItsRunsRepeat(Corridor):
    """Says its dynamics draw no random numbers after a restore, but its moves slip at random."""

    name: ClassVar[str] = "says-its-runs-repeat"
    random_after_restore: ClassVar[bool] = False


@dataclasses.dataclass(frozen=True)
class HarderRelax(Corridor):
    name: ClassVar[str] = "harder-relax"

    def relax(self, state: dict, rng: np.random.Generator) -> dict:
        return {**state, "override_at": len(state["actions"]), "goal": int(state["goal"]) + 40}


def right(obs: np.ndarray) -> np.ndarray:
    """Always moves right: reaches the corridor's goal from every reset state."""
    return np.ones(len(obs), dtype=np.int64)


right.batched = True


@dataclasses.dataclass(frozen=True)
class MountainCarHigherGoal(ReplayDomain):
    name: ClassVar[str] = "mountain-car-higher-goal"
    state_type: ClassVar[pa.StructType] = replay_state_type(pa.int64(), goal_position=pa.float64())

    def make_base_env(self) -> gym.Env:
        return gym.wrappers.TimeLimit(MountainCarEnv(), max_episode_steps=200)  # MountainCar-v0's limit

    def outcome(self, env, reward, terminated, truncated, info) -> str:
        return SUCCESS if terminated else TIMEOUT

    def relax(self, state: dict, rng: np.random.Generator) -> dict:
        return {**state, "override_at": len(state["actions"]), "goal_position": float(state["goal_position"]) + 0.05}


def pump(obs: np.ndarray) -> np.ndarray:
    """MountainCar's energy pump: push the way the car moves (reaches the goal in about 120 steps from a reset)."""
    return np.where(np.asarray(obs)[:, 1] >= 0, 2, 0).astype(np.int64)


pump.batched = True
