"""Exact state records for Box2D envs (LunarLander, BipedalWalker) by replay.

Box2D worlds cannot be copied, and teleporting bodies loses contact and
warm-start state. The exact way to restore a state is therefore to reset a
fresh world with the episode's seed and replay the action prefix. A state
record is that recipe:

- ``seed``: the ``reset`` seed of the episode;
- ``actions``: every action since the reset, as the env received it;
- ``override_at``: the step before which a relaxation replaced the terrain,
  or -1; ``terrain_y`` / ``helipad_y`` then hold the replacement terrain
  (otherwise they describe the terrain the seed produced);
- ``elapsed_steps``: the ``TimeLimit`` counter.

``ReplayRecorder``, the outermost wrapper of a Box2D domain's env, keeps this
recipe for the running episode, so any env made by ``make_env`` can be
snapshot at any time.
"""

from __future__ import annotations

import abc
import dataclasses
from typing import Any

import gymnasium as gym
import numpy as np

from pifuzz_rllib.core.domains.base import SEED_BOUND, Domain, StateRecord, elapsed_steps, set_elapsed_steps


class ReplayRecorder(gym.Wrapper):
    """Records the reset seed, every action and any terrain override.

    A reset without a seed draws one from the recorder's own generator (seeded
    by the last explicit seed), so every episode has a known seed; a restore
    (``start``) leaves that generator alone. Actions are
    cast to the action space's dtype before they reach the env, so the recorded
    values replay bit for bit.
    """

    def __init__(self, env: gym.Env, before_reset=None):
        super().__init__(env)
        self._seeds = np.random.default_rng()
        self._before_reset = before_reset
        self.episode_seed = 0
        self.actions: list[Any] = []
        self.override_at = -1
        self.override: dict[str, Any] = {}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if seed is not None:
            self._seeds = np.random.default_rng(seed)
            return self.start(int(seed), options)
        return self.start(int(self._seeds.integers(SEED_BOUND)), options)

    def start(self, episode_seed: int, options: dict | None = None):
        """Reset the env with ``episode_seed`` and record it, leaving the seed stream of unseeded resets alone."""
        if self._before_reset is not None:
            self._before_reset(self.env.unwrapped)
        self.episode_seed, self.actions, self.override_at, self.override = episode_seed, [], -1, {}
        return self.env.reset(seed=episode_seed, options=options)

    def cast(self, action: Any) -> Any:
        """``action`` in the exact type the env receives and the record keeps."""
        space = self.action_space
        if isinstance(space, gym.spaces.Discrete):
            return int(np.asarray(action).item())
        return np.asarray(action, dtype=space.dtype).reshape(space.shape)

    def step(self, action: Any):
        action = self.cast(action)
        self.actions.append(action)
        return self.env.step(action)


def recorder(env: gym.Env) -> ReplayRecorder:
    """The ``ReplayRecorder`` in ``env``'s wrapper stack."""
    while not isinstance(env, ReplayRecorder):
        if not isinstance(env, gym.Wrapper):
            raise TypeError("env was not made by a Box2D domain's make_env()")
        env = env.env
    return env


@dataclasses.dataclass(frozen=True)
class Box2DDomain(Domain):
    """Snapshot and restore by seed + action replay; subclasses own the terrain."""

    env_id: str = ""

    def make_env(self) -> gym.Env:
        return ReplayRecorder(gym.make(self.env_id), before_reset=self._before_reset)

    def _before_reset(self, u: gym.Env) -> None:
        """Hook run on the unwrapped env before each reset."""

    @abc.abstractmethod
    def _terrain(self, u: gym.Env) -> dict[str, Any]:
        """The terrain fields of a record, read from the unwrapped env."""

    @abc.abstractmethod
    def _apply_override(self, u: gym.Env, override: dict[str, Any]) -> None:
        """Replace the terrain of the unwrapped env by the record's terrain."""

    @abc.abstractmethod
    def _observe(self, u: gym.Env) -> np.ndarray:
        """The observation of the unwrapped env's current state, as ``step`` computes it."""

    def snapshot(self, env: gym.Env) -> StateRecord:
        rec = recorder(env)
        u = env.unwrapped
        terrain = rec.override if rec.override_at >= 0 else self._terrain(u)
        return {
            "seed": rec.episode_seed,
            "actions": [np.array(a, copy=True) if isinstance(a, np.ndarray) else a for a in rec.actions],
            "override_at": rec.override_at,
            **terrain,
            **self._extra(u),
            "elapsed_steps": elapsed_steps(env),
        }

    def _extra(self, u: gym.Env) -> dict[str, Any]:
        """Informational fields a subclass adds to a record (for ``relax``)."""
        return {}

    def _restore(self, env: gym.Env, state: StateRecord) -> Any:
        rec = recorder(env)
        obs, _ = rec.start(int(state["seed"]))  # a restore does not reseed the stream of later resets
        u = env.unwrapped
        actions = [rec.cast(a) for a in state["actions"]]
        override_at = int(state["override_at"])
        cut = override_at if override_at >= 0 else len(actions)
        obs = self._replay(u, actions[:cut], obs)
        if override_at >= 0:
            rec.override_at = override_at
            rec.override = {k: state[k] for k in self._terrain_keys()}
            self._apply_override(u, rec.override)
            obs = self._replay(u, actions[cut:], self._observe(u))
        rec.actions = actions
        set_elapsed_steps(env, int(state["elapsed_steps"]))
        return obs

    def replay_steps(self, state: StateRecord) -> int:
        return len(state["actions"])

    def _replay(self, u: gym.Env, actions: list, obs: Any) -> Any:
        """Step the unwrapped env through ``actions``; the observation after the last one (``obs`` if none)."""
        for a in actions:
            obs = u.step(a)[0]
        return obs

    @abc.abstractmethod
    def _terrain_keys(self) -> tuple[str, ...]:
        """The record fields that ``_terrain`` returns."""
