"""Side-by-side checks of a batched traffic simulator against highway-env (tests/test_*_sim.py)."""

from __future__ import annotations

import numpy as np
import pyarrow as pa

from pifuzz_rllib.core.domains.traffic import TRAFFIC_STATE_TYPE


def plain(state: dict) -> dict:
    """A state record as plain Python values (the Arrow round trip), comparable with ``==``."""
    return pa.array([state], type=TRAFFIC_STATE_TYPE).to_pylist()[0]


def side_by_side(d, sim, states: list[dict], actions, steps: int) -> int:
    """Step highway-env (domain ``d``'s reference envs) and ``sim`` (all states at once) ``steps`` times or to the
    episodes' ends, and assert every step equal: observations, rewards, ends, outcomes and state records; return
    the env steps compared. ``actions(obs batch, k) -> actions``."""
    refs = [d.make_env() for _ in states]
    obs = []
    for k, (env, s) in enumerate(zip(refs, states)):
        o_ref = d.restore(env, s)
        assert np.array_equal(o_ref, sim.restore(k, s))
        obs.append(o_ref)
    live, compared = list(range(len(states))), 0
    for step in range(steps):
        acts = np.asarray(actions(np.stack([obs[k] for k in live]), step))
        o_sim, r_sim, te_sim, tr_sim = sim.step(np.array(live), acts)
        ends = sim.outcomes(np.array(live), te_sim)
        still = []
        for j, k in enumerate(live):
            o, r, te, tr, info = refs[k].step(int(acts[j]))
            assert np.array_equal(o, o_sim[j]), f"state {k}, step {step}: observation"
            assert (r, te, tr) == (r_sim[j], te_sim[j], tr_sim[j]), f"state {k}, step {step}: reward/end"
            assert plain(d.snapshot(refs[k])) == plain(sim.snapshot(k)), f"state {k}, step {step}: state"
            if te or tr:
                assert ends[j] == d.outcome(refs[k], r, te, tr, info), f"state {k}, step {step}: outcome"
            compared += 1
            obs[k] = o
            if not (te or tr):
                still.append(k)
        live = still
        if not live:
            break
    return compared


def reset_states(d, seeds) -> list[dict]:
    env = d.make_env()
    out = []
    for seed in seeds:
        env.reset(seed=seed)
        out.append(d.snapshot(env))
    return out


def walked_states(d, seeds, relax: bool) -> list[dict]:
    """States a few random steps into an episode, as the fuzzer reaches them (relaxed: as s' of a pair)."""
    env = d.make_env()
    n = int(env.action_space.n)
    out = []
    for seed in seeds:
        rng = np.random.default_rng(seed)
        env.reset(seed=seed)
        for _ in range(int(rng.integers(1, 6))):
            if any(env.step(int(rng.integers(n)))[2:4]):
                env.reset(seed=seed + 1000)
        s = d.snapshot(env)
        out.append(d.relax(s, rng) if relax else s)
    return out
