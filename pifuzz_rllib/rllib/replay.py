"""DQN's replay buffer in a checkpoint, as typed Parquet.

RLlib's new API stack leaves the replay buffer out of ``Algorithm.save_to_path``
(its ``store_buffer_in_checkpoints`` acts on the old stack only, and pickles), so a
resumed DQN run would start from an empty buffer. Here the state RLlib's
``EpisodeReplayBuffer.get_state()`` returns is written as two tables:

- ``replay-episodes.parquet``: one row per stored episode; each of its buffers
  (observations, actions, rewards, every extra model output) as a flat list column
  plus its lookback, with the per-step shapes in the header;
- ``replay-indices.parquet``: the sampling index ``(episode, t)`` in its order.

The header also holds the buffer's counters and its sampling RNG's state, so the
restored buffer samples exactly what the saved one would have. Infos and custom
data are not kept: DQN does not learn from them. Spaces come from the running
algorithm, not the file (RLlib's space format unpickles).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow as pa
from ray.rllib.env import INPUT_ENV_SINGLE_SPACES
from ray.rllib.utils.replay_buffers.episode_replay_buffer import EpisodeReplayBuffer
from ray.rllib.utils.serialization import gym_space_to_dict

from pifuzz_rllib.core.domains.base import Domain
from pifuzz_rllib.core.errors import PifuzzError
from pifuzz_rllib.io.files import check_domain, header, pifuzz_metadata, read_header, read_parquet, write_parquet

KIND, INDEX_KIND, SCHEMA_VERSION = "replay-buffer", "replay-indices", 1
EPISODES, INDICES = "replay-episodes.parquet", "replay-indices.parquet"
BUFFERS = ("observations", "actions", "rewards")
EXTRA = "extra."  # column prefix of the extra model outputs
COUNTERS = ("_num_episodes_evicted", "_num_timesteps", "_num_timesteps_added", "sampled_timesteps")
INDEX_SCHEMA = pa.schema([("episode", pa.int64()), ("t", pa.int64())])
EPISODE_SCHEMA = pa.schema(
    [
        ("id", pa.string()),
        ("index", pa.int64()),
        ("t_started", pa.int64()),
        ("t", pa.int64()),
        ("terminated", pa.bool_()),
        ("truncated", pa.bool_()),
    ]
)  # then the buffers' columns


def _buffers(episode: dict) -> dict[str, dict]:
    """An episode state's lookback buffers by column name."""
    extra = episode["extra_model_outputs"] or {}
    return {**{name: episode[name] for name in BUFFERS}, **{EXTRA + k: v for k, v in extra.items()}}


def buffer_tables(state: dict, rng_state: dict, domain: Domain) -> tuple[pa.Table, pa.Table]:
    """``EpisodeReplayBuffer.get_state()`` and its RNG's ``bit_generator.state`` as (episodes, indices).

    Raises ``PifuzzError`` if a buffer does not hold one array (a dict or tuple space)."""
    index_of = dict(state["episode_id_to_index"])
    columns: dict[str, list] = {name: [] for name in EPISODE_SCHEMA.names}
    shapes: dict[str, list[int]] = {}
    for episode in state["episodes"]:
        columns["id"].append(episode["id_"])
        columns["index"].append(index_of[episode["id_"]])
        columns["t_started"].append(episode["t_started"])
        columns["t"].append(episode["t"])
        columns["terminated"].append(bool(episode["is_terminated"]))
        columns["truncated"].append(bool(episode["is_truncated"]))
        for name, buf in _buffers(episode).items():
            data = buf["data"]
            if not isinstance(data, np.ndarray):
                raise PifuzzError(
                    f"checkpoint: the replay buffer's {name} are a {type(data).__name__}, not one "
                    "array; only Box and Discrete spaces are saved"
                )
            shapes.setdefault(name, list(data.shape[1:]))
            columns.setdefault(name, []).append(data.reshape(-1))
            columns.setdefault(name + "_lookback", []).append(buf["lookback"])
    if any(len(v) != len(columns["id"]) for v in columns.values()):
        raise PifuzzError("checkpoint: the replay buffer's episodes do not all hold the same extra model outputs")
    meta = {k: str(state[k]) for k in COUNTERS} | {"rng": json.dumps(rng_state), "shapes": json.dumps(shapes)}
    buffers = {k: pa.array(v) for k, v in columns.items() if k not in EPISODE_SCHEMA.names}
    fixed = pa.table({k: columns[k] for k in EPISODE_SCHEMA.names}, schema=EPISODE_SCHEMA)
    episodes = pa.Table.from_arrays(fixed.columns + list(buffers.values()), names=fixed.column_names + list(buffers))
    episodes = episodes.replace_schema_metadata(header(KIND, SCHEMA_VERSION, domain, **meta))
    index = np.asarray(state["_indices"], dtype=np.int64).reshape(-1, 2)
    indices = pa.table(
        {"episode": index[:, 0], "t": index[:, 1]},
        schema=INDEX_SCHEMA.with_metadata(header(INDEX_KIND, SCHEMA_VERSION, domain)),
    )
    return episodes, indices


def _space(space) -> dict | None:
    """RLlib's serialized form of a space (``from_state`` reads it back)."""
    return gym_space_to_dict(space) if space is not None else None


def _lookback_buffer(data: np.ndarray, lookback: int, space) -> dict:
    return {"data": data, "lookback": lookback, "finalized": True, "space": _space(space)}


def buffer_state(episodes: pa.Table, indices: pa.Table, spaces: tuple, path: Path) -> tuple[dict, dict]:
    """The inverse of ``buffer_tables``: (the state for ``EpisodeReplayBuffer.set_state``, the RNG state).

    ``spaces``: the env's single (observation, action) spaces. ``path`` names the file in errors."""
    meta = pifuzz_metadata(episodes.schema)
    try:
        shapes = json.loads(meta["shapes"])
        rng_state = json.loads(meta["rng"])
        counters = {k: int(meta[k]) for k in COUNTERS}
    except (KeyError, ValueError) as e:
        raise PifuzzError(f"{path}: the replay buffer header is incomplete or malformed ({e})") from None
    found = {f.name: f.type for f in episodes.schema}
    wanted = {f.name: f.type for f in EPISODE_SCHEMA} | {name + "_lookback": pa.int64() for name in shapes}
    if (
        found.keys() != wanted.keys() | shapes.keys()
        or any(found[k] != t for k, t in wanted.items())
        or not all(pa.types.is_list(found[name]) for name in shapes)
    ):
        raise PifuzzError(f"{path}: columns do not match the {KIND} schema")
    obs_space, action_space = spaces
    space_of = {"observations": obs_space, "actions": action_space}
    rows = episodes.select([c for c in episodes.column_names if c not in shapes]).to_pydict()
    data = {name: episodes.column(name).combine_chunks() for name in shapes}  # typed: float32 stays float32
    states = []
    for i, id_ in enumerate(rows["id"]):
        buffers = {}
        for name, shape in shapes.items():
            flat = data[name][i].values.to_numpy(zero_copy_only=False)
            size = int(np.prod(shape))
            if flat.size % max(size, 1):
                raise PifuzzError(f"{path}: {name} of episode {id_} does not divide into steps of shape {shape}")
            buffers[name] = _lookback_buffer(flat.reshape(-1, *shape), rows[name + "_lookback"][i], space_of.get(name))
        n_obs, lookback = len(buffers["observations"]["data"]), buffers["observations"]["lookback"]
        states.append(
            {
                "id_": id_,
                "agent_id": None,
                "module_id": None,
                "multi_agent_episode_id": None,
                **{name: buffers[name] for name in BUFFERS},
                "infos": {"data": [{} for _ in range(n_obs)], "lookback": lookback, "finalized": False, "space": None},
                "extra_model_outputs": {k[len(EXTRA) :]: v for k, v in buffers.items() if k.startswith(EXTRA)} or None,
                "is_terminated": rows["terminated"][i],
                "is_truncated": rows["truncated"][i],
                "t_started": rows["t_started"][i],
                "t": rows["t"][i],
                "_observation_space": _space(obs_space),
                "_action_space": _space(action_space),
                "_start_time": None,
                "_last_step_time": None,
                "custom_data": {},
            }
        )
    index = indices.to_pydict()
    state = {
        "episodes": states,
        "episode_id_to_index": list(zip(rows["id"], rows["index"])),
        "_indices": list(zip(index["episode"], index["t"])),
        **counters,
    }
    return state, rng_state


def _read(path: Path, kind: str, domain: Domain, schema: pa.Schema | None = None) -> pa.Table:
    check_domain(path, read_header(path, kind, SCHEMA_VERSION), domain)
    return read_parquet(path, schema)


def _saved_buffer(algo):
    """The algorithm's replay buffer if this module can save it (RLlib's uniform ``EpisodeReplayBuffer``)."""
    buffer = getattr(algo, "local_replay_buffer", None)
    return buffer if type(buffer) is EpisodeReplayBuffer else None


def save_replay(algo, folder: Path, domain: Domain) -> bool:
    """Write the algorithm's replay buffer into ``folder``; False if it has none this module saves."""
    buffer = _saved_buffer(algo)
    if buffer is None:
        return False
    episodes, indices = buffer_tables(buffer.get_state(), buffer.rng.bit_generator.state, domain)
    write_parquet(folder / EPISODES, episodes)
    write_parquet(folder / INDICES, indices)
    return True


def restore_replay(algo, folder: Path, domain: Domain) -> bool:
    """Refill the algorithm's (empty) replay buffer from ``folder``; False if there is nothing to restore."""
    buffer = _saved_buffer(algo)
    if buffer is None or not (folder / EPISODES).exists():
        return False
    episodes = _read(folder / EPISODES, KIND, domain)  # its columns depend on the buffers: checked in buffer_state
    indices = _read(folder / INDICES, INDEX_KIND, domain, INDEX_SCHEMA)
    state, rng_state = buffer_state(
        episodes, indices, algo.env_runner_group.get_spaces()[INPUT_ENV_SINGLE_SPACES], folder / EPISODES
    )
    buffer.set_state(state)
    try:
        buffer.rng.bit_generator.state = rng_state
    except (TypeError, ValueError, KeyError) as e:
        raise PifuzzError(f"{folder / EPISODES}: the replay buffer's RNG state is malformed ({e})") from None
    return True
