"""The package's shape: imports point down the layers, no cycles, no function-level imports outside the CLI,
and no session history in the docs, docstrings or configs."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "pifuzz_rllib"
# Each layer may import only from the layers after it in this list (and from itself).
LAYERS = ["cli", "study", "sweep", "results", "training", "report", "render", "distributed", "rllib", "io", "core"]
HISTORY = re.compile(r"earlier session|this session|last session|before the change|an earlier stop", re.IGNORECASE)


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports(path: Path) -> list[tuple[str, bool]]:
    """(imported module or name, imported inside a function?) for every import in ``path``, of any form:
    ``import a.b``, ``from a.b import c`` (both ``a.b`` and ``a.b.c``), relative ``from . import c`` and
    ``from .m import c`` (made absolute), at module level or inside a function."""
    return imports_in(path.read_text(), module_name(path), path.name == "__init__.py")


def imports_in(source: str, module: str, is_package: bool = False) -> list[tuple[str, bool]]:
    """``imports`` of ``source``, the text of ``module`` (a package's ``__init__`` if ``is_package``)."""
    package = module.split(".") if is_package else module.split(".")[:-1]
    found = []

    def visit(node, in_function: bool) -> None:
        for child in ast.iter_child_nodes(node):
            inner = in_function or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef))
            if isinstance(child, ast.ImportFrom):
                base = package[: len(package) - child.level + 1] if child.level else []
                source_module = ".".join(base + ([child.module] if child.module else []))
                names = [f"{source_module}.{a.name}" for a in child.names]
                found.extend((n, in_function) for n in [source_module, *names])
            elif isinstance(child, ast.Import):
                found.extend((a.name, in_function) for a in child.names)
            visit(child, inner)

    visit(ast.parse(source), False)
    return found


def layer(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[0] == "pifuzz_rllib" else None


SOURCES = sorted(PACKAGE.rglob("*.py"))
MODULES = {module_name(p) for p in SOURCES}


def edges() -> dict[str, set[str]]:
    graph = {module_name(p): set() for p in SOURCES}
    for p in SOURCES:
        for name, in_function in imports(p):
            if name in MODULES and name != module_name(p) and not in_function:
                graph[module_name(p)].add(name)
    return graph


@pytest.mark.parametrize(
    "source, seen",
    [
        ("from ray.rllib.utils.framework import try_import_torch", "ray.rllib.utils.framework"),
        ("import ray.rllib", "ray.rllib"),
        ("import ray.rllib as rl", "ray.rllib"),
        ("from ray import rllib", "ray.rllib"),
        ("from . import multiset", "pifuzz_rllib.core.multiset"),
        ("from .multiset import canonical", "pifuzz_rllib.core.multiset"),
        ("from ..io import pool", "pifuzz_rllib.io.pool"),
        ("from .domains.base import Domain", "pifuzz_rllib.core.domains.base"),
    ],
)
@pytest.mark.parametrize("in_function", [False, True])
def test_every_import_form_is_seen_with_its_place(source, seen, in_function):
    text = f"def f():\n    {source}\n" if in_function else f"{source}\n"
    assert (seen, in_function) in imports_in(text, "pifuzz_rllib.core.pstar")


def test_relative_imports_in_a_package_init_start_from_the_package_itself():
    assert ("pifuzz_rllib.core.domains.base", False) in imports_in(
        "from .base import Domain", "pifuzz_rllib.core.domains", True
    )


def test_the_package_has_no_import_cycle():
    graph, state = edges(), {}

    def visit(m: str, path: list[str]) -> None:
        state[m] = "open"
        for n in graph[m]:
            if state.get(n) == "open":
                raise AssertionError("import cycle: " + " -> ".join(path[path.index(n) :] + [n]))
            if n not in state:
                visit(n, path + [n])
        state[m] = "done"

    for m in sorted(graph):
        if m not in state:
            visit(m, [m])


def test_imports_point_down_the_layers():
    for p in SOURCES:
        own = layer(module_name(p))
        if own not in LAYERS:
            continue
        for name, _ in imports(p):
            other = layer(name)
            if other in LAYERS and other != own:
                assert LAYERS.index(other) > LAYERS.index(own), f"{module_name(p)} imports {name} (up the layers)"


def test_the_core_needs_neither_ray_nor_rllib():
    for p in (PACKAGE / "core").rglob("*.py"):
        for name, _ in imports(p):
            assert name.split(".")[0] != "ray", f"{module_name(p)} imports {name}"


def test_only_the_cli_imports_inside_functions():
    for p in SOURCES:
        if layer(module_name(p)) == "cli":
            continue
        late = [name for name, in_function in imports(p) if in_function]
        assert not late, f"{module_name(p)} imports {late} inside a function"


def test_the_layer_list_covers_every_subpackage_and_top_module():
    tops = {layer(m) for m in MODULES} - {None, "examples", "configs", "__init__"}
    assert tops <= set(LAYERS), tops - set(LAYERS)


TEXT = [
    ROOT / "README.md",
    ROOT / "CHANGELOG.md",
    *sorted((ROOT / "docs").rglob("*.md")),
    *sorted((ROOT / "configs").glob("*.yaml")),
    *sorted((ROOT / "deploy").glob("*")),
    *SOURCES,
    *sorted((ROOT / "benchmarks").glob("*")),
]


@pytest.mark.parametrize("path", [p for p in TEXT if p.is_file()], ids=lambda p: str(p.relative_to(ROOT)))
def test_no_session_history_in_docs_docstrings_or_configs(path):
    for n, line in enumerate(path.read_text().splitlines(), 1):
        assert not HISTORY.search(line), f"{path.relative_to(ROOT)}:{n}: {line.strip()}"


def test_the_readme_is_a_front_door():
    assert len((ROOT / "README.md").read_text().splitlines()) <= 250
