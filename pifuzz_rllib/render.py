"""See a bug: the runs of a policy from s and from s' of one pair, side by side, as a GIF or an MP4; and a
test's Markdown report with its worst bugs (``pifuzz test --report``).

Run i of pair k is the oracle's run i: both episodes are restored with the env seed
``run_seed(seed, k, i)`` and the policy acts greedily (as in ``pifuzz test``), so the
picture shows exactly the runs the verdict was given on. Frames are each env's own
``rgb_array`` rendering; the header of each panel names the side and gives the run's
return and outcome.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import gymnasium as gym
import imageio.v2 as imageio
import numpy as np
from PIL import Image, ImageDraw

from pifuzz_rllib.core.domains.base import OUTCOMES, Domain, StateRecord
from pifuzz_rllib.core.errors import PifuzzError
from pifuzz_rllib.core.fuzzer import Pool
from pifuzz_rllib.core.oracle import VERDICTS, OracleSettings, PairResult, TestResult
from pifuzz_rllib.core.policies import BatchPolicy
from pifuzz_rllib.io.atomic import atomic_path, write_text

os.environ.setdefault("SDL_VIDEODRIVER", "offscreen")  # no display (not "dummy": highway-env then draws nothing)
PANEL_WIDTH = 360  # pixels per side
HEADER = 22  # pixels of text above each panel
MAX_STEPS = 5000  # a run longer than this is cut (no domain of the paper comes near it)


@dataclasses.dataclass
class Run:
    """One episode as played: its frames (every ``every``-th step and the last), return and outcome."""

    frames: list[np.ndarray]
    ret: float
    outcome: str
    steps: int


def frame(env: gym.Env) -> np.ndarray:
    """The env's own ``rgb_array`` picture of its current state."""
    u = env.unwrapped
    u.render_mode = "rgb_array"  # the domains make their envs without one; rendering does not change the state
    picture = u.render()
    if picture is None:
        raise PifuzzError(f"{type(u).__name__} renders no rgb_array picture")
    return np.asarray(picture, dtype=np.uint8)


def play(domain: Domain, env: gym.Env, state: StateRecord, seed: int, policy: BatchPolicy, every: int = 1) -> Run:
    """Restore ``state`` with ``seed`` and run ``policy`` to the episode's end, recording frames."""
    obs = domain.restore(env, state, seed=seed)
    frames, ret = [frame(env)], 0.0
    for t in range(1, MAX_STEPS + 1):
        action = np.asarray(policy(np.asarray(obs, dtype=np.float32)[None]))[0]
        obs, r, term, trunc, info = env.step(action)
        ret += float(r)
        if term or trunc:
            frames.append(frame(env))
            return Run(frames, ret, domain.outcome(env, float(r), term, trunc, info), t)
        if t % every == 0:
            frames.append(frame(env))
    raise PifuzzError(f"the episode from this state did not end within {MAX_STEPS} steps")


def panel(picture: np.ndarray, title: str) -> Image.Image:
    """``picture`` scaled to ``PANEL_WIDTH`` under a header line."""
    image = Image.fromarray(picture)
    height = round(image.height * PANEL_WIDTH / image.width)
    image = image.resize((PANEL_WIDTH, height), Image.Resampling.NEAREST)
    out = Image.new("RGB", (PANEL_WIDTH, height + HEADER), "white")
    out.paste(image, (0, HEADER))
    ImageDraw.Draw(out).text((4, 4), title, fill="black")
    return out


def side_by_side(runs: list[Run], titles: list[str]) -> list[Image.Image]:
    """One picture per frame, the runs' panels next to each other; a run that ended stays on its last frame."""
    n = max(len(r.frames) for r in runs)
    pictures = []
    for k in range(n):
        panels = [panel(r.frames[min(k, len(r.frames) - 1)], t) for r, t in zip(runs, titles)]
        out = Image.new("RGB", (sum(p.width for p in panels), max(p.height for p in panels)), "white")
        x = 0
        for p in panels:
            out.paste(p, (x, 0))
            x += p.width
        pictures.append(out)
    return pictures


def title(side: str, run: Run) -> str:
    return f"{side}: return {run.ret:.2f}, {run.outcome} after {run.steps} steps"


def write_movie(path: str | Path, pictures: list[Image.Image], fps: int) -> None:
    """A GIF (``.gif``) or an MP4 (``.mp4``, through imageio's ffmpeg), written atomically."""
    path = Path(path)
    with atomic_path(path) as tmp:
        if path.suffix == ".gif":
            pictures[0].save(
                tmp, format="GIF", save_all=True, append_images=pictures[1:], duration=round(1000 / fps), loop=0
            )
        elif path.suffix == ".mp4":
            with imageio.get_writer(
                tmp, format="FFMPEG", fps=fps, macro_block_size=1, output_params=["-f", "mp4"]
            ) as writer:
                for p in pictures:
                    writer.append_data(np.asarray(p))
        else:
            raise PifuzzError(f"{path}: the output must end in .gif or .mp4")


def render_pair(
    domain: Domain, s_relaxed: StateRecord | None, s: StateRecord | None, seed: int, policy: BatchPolicy, every: int = 1
) -> tuple[list[Image.Image], dict[str, Run]]:
    """The pictures of the runs from s and from s' (either may be None: that side is left out), and the runs."""
    runs = {}
    for side, state in (("s", s), ("s'", s_relaxed)):
        if state is not None:
            runs[side] = play(domain, domain.make_env(), state, seed, policy, every)
    return side_by_side(list(runs.values()), [title(side, r) for side, r in runs.items()]), runs


def worst_bugs(result: TestResult, top: int) -> list[PairResult]:
    """The ``top`` bugs (under the test's verdict) with the largest mean return gap r(τ) − r(τ')."""
    bugs = [r for r in result.results if r.bug]
    return sorted(bugs, key=lambda r: float(np.mean(r.returns) - np.mean(r.returns_relaxed)), reverse=True)[:top]


def write_report(
    folder: Path,
    result: TestResult,
    pool: Pool,
    policy: BatchPolicy,
    settings: OracleSettings,
    name: str,
    top: int = 5,
    every: int = 2,
) -> Path:
    """``folder/report.md``: the test's counts, and its worst bugs, each with a GIF of its first run."""
    folder.mkdir(parents=True, exist_ok=True)
    counts = result.outcome_counts()
    lines = [
        f"# {name} on {pool.domain.name}",
        "",
        f"{len(result.results)} pairs, N = {settings.runs}, oracle seed {settings.seed}, "
        f"verdict that counts: `{settings.verdict}`; expected reward {result.expected_reward:.2f} "
        f"over {len(result.reset_returns)} episodes from resets.",
        "",
        "| verdict | bugs |",
        "|---|---|",
        *[f"| {v} | {len(result.bugs_by(v))} |" for v in VERDICTS],
        "",
        "| runs | " + " | ".join(OUTCOMES) + " |",
        "|---" * (len(OUTCOMES) + 1) + "|",
        *[
            f"| {side} | " + " | ".join(str(counts[key][o]) for o in OUTCOMES) + " |"
            for side, key in (("from s", "s"), ("from s'", "s_relaxed"), ("from resets", "reset"))
        ],
        "",
    ]
    worst = worst_bugs(result, top)
    if worst:
        lines += [
            f"## The {len(worst)} worst bugs (largest mean return gap r(τ) − r(τ'))",
            "",
            "| pair | mean r(τ) | mean r(τ') | outcomes from s | outcomes from s' |",
            "|---|---|---|---|---|",
        ]
        lines += [
            f"| {r.pair_id} | {np.mean(r.returns):.2f} | {np.mean(r.returns_relaxed):.2f} | "
            f"{', '.join(r.outcomes)} | {', '.join(r.outcomes_relaxed)} |"
            for r in worst
        ]
        for r in worst:
            gif = folder / f"pair-{r.pair_id}.gif"
            pictures, _ = render_pair(
                pool.domain, pool.s_relaxed[r.pair_id], pool.s[r.pair_id], r.seeds[0], policy, every
            )
            write_movie(gif, pictures, fps=25)
            lines += [
                "",
                f"### Pair {r.pair_id}, run 0 (env seed {r.seeds[0]})",
                "",
                f"![pair {r.pair_id}]({gif.name})",
            ]
    else:
        lines += ["No bug under the verdict that counts."]
    report = folder / "report.md"
    write_text(report, "\n".join(lines) + "\n")
    return report
