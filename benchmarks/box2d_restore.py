"""Box2D restores by replay against teleport (the domain option ``restore_by``), lunar-lander and bipedal.

    python benchmarks/box2d_restore.py [--domains lunar-lander bipedal] [--states 100] [--pairs 200] [--json out.json]

Lunar-lander acts by Gymnasium's heuristic (``pifuzz_rllib.examples.heuristics:lunar_lander``); bipedal by
seeded uniform random actions, and in the oracle (which needs a policy of the observation) by a fixed random
linear policy, tanh(W·obs).

(1) Restore time against the prefix depth: states after D actions (stepping on past an episode's end, so every
    depth exists), each restored ``--repeats`` times into a used env by replay and by teleport, side by side.
(2) Drift: from ``--states`` states (random depths of rollouts, not past their end), restored by replay (exact)
    and teleported, the same actions (lunar: the heuristic's on the replayed side) while both run: the largest
    absolute observation difference over the first 100 and 1,000 steps, the first step at which it exceeds 0.01;
    then each runs on to its end: episodes whose end (step or outcome) differs, and teleported ones that end with
    the same outcome later. "bodies only" is a teleport without the warm-up step and the contacts at the
    previous poses.
(3) Verdict flips: ``--pairs`` pairs (s', s) built directly, s a rollout state (lunar: one that passes the
    π-fuzz guard) and s' its ``relax``, not fuzzed; the oracle (``LockstepRunner``, N = ``--runs``) tests them
    with either restore: pairs whose verdict differs, per verdict.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from provenance import write_json

from pifuzz_rllib.core import domains
from pifuzz_rllib.core.domains.base import SEED_BOUND
from pifuzz_rllib.core.domains.replay import recorder
from pifuzz_rllib.core.domains.teleport import BODY, place, teleport_works
from pifuzz_rllib.core.errors import NotRelaxable
from pifuzz_rllib.core.oracle import VERDICTS, LockstepRunner, OracleSettings
from pifuzz_rllib.core.policies import batched
from pifuzz_rllib.examples.heuristics import lunar_lander

DEPTHS = (10, 100, 300, 1000)
HORIZONS = (100, 1000)
FAR = 0.01  # an observation difference that counts as apart


def linear_policy(d, seed: int = 0):
    """A fixed random linear policy obs -> tanh(W·obs) (float32) for ``d``'s Box action space."""
    env = d.make_env()
    w = np.random.default_rng(seed).normal(0, 0.5, (env.action_space.shape[0], env.observation_space.shape[0]))

    def act(obs):
        return np.tanh(w @ np.asarray(obs, dtype=np.float64)).astype(np.float32)

    return act


class Actor:
    """The actions of one run: the heuristic of the observation (lunar-lander), or seeded uniform ones."""

    def __init__(self, d, seed: int):
        self.lunar, self.space = d.name == "lunar-lander", d.make_env().action_space
        self.space.seed(seed)

    def __call__(self, obs):
        return lunar_lander(obs) if self.lunar else self.space.sample()


def state_at(d, depth: int, seed: int):
    """The record after ``depth`` actions from ``reset(seed)``, stepping on past the episode's end."""
    env, act = d.make_env(), Actor(d, seed)
    obs, _ = env.reset(seed=seed)
    for _ in range(depth):
        obs = env.step(act(obs))[0]
    return d.snapshot(env)


def rollout_states(d, n: int, seed: int, guard: bool = False) -> list[dict]:
    """``n`` records at random depths of rollouts (5..300 steps, not past the end; ``guard``: lunar's guard
    holds)."""
    rng, out = np.random.default_rng(seed), []
    while len(out) < n:
        env, s = d.make_env(), int(rng.integers(SEED_BOUND))
        act = Actor(d, s)
        obs, _ = env.reset(seed=s)
        depth, ended = int(rng.integers(5, 300)), False
        for _ in range(depth):
            obs, _, term, trunc, _ = env.step(act(obs))
            if term or trunc:
                ended = True
                break
        if not ended and (not guard or d.guard(env)):
            out.append(d.snapshot(env))
    return out


def bodies_only(d, env, state) -> None:
    """A teleport of ``state`` without the warm-up step and the contacts at the previous poses."""
    rec, u = recorder(env), env.unwrapped
    rec.start(int(state["seed"]))
    bodies = d.dynamic_bodies(u)
    place(bodies, state["bodies"], BODY)
    for b, awake in zip(bodies, state["awake"]):
        b.awake = bool(awake)
    d._write_attributes(u, state)
    rec.actions = list(state["actions"])


def restore_times(replay, tele, states: list[dict], repeats: int) -> dict[str, list[float]]:
    """Seconds of each restore of each state, by replay and by teleport (interleaved)."""
    env_r, env_t = replay.make_env(), tele.make_env()
    env_r.reset(seed=0)
    env_t.reset(seed=0)
    out = {"replay": [], "teleport": []}
    for _ in range(repeats):
        for s in states:
            for name, d, env in (("replay", replay, env_r), ("teleport", tele, env_t)):
                t0 = time.perf_counter()
                d.restore(env, s)
                out[name].append(time.perf_counter() - t0)
    return out


def drift(d_replay, tele, state: dict, how: str, seed: int) -> dict:
    """Largest observation differences of a teleported (``how``) and a replayed ``state`` under the same actions,
    over the first ``HORIZONS`` steps while both run; then each runs on to its end (lunar: the heuristic of its
    own observation), and whether the episodes end alike (step, outcome)."""
    envs = [d_replay.make_env(), tele.make_env()]
    obs = [d_replay.restore(envs[0], state), None]
    if how == "teleport":
        obs[1] = tele.teleport(envs[1], state)
    else:
        bodies_only(tele, envs[1], state)
    act, diffs, ends, step = Actor(d_replay, seed), [], [None, None], 0
    while None in ends:  # the TimeLimit ends both
        step, both = step + 1, ends == [None, None]
        action = act(obs[0] if ends[0] is None else obs[1])
        for i, env in enumerate(envs):
            if ends[i] is None:
                obs[i], r, term, trunc, info = env.step(action)
                if term or trunc:
                    ends[i] = (step, d_replay.outcome(env, r, term, trunc, info))
        if both:
            diffs.append(float(np.max(np.abs(np.asarray(obs[0], np.float64) - obs[1]))))
    return {
        **{f"max_{h}": max(diffs[:h]) for h in HORIZONS},
        "steps": len(diffs),
        "first_over": next((i + 1 for i, x in enumerate(diffs) if x > FAR), len(diffs)),
        "end_differs": ends[0] != ends[1],
        "outcome_differs": ends[0][1] != ends[1][1],
        "ends_later": ends[0][1] == ends[1][1] and ends[1][0] > ends[0][0],
    }


def quantiles(x: list[float]) -> str:
    q = np.quantile(x, [0.5, 0.9, 1.0])
    return f"{q[0]:.1e} / {q[1]:.1e} / {q[2]:.1e}"


def flips(replay, tele, pairs, policy, runs: int) -> dict:
    """The oracle on ``pairs`` with either restore: bugs and seconds of each, and pairs whose verdict differs."""
    out = {}
    for name, d in (("replay", replay), ("teleport", tele)):
        runner = LockstepRunner(d, policy, OracleSettings(runs=runs, seed=0, batch=64))
        t0 = time.perf_counter()
        results = runner.test([(i, sr, s) for i, (sr, s) in enumerate(pairs)])
        out[name] = {"seconds": time.perf_counter() - t0, "verdicts": [r.verdicts for r in results]}
        out[name]["replay_steps"] = runner.work.replay_steps
        out[name]["episode_steps"] = runner.work.episode_steps
    a, b = out["replay"]["verdicts"], out["teleport"]["verdicts"]
    return {
        "pairs": len(pairs),
        "runs": runs,
        **{f"{side}_{k}": out[side][k] for side in out for k in ("seconds", "replay_steps", "episode_steps")},
        "bugs_replay": {v: sum(x[v] for x in a) for v in VERDICTS},
        "bugs_teleport": {v: sum(x[v] for x in b) for v in VERDICTS},
        "flips": {v: sum(x[v] != y[v] for x, y in zip(a, b)) for v in VERDICTS},
    }


def relaxed_pairs(d, states: list[dict], seed: int) -> list[tuple[dict, dict]]:
    rng, out = np.random.default_rng([seed, 1]), []
    for s in states:
        try:
            out.append((d.relax(s, rng), s))
        except NotRelaxable:
            continue
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--domains", nargs="+", default=["lunar-lander", "bipedal"])
    ap.add_argument("--depths", nargs="+", type=int, default=list(DEPTHS), help="prefix depths of (1)")
    ap.add_argument("--timing-states", type=int, default=10, help="states per depth in (1)")
    ap.add_argument("--repeats", type=int, default=3, help="restores of each state in (1)")
    ap.add_argument("--states", type=int, default=100, help="start states of (2)")
    ap.add_argument("--pairs", type=int, default=200, help="pairs of (3); 0: skip (3)")
    ap.add_argument("--runs", type=int, default=5, help="N of the oracle in (3)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", help="also write the results, with commit, machine and date, to this file")
    args = ap.parse_args()
    results = {}
    for name in args.domains:
        replay, tele = domains.get(name), domains.get(name, restore_by="teleport")
        if not teleport_works(tele):
            raise SystemExit(f"{name}: the teleport start-up check failed here; nothing to compare")
        res = results[name] = {"timing": [], "drift": {}}
        print(f"\n## {name}\n\n| prefix depth | replay ms (median, p10-p90) | teleport ms | replay / teleport |")
        print("|---|---|---|---|")
        for depth in args.depths:
            states = [state_at(tele, depth, args.seed + i) for i in range(args.timing_states)]
            t = restore_times(replay, tele, states, args.repeats)
            ms = {k: 1000 * np.quantile(v, [0.5, 0.1, 0.9]) for k, v in t.items()}
            print(
                f"| {depth} | {ms['replay'][0]:.2f} ({ms['replay'][1]:.2f}-{ms['replay'][2]:.2f}) "
                f"| {ms['teleport'][0]:.2f} ({ms['teleport'][1]:.2f}-{ms['teleport'][2]:.2f}) "
                f"| {ms['replay'][0] / ms['teleport'][0]:.0f} |"
            )
            res["timing"].append({"depth": depth, **{f"{k}_ms": list(v) for k, v in ms.items()}})
        starts = rollout_states(tele, args.states, args.seed)
        print(
            f"\n{len(starts)} start states; max |obs difference| (median / p90 / max) against replay\n\n"
            "| restore | first 100 steps | first 1,000 steps | steps compared (mean) | first step > 0.01 (median) "
            "| end differs | outcome differs | same outcome, later |"
        )
        print("|---|---|---|---|---|---|---|---|")
        for how in ("teleport", "bodies only"):
            rows = [drift(replay, tele, s, how, args.seed + i) for i, s in enumerate(starts)]
            summary = {
                **{f"max_{h}": [r[f"max_{h}"] for r in rows] for h in HORIZONS},
                "steps": float(np.mean([r["steps"] for r in rows])),
                "first_over": float(np.median([r["first_over"] for r in rows])),
                "end_differs": sum(r["end_differs"] for r in rows),
                "outcome_differs": sum(r["outcome_differs"] for r in rows),
                "ends_later": sum(r["ends_later"] for r in rows),
            }
            res["drift"][how] = summary
            print(
                f"| {how} | {quantiles(summary['max_100'])} | {quantiles(summary['max_1000'])} | "
                f"{summary['steps']:.0f} | {summary['first_over']:.0f} | {summary['end_differs']} | "
                f"{summary['outcome_differs']} | {summary['ends_later']} |"
            )
        if args.pairs:
            policy = batched(lunar_lander if name == "lunar-lander" else linear_policy(replay, args.seed))
            states = rollout_states(tele, args.pairs, args.seed + 1, guard=name == "lunar-lander")
            f = res["flips"] = flips(replay, tele, relaxed_pairs(tele, states, args.seed), policy, args.runs)
            print(f"\n{f['pairs']} pairs (rollout states and their relaxations), N = {f['runs']}\n")
            print("| verdict | bugs by replay | bugs by teleport | pairs whose verdict differs |\n|---|---|---|---|")
            for v in VERDICTS:
                print(f"| {v} | {f['bugs_replay'][v]} | {f['bugs_teleport'][v]} | {f['flips'][v]} |")
            print(
                f"\noracle seconds: replay {f['replay_seconds']:.1f} ({f['replay_replay_steps']} replayed steps, "
                f"{f['replay_episode_steps']} episode steps), teleport {f['teleport_seconds']:.1f} "
                f"({f['teleport_replay_steps']} replayed, {f['teleport_episode_steps']} episode steps)"
            )
    write_json(args.json, args=vars(args), results=results)


if __name__ == "__main__":
    main()
