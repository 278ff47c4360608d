"""``dynamic-obstacles``: MiniGrid Dynamic-Obstacles (default MiniGrid-Dynamic-Obstacles-6x6-v0).

Chosen because PPO learns it on this machine. ``size // 2`` balls (as in
every registered size), the agent starts at (1, 1) facing right unless
``random_start``. Actions: left, right, forward.

State: the common MiniGrid record plus ``obstacles``, the balls' positions
in the order of the env's ``obstacles`` list. The order matters: each step
moves the balls in list order, each drawing its new cell from ``np_random``.

Relaxation (π-fuzz): ``remove`` balls, chosen at random, are taken off the
grid and out of the obstacle list (the others keep their order). Nothing
else changes. A state without balls is not relaxable.

Why easier: fewer moving obstacles to collide with (a collision gives -1 and
ends the episode).

Not a strict superset of solutions: a removed ball no longer draws from the
RNG stream, so under the same seed the remaining balls move differently and
may block a path that was free in the original state.
"""

from __future__ import annotations

import dataclasses
from typing import ClassVar

import numpy as np
import pyarrow as pa
from minigrid.core.world_object import Ball
from minigrid.envs import DynamicObstaclesEnv

from pifuzz_rllib.core.domains.base import StateRecord
from pifuzz_rllib.core.domains.minigrid_common import COMMON_FIELDS, EMPTY_CELL, MiniGridDomain, grid_array
from pifuzz_rllib.core.errors import NotRelaxable


@dataclasses.dataclass(frozen=True)
class DynamicObstacles(MiniGridDomain):
    name: ClassVar[str] = "dynamic-obstacles"
    state_type: ClassVar[pa.StructType] = pa.struct(COMMON_FIELDS + [("obstacles", pa.list_(pa.list_(pa.int64())))])

    size: int = 6
    random_start: bool = False
    remove: int = 1

    def _base_env(self) -> DynamicObstaclesEnv:
        start = None if self.random_start else (1, 1)
        return DynamicObstaclesEnv(size=self.size, agent_start_pos=start, n_obstacles=self.size // 2)

    def _extra_record(self, u: DynamicObstaclesEnv) -> StateRecord:
        return {"obstacles": [np.array(b.cur_pos, dtype=np.int64) for b in u.obstacles]}

    def _restore_extra(self, u: DynamicObstaclesEnv, state: StateRecord) -> None:
        u.obstacles = [u.grid.get(int(x), int(y)) for x, y in state["obstacles"]]
        if not all(isinstance(b, Ball) for b in u.obstacles):
            raise ValueError("dynamic-obstacles record: an obstacle position holds no ball")

    def relax(self, state: StateRecord, rng: np.random.Generator) -> StateRecord:
        obstacles = list(state["obstacles"])
        if not obstacles:
            raise NotRelaxable("this dynamic-obstacles state has no ball left to remove")
        gone = set(rng.choice(len(obstacles), size=min(self.remove, len(obstacles)), replace=False).tolist())
        grid = grid_array(state)
        for k in gone:
            grid[int(obstacles[k][0]), int(obstacles[k][1])] = EMPTY_CELL
        kept = [pos for k, pos in enumerate(obstacles) if k not in gone]
        return {**state, "grid": grid.ravel(), "obstacles": kept}


DOMAIN = DynamicObstacles
