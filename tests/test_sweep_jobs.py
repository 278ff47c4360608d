"""`pifuzz sweep` and `pifuzz study run` end to end, as Ray jobs on a local head that deploy/local-head.sh starts
(token authentication on) and deploy/stop-head.sh stops: --smoke and --storage, an interruption, --resume
through Tune's restore without running the finished trial again, and `pifuzz summary` of the storage folder;
a study whose runs join the job's cluster."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from test_study import make_study, write_tiny

from pifuzz_rllib.distributed.loopback import RAY, free_ports, node_processes
from pifuzz_rllib.study import LEDGER
from pifuzz_rllib.study import status as study_status

BIN = Path(sys.executable).parent  # ray, pifuzz
SMOKE = ["--config", "dynamic-obstacles", "--smoke", "--modes", "guided", "standard", "--seeds", "0"]
SMOKE += ["--env-runners", "0"]  # a trial: the learner and one oracle worker, 2 CPUs


def environment(**extra) -> dict[str, str]:
    return {**os.environ, "PATH": f"{BIN}{os.pathsep}{os.environ['PATH']}", "RAY_USAGE_STATS_ENABLED": "0", **extra}


def summary_of(storage: Path, tmp_path: Path) -> str:
    figure = tmp_path / "fig.png"
    done = subprocess.run(
        [sys.executable, "-m", "pifuzz_rllib.cli", "summary", str(storage), "--figure", str(figure)],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    assert figure.stat().st_size > 0 and f"Fig. 1 and Fig. 2 -> {figure}" in done.stdout
    return done.stdout


def trial_rows(table: str) -> list[str]:
    return [line for line in table.splitlines() if line.startswith("| dynamic-obstacles |")]


@pytest.fixture
def head(tmp_path):
    """deploy/local-head.sh with a home of its own (its token in ~/.ray), stopped by deploy/stop-head.sh."""
    port, dashboard = free_ports(2)
    env = environment(HOME=str(tmp_path / "home"), NUM_CPUS="2", RAY_PORT=str(port), DASHBOARD_PORT=str(dashboard))
    record = tmp_path / "home" / ".pifuzz" / "local-head.json"
    try:
        subprocess.run(["bash", "deploy/local-head.sh"], env=env, check=True, capture_output=True, timeout=180)
        yield env, json.loads(record.read_text())
    finally:
        if record.exists():
            temp_dir = json.loads(record.read_text())["temp_dir"]
            stopped = subprocess.run(["bash", "deploy/stop-head.sh"], env=env, capture_output=True, text=True)
            assert stopped.returncode == 0, stopped.stderr
            assert node_processes(temp_dir) == [] and not record.exists()


def submit(env, info, name: str, *args: str, command: str = "sweep") -> None:
    cmd = [RAY, "job", "submit", "--address", info["dashboard"], "--working-dir", ".", "--no-wait"]
    cmd += ["--submission-id", name, "--", "pifuzz", command, *args]
    done = subprocess.run(cmd, env={**env, "RAY_AUTH_MODE": "token"}, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr


def wait_for(client, name: str, timeout: float = 420):
    """The job's final status and its logs."""
    from ray.job_submission import JobStatus

    deadline = time.monotonic() + timeout
    while (status := client.get_job_status(name)) not in {JobStatus.SUCCEEDED, JobStatus.FAILED, JobStatus.STOPPED}:
        assert time.monotonic() < deadline, client.get_job_logs(name)[-3000:]
        time.sleep(1)
    return status, client.get_job_logs(name)


def test_a_smoke_sweep_as_ray_jobs_is_interrupted_resumed_and_summarised(head, tmp_path):
    from ray.job_submission import JobStatus, JobSubmissionClient

    env, info = head
    token = (tmp_path / "home" / ".ray" / "auth_token").read_text().strip()
    client = JobSubmissionClient(info["dashboard"], headers={"Authorization": f"Bearer {token}"})
    storage = tmp_path / "sweep"
    submit(env, info, "smoke", *SMOKE, "--storage", str(storage))
    deadline = time.monotonic() + 600  # a bound on a hang, not on speed (a loaded machine is slow)
    # 2 CPUs hold one trial at a time: the second starts once the first has finished.
    while len(list(storage.glob("*-seed0/config.yaml"))) < 2:
        running = client.get_job_status("smoke") in {JobStatus.PENDING, JobStatus.RUNNING}
        assert time.monotonic() < deadline and running, client.get_job_logs("smoke")[-3000:]
        time.sleep(0.2)
    os.kill(int(client.get_job_info("smoke").driver_info.pid), signal.SIGINT)  # Tune saves its state and stops
    status, logs = wait_for(client, "smoke")
    assert status == JobStatus.FAILED, logs[-3000:]
    assert f"1 of 2 trials unfinished; continue the sweep with pifuzz sweep --resume --storage {storage}" in logs
    [finished] = [p.parent.parent for p in storage.glob("*-seed0/checkpoints/iteration_000002")]
    before = {p: p.stat().st_mtime_ns for p in finished.rglob("*")}

    submit(env, info, "resumed", "--resume", "--storage", str(storage))
    status, logs = wait_for(client, "resumed")
    assert status == JobStatus.SUCCEEDED, logs[-3000:]
    assert "guided   seed 0: 2 iterations" in logs and "standard seed 0: 2 iterations" in logs
    assert {p: p.stat().st_mtime_ns for p in finished.rglob("*")} == before  # not run again, not even opened
    rows = trial_rows(summary_of(storage, tmp_path))
    assert len(rows) == 2 and {r.split("|")[2].strip() for r in rows} == {"guided", "standard"}


def test_a_study_as_a_ray_job_runs_its_plan_on_the_jobs_cluster(head, tmp_path):
    from ray.job_submission import JobStatus, JobSubmissionClient

    env, info = head
    token = (tmp_path / "home" / ".ray" / "auth_token").read_text().strip()
    client = JobSubmissionClient(info["dashboard"], headers={"Authorization": f"Bearer {token}"})
    study = make_study(tmp_path / "results", write_tiny(tmp_path / "tiny"), modes=("standard",))
    work = tmp_path / "work"
    submit(env, info, "study", "run", str(study), "--work", str(work), command="study")
    status, logs = wait_for(client, "study")
    assert status == JobStatus.SUCCEEDED, logs[-3000:]
    [state] = study_status(study, work)
    assert state.status == "done", logs[-3000:]
    assert {p.name for p in (study.parent / "standard-seed0").iterdir()} >= {"config.yaml", "train-log.parquet"}
    # The run joined the job's cluster through the RAY_ADDRESS the job sets, and started no Ray of its own.
    output = (work / LEDGER / "standard-seed0.out").read_text()
    port = info["address"].rsplit(":", 1)[1]
    assert re.search(rf"Connecting to existing Ray cluster at address: [0-9.]+:{port}\b", output), output[-3000:]
    assert "Started a local Ray instance" not in output
