"""deploy/: every manifest parses and has its required fields, and the names the manifests use (the oracle
resource, the config and entrypoint, the Ray version, the image's project path) are the ones the code and
the configs use. A renamed resource, config or path fails here."""

from __future__ import annotations

import json
import re
import shlex
from fnmatch import fnmatch
from pathlib import Path

import pytest
import ray
import yaml

from pifuzz_rllib.cli import parser
from pifuzz_rllib.core.config import load_config
from pifuzz_rllib.sweep import trial_resources

DEPLOY = Path("deploy")
RAYJOB = DEPLOY / "kuberay" / "rayjob.yaml"


def load(path: Path) -> dict:
    return yaml.safe_load(path.read_text())


@pytest.fixture(scope="module")
def job() -> dict:
    return load(RAYJOB)


@pytest.fixture(scope="module")
def entrypoint(job):
    """The RayJob's `pifuzz sweep` as the CLI parses it, and the run config it names."""
    words = shlex.split(job["spec"]["entrypoint"])
    assert words[:2] == ["pifuzz", "sweep"]
    args = parser().parse_args(words[1:])
    return args, load_config(args.config)  # the path inside the image is the checkout's (see the Dockerfile)


def group(job: dict, name: str) -> dict:
    [g] = [g for g in job["spec"]["rayClusterSpec"]["workerGroupSpecs"] if g["groupName"] == name]
    return g


def start_resources(g: dict) -> dict[str, float]:
    """What a group's `ray start` offers: num-cpus and the custom resources (KubeRay's quoted JSON)."""
    params = g["rayStartParams"]
    custom = json.loads(json.loads(params["resources"])) if "resources" in params else {}
    return {"CPU": float(params["num-cpus"]), **custom}


def test_the_cluster_launcher_config_is_valid_for_ray_and_has_the_three_node_types():
    from ray.autoscaler._private.util import prepare_config, validate_config

    config = load(DEPLOY / "cluster.yaml")
    validate_config(prepare_config(config))  # Ray's own schema (ray-schema.json) and checks
    types = config["available_node_types"]
    assert set(types) == {"head", "learner", "oracle"} and config["head_node_type"] == "head"
    assert config["auth_mode"] == "token"
    for name in ("learner", "oracle"):
        assert 0 <= types[name]["min_workers"] < types[name]["max_workers"] <= config["max_workers"]
    assert types["learner"]["resources"]["CPU"] > 0
    assert any("pip install -e ~/pifuzz-rllib" in c for c in config["setup_commands"])
    assert config["file_mounts"]["~/pifuzz-rllib"] == "."


def test_the_oracle_nodes_offer_the_resource_the_cluster_config_asks_for(entrypoint, job):
    _, run = entrypoint
    assert run.oracle.resources == {"oracle": 1.0} and run.oracle.num_cpus == 0
    launcher = load(DEPLOY / "cluster.yaml")["available_node_types"]
    for offers, others in (
        (launcher["oracle"]["resources"], [launcher["learner"]["resources"], launcher["head"]["resources"]]),
        (start_resources(group(job, "oracle")), [start_resources(group(job, "learner"))]),
    ):
        assert offers["CPU"] == 0 and all(offers.get(k, 0) >= v for k, v in run.oracle.resources.items())
        assert all(k not in o for o in others for k in run.oracle.resources)  # only the oracle nodes offer it


def test_the_rayjob_runs_a_pifuzz_sweep_on_autoscaled_groups_with_token_auth(entrypoint, job):
    args, run = entrypoint
    assert (job["apiVersion"], job["kind"]) == ("ray.io/v1", "RayJob")
    spec = job["spec"]["rayClusterSpec"]
    assert spec["authOptions"] == {"mode": "token"} and spec["enableInTreeAutoscaling"] is True
    assert spec["rayVersion"] == ray.__version__
    assert args.storage.startswith("/shared/") and args.pool.startswith("/shared/")
    groups = [spec["headGroupSpec"], *spec["workerGroupSpecs"]]
    images = {c["image"] for g in groups for c in g["template"]["spec"]["containers"]}
    assert len(images) == 1
    for g in groups:
        [container] = g["template"]["spec"]["containers"]
        assert container["resources"]["requests"]["cpu"] == container["resources"]["limits"]["cpu"]
        assert {"name": "shared", "mountPath": "/shared"} in container["volumeMounts"]
    for name in ("learner", "oracle"):
        g = group(job, name)
        assert g["minReplicas"] <= g["replicas"] <= g["maxReplicas"] and g["minReplicas"] < g["maxReplicas"]
    # Every bundle of a trial fits a node of its group: the learner and env runners a learner node,
    # each oracle worker an oracle node.
    learner, oracle = start_resources(group(job, "learner")), start_resources(group(job, "oracle"))
    for bundle in trial_resources(run, args.workers):
        node = oracle if set(bundle) & set(run.oracle.resources) else learner
        assert all(node.get(k, 0) >= v for k, v in bundle.items() if v), bundle


def test_the_image_is_rays_own_for_the_pinned_version_with_the_project_where_the_entrypoint_looks(entrypoint):
    text = (DEPLOY / "Dockerfile").read_text()
    [base] = re.findall(r"^FROM (\S+)", text, re.M)
    assert base.startswith(f"rayproject/ray:{ray.__version__}-")
    [workdir] = re.findall(r"^WORKDIR (\S+)", text, re.M)
    assert re.search(r"^COPY .* \.\s*$", text, re.M) and re.search(r"^RUN pip install .*-e \.\s*$", text, re.M)
    args, _ = entrypoint
    # The entrypoint runs in WORKDIR, where COPY put the checkout: its config must be a file of the checkout
    # (relative, not climbing out with "..") that .dockerignore does not leave out of the image.
    config, ignored = Path(args.config), dockerignore_patterns(Path(".dockerignore"))
    assert not config.is_absolute() and ".." not in config.parts and config.is_file(), (
        f"{args.config} is no file of the checkout, so not {workdir}/{args.config} in the image"
    )
    assert not dockerignored(config, ignored), f"{args.config} is left out of the image by .dockerignore"
    assert ".venv" in ignored


def dockerignore_patterns(path: Path) -> list[str]:
    """The patterns of a .dockerignore file (no blank lines, no comments)."""
    lines = (line.strip() for line in path.read_text().splitlines())
    return [line for line in lines if line and not line.startswith("#")]


def dockerignored(path: Path, patterns: list[str]) -> bool:
    """Whether a .dockerignore with ``patterns`` (no ``!`` exceptions) leaves ``path`` (relative to the build
    context) out: a pattern matching the path or a folder on it, ``**/`` matching any depth."""
    assert not any(p.startswith("!") for p in patterns), "exceptions are not handled here"
    prefixes = [Path(*path.parts[: k + 1]).as_posix() for k in range(len(path.parts))]
    return any(
        fnmatch(prefix, pattern) or fnmatch(prefix, pattern.removeprefix("**/"))
        for prefix in prefixes
        for pattern in patterns
    )


def test_the_scripts_use_token_auth_and_stop_only_their_own_head():
    for script in ("local-head.sh", "submit.sh"):
        assert re.search(r"RAY_AUTH_MODE=\"?(\$\{RAY_AUTH_MODE:-)?token", (DEPLOY / script).read_text()), script
    stop = (DEPLOY / "stop-head.sh").read_text()
    assert not re.search(r"^\s*(exec\s+)?ray stop", stop, re.M) and "loopback stop --record" in stop


def test_the_cluster_config_is_the_shipped_one_with_the_oracle_placed_apart():
    cluster, shipped = load_config(DEPLOY / "configs" / "lunar-lander-cluster.yaml"), load_config("lunar-lander")
    placement = {"num_cpus", "resources", "start_timeout"}
    assert cluster.model_dump(exclude={"oracle"}) == shipped.model_dump(exclude={"oracle"})
    assert cluster.oracle.model_dump(exclude=placement) == shipped.oracle.model_dump(exclude=placement)
