"""``pifuzz study run``: a tiny study of two short runs, run through, and run again after a SIGKILL of the runner."""

from __future__ import annotations

import dataclasses
import hashlib
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest
import yaml

from pifuzz_rllib.cli import EXIT_BAD_INPUT, main
from pifuzz_rllib.core.config import load_config
from pifuzz_rllib.core.errors import PifuzzError
from pifuzz_rllib.core.fuzzer import fuzz
from pifuzz_rllib.io.pool import write_pool
from pifuzz_rllib.io.results import read_log
from pifuzz_rllib.io.runs import TRAIN_TIMING, read_train_log, write_train_log
from pifuzz_rllib.results import PlannedRun, Study, StudyRun
from pifuzz_rllib.study import LEDGER, Difference, RunState, first_difference, remaining_seconds, rerun_command, status

TINY = {  # a few seconds an iteration on 2 CPUs; a checkpoint every 2 of 4 iterations, a test every 2
    "base": "dynamic-obstacles",
    "fuzz": {"pairs": 20},
    "oracle": {"runs": 2, "reset_episodes": 2, "workers": 1},
    "train": {
        "iterations": 4,
        "test_frequency": 0.5,
        "checkpoint_every": 2,
        "alpha": 1.0,
        "envs_per_env_runner": 2,
        "hyperparameters": {"train_batch_size_per_learner": 256, "minibatch_size": 64, "num_epochs": 1},
    },
}
TIMING = TRAIN_TIMING  # wall times: the only columns two equal runs may differ in


def write_tiny(folder: Path) -> Path:
    """``folder`` with the tiny config (tiny.yaml) and a pool fuzzed with it (pool.parquet)."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "tiny.yaml").write_text(yaml.safe_dump(TINY))
    config = load_config(folder / "tiny.yaml")
    write_pool(folder / "pool.parquet", fuzz(config.domain.build(), config.fuzz, seed=0))
    return folder


@pytest.fixture(scope="module")
def tiny_pool(tmp_path_factory) -> Path:
    return write_tiny(tmp_path_factory.mktemp("tiny"))


def make_study(root: Path, tiny: Path, modes: tuple[str, ...] = ("standard", "guided")) -> Path:
    """results-like folder ``root`` with one study of a planned run per mode (by default standard and guided),
    seed 0."""
    folder = root / "dynamic-obstacles"
    folder.mkdir(parents=True)
    pool = (tiny / "pool.parquet").read_bytes()
    (folder / "pool.parquet").write_bytes(pool)
    study = {
        "domain": "dynamic-obstacles",
        "pool": "pool.parquet",
        "pool_sha256": hashlib.sha256(pool).hexdigest(),
        "pool_command": "a test fixture",
        "machine": "test",
        "verdicts": ["return", "return_solved", "outcome"],
        "plan": [
            {"folder": f"{mode}-seed0", "mode": mode, "seed": 0, "config": str(tiny / "tiny.yaml")} for mode in modes
        ],
    }
    (folder / "study.yaml").write_text(yaml.safe_dump(study, sort_keys=False))
    return folder / "study.yaml"


def runner(study: Path, work: Path, *more: str) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "pifuzz_rllib.cli", "study", "run", str(study), "--work", str(work), *more]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def rows(folder: Path) -> list[dict]:
    domain = load_config(folder / "config.yaml").domain.build()
    return [
        {k: v for k, v in r.items() if k not in TIMING} for r in read_train_log(folder / "train-log.parquet", domain)
    ]


def logged_tests(folder: Path) -> list[dict]:
    """The test log's records, wall time aside."""
    domain = load_config(folder / "config.yaml").domain.build()
    return [{**dataclasses.asdict(r), "wall_time": 0} for r in read_log(folder / "test-log.parquet", domain)]


def wait_for(condition, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.5)


@pytest.fixture(scope="module")
def cut_study(tmp_path_factory, tiny_pool):
    """The tiny study, one run at a time, SIGKILLed once the second run has its first checkpoint, then started
    again: (study file, work folder, what the status and files were at the kill, the restart's output)."""
    root = tmp_path_factory.mktemp("cut")
    study, work = make_study(root / "results", tiny_pool), root / "work"
    cut = runner(study, work)
    first_ckpt = work / "guided-seed0" / "checkpoints" / "iteration_000002"
    wait_for(lambda: first_ckpt.is_dir() or cut.poll() is not None, 900, "the second run's first checkpoint")
    children = psutil.Process(cut.pid).children(recursive=True)
    os.kill(cut.pid, signal.SIGKILL)
    cut.communicate()
    psutil.wait_procs(children, timeout=60)
    at_kill = {
        "alive": [c.pid for c in children if c.is_running() and c.status() != psutil.STATUS_ZOMBIE],
        "status": status(study, work),
        "runs": [r["folder"] for r in yaml.safe_load(study.read_text())["runs"]],
        "recorded": {p.name: p.read_bytes() for p in (study.parent / "standard-seed0").iterdir()},
        "guided rows": rows(work / "guided-seed0"),
        "status code": main(["study", "status", str(study), "--work", str(work)]),
    }
    again = runner(study, work)
    out, _ = again.communicate(timeout=900)
    assert again.returncode == 0, out
    return study, work, at_kill, out


def test_a_study_killed_mid_run_resumes_and_records_only_finished_runs(cut_study):
    study, work, at_kill, out = cut_study
    assert not at_kill["alive"]  # the runs and their Ray died with the runner
    standard, guided = at_kill["status"]
    assert standard.status == "done" and at_kill["runs"] == ["standard-seed0"]  # recorded before the kill
    assert guided.status == "partial" and guided.checkpoint is not None  # partial: never recorded as finished
    assert at_kill["status code"] == 0

    assert "standard-seed0: started" not in out and "guided-seed0: resumed from iteration_00000" in out
    assert [s.status for s in status(study, work)] == ["done", "done"]
    entries = {r["folder"]: r for r in yaml.safe_load(study.read_text())["runs"]}
    assert entries["standard-seed0"]["segments"] == 1 and entries["guided-seed0"]["segments"] == 2
    for r in entries.values():
        assert r["wall_seconds"] > 0 and len(r["load"]) == 2 and r["commit"] and "--mode" in r["command"]
        names = sorted(p.name for p in (study.parent / r["folder"]).iterdir())
        assert names == ["config.yaml", "policy.parquet", "test-log.parquet", "train-log.parquet"]
        recorded_pool = yaml.safe_load((study.parent / r["folder"] / "config.yaml").read_text())["train"]["pool"]
        assert recorded_pool == yaml.safe_load(study.read_text())["pool"]  # as the command names it, no machine path
    recorded = {p.name: p.read_bytes() for p in (study.parent / "standard-seed0").iterdir()}
    assert recorded == at_kill["recorded"]  # a finished run is never run again
    kept = int(guided.checkpoint.removeprefix("iteration_"))
    resumed = rows(study.parent / "guided-seed0")
    assert kept >= 2 and resumed[:kept] == at_kill["guided rows"][:kept]  # lost at most what followed the checkpoint
    assert [r["iteration"] for r in resumed] == [1, 2, 3, 4]
    assert "<!-- generated: dynamic-obstacles/final -->" in (study.parent.parent / "RESULTS.md").read_text()
    assert main(["score", str(study.parent / "guided-seed0"), "--episodes", "2"]) == 0  # the final policy, typed


def test_runs_finished_on_disk_but_not_recorded_are_recorded_without_running_them(tmp_path, cut_study):
    """The runner stopped after a run's last checkpoint and before recording it: the next start records it."""
    study, work, _, _ = cut_study
    raw = yaml.safe_load(study.read_text())
    copy = tmp_path / "results" / "dynamic-obstacles"
    copy.mkdir(parents=True)
    shutil.copy2(study.parent / "pool.parquet", copy / "pool.parquet")
    (copy / "study.yaml").write_text(yaml.safe_dump({**raw, "runs": []}, sort_keys=False))
    outputs = {p.name: p.read_bytes() for p in (work / LEDGER).glob("*.out")}
    again = runner(copy / "study.yaml", work)
    out, _ = again.communicate(timeout=300)
    assert again.returncode == 0, out
    assert "started" not in out and "resumed" not in out, out
    assert {p.name: p.read_bytes() for p in (work / LEDGER).glob("*.out")} == outputs  # no pifuzz train ran
    assert [s.status for s in status(copy / "study.yaml", work)] == ["done", "done"]
    for folder in ("standard-seed0", "guided-seed0"):
        assert rows(copy / folder) == rows(study.parent / folder)


def test_a_planned_config_that_cannot_be_read_stops_the_runner_before_any_run(tmp_path, tiny_pool, capsys):
    study = make_study(tmp_path / "r", tiny_pool)
    raw = yaml.safe_load(study.read_text())
    raw["plan"][1]["config"] = str(tmp_path / "missing.yaml")
    study.write_text(yaml.safe_dump(raw, sort_keys=False))
    assert main(["study", "run", str(study), "--work", str(tmp_path / "w")]) == EXIT_BAD_INPUT
    assert "missing.yaml" in capsys.readouterr().err
    assert not (tmp_path / "w" / "standard-seed0").exists()  # the first run was not started either


@pytest.mark.slow
def test_a_killed_and_resumed_study_matches_an_uninterrupted_one(tmp_path, tiny_pool, cut_study):
    study, work, at_kill, _ = cut_study
    whole = make_study(tmp_path / "whole", tiny_pool)
    done = runner(whole, tmp_path / "work-whole", "--parallel", "2")
    out, _ = done.communicate(timeout=900)
    assert done.returncode == 0, out
    # A run finished before the kill is the uninterrupted one, row for row.
    assert rows(study.parent / "standard-seed0") == rows(whole.parent / "standard-seed0")
    assert logged_tests(study.parent / "standard-seed0") == logged_tests(whole.parent / "standard-seed0")
    # The resumed run kept every row up to its checkpoint and the test then in flight (resubmitted with the same
    # weights and seeds); after it, RLlib's checkpoint holds no episodes in progress, so its later rows are a
    # resumed run's, not the uninterrupted run's (see pifuzz_rllib.study).
    kept = int(at_kill["status"][1].checkpoint.removeprefix("iteration_"))
    assert rows(study.parent / "guided-seed0")[:kept] == rows(whole.parent / "guided-seed0")[:kept]
    ours = [t for t in logged_tests(study.parent / "guided-seed0") if t["iteration"] <= kept]
    theirs = [t for t in logged_tests(whole.parent / "guided-seed0") if t["iteration"] <= kept]
    assert ours and ours == theirs


def test_a_study_whose_pool_changed_is_refused_in_one_line(tmp_path, tiny_pool, capsys):
    study = make_study(tmp_path / "r", tiny_pool)
    (study.parent / "pool.parquet").write_bytes(b"not the pool")
    before = study.read_text()
    assert main(["study", "run", str(study), "--work", str(tmp_path / "w")]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "SHA-256" in err and "is not the study's" in err
    assert study.read_text() == before


def test_a_plan_with_a_folder_twice_is_refused(tmp_path, tiny_pool, capsys):
    study = make_study(tmp_path / "r", tiny_pool)
    raw = yaml.safe_load(study.read_text())
    raw["plan"].append(dict(raw["plan"][0]))
    study.write_text(yaml.safe_dump(raw))
    assert main(["study", "status", str(study)]) == EXIT_BAD_INPUT
    assert "appear more than once" in capsys.readouterr().err


def test_a_finished_run_is_committed_whatever_the_study_path_is_relative_to(tmp_path, tiny_pool, monkeypatch):
    from pifuzz_rllib.study import StudyRunner

    repo = tmp_path / "repo"
    make_study(repo / "results", tiny_pool)
    (repo / "results" / "RESULTS.md").write_text("# Results\n")
    (repo / "results" / "figures").mkdir()
    (repo / "results" / "figures" / "a.json").write_text("{}\n")
    subprocess.run(["git", "init", "-q", str(repo)], check=True)
    for key, value in {"NAME": "pifuzz test", "EMAIL": "test@example.invalid"}.items():
        monkeypatch.setenv(f"GIT_AUTHOR_{key}", value)
        monkeypatch.setenv(f"GIT_COMMITTER_{key}", value)
    monkeypatch.chdir(repo)
    logged: list[str] = []
    run = StudyRunner(Path("results/dynamic-obstacles/study.yaml"), tmp_path / "w", commit=True, log=logged.append)
    run._git_commit(run.study.plan[0], run.study_dir.parent)
    assert not logged  # no git error
    shown = subprocess.run(["git", "log", "--stat", "-1"], capture_output=True, text=True, check=True).stdout
    assert "standard-seed0 finished" in shown and "results/dynamic-obstacles/study.yaml" in shown


# -- pifuzz study reproduce -------------------------------------------------------------------


def test_a_recorded_command_is_rerun_with_its_pool_and_output_replaced():
    recorded = "pifuzz train --config lunar-lander --mode guided --seed 2 --pool lunar.parquet --out lunar/x --resume"
    assert rerun_command(recorded + " --address ray://h:1 --quiet", "/p/pool.parquet", "/w/x") == [
        *"pifuzz train --config lunar-lander --mode guided --seed 2 --quiet".split(),
        *["--pool", "/p/pool.parquet", "--out", "/w/x"],
    ]
    with pytest.raises(PifuzzError, match="not a pifuzz train command"):
        rerun_command("pifuzz fuzz --pairs 3", "p", "o")


def test_the_first_difference_skips_nothing_but_the_columns_not_compared():
    rows = [{"iteration": 1, "r": [0.5, math.nan], "seconds": 1.0}, {"iteration": 2, "r": [1.0], "seconds": 2.0}]
    later = [{**rows[0], "seconds": 9.0}, {**rows[1], "r": [1.5]}]
    assert first_difference("log", rows, [dict(r) for r in rows], ["iteration", "r"]) is None  # NaN equals NaN
    assert first_difference("log", rows, later, ["iteration", "r"]) == Difference("log", 1, "r", [1.0], [1.5])
    assert first_difference("log", rows, rows[:1], ["iteration", "r"]).line() == (
        "log: 2 rows recorded, 1 reproduced (the first 1 equal)"
    )


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory, cut_study):
    """The cut study's standard-seed0 (uninterrupted), copied with its final policy removed, as an old run lacks
    it, and reproduced: (the copy's study file, the reproduction's work folder, exit code, output)."""
    study, _, _, _ = cut_study
    root = tmp_path_factory.mktemp("reproduce")
    shutil.copytree(study.parent.parent, root / "results")
    copy = root / "results" / "dynamic-obstacles" / "study.yaml"
    (copy.parent / "standard-seed0" / "policy.parquet").unlink()
    done = subprocess.run(
        [sys.executable, "-m", "pifuzz_rllib.cli", "study", "reproduce", str(copy), "standard-seed0"]
        + ["--work", str(root / "work")],
        capture_output=True,
        text=True,
        timeout=900,
    )
    return copy, root / "work", done.returncode, done.stdout + done.stderr


def test_a_reproduced_run_equal_to_its_logs_is_recorded_and_gets_its_final_policy(reproduced, cut_study):
    copy, work, code, out = reproduced
    assert code == 0, out
    assert "standard-seed0: reproduced in" in out and "equal to the recorded ones row for row" in out
    [entry] = [r for r in yaml.safe_load(copy.read_text())["runs"] if r["folder"] == "standard-seed0"]
    [reproduction] = entry["reproductions"]
    assert reproduction["equal"] is True and reproduction["commit"] and reproduction["wall_seconds"] > 0
    recorded = cut_study[0].parent / "standard-seed0"
    for name in ("config.yaml", "train-log.parquet", "test-log.parquet"):  # read only
        assert (copy.parent / "standard-seed0" / name).read_bytes() == (recorded / name).read_bytes()
    added = (copy.parent / "standard-seed0" / "policy.parquet").read_bytes()
    assert added == (work / "standard-seed0" / "checkpoints" / "iteration_000004" / "policy.parquet").read_bytes()
    assert "reproduced at " in (copy.parent.parent / "RESULTS.md").read_text()  # the runs table's note


def test_a_reproduction_that_differs_from_an_altered_log_names_the_first_difference(tmp_path, reproduced, capsys):
    """The recorded train log's third row altered: the finished reproduction (its work folder is complete, so it
    is compared without training again) reports that row and column, and adds no policy."""
    copy, work, _, _ = reproduced
    shutil.copytree(copy.parent.parent, tmp_path / "results")
    study = tmp_path / "results" / "dynamic-obstacles" / "study.yaml"
    run = study.parent / "standard-seed0"
    (run / "policy.parquet").unlink()
    domain = load_config(run / "config.yaml").domain.build()
    log = read_train_log(run / "train-log.parquet", domain)
    log[2]["bug_starts"] += 1
    write_train_log(run / "train-log.parquet", log, domain, mode="standard", seed="0")
    assert main(["study", "reproduce", str(study), "standard-seed0", "--work", str(work)]) == EXIT_BAD_INPUT
    captured = capsys.readouterr()
    assert "started" not in captured.out  # nothing trained again
    assert "train-log.parquet row 2, column bug_starts: recorded 1, reproduced 0" in captured.out
    assert "1 reproduction(s) differ from the recorded logs: standard-seed0" in captured.err
    [entry] = [r for r in yaml.safe_load(study.read_text())["runs"] if r["folder"] == "standard-seed0"]
    assert entry["reproductions"][-1]["equal"] is False
    assert entry["reproductions"][-1]["difference"].startswith("train-log.parquet row 2, column bug_starts")
    assert not (run / "policy.parquet").exists()


def test_a_work_folder_not_made_by_a_reproduction_is_refused_before_any_run(tmp_path, cut_study, capsys):
    study, work, _, _ = cut_study  # the study runner's own work folder holds standard-seed0
    before = study.read_text()
    assert main(["study", "reproduce", str(study), "standard-seed0", "--work", str(work)]) == EXIT_BAD_INPUT
    assert "exists and is not a reproduction of standard-seed0; give a fresh --work" in capsys.readouterr().err
    assert (
        main(["study", "reproduce", str(study), "standard-seed0", "--work", str(study.parent.parent)]) == EXIT_BAD_INPUT
    )
    assert "the work folder holds or is inside the study folder" in capsys.readouterr().err
    assert main(["study", "reproduce", str(study), "nowhere-seed9", "--work", str(tmp_path)]) == EXIT_BAD_INPUT
    assert "nowhere-seed9: not a recorded run" in capsys.readouterr().err
    assert study.read_text() == before


def small_study(walls: dict[str, float]) -> Study:
    """Three standard, two guided and one control run planned; ``walls`` the finished ones' wall times."""
    plan = [("s0", "standard"), ("s1", "standard"), ("s2", "standard"), ("g0", "guided"), ("g1", "guided")]
    plan.append(("c0", "control"))
    return Study(
        domain="dynamic-obstacles",
        pool="pool.parquet",
        pool_sha256="0" * 64,
        pool_command="pifuzz fuzz",
        machine="test",
        verdicts=["return"],
        plan=[PlannedRun(folder=f, mode=m, seed=int(f[1])) for f, m in plan],
        runs=[
            StudyRun(folder=f, command="pifuzz train", commit="c", date="d", wall_seconds=w) for f, w in walls.items()
        ],
    )


def states_of(study: Study, partial: dict[str, int]) -> list[RunState]:
    done = {r.folder for r in study.runs}
    return [
        RunState(p, "done")
        if p.folder in done
        else RunState(p, "partial", partial[p.folder], 100)
        if p.folder in partial
        else RunState(p, "not started")
        for p in study.plan
    ]


def test_the_time_left_is_the_median_finished_run_of_each_mode_less_the_partial_runs_progress():
    study = small_study({"s0": 100.0, "s1": 300.0, "g0": 400.0})
    left = remaining_seconds(states_of(study, {"s2": 25}), study)
    # s2: the standard median (100 + 300) / 2 = 200 s, three quarters to go; g1: 400 s; c0: no control run has
    # finished, so the median of all three finished runs, 300 s
    assert left == {"standard": 150.0, "guided": 400.0, "control": 300.0}
    assert remaining_seconds(states_of(small_study({}), {}), small_study({})) is None
    everything = small_study({f: 10.0 for f in ("s0", "s1", "s2", "g0", "g1", "c0")})
    assert remaining_seconds(states_of(everything, {}), everything) == {}


def test_status_prints_the_time_left_at_the_runs_asked_for_at_a_time(tmp_path, capsys):
    study = small_study({"s0": 100.0, "s1": 300.0, "g0": 400.0})
    (tmp_path / "study.yaml").write_text(yaml.safe_dump(study.model_dump(mode="json")))
    assert main(["study", "status", str(tmp_path), "--work", str(tmp_path / "work"), "--parallel", "2"]) == 0
    last = capsys.readouterr().out.splitlines()[-1]
    # not started: s2 200 s, g1 400 s, c0 300 s; 900 s of runs, two at a time 450 s
    assert last.startswith("time left: about 8 min at --parallel 2 (15 min of runs: control 5 min, guided 7 min,")
    assert main(["study", "status", str(tmp_path), "--parallel", "0"]) == EXIT_BAD_INPUT
