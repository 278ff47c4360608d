"""``highway``: highway-env's highway-v0 with the fast settings (``highway-fast-v0``).

Variant: ``highway-fast-v0``, i.e. highway-v0 with 3 lanes, 20 other
vehicles, a 5 Hz simulation, 30 s episodes, ego spacing 1.5, and collisions
only checked for the ego. highway-v0 itself took 415 ms a step on this
machine against 37 ms for the fast variant (11x, a busy machine), too slow for fuzzing. 5 discrete
meta-actions (LANE_LEFT/IDLE/LANE_RIGHT/FASTER/SLOWER, target speeds
20/25/30 m/s); the (5, 5) Kinematics observation is flattened to 25 float32s.
State records: see ``traffic``.

Relaxation (π-fuzz): ``remove`` (default 2) vehicles other than the ego are
removed, drawn at random among the 4 nearest others the ego observes (among
all others if it observes none). Nothing else changes: the remaining
vehicles, the ego, the counters and the RNG are kept as they were.

Why easier: fewer vehicles to collide with, and more room to change lanes
and keep a high speed.

Simulator (option ``sim``): ``batched`` (the default: ``highway_sim.HighwaySim``; the oracle and the
env runners step their whole batch in one call, ``make_env`` is one slot of it) or ``highway-env``
(the reference, one env at a time): the same observations, rewards, crashes and records, bit for
bit, so a pool fuzzed with one is tested with the other.

Not a strict superset of solutions: IDM followers react to a removed leader
and accelerate, and MOBIL may now move a car into the freed gap, possibly
into the ego's path; the observation's nearest slots are refilled by farther
vehicles, so the same scene reads differently to the policy.
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

from highway_env.vehicle.behavior import IDMVehicle
from highway_env.vehicle.controller import MDPVehicle

from pifuzz_rllib.core.domains.highway_sim import HighwaySim
from pifuzz_rllib.core.domains.traffic import TrafficDomain


@dataclasses.dataclass(frozen=True)
class Highway(TrafficDomain):
    name: ClassVar[str] = "highway"
    env_id: ClassVar[str] = "highway-fast-v0"
    vehicle_classes: ClassVar[tuple[type, ...]] = (IDMVehicle, MDPVehicle)
    survival_is_success: ClassVar[bool] = True  # the task: drive the whole episode without crashing
    random_after_restore: ClassVar[bool] = False  # the traffic and its drivers are drawn at reset only
    runtime_options: ClassVar[tuple[str, ...]] = ("sim",)

    sim: str = "batched"  # equal to highway-env bit for bit (tests/test_highway_sim.py); "highway-env": the reference

    def batch(self, size: int) -> Any:
        if not self.batched():
            return None
        env = self.reference_env()
        env.reset(seed=0)
        return HighwaySim(env, size)


DOMAIN = Highway
