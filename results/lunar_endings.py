"""How lunar-lander episodes end, per committed run: landed, crashed, flew off, or the step limit (on the
ground or in the air), from the reset seeds that `pifuzz score` uses, greedily and with sampled actions.

    python results/lunar_endings.py results/lunar-lander --episodes 20

`pifuzz score` counts success / failure / timeout; this splits a failure into a crash (the hull touched the
ground: Gymnasium's ``game_over``) and flying off the screen (|x| >= 1), and a timeout into ending on the
ground (a leg in contact) or in the air. Prints a Markdown table.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from pifuzz_rllib.cli.common import policy_source
from pifuzz_rllib.core.config import load_config
from pifuzz_rllib.core.domains.lunar_lander import lander_state
from pifuzz_rllib.core.oracle import reset_seeds
from pifuzz_rllib.io.runs import CONFIG
from pifuzz_rllib.rllib.policy import resolve

ENDINGS = ("landed", "crashed", "flew off", "step limit, on the ground", "step limit, in the air")


def ending(env, terminated: bool) -> str:
    """How the episode that just ended ended (one of ``ENDINGS``)."""
    u = env.unwrapped
    state = lander_state(u)
    if not terminated:
        return ENDINGS[3] if state[6] or state[7] else ENDINGS[4]
    if u.game_over:
        return ENDINGS[1]
    return ENDINGS[2] if abs(state[0]) >= 1.0 else ENDINGS[0]


def endings(folder: Path, episodes: int, greedy: bool) -> tuple[list[float], list[str], list[int]]:
    """Return, ending and length of ``episodes`` episodes of the run's final policy from ordinary resets."""
    config = load_config(folder / CONFIG, import_plugins=False)
    domain = config.domain.build()
    env = domain.make_env()
    source = policy_source(str(folder), env)
    policy = resolve(source, env.observation_space, env.action_space, greedy=greedy, seed=config.seed)
    returns, ends, lengths = [], [], []
    for seed in reset_seeds(config.seed, episodes):
        obs, _ = env.reset(seed=seed)
        total, steps, done = 0.0, 0, False
        while not done:
            [action] = policy(np.asarray([obs], dtype=np.float32))
            obs, reward, terminated, truncated, _ = env.step(action)
            total, steps, done = total + float(reward), steps + 1, terminated or truncated
        returns.append(total)
        ends.append(ending(env, terminated))
        lengths.append(steps)
    return returns, ends, lengths


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("study_folder", help="results/lunar-lander: run folders, each with config.yaml and policy.parquet")
    p.add_argument("--episodes", type=int, default=20)
    args = p.parse_args()
    folders = sorted(f for f in Path(args.study_folder).iterdir() if (f / "policy.parquet").is_file())
    print("| run | actions | return | " + " | ".join(ENDINGS) + " | steps |")
    print("|---|---|---|" + "---|" * len(ENDINGS) + "---|")
    for folder in folders:
        for greedy in (True, False):
            returns, ends, lengths = endings(folder, args.episodes, greedy)
            counts = " | ".join(str(ends.count(e)) for e in ENDINGS)
            print(
                f"| {folder.name} | {'greedy' if greedy else 'sampled'} | {np.mean(returns):.1f} ± "
                f"{np.std(returns, ddof=1):.1f} | {counts} | {np.mean(lengths):.0f} |"
            )


if __name__ == "__main__":
    main()
