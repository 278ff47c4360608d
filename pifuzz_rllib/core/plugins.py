"""Code the user names on the command line or in a config: ``MODULE:NAME`` or ``path/to/file.py:NAME``.

Importing it runs it; pifuzz does so only for a name the user gave (a ``--policy``, a domain in a config or
on ``pifuzz check-domain``), never for one read from a data file (see docs/reliability.md, "Trust").
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

from pifuzz_rllib.core.errors import PifuzzError


def is_file_module(module: str) -> bool:
    """Whether the module part of a ``MODULE:NAME`` spec is a path to a ``.py`` file."""
    return module.endswith(".py")


def import_module(module: str, what: str) -> ModuleType:
    """The module ``module`` (importable, or a path to a ``.py`` file), imported once per process.

    A file is imported under its stem; importing the same file again returns the same module (so a domain and
    a policy in one file share their classes). Raises ``PifuzzError`` (naming ``what``) if it cannot be found.
    """
    if is_file_module(module):
        path = Path(module)
        if not path.is_file():
            raise PifuzzError(f"{what}: file {module!r} not found")
        loaded = sys.modules.get(path.stem)
        if loaded is not None and Path(getattr(loaded, "__file__", "") or "").resolve() == path.resolve():
            return loaded
        spec = importlib.util.spec_from_file_location(path.stem, path)
        mod = importlib.util.module_from_spec(spec)
        sys.modules[path.stem] = mod  # before it runs: dataclasses look their module up
        try:
            spec.loader.exec_module(mod)
        except BaseException:
            del sys.modules[path.stem]
            raise
        return mod
    if "" not in sys.path:
        sys.path.insert(0, "")  # like `python -m`: modules in the working directory
    try:
        return importlib.import_module(module)
    except ImportError as e:
        raise PifuzzError(f"{what}: cannot import {module!r}: {e}") from None


def load_object(spec: str, what: str, example: str, noun: str, valid: Callable[[object], bool] = bool) -> object:
    """The ``noun`` (``callable``, ``class``) named by ``spec`` (``MODULE:NAME``); ``PifuzzError`` naming ``what``
    if the module has no such name or ``valid`` refuses what it holds."""
    module, sep, name = spec.rpartition(":")
    if not sep or not module or not name:
        raise PifuzzError(f"{what} {spec!r}: expected MODULE:NAME or path/to/file.py:NAME, e.g. {example}")
    mod = import_module(module, f"{what} {spec!r}")
    obj = getattr(mod, name, None)
    if obj is None or not valid(obj):
        raise PifuzzError(f"{what} {spec!r}: {module!r} has no {noun} {name!r}")
    return obj
