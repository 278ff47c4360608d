"""``pifuzz check-domain``: does a domain's snapshot, restore, relaxation and outcome do what the method needs?

An inexact restore or a relaxation that makes the task harder silently turns every verdict into noise. On K
states, reached by random walks from resets at several depths and by mutating restored states (as the fuzzer
does), each check gives one line, passed or failed with the first counter-example:

- ``restore``: in a fresh env reset to another seed, the restored state continues as the original does
  (observation, reward, terminated, truncated) for 50 equal actions; and with ``seed=``, a restore into a used
  env and one into a fresh env continue alike; and for a domain that says its dynamics draw no random numbers
  after a restore (``random_after_restore = False``), restores with two seeds continue alike;
- ``records``: records (s and s') are plain data: they round-trip through the pool's Parquet file unchanged,
  and a state read back continues as the one written;
- ``relax``: ``relax`` leaves its input unchanged, and from s' the reference policy (a random one if none is
  given) ends no worse than from s (failure < timeout < success, same run seed) in most runs (the share); and,
  of the runs it solves from s, the return from s' is at least as high in most, as the oracle judges a pair by
  its returns (a run that fails from s says nothing of the relaxation: a lower return after a crash is not a
  harder task);
- ``outcomes``: every episode of those runs ends with success, failure or timeout (the counts);
- ``determinism``: the fuzzer with the same seed gives the same pool.
"""

from __future__ import annotations

import copy
import dataclasses
import tempfile
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pyarrow as pa

from pifuzz_rllib.core.config import FuzzConfig
from pifuzz_rllib.core.domains.base import FAILURE, OUTCOMES, SEED_BOUND, SUCCESS, TIMEOUT, Domain, StateRecord
from pifuzz_rllib.core.errors import NotRelaxable, PifuzzError
from pifuzz_rllib.core.fuzzer import Pool, fuzz
from pifuzz_rllib.core.oracle import run_seed
from pifuzz_rllib.core.policies import BatchPolicy
from pifuzz_rllib.io.pool import read_pool, to_table, write_pool

STEPS = 50  # equal actions after a restore (the default)
RANK = {FAILURE: 0, TIMEOUT: 1, SUCCESS: 2}  # "no worse" for the relax check
MAX_EPISODE = 100_000  # steps: an episode longer than this has no end
CHECKS = ("restore", "records", "relax", "outcomes", "determinism")


class ChecksFailed(PifuzzError):
    """Some check of a domain failed: one line, exit code 1."""

    exit_code = 1


@dataclasses.dataclass(frozen=True)
class Check:
    """One check's verdict: ``detail`` holds the counts, or the first counter-example."""

    name: str
    passed: bool
    detail: str

    def line(self) -> str:
        return f"{'PASS' if self.passed else 'FAIL'} {self.name}: {self.detail}"


@dataclasses.dataclass
class Probe:
    """A state s of the check: ``env`` is in it (the original that restores are held against)."""

    how: str  # "depth 12" or "depth 12 + 5 mutated"
    env: gym.Env
    obs: Any  # env's observation
    state: StateRecord


def plain(value: Any) -> Any:
    """``value`` as Arrow reads it back: arrays as lists, numpy scalars as Python numbers."""
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, (np.ndarray, np.generic)):
        return value.tolist()
    return value


def _space(env: gym.Env, seed: int) -> gym.Space:
    space = copy.deepcopy(env.action_space)  # highway-env builds a new, unseeded one at each reset
    space.seed(seed)
    return space


def _walk(env: gym.Env, obs: Any, steps: int, space: gym.Space, rng: np.random.Generator) -> Any:
    """Take ``steps`` random actions from observation ``obs``, resetting (to a drawn seed) whenever an episode
    ends; the last observation."""
    for _ in range(steps):
        obs, _, term, trunc, _ = env.step(space.sample())
        if term or trunc:
            obs, _ = env.reset(seed=int(rng.integers(SEED_BOUND)))
    return obs


def play(env: gym.Env, actions: list) -> list[tuple]:
    """Every step's (observation bytes, reward, terminated, truncated) under ``actions``, until the episode ends."""
    out = []
    for a in actions:
        obs, r, term, trunc, _ = env.step(a)
        out.append((np.asarray(obs).tobytes(), float(r), bool(term), bool(trunc)))
        if term or trunc:
            break
    return out


def first_difference(a: list[tuple], b: list[tuple]) -> str | None:
    """Where two ``play`` traces part (None if they do not)."""
    for i, (x, y) in enumerate(zip(a, b)):
        if x != y:
            what = [n for n, u, v in zip(("observation", "reward", "terminated", "truncated"), x, y) if u != v]
            return f"step {i + 1}: {', '.join(what)} differ"
    if len(a) != len(b):
        return f"one run ended after {min(len(a), len(b))} steps, the other did not"
    return None


def probes(domain: Domain, k: int, depth: int, seed: int) -> list[Probe]:
    """``k`` states: random walks from resets at depths spread over 0..``depth``, every other one then restored
    into another env and mutated by a few more random actions (the fuzzer's way to new states)."""
    rng = np.random.default_rng(seed)
    out = []
    for i, d in enumerate(np.linspace(0, depth, k).astype(int)):
        env = domain.make_env()
        obs, _ = env.reset(seed=int(rng.integers(SEED_BOUND)))
        space = _space(env, int(rng.integers(SEED_BOUND)))
        obs = _walk(env, obs, int(d), space, rng)
        how = f"depth {d}"
        if i % 2:
            moved, extra = _fresh(domain, int(rng.integers(SEED_BOUND))), int(rng.integers(1, 6))
            obs = _walk(moved, domain.restore(moved, domain.snapshot(env)), extra, space, rng)
            env, how = moved, f"{how} + {extra} mutated"
        out.append(Probe(how, env, obs, domain.snapshot(env)))
    return out


def _fresh(domain: Domain, seed: int) -> gym.Env:
    env = domain.make_env()
    env.reset(seed=seed)
    return env


def check_restore(domain: Domain, found: list[Probe], seed: int, steps: int = STEPS) -> Check:
    rng = np.random.default_rng([seed, 1])
    for p in found:
        actions = [_space(p.env, int(rng.integers(SEED_BOUND))).sample() for _ in range(steps)]
        fresh = _fresh(domain, int(rng.integers(SEED_BOUND)))
        if not np.array_equal(np.asarray(domain.restore(fresh, p.state)), np.asarray(p.obs)):
            return Check("restore", False, f"state at {p.how}: restore returns another observation than the original's")
        where = first_difference(play(p.env, actions), play(fresh, actions))
        if where is not None:
            return Check("restore", False, f"state at {p.how}: restored and original part at {where}")
        run = int(rng.integers(SEED_BOUND))
        used, fresh = p.env, _fresh(domain, int(rng.integers(SEED_BOUND)))
        domain.restore(used, p.state, seed=run)
        domain.restore(fresh, p.state, seed=run)
        trace = play(fresh, actions)
        where = first_difference(play(used, actions), trace)
        if where is not None:
            return Check("restore", False, f"state at {p.how}, restored with seed={run} twice: part at {where}")
        if not domain.random_after_restore:
            other = _fresh(domain, int(rng.integers(SEED_BOUND)))
            domain.restore(other, p.state, seed=run + 1)
            where = first_difference(play(other, actions), trace)
            if where is not None:
                said = f"says random_after_restore = False, but restores with seed={run} and {run + 1}"
                return Check("restore", False, f"state at {p.how}: {said} part at {where}")
    detail = f"{len(found)} states, each continues exactly for {steps} equal actions, with and without seed="
    if not domain.random_after_restore:
        detail += ", whatever the seed (random_after_restore = False)"
    return Check("restore", True, detail)


def check_records(domain: Domain, pairs: list[tuple[Probe, StateRecord]], seed: int, steps: int = STEPS) -> Check:
    names = set(domain.state_type.names)
    records = [(p.how, "s", p.state) for p, _ in pairs] + [(p.how, "s'", r) for p, r in pairs]
    for how, side, rec in records:
        if set(rec) != names:
            return Check(
                "records", False, f"{side} at {how}: fields {sorted(set(rec))}, the state type's are {sorted(names)}"
            )
    env = domain.make_env()
    try:
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "pool.parquet"
            s_relaxed, s = [r for _, r in pairs], [p.state for p, _ in pairs]
            write_pool(path, Pool(domain, s_relaxed, s, np.zeros((len(s), 1), dtype=np.float32)))
            back = read_pool(path, expect=domain)
    except (pa.ArrowException, PifuzzError, TypeError, ValueError) as e:
        return Check("records", False, f"the records do not fit the pool's Parquet schema: {e}")
    loaded = [(p.how, "s", x) for (p, _), x in zip(pairs, back.s)]
    loaded += [(p.how, "s'", x) for (p, _), x in zip(pairs, back.s_relaxed)]
    rng = np.random.default_rng([seed, 2])
    for (how, side, rec), (_, _, read) in zip(records, loaded):
        if plain(rec) != read:
            changed = sorted(k for k in names if plain(rec[k]) != read[k])
            return Check("records", False, f"{side} at {how}: {', '.join(changed)} changed in the Parquet round trip")
        actions = [_space(env, int(rng.integers(SEED_BOUND))).sample() for _ in range(steps)]
        domain.restore(env, rec)
        written = play(env, actions)
        domain.restore(env, read)
        where = first_difference(written, play(env, actions))
        if where is not None:
            return Check("records", False, f"{side} at {how}: the state read back and the one written part at {where}")
    return Check("records", True, f"{len(records)} records (s and s') round-trip through a pool file unchanged")


def relaxed_pairs(domain: Domain, found: list[Probe], seed: int) -> tuple[list[tuple[Probe, StateRecord]], Check]:
    """The pairs (s, s') of the probes that can be relaxed, and the purity part of the relax check."""
    rng, out, refused = np.random.default_rng([seed, 3]), [], 0
    for p in found:
        before = plain(p.state)
        try:
            relaxed = domain.relax(p.state, rng)
        except NotRelaxable:
            refused += 1
            continue
        if plain(p.state) != before:
            changed = sorted(k for k in before if plain(p.state[k]) != before[k])
            return out, Check("relax", False, f"state at {p.how}: relax changed its input ({', '.join(changed)})")
        out.append((p, relaxed))
    if not out:
        return out, Check("relax", False, f"none of the {len(found)} states could be relaxed (all NotRelaxable)")
    return out, Check("relax", True, f"pure ({refused} of {len(found)} states not relaxable)")


def episode(domain: Domain, env: gym.Env, state: StateRecord, seed: int, act) -> tuple[float, str]:
    """Return and outcome of one episode from ``state`` (restored with ``seed``), acting by ``act(obs)``."""
    obs, ret = domain.restore(env, state, seed=seed), 0.0
    for _ in range(MAX_EPISODE):
        obs, r, term, trunc, info = env.step(act(obs))
        ret += float(r)
        if term or trunc:
            return ret, domain.outcome(env, r, term, trunc, info)
    raise RuntimeError(f"an episode did not end within {MAX_EPISODE} steps (has the env a time limit?)")


def actor(env: gym.Env, policy: BatchPolicy | None, seed: int):
    """``obs -> action``: the batched ``policy`` on one observation, or (None) random actions seeded by ``seed``,
    so the runs from s and from s' take the same random actions."""
    if policy is not None:
        return lambda obs: policy(np.asarray(obs)[None])[0]
    space = _space(env, seed)
    return lambda obs: space.sample()


def check_relax_and_outcomes(
    domain: Domain, pairs: list[tuple[Probe, StateRecord]], policy: BatchPolicy | None, name: str, seed: int, pure: str
) -> tuple[Check, Check]:
    """One run from s and one from s' per pair, with a shared run seed (and, for a random policy, the same
    actions): the relax share, and the outcomes. ``pure``: what the purity part of the relax check found."""
    env, runs = domain.make_env(), []
    try:
        for i, (p, relaxed) in enumerate(pairs):
            run = run_seed(seed, i, 0)
            runs.append([episode(domain, env, x, run, actor(env, policy, run)) for x in (p.state, relaxed)])
    except Exception as e:  # the domain's own code failing is what this check finds
        failed = Check("outcomes", False, f"a run from a restored state raised {type(e).__name__}: {e}")
        return Check("relax", False, "no runs (see outcomes)"), failed
    outcomes = [o for pair in runs for _, o in pair]
    bad = next((o for o in outcomes if o not in OUTCOMES), None)
    if bad is not None:
        outcome = Check("outcomes", False, f"outcome {bad!r} is none of {', '.join(OUTCOMES)}")
        return Check("relax", False, "no verdict (see outcomes)"), outcome
    counts = ", ".join(f"{outcomes.count(o)} {o}" for o in OUTCOMES)
    outcome = Check("outcomes", True, f"{len(outcomes)} episodes: {counts}")
    no_worse = [RANK[b] >= RANK[a] for (_, a), (_, b) in runs]
    better = sum(RANK[b] > RANK[a] for (_, a), (_, b) in runs)
    higher = sum(rb >= ra for (ra, _), (rb, _) in runs)
    share = sum(no_worse) / len(no_worse)
    solved = [i for i, ((_, a), _) in enumerate(runs) if a == SUCCESS]  # the runs whose returns the check judges
    as_high = [runs[i][1][0] >= runs[i][0][0] for i in solved]
    returns_ok = not solved or sum(as_high) / len(solved) > 0.5
    detail = (
        f"{pure}; from s' {name} ends no worse than from s in {sum(no_worse)} of {len(no_worse)} runs ({share:.0%}; "
        f"better in {better}; return at least as high in {higher}); of the {len(solved)} runs solved from s, "
        f"the return from s' is at least as high in {sum(as_high)}"
    )
    if share <= 0.5:
        i = no_worse.index(False)
        detail += f"; e.g. state at {pairs[i][0].how}: {runs[i][0][1]} from s, {runs[i][1][1]} from s'"
    elif not returns_ok:
        i = solved[as_high.index(False)]
        (r, _), (r_relaxed, o_relaxed) = runs[i]
        detail += (
            f"; e.g. state at {pairs[i][0].how}: return {r:.2f} from s (success), {r_relaxed:.2f} from s' "
            f"({o_relaxed}): s' is harder, and the oracle would call such a pair a bug"
        )
    return Check("relax", share > 0.5 and returns_ok, detail), outcome


def check_determinism(domain: Domain, k: int, depth: int, seed: int) -> Check:
    settings = FuzzConfig(pairs=k, ct=0.0, fmb=max(2, min(depth, 10)), stall_iterations=100 * k)
    try:
        a, b = (to_table(fuzz(domain, settings, seed)) for _ in range(2))
    except PifuzzError as e:
        return Check("determinism", False, f"the fuzzer did not finish: {e}")
    if a.equals(b):
        return Check("determinism", True, f"two fuzzer runs with seed {seed} gave the same {k}-pair pool")
    i = next(i for i in range(min(a.num_rows, b.num_rows)) if a.slice(i, 1) != b.slice(i, 1))
    return Check("determinism", False, f"two fuzzer runs with seed {seed} differ from pair {i} on")


def check_domain(
    domain: Domain,
    states: int = 8,
    seed: int = 0,
    depth: int = 30,
    policy: BatchPolicy | None = None,
    policy_name: str = "a random policy",
    steps: int = STEPS,
) -> list[Check]:
    """Every check of this module on ``states`` states (walks of up to ``depth`` steps), in ``CHECKS`` order.

    ``policy``: the reference policy of the relax check (a batched ``obs -> action``); None: random actions.
    ``steps``: the equal actions after a restore.
    """
    found = probes(domain, states, depth, seed)
    restore = check_restore(domain, found, seed, steps)  # moves the originals on; their records stay
    pairs, relax = relaxed_pairs(domain, found, seed)
    records = check_records(domain, pairs, seed, steps) if pairs else Check("records", False, "no pairs (see relax)")
    if relax.passed:
        relax, outcomes = check_relax_and_outcomes(domain, pairs, policy, policy_name, seed, relax.detail)
    else:
        outcomes = Check("outcomes", False, "no runs (see relax)")
    return [restore, records, relax, outcomes, check_determinism(domain, states, depth, seed)]
