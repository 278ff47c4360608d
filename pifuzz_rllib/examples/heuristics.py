"""Hand-written controllers, as ``obs -> action`` policies for ``pifuzz test --policy`` and ``pifuzz score``.

They read the raw observation vector, which the lunar-lander domain keeps
unchanged, and name it in ``domains``: ``pifuzz test`` refuses them on a
pool of another domain.

    pifuzz test --pool lunar-pool.parquet --policy pifuzz_rllib.examples.heuristics:lunar_lander --out r.parquet

The constant policies are the bars a learned traffic policy has to clear (RESULTS.md):

    pifuzz score pifuzz_rllib.examples.heuristics:intersection_faster --config intersection --episodes 30
"""

from __future__ import annotations

import types

import numpy as np
from gymnasium.envs.box2d.lunar_lander import heuristic
from highway_env.envs.common.action import DiscreteMetaAction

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


def constant(action: int, *domains: str):
    """A batched policy that always plays ``action``; ``domains`` (none: any) as the other policies here."""

    def policy(obs: np.ndarray) -> np.ndarray:
        return np.full(len(obs), action, dtype=np.int64)

    policy.batched = True
    if domains:
        policy.domains = domains
    return policy


def _meta_action(actions: dict[int, str], name: str) -> int:
    return next(index for index, label in actions.items() if label == name)


highway_slower = constant(_meta_action(DiscreteMetaAction.ACTIONS_ALL, "SLOWER"), "highway")
intersection_faster = constant(_meta_action(DiscreteMetaAction.ACTIONS_LONGI, "FASTER"), "intersection")
