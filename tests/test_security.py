"""Nobody else gets in: a local Ray that pifuzz starts refuses clients without its own token, leaves no process
behind when pifuzz is killed, and a pickled checkpoint runs no code unless the user says it is trusted."""

from __future__ import annotations

import json
import os
import pickle
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

from pifuzz_rllib.cli import main
from pifuzz_rllib.core.errors import PifuzzError
from pifuzz_rllib.rllib.policy import load_checkpoint

ROOT = Path(__file__).resolve().parent.parent

SERVER = """
import json, os, sys
import ray
from pifuzz_rllib.distributed.session import local_ray_pids, start_ray

start_ray(num_cpus=1)
print(json.dumps({"gcs": ray.get_runtime_context().gcs_address, "token": os.environ["RAY_AUTH_TOKEN"],
                  "mode": os.environ["RAY_AUTH_MODE"], "pids": local_ray_pids()}), flush=True)
sys.stdin.readline()
"""

CLIENT = """
import sys, ray
try:
    ray.init(address=sys.argv[1], log_to_driver=False)
    print("connected")
except Exception as e:
    print("refused", type(e).__name__)
"""


def clean_env(home: Path, **extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("RAY_")}
    return {**env, "HOME": str(home), "RAY_USAGE_STATS_ENABLED": "0", "PYTHONPATH": str(ROOT), **extra}


def connect(address: str, env: dict[str, str]) -> str:
    lines = subprocess.run(
        [sys.executable, "-c", CLIENT, address], env=env, capture_output=True, text=True, timeout=180
    ).stdout.splitlines()
    return lines[-1] if lines else ""


def ray_processes(pids: list[int]) -> list[psutil.Process]:
    """The processes of a Ray: the head's, and the raylet's children (its agents and workers)."""
    found = []
    for pid in pids:
        try:
            p = psutil.Process(pid)
            found += [p, *p.children(recursive=True)]
        except psutil.Error:
            pass
    return found


def test_a_local_ray_refuses_clients_without_its_token_and_dies_with_pifuzz(tmp_path):
    home = tmp_path / "home"  # holds no ~/.ray/auth_token
    home.mkdir()
    # RAY_AUTH_MODE=disabled in pifuzz's environment: the local Ray it starts is token-authenticated anyway.
    server = subprocess.Popen(
        [sys.executable, "-c", SERVER],
        env=clean_env(home, RAY_AUTH_MODE="disabled"),
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )
    info = {"pids": []}
    try:
        info = json.loads(server.stdout.readline())
        assert info["mode"] == "token" and len(info["token"]) == 64
        assert not (home / ".ray").exists()  # the token lives in the session's environment only
        deadline = time.monotonic() + 60  # the agents start just after ray.init returns
        while not any("Agent" in " ".join(p.cmdline()) for p in ray_processes(info["pids"])):
            assert time.monotonic() < deadline
            time.sleep(0.5)
        agents = [p for p in ray_processes(info["pids"]) if "Agent" in " ".join(p.cmdline())]
        assert connect(info["gcs"], clean_env(home)) == "refused AuthenticationError"  # no token
        assert connect(info["gcs"], clean_env(home, RAY_AUTH_MODE="disabled")) == "refused AuthenticationError"
        assert connect(info["gcs"], clean_env(home, RAY_AUTH_TOKEN="0" * 64)) == "refused AuthenticationError"
        (home / ".ray").mkdir()
        (home / ".ray" / "auth_token").write_text("1" * 64)  # the user's own default token is another one
        assert connect(info["gcs"], clean_env(home)) == "refused AuthenticationError"
        assert connect(info["gcs"], clean_env(home, RAY_AUTH_TOKEN=info["token"])) == "connected"
        processes = ray_processes(info["pids"])
        server.kill()  # SIGKILL: pifuzz stops nothing itself
        server.wait(timeout=60)
        gone, alive = psutil.wait_procs(processes, timeout=30)
        assert alive == [] and set(agents) <= set(gone)  # Ray's agents alone would listen for a minute more
    finally:
        if server.poll() is None:
            server.kill()
            server.wait(timeout=60)
        for p in ray_processes(info["pids"]):  # only what this test started, by pid
            p.kill()


class Ran:
    """Unpickling this writes ``path``: what a crafted ``class_and_ctor_args.pkl`` can do."""

    def __init__(self, path: Path):
        self.path = str(path)

    def __reduce__(self):
        return exec, (f"open({self.path!r}, 'w').write('code from a pickle ran')",)


@pytest.fixture
def crafted(tmp_path) -> tuple[Path, Path]:
    folder, marker = tmp_path / "checkpoint", tmp_path / "ran"
    folder.mkdir()
    (folder / "class_and_ctor_args.pkl").write_bytes(pickle.dumps(Ran(marker)))
    return folder, marker


def test_a_pickled_checkpoint_runs_no_code_unless_trusted(crafted):
    folder, marker = crafted
    with pytest.raises(PifuzzError, match="is an RLlib checkpoint, which RLlib's loader reads by unpickling"):
        load_checkpoint(folder)
    assert not marker.exists()
    with pytest.raises(PifuzzError, match="not an RLlib checkpoint") as err:  # the crafted file is no module
        load_checkpoint(folder, trust_pickle=True)
    assert marker.read_text() == "code from a pickle ran" and "\n" not in str(err.value)  # trusted: it was read


def test_pifuzz_test_loads_a_pickled_checkpoint_only_with_the_flag(crafted, capsys, tmp_path):
    folder, marker = crafted
    pool = tmp_path / "pool.parquet"
    assert main(["fuzz", "--config", "goto-object", "--pairs", "2", "--out", str(pool), "--quiet"]) == 0
    argv = ["test", "--pool", str(pool), "--policy", str(folder), "--out", str(tmp_path / "r.parquet")]
    assert main(argv) == 2 and not marker.exists()
    assert "--trust-pickled-checkpoint" in capsys.readouterr().err
    assert main([*argv, "--trust-pickled-checkpoint"]) == 2 and marker.exists()
    assert "not an RLlib checkpoint" in capsys.readouterr().err


def test_the_trust_flag_says_what_it_means(capsys):
    with pytest.raises(SystemExit):
        main(["test", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "--trust-pickled-checkpoint" in text and "unpickling: that runs whatever code" in text
