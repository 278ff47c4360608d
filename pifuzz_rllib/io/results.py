"""Oracle results and the test log on disk (Parquet).

``oracle-results`` (schema v2): one row per pair of a test:
``pair_id`` int64, ``bug`` bool (under the test's verdict), ``bug_return`` /
``bug_return_solved`` / ``bug_outcome`` bool (under each verdict), ``runs``
int64, ``returns`` / ``returns_relaxed`` list<float64> (r(τ_i) from s and
r(τ'_i) from s', for the runs done), ``outcomes`` / ``outcomes_relaxed``
list<string> (``success``, ``failure`` or ``timeout`` of each of those runs),
``seeds`` list<int64> (the env seed of each run, shared by s and s'),
``env_steps`` int64. Metadata: the header of ``files`` plus ``pifuzz.test``
(JSON: policy, pool, oracle settings with the verdict, and the summary).

``test-log`` (schema v3; v2 is read): one row per test, the data behind the paper's
Fig. 1 and Fig. 2: ``test`` int64, ``iteration`` int64 (training iteration),
``env_steps`` int64 (training env steps so far), ``expected_reward`` float64
(mean undiscounted return of ``reset_episodes`` episodes from ordinary
initial states, ``env.reset(seed)``, NaN if none were run),
``reset_success`` float64 (the share of those episodes that succeeded),
``bugs`` int64 and ``bug_pair_ids`` list<int64> (under the run's verdict),
``bug_pair_ids_by_verdict`` struct<return, return_solved, outcome> of
list<int64> (under each verdict), ``runs`` int64 and ``oracle_env_steps``
int64 (what the test spent), ``wall_time`` float64 (s), ``policy_sha256``
string (the digest of the tested weights and filter stats) and
``duplicate_of`` int64 (the earlier test of the same weights, whose bug
states this test did not add to C again; -1 if none). A v2 log reads with
``policy_sha256`` "" and ``duplicate_of`` -1.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import pyarrow as pa

from pifuzz_rllib.core.domains.base import Domain
from pifuzz_rllib.core.oracle import VERDICTS, PairResult, TestResult
from pifuzz_rllib.io.files import check_domain, header, read_header, read_parquet, write_parquet

RESULTS_KIND, LOG_KIND, SCHEMA_VERSION = "oracle-results", "test-log", 2
LOG_VERSION = 3  # (v2 lacked policy_sha256 and duplicate_of)

RESULTS_SCHEMA = pa.schema(
    [
        ("pair_id", pa.int64()),
        ("bug", pa.bool_()),
        *[(f"bug_{v}", pa.bool_()) for v in VERDICTS],
        ("runs", pa.int64()),
        ("returns", pa.list_(pa.float64())),
        ("returns_relaxed", pa.list_(pa.float64())),
        ("outcomes", pa.list_(pa.string())),
        ("outcomes_relaxed", pa.list_(pa.string())),
        ("seeds", pa.list_(pa.int64())),
        ("env_steps", pa.int64()),
    ]
)
BY_VERDICT = pa.struct([(v, pa.list_(pa.int64())) for v in VERDICTS])


def result_row(r: PairResult) -> dict[str, Any]:
    """One pair's row of an ``oracle-results`` file."""
    row = {k: v for k, v in dataclasses.asdict(r).items() if k != "verdicts"}
    return {**row, **{f"bug_{v}": r.verdicts[v] for v in VERDICTS}, "runs": r.runs}


def write_results(path: str | Path, result: TestResult, domain: Domain, info: dict[str, Any]) -> None:
    """One row per pair of ``result``; ``info`` (policy, pool, settings) goes into the metadata."""
    rows = [result_row(r) for r in result.results]
    meta = header(RESULTS_KIND, SCHEMA_VERSION, domain, test=json.dumps(info, sort_keys=True, default=str))
    write_parquet(path, pa.Table.from_pylist(rows, schema=RESULTS_SCHEMA.with_metadata(meta)))


@dataclasses.dataclass(frozen=True)
class TestRecord:
    """One test of the policy during training (a row of the test log)."""

    __test__ = False  # not a pytest class

    test: int
    iteration: int
    env_steps: int
    expected_reward: float
    reset_success: float
    bugs: int
    bug_pair_ids: list[int]
    bug_pair_ids_by_verdict: dict[str, list[int]]
    runs: int
    oracle_env_steps: int
    wall_time: float
    policy_sha256: str = ""  # the tested weights' digest ("" in a v2 log)
    duplicate_of: int = -1  # the earlier test of the same weights (its bugs were not added to C again), or -1

    @classmethod
    def of(
        cls,
        test: int,
        iteration: int,
        env_steps: int,
        result: TestResult,
        policy_sha256: str = "",
        duplicate_of: int = -1,
    ) -> TestRecord:
        return cls(
            test,
            iteration,
            env_steps,
            result.expected_reward,
            result.reset_success,
            len(result.bugs),
            result.bugs,
            {v: result.bugs_by(v) for v in VERDICTS},
            result.runs,
            result.env_steps,
            result.seconds,
            policy_sha256,
            duplicate_of,
        )


LOG_SCHEMA = pa.schema(
    [
        ("test", pa.int64()),
        ("iteration", pa.int64()),
        ("env_steps", pa.int64()),
        ("expected_reward", pa.float64()),
        ("reset_success", pa.float64()),
        ("bugs", pa.int64()),
        ("bug_pair_ids", pa.list_(pa.int64())),
        ("bug_pair_ids_by_verdict", BY_VERDICT),
        ("runs", pa.int64()),
        ("oracle_env_steps", pa.int64()),
        ("wall_time", pa.float64()),
        ("policy_sha256", pa.string()),
        ("duplicate_of", pa.int64()),
    ]
)
TEST_TIMING = frozenset({"wall_time"})  # wall time: two runs of one command differ only here
LOG_SCHEMA_V2 = pa.schema([f for f in LOG_SCHEMA if f.name not in ("policy_sha256", "duplicate_of")])


def read_log(path: str | Path, domain: Domain) -> list[TestRecord]:
    """The records of a test log (an empty list if there is no file yet)."""
    path = Path(path)
    if not path.exists():
        return []
    meta = read_header(path, LOG_KIND, (2, LOG_VERSION))
    check_domain(path, meta, domain)
    schema = LOG_SCHEMA if meta["schema_version"] == str(LOG_VERSION) else LOG_SCHEMA_V2
    return [TestRecord(**row) for row in read_parquet(path, schema).to_pylist()]


def write_log(path: str | Path, domain: Domain, records: list[TestRecord]) -> None:
    """Write the test log ``records`` to ``path`` atomically."""
    meta = header(LOG_KIND, LOG_VERSION, domain)
    table = pa.Table.from_pylist([dataclasses.asdict(r) for r in records], schema=LOG_SCHEMA.with_metadata(meta))
    write_parquet(path, table)
