"""The bug multiset C: exact multiplicities, a faithful sampler, typed files, a shared 0-CPU actor."""

from __future__ import annotations

import json
import uuid

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from pifuzz_rllib.core import domains
from pifuzz_rllib.core.errors import PifuzzError, WriteError
from pifuzz_rllib.core.multiset import BugMultiset
from pifuzz_rllib.distributed.bug_store import get_or_create_bug_store
from pifuzz_rllib.distributed.progress import gather
from pifuzz_rllib.io.bugs import bugs_from_table, bugs_table, read_bugs, write_bugs

DOMAIN = domains.get("goto-object")


@pytest.fixture(scope="module")
def states() -> list[dict]:
    """Ten distinct goto-object states, as snapshot gives them (numpy arrays)."""
    env = DOMAIN.make_env()
    out = []
    for i in range(10):
        env.reset(seed=i)
        out.append(DOMAIN.snapshot(env))
    return out


def tag(state: dict) -> str:
    """A cheap identity of one of the fixture's states: its RNG state differs per reset seed."""
    return state["rng"]["state"]


def multiset_with(states: list[dict], mults: list[int]) -> BugMultiset:
    c = BugMultiset(DOMAIN)
    for test in range(max(mults)):
        found = [(i, s) for i, (s, m) in enumerate(zip(states, mults)) if m > test]
        c.add([s for _, s in found], [i for i, _ in found], test)
    return c


def assert_one_line(err: pytest.ExceptionInfo, *fragments: str) -> None:
    msg = str(err.value)
    assert "\n" not in msg
    for f in fragments:
        assert f in msg, msg


# -- multiplicities ------------------------------------------------------------


def test_adding_a_state_again_raises_its_multiplicity(states):
    c = BugMultiset(DOMAIN)
    c.add([states[0], states[1]], [7, 8], test=0)
    c.add([states[0]], [9], test=1)
    c.add([states[0], states[2]], [3, 4], test=2)
    assert c.multiplicities() == [(7, 3), (8, 1), (4, 1)]
    assert (c.unique, c.total) == (3, 5)


def test_the_same_state_twice_in_one_call_counts_twice(states):
    c = BugMultiset(DOMAIN)
    c.add([states[0], states[0]], [1, 2], test=0)
    assert c.multiplicities() == [(1, 2)]
    assert (c.unique, c.total) == (1, 2)


def test_numpy_and_arrow_roundtripped_records_are_the_same_state(states):
    roundtripped = pa.array([states[3]], type=DOMAIN.state_type).to_pylist()[0]
    assert isinstance(roundtripped["grid"], list) and isinstance(states[3]["grid"], np.ndarray)
    c = BugMultiset(DOMAIN)
    c.add([states[3]], [0], test=0)
    c.add([roundtripped], [1], test=1)
    assert (c.unique, c.total) == (1, 2)


def test_an_empty_multiset_has_no_entries():
    c = BugMultiset(DOMAIN)
    assert (c.unique, c.total, c.multiplicities()) == (0, 0, [])


# -- the sampler -----------------------------------------------------------------


def test_sample_frequencies_match_multiplicities(states):
    mults = np.array([1, 2, 3, 10])
    c = multiset_with(states[:4], list(mults))
    n = 64_000
    drawn = [tag(s) for s in c.sample(n, seed=123)]
    counts = np.array([drawn.count(tag(s)) for s in states[:4]])
    assert counts.sum() == n  # nothing outside C is drawn
    p = mults / mults.sum()
    se = np.sqrt(p * (1 - p) / n)
    assert np.all(np.abs(counts / n - p) < 5 * se), (counts / n, p)
    chi2 = np.sum((counts - n * p) ** 2 / (n * p))
    assert chi2 < 21.1, chi2  # critical value of chi-square, df=3, p=1e-4


def test_a_state_of_multiplicity_one_among_heavy_ones_is_still_drawn(states):
    # heavy entries first, the light one last: a sampler stuck on entry 0 fails here
    c = multiset_with(states, [20] * 9 + [1])
    drawn = {tag(s) for s in c.sample(5_000, seed=0)}  # expect ~27 draws of the last entry
    assert drawn == {tag(s) for s in states}


def test_the_same_seed_gives_the_same_draw_and_another_seed_another(states):
    c = multiset_with(states[:5], [1, 2, 3, 4, 5])
    a, b, other = ([tag(s) for s in c.sample(50, seed=s)] for s in (1, 1, 2))
    assert a == b
    assert a != other


def test_sampled_records_restore_the_env(states):
    c = multiset_with(states[:1], [1])
    (s,) = c.sample(1, seed=0)
    assert np.array_equal(DOMAIN.restore(DOMAIN.make_env(), s), DOMAIN.restore(DOMAIN.make_env(), states[0]))


def test_sampling_an_empty_multiset_raises():
    with pytest.raises(ValueError, match="empty bug multiset"):
        BugMultiset(DOMAIN).sample(1, seed=0)


# -- files -------------------------------------------------------------------


@pytest.fixture()
def saved(states, tmp_path):
    c = BugMultiset(DOMAIN)
    c.add(states[:3], [5, 6, 7], test=0)
    c.add(states[1:2] * 2 + states[3:4], [1, 2, 8], test=4)
    path = tmp_path / "bugs.parquet"
    write_bugs(path, c)
    return c, path


def test_save_and_load_keep_entries_and_draws(saved):
    c, path = saved
    back = read_bugs(path, DOMAIN)
    assert back.multiplicities() == c.multiplicities() == [(5, 1), (6, 3), (7, 1), (8, 1)]
    assert bugs_table(back).column("first_test").to_pylist() == [0, 0, 0, 4]
    assert bugs_table(back).equals(bugs_table(c))
    assert back.sample(40, seed=9) == c.sample(40, seed=9)


def test_a_multiset_file_is_readable_with_pyarrow_alone(saved):
    _, path = saved
    table = pq.read_table(path)
    meta = {k.decode(): v.decode() for k, v in table.schema.metadata.items() if k.startswith(b"pifuzz.")}
    assert meta["pifuzz.schema_version"] == "1" and meta["pifuzz.kind"] == "bug-multiset"
    assert meta["pifuzz.domain"] == "goto-object"
    assert json.loads(meta["pifuzz.domain_options"]) == DOMAIN.options()
    assert table.column("multiplicity").type == pa.int64()
    row = table.slice(1, 1).to_pylist()[0]
    assert set(row) == {"state", "multiplicity", "pair_id", "first_test"}
    assert (row["multiplicity"], row["pair_id"], row["first_test"]) == (3, 6, 0)
    assert isinstance(row["state"]["grid"], list)


def test_loading_for_another_domain_options_raises(saved):
    _, path = saved
    with pytest.raises(PifuzzError) as err:
        read_bugs(path, domains.get("goto-object", size=8))
    assert_one_line(err, str(path), "options")


def test_loading_another_schema_version_raises(saved):
    c, path = saved
    table = bugs_table(c)
    meta = {**table.schema.metadata, b"pifuzz.schema_version": b"2"}
    pq.write_table(table.replace_schema_metadata(meta), path)
    with pytest.raises(PifuzzError) as err:
        read_bugs(path, DOMAIN)
    assert_one_line(err, str(path), "schema version 2")


def test_loading_another_kind_of_file_raises(saved):
    c, path = saved
    table = bugs_table(c)
    pq.write_table(table.replace_schema_metadata({**table.schema.metadata, b"pifuzz.kind": b"pool"}), path)
    with pytest.raises(PifuzzError) as err:
        read_bugs(path, DOMAIN)
    assert_one_line(err, str(path), "not a bug-multiset file")


@pytest.mark.parametrize("damage", ["truncated", "garbage", "missing"])
def test_loading_a_bad_file_raises_one_line(saved, damage):
    _, path = saved
    data = path.read_bytes()
    if damage == "truncated":
        path.write_bytes(data[: len(data) // 2])
    elif damage == "garbage":
        path.write_bytes(b"not parquet at all" * 10)
    else:
        path.unlink()
    with pytest.raises(PifuzzError) as err:
        read_bugs(path, DOMAIN)
    assert_one_line(err, str(path))


def test_a_failed_save_keeps_the_old_file(saved, states, monkeypatch):
    c, path = saved
    before = path.read_bytes()
    monkeypatch.setattr(pq, "write_table", lambda *a, **k: (_ for _ in ()).throw(OSError("disk full")))
    with pytest.raises(WriteError) as err:  # one line naming the file; the OSError is its cause
        write_bugs(path, c)
    assert_one_line(err, f"{path}: cannot write: disk full")
    assert isinstance(err.value.__cause__, OSError)
    assert path.read_bytes() == before
    assert [p.name for p in path.parent.iterdir()] == [path.name]


# -- the Ray actor -------------------------------------------------------------------


@pytest.fixture()
def store_name(ray_session):
    name = f"bugs-{uuid.uuid4().hex[:8]}"
    yield name
    ray_session.kill(ray_session.get_actor(name))


def test_two_handles_of_a_named_store_share_one_multiset(ray_session, store_name, states):
    a = get_or_create_bug_store(store_name, DOMAIN)
    b = get_or_create_bug_store(store_name, DOMAIN)
    assert ray_session.get(a.add.remote(states[:2], [0, 1], 0)) == (2, 2)
    assert ray_session.get(b.add.remote(states[:1], [3], 1)) == (2, 3)
    assert ray_session.get(a.counts.remote()) == ray_session.get(b.counts.remote()) == (2, 3)
    local = multiset_with(states[:2], [2, 1])
    assert [tag(s) for s in ray_session.get(a.sample.remote(30, 4))] == [tag(s) for s in local.sample(30, 4)]


def test_a_store_hands_c_over_as_a_table_and_takes_one_back(ray_session, store_name, states):
    store = get_or_create_bug_store(store_name, DOMAIN)
    ray_session.get(store.add.remote(states[:3], [0, 1, 2], 0))
    table = ray_session.get(store.table.remote())
    assert bugs_from_table(DOMAIN, table).multiplicities() == [(0, 1), (1, 1), (2, 1)]
    ray_session.get(store.add.remote(states[3:4], [3], 1))
    assert ray_session.get(store.replace.remote(table)) == (3, 3)
    with pytest.raises(PifuzzError) as err:
        gather([store.replace.remote(table.drop_columns(["pair_id"]))])
    assert_one_line(err, "columns do not match")


def test_a_store_of_another_domain_is_refused(ray_session, store_name):
    get_or_create_bug_store(store_name, DOMAIN)
    with pytest.raises(PifuzzError, match=store_name):
        get_or_create_bug_store(store_name, domains.get("goto-object", size=8))


def test_a_store_needs_no_cpu(ray_session, store_name):
    # both CPUs held by a placement group, as a training trial holds them
    pg = ray_session.util.placement_group([{"CPU": 2}])
    ray_session.get(pg.ready(), timeout=60)
    try:
        store = get_or_create_bug_store(store_name, DOMAIN)
        assert ray_session.get(store.counts.remote(), timeout=60) == (0, 0)
    finally:
        ray_session.util.remove_placement_group(pg)
