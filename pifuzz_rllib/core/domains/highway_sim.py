"""A batched NumPy simulator of highway-env's ``highway-fast-v0``: B envs step together in one call.

highway-env steps one env at a time in per-vehicle Python: every vehicle searches every other for its
neighbours, every pair is tested for a collision, every lane projection is a method call (its maintainer names
these costs in HighwayEnv issue #36). Here the state of B envs is arrays of shape (B, V) (V vehicles, padded),
and each of highway-env's per-vehicle loops is one array operation over all envs and vehicles at once.

It is highway-env, operation for operation, not a model of it. Each function below mirrors the highway-env
method it names (same expressions in the same order, float64 throughout), so that from the same state and the
same actions it gives the same observations, rewards and crashes, bit for bit
(``tests/test_highway_sim.py``). Mirroring holds because numpy's element-wise ``sin``, ``cos``, ``tan``,
``arctan``, ``arcsin``, ``sqrt``, ``power`` and ``%`` equal the scalar calls highway-env makes (checked by that
test on this machine's numpy), and because highway's lanes are straight along x, from (0, 4k) to (10000, 4k):
a lane's local coordinates of (x, y) are exactly (x, y - 4k).

What is not vectorised, and why:

- collisions that pass highway-env's bounding-circle pre-test (a few per frame at most) are decided by
  highway-env's own ``utils.are_polygons_intersecting`` on polygons built by its own ``RoadObject.polygon``;
- an IDM vehicle that is changing lane aborts if another vehicle changes into the same lane close ahead, and
  highway-env decides this vehicle by vehicle, each seeing the targets that vehicles before it in road order
  have just chosen. ``lane_change_policy`` iterates that decision to its fixed point (a few array passes;
  exact, as each vehicle depends only on those before it).

Scope: the highway road (one straight road, ``lanes`` lanes, no road objects), ``IDMVehicle`` traffic without
routes, one ``MDPVehicle`` ego with ``DiscreteMetaAction``, the Kinematics observation of the ``highway``
domain. State records are the ``traffic`` module's (``TRAFFIC_STATE_TYPE``); ``HighwaySim.load`` refuses a
record outside that scope, in one line.
"""

from __future__ import annotations

import dataclasses
import functools
import types
from typing import Any, ClassVar

import numpy as np
from highway_env import utils
from highway_env.envs.common.action import DiscreteMetaAction
from highway_env.road.lane import AbstractLane
from highway_env.vehicle.behavior import IDMVehicle
from highway_env.vehicle.controller import ControlledVehicle, MDPVehicle
from highway_env.vehicle.kinematics import Vehicle
from highway_env.vehicle.objects import RoadObject

from pifuzz_rllib.core.domains.base import FAILURE, SUCCESS, StateRecord, rng_record

IDM_CLS = f"{IDMVehicle.__module__}.{IDMVehicle.__qualname__}"
MDP_CLS = f"{MDPVehicle.__module__}.{MDPVehicle.__qualname__}"
ROAD = ("0", "1")  # highway's one road: nodes "0" -> "1"
LANE_LENGTH = 10000.0  # RoadNetwork.straight_road_network's default length
SPEED_LIMIT = 30.0  # HighwayEnv._create_road's speed limit
ACTIONS = {name: index for index, name in DiscreteMetaAction.ACTIONS_ALL.items()}


def controller_constants() -> dict[str, float]:
    """highway-env's ego controller and vehicle-size constants, read from its classes."""
    ctrl = {
        k: float(getattr(ControlledVehicle, k))
        for k in ("TAU_PURSUIT", "KP_A", "KP_HEADING", "KP_LATERAL", "MAX_STEERING_ANGLE")
    }
    return ctrl | {k: float(getattr(Vehicle, k)) for k in ("LENGTH", "WIDTH", "MAX_SPEED", "MIN_SPEED")}


@dataclasses.dataclass(frozen=True)
class TrafficParams:
    """The constants both traffic simulators read: timing, the shared rewards, the observation's
    ranges, and highway-env's class constants (read when a simulator is built; intersection-v0 sets
    some of IDMVehicle's on the class, and the ``intersection`` domain keeps them off it)."""

    frames: int  # simulation frames per policy step
    dt: float
    duration: float
    policy_period: float  # 1 / policy_frequency: what env.time gains per step
    collision_reward: float
    high_speed_reward: float
    reward_speed_range: tuple[float, float]
    normalize_reward: bool
    features_range: dict[str, tuple[float, float]]
    vehicles_count: int  # rows of the observation
    idm: dict[str, float]
    ctrl: dict[str, float]


@dataclasses.dataclass(frozen=True)
class Params(TrafficParams):
    """The highway-env constants the highway simulation reads, from its classes and the env's config."""

    lanes: int
    right_lane_reward: float

    @classmethod
    def of(cls, config: dict[str, Any], obs_type: Any) -> Params:
        idm = {
            k: float(getattr(IDMVehicle, k))
            for k in (
                "ACC_MAX",
                "COMFORT_ACC_MAX",
                "COMFORT_ACC_MIN",
                "DISTANCE_WANTED",
                "TIME_WANTED",
                "DELTA",
                "POLITENESS",
                "LANE_CHANGE_MIN_ACC_GAIN",
                "LANE_CHANGE_MAX_BRAKING_IMPOSED",
                "LANE_CHANGE_DELAY",
            )
        }
        for klass in (IDMVehicle, MDPVehicle):
            if (klass.LENGTH, klass.WIDTH) != (Vehicle.LENGTH, Vehicle.WIDTH):
                raise ValueError(f"{klass.__name__} has its own size; the batched simulator assumes one")
        sim_f, pol_f = config["simulation_frequency"], config["policy_frequency"]
        if not obs_type.features_range:
            raise ValueError("the env has not observed yet: reset it before building the batched simulator")
        return cls(
            lanes=int(config["lanes_count"]),
            frames=int(sim_f // pol_f),
            dt=1 / sim_f,
            duration=config["duration"],
            policy_period=1 / pol_f,
            collision_reward=config["collision_reward"],
            right_lane_reward=config["right_lane_reward"],
            high_speed_reward=config["high_speed_reward"],
            reward_speed_range=tuple(config["reward_speed_range"]),
            normalize_reward=bool(config["normalize_reward"]),
            features_range={k: tuple(v) for k, v in obs_type.features_range.items()},
            vehicles_count=int(obs_type.vehicles_count),
            idm=idm,
            ctrl=controller_constants(),
        )


def check_scope(config: dict[str, Any], obs_type: Any) -> None:
    """Raise ``ValueError`` (one line) if an env's config or observation is outside what the simulator mirrors."""
    wrong = []
    if config.get("other_vehicles_type") != IDM_CLS:
        wrong.append(f"other_vehicles_type {config.get('other_vehicles_type')}")
    if config.get("action", {}).get("type") != "DiscreteMetaAction" or len(config["action"]) != 1:
        wrong.append(f"action {config.get('action')}")
    if config.get("controlled_vehicles") != 1:
        wrong.append("controlled_vehicles != 1")
    if config.get("offroad_terminal") or config.get("lane_change_reward", 0) != 0:
        wrong.append("offroad_terminal or lane_change_reward")
    if config.get("neighbour_vehicles_connected_lanes") or config.get("manual_control"):
        wrong.append("neighbour_vehicles_connected_lanes or manual_control")
    kin = (
        list(obs_type.features) == ["presence", "x", "y", "vx", "vy"]
        and not obs_type.absolute
        and obs_type.order == "sorted"
        and obs_type.normalize
        and obs_type.clip
        and not obs_type.see_behind
    )
    if not kin:
        wrong.append("observation other than Kinematics presence/x/y/vx/vy, relative, sorted, normalised, clipped")
    if wrong:
        raise ValueError("the batched highway simulator does not cover: " + "; ".join(wrong))


# -- the state of B envs --------------------------------------------------------------------------------------


@dataclasses.dataclass
class Traffic:
    """B envs × V vehicle slots, in road order (``alive`` marks the slots holding a vehicle)."""

    alive: np.ndarray  # (B, V) bool
    x: np.ndarray  # (B, V) float64: position
    y: np.ndarray
    heading: np.ndarray
    speed: np.ndarray
    lane: np.ndarray  # (B, V) int64: lane_index id
    target_lane: np.ndarray
    target_speed: np.ndarray
    steer: np.ndarray  # the vehicle's stored action
    accel: np.ndarray
    crashed: np.ndarray  # (B, V) bool
    hit: np.ndarray
    has_impact: np.ndarray
    impact_x: np.ndarray
    impact_y: np.ndarray
    check: np.ndarray  # check_collisions
    collidable: np.ndarray
    solid: np.ndarray
    idm: np.ndarray  # (B, V) bool: an IDMVehicle (else the MDPVehicle ego)
    timer: np.ndarray  # IDM lane-change timer
    lane_change: np.ndarray  # IDM enable_lane_change
    delta: np.ndarray  # IDM DELTA
    ego: np.ndarray  # (B,) int64: the ego's slot
    speed_index: np.ndarray  # (B,) int64
    target_speeds: np.ndarray  # (B, S) float64
    time: np.ndarray  # (B,) float64
    steps: np.ndarray  # (B,) int64

    #: field kinds: per-vehicle bools and ints (the rest float64), per-env fields ((B,) or (B, S)), and the
    #: fields with a third axis of ``depth`` (a subclass's per-vehicle lists)
    BOOLS: ClassVar[frozenset[str]] = frozenset(
        {"alive", "crashed", "hit", "has_impact", "check", "collidable", "solid", "idm", "lane_change"}
    )
    INTS: ClassVar[frozenset[str]] = frozenset({"lane", "target_lane", "ego", "speed_index", "steps"})
    PER_ENV: ClassVar[frozenset[str]] = frozenset({"ego", "speed_index", "time", "steps"})
    DEEP: ClassVar[frozenset[str]] = frozenset()

    @classmethod
    def empty(cls, b: int, v: int, speeds: int = 3, depth: int = 1) -> Traffic:
        f = {}
        for field in dataclasses.fields(cls):
            name = field.name
            dtype = bool if name in cls.BOOLS else np.int64 if name in cls.INTS else np.float64
            if name == "target_speeds":
                shape: tuple[int, ...] = (b, speeds)
            elif name in cls.PER_ENV:
                shape = (b,)
            else:
                shape = (b, v, depth) if name in cls.DEEP else (b, v)
            f[name] = np.zeros(shape, dtype=dtype)
        return cls(**f)

    def per_vehicle(self) -> dict[str, np.ndarray]:
        """The (B, V[, depth]) arrays, by name."""
        return {k: a for k, a in vars(self).items() if k not in self.PER_ENV and k != "target_speeds"}

    def take(self, rows: np.ndarray, width: int | None = None) -> Traffic:
        """The envs ``rows`` (a copy), with only the first ``width`` vehicle slots if given."""
        narrow = self.per_vehicle() if width is not None else {}
        return type(self)(**{k: a[rows, :width] if k in narrow else a[rows] for k, a in vars(self).items()})

    def put(self, rows: np.ndarray, sub: Traffic) -> None:
        """Write ``sub`` (from ``take``) back into the envs ``rows``."""
        width = sub.x.shape[1]
        narrow = self.per_vehicle()
        for k, a in vars(self).items():
            if k in narrow:
                a[rows, :width] = getattr(sub, k)
            else:
                a[rows] = getattr(sub, k)


# -- highway-env's functions, element-wise ----------------------------------------------------------------------


def not_zero(x: np.ndarray, eps: float = 1e-2) -> np.ndarray:
    """``utils.not_zero``."""
    return np.where(np.abs(x) > eps, x, np.where(x >= 0, eps, -eps))


def wrap_to_pi(x: np.ndarray) -> np.ndarray:
    """``utils.wrap_to_pi``."""
    return ((x + np.pi) % (2 * np.pi)) - np.pi


def lmap(v: np.ndarray, x: tuple[float, float], y: tuple[float, float]) -> np.ndarray:
    """``utils.lmap``."""
    return y[0] + (v - x[0]) * (y[1] - y[0]) / (x[1] - x[0])


def clip(x: Any, low: Any, high: Any) -> np.ndarray:
    """``np.clip(x, low, high)`` (the same values, signed zeros included) without its Python wrapper's cost."""
    return np.minimum(np.maximum(x, low), high)


@functools.cache
def upper_pairs(v: int) -> np.ndarray:
    """(1, v, v) bool: i < j, the pairs ``Road.step`` checks (read-only)."""
    mask = np.triu(np.ones((v, v), dtype=bool), 1)[None]
    mask.flags.writeable = False
    return mask


def py_min(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Python's ``min(a, b)``: ``b`` only if ``b < a``."""
    return np.where(b < a, b, a)


def py_max(a: np.ndarray, b: Any) -> np.ndarray:
    """Python's ``max(a, b)``: ``b`` only if ``b > a``."""
    return np.where(b > a, b, a)


def reachable(x: np.ndarray, y: np.ndarray, lane: np.ndarray) -> np.ndarray:
    """``StraightLane.is_reachable_from``: within two lane widths of lane ``lane``'s centre, along its length."""
    width = AbstractLane.DEFAULT_WIDTH
    lat = y - lane * width
    return (np.abs(lat) <= 2 * width) & (0 <= x) & (x < LANE_LENGTH + AbstractLane.VEHICLE_LENGTH)


def on_lane(x: np.ndarray, y: np.ndarray, lane: np.ndarray | int, margin: float = 0.0) -> np.ndarray:
    """``AbstractLane.on_lane`` for a straight highway lane."""
    lat = y - np.asarray(lane) * AbstractLane.DEFAULT_WIDTH
    return (np.abs(lat) <= AbstractLane.DEFAULT_WIDTH / 2 + margin) & (
        (-AbstractLane.VEHICLE_LENGTH <= x) & (x < LANE_LENGTH + AbstractLane.VEHICLE_LENGTH)
    )


def closest_lane(x: np.ndarray, y: np.ndarray, heading: np.ndarray, lanes: int) -> np.ndarray:
    """``RoadNetwork.get_closest_lane_index`` (``distance_with_heading`` over every lane, first minimum)."""
    angle = np.abs(wrap_to_pi(heading - 0.0))
    dist = [
        ((np.abs(y - k * AbstractLane.DEFAULT_WIDTH) + py_max(x - LANE_LENGTH, 0)) + py_max(0 - x, 0)) + 1.0 * angle
        for k in range(lanes)
    ]
    return np.argmin(np.stack(dist, axis=-1), axis=-1)


def neighbours(t: Traffic, lanes: int) -> tuple[np.ndarray, np.ndarray]:
    """``Road.neighbour_vehicles(i, lane k)`` for every vehicle i and lane k: (front, rear), each (B, V, K), -1 none.

    The front vehicle is the nearest at or ahead of i's x (the last in road order among equals), the rear one
    the nearest behind it (the first among equals), among the vehicles on lane k with a 1 m margin.
    """
    b, v = t.x.shape
    on = t.alive[:, :, None] & on_lane(t.x[:, :, None], t.y[:, :, None], np.arange(lanes), margin=1)  # (B, Vo, K)
    cand = on[:, None, :, :] & ~np.eye(v, dtype=bool)[None, :, :, None]  # (B, V_self, V_other, K)
    xo = np.broadcast_to(t.x[:, None, :, None], cand.shape)
    ahead = t.x[:, :, None, None] <= xo
    fkey = np.where(cand & ahead, xo, np.inf)
    front = np.where(fkey.min(axis=2) < np.inf, v - 1 - np.argmin(fkey[:, :, ::-1, :], axis=2), -1)
    rkey = np.where(cand & ~ahead, xo, -np.inf)
    rear = np.where(rkey.max(axis=2) > -np.inf, np.argmax(rkey, axis=2), -1)
    return front, rear


# the columns of Frame.props
X, SPEED, TARGET, VX, VY, COS, SIN = range(7)


class Frame:
    """What every vehicle reads in one frame's act phase (nothing moves during it), and the IDM/MOBIL models.

    Vehicles are addressed by (env, slot) index arrays of one shape; slot -1 is "no vehicle".
    """

    def __init__(self, t: Traffic, p: Params):
        self.t, self.p = t, p
        cos, sin = np.cos(t.heading), np.sin(t.heading)
        target = np.clip(t.target_speed, 0, SPEED_LIMIT)  # the lane's speed limit, as acceleration() clips
        self.props = np.stack([t.x, t.speed, target, t.speed * cos, t.speed * sin, cos, sin], axis=-1)
        self.front, self.rear = neighbours(t, p.lanes)

    def desired_gap(self, ego: np.ndarray, front: np.ndarray) -> np.ndarray:
        """``IDMVehicle.desired_gap(ego, front)`` (projected), from rows of ``props``."""
        return desired_gap(self.p.idm, ego, front)

    def acceleration(self, env: np.ndarray, delta: np.ndarray, ego: np.ndarray, front: np.ndarray) -> np.ndarray:
        """``IDMVehicle.acceleration(ego_vehicle=ego, front_vehicle=front)`` of a vehicle with exponent ``delta``."""
        e = self.props[env, np.maximum(ego, 0)]
        f = self.props[env, np.maximum(front, 0)]
        acc = idm_acceleration(self.p.idm, delta, e, f, f[..., X] - e[..., X], front >= 0)
        return np.where(ego >= 0, acc, 0.0)

    def mobil(self, env: np.ndarray, me: np.ndarray, lane: np.ndarray) -> np.ndarray:
        """``IDMVehicle.mobil(lane)`` of vehicles (env, me) (routes are out of scope: the acceleration-gain rule)."""
        t, c = self.t, self.p.idm
        delta, own = t.delta[env, me], t.lane[env, me]
        new_pre, new_fol = self.front[env, me, lane], self.rear[env, me, lane]
        old_pre, old_fol = self.front[env, me, own], self.rear[env, me, own]
        nf_a = self.acceleration(env, delta, new_fol, new_pre)
        nf_pred_a = self.acceleration(env, delta, new_fol, me)
        self_pred_a = self.acceleration(env, delta, me, new_pre)
        self_a = self.acceleration(env, delta, me, old_pre)
        of_a = self.acceleration(env, delta, old_fol, me)
        of_pred_a = self.acceleration(env, delta, old_fol, old_pre)
        jerk = self_pred_a - self_a + c["POLITENESS"] * (nf_pred_a - nf_a + of_pred_a - of_a)
        return ~(nf_pred_a < -c["LANE_CHANGE_MAX_BRAKING_IMPOSED"]) & ~(jerk < c["LANE_CHANGE_MIN_ACC_GAIN"])

    def steering(self, lane: np.ndarray) -> np.ndarray:
        """``ControlledVehicle.steering_control(lane)`` of every vehicle, clipped as ``act`` clips it."""
        t = self.t
        return steering_control(self.p.ctrl, t.y - lane * AbstractLane.DEFAULT_WIDTH, t.speed, t.heading, 0.0)


def desired_gap(c: dict[str, float], ego: np.ndarray, front: np.ndarray) -> np.ndarray:
    """``IDMVehicle.desired_gap(ego, front)`` (projected), from rows of a ``Frame.props``-like array."""
    ab = -c["COMFORT_ACC_MAX"] * c["COMFORT_ACC_MIN"]
    dv = (ego[..., VX] - front[..., VX]) * ego[..., COS] + (ego[..., VY] - front[..., VY]) * ego[..., SIN]
    s = ego[..., SPEED]
    return c["DISTANCE_WANTED"] + s * c["TIME_WANTED"] + s * dv / (2 * np.sqrt(ab))


def idm_acceleration(
    c: dict[str, float], delta: np.ndarray, ego: np.ndarray, front: np.ndarray, d: np.ndarray, has_front: np.ndarray
) -> np.ndarray:
    """``IDMVehicle.acceleration``: ``ego`` behind ``front`` (where ``has_front``) at lane distance ``d``."""
    cmax = c["COMFORT_ACC_MAX"]
    ratio = py_max(ego[..., SPEED], 0) / np.abs(not_zero(ego[..., TARGET]))
    acc = cmax * (1 - np.power(ratio, delta))
    return np.where(has_front, acc - cmax * np.power(desired_gap(c, ego, front) / not_zero(d), 2), acc)


def steering_control(
    c: dict[str, float], lateral: np.ndarray, speed: np.ndarray, heading: np.ndarray, future_heading: Any
) -> np.ndarray:
    """``ControlledVehicle.steering_control`` from the lateral offset on the target lane and the lane's heading
    ``TAU_PURSUIT`` ahead, clipped as ``act`` clips it."""
    lateral_speed_command = -c["KP_LATERAL"] * lateral
    heading_command = np.arcsin(clip(lateral_speed_command / not_zero(speed), -1, 1))
    heading_ref = future_heading + clip(heading_command, -np.pi / 4, np.pi / 4)
    heading_rate_command = c["KP_HEADING"] * wrap_to_pi(heading_ref - heading)
    slip_angle = np.arcsin(clip(c["LENGTH"] / 2 / not_zero(speed) * heading_rate_command, -1, 1))
    steering = clip(np.arctan(2 * np.tan(slip_angle)), -c["MAX_STEERING_ANGLE"], c["MAX_STEERING_ANGLE"])
    return clip(steering, -c["MAX_STEERING_ANGLE"], c["MAX_STEERING_ANGLE"])


def speed_to_index(speed: np.ndarray, speeds: np.ndarray) -> np.ndarray:
    """``MDPVehicle.speed_to_index``."""
    x = (speed - speeds[:, 0]) / (speeds[:, -1] - speeds[:, 0])
    return np.clip(np.round(x * (speeds.shape[1] - 1)), 0, speeds.shape[1] - 1).astype(np.int64)


def meta_action(t: Traffic, p: Params, action: np.ndarray, acts: np.ndarray) -> None:
    """``DiscreteMetaAction.act`` → ``MDPVehicle.act(meta-action)`` on each env's ego, where ``acts``."""
    rows = np.flatnonzero(acts)
    if not len(rows):
        return
    e, a = t.ego[rows], action[rows]
    speed = t.speed[rows, e]
    index = t.speed_index[rows].copy()
    faster, slower = a == ACTIONS["FASTER"], a == ACTIONS["SLOWER"]
    index = np.where(faster, speed_to_index(speed, t.target_speeds[rows]) + 1, index)
    index = np.where(slower, speed_to_index(speed, t.target_speeds[rows]) - 1, index)
    change = faster | slower
    index = np.where(change, np.clip(index, 0, t.target_speeds.shape[1] - 1), index)
    t.speed_index[rows] = index
    t.target_speed[rows, e] = np.where(change, t.target_speeds[rows, index], t.target_speed[rows, e])
    for name, step in (("LANE_RIGHT", 1), ("LANE_LEFT", -1)):
        want = a == ACTIONS[name]
        lane = np.clip(t.target_lane[rows, e] + step, 0, p.lanes - 1)
        ok = want & reachable(t.x[rows, e], t.y[rows, e], lane)
        t.target_lane[rows, e] = np.where(ok, lane, t.target_lane[rows, e])


def lane_change_policy(f: Frame, acting: np.ndarray) -> None:
    """``IDMVehicle.change_lane_policy`` of every acting IDM vehicle, in road order.

    A vehicle already changing lane aborts if another vehicle that is not in its target lane targets it too, at
    a distance 0 < d < the desired gap ahead. The other's target is the one it has at the moment this vehicle
    acts: chosen this frame if it comes earlier in road order. That dependency is on earlier vehicles only, so
    iterating the decision from "nobody aborts" reaches highway-env's result after at most V passes.
    """
    t, p = f.t, f.p
    v = t.x.shape[1]
    start = t.target_lane.copy()
    changing = acting & (t.lane != start)
    due = acting & ~changing & (p.idm["LANE_CHANGE_DELAY"] < t.timer)
    t.timer = np.where(due, 0.0, t.timer)
    chosen = start.copy()
    for step in (-1, 1):  # side_lanes: left, then right (right wins if both pass)
        lane = t.lane + step
        ok = due & (lane >= 0) & (lane < p.lanes) & reachable(t.x, t.y, lane) & ~(np.abs(t.speed) < 1)
        env, me = np.nonzero(ok)
        if len(env):
            yes = f.mobil(env, me, lane[env, me])
            chosen[env[yes], me[yes]] = lane[env[yes], me[yes]]
    env, me = np.nonzero(changing)
    if len(env):
        target = start[env, me][:, None]  # (N, 1)
        others = np.arange(v)[None, :]
        d = t.x[env][:, :] - t.x[env, me][:, None]
        gap = f.desired_gap(f.props[env, me][:, None, :], f.props[env])
        close = t.alive[env] & (others != me[:, None]) & (t.lane[env] != target) & (0 < d) & (d < gap)
        earlier = others < me[:, None]
        abort = np.zeros(len(env), dtype=bool)
        for _ in range(v + 1):
            final = chosen.copy()
            final[env[abort], me[abort]] = t.lane[env[abort], me[abort]]
            seen = np.where(earlier, final[env], start[env])
            new = (close & (seen == target)).any(axis=1)
            if (new == abort).all():
                break
            abort = new
        chosen[env[abort], me[abort]] = t.lane[env[abort], me[abort]]
    t.target_lane = np.where(acting, chosen, t.target_lane)


def act(t: Traffic, p: Params) -> None:
    """``Road.act``: every vehicle decides its action (IDM and MOBIL for traffic, the controllers for the ego)."""
    f = Frame(t, p)
    acting = t.alive & t.idm & ~t.crashed
    lane_change_policy(f, acting & t.lane_change)
    steer = f.steering(t.target_lane)
    env, me = np.nonzero(acting)
    delta = t.delta[env, me]
    acc = f.acceleration(env, delta, me, f.front[env, me, t.lane[env, me]])
    target = t.target_lane[env, me]
    acc_target = f.acceleration(env, delta, me, f.front[env, me, target])
    acc = np.where(t.lane[env, me] != target, py_min(acc, acc_target), acc)
    ego = t.alive & ~t.idm
    accel = np.where(ego, p.ctrl["KP_A"] * (t.target_speed - t.speed), t.accel)
    accel[env, me] = np.clip(acc, -p.idm["ACC_MAX"], p.idm["ACC_MAX"])
    t.steer = np.where(acting | ego, steer, t.steer)
    t.accel = accel


def move(t: Traffic, p: Params) -> None:
    """``Vehicle.step`` (with ``IDMVehicle``'s timer) of every vehicle, then ``on_state_update``'s lane."""
    integrate(t, p.ctrl, p.dt)
    t.lane = np.where(t.alive, closest_lane(t.x, t.y, t.heading, p.lanes), t.lane)


def integrate(t: Traffic, c: dict[str, float], dt: float) -> None:
    """``Vehicle.step`` (with ``IDMVehicle``'s timer) of every vehicle, up to ``on_state_update``."""
    t.timer = np.where(t.alive & t.idm, t.timer + dt, t.timer)
    steer = np.where(t.crashed, 0.0, t.steer)
    accel = np.where(t.crashed, -1.0 * t.speed, t.accel)
    accel = np.where(
        t.speed > c["MAX_SPEED"],
        py_min(accel, 1.0 * (c["MAX_SPEED"] - t.speed)),
        np.where(t.speed < c["MIN_SPEED"], py_max(accel, 1.0 * (c["MIN_SPEED"] - t.speed)), accel),
    )
    beta = np.arctan(1 / 2 * np.tan(steer))
    x = t.x + t.speed * np.cos(t.heading + beta) * dt
    y = t.y + t.speed * np.sin(t.heading + beta) * dt
    x = np.where(t.has_impact, x + t.impact_x, x)
    y = np.where(t.has_impact, y + t.impact_y, y)
    crashed = t.crashed | t.has_impact
    heading = t.heading + t.speed * np.sin(beta) / (c["LENGTH"] / 2) * dt
    speed = t.speed + accel * dt
    a = t.alive
    t.x, t.y = np.where(a, x, t.x), np.where(a, y, t.y)
    t.heading, t.speed = np.where(a, heading, t.heading), np.where(a, speed, t.speed)
    t.steer, t.accel = np.where(a, steer, t.steer), np.where(a, accel, t.accel)
    t.crashed = np.where(a, crashed, t.crashed)
    t.has_impact = t.has_impact & ~a


def _polygon_object(x: float, y: float, heading: float, speed: float) -> Any:
    """What ``RoadObject.polygon`` reads of a vehicle, and its ``velocity``."""
    o = types.SimpleNamespace(LENGTH=Vehicle.LENGTH, WIDTH=Vehicle.WIDTH, position=np.array([x, y]), heading=heading)
    o.velocity = speed * np.array([np.cos(heading), np.sin(heading)])
    return o


def separated(t: Traffic, p: Params, e: np.ndarray, i: np.ndarray, j: np.ndarray, margin: float = 1e-6) -> np.ndarray:
    """Pairs that ``are_polygons_intersecting`` surely finds neither intersecting nor about to (for this dt).

    The separating-axis test on each rectangle's two axes, with a's interval swept by the relative
    displacement, as highway-env computes it; a pair counts as separated only with ``margin`` to spare, far
    above the rounding of either computation, so the verdict is the one highway-env reaches.
    """
    hl, hw = Vehicle.LENGTH / 2, Vehicle.WIDTH / 2
    ha, hb = t.heading[e, i], t.heading[e, j]
    ca, sa, cb, sb = np.cos(ha), np.sin(ha), np.cos(hb), np.sin(hb)
    disp_x = (t.speed[e, i] * ca - t.speed[e, j] * cb) * p.dt
    disp_y = (t.speed[e, i] * sa - t.speed[e, j] * sb) * p.dt
    out = np.zeros(len(e), dtype=bool)
    for nx, ny in ((ca, sa), (-sa, ca), (cb, sb), (-sb, cb)):
        ra = hl * np.abs(ca * nx + sa * ny) + hw * np.abs(-sa * nx + ca * ny)
        rb = hl * np.abs(cb * nx + sb * ny) + hw * np.abs(-sb * nx + cb * ny)
        pa = t.x[e, i] * nx + t.y[e, i] * ny
        pb = t.x[e, j] * nx + t.y[e, j] * ny
        min_a, max_a, min_b, max_b = pa - ra, pa + ra, pb - rb, pb + rb
        vp = disp_x * nx + disp_y * ny
        min_a, max_a = np.where(vp < 0, min_a + vp, min_a), np.where(vp < 0, max_a, max_a + vp)
        dist = np.where(min_a < min_b, min_b - max_a, min_a - max_b)
        out |= dist > margin
    return out


def collide(t: Traffic, p: Params) -> None:
    """``Road.step``'s collision checks: every pair i < j in road order, ``RoadObject.handle_collisions(i, j)``.

    highway-env's bounding-circle pre-test runs on all pairs at once (``sqrt(dx² + dy²)`` equals its
    ``np.linalg.norm`` here), then a swept separating-axis test with a margin; the few pairs left are decided
    one by one, in highway-env's order (a later pair's impact overwrites an earlier one's), by highway-env's own
    ``are_polygons_intersecting`` on its own ``RoadObject.polygon``.
    """
    v = t.x.shape[1]
    pair = upper_pairs(v) & t.alive[:, :, None] & t.alive[:, None, :]
    pair &= t.check[:, :, None] | t.check[:, None, :]
    pair &= t.collidable[:, :, None] & t.collidable[:, None, :]
    e, i, j = np.nonzero(pair)  # row-major: highway-env's loop order
    if not len(e):
        return
    diagonal = np.sqrt(Vehicle.LENGTH**2 + Vehicle.WIDTH**2)
    dx, dy = t.x[e, j] - t.x[e, i], t.y[e, j] - t.y[e, i]
    near = ~(np.sqrt(dx * dx + dy * dy) > (diagonal + diagonal) / 2 + t.speed[e, i] * p.dt)
    e, i, j = e[near], i[near], j[near]
    if not len(e):
        return
    keep = ~separated(t, p, e, i, j)
    for b, k, m in zip(e[keep], i[keep], j[keep]):
        e, i, j = int(b), int(k), int(m)
        a = _polygon_object(t.x[e, i], t.y[e, i], t.heading[e, i], t.speed[e, i])
        o = _polygon_object(t.x[e, j], t.y[e, j], t.heading[e, j], t.speed[e, j])
        intersecting, will_intersect, transition = utils.are_polygons_intersecting(
            RoadObject.polygon(a), RoadObject.polygon(o), a.velocity * p.dt, o.velocity * p.dt
        )
        both_solid = t.solid[e, i] and t.solid[e, j]
        if will_intersect and both_solid:
            t.has_impact[e, i] = t.has_impact[e, j] = True
            t.impact_x[e, i], t.impact_y[e, i] = transition / 2
            t.impact_x[e, j], t.impact_y[e, j] = -transition / 2
        if intersecting:
            if both_solid:
                t.crashed[e, i] = t.crashed[e, j] = True
            if not t.solid[e, i]:
                t.hit[e, i] = True
            if not t.solid[e, j]:
                t.hit[e, j] = True


def step(t: Traffic, p: Params, action: np.ndarray) -> None:
    """``AbstractEnv.step``'s simulation: ``frames`` frames of act, move and collide; the meta-action on the
    frame where ``steps % frames == 0``."""
    t.time = t.time + p.policy_period
    for _ in range(p.frames):
        meta_action(t, p, action, t.steps % p.frames == 0)
        act(t, p)
        move(t, p)
        collide(t, p)
        t.steps = t.steps + 1


# -- what the env returns ---------------------------------------------------------------------------------------


def observe(t: Traffic, p: Params) -> np.ndarray:
    """``NumpyKinematics.observe`` (= highway-env's Kinematics observation) of each env's ego: (B, rows, 5) float32.

    Rows: the ego (absolute), then the nearest others by |Δx| (stable in road order) that are within the
    perception distance and not more than 2 vehicle lengths behind, relative to the ego; normalised and clipped.
    """
    b, v = t.x.shape
    rows_b = np.arange(b)
    e = t.ego
    ex, ey, es, eh = t.x[rows_b, e], t.y[rows_b, e], t.speed[rows_b, e], t.heading[rows_b, e]
    dx, dy = t.x - ex[:, None], t.y - ey[:, None]
    dist = np.sqrt(dx * dx + dy * dy)
    seen = t.alive & (np.arange(v)[None] != e[:, None]) & (-2 * Vehicle.LENGTH < dx)
    seen &= dist < 5.0 * Vehicle.MAX_SPEED  # AbstractEnv.PERCEPTION_DISTANCE
    order = np.argsort(np.where(seen, np.abs(dx), np.inf), axis=1, kind="stable")[:, : p.vehicles_count - 1]
    present = np.take_along_axis(seen, order, axis=1)
    vx, vy = t.speed * np.cos(t.heading), t.speed * np.sin(t.heading)
    evx, evy = es * np.cos(eh), es * np.sin(eh)
    feats = np.zeros((b, p.vehicles_count, 5))
    feats[:, 0] = np.stack([np.ones(b), ex, ey, evx, evy], axis=1)
    others = np.stack(
        [
            np.ones_like(dx),
            t.x - ex[:, None],
            t.y - ey[:, None],
            vx - evx[:, None],
            vy - evy[:, None],
        ],
        axis=2,
    )
    feats[:, 1:] = np.take_along_axis(others, order[:, :, None], axis=1)
    shown = np.concatenate([np.ones((b, 1), dtype=bool), present], axis=1)
    for j, name in enumerate(("presence", "x", "y", "vx", "vy")):
        if name in p.features_range:
            low, high = p.features_range[name]
            feats[:, :, j] = np.clip(lmap(feats[:, :, j], (low, high), (-1, 1)), -1, 1)
    feats[~shown] = 0.0
    return feats.astype(np.float32)


def reward(t: Traffic, p: Params) -> np.ndarray:
    """``HighwayEnv._reward``: speed, right lane and collision terms, normalised, times on-road."""
    rows_b = np.arange(t.x.shape[0])
    e = t.ego
    crashed = t.crashed[rows_b, e].astype(float)
    right = t.target_lane[rows_b, e] / max(p.lanes - 1, 1)
    forward = t.speed[rows_b, e] * np.cos(t.heading[rows_b, e])
    fast = np.clip(lmap(forward, p.reward_speed_range, (0, 1)), 0, 1)
    road = on_lane(t.x[rows_b, e], t.y[rows_b, e], t.lane[rows_b, e]).astype(float)
    r = 0 + p.collision_reward * crashed + p.right_lane_reward * right + p.high_speed_reward * fast + 0 * road
    if p.normalize_reward:
        r = lmap(r, (p.collision_reward, p.high_speed_reward + p.right_lane_reward), (0, 1))
    return r * road


def terminated(t: Traffic) -> np.ndarray:
    return t.crashed[np.arange(t.x.shape[0]), t.ego].copy()


def truncated(t: Traffic, p: Params) -> np.ndarray:
    return t.time >= p.duration


# -- records in, records out ------------------------------------------------------------------------------------


def _lane_id(rec: dict[str, Any], lanes: int, what: str) -> int:
    if (rec["from"], rec["to"]) != ROAD or rec["id"] is None or not 0 <= int(rec["id"]) < lanes:
        raise ValueError(f"{what} {rec} is not a lane of the highway road {ROAD} with {lanes} lanes")
    return int(rec["id"])


def _scope_error(state: StateRecord, lanes: int) -> str | None:
    """Why the batched simulator cannot hold ``state`` (a ``TRAFFIC_STATE_TYPE`` record), or None."""
    vehicles, controlled = state["vehicles"], [int(i) for i in state["controlled"]]
    if len(controlled) != 1:
        return f"{len(controlled)} controlled vehicles (it simulates one ego)"
    if state["road_steps"] is not None:
        return "a RegulatedRoad (intersection) state"
    for i, v in enumerate(vehicles):
        if v["cls"] not in (IDM_CLS, MDP_CLS) or (v["cls"] == MDP_CLS) != (i == controlled[0]):
            return f"vehicle {i} of class {v['cls']} (it simulates IDMVehicle traffic and one MDPVehicle ego)"
        if v["route"] is not None:
            return f"vehicle {i} has a route"
        if v["cls"] == MDP_CLS and v["target_speeds"] is None:
            return "the ego has no target speeds"
        try:
            _lane_id(v["lane_index"], lanes, "lane_index")
            _lane_id(v["target_lane_index"], lanes, "target_lane_index")
        except ValueError as e:
            return f"vehicle {i}: {e}"
        if float(v["position"][0]) > LANE_LENGTH - 1000:
            return f"vehicle {i} is within 1 km of the road's end (x = {float(v['position'][0]):.0f})"
    return None


def reset_state(config: dict[str, Any], target_speeds: np.ndarray, seed: int | None) -> StateRecord:
    """The state ``HighwayEnvFast.reset(seed=seed)`` builds, as a record, without building the env's objects.

    ``HighwayEnv._create_vehicles`` operation for operation: the same draws from the env's ``np_random`` in the
    same order (``Vehicle.create_random`` for the ego at 25 m/s, then ``IDMVehicle.create_random`` and
    ``randomize_behavior`` for each other vehicle), each placed behind the vehicles already on the road.
    ``tests/test_highway_sim.py`` checks it against the env's own reset.
    """
    rng = np.random.default_rng(seed)  # gymnasium's seeding.np_random
    lanes, graph = int(config["lanes_count"]), {ROAD[0]: {ROAD[1]: None}}
    xs: list[float] = []
    vehicles = []

    def create_random(speed: float | None, lane_id: int | None, spacing: float) -> tuple[int, float, float]:
        _from = rng.choice(list(graph.keys()))
        rng.choice(list(graph[_from].keys()))  # _to: highway has one road
        _id = lane_id if lane_id is not None else rng.choice(lanes)
        if speed is None:
            speed = rng.uniform(0.7 * SPEED_LIMIT, 0.8 * SPEED_LIMIT)
        default_spacing = 12 + 1.0 * speed
        offset = spacing * default_spacing * np.exp(-5 / 40 * lanes)
        x0 = np.max(xs) if len(xs) else 3 * offset
        x0 += offset * rng.uniform(0.9, 1.1)
        xs.append(x0)
        return int(_id), float(x0), speed

    def record(cls: str, lane: int, x0: float, speed: float, ego: bool) -> StateRecord:
        position = np.array([x0, lane * AbstractLane.DEFAULT_WIDTH], dtype=np.float64) + 0.0
        index = {"from": ROAD[0], "to": ROAD[1], "id": lane}
        return {
            "cls": cls,
            "position": position,
            "heading": 0.0,
            "speed": float(speed),
            "lane_index": index,
            "target_lane_index": dict(index),
            "target_speed": float(speed),
            "route": None,
            "action": {"steering": 0.0, "acceleration": 0.0},
            "crashed": False,
            "hit": False,
            "impact": None,
            "check_collisions": ego,
            "collidable": True,
            "solid": True,
            "prediction_type": "constant_steering",
            "timer": None if ego else float((np.sum(position) * np.pi) % IDMVehicle.LANE_CHANGE_DELAY),
            "enable_lane_change": None if ego else True,
            "delta": None,
            "target_speeds": np.array(target_speeds, dtype=np.float64) if ego else None,
            "speed_index": None,
            "is_yielding": None,
            "yield_timer": None,
            "has_color": False,
            "color": None,
        }

    lane, x0, speed = create_random(25.0, config["initial_lane_id"], config["ego_spacing"])
    ego = record(MDP_CLS, lane, x0, speed, ego=True)
    index = int(speed_to_index(np.array([speed]), np.asarray(target_speeds, dtype=np.float64)[None])[0])
    ego["speed_index"], ego["target_speed"] = index, float(target_speeds[index])
    vehicles.append(ego)
    for _ in range(int(config["vehicles_count"])):
        lane, x0, speed = create_random(None, None, 1 / config["vehicles_density"])
        v = record(IDM_CLS, lane, x0, speed, ego=False)
        v["delta"] = float(rng.uniform(low=IDMVehicle.DELTA_RANGE[0], high=IDMVehicle.DELTA_RANGE[1]))
        vehicles.append(v)
    return {
        "vehicles": vehicles,
        "controlled": [0],
        "time": 0.0,
        "steps": 0,
        "done": False,
        "road_steps": None,
        "rng": rng_record(rng),
        "elapsed_steps": -1,
    }


def grown(t: Traffic, vehicles: int, depth: int = 1) -> Traffic:
    """``t`` with room for ``vehicles`` vehicles (and lists of ``depth``) in each env, padded with empty slots."""
    b, v = t.x.shape
    bigger = type(t).empty(b, vehicles, t.target_speeds.shape[1], depth)
    per_vehicle = t.per_vehicle()
    for k, a in vars(t).items():
        dst = getattr(bigger, k)
        if k in per_vehicle:
            dst[(slice(None), slice(0, v)) + tuple(slice(0, n) for n in a.shape[2:])] = a
        else:
            dst[...] = a
    return bigger


def start_slot(t: Traffic, slot: int, state: StateRecord) -> None:
    """Empty env ``slot`` of ``t`` and set its per-env fields (ego, its speeds, time) from record ``state``.

    ``ValueError`` if the ego's target speeds are not as many as ``t`` holds."""
    ego = int(state["controlled"][0])
    rec = state["vehicles"][ego]
    speeds = np.asarray(rec["target_speeds"], dtype=np.float64)
    if speeds.shape != t.target_speeds.shape[1:]:
        raise ValueError(f"the ego's target speeds {speeds.tolist()} are not {t.target_speeds.shape[1]} values")
    for a in t.per_vehicle().values():
        a[slot] = 0
    t.ego[slot] = ego
    t.speed_index[slot] = int(rec["speed_index"])
    t.target_speeds[slot] = speeds
    t.time[slot] = float(state["time"])
    t.steps[slot] = int(state["steps"])


class Slots:
    """What a batched simulator's slots share: ``restore`` is ``load``, ``reseed``, ``observe``."""

    def restore(self, slot: int, state: StateRecord, seed: int | None = None) -> np.ndarray:
        """``Domain.restore`` into ``slot``: the state of ``state``, its RNG reseeded with ``seed`` (snapshots carry
        it); its observation, flat."""
        self.load(slot, state)
        if seed is not None:
            self.reseed(slot, seed)
        return self.observe([slot])[0]


class HighwaySim(Slots):
    """``size`` highway envs stepped together; each slot holds one env's state, loaded from a record.

    ``env`` is a ``highway`` domain env (reset at least once): the simulator reads its config, action and
    observation settings from it.
    """

    def __init__(self, env: Any, size: int):
        u = env.unwrapped
        check_scope(u.config, u.observation_type)
        self.env, self.size = env, size
        self.observation_space, self.action_space = env.observation_space, env.action_space
        self.params = Params.of(u.config, u.observation_type)
        self.t = Traffic.empty(size, 1 + int(u.config["vehicles_count"]))
        self.records: list[StateRecord | None] = [None] * size  # the fields the arrays do not hold

    def _grow(self, vehicles: int) -> None:
        b, v = self.t.x.shape
        if vehicles <= v:
            return
        self.t = grown(self.t, vehicles)

    def load(self, slot: int, state: StateRecord) -> None:
        """Put the state of record ``state`` into ``slot`` (``ValueError`` if it is outside the simulated scope)."""
        p = self.params
        why = _scope_error(state, p.lanes)
        if why:
            raise ValueError(f"the batched highway simulator cannot hold this state: {why}")
        vehicles = state["vehicles"]
        self._grow(len(vehicles))
        t, n = self.t, len(vehicles)
        start_slot(t, slot, state)
        col = np.arange(n)
        t.alive[slot, col] = True
        t.x[slot, col] = [float(v["position"][0]) for v in vehicles]
        t.y[slot, col] = [float(v["position"][1]) for v in vehicles]
        for name in ("heading", "speed", "target_speed"):
            getattr(t, name)[slot, col] = [float(v[name]) for v in vehicles]
        t.lane[slot, col] = [int(v["lane_index"]["id"]) for v in vehicles]
        t.target_lane[slot, col] = [int(v["target_lane_index"]["id"]) for v in vehicles]
        t.steer[slot, col] = [float(v["action"]["steering"]) for v in vehicles]
        t.accel[slot, col] = [float(v["action"]["acceleration"]) for v in vehicles]
        for name, field in (("crashed", "crashed"), ("hit", "hit"), ("check", "check_collisions")):
            getattr(t, name)[slot, col] = [bool(v[field]) for v in vehicles]
        t.collidable[slot, col] = [bool(v["collidable"]) for v in vehicles]
        t.solid[slot, col] = [bool(v["solid"]) for v in vehicles]
        t.has_impact[slot, col] = [v["impact"] is not None for v in vehicles]
        t.impact_x[slot, col] = [0.0 if v["impact"] is None else float(v["impact"][0]) for v in vehicles]
        t.impact_y[slot, col] = [0.0 if v["impact"] is None else float(v["impact"][1]) for v in vehicles]
        t.idm[slot, col] = [v["cls"] == IDM_CLS for v in vehicles]
        t.timer[slot, col] = [0.0 if v["timer"] is None else float(v["timer"]) for v in vehicles]
        t.lane_change[slot, col] = [bool(v["enable_lane_change"]) for v in vehicles]
        t.delta[slot, col] = [p.idm["DELTA"] if v["delta"] is None else float(v["delta"]) for v in vehicles]
        self.records[slot] = state

    def snapshot(self, slot: int) -> StateRecord:
        """The state of ``slot`` as a ``TRAFFIC_STATE_TYPE`` record (the one loaded, with what moved updated)."""
        rec, t = self.records[slot], self.t
        if rec is None:
            raise ValueError(f"slot {slot} holds no state")
        vehicles = []
        for i, v in enumerate(rec["vehicles"]):
            lane = {**v["lane_index"], "id": int(t.lane[slot, i])}
            target = {**v["target_lane_index"], "id": int(t.target_lane[slot, i])}
            impact = np.array([t.impact_x[slot, i], t.impact_y[slot, i]]) if t.has_impact[slot, i] else None
            new = {
                **v,
                "position": np.array([t.x[slot, i], t.y[slot, i]]),
                "heading": float(t.heading[slot, i]),
                "speed": float(t.speed[slot, i]),
                "lane_index": lane,
                "target_lane_index": target,
                "target_speed": float(t.target_speed[slot, i]),
                "action": {"steering": float(t.steer[slot, i]), "acceleration": float(t.accel[slot, i])},
                "crashed": bool(t.crashed[slot, i]),
                "hit": bool(t.hit[slot, i]),
                "impact": impact,
            }
            if v["cls"] == IDM_CLS:
                new["timer"] = float(t.timer[slot, i])
            else:
                new["speed_index"] = int(t.speed_index[slot])
            vehicles.append(new)
        return {
            **rec,
            "vehicles": vehicles,
            "time": float(t.time[slot]),
            "steps": int(t.steps[slot]),
        }

    def reset(self, slot: int, seed: int | None) -> np.ndarray:
        """Reset ``slot`` as ``env.reset(seed=seed)`` would (``reset_state``); its observation, flat."""
        u = self.env.unwrapped
        self.load(slot, reset_state(u.config, u.action_type.target_speeds, seed))
        return self.observe([slot])[0]

    def reseed(self, slot: int, seed: int) -> None:
        """``TrafficDomain.reseed``: a fresh RNG for ``slot`` (highway's steps draw none; records carry it)."""
        self.records[slot] = {**self.records[slot], "rng": rng_record(np.random.default_rng(seed))}

    def step(self, slots: Any, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``env.step(actions[k])`` of every ``slots[k]``, in one call: flat observations, rewards, terminated,
        truncated."""
        slots = np.asarray(slots, dtype=np.int64)
        sub = self.t.take(slots)
        with np.errstate(all="ignore"):  # padding slots and masked branches compute values that are not used
            step(sub, self.params, np.asarray(actions, dtype=np.int64))
            obs = observe(sub, self.params)
            rew = reward(sub, self.params)
        self.t.put(slots, sub)
        return obs.reshape(len(slots), -1), rew, terminated(sub), truncated(sub, self.params)

    def outcomes(self, slots: Any, terminated: np.ndarray) -> list[str]:
        """``TrafficDomain.outcome`` of highway: a crash (or another termination) fails, surviving succeeds."""
        return [FAILURE if term else SUCCESS for term in np.asarray(terminated, dtype=bool)]

    def observe(self, slots: Any) -> np.ndarray:
        """The flat observations of ``slots``."""
        slots = np.asarray(slots, dtype=np.int64)
        with np.errstate(all="ignore"):
            return observe(self.t.take(slots), self.params).reshape(len(slots), -1)
