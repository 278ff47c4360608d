"""`pifuzz train` and `pifuzz sweep`: bad input gets one line and exit 2, and nothing on disk is lost."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

from pifuzz_rllib.cli import EXIT_BAD_INPUT, main
from pifuzz_rllib.core.config import load_config
from pifuzz_rllib.core.errors import PifuzzError
from pifuzz_rllib.distributed.fuzz_workers import fuzz_on_workers
from pifuzz_rllib.io.pool import read_pool
from pifuzz_rllib.io.results import read_log
from pifuzz_rllib.io.runs import tensor_table, train_log_run
from pifuzz_rllib.rllib.policy import load_checkpoint

CONFIGS = Path("configs")
CONFIG = CONFIGS / "dynamic-obstacles.yaml"


def write_config(tmp_path, **changes) -> Path:
    raw = yaml.safe_load(CONFIG.read_text())
    for dotted, value in changes.items():
        node = raw
        *parents, leaf = dotted.split(".")
        for p in parents:
            node = node[p]
        if value is None:
            del node[leaf]
        else:
            node[leaf] = value
    path = tmp_path / "config.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


def one_line_error(capsys, argv) -> str:
    assert main(argv) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    return err


def test_every_shipped_config_has_a_valid_train_section():
    for path in sorted(Path("configs").glob("*.yaml")):
        train = load_config(path).train
        assert train is not None and train.iterations > 0, path
    assert load_config("configs/goto-object.yaml").train.algorithm == "DQN"
    assert load_config("configs/goto-object.yaml").train.alpha == 0.35


def test_test_every_is_l_times_f_rounded_and_at_least_one():
    assert load_config(CONFIG, **{"train.iterations": 1000, "train.test_frequency": 0.02}).train.test_every == 20
    assert load_config(CONFIG, **{"train.iterations": 10, "train.test_frequency": 0.02}).train.test_every == 1


def test_an_override_below_a_value_is_refused_in_one_line():
    with pytest.raises(PifuzzError, match="override train.iterations.x: iterations is not a mapping"):
        load_config(CONFIG, **{"train.iterations.x": 1})


def test_a_config_without_a_train_section_is_refused(capsys, tmp_path):
    err = one_line_error(
        capsys, ["train", "--config", str(write_config(tmp_path, train=None)), "--out", str(tmp_path / "run")]
    )
    assert "no train section" in err


@pytest.mark.parametrize(
    "key, value, fragment",
    [
        ("train.model", {"fcnet_hidden": [8]}, "unknown RLlib model option"),
        ("train.alpha", 1.5, "train.alpha"),
        ("train.algorithm", "SAC", "train.algorithm"),
    ],
)
def test_bad_train_settings_are_named(capsys, tmp_path, key, value, fragment):
    err = one_line_error(
        capsys, ["train", "--config", str(write_config(tmp_path, **{key: value})), "--out", str(tmp_path / "run")]
    )
    assert fragment in err


def test_resume_without_a_checkpoint_is_refused(ray_session, capsys, tmp_path):
    err = one_line_error(capsys, ["train", "--config", str(CONFIG), "--resume", "--out", str(tmp_path / "run")])
    assert "no checkpoint" in err


def test_an_unknown_hyperparameter_is_named_before_anything_starts(ray_session, tmp_path):
    from pifuzz_rllib.rllib.algo_config import algorithm_config

    config = load_config(CONFIG, **{"train.hyperparameters.learning_rate": 0.1})
    with pytest.raises(PifuzzError, match="train.hyperparameters"):
        algorithm_config(config, "pifuzz-dynamic-obstacles")


@pytest.mark.parametrize("name", ["dynamic-obstacles", "goto-object"])
def test_sampling_waits_for_slow_runners(name):
    """RLlib's 60 s sample timeout drops a slow runner's batch: the iteration would train on fewer steps."""
    from pifuzz_rllib.rllib.algo_config import algorithm_config

    config = algorithm_config(load_config(CONFIGS / f"{name}.yaml"), f"pifuzz-{name}")
    assert config.sample_timeout_s is None
    assert config.num_env_runners == 1  # the shipped configs sample on a remote runner, where it applies


def test_a_run_folder_with_checkpoints_is_not_overwritten(capsys, tmp_path):
    ckpt = tmp_path / "run" / "checkpoints" / "iteration_000001"
    ckpt.mkdir(parents=True)
    (ckpt / "marker").write_text("kept")
    err = one_line_error(capsys, ["train", "--config", str(CONFIG), "--out", str(tmp_path / "run")])
    assert "--resume" in err and (ckpt / "marker").read_text() == "kept"


def test_pifuzz_train_fills_its_run_folder(ray_session, capsys, tmp_path):
    config = write_config(
        tmp_path,
        **{
            "train.envs_per_env_runner": 2,
            "oracle.runs": 2,
            "oracle.reset_episodes": 2,
            "oracle.workers": 1,
            "train.hyperparameters": {"train_batch_size_per_learner": 256, "minibatch_size": 64, "num_epochs": 1},
        },
    )
    pool, out = tmp_path / "pool.parquet", tmp_path / "run"
    assert main(["fuzz", "--config", str(config), "--pairs", "20", "--out", str(pool), "--quiet"]) == 0
    argv = [
        "train",
        "--config",
        str(config),
        "--mode",
        "guided",
        "--iterations",
        "2",
        "--test-frequency",
        "0.5",
        "--verdict",
        "return_solved",
        "--pool",
        str(pool),
        "--out",
        str(out),
        "--quiet",
    ]
    assert main(argv) == 0
    assert "2 iterations" in capsys.readouterr().out
    for name in ("config.yaml", "train-log.parquet", "test-log.parquet", "bugs.parquet"):
        assert (out / name).is_file(), name
    assert list((out / "tb").glob("events.out.tfevents.*"))
    assert (out / "checkpoints" / "iteration_000002" / "algorithm").is_dir()
    resolved = load_config(out / "config.yaml")  # the resolved config, overrides included
    assert resolved.train.iterations == 2 and resolved.oracle.verdict == "return_solved"

    assert train_log_run(out / "train-log.parquet") == ("guided", 0)  # the train log itself names the run
    assert main(["summary", str(out)]) == 0  # the run's own row, read back from its folder
    row = next(line for line in capsys.readouterr().out.splitlines() if line.startswith("| dynamic-obstacles"))
    tests = read_log(out / "test-log.parquet", load_config(out / "config.yaml").domain.build())
    assert row.startswith("| dynamic-obstacles | guided | 0 | 2 (") and len(tests) == 2
    assert f"| {tests[-1].expected_reward:.2f} |" in row and f"| {tests[0].bugs}, {tests[1].bugs} |" in row

    # pifuzz score on the run folder: its newest checkpoint, on the seeds of the last test's expected reward
    assert main(["score", str(out), "--episodes", "2"]) == 0
    scored = capsys.readouterr().out
    assert (
        f"2 episodes from dynamic-obstacles resets (seed 0, greedy actions): return {tests[-1].expected_reward:.2f} "
        in scored
        and "success" in scored
    )

    # The run's checkpoint as the fuzzer's policy: on two workers, the pool its weights give.
    checkpoint, fuzzed = out / "checkpoints" / "iteration_000002", tmp_path / "policy-pool.parquet"
    assert (
        main(
            [
                "fuzz",
                "--config",
                str(config),
                "--pairs",
                "6",
                "--seed",
                "3",
                "--workers",
                "2",
                "--policy",
                str(checkpoint),
                "--out",
                str(fuzzed),
                "--quiet",
            ]
        )
        == 0
    )
    domain = load_config(config).domain.build()
    env = domain.make_env()
    snapshot = load_checkpoint(checkpoint, env.observation_space, env.action_space)
    settings = load_config(config).fuzz.model_copy(update={"pairs": 6})
    by_policy = read_pool(fuzzed)
    assert by_policy.fuzz["policy"] == str(checkpoint) and by_policy.fuzz["counters"]["env_steps"] > 0
    np.testing.assert_array_equal(by_policy.obs, fuzz_on_workers(domain, settings, 3, 2, snapshot).obs)
    assert not np.array_equal(by_policy.obs, fuzz_on_workers(domain, settings, 3, 2, None).obs)


def test_a_filtered_run_tests_with_its_filter_and_checkpoints_it(ray_session, tmp_path):
    """``train.mean_std_filter``: the runners normalise observations; the oracle and checkpoints carry the stats."""
    from pifuzz_rllib.rllib.policy import snapshot_arrays

    config = write_config(
        tmp_path,
        **{
            "train.mean_std_filter": True,
            "train.envs_per_env_runner": 2,
            "oracle.runs": 2,
            "oracle.reset_episodes": 2,
            "oracle.workers": 1,
            "train.hyperparameters": {"train_batch_size_per_learner": 256, "minibatch_size": 64, "num_epochs": 1},
        },
    )
    pool, out = tmp_path / "pool.parquet", tmp_path / "run"
    assert main(["fuzz", "--config", str(config), "--pairs", "10", "--out", str(pool), "--quiet"]) == 0
    assert (
        main(
            [
                "train",
                "--config",
                str(config),
                "--iterations",
                "2",
                "--test-frequency",
                "0.5",
                "--pool",
                str(pool),
                "--out",
                str(out),
                "--quiet",
            ]
        )
        == 0
    )
    assert len(read_log(out / "test-log.parquet", load_config(config).domain.build())) == 2
    env = load_config(config).domain.build().make_env()
    snapshot = load_checkpoint(
        out / "checkpoints" / "iteration_000002" / "algorithm", env.observation_space, env.action_space, True
    )
    assert snapshot.obs_filter["running_stats"][0]["num_pushes"] >= 512  # both iterations' observations
    # The run's checkpoint folder itself names the policy too: the same module, weights and filter stats.
    run_checkpoint = load_checkpoint(out / "checkpoints" / "iteration_000002", env.observation_space, env.action_space)
    assert tensor_table(snapshot_arrays(run_checkpoint)).equals(tensor_table(snapshot_arrays(snapshot)))
    assert run_checkpoint.spec == snapshot.spec and run_checkpoint.obs_filter == snapshot.obs_filter

    # It is read from the typed files: without RLlib's (pickled) Algorithm checkpoint, the same policy.
    typed = tmp_path / "typed"
    shutil.copytree(out / "checkpoints" / "iteration_000002", typed, ignore=shutil.ignore_patterns("algorithm"))
    alone = load_checkpoint(typed, env.observation_space, env.action_space)
    assert tensor_table(snapshot_arrays(alone)).equals(tensor_table(snapshot_arrays(snapshot)))
    assert alone.spec == snapshot.spec
    assert alone.obs_filter == snapshot.obs_filter

    # Rows that do not fit the module the config builds are refused in one line, and left as they were.
    changed = yaml.safe_load((typed / "config.yaml").read_text())
    changed["train"]["model"] = {"fcnet_hiddens": [8]}
    (typed / "config.yaml").write_text(yaml.safe_dump(changed))
    rows = (typed / "policy.parquet").read_bytes()
    with pytest.raises(PifuzzError, match="policy.parquet: module/.* does not fit the run's module") as e:
        load_checkpoint(typed, env.observation_space, env.action_space)
    assert "\n" not in str(e.value) and (typed / "policy.parquet").read_bytes() == rows


def test_a_sweep_whose_trial_cannot_fit_the_local_ray_is_refused(ray_session, capsys, tmp_path):
    # learner + 1 env runner + 1 oracle worker = 3 CPUs: on 2 the trial would stay pending forever
    err = one_line_error(capsys, ["sweep", "--config", str(CONFIG), "--seeds", "0", "--out", str(tmp_path / "s")])
    assert "needs 3 CPUs" in err and "has 2" in err and "--env-runners 0" in err
    assert not (tmp_path / "s").exists()


@pytest.mark.parametrize(
    "args, message",
    [
        (["--storage", "s3://bucket/sweep"], "--storage takes a folder every node mounts"),
        (["--storage", "{tmp}/s", "--resume"], "holds no sweep to resume"),
        (["--storage", "{tmp}/s", "--resume", "--config", str(CONFIG), "--seeds", "1"], "drop --config, --seeds"),
        (["--storage", "{tmp}/s"], "--config is required (unless --resume)"),
    ],
)
def test_sweep_storage_and_resume_mistakes_get_one_line(capsys, tmp_path, args, message):
    err = one_line_error(capsys, ["sweep", *(a.format(tmp=tmp_path) for a in args)])
    assert message in err
    assert not (tmp_path / "s").exists()


def test_a_sweep_folder_that_holds_a_sweep_is_not_started_again(capsys, tmp_path):
    (tmp_path / "s" / "tune").mkdir(parents=True)
    err = one_line_error(capsys, ["sweep", "--config", str(CONFIG), "--storage", str(tmp_path / "s")])
    assert "holds a sweep; pass --resume" in err


@pytest.mark.parametrize("name", ["lunar-lander", "goto-object"])
def test_smoke_shrinks_a_trial_and_keeps_the_rest(name):
    from pifuzz_rllib.sweep import SMOKE_PAIRS, smoke

    run = load_config(name)
    small = smoke(run)
    t, hp = small.train, small.train.hyperparameters
    assert (t.iterations, t.test_every, t.checkpoint_every) == (2, 1, 1)  # a test and a checkpoint each iteration
    assert small.fuzz.pairs == SMOKE_PAIRS and small.oracle.runs == 2 and small.oracle.reset_episodes == 2
    assert hp["train_batch_size_per_learner"] <= 256 and hp.get("num_epochs", 1) == 1
    assert hp.get("num_steps_sampled_before_learning_starts", 0) <= 256
    assert hp.keys() == run.train.hyperparameters.keys() and hp["lr"] == run.train.hyperparameters["lr"]
    assert (small.domain, small.train.algorithm, small.seed) == (run.domain, run.train.algorithm, run.seed)


def test_a_config_with_a_base_changes_only_the_keys_it_gives(tmp_path):
    (tmp_path / "a.yaml").write_text("base: lunar-lander\noracle: {runs: 3}\ntrain: {model: {fcnet_hiddens: [8]}}\n")
    (tmp_path / "b.yaml").write_text("base: a.yaml\nseed: 4\n")  # relative to its own folder
    b, shipped = load_config(tmp_path / "b.yaml"), load_config("lunar-lander")
    assert (b.seed, b.oracle.runs, b.train.model["fcnet_hiddens"]) == (4, 3, [8])
    assert b.train.model["fcnet_activation"] == "tanh" and b.oracle.batch == shipped.oracle.batch
    (tmp_path / "c.yaml").write_text("base: d.yaml\n")
    (tmp_path / "d.yaml").write_text("base: c.yaml\n")
    with pytest.raises(PifuzzError, match=r"[cd]\.yaml: base must name another config .* without a cycle"):
        load_config(tmp_path / "c.yaml")
