"""What the two MiniGrid domains share: a flat observation and exact state records.

Observation: the 7x7x3 egocentric image, flattened and scaled to [0, 1] per
channel (object index / 10, color index / 5, state / 2), then a one-hot of
the agent's direction (4), then the domain's mission features (if any),
computed from the mission and the image.

State: MiniGrid keeps its whole state in plain attributes of the unwrapped
env, so a record is those attributes, not a replay recipe:

- ``width``, ``height``, ``grid``: ``Grid.encode()`` (uint8 (W, H, 3), one
  (type, color, state) triple per cell) flattened to 1-D;
- ``agent_pos``, ``agent_dir``, ``carrying`` ((type, color, state) of the
  carried object, (-1, -1, -1) if none), ``mission``;
- ``step_count``, ``max_steps``: MiniGrid's own time limit;
- ``rng``: the env's ``np_random`` (see ``base.RNG_TYPE``);
- ``elapsed_steps``: the ``TimeLimit`` counter, -1 if there is none;

plus each domain's extra fields. The encoding keeps what these two tasks
use (object type, color, door state); it drops a box's contents, which
neither task puts in a box.
"""

from __future__ import annotations

import abc
import dataclasses
from collections.abc import Callable
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
import pyarrow as pa
from minigrid.core.constants import OBJECT_TO_IDX
from minigrid.core.grid import Grid
from minigrid.core.world_object import WorldObj
from minigrid.minigrid_env import MiniGridEnv

from pifuzz_rllib.core.domains.base import (
    FAILURE,
    RNG_TYPE,
    SUCCESS,
    TIMEOUT,
    Domain,
    StateRecord,
    elapsed_steps,
    rng_from_record,
    rng_record,
    set_elapsed_steps,
    wrapped_observation,
)

IMAGE_SCALE = np.array([10.0, 5.0, 2.0], dtype=np.float32)  # max object, color, state index
EMPTY_CELL = (OBJECT_TO_IDX["empty"], 0, 0)
NOTHING = (-1, -1, -1)  # ``carrying`` when the agent carries nothing

COMMON_FIELDS = [
    ("width", pa.int64()),
    ("height", pa.int64()),
    ("grid", pa.list_(pa.uint8())),
    ("agent_pos", pa.list_(pa.int64())),
    ("agent_dir", pa.int64()),
    ("carrying", pa.list_(pa.int64())),
    ("mission", pa.string()),
    ("step_count", pa.int64()),
    ("max_steps", pa.int64()),
    ("rng", RNG_TYPE),
    ("elapsed_steps", pa.int64()),
]


def no_mission_features(mission: str, image: np.ndarray) -> np.ndarray:
    """No mission features: for tasks whose mission never changes."""
    return np.zeros(0, dtype=np.float32)


class FlatObservation(gym.ObservationWrapper):
    """MiniGrid's Dict observation as one flat float32 vector in [0, 1]."""

    def __init__(
        self,
        env: gym.Env,
        mission_features: Callable[[str, np.ndarray], np.ndarray] = no_mission_features,
        mission_size: int = 0,
    ):
        super().__init__(env)
        self._mission_features = mission_features
        size = int(np.prod(env.observation_space["image"].shape)) + 4 + mission_size
        self.observation_space = gym.spaces.Box(0.0, 1.0, shape=(size,), dtype=np.float32)

    def observation(self, obs: dict[str, Any]) -> np.ndarray:
        raw = np.asarray(obs["image"])
        image = (raw.astype(np.float32) / IMAGE_SCALE).ravel()
        direction = np.eye(4, dtype=np.float32)[int(obs["direction"])]
        return np.concatenate([image, direction, self._mission_features(obs["mission"], raw)])


def grid_array(state: StateRecord) -> np.ndarray:
    """A record's grid as a (W, H, 3) uint8 array (a copy)."""
    return np.array(state["grid"], dtype=np.uint8).reshape(int(state["width"]), int(state["height"]), 3)


def decode_grid(array: np.ndarray) -> Grid:
    """``Grid.decode``, with every object's ``cur_pos`` and ``init_pos`` set to its cell."""
    grid, _ = Grid.decode(array)
    for i in range(grid.width):
        for j in range(grid.height):
            obj = grid.get(i, j)
            if obj is not None:
                obj.init_pos = obj.cur_pos = (i, j)
    return grid


def carried_object(code: Any) -> WorldObj | None:
    """The carried object encoded as (type, color, state), or None for ``NOTHING``."""
    code = tuple(int(v) for v in code)
    if code == NOTHING:
        return None
    obj = WorldObj.decode(*code)
    obj.cur_pos = (-1, -1)
    return obj


def common_record(env: gym.Env) -> StateRecord:
    """The state every MiniGrid env has, as the ``COMMON_FIELDS`` of a record."""
    u = env.unwrapped
    return {
        "width": int(u.grid.width),
        "height": int(u.grid.height),
        "grid": u.grid.encode().ravel(),
        "agent_pos": np.array(u.agent_pos, dtype=np.int64),
        "agent_dir": int(u.agent_dir),
        "carrying": np.array(NOTHING if u.carrying is None else u.carrying.encode(), dtype=np.int64),
        "mission": str(u.mission),
        "step_count": int(u.step_count),
        "max_steps": int(u.max_steps),
        "rng": rng_record(u.np_random),
        "elapsed_steps": elapsed_steps(env),
    }


def restore_common(env: gym.Env, state: StateRecord) -> None:
    """Overwrite ``env``'s MiniGrid state with a record's ``COMMON_FIELDS``."""
    u = env.unwrapped
    u.grid = decode_grid(grid_array(state))
    u.agent_pos = tuple(int(v) for v in state["agent_pos"])
    u.agent_dir = int(state["agent_dir"])
    u.carrying = carried_object(state["carrying"])
    u.mission = str(state["mission"])
    u.step_count = int(state["step_count"])
    u.max_steps = int(state["max_steps"])
    u._np_random = rng_from_record(state["rng"])
    set_elapsed_steps(env, int(state["elapsed_steps"]))


@dataclasses.dataclass(frozen=True)
class MiniGridDomain(Domain):
    """A MiniGrid task: flat observations, records of the env's attributes."""

    #: Length of the mission features appended to the observation.
    mission_size: ClassVar[int] = 0

    @abc.abstractmethod
    def _base_env(self) -> MiniGridEnv:
        """A new unwrapped MiniGrid env built with this domain's options."""

    @abc.abstractmethod
    def _extra_record(self, u: MiniGridEnv) -> StateRecord:
        """The task's own fields of a record, read from the unwrapped env."""

    @abc.abstractmethod
    def _restore_extra(self, u: MiniGridEnv, state: StateRecord) -> None:
        """Set the task's own fields; runs after the common state is restored."""

    def mission_features(self, mission: str, image: np.ndarray) -> np.ndarray:
        """The ``mission_size`` features of a mission and the view's (7, 7, 3) image (none by default)."""
        return no_mission_features(mission, image)

    def make_env(self) -> gym.Env:
        base = gym.wrappers.OrderEnforcing(self._base_env())
        return FlatObservation(base, self.mission_features, self.mission_size)

    def outcome(self, env: gym.Env, reward: float, terminated: bool, truncated: bool, info: dict) -> str:
        """Goal reached (a positive reward ends the episode) / ended otherwise (a ball hit, a wrong ``done``,
        toggle) / MiniGrid's ``max_steps``."""
        if terminated:
            return SUCCESS if reward > 0 else FAILURE
        return TIMEOUT

    def snapshot(self, env: gym.Env) -> StateRecord:
        return {**common_record(env), **self._extra_record(env.unwrapped)}

    def _restore(self, env: gym.Env, state: StateRecord) -> Any:
        env.reset()
        restore_common(env, state)
        self._restore_extra(env.unwrapped, state)
        return wrapped_observation(env, env.unwrapped.gen_obs())
