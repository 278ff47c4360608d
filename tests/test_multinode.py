"""Oracle workers on their own node of a real multi-node Ray: `ray start` nodes on 127.0.0.1, one offering
{"oracle": K} and the head not, driven through `pifuzz --address` as a subprocess (the suite's own Ray is
in-process and single-node). The cluster runs with token authentication, as deploy/ sets it up."""

from __future__ import annotations

import json
import os
import secrets
import select
import subprocess
import sys
import time
from pathlib import Path

import cluster_policies
import pyarrow.parquet as pq
import pytest

from pifuzz_rllib.core.config import load_config, to_yaml
from pifuzz_rllib.core.fuzzer import fuzz
from pifuzz_rllib.core.oracle import LockstepRunner
from pifuzz_rllib.distributed.loopback import RAY, LoopbackCluster
from pifuzz_rllib.io.pool import read_pool, write_pool
from pifuzz_rllib.rllib.policy import resolve

POLICIES = Path(cluster_policies.__file__)
# A lost node is noticed after a few missed health checks (Ray's defaults take about 15 s).
FAST_HEALTH_CHECK = {"health_check_period_ms": 1000, "health_check_failure_threshold": 2}
PAIRS = 24
ORACLE = {"oracle.resources": {"oracle": 1}, "oracle.num_cpus": 0, "oracle.runs": 2, "oracle.batch": 8}
# slow_turn on a third of D: one round of 16 lockstep episodes, about 140 calls of 0.1 s.
SLOW = {**ORACLE, "oracle.batch": 16, "oracle.reset_episodes": 0}


@pytest.fixture(scope="module")
def auth(tmp_path_factory) -> dict[str, str]:
    """Token authentication with a token of the tests' own (the machine's ~/.ray is left alone)."""
    token = tmp_path_factory.mktemp("auth") / "auth_token"
    token.write_text(secrets.token_hex(32))
    token.chmod(0o600)
    return {"RAY_AUTH_MODE": "token", "RAY_AUTH_TOKEN_PATH": str(token)}


@pytest.fixture(scope="module")
def cluster(auth):
    """The head: 2 CPUs for the driver, learner and env runners, no oracle resource."""
    c = LoopbackCluster(env=auth)
    try:
        c.start_head(num_cpus=2, system_config=json.dumps(FAST_HEALTH_CHECK))
        yield c
    finally:
        c.stop(grace=2)


@pytest.fixture(scope="module")
def oracle_node(cluster):
    """A node offering {"oracle": 2} and no CPU, so only oracle workers land on it."""
    return cluster.add_node(num_cpus=0, resources={"oracle": 2})


@pytest.fixture(scope="module")
def pool_path(tmp_path_factory) -> Path:
    config = load_config("dynamic-obstacles", **{"fuzz.pairs": PAIRS})
    path = tmp_path_factory.mktemp("pool") / "pool.parquet"
    write_pool(path, fuzz(config.domain.build(), config.fuzz, seed=0))
    return path


def write_config(folder: Path, **overrides) -> Path:
    path = folder / "config.yaml"
    path.write_text(to_yaml(load_config("dynamic-obstacles", **overrides)))
    return path


def pifuzz(cluster, auth, *args, timeout=300) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "pifuzz_rllib.cli", *args, "--address", cluster.address]
    return subprocess.run(cmd, env={**os.environ, **auth}, capture_output=True, text=True, timeout=timeout)


def ray_list(cluster, auth, kind: str) -> list[dict]:
    """``ray list KIND`` of the cluster (the State API, through the CLI: this process stays out of it)."""
    cmd = [RAY, "list", kind, "--address", cluster.address, "--format", "json", "--detail", "--limit", "1000"]
    out = subprocess.run(cmd, env={**os.environ, **auth}, capture_output=True, text=True, check=True).stdout
    return json.loads(out) if out.strip().startswith("[") else []


def node_ids(cluster, auth, resource: str | None = None, alive: bool = True) -> set[str]:
    """The nodes that offer ``resource`` (None: the head)."""
    return {
        n["node_id"]
        for n in ray_list(cluster, auth, "nodes")
        if (n["state"] == "ALIVE") == alive
        and (n["is_head_node"] if resource is None else resource in n["resources_total"])
    }


def test_an_oracle_node_that_never_started_is_an_error_after_the_timeout(cluster, auth, pool_path, tmp_path):
    assert not node_ids(cluster, auth, "oracle")  # runs before the oracle node fixture
    config = write_config(tmp_path, **ORACLE, **{"oracle.workers": 2, "oracle.start_timeout": 5})
    start = time.monotonic()
    done = pifuzz(
        cluster,
        auth,
        "test",
        "--pool",
        str(pool_path),
        "--policy",
        f"{POLICIES}:turn",
        "--config",
        str(config),
        "--out",
        str(tmp_path / "r.parquet"),
        "--quiet",
    )
    assert done.returncode == 2, done.stderr
    last = done.stderr.strip().splitlines()[-1]
    assert last == (
        "pifuzz: error: only 0 of 2 oracle workers started in 5 s: each needs 0.0 CPU and {'oracle': 1.0}; "
        "the cluster has {'CPU': 2.0}"
    )
    assert "Traceback" not in done.stderr
    assert time.monotonic() - start < 90


def test_pifuzz_test_places_every_oracle_worker_on_the_oracle_node(cluster, auth, oracle_node, pool_path, tmp_path):
    config = write_config(tmp_path, **ORACLE, **{"oracle.workers": 2, "oracle.reset_episodes": 2})
    out = tmp_path / "results.parquet"
    done = pifuzz(
        cluster,
        auth,
        "test",
        "--pool",
        str(pool_path),
        "--policy",
        f"{POLICIES}:turn",
        "--config",
        str(config),
        "--out",
        str(out),
        "--quiet",
    )
    assert done.returncode == 0, done.stderr
    info = json.loads(pq.read_schema(out).metadata[b"pifuzz.test"])
    [oracle] = node_ids(cluster, auth, "oracle")
    assert info["workers"] == 2 and info["worker_nodes"] == [oracle, oracle] and info["shards_moved"] == 0
    assert pq.read_table(out).num_rows == PAIRS


def test_pifuzz_train_keeps_the_learner_and_runners_off_the_oracle_node(
    cluster, auth, oracle_node, pool_path, tmp_path
):
    small = {
        "train.iterations": 2,
        "train.test_frequency": 0.5,
        "train.checkpoint_every": 2,
        "train.env_runners": 1,
        "train.envs_per_env_runner": 2,
        "train.hyperparameters.train_batch_size_per_learner": 256,
        "train.hyperparameters.minibatch_size": 64,
        "train.hyperparameters.num_epochs": 1,
        "oracle.workers": 2,
        "oracle.reset_episodes": 2,
    }
    config = write_config(tmp_path, **ORACLE, **small)
    run = tmp_path / "run"
    done = pifuzz(
        cluster, auth, "train", "--config", str(config), "--pool", str(pool_path), "--out", str(run), "--quiet"
    )
    assert done.returncode == 0, done.stderr
    assert "2 iterations" in done.stdout and "2 tests" in done.stdout  # a test after iteration 1 and after 2
    [head], [oracle] = node_ids(cluster, auth), node_ids(cluster, auth, "oracle")
    [job] = [j for j in ray_list(cluster, auth, "jobs") if " train " in (j.get("entrypoint") or "")]
    actors = [a for a in ray_list(cluster, auth, "actors") if a["job_id"] == job["job_id"]]
    placed = lambda name: {a["node_id"] for a in actors if a["class_name"] == name}  # noqa: E731
    assert placed("OracleWorker") == {oracle}
    assert placed("SingleAgentEnvRunner") == {head}
    pid = int(job["driver_info"]["pid"])
    [driver] = [w for w in ray_list(cluster, auth, "workers") if w["worker_type"] == "DRIVER" and w["pid"] == pid]
    assert driver["node_id"] == head  # the driver holds the learner (num_learners=0)


def start_testing(cluster, auth, *args) -> tuple[subprocess.Popen, str]:
    """Start ``pifuzz test``; return once its progress bar shows, i.e. every oracle worker has started and the
    shards are submitted (and what it printed on stderr so far)."""
    cmd = [sys.executable, "-m", "pifuzz_rllib.cli", "test", *args, "--address", cluster.address]
    proc = subprocess.Popen(cmd, env={**os.environ, **auth}, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    seen, deadline = b"", time.monotonic() + 120
    while b"test dynamic-obstacles" not in seen:
        ready, _, _ = select.select([proc.stderr], [], [], 1.0)
        chunk = os.read(proc.stderr.fileno(), 4096) if ready else b""
        seen += chunk
        assert time.monotonic() < deadline and (chunk or not ready), seen.decode()[-2000:]
    return proc, seen.decode()


def expected_rows(pool_path: Path, config: Path) -> list[tuple]:
    """The verdicts of ``turn`` on the pool, computed here: ``slow_turn`` takes the same actions."""
    pool, run = read_pool(pool_path), load_config(config)
    runner = LockstepRunner(pool.domain, resolve(cluster_policies.turn), run.oracle.settings(run.seed))
    results = runner.test([(i, pool.s_relaxed[i], pool.s[i]) for i in range(len(pool))])
    return [(r.pair_id, r.bug, r.returns, r.returns_relaxed, r.runs) for r in results]


def test_a_lost_oracle_node_hands_its_shard_to_the_workers_left(cluster, auth, oracle_node, pool_path, tmp_path):
    before = node_ids(cluster, auth, "oracle")
    spare = cluster.add_node(num_cpus=0, resources={"oracle": 1})  # with oracle_node's 2: room for 3 workers
    [spare_id] = node_ids(cluster, auth, "oracle") - before
    config = write_config(tmp_path, **SLOW, **{"oracle.workers": 3})
    out = tmp_path / "results.parquet"
    args = ["--pool", str(pool_path), "--policy", f"{POLICIES}:slow_turn", "--config", str(config), "--out", str(out)]
    proc, _ = start_testing(cluster, auth, *args)
    try:
        time.sleep(1)
        cluster.kill_raylet(spare)  # about 14 s before its shard would be done
        _, stderr = proc.communicate(timeout=240)
    finally:
        proc.kill()
    assert proc.returncode == 0, stderr.decode()
    info = json.loads(pq.read_schema(out).metadata[b"pifuzz.test"])
    assert info["shards_moved"] == 1 and set(info["worker_nodes"]) == before and spare_id not in before
    rows = pq.read_table(out).to_pylist()
    assert [r["pair_id"] for r in rows] == list(range(PAIRS))  # every pair once: nothing counted twice
    got = [(r["pair_id"], r["bug"], r["returns"], r["returns_relaxed"], r["runs"]) for r in rows]
    assert got == expected_rows(pool_path, config)


def test_an_oracle_that_loses_its_last_node_fails_in_one_line(cluster, auth, oracle_node, pool_path, tmp_path):
    """The module's last test: it takes the oracle node away."""
    config = write_config(tmp_path, **SLOW, **{"oracle.workers": 2})
    out = tmp_path / "results.parquet"
    args = ["--pool", str(pool_path), "--policy", f"{POLICIES}:slow_turn", "--config", str(config), "--out", str(out)]
    proc, seen = start_testing(cluster, auth, *args)
    try:
        cluster.kill_raylet(oracle_node)
        _, stderr = proc.communicate(timeout=240)
    finally:
        proc.kill()
    stderr = seen + stderr.decode()
    assert proc.returncode == 1, stderr  # work that could not be finished, not bad input
    assert "Traceback" not in stderr
    last = stderr.strip().splitlines()[-1]
    assert last.startswith("pifuzz: error: test of policy ") and "the oracle lost every worker with its node (" in last
    info = json.loads(pq.read_schema(out).metadata[b"pifuzz.test"])  # the pairs tested are kept
    tested = pq.read_table(out).column("pair_id").to_pylist()
    assert sorted(tested + info["summary"]["untested_pairs"]) == list(range(PAIRS))  # each pair once
