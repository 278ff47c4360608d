"""``goto-object``: MiniGrid GoToObject (default 6x6, 2 objects: MiniGrid-GoToObject-6x6-N2).

Chosen as the registered size DQN can learn on a laptop. The observation (see
``minigrid_common``) ends with the mission: a one-hot of the target's color
(6, ``COLOR_NAMES`` order) and of its type (3: key, ball, box), then a 7x7
mask of the view's cells that hold an object of that color and type. The mask
is the mission grounded in the view: a flat MLP sees each cell's type and
color as two scalars, and without the mask must learn their conjunction with
the one-hot for every cell; DQN without the mask stayed at returns of 0.07-0.36.

State: the common MiniGrid record plus the target, ``target_type``,
``target_color`` and ``target_pos`` (the cell the ``done`` reward is checked
against).

Actions: MiniGrid's seven, or with ``navigation_only`` the four this task
uses (left, right, forward, done; ``NAVIGATION``). Of the other three, toggle
ends the episode without reward (under epsilon-greedy exploration it cuts
episodes short) and pickup/drop only move objects.

Relaxation (π-fuzz): ``remove`` distractors, objects on the grid other than
the target (another type or color), chosen at random, are taken off the grid.
The target, the agent, the mission, the RNG and the counters are unchanged.
A state with no distractor left is not relaxable.

Why easier: fewer objects to confuse with the target, and fewer obstacles on
the way to it.

Not a strict superset of solutions: the dynamics lose nothing (GoToObject's
steps draw no randomness, and a removed object only frees a cell), but the
observation changes, so a policy may act differently in the relaxed state;
it may have used a distractor as a landmark to find the target.
"""

from __future__ import annotations

import dataclasses
from typing import ClassVar

import gymnasium as gym
import numpy as np
import pyarrow as pa
from minigrid.core.actions import Actions
from minigrid.core.constants import COLOR_NAMES, COLOR_TO_IDX, OBJECT_TO_IDX
from minigrid.envs import GoToObjectEnv

from pifuzz_rllib.core.domains.base import StateRecord
from pifuzz_rllib.core.domains.minigrid_common import COMMON_FIELDS, EMPTY_CELL, MiniGridDomain, grid_array
from pifuzz_rllib.core.errors import NotRelaxable

OBJ_TYPES = ("key", "ball", "box")
COLOR_IDX = {c: i for i, c in enumerate(COLOR_NAMES)}  # mission one-hot order, not minigrid's COLOR_TO_IDX
VIEW = 7  # MiniGrid's default agent_view_size
NAVIGATION = (Actions.left, Actions.right, Actions.forward, Actions.done)


class NavigationActions(gym.ActionWrapper):
    """``Discrete(4)``: action i is MiniGrid's ``NAVIGATION[i]``."""

    def __init__(self, env: gym.Env):
        super().__init__(env)
        self.action_space = gym.spaces.Discrete(len(NAVIGATION))

    def action(self, action):
        return NAVIGATION[int(action)]


def distractor_cells(state: StateRecord) -> list[tuple[int, int]]:
    """The cells of the objects on the grid other than the target, in grid order."""
    grid = grid_array(state)
    target = (OBJECT_TO_IDX[state["target_type"]], COLOR_TO_IDX[state["target_color"]])
    objects = {OBJECT_TO_IDX[t] for t in OBJ_TYPES}
    return [
        (i, j)
        for i in range(grid.shape[0])
        for j in range(grid.shape[1])
        if grid[i, j, 0] in objects and tuple(grid[i, j, :2]) != target
    ]


@dataclasses.dataclass(frozen=True)
class GoToObject(MiniGridDomain):
    name: ClassVar[str] = "goto-object"
    mission_size: ClassVar[int] = len(COLOR_NAMES) + len(OBJ_TYPES) + VIEW * VIEW
    random_after_restore: ClassVar[bool] = False  # the grid is drawn at reset only
    state_type: ClassVar[pa.StructType] = pa.struct(
        COMMON_FIELDS
        + [
            ("target_type", pa.string()),
            ("target_color", pa.string()),
            ("target_pos", pa.list_(pa.int64())),
        ]
    )

    size: int = 6
    num_objs: int = 2
    remove: int = 1
    navigation_only: bool = False

    def _base_env(self) -> GoToObjectEnv:
        return GoToObjectEnv(size=self.size, numObjs=self.num_objs)

    def make_env(self) -> gym.Env:
        env = super().make_env()
        return NavigationActions(env) if self.navigation_only else env

    def mission_features(self, mission: str, image: np.ndarray) -> np.ndarray:
        """One-hot color and type of the target named by "go to the {color} {type}", then the target mask."""
        color, obj_type = mission.split()[-2:]
        one_hot = np.zeros(len(COLOR_NAMES) + len(OBJ_TYPES), dtype=np.float32)
        one_hot[COLOR_IDX[color]] = 1.0
        one_hot[len(COLOR_NAMES) + OBJ_TYPES.index(obj_type)] = 1.0
        mask = (image[..., 0] == OBJECT_TO_IDX[obj_type]) & (image[..., 1] == COLOR_TO_IDX[color])
        return np.concatenate([one_hot, mask.astype(np.float32).ravel()])

    def _extra_record(self, u: GoToObjectEnv) -> StateRecord:
        return {
            "target_type": str(u.targetType),
            "target_color": str(u.target_color),
            "target_pos": np.array(u.target_pos, dtype=np.int64),
        }

    def _restore_extra(self, u: GoToObjectEnv, state: StateRecord) -> None:
        u.targetType = str(state["target_type"])
        u.target_color = str(state["target_color"])
        u.target_pos = tuple(int(v) for v in state["target_pos"])

    def relax(self, state: StateRecord, rng: np.random.Generator) -> StateRecord:
        cells = distractor_cells(state)
        if not cells:
            raise NotRelaxable("this goto-object state has no distractor left to remove")
        grid = grid_array(state)
        for k in rng.choice(len(cells), size=min(self.remove, len(cells)), replace=False):
            grid[cells[k]] = EMPTY_CELL
        return {**state, "grid": grid.ravel()}


DOMAIN = GoToObject
