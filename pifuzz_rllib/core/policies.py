"""Policies given by the user: any Python callable ``obs -> action``.

On the command line a policy is ``module:function`` (``module`` importable,
or a path to a ``.py`` file), e.g. ``my_controllers:heuristic`` or
``examples/lander.py:heuristic``.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from pifuzz_rllib.core.errors import PifuzzError

Policy = Callable[[Any], Any]  # one observation -> one action
BatchPolicy = Callable[[np.ndarray], np.ndarray]  # a batch of observations -> their actions


def _import(module: str):
    if module.endswith(".py"):
        path = Path(module)
        if not path.is_file():
            raise PifuzzError(f"policy file {module!r} not found")
        spec = importlib.util.spec_from_file_location(path.stem, path)
        mod = importlib.util.module_from_spec(spec)
        sys.modules[path.stem] = mod
        spec.loader.exec_module(mod)
        return mod
    if "" not in sys.path:
        sys.path.insert(0, "")  # like `python -m`: modules in the working directory
    return importlib.import_module(module)


def load_callable(spec: str) -> Policy:
    """The callable named by ``module:function``."""
    module, sep, name = spec.rpartition(":")
    if not sep or not module or not name:
        raise PifuzzError(f"policy {spec!r}: expected MODULE:FUNCTION, e.g. my_policies:greedy")
    try:
        mod = _import(module)
    except ImportError as e:
        raise PifuzzError(f"policy {spec!r}: cannot import {module!r}: {e}") from None
    fn = getattr(mod, name, None)
    if not callable(fn):
        raise PifuzzError(f"policy {spec!r}: {module!r} has no callable {name!r}")
    return fn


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
