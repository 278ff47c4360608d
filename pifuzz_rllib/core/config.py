"""One config object per run, loaded from ``configs/<domain>.yaml`` and validated.

Unknown keys and out-of-range values are errors that name the file and key.
"""

from __future__ import annotations

import dataclasses
import os
from importlib import resources
from pathlib import Path
from typing import Any, Literal

import pydantic
import yaml
from pydantic import BaseModel, ConfigDict, Field

from pifuzz_rllib.core import domains
from pifuzz_rllib.core.errors import PifuzzError
from pifuzz_rllib.core.oracle import OracleSettings
from pifuzz_rllib.core.plugins import is_file_module

SHIPPED = "pifuzz_rllib.configs"  # configs/ at the top of the repository, shipped as this package's data


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class DomainConfig(_Strict):
    name: str = Field(
        description="registered domain name (see `pifuzz_rllib.core.domains.names()`), or a plugin: MODULE:CLASS or "
        "path/to/file.py:CLASS (relative to the config's folder), which is imported (docs/your-domain.md)"
    )
    options: dict[str, Any] = Field(default_factory=dict, description="the domain's dataclass fields")

    @pydantic.field_validator("name")
    @classmethod
    def _known(cls, name: str, info: pydantic.ValidationInfo) -> str:
        """A plugin is imported only from a config the user gives (context ``import_plugins``, default true),
        not from one read out of a data file (a checkpoint's or a run folder's ``config.yaml``)."""
        try:
            if domains.is_spec(name) and not (info.context or {}).get("import_plugins", True):
                domains.named_class(name, "the config")
            else:
                domains.domain_class(name)
        except PifuzzError as e:
            raise ValueError(str(e)) from None
        return name

    @pydantic.model_validator(mode="after")
    def _options_fit(self) -> DomainConfig:
        cls = domains.domain_class(self.name)
        fields = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(self.options) - fields)
        if unknown:
            raise ValueError(f"unknown option(s) {unknown} for domain {self.name!r}; known: {sorted(fields)}")
        pydantic.TypeAdapter(cls).validate_python(self.options)
        return self

    def build(self) -> domains.Domain:
        return domains.get(self.name, **self.options)


class FuzzConfig(_Strict):
    """π-fuzz's settings (Eniser et al. 2022)."""

    pairs: int = Field(gt=0, description="pool size |D|: pairs (s', s) to find")
    ct: float = Field(ge=0, description="CT: keep a state if its obs is farther than this (L2) from every pool state")
    fmb: int = Field(ge=2, description="FMB: a mutation takes between 1 and FMB-1 actions")
    p_seed: float = Field(0.8, ge=0, le=1, description="probability to mutate a pool seed, not a fresh reset state")
    p_policy: float = Field(0.2, ge=0, le=1, description="probability that a mutation action is the policy's")
    workers: int = Field(1, ge=1, description="fuzzer runs in parallel on Ray; the pool is their union")
    guard: bool = Field(
        False,
        description="keep only states that pass the domain's π-fuzz guard (lunar-lander: "
        "the lander at least H/6 above the pad)",
    )
    solvable_by: str | None = Field(
        None,
        description="keep only states from which this reference policy (MODULE:FUNCTION or checkpoint) "
        "succeeds in at least one of solvable_runs runs",
    )
    solvable_runs: int = Field(3, ge=1, description="M: runs of the solvable_by policy per candidate state")
    search: Literal["plain", "solvable"] = Field(
        "plain",
        description="plain: π-fuzz's search (every novel state is a seed); solvable: mutate only the states that "
        "passed solvable_by (and the first reset state), by walks of up to solvable_fmb-1 actions of which the "
        "solvable_by policy takes p_reference (docs/method.md)",
    )
    p_reference: float = Field(
        0.5, ge=0, le=1, description="solvable search: probability that a mutation action is the solvable_by policy's"
    )
    solvable_fmb: int | None = Field(
        None,
        ge=2,
        description="solvable search: its mutations take 1 to solvable_fmb-1 actions (none: fmb); longer walks "
        "reach novel states, and the reference policy's moves keep them recoverable",
    )
    seconds: float | None = Field(
        None, gt=0, description="time budget: end the fuzz after this many seconds with the pairs found so far"
    )
    stall_iterations: int = Field(
        100_000,
        gt=0,
        description="give up after this many candidates in a row without a new pair (CT too high), counted in "
        "rounds of 100 per worker; the pairs found so far are kept",
    )

    @pydantic.model_validator(mode="after")
    def _solvable_search_has_its_policy(self) -> FuzzConfig:
        if self.search == "solvable" and self.solvable_by is None:
            raise ValueError("fuzz.search: solvable searches from the states a policy solves: set fuzz.solvable_by")
        return self


class OracleConfig(_Strict):
    """The test oracle and its Ray workers."""

    runs: int = Field(5, ge=1, description="N: paired runs from s and s' per pair")
    discount: float = Field(1.0, gt=0, le=1, description="γ of the return; 1: undiscounted")
    greedy: bool = Field(True, description="greedy actions (argmax / mean), or sampled ones")
    early_exit: bool = Field(True, description="stop a pair at its first run by which every verdict is settled")
    verdict: Literal["return", "return_solved", "outcome"] = Field(
        "return",
        description="the verdict that counts (the bugs of a test, and what enters C): the paper's "
        "r(τ'_i) < r(τ_i) for all i; that and every run from s solved; or success from s and not from s'",
    )
    batch: int = Field(64, ge=2, description="live episodes per worker, stepped in lockstep")
    workers: int | None = Field(
        None, ge=1, description="K oracle workers; default: as many as the free CPUs of the cluster hold"
    )
    num_cpus: float = Field(1.0, ge=0, description="CPUs each worker reserves")
    resources: dict[str, float] = Field(default_factory=dict, description="custom resources, e.g. {oracle: 1}")
    start_timeout: float = Field(
        120.0, gt=0, description="seconds the workers may take to be placed (an autoscaler's node boot included)"
    )
    reset_episodes: int = Field(20, ge=0, description="episodes from ordinary resets for the expected reward")
    retries: int = Field(
        3, ge=0, description="worker deaths each test survives (its own budget): a dead worker's shard is redone"
    )
    stall_timeout_s: float = Field(
        900.0, gt=0, description="give a test up when no pair is settled for this long (a hung or lost worker)"
    )

    def settings(self, seed: int) -> OracleSettings:
        return OracleSettings(
            runs=self.runs,
            seed=seed,
            discount=self.discount,
            greedy=self.greedy,
            early_exit=self.early_exit,
            batch=self.batch,
            verdict=self.verdict,
        )


class EgoAttentionConfig(_Strict):
    """An ego-attention encoder over highway-env's Kinematics rows (``pifuzz_rllib.rllib.attention``)."""

    features: int = Field(gt=0, description="features per vehicle row; the first must be highway-env's presence")
    embed: int = Field(64, gt=0, description="embedding and attention width (rl-agents: 64)")
    heads: int = Field(2, gt=0, description="attention heads (rl-agents: 2)")

    @pydantic.model_validator(mode="after")
    def _heads_divide_embed(self):
        if self.embed % self.heads:
            raise ValueError(f"embed {self.embed} is not a multiple of heads {self.heads}")
        return self


class TrainConfig(_Strict):
    """Testing-guided training (the paper's Algorithm 1) on an RLlib learner."""

    algorithm: Literal["PPO", "DQN"] = Field(description="the RLlib algorithm (paper: DQN for goto-object, else PPO)")
    iterations: int = Field(gt=0, description="L: training iterations of the run")
    test_frequency: float = Field(0.02, gt=0, le=1, description="f: test the policy every L·f iterations")
    alpha: float = Field(0.5, ge=0, le=1, description="α of p* = α(1 − Δ) (paper: 0.5; 0.35 for goto-object)")
    window: int = Field(100, ge=2, description="k: p* uses the returns of the last k ordinary-start episodes")
    pstar_normalisation: Literal["paper", "max_abs"] = Field(
        "paper", description="M of r̂ = r / M in p*: the paper's max r, or max |r| (see pifuzz_rllib.core.pstar)"
    )
    starts_batch: int = Field(
        256, ge=1, description="states of C pre-sampled and broadcast to the runners each iteration"
    )
    checkpoint_every: int = Field(10, ge=1, description="iterations between checkpoints (and at the end)")
    max_empty_iterations: int = Field(
        100,
        ge=1,
        description="RLlib iterations in a row that may sample nothing (env runners down, being restarted) before "
        "the run stops; such iterations never count as iterations",
    )
    env_runners: int = Field(1, ge=0, description="RLlib env runners (0: sample on the driver)")
    envs_per_env_runner: int = Field(4, ge=1, description="sub-envs per env runner")
    model: dict[str, Any] = Field(
        default_factory=dict,
        description="RLlib DefaultModelConfig fields, e.g. fcnet_hiddens (checked by rllib.algo_config.check_model)",
    )
    mean_std_filter: bool = Field(False, description="normalise observations with RLlib's MeanStdFilter connector")
    ego_attention: EgoAttentionConfig | None = Field(None, description="the encoders: ego-attention, not an MLP")
    hyperparameters: dict[str, Any] = Field(default_factory=dict, description="AlgorithmConfig.training() arguments")
    pool: str | None = Field(None, description="pair pool D (Parquet); none: fuzz one before training")

    @property
    def test_every(self) -> int:
        """L·f rounded, at least 1: the iterations between two tests."""
        return max(1, round(self.iterations * self.test_frequency))


class RunConfig(_Strict):
    domain: DomainConfig
    fuzz: FuzzConfig
    oracle: OracleConfig = Field(default_factory=OracleConfig)
    train: TrainConfig | None = None
    seed: int = Field(0, ge=0, description="seeds everything in the run")

    @pydantic.model_validator(mode="after")
    def _guard_exists(self) -> RunConfig:
        if self.fuzz.guard and not domains.domain_class(self.domain.name).has_guard:
            raise ValueError(f"fuzz.guard: domain {self.domain.name!r} has no π-fuzz guard")
        return self


def _where(loc: tuple) -> str:
    return ".".join(str(p) for p in loc) or "(top level)"


def shipped_configs() -> list[str]:
    """The names of the configs that ship with the package (``configs/<name>.yaml``)."""
    return sorted(f.name.removesuffix(".yaml") for f in resources.files(SHIPPED).iterdir() if f.name.endswith(".yaml"))


def config_text(spec: str | Path) -> str:
    """The text of the config at the path ``spec``, or of the shipped config named ``spec`` (``lunar-lander``)."""
    path = Path(spec)
    if not path.exists() and not path.suffix and path.name == str(spec):
        shipped = resources.files(SHIPPED) / f"{spec}.yaml"
        if shipped.is_file():
            return shipped.read_text()
        raise PifuzzError(f"{spec}: no such config file, nor a shipped config ({', '.join(shipped_configs())})")
    return path.read_text()


def _read_raw(path: str | Path, seen: tuple[str, ...] = ()) -> dict:
    """The mapping of the config at ``path``; one with ``base: OTHER`` is OTHER's, with its own keys merged over it."""
    try:
        raw = yaml.safe_load(config_text(path))
    except FileNotFoundError:
        raise PifuzzError(f"{path}: config file not found") from None
    except (OSError, UnicodeDecodeError) as e:
        raise PifuzzError(f"{path}: cannot read config: {e}") from None
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        at = f" at line {mark.line + 1}" if mark else ""
        raise PifuzzError(f"{path}: not valid YAML{at}") from None
    if not isinstance(raw, dict):
        raise PifuzzError(f"{path}: a config must be a YAML mapping")
    _plugin_near(raw, path)
    if "base" not in raw:
        return raw
    base, seen = raw.pop("base"), (*seen, str(Path(path).resolve()))
    near = Path(path).parent / str(base)
    spec = near if near.is_file() else base
    if not isinstance(base, str) or str(Path(spec).resolve()) in seen:
        raise PifuzzError(f"{path}: base must name another config (a shipped name or a path), without a cycle")
    return _merge(_read_raw(spec, seen), raw)


def _plugin_near(raw: dict, path: str | Path) -> None:
    """Make a ``domain.name`` that names a plugin file (``file.py:CLASS``) relative to the config's folder."""
    domain = raw.get("domain")
    name = domain.get("name") if isinstance(domain, dict) else None
    if not (isinstance(name, str) and Path(path).is_file() and domains.is_spec(name)):
        return
    module, _, cls = name.rpartition(":")
    if is_file_module(module) and not Path(module).is_absolute():
        domain["name"] = f"{os.path.normpath(Path(path).parent / module)}:{cls}"


def _merge(base: dict, top: dict) -> dict:
    """``top`` over ``base``: mappings merge key by key, anything else replaces."""
    out = dict(base)
    for k, v in top.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def load_config(
    path: str | Path, flags: dict[str, str] | None = None, *, import_plugins: bool = True, **overrides: Any
) -> RunConfig:
    """Read and validate a run config (a path, or a shipped config's name); ``overrides`` are dotted keys, e.g.
    ``{"fuzz.pairs": 10}``. ``flags`` names where an override came from (``{"oracle.runs": "--runs"}``): an error
    in an overridden value names the flag, not the file. A config may start from another with ``base:
    NAME_OR_PATH`` (a relative path is relative to the config's folder) and change some of its keys. With
    ``import_plugins=False`` (a config read out of a data file) a plugin domain it names must have been named by
    the user already (``domains.named_class``): reading it imports nothing."""
    return _configured(_read_raw(path), str(path), flags, import_plugins, overrides)


def domain_config(
    name: str, options: dict | None = None, fuzz: dict | None = None, flags: dict[str, str] | None = None, **overrides
) -> RunConfig:
    """The run config of a domain named without a config file (a plugin, ``MODULE:CLASS``): the domain with
    ``options`` (none: its own defaults), the fuzz section ``fuzz`` (e.g. a pool's settings; none: only what
    ``overrides`` set), the oracle's defaults and seed 0, with ``overrides`` and ``flags`` as ``load_config``
    takes them."""
    raw = {"domain": {"name": name, "options": dict(options or {})}, "fuzz": dict(fuzz or {})}
    return _configured(raw, name, flags, True, overrides)


def _configured(raw: dict, path: str, flags: dict[str, str] | None, import_plugins: bool, overrides: dict):
    """``raw`` with the dotted ``overrides`` set, validated as a ``RunConfig`` (``path`` names it in errors)."""
    for dotted, value in overrides.items():
        node = raw
        *parents, leaf = dotted.split(".")
        for p in parents:
            node = node.setdefault(p, {})
            if not isinstance(node, dict):
                raise PifuzzError(f"{path}: override {dotted}: {p} is not a mapping")
        node[leaf] = value
    names = {k: v for k, v in (flags or {}).items() if k in overrides}
    return validate(RunConfig, raw, path, names, {"import_plugins": import_plugins})


def _flagged(loc: tuple, msg: str, flags: dict[str, str]) -> str | None:
    """The error as the flag behind it: the overridden key at ``loc``, or the one a section's check names first
    (``fuzz.guard: ...``); None if no flag set it."""
    key = _where(loc)
    if key in flags:
        return f"{flags[key]}: {msg}"
    named, sep, rest = msg.partition(": ")  # a model check's message starts with the key it is about
    if sep and named in flags and (not loc or named.startswith(key + ".")):
        return f"{flags[named]}: {rest}"
    return None


def validate(
    model: type[BaseModel], raw: dict, where: str, flags: dict[str, str] | None = None, context: dict | None = None
):
    """``model`` from ``raw`` (validated with ``context``), or a one-line ``PifuzzError`` naming ``where`` and the
    key (or, for a key in ``flags``, the command-line flag that set it)."""
    try:
        return model.model_validate(raw, context=context)
    except pydantic.ValidationError as e:
        err = e.errors()[0]
        got = f" (got {err['input']!r})" if "input" in err and not isinstance(err["input"], dict) else ""
        msg = err["msg"].removeprefix("Value error, ")
        flagged = _flagged(tuple(err["loc"]), msg, flags or {})
        if flagged is not None:
            raise PifuzzError(f"{flagged}{got}") from None
        raise PifuzzError(f"{where}: {_where(err['loc'])}: {msg}{got}") from None


def to_yaml(config: RunConfig) -> str:
    """The fully resolved config, as written next to a run's outputs (a plugin file by its absolute path, so the
    config names it from any folder)."""
    raw = config.model_dump(mode="json")
    module, _, cls = raw["domain"]["name"].rpartition(":")
    if is_file_module(module):
        raw["domain"]["name"] = f"{Path(module).resolve()}:{cls}"
    return yaml.safe_dump(raw, sort_keys=False)
