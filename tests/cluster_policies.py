"""Policies for the multi-node tests, which pass them to `pifuzz` by path (``tests/cluster_policies.py:NAME``)."""

from __future__ import annotations

import time

import numpy as np


def turn(obs: np.ndarray) -> np.ndarray:
    """MiniGrid: turn left, forever (the episode ends when a ball hits the agent, or at the time limit)."""
    return np.zeros(len(obs), dtype=np.int64)


def slow_turn(obs: np.ndarray) -> np.ndarray:
    """``turn``, 0.1 s a call: keeps a test in flight long enough to lose a node under it."""
    time.sleep(0.1)
    return turn(obs)


turn.batched = slow_turn.batched = True
