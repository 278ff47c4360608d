"""π-fuzz on Ray workers: shards are independent fuzzer runs, merged deterministically."""

from __future__ import annotations

from pathlib import Path

import pyarrow as pa
import pytest

from pifuzz_rllib.cli import main
from pifuzz_rllib.core import domains
from pifuzz_rllib.core.config import FuzzConfig
from pifuzz_rllib.core.errors import PifuzzError
from pifuzz_rllib.core.fuzzer import fuzz
from pifuzz_rllib.distributed.fuzz_workers import fuzz_on_workers, shard_seeds, shard_sizes
from pifuzz_rllib.io.pool import read_pool, to_table

SETTINGS = FuzzConfig(pairs=21, ct=1.0, fmb=10)
CONFIGS = Path(__file__).resolve().parent.parent / "configs"


@pytest.fixture(scope="module")
def goto():
    return domains.get("goto-object")


def data(pool):
    return to_table(pool).replace_schema_metadata(None)


def test_shards_add_up_to_the_pool_size():
    assert shard_sizes(21, 2) == [11, 10]
    assert shard_sizes(4, 4) == [1, 1, 1, 1]
    assert len(set(shard_seeds(0, 3))) == 3


def test_one_worker_gives_exactly_the_local_pool(ray_session, goto):
    assert data(fuzz_on_workers(goto, SETTINGS, seed=1, workers=1)).equals(data(fuzz(goto, SETTINGS, seed=1)))


def test_two_workers_merge_their_shards_in_order(ray_session, goto):
    pool = fuzz_on_workers(goto, SETTINGS, seed=1, workers=2)
    seeds = shard_seeds(1, 2)
    first = fuzz(goto, SETTINGS.model_copy(update={"pairs": 11}), seed=seeds[0])
    second = fuzz(goto, SETTINGS.model_copy(update={"pairs": 10}), seed=seeds[1])
    assert len(pool) == 21
    assert pa.array(pool.s, type=goto.state_type).equals(pa.array(first.s + second.s, type=goto.state_type))
    iterations = [p.fuzz["counters"]["iterations"] for p in (pool, first, second)]
    assert iterations[0] == iterations[1] + iterations[2]


def test_the_same_seed_and_workers_give_an_identical_pool(ray_session, goto):
    assert data(fuzz_on_workers(goto, SETTINGS, 2, 2)).equals(data(fuzz_on_workers(goto, SETTINGS, 2, 2)))


def test_a_shard_error_reaches_the_user_as_one_line(ray_session, goto):
    hopeless = FuzzConfig(pairs=4, ct=1e9, fmb=10, stall_iterations=5)
    with pytest.raises(PifuzzError, match=r"^fuzzer found 0 of 2 pairs"):
        fuzz_on_workers(goto, hopeless, seed=0, workers=2)


def test_the_cli_fuzzes_on_ray_workers(ray_session, tmp_path):
    out = tmp_path / "pool.parquet"
    args = [
        "fuzz",
        "--config",
        str(CONFIGS / "goto-object.yaml"),
        "--pairs",
        "9",
        "--workers",
        "2",
        "--out",
        str(out),
        "--quiet",
    ]
    assert main(args) == 0
    pool = read_pool(out)
    assert len(pool) == 9 and pool.fuzz["workers"] == 2
