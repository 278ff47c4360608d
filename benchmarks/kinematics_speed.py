"""Env step time of the traffic domains with highway-env's and with the numpy Kinematics observation.

    python benchmarks/kinematics_speed.py [--episodes 20] [--domains highway intersection]

For each domain, the same episodes (env seeds 0..E-1, the same uniform random
actions) are stepped twice, alternating episode by episode so that both
sides share the machine's load:

(a) highway-env's ``KinematicObservation``, as the domains observed before
    ``NumpyKinematics``: the env's own observation in ``step``, then
    ``ObserveAfterStep``'s;
(b) the shipped domain: ``NumpyKinematics``, observed once a step.

It prints ms per env step for each and (a)/(b), and checks that both sides
returned the same observations and rewards at every step.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from highway_env.envs.common.observation import KinematicObservation
from provenance import write_json

from pifuzz_rllib.core import domains


def episode(env, seed: int, library: bool) -> tuple[float, list[np.ndarray], list[float]]:
    """One episode with uniform random actions (RNG ``seed``): step seconds, observations, rewards."""
    env.reset(seed=seed)
    if library:
        env.unwrapped.observation_type.__class__ = KinematicObservation
    rng = np.random.default_rng(seed)
    observations, rewards, seconds = [], [], 0.0
    done = False
    while not done:
        action = int(rng.integers(env.action_space.n))
        t0 = time.perf_counter()
        obs, reward, terminated, truncated, _ = env.step(action)
        seconds += time.perf_counter() - t0
        observations.append(obs)
        rewards.append(float(reward))
        done = terminated or truncated
    return seconds, observations, rewards


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=20, help="episodes per domain and side")
    ap.add_argument("--domains", nargs="+", default=["highway", "intersection"])
    ap.add_argument("--json", help="also write the results, with commit, machine and date, to this file")
    args = ap.parse_args()
    rows = []
    print("| domain | env steps | (a) highway-env ms/step | (b) numpy ms/step | (a)/(b) | identical |")
    print("|---|---|---|---|---|---|")
    for name in args.domains:
        env = domains.get(name).make_env()
        episode(env, 0, library=False)  # warm up: imports, the road network
        time_a = time_b = 0.0
        steps, identical = 0, True
        for seed in range(args.episodes):
            sa, obs_a, rew_a = episode(env, seed, library=True)
            sb, obs_b, rew_b = episode(env, seed, library=False)
            time_a, time_b, steps = time_a + sa, time_b + sb, steps + len(obs_b)
            identical &= rew_a == rew_b and all(np.array_equal(x, y) for x, y in zip(obs_a, obs_b, strict=True))
        print(
            f"| {name} | {steps} | {1000 * time_a / steps:.1f} | {1000 * time_b / steps:.1f} "
            f"| {time_a / time_b:.2f} | {identical} |"
        )
        rows.append(
            {
                "domain": name,
                "steps": steps,
                "ms_per_step_highway_env": 1000 * time_a / steps,
                "ms_per_step_numpy": 1000 * time_b / steps,
                "identical": bool(identical),
            }
        )
    write_json(args.json, episodes=args.episodes, rows=rows)


if __name__ == "__main__":
    main()
