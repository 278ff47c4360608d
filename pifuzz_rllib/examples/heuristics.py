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
