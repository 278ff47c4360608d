"""Pool files and the CLI: typed Parquet, one-line errors, nothing on disk lost."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from pifuzz_rllib.cli import EXIT_BAD_INPUT, main
from pifuzz_rllib.core import domains
from pifuzz_rllib.core.config import FuzzConfig
from pifuzz_rllib.core.errors import PifuzzError
from pifuzz_rllib.core.fuzzer import fuzz
from pifuzz_rllib.io.atomic import atomic_path
from pifuzz_rllib.io.pool import SCHEMA_VERSION, read_pool, to_table, write_pool

CONFIGS = Path(__file__).resolve().parent.parent / "configs"


@pytest.fixture(scope="module")
def pool_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("pool") / "goto.parquet"
    write_pool(path, fuzz(domains.get("goto-object"), FuzzConfig(pairs=12, ct=1.0, fmb=10), seed=0))
    return path


def write_config(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "config.yaml"
    path.write_text(text)
    return path


def run_cli(capsys, *argv: str) -> tuple[int, str]:
    code = main(list(argv))
    err = capsys.readouterr().err
    return code, err


def assert_one_line_error(code: int, err: str, *fragments: str) -> None:
    assert code == EXIT_BAD_INPUT
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pifuzz: error: "), err
    assert "Traceback" not in err
    for f in fragments:
        assert f in lines[0]


# -- pool files --------------------------------------------------------------


def test_a_pool_reads_back_identically(pool_file):
    pool = read_pool(pool_file)
    assert to_table(pool).equals(pq.read_table(pool_file).replace_schema_metadata(None).cast(to_table(pool).schema))
    assert len(pool) == 12 and pool.domain.name == "goto-object"


def test_a_pool_is_readable_with_pyarrow_alone(pool_file):
    table = pq.read_table(pool_file)
    meta = {k.decode(): v.decode() for k, v in table.schema.metadata.items() if k.startswith(b"pifuzz.")}
    assert meta["pifuzz.schema_version"] == str(SCHEMA_VERSION) and meta["pifuzz.kind"] == "pair-pool"
    assert meta["pifuzz.domain"] == "goto-object"
    assert json.loads(meta["pifuzz.domain_options"]) == domains.get("goto-object").options()
    row = table.slice(0, 1).to_pylist()[0]
    assert set(row) == {"pair_id", "s_relaxed", "s", "obs"}
    assert isinstance(row["s"]["grid"], list) and isinstance(row["s"]["mission"], str)


def test_a_restored_pool_state_replays_like_the_original(pool_file):
    d = domains.get("goto-object")
    pool = read_pool(pool_file)
    for s, obs in zip(pool.s, pool.obs):
        assert np.array_equal(d.restore(d.make_env(), s), obs)


def test_a_pool_of_another_domain_is_refused(pool_file):
    with pytest.raises(PifuzzError, match="pair-pool of domain 'goto-object'.*not 'dynamic-obstacles'"):
        read_pool(pool_file, expect=domains.get("dynamic-obstacles"))


def test_a_pool_of_the_same_domain_with_other_options_is_refused(pool_file):
    with pytest.raises(PifuzzError, match="pair-pool of domain 'goto-object'"):
        read_pool(pool_file, expect=domains.get("goto-object", size=8))


def test_a_pool_of_another_schema_version_is_refused(pool_file, tmp_path):
    table = pq.read_table(pool_file)
    meta = {**table.schema.metadata, b"pifuzz.schema_version": b"99"}
    pq.write_table(table.replace_schema_metadata(meta), tmp_path / "v99.parquet")
    with pytest.raises(PifuzzError, match="pair-pool schema version 99; this pifuzz reads version 1"):
        read_pool(tmp_path / "v99.parquet")


def test_a_parquet_file_that_is_not_a_pool_is_refused(tmp_path):
    pq.write_table(pa.table({"x": [1, 2]}), tmp_path / "other.parquet")
    with pytest.raises(PifuzzError, match="not a pair-pool file"):
        read_pool(tmp_path / "other.parquet")


def test_a_pool_whose_columns_do_not_match_its_domain_is_refused(pool_file, tmp_path):
    table = pq.read_table(pool_file)
    pq.write_table(table.drop_columns(["obs"]).replace_schema_metadata(table.schema.metadata), tmp_path / "x.parquet")
    with pytest.raises(PifuzzError, match="columns do not match the pair-pool schema"):
        read_pool(tmp_path / "x.parquet")


def test_the_pool_writer_uses_no_pickle(pool_file):
    assert b"pickle" not in pool_file.read_bytes().lower()


# -- atomic writes -------------------------------------------------------------


def test_a_failed_write_leaves_the_old_file_and_no_temp(tmp_path):
    target = tmp_path / "out.parquet"
    target.write_bytes(b"old")
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            tmp.write_bytes(b"half")
            raise RuntimeError("disk full")
    assert target.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.parquet"]


# -- CLI ---------------------------------------------------------------------------


def test_fuzz_writes_a_pool_that_pool_info_describes(tmp_path, capsys):
    out = tmp_path / "pool.parquet"
    code = main(
        [
            "fuzz",
            "--config",
            str(CONFIGS / "goto-object.yaml"),
            "--pairs",
            "7",
            "--seed",
            "2",
            "--out",
            str(out),
            "--quiet",
        ]
    )
    assert code == 0
    capsys.readouterr()
    assert main(["pool", "info", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "domain: goto-object" in printed and "pairs: 7" in printed and "schema version: 1" in printed


def test_fuzz_with_a_policy_given_as_module_function(tmp_path, capsys, monkeypatch):
    (tmp_path / "my_policies.py").write_text("def forward(obs):\n    return 2\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    out = tmp_path / "pool.parquet"
    code = main(
        [
            "fuzz",
            "--config",
            str(CONFIGS / "goto-object.yaml"),
            "--pairs",
            "5",
            "--policy",
            "my_policies:forward",
            "--out",
            str(out),
            "--quiet",
        ]
    )
    assert code == 0
    assert read_pool(out).fuzz["policy"] == "my_policies:forward"


def test_fuzz_with_the_guard_and_a_solvable_by_policy_reports_what_it_kept(tmp_path, capsys):
    out = tmp_path / "pool.parquet"
    code = main(
        [
            "fuzz",
            "--config",
            str(CONFIGS / "lunar-lander.yaml"),
            "--pairs",
            "4",
            "--guard",
            "--solvable-by",
            "pifuzz_rllib.examples.heuristics:lunar_lander",
            "--solvable-runs",
            "2",
            "--out",
            str(out),
            "--quiet",
        ]
    )
    assert code == 0
    pool = read_pool(out)
    c, settings = pool.fuzz["counters"], pool.fuzz["settings"]
    assert settings["guard"] and settings["solvable_by"] == "pifuzz_rllib.examples.heuristics:lunar_lander"
    assert settings["solvable_runs"] == 2 and c["solvable_env_steps"] > 0
    printed = capsys.readouterr().out
    assert f"guard: {c['guarded']} novel states refused" in printed
    assert f"kept 4 of {4 + c['not_solvable']} novel states" in printed


def test_pool_filter_keeps_the_guarded_pairs_and_says_how_many(tmp_path, capsys):
    pool, out = tmp_path / "pool.parquet", tmp_path / "guarded.parquet"
    write_pool(pool, fuzz(domains.get("lunar-lander"), FuzzConfig(pairs=12, ct=0.2, fmb=40, p_seed=0.9), seed=2))
    assert main(["pool", "filter", str(pool), "--guard", "--out", str(out)]) == 0
    kept, source = read_pool(out), read_pool(pool)
    f = kept.fuzz["filtered"]
    assert f["guard"] and f["from_pairs"] == 12 and len(kept) == 12 - f["guarded"] and 0 < len(kept) < 12
    assert capsys.readouterr().out.startswith(f"kept {len(kept)} of 12 pairs ({f['guarded']} refused by the guard")
    assert all(s in source.s for s in kept.s)
    assert main(["pool", "filter", str(pool), "--out", str(out)]) == EXIT_BAD_INPUT


@pytest.mark.parametrize(
    "config, fragments",
    [
        ("domain: {name: pong}\nfuzz: {pairs: 5, ct: 1, fmb: 3}\n", ["domain.name", "unknown domain 'pong'"]),
        ("domain: {name: goto-object}\nfuzz: {pairs: 5, ct: 1, fmb: 3, speed: 2}\n", ["fuzz.speed", "Extra inputs"]),
        (
            "domain: {name: goto-object}\nfuzz: {pairs: 5, ct: -1, fmb: 3}\n",
            ["fuzz.ct", "greater than or equal to 0", "-1"],
        ),
        ("domain: {name: goto-object}\nfuzz: {pairs: 0, ct: 1, fmb: 3}\n", ["fuzz.pairs", "greater than 0"]),
        ("domain: {name: goto-object}\nfuzz: {pairs: 5, ct: 1, fmb: 3, p_seed: 1.5}\n", ["fuzz.p_seed", "1.5"]),
        (
            "domain: {name: goto-object, options: {colour: red}}\nfuzz: {pairs: 5, ct: 1, fmb: 3}\n",
            ["domain", "unknown option(s) ['colour']"],
        ),
        ("domain: {name: goto-object, options: {size: large}}\nfuzz: {pairs: 5, ct: 1, fmb: 3}\n", ["size"]),
        ("domain: {name: goto-object}\n", ["fuzz", "Field required"]),
        ("domain: [unclosed\n", ["not valid YAML"]),
    ],
)
def test_a_bad_config_gets_one_line_naming_the_key(tmp_path, capsys, config, fragments):
    path = write_config(tmp_path, config)
    out = tmp_path / "pool.parquet"
    code, err = run_cli(capsys, "fuzz", "--config", str(path), "--out", str(out), "--quiet")
    assert_one_line_error(code, err, str(path), *fragments)
    assert not out.exists()


def test_a_missing_config_is_named(tmp_path, capsys):
    code, err = run_cli(capsys, "fuzz", "--config", str(tmp_path / "nope.yaml"), "--out", str(tmp_path / "o.parquet"))
    assert_one_line_error(code, err, "nope.yaml", "config file not found")


@pytest.mark.parametrize("damage", ["missing", "truncated", "corrupt", "empty"])
def test_a_damaged_pool_file_gets_one_line(pool_file, tmp_path, capsys, damage):
    path = tmp_path / "pool.parquet"
    data = pool_file.read_bytes()
    if damage == "truncated":
        path.write_bytes(data[: len(data) // 2])
    elif damage == "corrupt":
        path.write_bytes(data[:100] + bytes(np.random.default_rng(0).integers(0, 256, len(data) - 100, dtype=np.uint8)))
    elif damage == "empty":
        path.write_bytes(b"")
    code, err = run_cli(capsys, "pool", "info", str(path))
    assert_one_line_error(code, err, str(path))


def test_a_failed_fuzz_keeps_the_existing_output(tmp_path, capsys):
    out = tmp_path / "pool.parquet"
    out.write_bytes(b"precious")
    path = write_config(
        tmp_path, "domain: {name: goto-object}\nfuzz: {pairs: 3, ct: 1.0e9, fmb: 3, stall_iterations: 5}\n"
    )
    code, err = run_cli(capsys, "fuzz", "--config", str(path), "--out", str(out), "--force", "--quiet")
    assert_one_line_error(code, err, "found 0 of 3 pairs")
    assert out.read_bytes() == b"precious"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["config.yaml", "pool.parquet"]


def test_a_time_budget_ends_the_fuzz_with_a_valid_pool_and_says_so(tmp_path, capsys):
    out = tmp_path / "pool.parquet"
    argv = ["fuzz", "--config", "goto-object", "--pairs", "1000000", "--seconds", "1", "--out", str(out), "--quiet"]
    assert main(argv) == 0
    pool, printed = read_pool(out), capsys.readouterr().out
    assert 0 < len(pool) < 10**6 and pool.fuzz["ended_by"] == "seconds"
    assert f"the time budget (--seconds 1) ended the fuzz: the pool has {len(pool)} of the 1000000 pairs" in printed


def test_a_stalled_fuzz_writes_the_pairs_it_found_and_names_ct(tmp_path, capsys):
    import domain_plugins

    out = tmp_path / "pool.parquet"
    path = write_config(
        tmp_path,
        f"domain: {{name: {domain_plugins.__file__}:Corridor}}\n"
        "fuzz: {pairs: 100, ct: 0.5, fmb: 3, stall_iterations: 300}\n",
    )
    code, err = run_cli(capsys, "fuzz", "--config", str(path), "--out", str(out), "--quiet")
    pool = read_pool(out)
    assert 0 < len(pool) < 100 and pool.fuzz["ended_by"] == "stall"
    assert_one_line_error(code, err, f"found {len(pool)} of 100 pairs, then none in", "CT=0.5", f"-> {out}")


@pytest.mark.parametrize(
    "spec, fragment",
    [
        ("nomodule_xyz:f", "cannot import"),
        ("os:nope", "no callable 'nope'"),
        ("justaname", "justaname: checkpoint not found"),
    ],
)
def test_a_bad_policy_spec_gets_one_line(tmp_path, capsys, spec, fragment):
    code, err = run_cli(
        capsys,
        "fuzz",
        "--config",
        str(CONFIGS / "goto-object.yaml"),
        "--policy",
        spec,
        "--out",
        str(tmp_path / "o.parquet"),
    )
    assert_one_line_error(code, err, fragment)


def test_the_installed_command_prints_no_traceback(tmp_path):
    result = subprocess.run(
        [sys.executable, "-m", "pifuzz_rllib.cli", "pool", "info", str(tmp_path / "x.parquet")],
        capture_output=True,
        text=True,
    )
    assert result.returncode == EXIT_BAD_INPUT
    assert result.stderr.strip() == f"pifuzz: error: {tmp_path / 'x.parquet'}: pair-pool file not found"


@pytest.mark.parametrize("name", domains.names())
def test_every_shipped_config_is_valid(name):
    from pifuzz_rllib.core.config import load_config

    config = load_config(CONFIGS / f"{name}.yaml")
    assert config.domain.name == name
    assert config.fuzz.pairs == {"goto-object": 500, "dynamic-obstacles": 500, "intersection": 500}.get(name, 1000)


def test_an_option_the_header_lacks_counts_as_its_default(pool_file, tmp_path):
    table = pq.read_table(pool_file)
    recorded = json.loads(table.schema.metadata[b"pifuzz.domain_options"])
    del recorded["navigation_only"]  # as written before the option existed
    meta = {**table.schema.metadata, b"pifuzz.domain_options": json.dumps(recorded).encode()}
    pq.write_table(table.replace_schema_metadata(meta), tmp_path / "old.parquet")
    assert len(read_pool(tmp_path / "old.parquet", expect=domains.get("goto-object"))) == len(table)
    with pytest.raises(PifuzzError, match="pair-pool of domain 'goto-object'"):
        read_pool(tmp_path / "old.parquet", expect=domains.get("goto-object", navigation_only=True))


def test_a_closed_stdout_ends_quietly(pool_file):
    """`pifuzz ... | head`: the reader is gone before the output is written; no traceback."""
    read_end, write_end = os.pipe()
    os.close(read_end)  # every write now fails with EPIPE
    try:
        # unbuffered, so the first write fails inside the command, not in the exit flush
        result = subprocess.run(
            [sys.executable, "-m", "pifuzz_rllib.cli", "pool", "info", str(pool_file)],
            stdout=write_end,
            stderr=subprocess.PIPE,
            text=True,
            env={**os.environ, "PYTHONUNBUFFERED": "1"},
        )
    finally:
        os.close(write_end)
    assert (result.returncode, result.stderr) == (1, "")
