"""Gymnasium's hand-written controllers, as ``obs -> action`` policies for ``pifuzz test --policy``.

They read the raw observation vector, which the lunar-lander domain keeps
unchanged, and name it in ``domains``: ``pifuzz test`` refuses them on a
pool of another domain.

    pifuzz test --pool lunar-pool.parquet --policy pifuzz_rllib.examples.heuristics:lunar_lander --out r.parquet
"""

from __future__ import annotations

import types

import numpy as np
from gymnasium.envs.box2d.lunar_lander import heuristic

_DISCRETE = types.SimpleNamespace(unwrapped=types.SimpleNamespace(continuous=False))


def lunar_lander(obs: np.ndarray) -> int:
    """Gymnasium's LunarLander heuristic (discrete actions): lands on the pad in most starts."""
    return int(heuristic(_DISCRETE, obs))


lunar_lander.domains = ("lunar-lander",)


def highway(obs: np.ndarray) -> np.ndarray:
    """A cautious driver for the highway domain (batched): SLOWER behind a close leader in its lane, else FASTER.

    ``obs``: rows of the flat (5, 5) Kinematics observation (presence, x, y, vx, vy; others relative to the
    ego, normalised to [-1, 1] over ±200 m and ±12 m). It never changes lane.
    """
    rows = np.asarray(obs).reshape(len(obs), 5, 5)
    close = (rows[:, 1:, 0] > 0) & (np.abs(rows[:, 1:, 2]) < 0.1) & (rows[:, 1:, 1] > 0) & (rows[:, 1:, 1] < 0.15)
    return np.where(close.any(axis=1), 4, 3)


highway.batched = True
highway.domains = ("highway",)
