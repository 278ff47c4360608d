"""Acrobot as a pifuzz domain: Gymnasium's Acrobot-v1 with a goal line that a relaxation lowers.

The task: swing the tip of the two-link chain above a line. In Acrobot-v1 the line is 1.0 (one link length)
above the pivot; here it is an attribute of the env, ``goal_height``, and the last entry of the observation,
so a policy sees where it is.

Relaxation: the goal line of s is lowered to U(``lowest_goal``, its height), the links are not moved. Easier:
the line is lower and the tip moves continuously, so a run that reaches the old line is above the new one at
that step or earlier; under the same actions a run from s' ends no later and with no lower return. A policy
that does worse from s' reacts badly to a lower line it has never seen: a bug.

State: the env is fully determined by its reset seed and its actions (no torque noise), so ``ReplayDomain``
snapshots and restores it; the goal line is the one field that a relaxation changes.
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
import pyarrow as pa
from gymnasium.envs.classic_control.acrobot import AcrobotEnv

from pifuzz_rllib.core.domains.base import SUCCESS, TIMEOUT
from pifuzz_rllib.core.domains.replay import ReplayDomain, replay_state_type
from pifuzz_rllib.core.errors import NotRelaxable


class GoalLineAcrobot(AcrobotEnv):
    """Acrobot-v1 with its goal line as an attribute and as the 7th observation entry."""

    goal_height = 1.0  # Acrobot-v1's line

    def __init__(self):
        super().__init__()
        low, high = self.observation_space.low, self.observation_space.high
        low, high = np.append(low, 0.0).astype(np.float32), np.append(high, 2.0).astype(np.float32)
        self.observation_space = gym.spaces.Box(low, high, dtype=np.float32)

    def _get_ob(self):
        return np.append(super()._get_ob(), np.float32(self.goal_height)).astype(np.float32)

    def _terminal(self):
        s = self.state
        return bool(-np.cos(s[0]) - np.cos(s[1] + s[0]) > self.goal_height)


@dataclasses.dataclass(frozen=True)
class Acrobot(ReplayDomain):
    name: ClassVar[str] = "acrobot"
    state_type: ClassVar[pa.StructType] = replay_state_type(pa.int64(), goal_height=pa.float64())

    lowest_goal: float = 0.6  # the lowest line a relaxation draws

    def make_base_env(self) -> gym.Env:
        return gym.wrappers.TimeLimit(GoalLineAcrobot(), max_episode_steps=500)  # Acrobot-v1's limit

    def _observe(self, env: gym.Env, obs: Any) -> np.ndarray:
        return env.unwrapped._get_ob()  # the goal line is in the observation

    def outcome(self, env: gym.Env, reward: float, terminated: bool, truncated: bool, info: dict) -> str:
        """The tip crossed the line / the 500-step limit (Acrobot cannot fail)."""
        return SUCCESS if terminated else TIMEOUT

    def relax(self, state: dict, rng: np.random.Generator) -> dict:
        if int(state["override_at"]) >= 0:
            raise NotRelaxable("this acrobot state is relaxed already")
        goal = float(rng.uniform(self.lowest_goal, float(state["goal_height"])))
        return {**state, "override_at": len(state["actions"]), "goal_height": goal}


def energy_pump(obs: np.ndarray) -> int:
    """A reference policy: torque in the direction the second joint turns (it reaches the line in about 80
    steps from Acrobot-v1's resets)."""
    return 2 if obs[5] > 0 else 0


def stops_below_the_line(obs: np.ndarray) -> int:
    """A policy with a planted bug: ``energy_pump``, except that it stops pumping when the goal line is lower
    than Acrobot-v1's, so it fails from the relaxed states that ``energy_pump`` solves."""
    return 1 if obs[6] < GoalLineAcrobot.goal_height else energy_pump(obs)
