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


def vector_envs_in_lockstep(d_ref, d_sim, envs: int, starts: list[dict], steps: int) -> int:
    """A ``BatchVectorEnv`` on ``d_sim``'s simulator against a ``SyncVectorEnv`` of ``BugStartWrapper``s on
    ``d_ref``, with bug-state ``starts`` (p 0.5), stepped together with random actions: every output equal; the
    bug-state starts tossed."""
    import gymnasium as gym

    from pifuzz_rllib.rllib.batch_env import BatchVectorEnv
    from pifuzz_rllib.rllib.callbacks import make_training_env

    ref = gym.vector.SyncVectorEnv([lambda k=k: make_training_env(d_ref, 7, 1, k) for k in range(envs)])
    vec = BatchVectorEnv(d_sim, d_sim.batch(envs), 7)
    vec.set_worker_index(1)
    for each in (ref.envs, vec.envs):
        for e in each:
            e.get_wrapper_attr("set_starts")(starts, 0.5)
    assert np.array_equal(ref.reset(seed=11)[0], vec.reset(seed=11)[0])
    n = int(ref.single_action_space.n)
    rng, ended, bug_starts = np.random.default_rng(3), np.zeros(envs, dtype=bool), 0
    for _ in range(steps):
        for k in np.flatnonzero(ended):  # RLlib tosses before each sub-env's autoreset (on_episode_created)
            tossed = ref.envs[k].get_wrapper_attr("toss")()
            assert vec.envs[k].toss() == tossed
            bug_starts += tossed
        a = rng.integers(n, size=envs)
        out_ref, out_vec = ref.step(a), vec.step(a)
        for x, y in zip(out_ref[:4], out_vec[:4]):
            assert np.array_equal(x, y)
        ended = out_ref[2] | out_ref[3]
    return bug_starts


def same_pool(d_ref, d_sim, config: str, pairs: int) -> None:
    """The fuzzer on either simulator builds the same pool (``config``'s fuzz settings, ``pairs`` pairs)."""
    from pifuzz_rllib.core.config import load_config
    from pifuzz_rllib.core.fuzzer import fuzz

    settings = load_config(config, **{"fuzz.pairs": pairs}).fuzz
    a, b = fuzz(d_ref, settings, seed=3), fuzz(d_sim, settings, seed=3)
    assert [plain(x) for x in a.s] == [plain(x) for x in b.s]
    assert [plain(x) for x in a.s_relaxed] == [plain(x) for x in b.s_relaxed]
    assert np.array_equal(a.obs, b.obs)


def same_frames(d_ref, d_sim, action: int) -> None:
    """An env of either simulator, reset with seed 4 and stepped once, draws the same frame."""
    from pifuzz_rllib.render import frame

    drawn = []
    for d in (d_sim, d_ref):
        env = d.make_env()
        env.reset(seed=4)
        env.step(action)
        drawn.append(frame(env))
    assert np.array_equal(*drawn)
