"""A batched NumPy simulator of highway-env's ``intersection-v0`` (the ``intersection`` domain): B envs, one call.

The companion of ``highway_sim`` (read its docstring first): the state of B envs is arrays of shape (B, V), each
of highway-env's per-vehicle loops is one array operation, and each function mirrors the highway-env method it
names, float64 throughout, in the same order, so that from the same state and the same actions the observations,
rewards, crashes and state records are highway-env's, bit for bit (``tests/test_intersection_sim.py``). It shares
``highway_sim``'s state arrays, vehicle integration, IDM and steering formulas and collision checks.

What the intersection adds, and how:

- the road: 20 one-lane roads (``StraightLane`` and ``CircularLane`` arcs) read from the env's own
  ``RoadNetwork``. Local coordinates of every vehicle on every lane are one (B, V, 20) computation per frame;
  the closest-lane search, the neighbour search on any lane and ``lane_distance_to`` read from it;
- routes: each vehicle's planned route is an array of lane numbers (``None`` ids kept). When a vehicle reaches
  the end of its target lane (``follow_road``, a few times per episode), highway-env's own
  ``RoadNetwork.next_lane`` picks the next lane from the route, on a Python copy of it;
- ``RegulatedRoad.enforce_road_rules`` (every 7th frame): every pair's constant-speed trajectory prediction along
  its route (11 instants) is one array computation; pairs never closer than a vehicle length are cleared at
  once; the others are decided by a vectorised version of ``utils.rotated_rectangles_intersect`` wherever every
  corner test is decided with a margin far above rounding, and by highway-env's own function where one is not;
- ``_clear_vehicles`` and ``_spawn_vehicle`` run after each step. Spawns draw from each env's own
  ``numpy.random.Generator`` in highway-env's order (the spawn draw, the route, the position and speed noise,
  then ``randomize_behavior``), and build the new vehicle with highway-env's own ``make_on_lane`` and
  ``plan_route_to``, so the draws and the vehicle are highway-env's;
- a reset is simulated too: ``_make_vehicles`` draw for draw (its spawns, 3 s of traffic without the ego, the
  challenger, the ego), the same record as highway-env's own reset (``IntersectionSim.reset_state``).

Scope: the ``intersection`` domain with its default observation options (absolute, not seeing behind, no
intentions, IDM leaders on the vehicle's own lane only); ``IntersectionSim`` refuses another configuration, and
``load`` a record outside it, in one line.
"""

from __future__ import annotations

import dataclasses
import inspect
from typing import Any, ClassVar

import numpy as np
from highway_env import utils
from highway_env.envs.intersection_env import IntersectionEnv
from highway_env.road.lane import CircularLane, StraightLane
from highway_env.road.regulation import RegulatedRoad
from highway_env.vehicle.controller import MDPVehicle
from highway_env.vehicle.kinematics import Vehicle

from pifuzz_rllib.core.domains.base import FAILURE, SUCCESS, TIMEOUT, StateRecord, rng_from_record, rng_record
from pifuzz_rllib.core.domains.highway_sim import (
    Slots,
    Traffic,
    TrafficParams,
    clip,
    collide,
    controller_constants,
    grown,
    idm_acceleration,
    integrate,
    lmap,
    py_max,
    py_min,
    speed_to_index,
    start_slot,
    steering_control,
    upper_pairs,
    wrap_to_pi,
)
from pifuzz_rllib.core.domains.traffic import class_path

MDP_CLS = class_path(MDPVehicle)
ROUTE_DEPTH = 4  # entries of a route array (highway-env's routes here have 3); grown for a longer recorded one


@dataclasses.dataclass
class Crossing(Traffic):
    """``Traffic`` with what the intersection adds: routes, ``RegulatedRoad``'s yielding, optional attributes."""

    has_route: np.ndarray  # (B, V) bool: route is not None
    route: np.ndarray  # (B, V, R) int64: lane numbers of the route's entries
    route_none: np.ndarray  # (B, V, R) bool: the entry's lane id is None
    route_len: np.ndarray  # (B, V) int64
    has_delta: np.ndarray  # (B, V) bool: DELTA set on the instance (randomize_behavior)
    has_yield: np.ndarray  # is_yielding set on the instance
    yielding: np.ndarray  # its value
    has_ytimer: np.ndarray  # yield_timer set on the instance
    yield_timer: np.ndarray  # (B, V) int64
    has_color: np.ndarray  # color set on the instance (RegulatedRoad sets it to YIELDING_COLOR, None)
    road_steps: np.ndarray  # (B,) int64: RegulatedRoad.steps

    BOOLS: ClassVar[frozenset[str]] = Traffic.BOOLS | {
        "has_route",
        "route_none",
        "has_delta",
        "has_yield",
        "yielding",
        "has_ytimer",
        "has_color",
    }
    INTS: ClassVar[frozenset[str]] = Traffic.INTS | {"route", "route_len", "yield_timer", "road_steps"}
    PER_ENV: ClassVar[frozenset[str]] = Traffic.PER_ENV | {"road_steps"}
    DEEP: ClassVar[frozenset[str]] = frozenset({"route", "route_none"})


class Network:
    """The env's ``RoadNetwork`` as lane arrays (lanes numbered in graph order, as ``get_closest_lane_index``
    iterates them), with the network itself for what stays scalar (next lanes, spawns, routes)."""

    def __init__(self, network: Any):
        self.network = network
        self.index: list[tuple[str, str, int]] = []
        lanes = []
        for _from, to_dict in network.graph.items():
            for _to, ls in to_dict.items():
                for _id, lane in enumerate(ls):
                    if _id or type(lane) not in (StraightLane, CircularLane) or lane.forbidden:
                        raise ValueError(f"lane {(_from, _to, _id)}: the batched intersection has one-lane roads")
                    self.index.append((_from, _to, _id))
                    lanes.append(lane)
        self.lanes = lanes
        self.number = {(f, t): k for k, (f, t, _) in enumerate(self.index)}
        n = len(lanes)
        self.circular = np.array([isinstance(ln, CircularLane) for ln in lanes])
        self.straight_lanes, self.circular_lanes = np.flatnonzero(~self.circular), np.flatnonzero(self.circular)
        zeros = np.zeros((n, 2))
        straight = [ln if isinstance(ln, StraightLane) else None for ln in lanes]
        circle = [ln if isinstance(ln, CircularLane) else None for ln in lanes]
        self.start = np.array([ln.start if ln else z for ln, z in zip(straight, zeros)], dtype=np.float64)
        self.direction = np.array([ln.direction if ln else z for ln, z in zip(straight, zeros)], dtype=np.float64)
        self.lateral = np.array([ln.direction_lateral if ln else z for ln, z in zip(straight, zeros)])
        self.heading = np.array([float(ln.heading) if ln else 0.0 for ln in straight])
        self.center = np.array([ln.center if ln else z for ln, z in zip(circle, zeros)], dtype=np.float64)
        self.radius = np.array([float(ln.radius) if ln else 1.0 for ln in circle])
        self.start_phase = np.array([float(ln.start_phase) if ln else 0.0 for ln in circle])
        self.turn = np.array([ln.direction if ln else 1 for ln in circle], dtype=np.int64)
        self.length = np.array([float(ln.length) for ln in lanes])
        self.width = np.array([float(ln.width) for ln in lanes])
        self.priority = np.array([int(ln.priority) for ln in lanes], dtype=np.int64)
        self.speed_limit = np.array([float(ln.speed_limit) for ln in lanes])
        # IntersectionEnv.has_arrived / _clear_vehicles: "il" in lane_index[0] and "o" in lane_index[1]
        self.exit = np.array([("il" in f and "o" in t) for f, t, _ in self.index])
        self.paths: dict[tuple[str, str], tuple[str, ...]] = {}
        k, c = self.straight_lanes, self.circular_lanes
        self.straight_consts = (self.start[k, 0], self.start[k, 1], self.direction[k, 0], self.direction[k, 1])
        self.straight_consts += (self.lateral[k, 0], self.lateral[k, 1])
        self.circular_consts = (self.center[c, 0], self.center[c, 1], self.start_phase[c], self.turn[c], self.radius[c])

    def lane_tuple(self, k: int, none: bool = False) -> tuple[str, str, int | None]:
        f, t, i = self.index[int(k)]
        return (f, t, None if none else i)

    def local(self, x: np.ndarray, y: np.ndarray, lane: Any) -> tuple[np.ndarray, np.ndarray]:
        """``lane.local_coordinates((x, y))`` for lane numbers ``lane`` (broadcast with x, y)."""
        dx, dy = x - self.start[lane, 0], y - self.start[lane, 1]
        s = dx * self.direction[lane, 0] + dy * self.direction[lane, 1]
        r = dx * self.lateral[lane, 0] + dy * self.lateral[lane, 1]
        cx, cy = x - self.center[lane, 0], y - self.center[lane, 1]
        sp, turn, radius = self.start_phase[lane], self.turn[lane], self.radius[lane]
        phi = sp + wrap_to_pi(np.arctan2(cy, cx) - sp)
        dist = np.sqrt(cx * cx + cy * cy)
        circ = self.circular[lane]
        return np.where(circ, turn * (phi - sp) * radius, s), np.where(circ, turn * (radius - dist), r)

    def heading_at(self, lane: Any, s: np.ndarray) -> np.ndarray:
        phi = self.turn[lane] * s / self.radius[lane] + self.start_phase[lane]
        return np.where(self.circular[lane], phi + np.pi / 2 * self.turn[lane], self.heading[lane])

    def position(self, lane: Any, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``lane.position(s, 0)``."""
        phi = self.turn[lane] * s / self.radius[lane] + self.start_phase[lane]
        rad = self.radius[lane] - 0 * self.turn[lane]
        x = np.where(
            self.circular[lane],
            self.center[lane, 0] + rad * np.cos(phi),
            self.start[lane, 0] + s * self.direction[lane, 0] + 0 * self.lateral[lane, 0],
        )
        y = np.where(
            self.circular[lane],
            self.center[lane, 1] + rad * np.sin(phi),
            self.start[lane, 1] + s * self.direction[lane, 1] + 0 * self.lateral[lane, 1],
        )
        return x, y

    def on_lane(self, lane: Any, s: np.ndarray, r: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """``AbstractLane.on_lane`` from local coordinates."""
        vl = StraightLane.VEHICLE_LENGTH
        return (np.abs(r) <= self.width[lane] / 2 + margin) & (-vl <= s) & (s < self.length[lane] + vl)

    def closest(self, s: np.ndarray, r: np.ndarray, heading: np.ndarray) -> np.ndarray:
        """``get_closest_lane_index`` from the local coordinates (..., lanes) on every lane: the first minimum of
        ``distance_with_heading``."""
        angle = np.empty(s.shape)  # abs(local_angle(heading, s)), by lane kind
        k = self.straight_lanes
        angle[..., k] = np.abs(wrap_to_pi(heading[..., None] - self.heading[k]))
        k = self.circular_lanes
        phi = self.turn[k] * s[..., k] / self.radius[k] + self.start_phase[k]
        angle[..., k] = np.abs(wrap_to_pi(heading[..., None] - (phi + np.pi / 2 * self.turn[k])))
        dist = np.abs(r) + py_max(s - self.length, 0) + py_max(0 - s, 0) + 1.0 * angle
        return np.argmin(dist, axis=-1)

    def shortest_path(self, start: str, goal: str) -> tuple[str, ...]:
        """``RoadNetwork.shortest_path`` (the network is static: remembered)."""
        if (start, goal) not in self.paths:
            self.paths[(start, goal)] = tuple(self.network.shortest_path(start, goal))
        return self.paths[(start, goal)]


@dataclasses.dataclass(frozen=True)
class Params(TrafficParams):
    """The highway-env constants the intersection simulation reads, from its classes and the env's config."""

    regulation_period: int  # RegulatedRoad enforces its rules when road.steps is a multiple of this
    yield_frames: float  # YIELD_DURATION * REGULATION_FREQUENCY
    spawn_probability: float
    arrived_reward: float
    on_road_reward: float
    perception: float
    actions: dict[int, str]

    @classmethod
    def of(cls, u: Any, idm_class: type) -> Params:
        c = u.config
        idm = {
            k: float(getattr(idm_class, k))
            for k in ("ACC_MAX", "COMFORT_ACC_MAX", "COMFORT_ACC_MIN", "DISTANCE_WANTED", "TIME_WANTED", "DELTA")
        }
        idm["LANE_CHANGE_DELAY"] = float(idm_class.LANE_CHANGE_DELAY)
        dt = 1 / c["simulation_frequency"]
        obs = u.observation_type
        return cls(
            frames=int(c["simulation_frequency"] // c["policy_frequency"]),
            dt=dt,
            duration=c["duration"],
            policy_period=1 / c["policy_frequency"],
            regulation_period=int(1 / dt / RegulatedRoad.REGULATION_FREQUENCY),
            yield_frames=RegulatedRoad.YIELD_DURATION * RegulatedRoad.REGULATION_FREQUENCY,
            spawn_probability=c["spawn_probability"],
            collision_reward=c["collision_reward"],
            high_speed_reward=c["high_speed_reward"],
            arrived_reward=c["arrived_reward"],
            on_road_reward=c.get("on_road_reward", 0),
            reward_speed_range=tuple(c["reward_speed_range"]),
            normalize_reward=bool(c["normalize_reward"]),
            features_range={k: tuple(v) for k, v in obs.features_range.items()},
            vehicles_count=int(obs.vehicles_count),
            perception=float(u.PERCEPTION_DISTANCE),
            idm=idm,
            ctrl=controller_constants(),
            actions=dict(u.action_type.actions),
        )


FEATURES = ["presence", "x", "y", "vx", "vy", "cos_h", "sin_h"]


def check_scope(u: Any, idm_class: type) -> None:
    """Raise ``ValueError`` (one line) if an env is outside what the simulator mirrors."""
    c, obs, wrong = u.config, u.observation_type, []
    if c.get("other_vehicles_type") != class_path(idm_class):
        wrong.append(f"other_vehicles_type {c.get('other_vehicles_type')}")
    if c.get("controlled_vehicles") != 1 or c.get("action", {}).get("type") != "DiscreteMetaAction":
        wrong.append("other than one DiscreteMetaAction ego")
    if c["action"].get("lateral") or not c["action"].get("longitudinal", True):
        wrong.append("lateral actions")
    if c.get("offroad_terminal") or c.get("neighbour_vehicles_connected_lanes") or c.get("manual_control"):
        wrong.append("offroad_terminal, neighbour_vehicles_connected_lanes or manual_control")
    if c.get("show_trajectories"):
        wrong.append("show_trajectories")
    kin = (
        list(obs.features) == FEATURES
        and obs.absolute
        and obs.order == "sorted"
        and obs.normalize
        and obs.clip
        and not obs.see_behind
        and not obs.observe_intentions
        and set(obs.features_range) <= set(FEATURES)
    )
    if not kin:
        wrong.append("observation other than the domain's default Kinematics (absolute, sorted, no intentions)")
    if not isinstance(u.road, RegulatedRoad):
        wrong.append("a road other than RegulatedRoad")
    if wrong:
        raise ValueError("the batched intersection simulator does not cover: " + "; ".join(wrong))


# -- one frame -------------------------------------------------------------------------------------------------


def props(t: Crossing, net: Network, p: Params) -> np.ndarray:
    """highway_sim's ``Frame.props`` columns (x unused): the target speed clipped by the vehicle's lane limit."""
    cos, sin = np.cos(t.heading), np.sin(t.heading)
    target = clip(t.target_speed, 0, net.speed_limit[t.lane])
    return np.stack([t.x, t.speed, target, t.speed * cos, t.speed * sin, cos, sin], axis=-1)


def pick(a: np.ndarray, lane: np.ndarray) -> np.ndarray:
    """``a[b, v, lane[b, v]]`` for a (B, V, lanes) table."""
    flat = a.reshape(-1, a.shape[-1])
    return flat[np.arange(len(flat)), lane.ravel()].reshape(lane.shape)


def follow_road(t: Crossing, net: Network, s: np.ndarray, who: np.ndarray) -> None:
    """``ControlledVehicle.follow_road`` of the vehicles ``who``: past the end of the target lane, highway-env's
    ``RoadNetwork.next_lane`` (on a copy of the route, written back) gives the next target lane."""
    s_target = pick(s, t.target_lane)
    after = who & (s_target > net.length[t.target_lane] - StraightLane.VEHICLE_LENGTH / 2)
    for b, v in zip(*np.nonzero(after)):
        route = route_list(t, net, b, v)
        index = net.network.next_lane(
            net.lane_tuple(t.target_lane[b, v]), route=route, position=np.array([t.x[b, v], t.y[b, v]])
        )
        t.target_lane[b, v] = net.number[index[:2]]
        if index[2] != 0:
            raise ValueError(f"next lane {index}: the batched intersection has one-lane roads")
        set_route(t, net, b, v, route)


def route_list(t: Crossing, net: Network, b: int, v: int) -> list | None:
    if not t.has_route[b, v]:
        return None
    return [net.lane_tuple(t.route[b, v, k], t.route_none[b, v, k]) for k in range(t.route_len[b, v])]


def set_route(t: Crossing, net: Network, b: int, v: int, route: list | None) -> None:
    t.has_route[b, v] = route is not None
    route = route or []
    if len(route) > t.route.shape[2]:
        raise ValueError(f"a route of {len(route)} lanes (the simulator holds {t.route.shape[2]})")
    t.route_len[b, v] = len(route)
    t.route[b, v] = 0
    t.route_none[b, v] = False
    for k, (f, to, i) in enumerate(route):
        if i not in (0, None):
            raise ValueError(f"route lane {(f, to, i)}: the batched intersection has one-lane roads")
        t.route[b, v, k] = net.number[(f, to)]
        t.route_none[b, v, k] = i is None


def act(t: Crossing, p: Params, net: Network, s: np.ndarray, r: np.ndarray) -> None:
    """``Road.act``: IDM traffic (``IDMVehicle.act``; its lane-change policy only resets its timer here, one-lane
    roads having no side lanes) and the ego's controllers (``ControlledVehicle.act``)."""
    acting = t.alive & t.idm & ~t.crashed
    ego = t.alive & ~t.idm
    follow_road(t, net, s, acting | ego)
    due = acting & t.lane_change & (t.lane == t.target_lane) & (p.idm["LANE_CHANGE_DELAY"] < t.timer)
    t.timer = np.where(due, 0.0, t.timer)
    tl = t.target_lane
    s_t, r_t = pick(s, tl), pick(r, tl)
    future = net.heading_at(tl, s_t + t.speed * p.ctrl["TAU_PURSUIT"])
    steer = steering_control(p.ctrl, r_t, t.speed, t.heading, future)
    t.steer = np.where(acting | ego, steer, t.steer)
    t.accel = np.where(ego, p.ctrl["KP_A"] * (t.target_speed - t.speed), t.accel)
    qb, qi = np.nonzero(acting)
    if not len(qb):
        return
    pr = props(t, net, p)
    delta = np.where(t.has_delta[qb, qi], t.delta[qb, qi], p.idm["DELTA"])
    own = t.lane[qb, qi]
    acc = idm_on(t, p, s, r, net, pr, delta, qb, qi, own)
    changing = np.flatnonzero(own != tl[qb, qi])  # when changing lane, the target lane's leader too
    if len(changing):
        qc = (qb[changing], qi[changing])
        acc_target = idm_on(t, p, s, r, net, pr, delta[changing], *qc, tl[qc])
        acc[changing] = py_min(acc[changing], acc_target)
    t.accel[qb, qi] = clip(acc, -p.idm["ACC_MAX"], p.idm["ACC_MAX"])


def idm_on(t: Crossing, p, s, r, net, pr, delta, qb, qi, lane) -> np.ndarray:
    """``IDMVehicle.acceleration`` of vehicles (qb, qi) behind their leader on ``lane`` (``neighbour_vehicles``:
    the nearest vehicle on that lane, 1 m margin, at or ahead of it, the last in road order among equals), the
    gap measured along the vehicle's own lane (``lane_distance_to``)."""
    v = t.x.shape[1]
    s_o, r_o = s[qb, :, lane], r[qb, :, lane]  # (Q, V): every vehicle on the query's lane
    s_q = s_o[np.arange(len(qb)), qi]
    on = net.on_lane(lane[:, None], s_o, r_o, margin=1) & t.alive[qb] & (np.arange(v)[None, :] != qi[:, None])
    key = np.where(on & (s_q[:, None] <= s_o), s_o, np.inf)
    has = key.min(axis=1) < np.inf
    front = np.where(has, v - 1 - np.argmin(key[:, ::-1], axis=1), 0)
    own = t.lane[qb, qi]
    d = s[qb, front, own] - s[qb, qi, own]
    return idm_acceleration(p.idm, delta, pr[qb, qi], pr[qb, front], d, has)


TIMES = np.arange(0.25, 3, 0.25)  # RegulatedRoad.is_conflict_possible's horizon and step


def predict(t: Crossing, net: Network, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``ControlledVehicle.predict_trajectory_constant_speed(TIMES)`` of every vehicle: x, y, heading (B, V, T)."""
    b, v = t.x.shape
    b_idx, v_idx = np.arange(b)[:, None], np.arange(v)[None, :]
    coord = s[b_idx, v_idx, t.lane]
    use_route = t.has_route & (t.route_len > 0)  # self.route or [self.lane_index]
    route = np.where(use_route[:, :, None], t.route, t.lane[:, :, None])
    n = np.where(use_route, t.route_len, 1)
    lon = coord[:, :, None] + t.speed[:, :, None] * TIMES
    k = np.zeros(lon.shape, dtype=np.int64)
    for _ in range(t.route.shape[2] - 1):  # position_heading_along_route's while loop
        lane = np.take_along_axis(route, k, axis=2)
        go = (n[:, :, None] - k > 1) & (lon > net.length[lane])
        lon = np.where(go, lon - net.length[lane], lon)
        k = k + go
    lane = np.take_along_axis(route, k, axis=2)
    x, y = net.position(lane, lon)
    return x, y, net.heading_at(lane, lon)


def _corners_inside(x1, y1, h1, x2, y2, h2, length, width, eps) -> tuple[np.ndarray, np.ndarray]:
    """``has_corner_inside(rect1, rect2)`` for arrays of rectangles of one size: (surely, maybe) per rectangle."""
    hl, hw = length / 2, width / 2
    c1, s1, c2, s2 = np.cos(h1), np.sin(h1), np.cos(h2), np.sin(h2)
    surely = np.zeros(x1.shape, dtype=bool)
    maybe = np.zeros(x1.shape, dtype=bool)
    for ox, oy in ((-hl, -hw), (-hl, hw), (hl, hw), (hl, -hw), (0, 0), (-hl, 0), (hl, 0), (0, -hw), (0, hw)):
        px = c1 * ox - s1 * oy + x1 - x2
        py = s1 * ox + c1 * oy + y1 - y2
        ux, uy = c2 * px - s2 * py, s2 * px + c2 * py  # point_in_rotated_rectangle's r.dot(point - center)
        inside = (np.abs(ux) < hl - eps) & (np.abs(uy) < hw - eps)
        near = (np.abs(ux) <= hl + eps) & (np.abs(uy) <= hw + eps)
        surely |= inside
        maybe |= near
    return surely, maybe


def enforce_road_rules(t: Crossing, p: Params, net: Network, s: np.ndarray) -> None:
    """``RegulatedRoad.enforce_road_rules``: unfreeze last period's yielding vehicles, then, for every pair i < j
    whose predicted trajectories conflict, the one without priority (or the one behind) yields, if it is IDM."""
    v = t.x.shape[1]
    was = t.alive & t.has_yield & t.yielding
    done = was & (t.yield_timer >= p.yield_frames)
    t.target_speed = np.where(done, net.speed_limit[t.lane], t.target_speed)
    t.has_color = t.has_color & ~done
    t.yielding = t.yielding & ~done
    t.yield_timer = np.where(was & ~done, t.yield_timer + 1, t.yield_timer)

    x, y, h = predict(t, net, s)
    pair = upper_pairs(v) & t.alive[:, :, None] & t.alive[:, None, :]
    e, i, j = np.nonzero(pair)
    if not len(e):
        return
    dx, dy = x[e, j] - x[e, i], y[e, j] - y[e, i]
    close = ~(np.sqrt(dx * dx + dy * dy) > Vehicle.LENGTH)  # (pairs, T): the spherical pre-check
    cand = close.any(axis=1)
    e, i, j, close = e[cand], i[cand], j[cand], close[cand]
    if not len(e):
        return
    length, width = 1.5 * Vehicle.LENGTH, 0.9 * Vehicle.WIDTH
    args = (x[e, i], y[e, i], h[e, i], x[e, j], y[e, j], h[e, j])
    s12, m12 = _corners_inside(*args, length, width, 1e-9)
    s21, m21 = _corners_inside(*args[3:], *args[:3], length, width, 1e-9)
    surely, maybe = close & (s12 | s21), close & (m12 | m21)
    conflict = surely.any(axis=1)
    for k in np.flatnonzero(~conflict & maybe.any(axis=1)):  # undecided by the margin: highway-env's own test
        b_, i_, j_ = e[k], i[k], j[k]
        for m in np.flatnonzero(close[k]):
            r1 = (np.array([x[b_, i_, m], y[b_, i_, m]]), length, width, h[b_, i_, m])
            r2 = (np.array([x[b_, j_, m], y[b_, j_, m]]), length, width, h[b_, j_, m])
            if utils.rotated_rectangles_intersect(r1, r2):
                conflict[k] = True
                break
    e, i, j = e[conflict], i[conflict], j[conflict]
    p1, p2 = net.priority[t.lane[e, i]], net.priority[t.lane[e, j]]
    fd = (np.cos(t.heading[e, i]) * (t.x[e, j] - t.x[e, i]) + np.sin(t.heading[e, i]) * (t.y[e, j] - t.y[e, i])) > (
        np.cos(t.heading[e, j]) * (t.x[e, i] - t.x[e, j]) + np.sin(t.heading[e, j]) * (t.y[e, i] - t.y[e, j])
    )
    first = (p1 < p2) | ((p1 == p2) & fd)  # respect_priorities: v1 yields
    who = np.where(first, i, j)
    yields = t.idm[e, who]
    e, who = e[yields], who[yields]
    t.has_color[e, who] = True
    t.target_speed[e, who] = 0.0
    t.has_yield[e, who] = t.yielding[e, who] = True
    t.has_ytimer[e, who] = True
    t.yield_timer[e, who] = 0


def local_all(t: Crossing, net: Network) -> tuple[np.ndarray, np.ndarray]:
    """Every vehicle's local coordinates on every lane: (B, V, lanes) each (``Network.local``, by lane kind)."""
    x, y = t.x[:, :, None], t.y[:, :, None]
    s, r = np.empty(t.x.shape + (len(net.lanes),)), np.empty(t.x.shape + (len(net.lanes),))
    sx, sy, ux, uy, lx, ly = net.straight_consts
    dx, dy = x - sx, y - sy
    k = net.straight_lanes
    s[..., k] = dx * ux + dy * uy
    r[..., k] = dx * lx + dy * ly
    cx, cy, sp, turn, radius = net.circular_consts
    cx, cy = x - cx, y - cy
    phi = sp + wrap_to_pi(np.arctan2(cy, cx) - sp)
    k = net.circular_lanes
    s[..., k] = turn * (phi - sp) * radius
    r[..., k] = turn * (radius - np.sqrt(cx * cx + cy * cy))
    return s, r


def meta_action(t: Crossing, p: Params, net: Network, action: np.ndarray, s: np.ndarray, acts: np.ndarray) -> None:
    """``DiscreteMetaAction.act`` → ``MDPVehicle.act``: a new target speed for SLOWER/FASTER, then
    ``ControlledVehicle.act``, whose only lasting effect before ``Road.act`` acts again is ``follow_road``."""
    rows = np.flatnonzero(acts)
    if not len(rows):
        return
    e, a = t.ego[rows], action[rows]
    speed = t.speed[rows, e]
    names = np.array([p.actions[int(k)] for k in a])
    faster, slower = names == "FASTER", names == "SLOWER"
    index = np.where(faster, speed_to_index(speed, t.target_speeds[rows]) + 1, t.speed_index[rows])
    index = np.where(slower, speed_to_index(speed, t.target_speeds[rows]) - 1, index)
    change = faster | slower
    index = np.where(change, np.clip(index, 0, t.target_speeds.shape[1] - 1), index)
    t.speed_index[rows] = index
    t.target_speed[rows, e] = np.where(change, t.target_speeds[rows, index], t.target_speed[rows, e])
    who = np.zeros(t.x.shape, dtype=bool)
    who[rows, e] = True
    follow_road(t, net, s, who & t.alive)


def step(t: Crossing, p: Params, net: Network, action: np.ndarray) -> None:
    """``AbstractEnv.step``'s simulation: ``frames`` frames of the ego's meta-action (on the first), ``Road.act``
    and ``RegulatedRoad.step``."""
    t.time = t.time + p.policy_period
    s, r = local_all(t, net)
    for _ in range(p.frames):
        meta_action(t, p, net, action, s, t.steps % p.frames == 0)
        s, r = frame(t, p, net, s, r)
        t.steps = t.steps + 1


def frame(t: Crossing, p: Params, net: Network, s: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``road.act()`` then ``RegulatedRoad.step(dt)`` (its rules every ``regulation_period`` road steps, then
    ``Road.step``: move and collide), from the local coordinates ``s, r`` of the vehicles; theirs after it."""
    act(t, p, net, s, r)
    t.road_steps = t.road_steps + 1
    rules = t.road_steps % p.regulation_period == 0
    if rules.all():
        enforce_road_rules(t, p, net, s)
    elif rules.any():
        sub = t.take(np.flatnonzero(rules))
        enforce_road_rules(sub, p, net, s[rules])
        t.put(np.flatnonzero(rules), sub)
    integrate(t, p.ctrl, p.dt)
    s, r = local_all(t, net)
    t.lane = np.where(t.alive, net.closest(s, r, t.heading), t.lane)
    collide(t, p)
    return s, r


def clear(t: Crossing, net: Network) -> None:
    """``IntersectionEnv._clear_vehicles``: drop the others that are leaving (near the end of an exit lane) or have
    no route, keeping the road order."""
    b, v = t.x.shape
    v_idx = np.arange(v)[None, :]
    s, _ = net.local(t.x, t.y, t.lane)
    leaving = net.exit[t.lane] & (s >= net.length[t.lane] - 4 * Vehicle.LENGTH)
    drop = t.alive & (v_idx != t.ego[:, None]) & (leaving | ~t.has_route)
    if not drop.any():
        return
    keep = t.alive & ~drop
    order = np.argsort(~keep, axis=1, kind="stable")
    ego_new = np.cumsum(keep, axis=1)[np.arange(b), t.ego] - 1
    for a in t.per_vehicle().values():
        idx = order if a.ndim == 2 else order[:, :, None]
        a[...] = np.take_along_axis(a, np.broadcast_to(idx, (b, v) + a.shape[2:]), axis=1)
    n = keep.sum(axis=1)
    t.alive[...] = v_idx < n[:, None]
    t.ego = ego_new


def spawn(
    t: Crossing,
    net: Network,
    rngs: list[np.random.Generator],
    idm_class: type,
    spawn_probability: float,
    longitudinal: float = 0,
    position_deviation: float = 1.0,
    speed_deviation: float = 1.0,
    go_straight: bool = False,
) -> None:
    """``IntersectionEnv._spawn_vehicle`` in every env, each drawing from its own RNG in highway-env's order (the
    spawn draw, the route, the position and speed noise; ``randomize_behavior`` once the place is found free),
    the new vehicle built as ``make_on_lane`` and ``IDMVehicle.__init__`` build it."""
    draws = []
    for k, rng in enumerate(rngs):
        if rng.uniform() > spawn_probability:
            continue
        route = rng.choice(range(4), size=2, replace=False)
        route[1] = (route[0] + 2) % 4 if go_straight else route[1]
        lon = longitudinal + 5.0 + rng.normal() * position_deviation
        draws.append((k, int(route[0]), int(route[1]), lon, 8.0 + rng.normal() * speed_deviation))
    if not draws:
        return
    env = np.array([d[0] for d in draws])
    lane = np.array([net.number[("o" + str(d[1]), "ir" + str(d[1]))] for d in draws])
    lon, speed = np.array([d[3] for d in draws]), np.array([d[4] for d in draws])
    x, y = net.position(lane, lon)  # make_on_lane: lane.position(longitudinal, 0), lane.heading_at(longitudinal)
    heading = net.heading_at(lane, lon)
    s, r = net.local(x[:, None], y[:, None], np.arange(len(net.lanes)))
    index = net.closest(s, r, heading)  # RoadObject.__init__'s lane_index
    dx, dy = t.x[env] - x[:, None], t.y[env] - y[:, None]
    free = ~(t.alive[env] & (np.sqrt(dx * dx + dy * dy) < 15)).any(axis=1)
    for j in np.flatnonzero(free):
        b, goal = int(env[j]), "o" + str(draws[j][2])
        lane_index = net.index[index[j]]
        path = net.shortest_path(lane_index[1], goal)  # plan_route_to
        route = [lane_index] + [(path[k], path[k + 1], None) for k in range(len(path) - 1)]
        position = np.array([x[j], y[j]], dtype=np.float64)
        fields = {
            "position": position,
            "heading": heading[j],
            "speed": speed[j],
            "lane": lane_index,
            "route": route,
            "timer": (np.sum(position) * np.pi) % idm_class.LANE_CHANGE_DELAY,
            "delta": rngs[b].uniform(low=idm_class.DELTA_RANGE[0], high=idm_class.DELTA_RANGE[1]),
        }
        put_vehicle(t, net, b, int(t.alive[b].sum()), vehicle_fields(fields))


def vehicle_fields(v: dict[str, Any]) -> dict[str, Any]:
    """A spawned IDM vehicle as a record: what ``IDMVehicle.__init__`` sets, its route and its DELTA."""
    f, to, i = v["lane"]
    return {
        "cls": "idm",
        "position": v["position"],
        "heading": v["heading"],
        "speed": v["speed"],
        "lane_index": {"from": f, "to": to, "id": i},
        "target_lane_index": {"from": f, "to": to, "id": i},
        "target_speed": v["speed"],
        "route": [{"from": f, "to": to, "id": i} for f, to, i in v["route"]],
        "action": {"steering": 0.0, "acceleration": 0.0},
        "crashed": False,
        "hit": False,
        "impact": None,
        "check_collisions": True,
        "collidable": True,
        "solid": True,
        "prediction_type": "constant_steering",
        "timer": v["timer"],
        "enable_lane_change": True,
        "delta": v["delta"],
        "target_speeds": None,
        "speed_index": None,
        "is_yielding": None,
        "yield_timer": None,
        "has_color": False,
        "color": None,
    }


def put_vehicle(t: Crossing, net: Network, b: int, k: int, v: StateRecord) -> None:
    """Write record ``v`` of one vehicle into slot (b, k)."""
    t.alive[b, k] = True
    t.x[b, k], t.y[b, k] = float(v["position"][0]), float(v["position"][1])
    t.heading[b, k], t.speed[b, k], t.target_speed[b, k] = float(v["heading"]), float(v["speed"]), v["target_speed"]
    t.lane[b, k] = net.number[(v["lane_index"]["from"], v["lane_index"]["to"])]
    t.target_lane[b, k] = net.number[(v["target_lane_index"]["from"], v["target_lane_index"]["to"])]
    t.steer[b, k], t.accel[b, k] = float(v["action"]["steering"]), float(v["action"]["acceleration"])
    t.crashed[b, k], t.hit[b, k] = bool(v["crashed"]), bool(v["hit"])
    t.has_impact[b, k] = v["impact"] is not None
    if v["impact"] is not None:
        t.impact_x[b, k], t.impact_y[b, k] = float(v["impact"][0]), float(v["impact"][1])
    else:
        t.impact_x[b, k] = t.impact_y[b, k] = 0.0
    t.check[b, k], t.collidable[b, k], t.solid[b, k] = v["check_collisions"], v["collidable"], v["solid"]
    t.idm[b, k] = v["cls"] != MDP_CLS
    t.timer[b, k] = 0.0 if v["timer"] is None else float(v["timer"])
    t.lane_change[b, k] = bool(v["enable_lane_change"])
    t.has_delta[b, k] = v["delta"] is not None
    t.delta[b, k] = 0.0 if v["delta"] is None else float(v["delta"])
    t.has_yield[b, k] = v["is_yielding"] is not None
    t.yielding[b, k] = bool(v["is_yielding"])
    t.has_ytimer[b, k] = v["yield_timer"] is not None
    t.yield_timer[b, k] = 0 if v["yield_timer"] is None else int(v["yield_timer"])
    t.has_color[b, k] = bool(v["has_color"])
    route = None if v["route"] is None else [(r["from"], r["to"], r["id"]) for r in v["route"]]
    set_route(t, net, b, k, route)


# -- what the env returns ---------------------------------------------------------------------------------------


def ego_lane_distances(t: Crossing, net: Network) -> np.ndarray:
    """``ego.lane_distance_to(v)`` of every vehicle v: (B, V)."""
    rows = np.arange(t.x.shape[0])
    lane = t.lane[rows, t.ego][:, None]
    s, _ = net.local(t.x, t.y, lane)
    return s - s[rows, t.ego][:, None]


def observe(t: Crossing, p: Params, net: Network) -> np.ndarray:
    """``NumpyKinematics.observe`` of each env's ego (absolute coordinates): (B, rows, 7) float32."""
    b, v = t.x.shape
    rows_b = np.arange(b)
    e = t.ego
    dx, dy = t.x - t.x[rows_b, e][:, None], t.y - t.y[rows_b, e][:, None]
    lane_d = ego_lane_distances(t, net)
    seen = t.alive & (np.sqrt(dx * dx + dy * dy) < p.perception) & (np.arange(v)[None] != e[:, None])
    seen &= -2 * Vehicle.LENGTH < lane_d
    order = np.argsort(np.where(seen, np.abs(lane_d), np.inf), axis=1, kind="stable")[:, : p.vehicles_count - 1]
    present = np.take_along_axis(seen, order, axis=1)
    cos, sin = np.cos(t.heading), np.sin(t.heading)
    f = np.stack([np.ones_like(t.x), t.x, t.y, t.speed * cos, t.speed * sin, cos, sin], axis=2)
    feats = np.zeros((b, p.vehicles_count, len(FEATURES)))
    feats[:, 0] = f[rows_b, e]
    rows = order.shape[1]  # fewer than vehicles_count - 1 when the envs hold fewer vehicles
    feats[:, 1 : 1 + rows] = np.take_along_axis(f, order[:, :, None], axis=1)
    shown = np.zeros((b, p.vehicles_count), dtype=bool)
    shown[:, 0], shown[:, 1 : 1 + rows] = True, present
    for j, name in enumerate(FEATURES):
        if name in p.features_range:
            feats[:, :, j] = np.clip(lmap(feats[:, :, j], p.features_range[name], (-1, 1)), -1, 1)
    feats[~shown] = 0.0
    return feats.astype(np.float32)


def arrived(t: Crossing, net: Network) -> np.ndarray:
    """``IntersectionEnv.has_arrived(ego)`` (exit_distance 25)."""
    rows = np.arange(t.x.shape[0])
    e = t.ego
    lane = t.lane[rows, e]
    s, _ = net.local(t.x[rows, e], t.y[rows, e], lane)
    return net.exit[lane] & (s >= 25)


def reward(t: Crossing, p: Params, net: Network) -> np.ndarray:
    """``IntersectionEnv._reward`` of the one ego: collision, speed and arrival terms, times on-road."""
    rows = np.arange(t.x.shape[0])
    e = t.ego
    crashed = t.crashed[rows, e]
    speed = np.clip(lmap(t.speed[rows, e], p.reward_speed_range, (0, 1)), 0, 1)
    lane = t.lane[rows, e]
    s, r = net.local(t.x[rows, e], t.y[rows, e], lane)
    road = net.on_lane(lane, s, r)
    here = arrived(t, net)
    total = 0 + p.collision_reward * crashed + p.high_speed_reward * speed + p.arrived_reward * here
    total = total + p.on_road_reward * road
    total = np.where(here, p.arrived_reward, total) * road
    if p.normalize_reward:
        total = lmap(total, (p.collision_reward, p.arrived_reward), (0, 1))
    return (0 + total) / 1


def terminated(t: Crossing, net: Network) -> np.ndarray:
    return t.crashed[np.arange(t.x.shape[0]), t.ego] | arrived(t, net)


def truncated(t: Crossing, p: Params) -> np.ndarray:
    return t.time >= p.duration


# -- records in, records out ------------------------------------------------------------------------------------


def _scope_error(state: StateRecord, net: Network, idm_cls: str) -> str | None:
    """Why the simulator cannot hold ``state`` (a ``TRAFFIC_STATE_TYPE`` record), or None."""
    vehicles, controlled = state["vehicles"], [int(i) for i in state["controlled"]]
    if len(controlled) != 1:
        return f"{len(controlled)} controlled vehicles (it simulates one ego)"
    if state["road_steps"] is None:
        return "a plain Road (not RegulatedRoad) state"
    if int(state["elapsed_steps"]) >= 0:
        return "a TimeLimit step counter (intersection-v0 has none)"
    for i, v in enumerate(vehicles):
        if v["cls"] not in (idm_cls, MDP_CLS) or (v["cls"] == MDP_CLS) != (i == controlled[0]):
            return f"vehicle {i} of class {v['cls']} (it simulates {idm_cls} traffic and one MDPVehicle ego)"
        lanes = [v["lane_index"], v["target_lane_index"]] + list(v["route"] or [])
        for lane in lanes:
            if (lane["from"], lane["to"]) not in net.number or lane["id"] not in (0, None):
                return f"vehicle {i}: lane {lane} is not a lane of the intersection"
        if v["lane_index"]["id"] is None or v["target_lane_index"]["id"] is None:
            return f"vehicle {i}: a lane index without an id"
        if v["prediction_type"] != "constant_steering":
            return f"vehicle {i}: prediction_type {v['prediction_type']}"
        if v["has_color"] and v["color"] is not None:
            return f"vehicle {i} has a colour"
        if v["cls"] == MDP_CLS and (v["target_speeds"] is None or v["speed_index"] is None):
            return "the ego has no target speeds"
        if v["cls"] == idm_cls and (v["timer"] is None or v["enable_lane_change"] is None):
            return f"vehicle {i}: an IDM vehicle without timer or enable_lane_change"
    return None


def vehicle_records(t: Crossing, net: Network, b: int, idm_cls: str) -> list[StateRecord]:
    """The vehicles of env ``b`` as ``VEHICLE_TYPE`` records, in road order."""
    vehicles = []
    for i in range(int(t.alive[b].sum())):
        idm = bool(t.idm[b, i])
        lane, target = net.index[t.lane[b, i]], net.index[t.target_lane[b, i]]
        route = route_list(t, net, b, i)
        vehicles.append(
            {
                "cls": idm_cls if idm else MDP_CLS,
                "position": np.array([t.x[b, i], t.y[b, i]]),
                "heading": float(t.heading[b, i]),
                "speed": float(t.speed[b, i]),
                "lane_index": {"from": lane[0], "to": lane[1], "id": 0},
                "target_lane_index": {"from": target[0], "to": target[1], "id": 0},
                "target_speed": float(t.target_speed[b, i]),
                "route": None if route is None else [{"from": f, "to": to, "id": k} for f, to, k in route],
                "action": {"steering": float(t.steer[b, i]), "acceleration": float(t.accel[b, i])},
                "crashed": bool(t.crashed[b, i]),
                "hit": bool(t.hit[b, i]),
                "impact": np.array([t.impact_x[b, i], t.impact_y[b, i]]) if t.has_impact[b, i] else None,
                "check_collisions": bool(t.check[b, i]),
                "collidable": bool(t.collidable[b, i]),
                "solid": bool(t.solid[b, i]),
                "prediction_type": "constant_steering",
                "timer": float(t.timer[b, i]) if idm else None,
                "enable_lane_change": bool(t.lane_change[b, i]) if idm else None,
                "delta": float(t.delta[b, i]) if t.has_delta[b, i] else None,
                "target_speeds": None if idm else t.target_speeds[b].copy(),
                "speed_index": None if idm else int(t.speed_index[b]),
                "is_yielding": bool(t.yielding[b, i]) if t.has_yield[b, i] else None,
                "yield_timer": int(t.yield_timer[b, i]) if t.has_ytimer[b, i] else None,
                "has_color": bool(t.has_color[b, i]),
                "color": None,
            }
        )
    return vehicles


_SPAWN_DEFAULTS = {
    k: v.default for k, v in inspect.signature(IntersectionEnv._spawn_vehicle).parameters.items() if k != "self"
}


class IntersectionSim(Slots):
    """``size`` intersection envs stepped together (``BatchEnvs``); each slot holds one env's state.

    ``env`` is an ``intersection`` domain env (reset at least once); the simulator reads its config, road network,
    action and observation settings from it.
    """

    def __init__(self, env: Any, size: int, domain: Any):
        u = env.unwrapped
        self.idm_class = utils.class_from_path(u.config["other_vehicles_type"])
        check_scope(u, self.idm_class)
        self.env, self.size, self.domain = env, size, domain
        self.observation_space, self.action_space = env.observation_space, env.action_space
        self.params = Params.of(u, self.idm_class)
        self.net = Network(u.road.network)
        self.idm_cls = class_path(self.idm_class)
        self.t = Crossing.empty(size, 24, len(u.action_type.target_speeds), ROUTE_DEPTH)
        self.rngs: list[np.random.Generator | None] = [None] * size
        self.extra: list[dict[str, Any]] = [{} for _ in range(size)]  # per-slot record fields the arrays do not hold

    def _room(self, vehicles: int, depth: int = ROUTE_DEPTH) -> None:
        b, v = self.t.x.shape
        if vehicles > v or depth > self.t.route.shape[2]:
            self.t = grown(self.t, max(vehicles, v), max(depth, self.t.route.shape[2]))

    def load(self, slot: int, state: StateRecord) -> None:
        """Put the state of record ``state`` into ``slot`` (``ValueError`` if it is outside the simulated scope)."""
        why = _scope_error(state, self.net, self.idm_cls)
        if why:
            raise ValueError(f"the batched intersection simulator cannot hold this state: {why}")
        vehicles = state["vehicles"]
        depth = max([len(v["route"] or []) for v in vehicles] + [ROUTE_DEPTH])
        self._room(len(vehicles) + 1, depth)
        t = self.t
        start_slot(t, slot, state)
        for k, v in enumerate(vehicles):
            put_vehicle(t, self.net, slot, k, v)
        t.road_steps[slot] = int(state["road_steps"])
        self.rngs[slot] = rng_from_record(state["rng"])
        self.extra[slot] = {"done": bool(state["done"]), "elapsed_steps": int(state["elapsed_steps"])}

    def snapshot(self, slot: int) -> StateRecord:
        """The state of ``slot`` as a ``TRAFFIC_STATE_TYPE`` record."""
        if self.rngs[slot] is None:
            raise ValueError(f"slot {slot} holds no state")
        t, b = self.t, slot
        vehicles = vehicle_records(t, self.net, b, self.idm_cls)
        return {
            "vehicles": vehicles,
            "controlled": [int(t.ego[b])],
            "time": float(t.time[b]),
            "steps": int(t.steps[b]),
            "done": self.extra[b]["done"],
            "road_steps": int(t.road_steps[b]),
            "rng": rng_record(self.rngs[b]),
            "elapsed_steps": self.extra[b]["elapsed_steps"],
        }

    def reset(self, slot: int, seed: int | None) -> np.ndarray:
        """Reset ``slot`` as ``env.reset(seed=seed)`` would (``reset_state``; without a seed the slot's RNG goes
        on, as gymnasium's does); its observation, flat."""
        rng = self.rngs[slot] if seed is None and self.rngs[slot] is not None else np.random.default_rng(seed)
        self.load(slot, self.reset_state(rng))
        return self.observe([slot])[0]

    def reset_state(self, rng: np.random.Generator) -> StateRecord:
        """The state ``IntersectionEnv.reset`` builds with the RNG ``rng`` (``default_rng(seed)`` is gymnasium's
        seeding), as a record, simulated here: ``_make_vehicles``
        draw for draw (9 spawns along the approaches, 3 s of traffic without the ego, the challenger, then the
        ego on ``o0``, and the traffic within 20 m of it removed). ``tests/test_intersection_sim.py`` checks it
        against highway-env's own reset."""
        p, net, u = self.params, self.net, self.env.unwrapped
        t = Crossing.empty(1, u.config["initial_vehicle_count"] + 2, self.t.target_speeds.shape[1], ROUTE_DEPTH)
        t.ego[0] = -1  # no ego yet
        n = int(u.config["initial_vehicle_count"])
        probability = _SPAWN_DEFAULTS["spawn_probability"]
        with np.errstate(all="ignore"):
            for k in range(n - 1):
                spawn(t, net, [rng], self.idm_class, probability, np.linspace(0, 80, n)[k])
            s, r = local_all(t, net)
            for _ in range(3 * int(u.config["simulation_frequency"])):
                s, r = frame(t, p, net, s, r)
            spawn(t, net, [rng], self.idm_class, 1.0, 60, 0.1, 0.0, go_straight=True)
        lane = net.lanes[net.number[("o0", "ir0")]]
        destination = u.config["destination"] or "o" + str(rng.integers(1, 4))
        position = lane.position(60.0 + 5.0 * rng.normal(1.0), 0.0)
        heading = lane.heading_at(60.0)
        index = net.network.get_closest_lane_index(position, heading)
        speeds = np.asarray(u.action_type.target_speeds, dtype=np.float64)
        speed_index = int(speed_to_index(np.array([float(lane.speed_limit)]), speeds[None])[0])
        path = net.shortest_path(index[1], destination)
        route = [index] + [(path[k], path[k + 1], None) for k in range(len(path) - 1)]
        ego = {"position": position, "heading": heading, "speed": lane.speed_limit, "lane": index, "route": route}
        ego = vehicle_fields(ego | {"timer": None, "delta": None})
        ego |= {"cls": MDP_CLS, "target_speed": float(speeds[speed_index]), "target_speeds": speeds}
        ego |= {"speed_index": speed_index, "enable_lane_change": None}
        others = [
            v for v in vehicle_records(t, net, 0, self.idm_cls) if not np.linalg.norm(v["position"] - position) < 20
        ]
        return {
            "vehicles": others + [ego],
            "controlled": [len(others)],
            "time": 0.0,
            "steps": 0,
            "done": False,
            "road_steps": int(t.road_steps[0]),
            "rng": rng_record(rng),
            "elapsed_steps": -1,
        }

    def reseed(self, slot: int, seed: int) -> None:
        """``TrafficDomain.reseed``: a fresh RNG for ``slot`` (its spawns draw from it)."""
        self.rngs[slot] = np.random.default_rng(seed)

    def step(self, slots: Any, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``env.step(actions[k])`` of every ``slots[k]``, in one call: flat observations, rewards, terminated,
        truncated."""
        slots = np.asarray(slots, dtype=np.int64)
        width = int(self.t.alive[slots].sum(axis=1).max(initial=0)) + 1  # the vehicles, and room for a spawn
        self._room(width)
        sub = self.t.take(slots, width)  # vehicles fill the first slots of each env, in road order
        p, net = self.params, self.net
        with np.errstate(all="ignore"):  # padding slots and masked branches compute values that are not used
            step(sub, p, net, np.asarray(actions, dtype=np.int64))
            rew, term, trunc = reward(sub, p, net), terminated(sub, net), truncated(sub, p)
            clear(sub, net)
            spawn(sub, net, [self.rngs[slot] for slot in slots], self.idm_class, p.spawn_probability)
            obs = observe(sub, p, net)
        self.t.put(slots, sub)
        return obs.reshape(len(slots), -1), rew, term, trunc

    def outcomes(self, slots: Any, terminated: np.ndarray) -> list[str]:
        """``TrafficDomain.outcome`` of intersection: a crash fails, arriving succeeds, the time limit times out."""
        slots = np.asarray(slots, dtype=np.int64)
        sub = self.t.take(slots)
        crashed = sub.crashed[np.arange(len(slots)), sub.ego]
        here = arrived(sub, self.net)
        out = []
        for c, term, a in zip(crashed, np.asarray(terminated, dtype=bool), here):
            out.append(FAILURE if c else (SUCCESS if a else FAILURE) if term else TIMEOUT)
        return out

    def observe(self, slots: Any) -> np.ndarray:
        """The flat observations of ``slots``."""
        slots = np.asarray(slots, dtype=np.int64)
        width = int(self.t.alive[slots].sum(axis=1).max(initial=0))
        with np.errstate(all="ignore"):
            return observe(self.t.take(slots, max(width, 1)), self.params, self.net).reshape(len(slots), -1)


__all__ = ["Crossing", "IntersectionSim", "Network"]
