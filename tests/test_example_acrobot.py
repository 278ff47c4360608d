"""The worked example of docs/your-domain.md: examples/acrobot/ passes check-domain, and fuzz and test run on it."""

from __future__ import annotations

from pathlib import Path

import pyarrow.parquet as pq

from pifuzz_rllib.cli import main

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "acrobot"
DOMAIN, CONFIG = f"{EXAMPLE / 'acrobot.py'}:Acrobot", str(EXAMPLE / "acrobot.yaml")


def test_the_example_passes_check_domain_with_its_reference_policy(capsys):
    policy = f"{EXAMPLE / 'acrobot.py'}:energy_pump"
    assert main(["check-domain", DOMAIN, "--states", "4", "--policy", policy]) == 0
    out = capsys.readouterr().out
    assert out.count("PASS ") == 5 and "8 episodes: 8 success, 0 failure, 0 timeout" in out


def test_fuzz_then_test_on_the_example_finds_the_planted_bug(ray_session, capsys, tmp_path):
    pool, results = tmp_path / "pool.parquet", tmp_path / "results.parquet"
    fuzz = ["fuzz", "--config", CONFIG, "--pairs", "4", "--policy", f"{EXAMPLE / 'acrobot.py'}:energy_pump"]
    assert main([*fuzz, "--out", str(pool), "--quiet"]) == 0
    assert pq.read_schema(pool).metadata[b"pifuzz.domain_import"].endswith(b"acrobot.py:Acrobot")
    for policy, bugs in (("energy_pump", 0), ("stops_below_the_line", 4)):
        test = ["test", "--pool", str(pool), "--config", CONFIG, "--policy", f"{EXAMPLE / 'acrobot.py'}:{policy}"]
        assert (
            main([*test, "--workers", "1", "--reset-episodes", "2", "--out", str(results), "--force", "--quiet"]) == 0
        )
        assert sum(pq.read_table(results).column("bug").to_pylist()) == bugs, policy
    assert "4 pairs, 4 bugs (return verdict)" in capsys.readouterr().out


def test_the_walkthrough_shows_the_example_as_it_is():
    doc = (EXAMPLE.parent.parent / "docs" / "your-domain.md").read_text()
    for name in ("acrobot.py", "acrobot.yaml"):
        assert (EXAMPLE / name).read_text() in doc, f"docs/your-domain.md shows another {name}"
