"""π-fuzz on Ray workers: independent searches, taken into D round by round in a fixed order."""

from __future__ import annotations

from pathlib import Path

import pyarrow as pa
import pytest

from pifuzz_rllib.cli import main
from pifuzz_rllib.core import domains
from pifuzz_rllib.core.config import FuzzConfig
from pifuzz_rllib.core.fuzzer import ROUND, FuzzStalled, Search, fuzz
from pifuzz_rllib.distributed.fuzz_workers import fuzz_on_workers, worker_seeds
from pifuzz_rllib.io.pool import read_pool, to_table

SETTINGS = FuzzConfig(pairs=30, ct=2.0, fmb=10)  # about 15 pairs a round of ROUND candidates
CONFIGS = Path(__file__).resolve().parent.parent / "configs"


@pytest.fixture(scope="module")
def goto():
    return domains.get("goto-object")


def data(pool):
    return to_table(pool).replace_schema_metadata(None)


def test_every_worker_searches_from_its_own_seed():
    assert len(set(worker_seeds(0, 3))) == 3 and worker_seeds(5, 1) == [5]


def test_one_worker_gives_exactly_the_local_pool(ray_session, goto):
    assert data(fuzz_on_workers(goto, SETTINGS, seed=1, workers=1)).equals(data(fuzz(goto, SETTINGS, seed=1)))


def test_two_workers_are_taken_round_by_round_in_worker_order(ray_session, goto):
    pool = fuzz_on_workers(goto, SETTINGS, seed=1, workers=2)
    searches = [Search(goto, SETTINGS, s) for s in worker_seeds(1, 2)]
    rounds = []  # (worker, pairs of its round), in the order they are taken
    while sum(len(found) for _, found in rounds) < SETTINGS.pairs:
        rounds += [(k, search.run(ROUND)) for k, search in enumerate(searches)]
    expected = [f.s for _, found in rounds for f in found][: SETTINGS.pairs]
    assert len(pool) == SETTINGS.pairs and pool.fuzz["worker_seeds"] == worker_seeds(1, 2)
    assert pa.array(pool.s, type=goto.state_type).equals(pa.array(expected, type=goto.state_type))
    assert len(rounds[0][1]) < SETTINGS.pairs  # worker 1's pairs are in D too


def test_the_same_seed_and_workers_give_an_identical_pool(ray_session, goto):
    a, b = fuzz_on_workers(goto, SETTINGS, 2, 2), fuzz_on_workers(goto, SETTINGS, 2, 2)
    assert data(a).equals(data(b)) and a.fuzz == b.fuzz


def test_every_worker_searches_until_the_pool_is_full(ray_session, goto):
    # A worker whose search finds pairs slowly does not search alone while the others wait: each worker's
    # candidates taken into D are within one round of every other's.
    slow = SETTINGS.model_copy(update={"pairs": 40, "ct": 3.0})  # a few pairs a round
    pool = fuzz_on_workers(goto, slow, seed=3, workers=2)
    tried = pool.fuzz["worker_candidates"]
    assert len(pool) == 40 and min(tried) >= 2 * ROUND and max(tried) - min(tried) <= ROUND
    assert sum(tried) == pool.fuzz["counters"]["iterations"]


def test_a_stalled_fuzz_on_workers_ends_in_one_line(ray_session, goto):
    hopeless = FuzzConfig(pairs=4, ct=1e9, fmb=10, stall_iterations=5)
    with pytest.raises(FuzzStalled, match=r"^fuzzer found 0 of 4 pairs, then none in 100 candidates"):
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
