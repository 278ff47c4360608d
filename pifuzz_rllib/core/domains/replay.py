"""Exact state records by replay, for envs whose state is fully determined by the reset seed and the actions.

Most Gymnasium envs are such envs, and for some (Box2D's LunarLander and BipedalWalker: worlds cannot be
copied, and teleporting bodies loses contact and warm-start state) replay is the only exact restore: reset a
fresh env with the episode's seed and replay the action prefix. A state record is that recipe:

- ``seed``: the ``reset`` seed of the episode;
- ``actions``: every action since the reset, as the env received it;
- ``override_at``: the step before which a relaxation changed the env, or -1; the domain's *override fields*
  then hold what it changed (otherwise they describe the env as the seed made it);
- ``elapsed_steps``: the ``TimeLimit`` counter.

``ReplayRecorder``, the outermost wrapper of a ``ReplayDomain``'s env, keeps this recipe for the running
episode, so any env made by ``make_env`` can be snapshot at any time.

A ``ReplayDomain`` subclass writes ``make_base_env``, ``relax`` and ``outcome``, and declares its records with
``replay_state_type``. By default every field besides the recipe's is an attribute of the unwrapped env that a
relaxation may change: ``snapshot`` reads it, a restore sets it at step ``override_at`` (docs/your-domain.md).
"""

from __future__ import annotations

import abc
import dataclasses
from collections.abc import Callable
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
import pyarrow as pa

from pifuzz_rllib.core.domains.base import (
    SEED_BOUND,
    Domain,
    StateRecord,
    elapsed_steps,
    find_wrapper,
    set_elapsed_steps,
)

RECIPE = ("seed", "actions", "override_at", "elapsed_steps")


def replay_state_type(action: pa.DataType, **fields: pa.DataType) -> pa.StructType:
    """The Arrow type of a replay domain's records: the recipe, with each action of type ``action``
    (``pa.int64()`` for a ``Discrete`` space, ``pa.list_(pa.float32())`` for a ``Box``), and the override
    ``fields``."""
    return pa.struct(
        [
            ("seed", pa.int64()),
            ("actions", pa.list_(action)),
            ("override_at", pa.int64()),
            *fields.items(),
            ("elapsed_steps", pa.int64()),
        ]
    )


class ReplayRecorder(gym.Wrapper):
    """Records the reset seed, every action and any override.

    A reset without a seed draws one from the recorder's own generator (seeded
    by the last explicit seed), so every episode has a known seed; a restore
    (``start``) leaves that generator alone. Actions are
    cast to the action space's dtype before they reach the env, so the recorded
    values replay bit for bit.
    """

    def __init__(self, env: gym.Env, before_reset: Callable[[ReplayRecorder], None] | None = None):
        """``before_reset(recorder)`` runs before each reset."""
        super().__init__(env)
        self._seeds = np.random.default_rng()
        self._before_reset = before_reset
        self.episode_seed = 0
        self.actions: list[Any] = []
        self.override_at = -1
        self.override: dict[str, Any] = {}
        self.unrelaxed: dict[str, Any] | None = None  # what an override replaced, put back at the next reset

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if seed is not None:
            self._seeds = np.random.default_rng(seed)
            return self.start(int(seed), options)
        return self.start(int(self._seeds.integers(SEED_BOUND)), options)

    def start(self, episode_seed: int, options: dict | None = None):
        """Reset the env with ``episode_seed`` and record it, leaving the seed stream of unseeded resets alone."""
        if self._before_reset is not None:
            self._before_reset(self)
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
    """The ``ReplayRecorder`` in ``env``'s wrapper stack; ``TypeError`` if there is none."""
    rec = find_wrapper(env, ReplayRecorder)
    if rec is None:
        raise TypeError("env was not made by a replay domain's make_env()")
    return rec


@dataclasses.dataclass(frozen=True)
class ReplayDomain(Domain):
    """Snapshot = (reset seed, actions) and any override; restore = reset with the seed and replay.

    Right only if the env's state is fully determined by its reset seed and its actions (``pifuzz check-domain``
    checks it); the randomness of its steps must come from ``env.unwrapped.np_random``.
    """

    #: Whether the env's own reset undoes an override (Box2D: it rebuilds the terrain); if not, the values it
    #: replaced are put back before the next reset, so an override never outlives its episode.
    reset_undoes_override: ClassVar[bool] = False

    @abc.abstractmethod
    def make_base_env(self) -> gym.Env:
        """A new env with the domain's wrapper stack (a flat ``Box`` observation), without the recorder."""

    def make_env(self) -> gym.Env:
        return ReplayRecorder(self.make_base_env(), before_reset=self._new_episode)

    def _new_episode(self, rec: ReplayRecorder) -> None:
        if rec.unrelaxed is not None:
            self._apply_override(rec.env.unwrapped, rec.unrelaxed)
            rec.unrelaxed = None
        self._before_reset(rec.env.unwrapped)

    def _before_reset(self, u: gym.Env) -> None:
        """Hook run on the unwrapped env before each reset."""

    def _override_keys(self) -> tuple[str, ...]:
        """The record fields that a relaxation may change: by default, every field besides the recipe."""
        return tuple(k for k in self.state_type.names if k not in RECIPE)

    def _unrelaxed(self, u: gym.Env) -> dict[str, Any]:
        """The override fields of a record of the unwrapped env as its seed made it: by default its attributes."""
        return {k: getattr(u, k) for k in self._override_keys()}

    def _apply_override(self, u: gym.Env, override: dict[str, Any]) -> None:
        """Change the unwrapped env as the record's override fields say: by default, set its attributes."""
        for k, v in override.items():
            setattr(u, k, v)

    def _observe(self, env: gym.Env, obs: Any) -> Any:
        """The observation right after ``_apply_override`` (``env``: the stack under the recorder); by default
        ``obs``, the one before it, which is right when the override fields do not enter the observation."""
        return obs

    def _extra(self, u: gym.Env) -> dict[str, Any]:
        """Informational fields a subclass adds to a record (for ``relax``)."""
        return {}

    def snapshot(self, env: gym.Env) -> StateRecord:
        rec = recorder(env)
        u = env.unwrapped
        override = rec.override if rec.override_at >= 0 else self._unrelaxed(u)
        return {
            "seed": rec.episode_seed,
            "actions": [np.array(a, copy=True) if isinstance(a, np.ndarray) else a for a in rec.actions],
            "override_at": rec.override_at,
            **override,
            **self._extra(u),
            "elapsed_steps": elapsed_steps(env),
        }

    def _restore(self, env: gym.Env, state: StateRecord) -> Any:
        rec = recorder(env)
        obs, _ = rec.start(int(state["seed"]))  # a restore does not reseed the stream of later resets
        actions = [rec.cast(a) for a in state["actions"]]
        override_at = int(state["override_at"])
        cut = override_at if override_at >= 0 else len(actions)
        obs = self._replay(rec.env, actions[:cut], obs)
        if override_at >= 0:
            rec.override_at = override_at
            rec.override = {k: state[k] for k in self._override_keys()}
            if not self.reset_undoes_override:
                rec.unrelaxed = self._unrelaxed(env.unwrapped)
            self._apply_override(env.unwrapped, rec.override)
            obs = self._replay(rec.env, actions[cut:], self._observe(rec.env, obs))
        rec.actions = actions
        set_elapsed_steps(env, int(state["elapsed_steps"]))
        return obs

    def replay_steps(self, state: StateRecord) -> int:
        return len(state["actions"])

    def _replay(self, env: gym.Env, actions: list, obs: Any) -> Any:
        """Step ``env`` (the stack under the recorder) through ``actions``; the observation after the last one
        (``obs`` if none)."""
        for a in actions:
            obs = env.step(a)[0]
        return obs
