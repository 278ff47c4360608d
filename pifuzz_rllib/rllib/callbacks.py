"""The RLlib glue of testing-guided training: one env wrapper and one callback class.

Data flow in an env runner:

1. Each iteration the trainer broadcasts ``(states, p*)`` to every runner
   (``broadcast_starts``): a batch of bug states pre-sampled from C with
   multiplicity weights, so runners never call the multiset actor per episode.
2. ``on_episode_created`` runs before every sub-env reset, the initial one and
   each autoreset (``on_episode_start`` is too late: the first observation is
   recorded by then). It tosses the p* coin in the sub-env's
   ``BugStartWrapper``; on heads the wrapper's next ``reset`` restores a state
   drawn uniformly from the batch instead of resetting.
3. ``on_episode_start`` counts the bug-state starts, ``on_episode_end`` keeps
   the return of each episode from an ordinary start (the input of p*) and
   ``on_sample_end`` counts the env steps sampled in episodes from C (their
   share of the training budget); the trainer collects all three with
   ``collect_runner_stats`` after every iteration.

RLlib never passes ``reset(options=...)``, hence the coin in the callback and
the armed state in the wrapper.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import ray
from ray.rllib.callbacks.callbacks import RLlibCallback

from pifuzz_rllib.core.domains.base import SEED_BOUND, Domain, StateRecord

BUG_START = "pifuzz_bug_start"  # episode.custom_data key: the episode began at a state of C


class Starts:
    """What each episode of one sub-env starts from: an ordinary reset, or with probability p* an armed state of C.

    Two random streams, so that ordinary starts never depend on bug-state starts:

    - ``_ordinary`` draws the reset seed of every ordinary start, and nothing else draws from it: the
      k-th ordinary start of a sub-env is the same state whatever p* and C are (guided and standard
      mode of one seed start their ordinary episodes alike);
    - ``_coin`` draws the p* coin, the state taken from the batch and the dynamics seed of a restore.

    The env is always reset with an explicit seed: a restore replaces the env's own RNG (MiniGrid,
    highway-env) or its recorder's seed stream (Box2D), which an unseeded reset would continue from.
    ``get_wrapper_attr`` makes it answer the callbacks as a sub-env does (see ``BatchVectorEnv``).
    """

    def __init__(self, domain: Domain, seed: Any):
        self.domain = domain
        self.streams(seed)
        self.starts: list[StateRecord] = []
        self.p_star = 0.0
        self._armed: StateRecord | None = None
        self.start_state: StateRecord | None = None  # the state the running episode began at, if from C

    def streams(self, seed: Any) -> None:
        coin, ordinary = np.random.SeedSequence(seed).spawn(2)
        self._coin, self._ordinary = np.random.default_rng(coin), np.random.default_rng(ordinary)

    def set_starts(self, starts: list[StateRecord], p_star: float) -> None:
        """The latest broadcast: a batch of states drawn from C and the probability p*."""
        self.starts, self.p_star = list(starts), float(p_star)

    def toss(self) -> bool:
        """Decide the next episode's start: with probability p* (if there are states) a state of C."""
        self._armed = None
        if self.starts and self._coin.random() < self.p_star:
            self._armed = self.starts[int(self._coin.integers(len(self.starts)))]
        return self._armed is not None

    def next_start(self, seed: int | None = None) -> tuple[StateRecord | None, int]:
        """The next episode's start as (state, seed): (None, reset seed) or (a state of C, its dynamics seed).

        A ``seed`` (RLlib's seeded first reset) seeds both streams first.
        """
        if seed is not None:
            self.streams(seed)
        if self._armed is None:
            self.start_state = None
            return None, int(self._ordinary.integers(SEED_BOUND))
        state, self._armed = self._armed, None
        self.start_state = state
        return state, int(self._coin.integers(SEED_BOUND))

    def get_wrapper_attr(self, name: str) -> Any:
        return getattr(self, name)


class BugStartWrapper(gym.Wrapper):
    """Starts an episode from an armed bug state s' of C instead of the env's own reset (``Starts`` decides)."""

    def __init__(self, env: gym.Env, domain: Domain, seed: Any):
        super().__init__(env)
        self.domain = domain
        self.choice = Starts(domain, seed)

    def set_starts(self, starts: list[StateRecord], p_star: float) -> None:
        self.choice.set_starts(starts, p_star)

    def toss(self) -> bool:
        return self.choice.toss()

    @property
    def starts(self) -> list[StateRecord]:
        return self.choice.starts

    @property
    def p_star(self) -> float:
        return self.choice.p_star

    @property
    def start_state(self) -> StateRecord | None:
        return self.choice.start_state

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        state, start_seed = self.choice.next_start(seed)
        if state is None:
            return self.env.reset(seed=start_seed, options=options)
        return self.domain.restore(self.env, state, seed=start_seed), {BUG_START: True}


def make_training_env(domain: Domain, seed: int, worker_index: int, env_number: int) -> BugStartWrapper:
    """The env of one sub-env of a runner: the domain's env under a ``BugStartWrapper``."""
    return BugStartWrapper(domain.make_env(), domain, [seed, worker_index, env_number])


class GuidedCallbacks(RLlibCallback):
    """Tosses the p* coin before each sub-env reset and records what each episode started from."""

    def on_environment_created(self, *, env_runner=None, env=None, **kwargs) -> None:
        # RLlib calls a vector_entry_point creator with a plain dict, without the runner's worker_index.
        if hasattr(env, "set_worker_index"):
            env.set_worker_index(env_runner.worker_index)

    def on_episode_created(self, *, episode, env_runner=None, env=None, env_index: int = 0, **kwargs) -> None:
        episode.custom_data[BUG_START] = env.envs[env_index].get_wrapper_attr("toss")()

    def on_episode_start(self, *, episode, env_runner=None, **kwargs) -> None:
        if episode.custom_data.get(BUG_START):
            runner_stats(env_runner)["bug_starts"] += 1

    def on_episode_end(self, *, episode, env_runner=None, prev_episode_chunks=(), **kwargs) -> None:
        if not episode.custom_data.get(BUG_START):
            runner_stats(env_runner)["returns"].append(episode_return(episode, prev_episode_chunks or ()))

    def on_sample_end(self, *, env_runner=None, samples=(), **kwargs) -> None:
        # ``samples`` holds each episode chunk of this sample() once: its length is its env steps.
        runner_stats(env_runner)["bug_start_steps"] += sum(len(e) for e in samples if e.custom_data.get(BUG_START))


def episode_return(episode, prev_episode_chunks) -> float:
    """The whole episode's return: RLlib cuts episodes at sample() boundaries, and a chunk's
    ``get_return`` counts only its own rewards."""
    return float(episode.get_return() + sum(c.get_return() for c in prev_episode_chunks))


def runner_stats(env_runner) -> dict[str, Any]:
    """The stats an env runner gathered since they were last collected (created on first use)."""
    if not hasattr(env_runner, "_pifuzz_stats"):
        env_runner._pifuzz_stats = fresh_stats()
    return env_runner._pifuzz_stats


def fresh_stats() -> dict[str, Any]:
    return {"returns": [], "bug_starts": 0, "bug_start_steps": 0}


def sub_envs(env_runner) -> list[gym.Env]:
    """A runner's sub-envs (none for a local runner that does not sample)."""
    env = getattr(env_runner, "env", None)
    return [] if env is None else list(env.unwrapped.envs)


def broadcast_starts(
    algo, starts: list[StateRecord] | ray.ObjectRef, p_star: float, remote_ids: list[int] | None = None
) -> None:
    """Send the batch of C's states and p* to every sub-env of every runner (or of the runners ``remote_ids``).

    The batch is in the object store once (``starts`` may already be a reference
    to it); each runner fetches it from there.
    """
    batch = starts if isinstance(starts, ray.ObjectRef) else ray.put(starts)

    def send(env_runner) -> None:
        fetched = ray.get(batch)
        for e in sub_envs(env_runner):
            e.get_wrapper_attr("set_starts")(fetched, p_star)

    algo.env_runner_group.foreach_env_runner(send, remote_worker_ids=remote_ids, local_env_runner=remote_ids is None)


def collect_runner_stats(algo) -> tuple[list[float], int, int]:
    """Since the last call: ordinary-start returns (in completion order, runner by runner), bug starts, and
    env steps sampled in episodes that began at a state of C."""

    def take(env_runner) -> dict[str, Any]:
        stats = runner_stats(env_runner)
        env_runner._pifuzz_stats = fresh_stats()
        return stats

    parts = algo.env_runner_group.foreach_env_runner(take, local_env_runner=True)
    return (
        [r for p in parts for r in p["returns"]],
        sum(p["bug_starts"] for p in parts),
        sum(p["bug_start_steps"] for p in parts),
    )


class GuidedAlgorithmCallbacks(GuidedCallbacks):
    """``GuidedCallbacks`` plus the driver side: the replay buffer follows the seed; recreated runners get
    the last broadcast again."""

    def on_algorithm_init(self, *, algorithm, **kwargs):
        # RLlib's episode replay buffers (DQN) sample from np.random.default_rng(None), i.e. OS entropy.
        buffer = getattr(algorithm, "local_replay_buffer", None)
        if buffer is not None and hasattr(buffer, "rng"):
            buffer.rng = np.random.default_rng(algorithm.config.seed)

    def on_env_runners_recreated(self, *, algorithm, env_runner_group, env_runner_indices, is_evaluation, **kwargs):
        last = getattr(algorithm, "_pifuzz_broadcast", None)
        if last is not None and not is_evaluation:
            broadcast_starts(algorithm, *last, remote_ids=list(env_runner_indices))
