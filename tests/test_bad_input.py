"""Bad input across the commands, as one table: each case gets one line naming the problem, its exit code, no
traceback, nothing on disk changed, and no Ray started (every case is refused before any work)."""

from __future__ import annotations

import hashlib
import pickle
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from pifuzz_rllib.cli import main
from pifuzz_rllib.core.config import FuzzConfig, load_config
from pifuzz_rllib.core.fuzzer import fuzz
from pifuzz_rllib.distributed import session
from pifuzz_rllib.io.pool import write_pool

POLICIES = """
def forward(obs):
    return 2

def seven(obs):
    return 7

def crashes(obs):
    raise ValueError("no such layer")
"""


class Ran:
    """Unpickling this writes ``path``: what a crafted ``class_and_ctor_args.pkl`` can do."""

    def __init__(self, path: Path):
        self.path = str(path)

    def __reduce__(self):
        return exec, (f"open({self.path!r}, 'w').write('code from a pickle ran')",)


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("bad-input")
    goto = load_config("goto-object").domain.build()  # the shipped options: Discrete(4) actions
    write_pool(root / "goto.parquet", fuzz(goto, FuzzConfig(pairs=6, ct=1.0, fmb=10), seed=0))
    (root / "policies.py").write_text(POLICIES)
    (root / "kept.parquet").write_bytes(b"precious")
    (root / "notarun").mkdir()
    (root / "notarun" / "notes.txt").write_text("mine")
    (root / "partial-run" / "checkpoints" / ".iteration_000002.tmp").mkdir(parents=True)  # a write that died
    (root / "partial-run" / "config.yaml").write_text("domain: {name: dynamic-obstacles}\n")
    (root / "afile").write_text("a file")
    (root / "evil").mkdir()
    (root / "evil" / "class_and_ctor_args.pkl").write_bytes(pickle.dumps(Ran(root / "evil-ran")))
    pq.write_table(pa.table({"x": [1]}), root / "other.parquet")
    return root


def tree(root: Path) -> dict[str, str]:
    """Every path under ``root`` with the SHA-256 of its bytes (folders: "dir")."""
    return {
        str(p.relative_to(root)): "dir" if p.is_dir() else hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(root.rglob("*"))
    }


POOL, FORWARD, NEW = "{root}/goto.parquet", "{root}/policies.py:forward", ["--out", "{root}/new.parquet"]
FUZZ, TEST = ["fuzz", "--config", "goto-object"], ["test", "--pool", POOL]
TRAIN = ["train", "--config", "dynamic-obstacles"]
EXISTS = "kept.parquet: exists already; pass --force"
CASES = [
    # (argv, fragment of the one line, exit code)
    (FUZZ + ["--pairs", "5", "--out", "{root}/kept.parquet"], EXISTS, 2),
    (TEST + ["--policy", FORWARD, "--out", "{root}/kept.parquet"], EXISTS, 2),
    (FUZZ + ["--out", "{root}/missing/pool.parquet"], "output folder does not exist", 2),
    (FUZZ + ["--out", "{root}/notarun"], "notarun: is a folder; --out names a file", 2),
    (FUZZ + ["--pairs", "0", *NEW], "--pairs: Input should be greater than 0 (got 0)", 2),
    (FUZZ + ["--guard", *NEW], "--guard: domain 'goto-object' has no π-fuzz guard", 2),
    (["fuzz", "--config", "no-such-config", *NEW], "no-such-config: no such config file, nor a shipped config", 2),
    (FUZZ + ["--policy", "{root}/evil", *NEW], "evil: is an RLlib checkpoint", 2),
    (TEST + ["--policy", FORWARD, "--runs", "0", *NEW], "--runs: Input should be greater than or equal to 1", 2),
    (TEST + ["--policy", FORWARD, "--discount", "2", *NEW], "--discount: Input should be less than or equal to 1", 2),
    (
        TEST + ["--policy", "pifuzz_rllib.examples.heuristics:lunar_lander", *NEW],
        "is written for lunar-lander, not for this pool's domain goto-object",
        2,
    ),
    (
        TEST + ["--policy", "{root}/policies.py:seven", *NEW],
        "policy action 7 is outside the action space Discrete(4) (actions 0 to 3)",
        2,
    ),
    (TEST + ["--policy", "{root}/policies.py:crashes", *NEW], "raised ValueError: no such layer", 2),
    (TEST + ["--policy", "{root}/evil", *NEW], "refused unless you trust it: pass --trust-pickled-checkpoint", 2),
    (["test", "--pool", "{root}/other.parquet", "--policy", FORWARD, *NEW], "not a pair-pool file", 2),
    (TEST + ["--config", "lunar-lander", "--policy", FORWARD, *NEW], "pair-pool of domain 'goto-object'", 2),
    (TRAIN + ["--test-frequency", "2", "--out", "{root}/run"], "--test-frequency: Input should be less than or", 2),
    (TRAIN + ["--out", "{root}/notarun"], "notarun: exists and is not a pifuzz train run folder (it holds notes", 2),
    (TRAIN + ["--resume", "--out", "{root}/partial-run"], "partial-run: no checkpoint to resume from", 2),
    (TRAIN + ["--out", "{root}/afile"], "afile: is a file; --out names a run folder", 2),
    (["replay", "--pool", POOL, "--pair", "99", "--policy", FORWARD, "--out", "{root}/r.gif"], "no pair 99", 2),
    (["score", FORWARD, "--config", "goto-object", "--episodes", "0"], "--episodes must be at least 1, got 0", 2),
]


@pytest.mark.parametrize("argv, fragment, code", CASES, ids=[f"{c[0][0]}-{i}" for i, c in enumerate(CASES)])
def test_bad_input_gets_one_line_its_exit_code_and_changes_nothing(files, capsys, monkeypatch, argv, fragment, code):
    def no_ray(*args, **kwargs):
        raise AssertionError("Ray was started: the input was not refused before the work")

    monkeypatch.setattr(session, "start_ray", no_ray)
    before = tree(files)
    assert main([a.format(root=files) for a in argv]) == code
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pifuzz: error: ") and "Traceback" not in err, err
    assert fragment in lines[0]
    assert tree(files) == before  # nothing written, nothing removed, and no code from a pickle ran


def test_the_table_spans_the_commands():
    assert len(CASES) >= 15 and {c[0][0] for c in CASES} >= {"fuzz", "test", "train", "replay", "score"}
