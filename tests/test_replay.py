"""DQN's replay buffer survives a checkpoint: a resumed run's buffer holds what the saved one held, and samples as
it would have."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest
import ray

from pifuzz_rllib.core import domains
from pifuzz_rllib.core.config import load_config
from pifuzz_rllib.core.errors import PifuzzError
from pifuzz_rllib.core.fuzzer import fuzz
from pifuzz_rllib.io.pool import write_pool
from pifuzz_rllib.io.runs import ALGORITHM_IN_CHECKPOINT, latest_checkpoint, tensor_table
from pifuzz_rllib.rllib.policy import load_checkpoint, snapshot_arrays
from pifuzz_rllib.rllib.replay import COUNTERS, EPISODES, buffer_state, buffer_tables
from pifuzz_rllib.training import GuidedTraining

GOTO = {  # goto-object's DQN (uniform episode replay) in small batches, learning from the first iteration
    "train.iterations": 2,
    "train.test_frequency": 0.5,
    "train.checkpoint_every": 2,
    "train.env_runners": 0,
    "train.envs_per_env_runner": 2,
    "train.hyperparameters.train_batch_size_per_learner": 16,
    "train.hyperparameters.num_steps_sampled_before_learning_starts": 16,
    "oracle.runs": 2,
    "oracle.reset_episodes": 2,
    "oracle.workers": 1,
    "fuzz.pairs": 10,
}


def goto_run(tmp_path, resume=False):
    config = load_config("configs/goto-object.yaml", **GOTO)
    pool = tmp_path / "pool.parquet"
    if not resume:
        write_pool(pool, fuzz(config.domain.build(), config.fuzz, seed=0))
    return GuidedTraining(config, "standard", tmp_path / "run", None if resume else pool, resume=resume)


def sampled(buffer, draws=3):
    """``draws`` DQN-style batches (3-step returns) as arrays, consuming the buffer's RNG as DQN does."""
    out = []
    for _ in range(draws):
        for e in buffer.sample(num_items=16, n_step=3, gamma=0.9, sample_episodes=True):
            out += [e.get_observations(), e.get_actions(), e.get_rewards()]
    return out


def test_a_resumed_dqn_run_has_the_saved_replay_buffer_and_samples_as_it_would_have(tmp_path, ray_session):
    run = goto_run(tmp_path)
    try:
        run.train()  # a checkpoint after iteration 2
        saved = run.algo.local_replay_buffer.get_state()
        saved_draws = sampled(run.algo.local_replay_buffer)
    finally:
        run.stop()
    assert (latest_checkpoint(tmp_path / "run") / EPISODES).exists()
    # The checkpoint's DQN policy, from its typed rows, is the one in RLlib's Algorithm checkpoint.
    ckpt, env = latest_checkpoint(tmp_path / "run"), run.domain.make_env()
    typed = load_checkpoint(ckpt, env.observation_space, env.action_space)
    by_rllib = load_checkpoint(ckpt / ALGORITHM_IN_CHECKPOINT, env.observation_space, env.action_space, True)
    assert typed.algorithm == "DQN" and typed.spec == by_rllib.spec
    assert tensor_table(snapshot_arrays(typed)).equals(tensor_table(snapshot_arrays(by_rllib)))

    resumed = goto_run(tmp_path, resume=True)
    try:
        buffer = resumed.algo.local_replay_buffer
        state = buffer.get_state()
        resumed_draws = sampled(buffer)
    finally:
        resumed.stop()
    assert len(state["episodes"]) == len(saved["episodes"]) > 1
    assert state["_indices"] == saved["_indices"]  # the sampling index, in its order
    assert state["episode_id_to_index"] == saved["episode_id_to_index"]
    assert all(state[k] == saved[k] for k in COUNTERS)
    for got, want in zip(state["episodes"], saved["episodes"]):
        assert [got[k] for k in ("id_", "t_started", "t", "is_terminated", "is_truncated")] == [
            want[k] for k in ("id_", "t_started", "t", "is_terminated", "is_truncated")
        ]
        for name in ("observations", "actions", "rewards"):
            assert got[name]["lookback"] == want[name]["lookback"]
            np.testing.assert_array_equal(got[name]["data"], want[name]["data"])
            assert got[name]["data"].dtype == want[name]["data"].dtype
        assert got["extra_model_outputs"].keys() == want["extra_model_outputs"].keys()
    assert len(resumed_draws) == len(saved_draws) > 0  # the RNG went on from where it was
    for got, want in zip(resumed_draws, saved_draws):
        np.testing.assert_array_equal(got, want)

    replay = latest_checkpoint(tmp_path / "run") / EPISODES
    truncated = replay.read_bytes()[:5000]
    replay.write_bytes(truncated)
    with pytest.raises(PifuzzError, match="replay-episodes.parquet: not a readable Parquet file") as e:
        goto_run(tmp_path, resume=True)
    assert "\n" not in str(e.value)
    assert replay.read_bytes() == truncated  # left as it was
    assert cpus_freed(), "the failed resume kept its oracle worker"


def cpus_freed(timeout_s=30.0) -> bool:
    """Whether both CPUs come back within ``timeout_s`` (Ray returns a killed actor's CPU asynchronously)."""
    deadline = time.monotonic() + timeout_s
    while ray.available_resources().get("CPU") != 2:
        if time.monotonic() > deadline:
            return False
        time.sleep(0.2)
    return True


def one_episode_state():
    """An ``EpisodeReplayBuffer.get_state()`` of one 2-step episode with a lookback of 1 (a cut chunk)."""

    def buf(data, lookback=1):
        return {"data": np.asarray(data), "lookback": lookback, "finalized": True, "space": None}

    episode = {
        "id_": "e0",
        "t_started": 5,
        "t": 7,
        "is_terminated": True,
        "is_truncated": False,
        "observations": buf(np.arange(24, dtype=np.float32).reshape(4, 3, 2)),  # lookback, 2 steps, last
        "actions": buf([0, 2, 1]),
        "rewards": buf([0.0, 0.0, 0.75]),
        "extra_model_outputs": {"weights_seq_no": buf([3, 3, 4])},
    }
    return {
        "episodes": [episode],
        "episode_id_to_index": [("e0", 4)],
        "_indices": [(4, 1), (4, 0)],
        "_num_episodes_evicted": 4,
        "_num_timesteps": 2,
        "_num_timesteps_added": 40,
        "sampled_timesteps": 64,
    }


def test_the_replay_tables_give_back_the_buffer_state_they_were_made_of(tmp_path):
    state = one_episode_state()
    rng = np.random.default_rng(3).bit_generator.state
    episodes, indices = buffer_tables(state, rng, domains.get("goto-object"))
    back, back_rng = buffer_state(episodes, indices, (None, None), tmp_path / EPISODES)
    assert back_rng == rng
    assert [back[k] for k in ("episode_id_to_index", "_indices", *COUNTERS)] == [
        state[k] for k in ("episode_id_to_index", "_indices", *COUNTERS)
    ]
    got, want = back["episodes"][0], state["episodes"][0]
    assert [got[k] for k in ("id_", "t_started", "t", "is_terminated", "is_truncated")] == ["e0", 5, 7, True, False]
    for name in ("observations", "actions", "rewards"):
        assert got[name]["lookback"] == 1
        np.testing.assert_array_equal(got[name]["data"], want[name]["data"])
    assert got["observations"]["data"].shape == (4, 3, 2) and got["observations"]["data"].dtype == np.float32
    np.testing.assert_array_equal(got["extra_model_outputs"]["weights_seq_no"]["data"], [3, 3, 4])
    assert len(got["infos"]["data"]) == 4  # one (empty) info per observation, as RLlib keeps them


@pytest.mark.parametrize(
    "key, message", [("pifuzz.shapes", "header is incomplete"), ("pifuzz._num_timesteps", "header is incomplete")]
)
def test_a_replay_file_with_a_malformed_header_is_refused_in_one_line(tmp_path, key, message):
    episodes, indices = buffer_tables(one_episode_state(), {}, domains.get("goto-object"))
    meta = {k: v for k, v in episodes.schema.metadata.items() if k != key.encode()}
    with pytest.raises(PifuzzError, match=message) as e:
        buffer_state(episodes.replace_schema_metadata(meta), indices, (None, None), tmp_path / EPISODES)
    assert "\n" not in str(e.value)


def test_observations_that_do_not_divide_into_steps_are_refused(tmp_path):
    state = one_episode_state()
    episodes, indices = buffer_tables(state, {}, domains.get("goto-object"))
    shapes = json.loads(episodes.schema.metadata[b"pifuzz.shapes"]) | {"observations": [5]}  # 24 values, not k x 5
    meta = dict(episodes.schema.metadata) | {b"pifuzz.shapes": json.dumps(shapes).encode()}
    with pytest.raises(PifuzzError, match="observations of episode e0 does not divide into steps of shape"):
        buffer_state(episodes.replace_schema_metadata(meta), indices, (None, None), tmp_path / EPISODES)


def test_episodes_with_differing_extra_model_outputs_are_refused():
    state = one_episode_state()
    second = dict(state["episodes"][0], id_="e1", extra_model_outputs=None)
    state["episodes"].append(second)
    state["episode_id_to_index"].append(("e1", 5))
    with pytest.raises(PifuzzError, match="do not all hold the same extra model outputs"):
        buffer_tables(state, {}, domains.get("goto-object"))


def test_a_replay_file_missing_a_buffer_column_is_refused(tmp_path):
    episodes, indices = buffer_tables(one_episode_state(), {}, domains.get("goto-object"))
    with pytest.raises(PifuzzError, match="columns do not match the replay-buffer schema"):
        buffer_state(episodes.drop_columns(["rewards_lookback"]), indices, (None, None), tmp_path / EPISODES)
