"""highway-env against the batched highway simulator: env steps per second per core, and one oracle test.

    python benchmarks/highway_sim.py [--domain highway|intersection] [--seconds 10] [--repeats 3]
        [--pool POOL [--pairs N] [--check 40]] [--equality E] [--policy POLICY] [--json OUT]

Speed. Three ways to step highway (highway-fast-v0's settings, the domain's NumPy Kinematics observation),
measured in turns (A, B=1, B=64, A, ...) so that all three share the machine's load, in one process, on one
core:

(a) highway-env: one env, ``env.step`` after ``env.step``;
(b) the simulator with one env (B = 1);
(c) the simulator with 64 envs stepped by one call (B = 64).

All three drive the same workload, the oracle's: episodes start at reset states of seeds 0..63 (placed by
highway-env) and end at a crash or the 30 s limit, and the next episode starts at once; actions come from the
cautious heuristic ``pifuzz_rllib.examples.heuristics:highway`` with one action in five replaced by a random one,
so that crashes and lane changes happen. It prints env steps/s of each turn, their ranges, and the ratios.

``--domain intersection``: the same three steppers on the ``intersection`` domain (intersection-v0, its
RegulatedRoad and spawns; ``intersection_sim``), episodes from the reset states of seeds 0..63 to a crash, the
arrival or the 13 s limit, FASTER with one action in three random.

``--policy``: MODULE:FUNCTION, or a checkpoint or ``pifuzz train`` run folder (its newest checkpoint's greedy
actions). Default: highway's cautious heuristic; on intersection, FASTER (one action in three random in
``--equality``).

Equality (``--equality E``). E episodes from reset seeds 0..E-1 of ``--domain``, stepped by highway-env and by
the simulator side by side with the actions of ``--policy``, to the episode's end: the env steps compared, the
largest absolute observation difference, and the steps whose reward, crash, truncation or state record differ.

Oracle test (``--pool``, a pool of ``--domain``). One test of its pairs with ``--policy`` on one worker, N = 5,
batch 64, early exit, and 20 reset episodes, with ``sim: batched``: its wall time. Then the same test with
highway-env on the first ``--check`` pairs (default 40): its time per pair, projected to the whole pool, and
whether the verdicts and returns of those pairs are the same.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
from provenance import write_json

from pifuzz_rllib.core import domains
from pifuzz_rllib.core.oracle import LockstepRunner, OracleSettings, reset_seeds
from pifuzz_rllib.examples.heuristics import highway as heuristic
from pifuzz_rllib.examples.heuristics import intersection_faster
from pifuzz_rllib.io.pool import read_pool

DOMAIN = "highway"  # --domain


def actions(obs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    if DOMAIN == "intersection":  # FASTER, one action in three random
        return np.where(rng.random(len(obs)) < 1 / 3, rng.integers(3, size=len(obs)), 2)
    a = heuristic(obs)
    return np.where(rng.random(len(a)) < 0.2, rng.integers(5, size=len(a)), a)


def highway_env_rate(bank: list[dict], seconds: float) -> float:
    d = domains.get(DOMAIN, sim="highway-env")
    env = d.make_env()
    rng, n, k = np.random.default_rng(0), 0, 0
    obs = d.restore(env, bank[k])
    start = time.perf_counter()
    while time.perf_counter() - start < seconds:
        obs, _, te, tr, _ = env.step(int(actions(obs[None], rng)[0]))
        n += 1
        if te or tr:
            k += 1
            obs = d.restore(env, bank[k % len(bank)])
    return n / (time.perf_counter() - start)


def sim_rate(bank: list[dict], size: int, seconds: float) -> float:
    sim = domains.get(DOMAIN, sim="batched").batch(size)
    obs = np.stack([sim.restore(k, bank[k % len(bank)]) for k in range(size)])
    slots, rng, n, k = np.arange(size), np.random.default_rng(0), 0, size
    start = time.perf_counter()
    while time.perf_counter() - start < seconds:
        obs, _, te, tr = sim.step(slots, actions(obs, rng))
        n += size
        for j in np.flatnonzero(te | tr):
            obs[j] = sim.restore(j, bank[k % len(bank)])
            k += 1
    return n / (time.perf_counter() - start)


def chosen_policy(spec: str | None, env):
    """``--policy`` as a batched policy (greedy), or None for the domain's default."""
    if spec is None:
        return None
    from pifuzz_rllib.cli.common import policy_source
    from pifuzz_rllib.io.runs import policy_path
    from pifuzz_rllib.rllib.policy import resolve

    path = policy_path(spec)
    source = policy_source(str(path) if path.exists() else spec, env)
    return resolve(source, env.observation_space, env.action_space, greedy=True, seed=0)


def equality(episodes: int, spec: str | None) -> dict:
    import pyarrow as pa

    from pifuzz_rllib.core.domains.traffic import TRAFFIC_STATE_TYPE

    d = domains.get(DOMAIN, sim="highway-env")  # the reference, one env
    ref = d.make_env()
    ref.reset(seed=0)
    policy = chosen_policy(spec, ref)
    rng = np.random.default_rng(0)
    sim = domains.get(DOMAIN, sim="batched").batch(1)

    def plain(state):
        return pa.array([state], type=TRAFFIC_STATE_TYPE).to_pylist()[0]

    steps, worst, differing = 0, 0.0, 0
    for seed in range(episodes):
        obs = ref.reset(seed=seed)[0]
        sim.restore(0, d.snapshot(ref))
        done = False
        while not done:
            a = np.asarray(actions(obs[None], rng) if policy is None else policy(obs[None]))[:1]
            obs, r, te, tr, _ = ref.step(int(a[0]))
            o2, r2, te2, tr2 = sim.step(np.array([0]), a)
            worst = max(worst, float(np.abs(obs - o2[0]).max()))
            differing += int((r, te, tr) != (r2[0], te2[0], tr2[0]) or plain(d.snapshot(ref)) != plain(sim.snapshot(0)))
            steps += 1
            done = te or tr
    print(f"equality: {episodes} episodes, {steps} env steps, largest |obs difference| {worst}, {differing} differ")
    return {"episodes": episodes, "steps": steps, "max_abs_obs_difference": worst, "steps_differing": differing}


def span(values: list[float]) -> str:
    return f"{min(values):.0f}-{max(values):.0f}" if len(values) > 1 else f"{values[0]:.0f}"


def speed(seconds: float, repeats: int) -> dict:
    d = domains.get(DOMAIN, sim="highway-env")
    env = d.make_env()
    bank = []
    for seed in range(64):
        env.reset(seed=seed)
        bank.append(d.snapshot(env))
    rows: dict[str, list[float]] = {"highway-env": [], "batched B=1": [], "batched B=64": []}
    for _ in range(repeats):
        rows["highway-env"].append(highway_env_rate(bank, seconds))
        rows["batched B=1"].append(sim_rate(bank, 1, seconds))
        rows["batched B=64"].append(sim_rate(bank, 64, seconds))
    print("| stepper | env steps/s (each turn) | range | vs highway-env (turn by turn) |")
    print("|---|---|---|---|")
    for name, rates in rows.items():
        ratios = [r / h for r, h in zip(rates, rows["highway-env"])]
        each = ", ".join(f"{r:.0f}" for r in rates)
        print(f"| {name} | {each} | {span(rates)} | {min(ratios):.1f}-{max(ratios):.1f}x |")
    return rows


def oracle_test(pool_path: str, pairs: int | None, check: int, spec: str | None) -> dict:
    pool = read_pool(pool_path)
    if pool.domain.name != DOMAIN:
        raise SystemExit(f"--pool holds {pool.domain.name} pairs; pass --domain {pool.domain.name}")
    policy = chosen_policy(spec, domains.get(DOMAIN, sim="highway-env").make_env())
    policy = policy or (heuristic if DOMAIN == "highway" else intersection_faster)
    n = len(pool.s) if pairs is None else min(pairs, len(pool.s))
    todo = [(i, pool.s_relaxed[i], pool.s[i]) for i in range(n)]
    settings = OracleSettings(runs=5, batch=64)
    out = {}
    for sim, part in (("batched", todo), ("highway-env", todo[:check])):
        d = domains.get(DOMAIN, **{**pool.domain.options(), "sim": sim})
        runner = LockstepRunner(d, policy, settings)
        start = time.perf_counter()
        results = runner.test(part)
        resets = runner.reset_returns(reset_seeds(0, 20))
        seconds = time.perf_counter() - start
        out[sim] = {"pairs": len(part), "seconds": seconds, "bugs": sum(r.bug for r in results), "steps": runner.work}
        out[sim]["results"] = [(r.returns, r.returns_relaxed, r.verdicts) for r in results]
        out[sim]["resets"] = resets[0]
        print(
            f"{sim}: {len(part)} pairs in {seconds:.1f} s ({seconds / len(part) * 1000:.0f} ms a pair), "
            f"{out[sim]['bugs']} bugs, {runner.work.episode_steps} env steps"
        )
    same = out["batched"]["results"][:check] == out["highway-env"]["results"]
    projected = out["highway-env"]["seconds"] / check * n
    print(f"highway-env projected to {n} pairs: {projected:.0f} s; the first {check} pairs' verdicts equal: {same}")
    return {
        "pairs": n,
        "batched_seconds": out["batched"]["seconds"],
        "highway_env_seconds_per_pair": out["highway-env"]["seconds"] / check,
        "highway_env_projected_seconds": projected,
        "checked_pairs_equal": same,
        "bugs": out["batched"]["bugs"],
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--domain", choices=("highway", "intersection"), default="highway", help="the traffic domain")
    ap.add_argument("--seconds", type=float, default=10.0, help="length of each speed turn")
    ap.add_argument("--repeats", type=int, default=3, help="turns of each stepper")
    ap.add_argument("--pool", help="a pool of --domain for the oracle test")
    ap.add_argument("--pairs", type=int, help="test only the first N pairs of --pool")
    ap.add_argument("--check", type=int, default=40, help="pairs tested with highway-env too")
    ap.add_argument("--equality", type=int, default=0, help="episodes stepped side by side with highway-env")
    ap.add_argument("--policy", help="of --equality and --pool: MODULE:FUNCTION, a checkpoint or a run folder")
    ap.add_argument("--json", help="also write the figures here")
    args = ap.parse_args()
    global DOMAIN
    DOMAIN = args.domain
    print(f"load average at start: {os.getloadavg()[0]:.2f}")
    rows = speed(args.seconds, args.repeats) if args.repeats else {}
    test = oracle_test(args.pool, args.pairs, args.check, args.policy) if args.pool else None
    same = equality(args.equality, args.policy) if args.equality else None
    print(f"load average at end: {os.getloadavg()[0]:.2f}")
    write_json(args.json, speed=rows, oracle_test=test, equality=same)


if __name__ == "__main__":
    main()
