"""Exact state records for highway-env traffic envs (``intersection``, ``highway``).

highway-env's whole dynamic state is plain Python data: the vehicles on the
road (``road.vehicles``, in order, since the order decides who acts and who
collides first), the env's counters and one numpy ``Generator``. A record
holds it as typed values, so loading one never runs code:

- ``vehicles``: one ``VEHICLE_TYPE`` struct per vehicle, in road order. The
  class is a dotted path that must be one of the domain's ``vehicle_classes``
  (a whitelist; the record never names arbitrary code). Lane indices are
  ``(from, to, id)`` structs, ``id`` nullable (routes use ``None``). Optional
  instance attributes are nullable fields, ``None`` meaning "not set on this
  vehicle": ``DELTA`` (set per instance by ``randomize_behavior``),
  ``is_yielding``/``yield_timer``/``color`` (set by ``RegulatedRoad``),
  ``timer``/``enable_lane_change`` (IDM), ``target_speeds``/``speed_index``
  (MDP ego).
- ``controlled``: the indices of ``env.controlled_vehicles`` in ``vehicles``.
- ``time``, ``steps``, ``done``: the env's counters; ``road_steps``: the
  ``RegulatedRoad`` frame counter (its rules are enforced every few frames),
  ``None`` for a plain ``Road``.
- ``rng``: the env's ``_np_random``. The road draws from the *same* object
  (``road.np_random is env._np_random``; snapshot checks it), and restore and
  reseed keep them one object.
- ``elapsed_steps``: the ``TimeLimit`` counter (-1: no TimeLimit; highway-env
  envs truncate on ``env.time`` themselves).

Derived attributes are rebuilt, not stored: ``road``, ``lane`` (from the
recorded ``lane_index``, not recomputed from the position), ``diagonal``;
``log`` and ``history`` must be empty (no trajectory recording). ``snapshot``
raises if a vehicle, the road or the env carries state the record does not
know, so a silently inexact restore is impossible.

Restore: ``env.reset()`` if the env was never reset (the wrappers need it; it
builds the road network, which is static for these envs; intersection's reset
also runs a 45-frame warm-up, ~160 ms, so it is not repeated), then the
vehicles are rebuilt with their recorded class and every field set, then
counters, the RNG and every reference to the ego (``controlled_vehicles``;
the action and observation types default to ``env.vehicle``).
"""

from __future__ import annotations

import copy
import dataclasses
import warnings
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
import pyarrow as pa

from pifuzz_rllib.core.domains.base import (
    FAILURE,
    RNG_TYPE,
    SUCCESS,
    TIMEOUT,
    Domain,
    StateRecord,
    elapsed_steps,
    rng_from_record,
    rng_record,
    set_elapsed_steps,
    was_reset,
    wrapped_observation,
)
from pifuzz_rllib.core.domains.kinematics import ObserveAfterStep, observed
from pifuzz_rllib.core.errors import NotRelaxable

LANE_TYPE = pa.struct([("from", pa.string()), ("to", pa.string()), ("id", pa.int64())])

VEHICLE_TYPE = pa.struct(
    [
        ("cls", pa.string()),
        ("position", pa.list_(pa.float64())),
        ("heading", pa.float64()),
        ("speed", pa.float64()),
        ("lane_index", LANE_TYPE),
        ("target_lane_index", LANE_TYPE),
        ("target_speed", pa.float64()),
        ("route", pa.list_(LANE_TYPE)),  # null: no route
        ("action", pa.struct([("steering", pa.float64()), ("acceleration", pa.float64())])),
        ("crashed", pa.bool_()),
        ("hit", pa.bool_()),
        ("impact", pa.list_(pa.float64())),  # null: no pending impact
        ("check_collisions", pa.bool_()),
        ("collidable", pa.bool_()),
        ("solid", pa.bool_()),
        ("prediction_type", pa.string()),
        # Optional instance attributes; null means "not set on the instance".
        ("timer", pa.float64()),
        ("enable_lane_change", pa.bool_()),
        ("delta", pa.float64()),
        ("target_speeds", pa.list_(pa.float64())),
        ("speed_index", pa.int64()),
        ("is_yielding", pa.bool_()),
        ("yield_timer", pa.int64()),
        ("has_color", pa.bool_()),
        ("color", pa.list_(pa.float64())),  # null with has_color: color is None
    ]
)

TRAFFIC_STATE_TYPE = pa.struct(
    [
        ("vehicles", pa.list_(VEHICLE_TYPE)),
        ("controlled", pa.list_(pa.int64())),
        ("time", pa.float64()),
        ("steps", pa.int64()),
        ("done", pa.bool_()),
        ("road_steps", pa.int64()),
        ("rng", RNG_TYPE),
        ("elapsed_steps", pa.int64()),
    ]
)

# Instance attribute -> record field, for the optional ones (None = absent).
_OPTIONAL = {
    "timer": "timer",
    "enable_lane_change": "enable_lane_change",
    "DELTA": "delta",
    "target_speeds": "target_speeds",
    "speed_index": "speed_index",
    "is_yielding": "is_yielding",
    "yield_timer": "yield_timer",
}
_REQUIRED = {
    "position",
    "heading",
    "speed",
    "lane_index",
    "target_lane_index",
    "target_speed",
    "route",
    "action",
    "crashed",
    "hit",
    "impact",
    "check_collisions",
    "collidable",
    "solid",
    "prediction_type",
}
_DERIVED = {"road", "lane", "diagonal", "log", "history"}
_NONE = {"goal"}  # highway-env >= 1.12.2: a parking goal, None in these envs (snapshot checks it)
_KNOWN = _REQUIRED | set(_OPTIONAL) | _DERIVED | _NONE | {"color"}
_ROAD_KNOWN = {
    "network",
    "vehicles",
    "objects",
    "np_random",
    "record_history",
    "neighbour_vehicles_connected_lanes",
    "steps",
}


SIMS = ("highway-env", "batched")  # a traffic domain's ``sim`` option: the reference, or its batched simulator


class FlatObservation(gym.wrappers.FlattenObservation):
    """Kinematics observations are (vehicles, features); the policy sees them flat (float32)."""


def class_path(cls: type) -> str:
    return f"{cls.__module__}.{cls.__qualname__}"


def _lane_rec(index: Any) -> dict[str, Any]:
    _from, _to, _id = index
    if not (isinstance(_from, str) and isinstance(_to, str)):
        raise TypeError(f"lane index {index!r}: node names must be strings")
    return {"from": _from, "to": _to, "id": None if _id is None else int(_id)}


def _lane_index(rec: dict[str, Any]) -> tuple[str, str, int | None]:
    return (str(rec["from"]), str(rec["to"]), None if rec["id"] is None else int(rec["id"]))


def _floats(x: Any) -> np.ndarray:
    return np.array([float(v) for v in x], dtype=np.float64)


# Record field -> its Python type, for the optional ones.
_OPTIONAL_TYPE = {
    "timer": float,
    "enable_lane_change": bool,
    "delta": float,
    "speed_index": int,
    "is_yielding": bool,
    "yield_timer": int,
    "target_speeds": _floats,
}


def vehicle_record(v: Any, allowed: dict[str, type]) -> dict[str, Any]:
    """The state of one vehicle as a ``VEHICLE_TYPE`` record (raises on unknown state)."""
    path = class_path(type(v))
    if path not in allowed:
        raise TypeError(f"vehicle class {path} is not one of this domain's {sorted(allowed)}")
    attrs = vars(v)
    unknown = set(attrs) - _KNOWN
    if unknown:
        raise TypeError(f"{path} carries state the traffic record does not know: {sorted(unknown)}")
    missing = _REQUIRED - set(attrs)
    if missing:
        raise TypeError(f"{path} lacks attributes the traffic record needs: {sorted(missing)}")
    if v.log or len(v.history):
        raise ValueError("vehicle log/history are not recorded; disable show_trajectories")
    for name in _NONE & set(attrs):
        if attrs[name] is not None:
            raise ValueError(f"{path}.{name} is set; the traffic record only knows it as None")
    if set(v.action) != {"steering", "acceleration"}:
        raise TypeError(f"{path}: unexpected action keys {sorted(v.action)}")
    rec: dict[str, Any] = {
        "cls": path,
        "position": np.asarray(v.position, dtype=np.float64).copy(),
        "heading": float(v.heading),
        "speed": float(v.speed),
        "lane_index": _lane_rec(v.lane_index),
        "target_lane_index": _lane_rec(v.target_lane_index),
        "target_speed": float(v.target_speed),
        "route": None if v.route is None else [_lane_rec(r) for r in v.route],
        "action": {k: float(v.action[k]) for k in ("steering", "acceleration")},
        "crashed": bool(v.crashed),
        "hit": bool(v.hit),
        "impact": None if v.impact is None else np.asarray(v.impact, dtype=np.float64).copy(),
        "check_collisions": bool(v.check_collisions),
        "collidable": bool(v.collidable),
        "solid": bool(v.solid),
        "prediction_type": str(v.prediction_type),
        "has_color": "color" in attrs,
        "color": None if attrs.get("color") is None else _floats(attrs["color"]),
    }
    for attr, field in _OPTIONAL.items():
        rec[field] = _OPTIONAL_TYPE[field](attrs[attr]) if attr in attrs else None
    return rec


def build_vehicle(road: Any, rec: dict[str, Any], allowed: dict[str, type]) -> Any:
    """A vehicle on ``road`` in the state of ``rec`` (a ``VEHICLE_TYPE`` record)."""
    cls = allowed.get(rec["cls"])
    if cls is None:
        raise ValueError(f"vehicle class {rec['cls']!r} is not one of this domain's {sorted(allowed)}")
    v = cls(road, _floats(rec["position"]), float(rec["heading"]), float(rec["speed"]))
    v.lane_index = _lane_index(rec["lane_index"])
    v.lane = road.network.get_lane(v.lane_index)
    v.target_lane_index = _lane_index(rec["target_lane_index"])
    v.target_speed = float(rec["target_speed"])
    v.route = None if rec["route"] is None else [_lane_index(r) for r in rec["route"]]
    v.action = {k: float(rec["action"][k]) for k in ("steering", "acceleration")}
    v.crashed, v.hit = bool(rec["crashed"]), bool(rec["hit"])
    v.impact = None if rec["impact"] is None else _floats(rec["impact"])
    v.check_collisions, v.collidable = bool(rec["check_collisions"]), bool(rec["collidable"])
    v.solid = bool(rec["solid"])
    v.prediction_type = str(rec["prediction_type"])
    for attr, field in _OPTIONAL.items():
        if rec[field] is None:
            vars(v).pop(attr, None)
        else:
            setattr(v, attr, _OPTIONAL_TYPE[field](rec[field]))
    vars(v).pop("color", None)
    if rec["has_color"]:
        v.color = None if rec["color"] is None else tuple(float(c) for c in rec["color"])
    return v


def _private(obj: Any, name: str) -> str:
    """The mangled name of highway-env's private ego reference on ``obj``."""
    for klass in type(obj).__mro__:
        key = f"_{klass.__name__}__{name}"
        if key in vars(obj):
            return key
    return ""


@dataclasses.dataclass(frozen=True)
class TrafficDomain(Domain):
    """A highway-env domain: exact restore from ``TRAFFIC_STATE_TYPE`` records.

    Relaxation (π-fuzz): remove ``remove`` vehicles other than the ego, drawn
    uniformly without replacement among the other vehicles the ego observes
    (the nearest ``vehicles_count - 1`` of its Kinematics observation, as the
    observation computes them), or among all others if it observes none.
    """

    state_type: ClassVar[pa.StructType] = TRAFFIC_STATE_TYPE
    env_id: ClassVar[str]
    #: The vehicle classes a record may name (the env's ego and traffic classes).
    vehicle_classes: ClassVar[tuple[type, ...]]

    #: Whether surviving to the env's ``duration`` is the task (highway) or a time-out (intersection).
    survival_is_success: ClassVar[bool] = False

    remove: int = 2

    def __post_init__(self) -> None:
        if int(self.remove) < 1:
            raise ValueError(f"remove must be at least 1, got {self.remove}")
        sim = getattr(self, "sim", "highway-env")
        if sim not in SIMS:
            raise ValueError(f"sim must be one of {', '.join(SIMS)}, got {sim!r}")

    # -- env ---------------------------------------------------------------
    def _config(self) -> dict[str, Any]:
        """Config overrides passed to ``gym.make``."""
        return {}

    def batched(self) -> bool:
        return getattr(self, "sim", "highway-env") == "batched"

    # With sim: batched, make_env's env is one slot of the simulator (SimEnv): the fuzzer, check-domain, score
    # and replay step it as they step highway-env's.
    def make_env(self) -> gym.Env:
        return SimEnv(self) if self.batched() else self.reference_env()

    def reference_env(self) -> gym.Env:
        """highway-env's own env with the domain's wrappers (``make_env``'s, unless a simulator replaces it)."""
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=".*is out of date.*")
            env = gym.make(self.env_id, config=self._config())
        return FlatObservation(ObserveAfterStep(env))

    def outcome(self, env: gym.Env, reward: float, terminated: bool, truncated: bool, info: dict) -> str:
        """Crashed or left the road / arrived (intersection) or survived the episode (highway) / the
        episode's ``duration`` (intersection)."""
        if (sim := simulator_of(env)) is not None:
            return sim.outcomes([0], np.array([terminated]))[0]
        u = env.unwrapped
        if any(v.crashed for v in u.controlled_vehicles):
            return FAILURE
        if terminated:
            return SUCCESS if self._arrived(u) else FAILURE
        return SUCCESS if self.survival_is_success else TIMEOUT

    def _arrived(self, u: Any) -> bool:
        """Whether the ego has done the task before the time limit (no such end by default)."""
        return False

    def _allowed(self) -> dict[str, type]:
        return {class_path(c): c for c in self.vehicle_classes}

    # -- snapshot / restore ------------------------------------------------
    def snapshot(self, env: gym.Env) -> StateRecord:
        if (sim := simulator_of(env)) is not None:
            return sim.snapshot(0)
        u = env.unwrapped
        road = u.road
        if road.np_random is not u._np_random:
            raise ValueError("road.np_random is not the env's _np_random; the record keeps one RNG")
        if road.objects:
            raise ValueError("road objects (obstacles, landmarks) are not recorded")
        unknown = set(vars(road)) - _ROAD_KNOWN
        if unknown:
            raise TypeError(f"the road carries state the traffic record does not know: {sorted(unknown)}")
        if road.record_history:
            raise ValueError("trajectory history is not recorded; disable show_trajectories")
        for obj, name in ((u.action_type, "controlled_vehicle"), (u.observation_type, "observer_vehicle")):
            key = _private(obj, name)
            if key and vars(obj)[key] is not None and vars(obj)[key] is not u.vehicle:
                raise ValueError(f"{type(obj).__name__}.{name} is not the ego vehicle")
        allowed = self._allowed()
        vehicles = list(road.vehicles)
        controlled = []
        for c in u.controlled_vehicles:
            idx = [i for i, v in enumerate(vehicles) if v is c]
            if len(idx) != 1:
                raise ValueError("a controlled vehicle is not on the road exactly once")
            controlled.append(idx[0])
        return {
            "vehicles": [vehicle_record(v, allowed) for v in vehicles],
            "controlled": controlled,
            "time": float(u.time),
            "steps": int(u.steps),
            "done": bool(u.done),
            "road_steps": int(road.steps) if "steps" in vars(road) else None,
            "rng": rng_record(u._np_random),
            "elapsed_steps": elapsed_steps(env),
        }

    def _load(self, u: Any, state: StateRecord) -> None:
        """Put the scene of ``state`` on ``u``'s (already built) road."""
        road = u.road
        allowed = self._allowed()
        road.vehicles = [build_vehicle(road, rec, allowed) for rec in state["vehicles"]]
        road.objects = []
        if state["road_steps"] is not None:
            road.steps = int(state["road_steps"])
        else:
            vars(road).pop("steps", None)
        u.controlled_vehicles = [road.vehicles[int(i)] for i in state["controlled"]]
        ego = u.controlled_vehicles[0] if u.controlled_vehicles else None
        for obj, name in ((u.action_type, "controlled_vehicle"), (u.observation_type, "observer_vehicle")):
            key = _private(obj, name)
            if key and vars(obj)[key] is not None:
                vars(obj)[key] = ego
        u.time = float(state["time"])
        u.steps = int(state["steps"])
        u.done = bool(state["done"])
        rng = rng_from_record(state["rng"])
        u._np_random = rng
        road.np_random = rng

    def _restore(self, env: gym.Env, state: StateRecord) -> Any:
        if (sim := simulator_of(env)) is not None:
            return sim.restore(0, state)
        u = env.unwrapped
        if u.road is None or not was_reset(env):  # build the (static) road network once
            env.reset()
        self._load(u, state)
        set_elapsed_steps(env, int(state["elapsed_steps"]))
        return wrapped_observation(env, u.observation_type.observe())

    def reseed(self, env: gym.Env, seed: int) -> None:
        if (sim := simulator_of(env)) is not None:
            sim.reseed(0, seed)
            return
        u = env.unwrapped
        rng = np.random.default_rng(seed)
        u._np_random = rng
        u.road.np_random = rng

    # -- relaxation ---------------------------------------------------------
    def observed_others(self, state: StateRecord) -> list[int]:
        """Indices in ``state["vehicles"]`` of the non-ego vehicles the ego observes."""
        u = _scratch(self)
        self._load(u, state)
        close = observed(u.observation_type)
        controlled = {int(i) for i in state["controlled"]}
        ids = {id(v): i for i, v in enumerate(u.road.vehicles)}
        return sorted(ids[id(v)] for v in close if id(v) in ids and ids[id(v)] not in controlled)

    def relax(self, state: StateRecord, rng: np.random.Generator) -> StateRecord:
        controlled = [int(i) for i in state["controlled"]]
        others = [i for i in range(len(state["vehicles"])) if i not in controlled]
        if not others:
            raise NotRelaxable(f"this {self.name} state has no vehicle besides the ego")
        candidates = self.observed_others(state) or others
        k = min(int(self.remove), len(candidates))
        drop = {candidates[int(j)] for j in rng.choice(len(candidates), size=k, replace=False)}
        keep = [i for i in range(len(state["vehicles"])) if i not in drop]
        new_index = {old: new for new, old in enumerate(keep)}
        return {
            **state,
            "vehicles": [copy.deepcopy(state["vehicles"][i]) for i in keep],
            "controlled": [new_index[i] for i in controlled],
        }


class SimEnv(gym.Env):
    """One env on a one-slot batched simulator (``Domain.batch(1)``), as a gymnasium ``Env``: a traffic domain's
    ``make_env`` with ``sim: batched``. Its steps, observations and records are highway-env's; ``render`` draws
    the current state with highway-env (restored into the domain's reference env)."""

    def __init__(self, domain: Any):
        self.domain, self.sim = domain, domain.batch(1)
        self.observation_space, self.action_space = self.sim.observation_space, self.sim.action_space
        self.render_mode: str | None = None
        self._drawn: Any = None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        return self.sim.reset(0, seed), {}

    def step(self, action: Any):
        obs, reward, terminated, truncated = self.sim.step(np.array([0]), np.array([int(action)]))
        return obs[0], float(reward[0]), bool(terminated[0]), bool(truncated[0]), {}

    def render(self) -> Any:
        if self._drawn is None:
            self._drawn = self.domain.reference_env()
        TrafficDomain._restore(self.domain, self._drawn, self.sim.snapshot(0))
        self._drawn.unwrapped.render_mode = self.render_mode
        return self._drawn.unwrapped.render()


def simulator_of(env: gym.Env) -> Any:
    """The one-slot simulator under ``env`` (a ``SimEnv``, wrapped or not), or None for a highway-env env."""
    u = env.unwrapped
    return u.sim if isinstance(u, SimEnv) else None


_SCRATCH: dict[Any, Any] = {}


def _scratch(d: TrafficDomain) -> Any:
    """A per-process unwrapped env of ``d``, to evaluate records (never stepped)."""
    key = (type(d), tuple(sorted(d.options().items())))
    if key not in _SCRATCH:
        _SCRATCH[key] = d.reference_env().unwrapped
    return _SCRATCH[key]


__all__ = ["SIMS", "TRAFFIC_STATE_TYPE", "VEHICLE_TYPE", "FlatObservation", "SimEnv", "TrafficDomain"]
