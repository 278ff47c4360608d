"""An env runner's sub-envs stepped in one call, on a domain's batched simulator (``Domain.batch``).

RLlib builds its vector env with ``gym.make_vec``; with ``gym_env_vectorize_mode="vector_entry_point"`` it calls
the registered env creator with ``num_envs`` set and takes the vector env the creator returns (RLlib's own seam;
``algo_config.register_training_env``). ``BatchVectorEnv`` is that vector env: gymnasium's ``VectorEnv``
protocol with ``NEXT_STEP`` autoreset (what RLlib expects, as ``SyncVectorEnv`` does it), whose ``step`` steps
every live sub-env with one simulator call.

Sub-env k behaves as the k-th ``BugStartWrapper`` of a ``SyncVectorEnv`` would: its ``Starts`` (in ``envs``,
where ``GuidedCallbacks`` finds them) get the same seeds ([run seed, worker index, k]) and decide each start
the same way, so a run gives the same episodes with either simulator.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector.utils import batch_space

from pifuzz_rllib.core.domains.base import BatchEnvs, Domain
from pifuzz_rllib.rllib.callbacks import Starts


class BatchVectorEnv(gym.vector.VectorEnv):
    """``num_envs`` sub-envs of ``domain`` on one batched simulator, with bug-state starts."""

    metadata = {"autoreset_mode": gym.vector.AutoresetMode.NEXT_STEP}

    def __init__(self, domain: Domain, sim: BatchEnvs, seed: int, worker_index: int = 0):
        self.domain, self.sim, self.seed = domain, sim, seed
        self.num_envs = sim.size
        self.single_observation_space, self.single_action_space = sim.observation_space, sim.action_space
        self.observation_space = batch_space(sim.observation_space, self.num_envs)
        self.action_space = batch_space(sim.action_space, self.num_envs)
        self.envs = [Starts(domain, [seed, worker_index, k]) for k in range(self.num_envs)]
        self._autoreset = np.zeros(self.num_envs, dtype=bool)

    def set_worker_index(self, worker_index: int) -> None:
        """Seed the sub-envs' starts as the runner ``worker_index``'s (RLlib's creator context lacks it here)."""
        for k, starts in enumerate(self.envs):
            starts.streams([self.seed, worker_index, k])

    def _start(self, k: int, seed: int | None) -> np.ndarray:
        state, start_seed = self.envs[k].next_start(seed)
        if state is None:
            return self.sim.reset(k, start_seed)
        return self.sim.restore(k, state, seed=start_seed)

    def reset(self, *, seed: int | list[int] | None = None, options: dict | None = None):
        """Start every sub-env; an int ``seed`` seeds sub-env k with ``seed + k``, as ``SyncVectorEnv`` does."""
        if seed is None or isinstance(seed, int):
            seeds = [None if seed is None else seed + k for k in range(self.num_envs)]
        else:
            seeds = list(seed)
        obs = np.stack([self._start(k, s) for k, s in enumerate(seeds)])
        self._autoreset[:] = False
        return obs, {}

    def step(self, actions: Any):
        """Step the live sub-envs in one call; a sub-env that ended at the previous step starts its next episode
        instead (reward 0, not done), ignoring its action."""
        actions = np.asarray(actions)
        n = self.num_envs
        obs = np.zeros((n, *self.single_observation_space.shape), dtype=self.single_observation_space.dtype)
        rewards = np.zeros(n)
        terminated, truncated = np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)
        live = np.flatnonzero(~self._autoreset)
        if len(live):
            obs[live], rewards[live], terminated[live], truncated[live] = self.sim.step(live, actions[live])
        for k in np.flatnonzero(self._autoreset):
            obs[k] = self._start(int(k), None)
        self._autoreset = terminated | truncated
        return obs, rewards, terminated, truncated, {}
