"""Seeing a bug: `pifuzz replay` and `pifuzz test --report` render the oracle's own runs, for every domain family."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from pifuzz_rllib.cli import EXIT_BAD_INPUT, main
from pifuzz_rllib.core import domains
from pifuzz_rllib.core.config import FuzzConfig
from pifuzz_rllib.core.fuzzer import fuzz
from pifuzz_rllib.core.multiset import BugMultiset
from pifuzz_rllib.core.oracle import LockstepRunner, OracleSettings
from pifuzz_rllib.core.policies import batched
from pifuzz_rllib.examples.heuristics import lunar_lander
from pifuzz_rllib.io.bugs import write_bugs
from pifuzz_rllib.io.pool import write_pool
from pifuzz_rllib.render import PANEL_WIDTH, render_pair

FAMILIES = {  # one domain of each family, with a policy that is valid there
    "goto-object": batched(lambda obs: 2),  # MiniGrid: forward
    "lunar-lander": batched(lunar_lander),  # Box2D
    "highway": batched(lambda obs: 1),  # traffic: IDLE
}


@pytest.mark.parametrize("name", FAMILIES)
def test_the_rendered_runs_are_the_oracles_runs(name):
    d, policy = domains.get(name), FAMILIES[name]
    pool = fuzz(d, FuzzConfig(pairs=1, ct=0.0, fmb=3), seed=0)
    verdict = LockstepRunner(d, policy, OracleSettings(runs=1, seed=7, early_exit=False)).test(
        [(0, pool.s_relaxed[0], pool.s[0])]
    )[0]
    pictures, runs = render_pair(d, pool.s_relaxed[0], pool.s[0], verdict.seeds[0], policy, every=2)
    assert runs["s"].ret == verdict.returns[0] and runs["s'"].ret == verdict.returns_relaxed[0]
    assert (runs["s"].outcome, runs["s'"].outcome) == (verdict.outcomes[0], verdict.outcomes_relaxed[0])
    assert len(pictures) == max(len(r.frames) for r in runs.values()) >= 2
    assert pictures[0].width == 2 * PANEL_WIDTH
    assert len({p.tobytes() for p in pictures}) > 1  # the picture moves


def test_pifuzz_replay_writes_a_gif_an_mp4_and_a_single_panel_from_c(tmp_path, capsys):
    import imageio.v2 as imageio

    d = domains.get("lunar-lander")
    pool_path, out = tmp_path / "pool.parquet", tmp_path / "bug.gif"
    write_pool(pool_path, fuzz(d, FuzzConfig(pairs=2, ct=0.0, fmb=25), seed=0))
    argv = [
        "replay",
        "--pool",
        str(pool_path),
        "--pair",
        "1",
        "--policy",
        "pifuzz_rllib.examples.heuristics:lunar_lander",
    ]
    assert main([*argv, "--every", "4", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert printed.startswith("pair 1, run 0 (env seed ") and "from s return" in printed and "from s' return" in printed
    gif = Image.open(out)
    assert gif.n_frames > 1 and gif.size[0] == 2 * PANEL_WIDTH
    assert main([*argv, "--every", "4", "--out", str(tmp_path / "bug.mp4")]) == 0
    capsys.readouterr()
    assert imageio.get_reader(tmp_path / "bug.mp4").count_frames() >= gif.n_frames  # (a GIF merges repeated frames)

    c = BugMultiset(d)
    c.add([fuzz(d, FuzzConfig(pairs=1, ct=0.0, fmb=25), seed=0).s_relaxed[0]], [5], test=0)
    write_bugs(tmp_path / "bugs.parquet", c)
    one = tmp_path / "one.gif"
    assert (
        main(
            [
                "replay",
                "--pool",
                str(tmp_path / "bugs.parquet"),
                "--pair",
                "5",
                "--policy",
                "pifuzz_rllib.examples.heuristics:lunar_lander",
                "--out",
                str(one),
            ]
        )
        == 0
    )
    printed = capsys.readouterr().out
    assert Image.open(one).size[0] == PANEL_WIDTH and "from s' return" in printed and "from s return" not in printed


@pytest.mark.parametrize(
    "pair, out, fragment",
    [
        (9, "x.gif", "no pair 9; the pool has pairs 0 to 1"),
        (0, "x.png", "must end in .gif or .mp4"),
    ],
)
def test_bad_replay_input_gets_one_line(tmp_path, capsys, pair, out, fragment):
    pool_path = tmp_path / "pool.parquet"
    write_pool(pool_path, fuzz(domains.get("goto-object"), FuzzConfig(pairs=2, ct=0.0, fmb=3), seed=0))
    code = main(
        [
            "replay",
            "--pool",
            str(pool_path),
            "--pair",
            str(pair),
            "--policy",
            "pifuzz_rllib.examples.heuristics:lunar_lander",
            "--out",
            str(tmp_path / out),
        ]
    )
    err = capsys.readouterr().err
    assert code == EXIT_BAD_INPUT and fragment in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / out).exists()


def test_a_test_report_shows_the_worst_bugs_with_their_gifs(ray_session, tmp_path, capsys):
    d = domains.get("lunar-lander")
    pool_path = tmp_path / "pool.parquet"
    write_pool(pool_path, fuzz(d, FuzzConfig(pairs=6, ct=0.65, fmb=25), seed=0))

    (tmp_path / "crasher.py").write_text("def crash(obs):\n    return 0\n")
    report = tmp_path / "report"
    assert (
        main(
            [
                "test",
                "--pool",
                str(pool_path),
                "--policy",
                f"{tmp_path / 'crasher.py'}:crash",
                "--runs",
                "2",
                "--workers",
                "1",
                "--out",
                str(tmp_path / "r.parquet"),
                "--report",
                str(report),
                "--quiet",
            ]
        )
        == 0
    )
    text = (report / "report.md").read_text()
    import pyarrow.parquet as pq

    rows = pq.read_table(tmp_path / "r.parquet").to_pylist()
    bugs = [r for r in rows if r["bug"]]
    assert f"| return | {len(bugs)} |" in text
    gifs = sorted(report.glob("pair-*.gif"))
    assert len(gifs) == min(5, len(bugs)) > 0 and all(f"![pair {g.stem[5:]}]({g.name})" in text for g in gifs)
    gaps = sorted(bugs, key=lambda r: np.mean(r["returns"]) - np.mean(r["returns_relaxed"]), reverse=True)[:5]
    assert {g.name for g in gifs} == {f"pair-{r['pair_id']}.gif" for r in gaps}
