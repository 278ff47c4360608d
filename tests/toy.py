"""A domain whose oracle verdicts are known in advance, and policies with known flaws.

Line world: the agent stands at an integer x on a line and must reach x >= 10
within 30 steps. Action 1 moves +2, action 0 moves -2; with probability 0.2
(drawn from the env's RNG) a move slips and does nothing. Reward: +1 at the
goal, -0.01 per step otherwise. The relaxation moves the agent one cell
closer to the goal, so from s = x the relaxed s' = x + 1 has the other parity.

- ``forward``: always moves right. Under common random numbers s' reaches the
  goal no later than s, so no pair is a bug.
- ``odd_trap``: moves right, except on odd cells x >= 5, where it moves left;
  from an odd cell it never escapes (it oscillates until the time limit). So
  s' is a bug exactly when s' is odd, i.e. when s is even.

Sure line (``SureLine``): the line world without slips, a domain whose runs
from a state do not depend on their seed.

Drift world (``Drift``): the line world with a continuous action, a move by
a in Box(-1, 3) (asymmetric, so an action left in the module's [-1, 1] is
another action), -0.01 a² per step; the env refuses an action outside its
space.

Pairs on which the three verdicts disagree (``disagreeing_pool``, with the
policy ``descend``) live in dynamic-obstacles with its balls taken away (so
the dynamics draw nothing), where an episode can end in all three outcomes:
the goal (success, 1 - 0.9 t / 144), a wall walked into (failure, -1) or the
time limit (timeout, 0).
"""

from __future__ import annotations

import dataclasses
import time
from typing import ClassVar

import gymnasium as gym
import numpy as np
import pyarrow as pa

from pifuzz_rllib.core import domains
from pifuzz_rllib.core.domains.base import RNG_TYPE, SUCCESS, TIMEOUT, Domain, rng_from_record, rng_record
from pifuzz_rllib.core.domains.minigrid_common import EMPTY_CELL, grid_array
from pifuzz_rllib.core.fuzzer import Pool

GOAL, LIMIT = 10, 30


class LineWorld(gym.Env):
    observation_space = gym.spaces.Box(-100.0, 100.0, shape=(2,), dtype=np.float32)
    action_space = gym.spaces.Discrete(2)
    slip = 0.2  # the chance that a move does nothing

    def __init__(self):
        self.x, self.t = 0, 0

    def obs(self) -> np.ndarray:
        return np.array([self.x, self.x % 2], dtype=np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.x, self.t = int(self.np_random.integers(0, 4)), 0
        return self.obs(), {}

    def step(self, action):
        self.t += 1
        if self.np_random.random() >= self.slip:
            self.x += 2 if int(action) == 1 else -2
        done = self.x >= GOAL
        return self.obs(), (1.0 if done else -0.01), done, self.t >= LIMIT, {}


@dataclasses.dataclass(frozen=True)
class Line(Domain):
    name: ClassVar[str] = "line"
    state_type: ClassVar[pa.StructType] = pa.struct([("x", pa.int64()), ("t", pa.int64()), ("rng", RNG_TYPE)])

    def make_env(self) -> gym.Env:
        return LineWorld()

    def snapshot(self, env):
        return {"x": env.x, "t": env.t, "rng": rng_record(env.np_random)}

    def _restore(self, env, state):
        env.x, env.t, env._np_random = int(state["x"]), int(state["t"]), rng_from_record(state["rng"])
        return env.obs()

    def outcome(self, env, reward, terminated, truncated, info):
        return SUCCESS if terminated else TIMEOUT

    def relax(self, state, rng):
        return {**state, "x": int(state["x"]) + 1}


@dataclasses.dataclass(frozen=True)
class ReplayLine(Line):
    """The line world as if a restore replayed the ``t`` steps taken (``replay_steps``; it still copies)."""

    name: ClassVar[str] = "replay-line"

    def replay_steps(self, state) -> int:
        return int(state["t"])


class SureLineWorld(LineWorld):
    slip = 0.0


@dataclasses.dataclass(frozen=True)
class SureLine(Line):
    """The line world without slips: its dynamics draw no random numbers, so a greedy policy's runs repeat."""

    name: ClassVar[str] = "sure-line"
    random_after_restore: ClassVar[bool] = False

    def make_env(self) -> gym.Env:
        return SureLineWorld()


class DriftWorld(LineWorld):
    action_space = gym.spaces.Box(-1.0, 3.0, shape=(1,), dtype=np.float32)

    def __init__(self):
        self.x, self.t = 0.0, 0

    def step(self, action):
        if not self.action_space.contains(action):
            raise ValueError(f"action {action!r} is not in {self.action_space}")
        self.t += 1
        a = float(action[0])
        if self.np_random.random() >= 0.2:
            self.x += a
        done = self.x >= GOAL
        return self.obs(), (1.0 if done else -0.01 * a * a), done, self.t >= LIMIT, {}


@dataclasses.dataclass(frozen=True)
class Drift(Line):
    name: ClassVar[str] = "drift"
    state_type: ClassVar[pa.StructType] = pa.struct([("x", pa.float64()), ("t", pa.int64()), ("rng", RNG_TYPE)])

    def make_env(self) -> gym.Env:
        return DriftWorld()

    def _restore(self, env, state):
        env.x, env.t, env._np_random = float(state["x"]), int(state["t"]), rng_from_record(state["rng"])
        return env.obs()

    def relax(self, state, rng):
        return {**state, "x": float(state["x"]) + 1.0}


def drift_pool(xs) -> Pool:
    """A pool of drift-world pairs with s at each x of ``xs``."""
    d, env = Drift(), DriftWorld()
    env.reset(seed=0)
    s = []
    for x in xs:
        env.x = float(x)
        s.append(d.snapshot(env))
    return Pool(domain=d, s_relaxed=[d.relax(r, None) for r in s], s=s, obs=np.stack([[r["x"], r["x"] % 2] for r in s]))


def line_pairs(xs) -> list[tuple[int, dict, dict]]:
    """Pairs (pair_id, s', s) with s at each x of ``xs``."""
    d, env = Line(), LineWorld()
    env.reset(seed=0)
    out = []
    for i, x in enumerate(xs):
        env.x = x
        s = d.snapshot(env)
        out.append((i, d.relax(s, None), s))
    return out


def forward(obs: np.ndarray) -> np.ndarray:
    return np.ones(len(obs), dtype=np.int64)


def odd_trap(obs: np.ndarray) -> np.ndarray:
    x = obs[:, 0].astype(np.int64)
    return np.where((x % 2 == 1) & (x >= 5), 0, 1).astype(np.int64)


def slow_trap(obs: np.ndarray) -> np.ndarray:
    """``odd_trap``, 20 ms a call: keeps a test in flight long enough to watch it."""
    time.sleep(0.02)
    return odd_trap(obs)


# -- pairs on which the verdicts disagree --------------------------------------------------

RIGHT, DOWN, LEFT, UP = range(4)  # MiniGrid's agent_dir
DIRECTION = slice(147, 151)  # the one-hot of agent_dir in a MiniGrid observation (after the 7x7x3 image)


def descend(obs: np.ndarray) -> np.ndarray:
    """Facing down, walk forward (to the goal in the goal's column, else into the wall); facing left, turn
    down; facing right or up, turn between the two until the time limit."""
    turn_left, turn_right, forward = 0, 1, 2
    action = {RIGHT: turn_left, UP: turn_right, DOWN: forward, LEFT: turn_left}
    return np.array([action[int(d)] for d in np.argmax(obs[:, DIRECTION], axis=1)], dtype=np.int64)


def without_balls(pos: tuple[int, int], direction: int) -> dict:
    """A dynamic-obstacles state without balls, the agent at ``pos`` facing ``direction``, at step 0."""
    d = domains.get("dynamic-obstacles")
    env = d.make_env()
    env.reset(seed=0)
    s = d.snapshot(env)
    grid = grid_array(s)
    for x, y in s["obstacles"]:
        grid[x, y] = EMPTY_CELL
    return {**s, "grid": grid.ravel(), "obstacles": [], "agent_pos": np.array(pos), "agent_dir": direction}


# pair id: (s', s, what ``descend`` does from each, in every run); every s' is another state
DISAGREEING = {
    0: ((4, 3, DOWN), (4, 3, DOWN), "s' = s, the goal (4, 4) in one step: no bug under any verdict"),
    1: ((1, 1, DOWN), (2, 1, RIGHT), "a doomed s: a time-out (0) from s, the wall (-1) from s'"),
    2: ((4, 1, DOWN), (4, 2, DOWN), "the goal from both, one step later from s'"),
    3: ((1, 2, DOWN), (4, 1, DOWN), "the goal from s, the wall from s'"),
}
# the bug pair ids of ``descend`` under each verdict
DISAGREEING_BUGS = {"return": [1, 2, 3], "return_solved": [2, 3], "outcome": [3]}


def disagreeing_pool() -> Pool:
    """The pairs of ``DISAGREEING`` as a pool D: the bugs of ``descend`` on it are ``DISAGREEING_BUGS``."""
    d = domains.get("dynamic-obstacles")
    s_relaxed = [without_balls(r[:2], r[2]) for r, _, _ in DISAGREEING.values()]
    s = [without_balls(o[:2], o[2]) for _, o, _ in DISAGREEING.values()]
    obs = np.stack([d.restore(d.make_env(), state) for state in s])
    return Pool(domain=d, s_relaxed=s_relaxed, s=s, obs=obs)


forward.batched = odd_trap.batched = slow_trap.batched = descend.batched = True  # they take the whole batch
