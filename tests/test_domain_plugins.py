"""Domains from outside the package: named by MODULE:CLASS, path/to/file.py:CLASS or an entry point, recorded
in the files they make, and never imported because a file names them."""

from __future__ import annotations

import sys
from pathlib import Path

import domain_plugins
import numpy as np
import pyarrow.parquet as pq
import pytest
from domain_plugins import Corridor

from pifuzz_rllib.cli import main
from pifuzz_rllib.core import domains
from pifuzz_rllib.core.config import FuzzConfig, RunConfig, load_config, to_yaml
from pifuzz_rllib.core.errors import PifuzzError
from pifuzz_rllib.core.fuzzer import fuzz
from pifuzz_rllib.io.pool import pool_info, read_pool, write_pool

PLUGINS = Path(domain_plugins.__file__)
# A plugin that leaves a mark when it is imported.
MARKING = """
import dataclasses, pathlib
from typing import ClassVar
from domain_plugins import Corridor
pathlib.Path(__file__).with_name("imported").touch()

@dataclasses.dataclass(frozen=True)
class Marked(Corridor):
    name: ClassVar[str] = "marked"
"""


@pytest.fixture
def no_plugins(monkeypatch):
    """A process in which no plugin has been named yet."""
    monkeypatch.setattr(domains, "_PLUGINS", {})


def test_a_plugin_is_named_by_module_or_by_file(no_plugins):
    assert domains.domain_class("domain_plugins:Corridor") is Corridor
    assert domains.domain_class(f"{PLUGINS}:Corridor") is Corridor  # the same file is the same module
    assert domains.get("corridor").name == "corridor"  # by its name, once named


@pytest.mark.parametrize(
    "spec, message",
    [
        ("domain_plugins:right", "not a subclass of pifuzz_rllib.core.domains.Domain"),
        ("domain_plugins:Nope", "has no class 'Nope'"),
        ("no_such_module_xyz:Corridor", "cannot import 'no_such_module_xyz'"),
        ("missing/file.py:Corridor", "file 'missing/file.py' not found"),
        ("corridor", "unknown domain 'corridor'"),
    ],
)
def test_a_bad_plugin_is_one_clear_error(no_plugins, spec, message):
    with pytest.raises(PifuzzError, match=message):
        domains.domain_class(spec)


def test_a_plugin_may_not_take_a_built_in_name(no_plugins, tmp_path):
    path = tmp_path / "clash.py"
    path.write_text(MARKING.replace('"marked"', '"lunar-lander"'))
    with pytest.raises(PifuzzError, match="is a built-in domain's"):
        domains.domain_class(f"{path}:Marked")


def test_an_installed_entry_point_registers_a_name(no_plugins, monkeypatch, tmp_path):
    info = tmp_path / "corridor_plugin-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: corridor-plugin\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text("[pifuzz_rllib.domains]\ncorridor = domain_plugins:Corridor\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    assert "corridor" in domains.names()
    assert domains.domain_class("corridor") is Corridor
    monkeypatch.setattr(domains, "_PLUGINS", {})
    assert domains.recorded_class("corridor", "domain_plugins:Corridor", "f") is Corridor


@pytest.fixture
def plugin_pool(no_plugins, tmp_path) -> tuple[Path, str]:
    """A pool of a plugin named by its file; then a process in which neither it nor its module was loaded."""
    plugin = tmp_path / "marked.py"
    plugin.write_text(MARKING)
    spec = f"{plugin}:Marked"
    path = tmp_path / "pool.parquet"
    write_pool(path, fuzz(domains.get(spec), FuzzConfig(pairs=3, ct=0.0, fmb=4), seed=0))
    (tmp_path / "imported").unlink()
    domains._PLUGINS.clear()
    del sys.modules["marked"]
    return path, spec


def test_a_pool_records_the_plugins_import_path_and_options(plugin_pool):
    path, spec = plugin_pool
    info = pool_info(path)  # reads the footer only
    assert info["domain"] == "marked" and info["domain_options"] == {}
    assert pq.read_schema(path).metadata[b"pifuzz.domain_import"] == spec.encode()


def test_reading_a_plugins_pool_never_imports_the_plugin(plugin_pool):
    path, spec = plugin_pool
    with pytest.raises(PifuzzError, match=f"plugin domain 'marked' \\({spec}\\), which pifuzz imports only when"):
        read_pool(path)
    assert not (path.parent / "imported").exists() and "marked" not in sys.modules


def test_a_plugins_pool_is_read_once_the_user_names_the_plugin(plugin_pool):
    path, spec = plugin_pool
    domain = domains.get(spec)
    pool = read_pool(path, expect=domain)
    assert len(pool) == 3 and type(pool.domain) is type(domain)


def test_a_config_names_a_plugin_file_relative_to_its_folder(no_plugins, tmp_path, monkeypatch):
    folder = tmp_path / "mine"
    folder.mkdir()
    (folder / "corridor_copy.py").write_text(PLUGINS.read_text().replace('"corridor"', '"corridor-copy"'))
    (folder / "run.yaml").write_text("domain: {name: corridor_copy.py:Corridor}\nfuzz: {pairs: 2, ct: 0, fmb: 3}\n")
    monkeypatch.chdir(tmp_path)
    config = load_config("mine/run.yaml")
    assert config.domain.name == "mine/corridor_copy.py:Corridor"
    assert config.domain.build().name == "corridor-copy"


def test_a_relaxation_by_attribute_ends_with_its_episode():
    d = Corridor()
    env = d.make_env()
    env.reset(seed=0)
    env.step(1)
    relaxed = d.relax(d.snapshot(env), np.random.default_rng(0))
    d.restore(env, relaxed)
    assert env.unwrapped.goal == 4 and d.snapshot(env)["goal"] == 4
    env.reset(seed=1)
    assert env.unwrapped.goal == 6 and d.snapshot(env)["goal"] == 6


def test_a_config_read_from_a_data_file_never_imports_the_plugin_it_names(no_plugins, tmp_path):
    plugin = tmp_path / "marked.py"
    plugin.write_text(MARKING)
    saved = tmp_path / "config.yaml"  # as in a checkpoint or a run folder
    saved.write_text(f"domain: {{name: {plugin}:Marked}}\nfuzz: {{pairs: 2, ct: 0, fmb: 3}}\n")
    with pytest.raises(PifuzzError, match="names the plugin domain .*marked.py:Marked, which pifuzz imports only"):
        load_config(saved, import_plugins=False)
    assert not (tmp_path / "imported").exists()
    named = load_config(saved)  # the user's own config: imported
    assert (tmp_path / "imported").exists()
    assert load_config(saved, import_plugins=False).domain == named.domain
    del sys.modules["marked"]


def test_a_run_config_records_a_plugin_file_by_its_absolute_path(no_plugins, monkeypatch):
    monkeypatch.chdir(PLUGINS.parent.parent)
    raw = {"domain": {"name": "tests/domain_plugins.py:Corridor"}, "fuzz": {"pairs": 2, "ct": 0, "fmb": 3}}
    written = to_yaml(RunConfig.model_validate(raw))
    assert f"name: {PLUGINS}:Corridor" in written


def test_domain_names_a_plugin_for_commands_without_a_config(plugin_pool, capsys, tmp_path):
    path, spec = plugin_pool
    kept = tmp_path / "kept.parquet"
    command = ["pool", "filter", str(path), "--solvable-by", "domain_plugins:right", "--out", str(kept)]
    assert main(command) == 2
    assert f"pass --domain {spec}" in capsys.readouterr().err and "marked" not in sys.modules
    assert main([*command, "--domain", spec]) == 0
    assert "kept 3 of 3 pairs" in capsys.readouterr().out


def test_pifuzz_fuzz_takes_a_plugin_domain_without_a_config(no_plugins, capsys, tmp_path):
    out, spec = tmp_path / "pool.parquet", f"{PLUGINS}:Corridor"
    assert main(["fuzz", "--domain", spec, "--pairs", "4", "--out", str(out), "--quiet"]) == 2
    assert f"--domain {spec}: no config gives --ct, --fmb: pass them" in capsys.readouterr().err
    assert (
        main(["fuzz", "--domain", spec, "--pairs", "4", "--ct", "0", "--fmb", "3", "--out", str(out), "--quiet"]) == 0
    )
    pool = read_pool(out, expect=Corridor())
    assert len(pool) == 4 and pool.fuzz["settings"]["ct"] == 0 and pool.fuzz["settings"]["fmb"] == 3


def test_pifuzz_test_tests_a_plugins_pool_named_by_domain_without_a_config(ray_session, no_plugins, capsys, tmp_path):
    pool, spec = tmp_path / "pool.parquet", f"{PLUGINS}:Corridor"
    assert (
        main(["fuzz", "--domain", spec, "--pairs", "4", "--ct", "0", "--fmb", "3", "--out", str(pool), "--quiet"]) == 0
    )
    capsys.readouterr()
    command = ["test", "--pool", str(pool), "--policy", "domain_plugins:right", "--runs", "2", "--workers", "1"]
    command += ["--domain", spec, "--out", str(tmp_path / "results.parquet"), "--quiet"]
    assert main(command) == 0
    assert capsys.readouterr().out.startswith("4 pairs, 0 bugs (return verdict), ")
