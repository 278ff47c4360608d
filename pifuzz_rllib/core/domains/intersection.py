"""``intersection``: highway-env's intersection-v0, flattened Kinematics observation.

Variant: intersection-v0's default config (15 observed vehicles x 7 features,
absolute coordinates; 3 discrete longitudinal actions SLOWER/IDLE/FASTER over
target speeds 0/4.5/9 m/s; 13 s episodes; destination ``o1``; spawn
probability 0.6), except ``other_vehicles_type``, which is
``IntersectionIDMVehicle`` below. intersection-v0's ``_make_vehicles`` sets
``DISTANCE_WANTED = 7``, ``COMFORT_ACC_MAX = 6`` and ``COMFORT_ACC_MIN = -3``
on the *class* of the other vehicles; with the stock ``IDMVehicle`` that
would leak into every highway env of the process. On this subclass the
constants stay local (it defines them with the same values up front, so the
first env behaves as every later one). The observation is the (15, 7) matrix
flattened to 105 float32s. Options ``absolute=False`` (others' coordinates
relative to the ego) and ``see_behind=True`` (vehicles behind the ego in its
lane's frame are observed too) change the Kinematics observation as
highway-env's options of those names do. ``observe_intentions=True`` adds
highway-env's features ``cos_d``, ``sin_d`` (the direction from a vehicle to
the end of its route: which exit it takes) and sets its option of that name,
so that others' rows carry them too: (15, 9), 135 floats.
``neighbour_vehicles_connected_lanes=True`` sets highway-env's option of that
name: a vehicle's leader is also searched on the lane segments connected to
its own, as in highway-env's ``intersection-v2`` (HighwayEnv PR #667; in
``intersection-v0`` IDM traffic does not see a vehicle past a segment
boundary). State records: see ``traffic`` (they hold every vehicle's route, so
the intentions restore too; the option lives on the road, which restores keep).

Relaxation (π-fuzz): ``remove`` (default 2) vehicles other than the ego are
removed, drawn at random among the others the ego observes (its nearest 14
within the observation's perception distance; among all others if it observes
none). Nothing else changes: the remaining vehicles, the ego, the counters and
the RNG are kept as they were.

Why easier: fewer vehicles to collide with or to yield to at the crossing.

Not a strict superset of solutions: intersection-v0 spawns a vehicle after
every step from the RNG and drops the spawn if it lands within 15 m of an
existing vehicle, so a removed car changes which later cars appear (and, as
the RNG is shared, the draws behind them). IDM followers react to a removed
leader and may accelerate into the ego's path, and ``RegulatedRoad``'s
yielding is decided pairwise, so a car that used to yield to a removed one
may now cross.

Simulator (option ``sim``): ``highway-env`` (the domain's default: the reference, one env at a time; the
shipped config sets ``batched``) or ``batched``
(``intersection_sim.IntersectionSim``; the oracle and the env runners step their whole batch in one call,
``make_env`` is one slot of it): the same observations, rewards, crashes and records, bit for bit
(``tests/test_intersection_sim.py``), so a pool fuzzed with one is tested with the other. ``batched`` covers
the default observation options only and refuses the others in one line.
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

from highway_env.envs.intersection_env import IntersectionEnv
from highway_env.vehicle.behavior import IDMVehicle
from highway_env.vehicle.controller import MDPVehicle

from pifuzz_rllib.core.domains.intersection_sim import IntersectionSim
from pifuzz_rllib.core.domains.traffic import TrafficDomain, class_path


class IntersectionIDMVehicle(IDMVehicle):
    """The intersection's traffic: IDM with intersection-v0's class constants, kept off IDMVehicle."""

    DISTANCE_WANTED = 7
    COMFORT_ACC_MAX = 6
    COMFORT_ACC_MIN = -3


@dataclasses.dataclass(frozen=True)
class Intersection(TrafficDomain):
    name: ClassVar[str] = "intersection"
    env_id: ClassVar[str] = "intersection-v0"
    vehicle_classes: ClassVar[tuple[type, ...]] = (IntersectionIDMVehicle, MDPVehicle)
    runtime_options: ClassVar[tuple[str, ...]] = ("sim",)

    absolute: bool = True  # Kinematics: others' coordinates absolute (intersection-v0) or ego-relative
    see_behind: bool = False  # Kinematics: also observe vehicles behind the ego in its lane's frame
    observe_intentions: bool = False  # Kinematics: also observe where each vehicle is going (cos_d, sin_d)
    neighbour_vehicles_connected_lanes: bool = False  # traffic sees leaders on the next lane segment (v2)
    sim: str = "highway-env"  # or "batched": equal bit for bit (tests/test_intersection_sim.py)

    def batch(self, size: int) -> Any:
        if not self.batched():
            return None
        env = self.reference_env()
        env.reset(seed=0)
        return IntersectionSim(env, size, self)

    def _arrived(self, u) -> bool:
        return all(u.has_arrived(v) for v in u.controlled_vehicles)

    def _config(self) -> dict:
        observation = IntersectionEnv.default_config()["observation"]
        intentions = ["cos_d", "sin_d"] if self.observe_intentions else []
        return {
            "other_vehicles_type": class_path(IntersectionIDMVehicle),
            "neighbour_vehicles_connected_lanes": bool(self.neighbour_vehicles_connected_lanes),
            "observation": {
                **observation,
                "absolute": bool(self.absolute),
                "see_behind": bool(self.see_behind),
                "observe_intentions": bool(self.observe_intentions),
                "features": observation["features"] + intentions,
            },
        }


DOMAIN = Intersection
