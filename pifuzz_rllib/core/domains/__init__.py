"""The domains, by name: the paper's six, installed plugins, and ``MODULE:CLASS`` / ``path/to/file.py:CLASS``.

>>> from pifuzz_rllib.core import domains
>>> domains.names()[:6]
['goto-object', 'dynamic-obstacles', 'lunar-lander', 'bipedal', 'intersection', 'highway']
>>> d = domains.get("lunar-lander")

Each built-in domain lives in one module of this package that defines ``DOMAIN``, its ``Domain`` subclass;
adding one is that module, one line below and one YAML file in ``configs/``. Modules are imported on first use,
so using one domain never imports another domain's simulator.

A domain from outside the package (docs/your-domain.md) is a ``Domain`` subclass named by the user:

- ``MODULE:CLASS`` (an importable module) or ``path/to/file.py:CLASS``, wherever a domain name is taken;
- or an installed package's entry point in the group ``pifuzz_rllib.domains`` (``name = "module:Class"``).

Trust: importing a plugin runs its code. ``domain_class`` imports what the user names; ``recorded_class``, which
finds the domain a data file's header names, never imports a module the file names: it finds built-in domains,
installed entry points and plugins the user has already named in this process, and otherwise says what to pass.
"""

from __future__ import annotations

import importlib
import sys
from importlib import metadata
from pathlib import Path
from types import ModuleType
from typing import Any

from pifuzz_rllib.core.domains.base import Domain, StateRecord
from pifuzz_rllib.core.errors import NotRelaxable, PifuzzError
from pifuzz_rllib.core.plugins import is_file_module, load_object

_MODULES = {
    "goto-object": "goto_object",
    "dynamic-obstacles": "dynamic_obstacles",
    "lunar-lander": "lunar_lander",
    "bipedal": "bipedal",
    "intersection": "intersection",
    "highway": "highway",
}
ENTRY_POINTS = "pifuzz_rllib.domains"
# Plugins named in this process: domain name -> (the spec that named it, its class).
_PLUGINS: dict[str, tuple[str, type[Domain]]] = {}

__all__ = [
    "ENTRY_POINTS",
    "Domain",
    "NotRelaxable",
    "StateRecord",
    "build",
    "domain_class",
    "get",
    "import_spec",
    "is_spec",
    "named_class",
    "names",
    "plugin_modules",
    "recorded_class",
]


def _entry_points() -> dict[str, metadata.EntryPoint]:
    return {ep.name: ep for ep in metadata.entry_points(group=ENTRY_POINTS)}


def names() -> list[str]:
    """The registered domain names: the built-in ones, then those of installed entry points."""
    return [*_MODULES, *sorted(set(_entry_points()) - set(_MODULES))]


def is_spec(name: str) -> bool:
    """Whether ``name`` is a ``MODULE:CLASS`` or ``path/to/file.py:CLASS`` spec rather than a registered name."""
    return ":" in name


def _plugin(cls: object, spec: str) -> type[Domain]:
    """``cls``, checked to be a usable ``Domain`` subclass, and remembered as named by ``spec``."""
    if not (isinstance(cls, type) and issubclass(cls, Domain)):
        raise PifuzzError(f"domain {spec!r}: not a subclass of pifuzz_rllib.core.domains.Domain")
    name = getattr(cls, "name", None)
    if not isinstance(name, str) or not name or is_spec(name):
        raise PifuzzError(f"domain {spec!r}: its class attribute `name` must be a name without ':', e.g. 'acrobot'")
    if name in _MODULES:
        raise PifuzzError(f"domain {spec!r}: its name {name!r} is a built-in domain's; choose another")
    if name in _PLUGINS and _PLUGINS[name][1] is not cls:
        raise PifuzzError(f"domain {spec!r}: another domain named {name!r} ({_PLUGINS[name][0]}) is loaded already")
    _PLUGINS.setdefault(name, (spec, cls))
    return cls


def domain_class(name: str) -> type[Domain]:
    """The ``Domain`` subclass that ``name`` names, imported if need be (the user named it: see Trust above).

    Raises ``PifuzzError`` for an unknown name or a spec that does not name a ``Domain`` subclass.
    """
    if name in _MODULES:
        return importlib.import_module(f"{__name__}.{_MODULES[name]}").DOMAIN
    if is_spec(name):
        return _plugin(load_object(name, "domain", "my_envs.py:MyDomain", "class"), name)
    if name in _PLUGINS:
        return _PLUGINS[name][1]
    eps = _entry_points()
    if name in eps:
        cls = _plugin(eps[name].load(), eps[name].value)
        if cls.name != name:
            raise PifuzzError(f"entry point {name!r} ({eps[name].value}) names a domain called {cls.name!r}")
        return cls
    raise PifuzzError(
        f"unknown domain {name!r}; known domains: {', '.join(names())} "
        "(or MODULE:CLASS, path/to/file.py:CLASS, see docs/your-domain.md)"
    )


def recorded_class(name: str, spec: str | None, where: str) -> type[Domain]:
    """The ``Domain`` subclass of a data file whose header records ``name`` and (for a plugin) ``spec``.

    Imports nothing that the file names: a built-in domain, an installed entry point, or a plugin already named
    in this process (by a config or a flag). Raises ``PifuzzError`` naming ``where`` and what to pass otherwise.
    """
    if spec is None and name in _MODULES:
        return domain_class(name)
    if name in _PLUGINS:
        return _PLUGINS[name][1]
    if name in _entry_points():
        return domain_class(name)
    if spec is None:
        raise PifuzzError(f"{where} of unknown domain {name!r}")
    raise PifuzzError(
        f"{where} of plugin domain {name!r} ({spec}), which pifuzz imports only when you name it: pass --domain "
        f"{spec} or a --config naming it (either runs that code), or install it under the entry points {ENTRY_POINTS}"
    )


def _same_spec(a: str, b: str) -> bool:
    """Whether two specs name the same class (a file by its resolved path)."""
    (ma, _, ca), (mb, _, cb) = a.rpartition(":"), b.rpartition(":")
    if ca != cb:
        return False
    if is_file_module(ma) and is_file_module(mb):
        return Path(ma).resolve() == Path(mb).resolve()
    return ma == mb


def named_class(spec: str, where: str) -> type[Domain]:
    """The plugin class that ``spec``, read from a data file (``where``), names, if the user has named it in this
    process or an installed entry point registers it; imports nothing. ``PifuzzError`` otherwise."""
    for named, cls in _PLUGINS.values():
        if _same_spec(named, spec):
            return cls
    for ep in _entry_points().values():
        if ep.value == spec:
            return domain_class(ep.name)
    raise PifuzzError(
        f"{where} names the plugin domain {spec}, which pifuzz imports only when you name it: pass --domain "
        f"{spec} or a --config naming it (either runs that code), or install it under the entry points {ENTRY_POINTS}"
    )


def import_spec(domain: Domain) -> str | None:
    """How a plugin domain was named (what a data file records to find it again); None for a built-in one."""
    if domain.name in _MODULES:
        return None
    if domain.name in _PLUGINS:
        return _PLUGINS[domain.name][0]
    cls = type(domain)
    return f"{cls.__module__}:{cls.__qualname__}"


def plugin_modules() -> list[ModuleType]:
    """The modules of the plugins named in this process that are not installed packages' (so a Ray worker may
    not be able to import them: they are shipped by value)."""
    installed = {ep.value for ep in _entry_points().values()}
    return [sys.modules[cls.__module__] for spec, cls in _PLUGINS.values() if spec not in installed]


def build(cls: type[Domain], options: dict[str, Any], what: str) -> Domain:
    """``cls`` built with ``options``; ``PifuzzError`` naming ``what`` if they do not fit its fields."""
    try:
        return cls(**options)
    except TypeError as e:
        raise PifuzzError(f"{what}: bad options {sorted(options)}: {e}") from None


def get(name: str, **options: Any) -> Domain:
    """The domain ``name``, built with ``options`` (see each module's fields)."""
    return build(domain_class(name), options, f"domain {name!r}")
