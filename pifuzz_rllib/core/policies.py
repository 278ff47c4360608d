"""Policies given by the user: any Python callable ``obs -> action``.

On the command line a policy is ``module:function`` (``module`` importable,
or a path to a ``.py`` file), e.g. ``my_controllers:heuristic`` or
``examples/lander.py:heuristic``.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from pifuzz_rllib.core.plugins import load_object

Policy = Callable[[Any], Any]  # one observation -> one action
BatchPolicy = Callable[[np.ndarray], np.ndarray]  # a batch of observations -> their actions


def load_callable(spec: str) -> Policy:
    """The callable named by ``module:function``; ``PifuzzError`` if there is none."""
    return load_object(spec, "policy", "my_policies:greedy", "callable", callable)


def is_checkpoint(spec: str) -> bool:
    """Whether a ``--policy`` string names a checkpoint directory rather than ``MODULE:FUNCTION``."""
    return ":" not in spec or Path(spec).exists()


def batched(fn: Policy) -> BatchPolicy:
    """A batched policy from a per-observation callable (one that sets ``fn.batched = True`` is used as is).

    A callable may name the domains it is written for in ``fn.domains`` (a tuple of domain names): ``pifuzz
    test`` then refuses it on a pool of another domain (``oracle.probe_policy``)."""
    if getattr(fn, "batched", False):
        return fn

    def batch_policy(obs):
        return np.asarray([fn(o) for o in obs])

    if hasattr(fn, "domains"):
        batch_policy.domains = tuple(fn.domains)
    return batch_policy
