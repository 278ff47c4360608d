"""The six domains of the paper, by name.

>>> from pifuzz_rllib.core import domains
>>> domains.names()
['goto-object', 'dynamic-obstacles', 'lunar-lander', 'bipedal', 'intersection', 'highway']
>>> d = domains.get("lunar-lander")

Each domain lives in one module of this package that defines ``DOMAIN``, its
``Domain`` subclass; adding a domain is that module, one line below and one
YAML file in ``configs/``. Modules are imported on first use, so using one
domain never imports another domain's simulator.
"""

from __future__ import annotations

import importlib
from typing import Any

from pifuzz_rllib.core.domains.base import Domain, StateRecord
from pifuzz_rllib.core.errors import NotRelaxable, PifuzzError

_MODULES = {
    "goto-object": "goto_object",
    "dynamic-obstacles": "dynamic_obstacles",
    "lunar-lander": "lunar_lander",
    "bipedal": "bipedal",
    "intersection": "intersection",
    "highway": "highway",
}

__all__ = ["Domain", "NotRelaxable", "StateRecord", "domain_class", "get", "names"]


def names() -> list[str]:
    """The registered domain names."""
    return list(_MODULES)


def domain_class(name: str) -> type[Domain]:
    """The ``Domain`` subclass registered as ``name``."""
    if name not in _MODULES:
        raise PifuzzError(f"unknown domain {name!r}; known domains: {', '.join(_MODULES)}")
    return importlib.import_module(f"{__name__}.{_MODULES[name]}").DOMAIN


def get(name: str, **options: Any) -> Domain:
    """The domain ``name``, built with ``options`` (see each module's fields)."""
    cls = domain_class(name)
    try:
        return cls(**options)
    except TypeError as e:
        raise PifuzzError(f"domain {name!r}: bad options {sorted(options)}: {e}") from None
