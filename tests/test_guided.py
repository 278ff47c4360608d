"""Testing-guided training on RLlib (Algorithm 1), in short runs on dynamic-obstacles; one DQN run on goto-object."""

from __future__ import annotations

import dataclasses
import os
import shutil
import signal
import time

import numpy as np
import pytest
import ray
import start_checks
import toy

from pifuzz_rllib.core.config import load_config
from pifuzz_rllib.core.errors import PifuzzError
from pifuzz_rllib.core.fuzzer import fuzz
from pifuzz_rllib.core.multiset import canonical, state_key
from pifuzz_rllib.core.pstar import p_star
from pifuzz_rllib.io.bugs import bugs_from_table, bugs_table, read_bugs
from pifuzz_rllib.io.pool import write_pool
from pifuzz_rllib.io.results import read_log
from pifuzz_rllib.io.runs import latest_checkpoint, read_train_log
from pifuzz_rllib.rllib import callbacks as guided
from pifuzz_rllib.rllib.algo_config import algorithm_config, register_training_env
from pifuzz_rllib.rllib.policy import snapshot_from_algorithm
from pifuzz_rllib.training import GuidedTraining

CONFIG = "configs/dynamic-obstacles.yaml"
SMALL = {  # a few seconds per iteration on 2 CPUs
    "train.iterations": 4,
    "train.test_frequency": 0.5,
    "train.checkpoint_every": 2,
    "train.alpha": 1.0,
    "train.envs_per_env_runner": 2,
    "train.hyperparameters.train_batch_size_per_learner": 256,
    "train.hyperparameters.minibatch_size": 64,
    "train.hyperparameters.num_epochs": 1,
    "oracle.runs": 2,
    "oracle.reset_episodes": 2,
    "oracle.workers": 1,
    "fuzz.pairs": 30,
}


@pytest.fixture(scope="module")
def pool_path(tmp_path_factory, ray_session):
    config = load_config(CONFIG, **SMALL)
    path = tmp_path_factory.mktemp("pool") / "pool.parquet"
    write_pool(path, fuzz(config.domain.build(), config.fuzz, seed=0))
    return path


@pytest.fixture(scope="module")
def disagreeing_pool(tmp_path_factory, ray_session):
    path = tmp_path_factory.mktemp("pool") / "disagreeing.parquet"
    write_pool(path, toy.disagreeing_pool())
    return path


def training(tmp_path, pool_path, mode, resume=False, **overrides):
    ray.cloudpickle.register_pickle_by_value(start_checks)  # the callbacks travel to the env runners by value
    config = load_config(CONFIG, **{**SMALL, **overrides})
    return GuidedTraining(
        config, mode, tmp_path / "run", None if resume else pool_path, resume=resume, callbacks=start_checks.StartChecks
    )


def prefill(run, n=10):
    """Put the first ``n`` relaxed states of D into C, so injection can start at once."""
    states = run.pool.s_relaxed[:n]
    run.add_bugs(states, list(range(n)), -1)
    return {state_key(r) for r in canonical(run.domain, states)}


def test_guided_run_starts_episodes_at_the_sampled_bug_states(tmp_path, pool_path):
    run = training(tmp_path, pool_path, "guided", **{"train.iterations": 3})
    try:
        in_c = prefill(run)
        run.train()
        checks = start_checks.start_checks(run.algo)
        bug_steps = start_checks.bug_steps_seen(run.algo)
    finally:
        run.stop()
    rows = read_train_log(tmp_path / "run" / "train-log.parquet", run.domain)
    assert sum(r["bug_starts"] for r in rows) == len(checks) > 0
    assert sum(r["bug_start_steps"] for r in rows) == bug_steps > 0  # their env steps, counted step by step
    sampled = np.diff([0] + [r["env_steps"] for r in rows])
    assert all(r["bug_start_steps"] <= n for r, n in zip(rows, sampled))  # a share of each iteration's steps
    assert all(matched for _, matched in checks)  # (a) RLlib's first observation is the restored state's
    assert {key for key, _ in checks} <= in_c  # every start is a state of C


def test_ordinary_starts_of_guided_and_control_runs_are_those_of_the_standard_run_of_their_seed(tmp_path, pool_path):
    starts, checks = {}, {}
    for mode in ("guided", "control", "standard"):
        run = training(tmp_path / mode, pool_path, mode, **{"train.iterations": 2})
        try:
            in_c = prefill(run)
            run.train()
            starts[mode] = start_checks.ordinary_starts(run.algo)
            checks[mode] = start_checks.start_checks(run.algo)
            in_d = {state_key(r) for r in canonical(run.domain, run.pool.s)}
        finally:
            run.stop()
    assert checks["guided"] and {key for key, _ in checks["guided"]} <= in_c  # guided: starts at states of C
    assert checks["control"] and {key for key, _ in checks["control"]} <= in_d  # control: at s states of D ...
    assert not {key for key, _ in checks["control"]} & in_c  # ... never at the states C holds
    assert all(matched for _, matched in checks["control"])  # the first observation is the restored s
    assert not checks["standard"]
    for mode in ("guided", "control"):
        compared = 0
        for runner, standard_runner in zip(starts[mode], starts["standard"]):
            for env_index, firsts in runner.items():
                standard_firsts = standard_runner[env_index]
                n = min(len(firsts), len(standard_firsts))
                assert firsts[:n] == standard_firsts[:n]  # the k-th ordinary start of a sub-env is the same
                compared += n
        assert compared >= 10, mode


def test_logged_p_star_is_the_formula_on_the_logged_returns(tmp_path, pool_path):
    run = training(tmp_path, pool_path, "guided", **{"train.window": 5})
    try:
        run.train()
    finally:
        run.stop()
    rows = read_train_log(tmp_path / "run" / "train-log.parquet", run.domain)
    assert len(rows) == 4
    seen: list[float] = []
    for row in rows:  # (b)
        seen += row["returns"]
        assert row["window"] == seen[-5:]
        assert row["p_star"] == p_star(row["window"], alpha=1.0, normalisation="paper")
    assert any(r["p_star"] > 0 for r in rows)


@pytest.mark.parametrize(
    "normalisation, expected, verdict", [("paper", 0.0, "return_solved"), ("max_abs", 0.375, "outcome")]
)
def test_p_star_and_the_verdict_that_feeds_c_follow_the_config(
    tmp_path, disagreeing_pool, normalisation, expected, verdict
):
    run = training(
        tmp_path, disagreeing_pool, "guided", **{"train.pstar_normalisation": normalisation, "oracle.verdict": verdict}
    )
    try:
        run.window.extend([-100.0, -200.0, -50.0])  # by hand (test_pstar): Δ = 2.5 (paper), 0.625 (max_abs)
        assert run.p_star() == pytest.approx(expected)
        # One test as Algorithm 1 submits and folds it in, the oracle testing toy.descend (whose verdicts
        # disagree on D) in place of the module's weights.
        submit = run.oracle.submit
        run.oracle.submit = lambda policy, *args, **kwargs: submit(toy.descend, *args, **kwargs)
        run._submit_test()
        run._collect(started_by=run.iteration)
    finally:
        run.stop()
    bugs = toy.DISAGREEING_BUGS[verdict]
    assert run.records[0].bug_pair_ids == bugs and [pid for pid, _ in run.c.multiplicities()] == bugs
    assert run.c.entries()[0].to_pylist() == canonical(run.domain, [run.pool.s_relaxed[i] for i in bugs])


def test_standard_mode_never_injects_but_is_tested_as_often(tmp_path, pool_path):
    run = training(tmp_path, pool_path, "standard")
    try:
        prefill(run)
        run.train()
        checks = start_checks.start_checks(run.algo)
    finally:
        run.stop()
    rows = read_train_log(tmp_path / "run" / "train-log.parquet", run.domain)
    assert checks == []  # (c)
    assert all(r["bug_starts"] == r["bug_start_steps"] == 0 and r["p_star"] == 0.0 for r in rows)
    assert all(r["c_unique"] >= 10 for r in rows)  # C was there to draw from
    assert [r.iteration for r in read_log(tmp_path / "run" / "test-log.parquet", run.domain)] == [2, 4]


def test_a_killed_env_runner_gets_the_last_broadcast_again_and_its_empty_iterations_do_not_count(tmp_path, pool_path):
    def probe(runner):
        return os.getpid(), [len(e.get_wrapper_attr("starts")) for e in guided.sub_envs(runner)]

    run = training(tmp_path, pool_path, "guided", **{"train.iterations": 10, "train.test_frequency": 0.1})
    try:
        prefill(run)
        run.iterate()
        run.iterate()  # p* > 0 and a batch of C's states are now on the runner
        ((pid, sizes),) = run.algo.env_runner_group.foreach_env_runner(probe, local_env_runner=False)
        assert sizes == [run.t.starts_batch] * 2
        os.kill(pid, signal.SIGKILL)
        # RLlib notices the dead runner in train() and restarts the actor; meanwhile its iterations sample nothing.
        # On a loaded machine the restart can outlast many train() calls, so the bound is time, not calls.
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline:
            run.iterate()
            now = run.algo.env_runner_group.foreach_env_runner(probe, local_env_runner=False)
            if now and now[0][0] != pid:
                break
    finally:
        run.stop()
    ((new_pid, sizes),) = now
    assert new_pid != pid and sizes == [run.t.starts_batch] * 2  # re-sent by on_env_runners_recreated
    rows = read_train_log(tmp_path / "run" / "train-log.parquet", run.domain)
    assert [r["iteration"] for r in rows] == list(range(1, len(rows) + 1))
    assert all(n > 0 for n in np.diff([0] + [r["env_steps"] for r in rows]))  # every counted iteration sampled
    assert sum(r["empty_iterations"] for r in rows) >= 1  # the ones that did not are logged, not counted
    assert [r.iteration for r in run.records] == list(range(1, len(run.records) + 1))  # a test per counted one
    assert all(r.duplicate_of == -1 for r in run.records)  # each of new weights


def test_a_test_of_weights_already_tested_adds_nothing_to_c(tmp_path, pool_path):
    still = {"train.iterations": 2, "train.test_frequency": 0.5, "train.hyperparameters.lr": 0.0}  # never learns
    # Sampled actions of the untrained policy collide; discounted, an earlier collision from s' is a lower return.
    noisy = {"seed": 1, "oracle.runs": 1, "oracle.discount": 0.9, "oracle.greedy": False}
    run = training(tmp_path, pool_path, "standard", **still, **noisy)
    try:
        run.train()
    finally:
        run.stop()
    first, second = read_log(tmp_path / "run" / "test-log.parquet", run.domain)
    assert first.policy_sha256 == second.policy_sha256 and (first.duplicate_of, second.duplicate_of) == (-1, 0)
    assert second.bug_pair_ids == first.bug_pair_ids and first.bugs > 0  # the same weights, the same verdicts
    c = read_bugs(tmp_path / "run" / "bugs.parquet", run.domain)
    assert c.total == c.unique == first.bugs  # found once, not twice


def test_a_killed_bug_multiset_actor_is_rebuilt_from_c_and_the_run_goes_on(tmp_path, pool_path):
    run = training(tmp_path, pool_path, "guided")  # L = 4, a test every 2
    try:
        prefill(run)
        run.iterate()
        os.kill(ray.get(run.store.pid.remote()), signal.SIGKILL)
        run.train()
        view = ray.get(run.store.table.remote())
    finally:
        run.stop()
    assert run.iteration == 4 and run.store_rebuilds == 1
    c = read_bugs(tmp_path / "run" / "bugs.parquet", run.domain)
    assert bugs_table(c).equals(view)  # the rebuilt view holds C
    assert c.total == 10 + sum(r.bugs for r in read_log(tmp_path / "run" / "test-log.parquet", run.domain))


def test_the_seed_decides_the_run_whenever_checkpoints_are_written(tmp_path, pool_path):
    logs = []
    for name, every in (("a", 2), ("b", 1)):  # b's checkpoint after iteration 1 has test 0 in flight
        run = training(tmp_path / name, pool_path, "guided", **{"train.iterations": 2, "train.checkpoint_every": every})
        try:
            prefill(run)
            run.train()
        finally:
            run.stop()
        rows = read_train_log(tmp_path / name / "run" / "train-log.parquet", run.domain)
        logs.append([(r["returns"], r["bug_starts"], r["p_star"], r["tests_collected"]) for r in rows])
    assert logs[0] == logs[1] and logs[0][1][1] > 0  # the same returns and bug starts, injection included
    assert [row[3] for row in logs[0]] == [[], [0, 1]]


def test_the_seed_decides_a_dqn_run_replay_sampling_included(ray_session):
    """goto-object's DQN, as its config sets it (uniform episode replay), in small batches on the learner."""
    run = load_config(
        "configs/goto-object.yaml",
        **{
            "train.env_runners": 0,
            "train.envs_per_env_runner": 1,
            "train.hyperparameters.train_batch_size_per_learner": 16,
            "train.hyperparameters.num_steps_sampled_before_learning_starts": 16,
        },
    )
    env = register_training_env(run.domain.build(), run.seed)
    weights = []
    for _ in range(2):
        algo = algorithm_config(run, env).reporting(min_sample_timesteps_per_iteration=64).build_algo()
        try:
            initial = snapshot_from_algorithm(algo).state
            algo.train()
            algo.train()
            weights.append(snapshot_from_algorithm(algo).state)
        finally:
            algo.stop()
    assert any(not np.array_equal(initial[k], weights[1][k]) for k in initial)  # it trained
    assert weights[0].keys() == weights[1].keys()
    assert all(np.array_equal(weights[0][k], weights[1][k]) for k in weights[0])


def test_resume_keeps_c_and_the_test_log_exactly(tmp_path, pool_path):
    run = training(tmp_path, pool_path, "guided", **{"train.iterations": 3, "train.test_frequency": 0.34})
    try:
        prefill(run)
        run.train()  # tests after iterations 1, 2, 3; checkpoints at 2 and 3
    finally:
        run.stop()
    out = tmp_path / "run"
    shutil.rmtree(out / "checkpoints" / "iteration_000003")  # as if the run died after iteration 3
    ckpt = latest_checkpoint(out)
    assert ckpt.name == "iteration_000002"
    assert len(read_log(out / "test-log.parquet", run.domain)) == 3  # the live log is ahead of the checkpoint
    saved_c = bugs_table(read_bugs(ckpt / "bugs.parquet", run.domain))
    saved_log = read_log(ckpt / "test-log.parquet", run.domain)

    resumed = training(
        tmp_path, pool_path, "guided", resume=True, **{"train.iterations": 4, "train.test_frequency": 0.25}
    )
    try:
        assert resumed.iteration == 2
        assert ray.get(resumed.store.table.remote()).equals(saved_c)  # (d)
        assert resumed.records == saved_log == read_log(out / "test-log.parquet", run.domain)
        resumed.train()
    finally:
        resumed.stop()
    log = read_log(out / "test-log.parquet", run.domain)
    assert log[: len(saved_log)] == saved_log
    assert [r.test for r in log] == list(range(len(log))) and [r.iteration for r in log] == [1, 2, 3, 4]
    assert [r["iteration"] for r in read_train_log(out / "train-log.parquet", run.domain)] == [1, 2, 3, 4]
    assert read_bugs(out / "bugs.parquet", run.domain).total >= bugs_from_table(run.domain, saved_c).total


def test_a_checkpoint_keeps_its_test_in_flight_and_the_resumed_run_folds_it_in_unchanged(tmp_path, pool_path):
    run = training(tmp_path, pool_path, "guided", **{"train.checkpoint_every": 3})  # L = 4, a test every 2
    try:
        prefill(run)
        for _ in range(3):
            run.iterate()  # test 0 starts after iteration 2; the checkpoint at 3 does not wait for it
        submitted = run.in_flight[0].policy
        run.iterate()
    finally:
        run.stop()
    out = tmp_path / "run"
    rows = read_train_log(out / "train-log.parquet", run.domain)
    assert [(r["tests_collected"], r["tests_in_flight"]) for r in rows] == [([], 0), ([], 1), ([], 1), ([0, 1], 0)]
    uninterrupted = read_log(out / "test-log.parquet", run.domain)
    shutil.rmtree(out / "checkpoints" / "iteration_000004")  # as if the run died after iteration 4
    ckpt = latest_checkpoint(out)
    assert (ckpt / "in-flight" / "test_000000.parquet").exists()

    resumed = training(tmp_path, pool_path, "guided", resume=True, **{"train.checkpoint_every": 3})
    try:
        assert resumed.iteration == 3 and resumed.records == []
        [job] = resumed.in_flight
        assert (job.test, job.iteration) == (0, 2)
        assert all(np.array_equal(job.policy.state[k], submitted.state[k]) for k in submitted.state)
        restored = snapshot_from_algorithm(resumed.algo).state  # iteration 3's weights, not the test's
        assert any(not np.array_equal(job.policy.state[k], restored[k]) for k in restored)
        resumed.train()
    finally:
        resumed.stop()
    log = read_log(out / "test-log.parquet", run.domain)
    assert [r.iteration for r in log] == [2, 4]
    assert dataclasses.replace(log[0], wall_time=0) == dataclasses.replace(uninterrupted[0], wall_time=0)

    shutil.rmtree(out / "checkpoints" / "iteration_000004")  # the resumed run's
    (ckpt / "in-flight" / "test_000000.parquet").write_bytes(b"PAR1 cut short")
    with pytest.raises(PifuzzError, match="test_000000.parquet: not a readable Parquet file") as err:
        training(tmp_path, pool_path, "guided", resume=True, **{"train.checkpoint_every": 3})
    assert "\n" not in str(err.value)


def test_training_goes_on_while_a_test_runs(tmp_path, pool_path):
    slow_test = {
        "oracle.runs": 3,
        "oracle.early_exit": False,
        "oracle.reset_episodes": 5,
        "oracle.batch": 2,
        "train.iterations": 5,
        "train.test_frequency": 0.4,
        "train.checkpoint_every": 5,
    }
    run = training(tmp_path, pool_path, "standard", **slow_test)
    try:
        run.train()
    finally:
        run.stop()
    rows = read_train_log(tmp_path / "run" / "train-log.parquet", run.domain)
    assert [r["test_submitted"] for r in rows] == [-1, 0, -1, 1, -1]
    first = next(r["iteration"] for r in rows if 0 in r["tests_collected"])
    assert first > 2  # (e) iterations 3.. ran while test 0 was in flight
    assert all(r["tests_in_flight"] >= 1 for r in rows[1 : first - 1])


@pytest.mark.slow  # opt-in (-m slow): tests/test_sweep_jobs.py runs a two-trial sweep end to end in the default run
def test_a_tune_sweep_runs_one_trial_per_mode_and_seed(tmp_path, pool_path):
    from pifuzz_rllib.sweep import Sweep, sweep, trial_dir

    config = load_config(CONFIG, **{**SMALL, "train.iterations": 2, "train.env_runners": 0})
    grid = sweep(Sweep(config, ["guided", "standard"], [3], workers=1, pool=pool_path), tmp_path)
    assert [r.error for r in grid] == [None, None]
    assert sorted((r.config["mode"], r.metrics["iteration"]) for r in grid) == [("guided", 2), ("standard", 2)]
    for mode in ("guided", "standard"):
        out = trial_dir(tmp_path, mode, 3)
        assert [r["iteration"] for r in read_train_log(out / "train-log.parquet", config.domain.build())] == [1, 2]
        assert "seed: 3" in (out / "config.yaml").read_text()
