"""highway-env's intersection as the ``intersection`` domain configures it: env steps/s on one core, and where a
step's time goes.

    python benchmarks/intersection_profile.py [--seconds 15] [--repeats 2] [--profile-steps 400]

Rates: the domain's ``make_env()`` (``sim: highway-env``) stepped with a constant action (IDLE) and with uniform
random actions, in turns; each episode that ends is followed by ``reset(seed=next)``. Printed twice: env steps/s
counting the resets' time (the warm-up of 45 frames each) and counting only ``env.step``. Then a cProfile of
``--profile-steps`` random-action steps (resets not profiled), by cumulative time. cProfile itself slows the
many small calls, so its shares are indicative; the rates above are without it.
"""

from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import time

import numpy as np

from pifuzz_rllib.core import domains


def rates(env, constant: bool, seconds: float) -> tuple[float, float]:
    """(steps/s with resets, steps/s of env.step alone)."""
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    steps, episode, stepping = 0, 0, 0.0
    start = time.perf_counter()
    while time.perf_counter() - start < seconds:
        a = 1 if constant else int(rng.integers(3))
        t = time.perf_counter()
        _, _, te, tr, _ = env.step(a)
        stepping += time.perf_counter() - t
        steps += 1
        if te or tr:
            episode += 1
            env.reset(seed=episode)
    return steps / (time.perf_counter() - start), steps / stepping


def profile(env, steps: int) -> None:
    prof, rng, episode = cProfile.Profile(), np.random.default_rng(1), 100
    env.reset(seed=episode)
    for _ in range(steps):
        prof.enable()
        _, _, te, tr, _ = env.step(int(rng.integers(3)))
        prof.disable()
        if te or tr:
            episode += 1
            env.reset(seed=episode)
    pstats.Stats(prof).sort_stats("cumulative").print_stats(40)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=15.0, help="length of each turn")
    ap.add_argument("--repeats", type=int, default=2, help="turns of each action mode")
    ap.add_argument("--profile-steps", type=int, default=400, help="steps profiled (0: no profile)")
    args = ap.parse_args()
    env = domains.get("intersection").make_env()  # sim absent: highway-env
    print(f"load average at start: {os.getloadavg()[0]:.2f}")
    for _ in range(args.repeats):
        for constant in (True, False):
            with_resets, alone = rates(env, constant, args.seconds)
            name = "constant IDLE" if constant else "random"
            print(f"{name}: {with_resets:.1f} env steps/s with resets, {alone:.1f} counting env.step alone")
    print(f"load average at end: {os.getloadavg()[0]:.2f}")
    if args.profile_steps:
        profile(env, args.profile_steps)


if __name__ == "__main__":
    main()
