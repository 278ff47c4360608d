"""Box2D restores without replay: the domain option ``restore_by: teleport`` of lunar-lander and bipedal.

A replay restore (``replay``) is exact but replays the whole action prefix. A *teleport* restore resets the env
with the record's seed (the terrain is rebuilt from it), applies the record's override, and writes the rest of
the state through pybox2d's public API and the env's own attributes:

- every dynamic body's pose and velocities (``bodies``: x, y, angle, vx, vy, ω each) and awake flag (``awake``);
- the contact flags the env's contact listener keeps (``ground_contact``), its other attributes that ``step``
  reads (``game_over``, ``prev_shaping``; bipedal: ``scroll``) and the dynamics' RNG (``np_random``).

What Box2D keeps and pybox2d cannot write is lost: the joints' and contacts' accumulated impulses (the solver's
warm start), the bodies' sleep timers and the order of contacts in the solver. Two steps win most of it back:

- a *warm-up* world step from the recorded state, whose joint impulses stand in for the lost ones;
- contacts found and updated at the bodies' poses before the last step (``bodies_before``), as Box2D found them
  for the step the record continues, so the next step begins and ends the same contacts as the original.

So a teleported state continues *nearly* as the original: the drift, measured by ``benchmarks/box2d_restore.py``,
is in docs/performance.md. The fields are null where a record cannot be teleported (``restore_by: replay``,
no step since the reset or a replay restore, wind on); such records, and those of older pools, restore by replay.

The env attributes are written outside pybox2d: on first use in a process the domain checks on a private
pair of envs that a teleported state continues as its original (``teleport_error``); if not, it restores by
replay and warns once.
"""

from __future__ import annotations

import abc
import dataclasses
import functools
import warnings
from collections.abc import Callable
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
import pyarrow as pa

from pifuzz_rllib.core.domains.base import (
    RNG_TYPE,
    StateRecord,
    find_wrapper,
    rng_from_record,
    rng_record,
    set_elapsed_steps,
)
from pifuzz_rllib.core.domains.replay import ReplayDomain, ReplayRecorder, recorder

RESTORES = ("replay", "teleport")
BODY, POSE = 6, 3  # values per body in ``bodies`` (x, y, angle, vx, vy, ω) and in ``bodies_before``
#: The record fields of every teleport, and the types of the env attributes a record may copy.
BODY_FIELDS = {
    "bodies": pa.list_(pa.float64()),
    "bodies_before": pa.list_(pa.float64()),
    "awake": pa.list_(pa.bool_()),
    "ground_contact": pa.list_(pa.bool_()),
    "np_random": RNG_TYPE,
}
ATTRIBUTE_TYPES = {"game_over": pa.bool_(), "prev_shaping": pa.float64(), "scroll": pa.float64()}
CHECK_STEPS, CHECK_AFTER = 20, 5  # random steps before and after the teleport in a start-up check trial
CHECK_TRIALS = 3  # trials (seeds) of the start-up check
CHECK_TOLERANCE = 1e-3  # largest difference of an observation or reward the start-up check accepts


def teleport_fields(attributes: tuple[str, ...]) -> dict[str, pa.DataType]:
    """The (nullable) record fields of a teleport, copying the env ``attributes`` (``ATTRIBUTE_TYPES``)."""
    return {**BODY_FIELDS, **{a: ATTRIBUTE_TYPES[a] for a in attributes}}


def body_states(bodies: list) -> list[float]:
    """x, y, angle, vx, vy, ω of each body (Box2D's float32 values, exact in float64)."""
    return [
        v
        for b in bodies
        for v in (b.position.x, b.position.y, b.angle, b.linearVelocity.x, b.linearVelocity.y, b.angularVelocity)
    ]


def poses(bodies: list) -> list[float]:
    """x, y, angle of each body."""
    return [v for b in bodies for v in (b.position.x, b.position.y, b.angle)]


def place(bodies: list, values: list[float], width: int) -> None:
    """Set each body's pose, and with ``width`` ``BODY`` its velocities, from ``body_states`` or ``poses``."""
    for i, b in enumerate(bodies):
        v = values[width * i : width * (i + 1)]
        b.position, b.angle = (v[0], v[1]), v[2]
        if width == BODY:
            b.linearVelocity, b.angularVelocity = (v[3], v[4]), v[5]


class PoseRecorder(gym.Wrapper):
    """Keeps the dynamic bodies' ``poses`` before the last step (``before``; None until a step is seen)."""

    def __init__(self, env: gym.Env, bodies: Callable[[gym.Env], list]):
        """``bodies(unwrapped env)``: the dynamic bodies, in record order."""
        super().__init__(env)
        self._bodies = bodies
        self.before: list[float] | None = None

    def reset(self, **kwargs):
        self.before = None
        return self.env.reset(**kwargs)

    def step(self, action):
        self.before = poses(self._bodies(self.env.unwrapped))
        return self.env.step(action)


@dataclasses.dataclass(frozen=True)
class Box2DTeleport(ReplayDomain):
    """A replay domain of a Box2D env whose reset rebuilds its world, with the ``restore_by`` option."""

    #: Attributes of the unwrapped env that its ``step`` reads, copied by a record (``ATTRIBUTE_TYPES``).
    env_attributes: ClassVar[tuple[str, ...]]
    #: The env's own ``world.Step`` arguments (time step, velocity and position iterations).
    world_step: ClassVar[tuple[float, int, int]]

    reset_undoes_override: ClassVar[bool] = True

    #: "replay": exact restores; "teleport": no replay, a small drift (docs/method.md)
    restore_by: str = "replay"

    def __post_init__(self) -> None:
        if self.restore_by not in RESTORES:
            raise ValueError(f"restore_by must be one of {', '.join(RESTORES)}, got {self.restore_by!r}")

    @abc.abstractmethod
    def dynamic_bodies(self, u: gym.Env) -> list:
        """The unwrapped env's dynamic bodies, in record order."""

    @abc.abstractmethod
    def contact_legs(self, u: gym.Env) -> list:
        """The bodies whose ``ground_contact`` flag the env's contact listener keeps, in record order."""

    def _teleportable(self, u: gym.Env) -> bool:
        """Whether the unwrapped env's state is all in a teleport's fields."""
        return True

    def make_env(self) -> gym.Env:
        if self.restore_by == "replay":
            return super().make_env()
        return ReplayRecorder(PoseRecorder(self.make_base_env(), self.dynamic_bodies), before_reset=self._new_episode)

    def snapshot(self, env: gym.Env) -> StateRecord:
        u, poser = env.unwrapped, find_wrapper(env, PoseRecorder)
        if poser is None or poser.before is None or not self._teleportable(u):
            return {**super().snapshot(env), **dict.fromkeys([*BODY_FIELDS, *self.env_attributes])}
        bodies = self.dynamic_bodies(u)
        return {
            **super().snapshot(env),
            "bodies": body_states(bodies),
            "bodies_before": list(poser.before),
            "awake": [bool(b.awake) for b in bodies],
            "ground_contact": [bool(leg.ground_contact) for leg in self.contact_legs(u)],
            "np_random": rng_record(u.np_random),
            **{a: getattr(u, a) for a in self.env_attributes},
        }

    def teleports(self, state: StateRecord) -> bool:
        """Whether ``restore`` teleports into ``state`` (else it replays): the option, the record's fields and
        the start-up check (``teleport_works``) say so."""
        return self.restore_by == "teleport" and state.get("bodies") is not None and teleport_works(self)

    def _restore(self, env: gym.Env, state: StateRecord) -> Any:
        return self.teleport(env, state) if self.teleports(state) else super()._restore(env, state)

    def replay_steps(self, state: StateRecord) -> int:
        return 0 if self.teleports(state) else super().replay_steps(state)

    def teleport(self, env: gym.Env, state: StateRecord) -> Any:
        """Put ``env`` into ``state`` (a record with teleport fields) without replay; the observation there."""
        rec, u = recorder(env), env.unwrapped
        rec.start(int(state["seed"]))
        actions = [rec.cast(a) for a in state["actions"]]
        at, override = int(state["override_at"]), {k: state[k] for k in self._override_keys()}
        if 0 <= at < len(actions):  # the fields were taken after the override
            self._apply_override(u, override)
        bodies = self.dynamic_bodies(u)
        place(bodies, state["bodies"], BODY)
        u.world.Step(*self.world_step)  # warm-up: its joint impulses stand in for the lost warm start
        place(bodies, state["bodies_before"], POSE)
        u.world.contactManager.FindNewContacts()
        u.world.contactManager.Collide()  # the contacts as the last step began with them
        place(bodies, state["bodies"], BODY)
        for b, awake in zip(bodies, state["awake"]):
            b.awake = bool(awake)
        self._write_attributes(u, state)
        if at == len(actions):  # a relaxation of this very state: the override comes after the fields
            self._apply_override(u, override)
        if at >= 0:
            rec.override_at, rec.override = at, override
        rec.actions = actions
        find_wrapper(env, PoseRecorder).before = list(state["bodies_before"])
        set_elapsed_steps(env, int(state["elapsed_steps"]))
        return self._observe(rec.env, None)

    def _write_attributes(self, u: gym.Env, state: StateRecord) -> None:
        """Set the env's own (non-Box2D) state from the record: contact flags, ``env_attributes``, RNG."""
        for leg, contact in zip(self.contact_legs(u), state["ground_contact"]):
            leg.ground_contact = bool(contact)
        for a in self.env_attributes:
            setattr(u, a, state[a])
        u.np_random = rng_from_record(state["np_random"])


def _play(env: gym.Env, actions: list) -> list[tuple[np.ndarray, float, bool]]:
    """Observation, reward and ``terminated`` of each step under ``actions`` (until the episode ends)."""
    out = []
    for a in actions:
        obs, r, term, trunc, _ = env.step(a)
        out.append((np.asarray(obs, dtype=np.float64), float(r), bool(term)))
        if term or trunc:
            break
    return out


def teleport_error(domain: Box2DTeleport, seed: int) -> str | None:
    """What goes wrong when a state of ``domain``, ``CHECK_STEPS`` random steps (seeded by ``seed``) from a reset,
    is teleported into another env (None: its observation, and the observations, rewards and ends of the next
    ``CHECK_AFTER`` steps, agree with the original's within ``CHECK_TOLERANCE``)."""
    original, teleported = domain.make_env(), domain.make_env()
    original.reset(seed=seed)
    teleported.reset(seed=seed + 1)
    space = original.action_space
    space.seed(seed)
    before, after = [space.sample() for _ in range(CHECK_STEPS)], [space.sample() for _ in range(CHECK_AFTER)]
    obs = _play(original, before)[-1][0]
    state = domain.snapshot(original)
    if state["bodies"] is None:
        return "the record has no teleport fields"
    if np.max(np.abs(np.asarray(domain.teleport(teleported, state), dtype=np.float64) - obs)) > CHECK_TOLERANCE:
        return "the teleported state's observation differs"
    a, b = _play(original, after), _play(teleported, after)
    for i, ((oa, ra, ta), (ob, rb, tb)) in enumerate(zip(a, b)):
        if np.max(np.abs(oa - ob)) > CHECK_TOLERANCE or abs(ra - rb) > CHECK_TOLERANCE or ta != tb:
            return f"step {i + 1} after the teleport differs"
    return None if len(a) == len(b) else "one run ended before the other"


@functools.cache
def teleport_works(domain: Box2DTeleport) -> bool:
    """Whether teleport restores of ``domain`` continue as the env does in this process: ``teleport_error`` on
    ``CHECK_TRIALS`` seeds, run once per domain and process, finds no error in most (a walker's contacts can
    make one trial drift). If not, a ``RuntimeWarning`` says so once and restores go by replay."""
    try:
        errors = [teleport_error(domain, seed) for seed in range(CHECK_TRIALS)]
    except (AttributeError, TypeError, ValueError) as e:  # an env that no longer has what a teleport writes
        errors = [f"{type(e).__name__}: {e}"] * CHECK_TRIALS
    failed = [e for e in errors if e is not None]
    if 2 * len(failed) > CHECK_TRIALS:
        warnings.warn(
            f"{domain.name}: restore_by teleport does not work with this Gymnasium/Box2D ({failed[0]}); "
            "restoring by replay",
            RuntimeWarning,
            stacklevel=2,
        )
        return False
    return True
