"""The Domain protocol: make an env, snapshot its state, restore it, relax it.

A *state record* is a ``dict`` of plain typed values only: numbers, strings,
booleans, 1-D arrays (or lists) of numbers, and lists or dicts of these. Each
domain declares the Arrow type of its records (``Domain.state_type``), so a
record round-trips through Parquet unchanged and loading one never runs code.
A record holds everything needed to continue the episode exactly, including
RNG states and step counters.

``restore`` accepts a record either as produced by ``snapshot`` (numpy arrays)
or as read back from Arrow (Python lists).
"""

from __future__ import annotations

import abc
import dataclasses
from typing import Any, ClassVar, Protocol

import gymnasium as gym
import numpy as np
import pyarrow as pa

StateRecord = dict[str, Any]
SEED_BOUND = 2**31 - 1
# The outcome of an episode, from the env's own signals (``Domain.outcome``).
SUCCESS, FAILURE, TIMEOUT = "success", "failure", "timeout"
OUTCOMES = (SUCCESS, FAILURE, TIMEOUT)  # reset seeds are drawn below this (what gymnasium's seeding accepts everywhere)

# numpy Generator state; the 128-bit PCG64 words are kept as decimal strings.
RNG_TYPE = pa.struct(
    [
        ("bit_generator", pa.string()),
        ("state", pa.string()),
        ("inc", pa.string()),
        ("has_uint32", pa.int64()),
        ("uinteger", pa.int64()),
    ]
)


def rng_record(rng: np.random.Generator) -> StateRecord:
    """The state of a PCG64 ``Generator`` as a plain record (see ``RNG_TYPE``)."""
    st = rng.bit_generator.state
    if st["bit_generator"] != "PCG64":
        raise TypeError(f"only PCG64 generators can be recorded, got {st['bit_generator']}")
    return {
        "bit_generator": st["bit_generator"],
        "state": str(st["state"]["state"]),
        "inc": str(st["state"]["inc"]),
        "has_uint32": int(st["has_uint32"]),
        "uinteger": int(st["uinteger"]),
    }


def rng_from_record(rec: StateRecord) -> np.random.Generator:
    """A fresh ``Generator`` in the state recorded by ``rng_record``."""
    bg = np.random.PCG64()
    bg.state = {
        "bit_generator": rec["bit_generator"],
        "state": {"state": int(rec["state"]), "inc": int(rec["inc"])},
        "has_uint32": int(rec["has_uint32"]),
        "uinteger": int(rec["uinteger"]),
    }
    return np.random.Generator(bg)


def find_wrapper(env: gym.Env, cls: type[gym.Wrapper]) -> Any:
    """The outermost wrapper of type ``cls`` in ``env``'s wrapper stack, or None."""
    while isinstance(env, gym.Wrapper):
        if isinstance(env, cls):
            return env
        env = env.env
    return None


def elapsed_steps(env: gym.Env) -> int:
    """The ``TimeLimit`` wrapper's step counter, or -1 if there is none."""
    tl = find_wrapper(env, gym.wrappers.TimeLimit)
    return -1 if tl is None else int(tl._elapsed_steps or 0)


def set_elapsed_steps(env: gym.Env, steps: int) -> None:
    """Set the ``TimeLimit`` step counter recorded by ``elapsed_steps``."""
    tl = find_wrapper(env, gym.wrappers.TimeLimit)
    if tl is not None and steps >= 0:
        tl._elapsed_steps = int(steps)


def was_reset(env: gym.Env) -> bool:
    """Whether ``env`` has been reset (by its ``OrderEnforcing`` wrapper, if any)."""
    order = find_wrapper(env, gym.wrappers.OrderEnforcing)
    return True if order is None else order.has_reset


def wrapped_observation(env: gym.Env, raw_obs: Any) -> Any:
    """Pass an unwrapped observation through ``env``'s observation wrappers.

    After a restore the base env's observation has to be seen as the policy
    sees it; this applies every ``ObservationWrapper`` from the inside out.
    """
    chain = []
    while isinstance(env, gym.Wrapper):
        chain.append(env)
        env = env.env
    obs = raw_obs
    for w in reversed(chain):
        if isinstance(w, gym.ObservationWrapper):
            obs = w.observation(obs)
    return obs


class BatchEnvs(Protocol):
    """``size`` envs of a domain stepped together, one call for all (``Domain.batch``).

    Slot k behaves as one ``make_env`` env: ``reset``/``restore`` start an episode in it, ``step`` steps the
    given slots with one action each and returns their observations, rewards, terminated and truncated flags
    as arrays; ``outcomes`` reads the ends of the episodes that step just ended, as ``Domain.outcome`` does.
    """

    size: int
    observation_space: Any
    action_space: Any

    def reset(self, slot: int, seed: int | None) -> np.ndarray: ...
    def restore(self, slot: int, state: StateRecord, seed: int | None = None) -> np.ndarray: ...
    def step(self, slots: np.ndarray, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]: ...
    def outcomes(self, slots: np.ndarray, terminated: np.ndarray) -> list[str]: ...
    def snapshot(self, slot: int) -> StateRecord: ...


@dataclasses.dataclass(frozen=True)
class Domain(abc.ABC):
    """One RL task of the paper, with exact state snapshot/restore, a relaxation and episode outcomes.

    Subclasses are frozen dataclasses whose fields are the domain's options
    (grid size, variant, relaxation strength). ``options()`` returns them;
    pools record them so a pool is never used with a differently built env.
    """

    name: ClassVar[str]
    #: Arrow type of a state record of this domain.
    state_type: ClassVar[pa.StructType]
    #: Options that choose how the domain is simulated, not what it is (its states and dynamics stay the same):
    #: a pool or log written with one value is accepted with any other.
    runtime_options: ClassVar[tuple[str, ...]] = ()

    def options(self) -> dict[str, Any]:
        """The domain's options, as plain values."""
        return dataclasses.asdict(self)

    @abc.abstractmethod
    def make_env(self) -> gym.Env:
        """A new ``gymnasium.Env`` with this domain's full wrapper stack.

        Its observation space is a flat ``Box``; the fuzzer, the oracle and
        training all use this same env.
        """

    def batched(self) -> bool:
        """Whether ``batch`` gives a batched simulator (the oracle and the env runners then use it)."""
        return False

    def batch(self, size: int) -> BatchEnvs | None:
        """``size`` envs stepped together by one call (a batched simulator equal to ``make_env``'s env), or
        None (``batched()`` is False): the oracle then steps ``make_env`` envs one by one."""
        return None

    @abc.abstractmethod
    def snapshot(self, env: gym.Env) -> StateRecord:
        """The state of ``env`` (made by ``make_env`` and reset) as a record."""

    @abc.abstractmethod
    def _restore(self, env: gym.Env, state: StateRecord) -> Any:
        """Put ``env`` into ``state``; return the observation there."""

    def replay_steps(self, state: StateRecord) -> int:
        """Env steps that ``restore`` replays to reach ``state`` (0 for a domain that restores by copy)."""
        return 0

    def reseed(self, env: gym.Env, seed: int) -> None:
        """Reseed the randomness of ``env``'s dynamics (not its current state)."""
        env.unwrapped._np_random = np.random.default_rng(seed)

    def restore(self, env: gym.Env, state: StateRecord, seed: int | None = None) -> Any:
        """Put ``env`` (made by ``make_env``) into ``state``; return the observation.

        With ``seed=None`` the env then continues exactly as the env that was
        snapshot would have. With a seed, the dynamics' RNG is reseeded after
        the restore, so runs from one state can differ but are reproducible;
        the oracle uses the same seed for the i-th run from s and from s'.
        """
        obs = self._restore(env, state)
        if seed is not None:
            self.reseed(env, seed)
        return obs

    @abc.abstractmethod
    def outcome(self, env: gym.Env, reward: float, terminated: bool, truncated: bool, info: dict) -> str:
        """The outcome of the episode that ``env.step`` has just ended (with these return values):
        ``SUCCESS`` (the task was done), ``FAILURE`` (it can no longer be done: a crash, a fall, a
        collision) or ``TIMEOUT`` (the step limit came first), read from the env's own signals.
        """

    #: Whether the dynamics draw random numbers after a restore, so that runs from one state differ by their seed.
    #: If not, a greedy policy's N runs from a state are one episode N times, and the oracle runs it once.
    #: ``pifuzz check-domain`` fails a domain that says not and whose runs differ by their seed.
    random_after_restore: ClassVar[bool] = True

    #: Whether the domain has a π-fuzz guard on the states the fuzzer keeps (``fuzz.guard``).
    has_guard: ClassVar[bool] = False

    def guard(self, env: gym.Env) -> bool:
        """π-fuzz's guard: whether the fuzzer may keep ``env``'s current state (domains without one: always)."""
        return True

    @abc.abstractmethod
    def relax(self, state: StateRecord, rng: np.random.Generator) -> StateRecord:
        """An easier variant s' of ``state`` s (pure: ``state`` is not changed).

        Raises ``NotRelaxable`` when ``state`` has nothing to relax.
        """
