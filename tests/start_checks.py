"""A callback for the guided-training tests: checks every bug-state start against a fresh restore
and counts the env steps of those episodes step by step."""

from __future__ import annotations

import numpy as np

from pifuzz_rllib.core.multiset import canonical, state_key
from pifuzz_rllib.rllib.callbacks import BUG_START, GuidedAlgorithmCallbacks


class StartChecks(GuidedAlgorithmCallbacks):
    """Records, per bug-state start, the state's key and whether RLlib's first observation is the restored one."""

    def on_episode_start(self, *, episode, env_runner=None, env=None, env_index: int = 0, **kwargs) -> None:
        super().on_episode_start(episode=episode, env_runner=env_runner, env=env, env_index=env_index, **kwargs)
        if not hasattr(env_runner, "_start_checks"):
            env_runner._start_checks, env_runner._ordinary_starts = [], {}
        if not episode.custom_data.get(BUG_START):
            first = np.asarray(episode.get_observations(0))
            env_runner._ordinary_starts.setdefault(env_index, []).append(first.tobytes())
            return
        wrapper = env.envs[env_index]
        domain, state = wrapper.get_wrapper_attr("domain"), wrapper.get_wrapper_attr("start_state")
        expected = domain.restore(domain.make_env(), state)  # a fresh env: nothing shared with the runner's
        first = np.asarray(episode.get_observations(0))
        key = state_key(canonical(domain, [state])[0])
        env_runner._start_checks.append((key, bool(np.array_equal(first, expected))))

    def on_episode_step(self, *, episode, env_runner=None, **kwargs) -> None:
        # Counted step by step, apart from the chunk lengths GuidedCallbacks sums at each sample's end.
        if episode.custom_data.get(BUG_START):
            env_runner._bug_steps_seen = getattr(env_runner, "_bug_steps_seen", 0) + 1


def bug_steps_seen(algo) -> int:
    """Env steps taken in episodes from C so far, over all runners, as counted by ``on_episode_step``."""
    return sum(
        algo.env_runner_group.foreach_env_runner(lambda r: getattr(r, "_bug_steps_seen", 0), local_env_runner=True)
    )


def ordinary_starts(algo) -> list[dict[int, list[bytes]]]:
    """Per runner: the first observation of every ordinary-start episode so far, per sub-env, in order."""
    return algo.env_runner_group.foreach_env_runner(lambda r: getattr(r, "_ordinary_starts", {}), local_env_runner=True)


def start_checks(algo) -> list[tuple[str, bool]]:
    """(state key, first observation matched) of every bug-state start so far, over all runners."""
    parts = algo.env_runner_group.foreach_env_runner(lambda r: getattr(r, "_start_checks", []), local_env_runner=True)
    return [c for p in parts for c in p]
