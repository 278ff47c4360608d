"""``bipedal``: Gymnasium's BipedalWalker-v3 (normal terrain), continuous actions, raw 24-D observation.

State: restored exactly by seed + action replay (see ``replay``). BipedalWalker
reuses its ``b2World`` across resets, which makes replays diverge (measured:
from step 64), so this domain gives the env a new world before every reset,
in the original episode and in the replay alike. With ``restore_by: teleport``,
restored without replay and nearly exactly (see ``teleport``): the hull and the
four leg parts.

Relaxation (π-fuzz): the terrain ahead of the walker is regenerated with a
smoother roughness coefficient: the height's velocity is damped by 0.7 per
step instead of the env's 0.8, from a few steps ahead of the hull to the end
of the course, continuing from the current height and slope. The terrain
under and behind the walker, and the walker itself, are unchanged, so no
contact is disturbed. The lidar readings are recomputed on the new terrain.

Why easier: stronger damping gives gentler, shorter slopes, so the walker has
less to climb and fewer dips to stumble into.

Not a strict superset of solutions: the new terrain is a fresh random draw,
so a particular stretch can still come out steeper than the old one, and a
gait tuned to the old profile (a downhill it used for speed) may lose it.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, ClassVar

import Box2D
import gymnasium as gym
import numpy as np
import pyarrow as pa
from gymnasium.envs.box2d import bipedal_walker as bw

from pifuzz_rllib.core.domains.base import FAILURE, SUCCESS, TIMEOUT, StateRecord
from pifuzz_rllib.core.domains.replay import replay_state_type
from pifuzz_rllib.core.domains.teleport import Box2DTeleport, teleport_fields
from pifuzz_rllib.core.errors import NotRelaxable

DEFAULT_ROUGHNESS = 0.8  # BipedalWalker's own damping of the terrain slope


def fresh_world(u: gym.Env) -> None:
    """Give the walker a new Box2D world (it otherwise reuses one across resets)."""
    u._destroy()
    u.world = Box2D.b2World()


def regenerate_terrain(terrain_y: np.ndarray, start: int, roughness: float, rng: np.random.Generator) -> np.ndarray:
    """Terrain heights from index ``start`` on, redrawn as BipedalWalker draws
    grass terrain but with slope damping ``roughness``; earlier heights kept."""
    y = np.array(terrain_y, dtype=np.float64)
    velocity = y[start - 1] - y[start - 2]
    for i in range(start, len(y)):
        velocity = roughness * velocity + 0.01 * np.sign(bw.TERRAIN_HEIGHT - y[i - 1])
        velocity += rng.uniform(-1, 1) / bw.SCALE
        y[i] = y[i - 1] + velocity
    return y


def walker_observation(u: gym.Env) -> np.ndarray:
    """The 24-D observation of the walker's current state, as ``step`` computes it."""
    pos, vel = u.hull.position, u.hull.linearVelocity
    for i, lidar in enumerate(u.lidar):
        lidar.fraction = 1.0
        lidar.p1 = pos
        lidar.p2 = (
            pos[0] + math.sin(1.5 * i / 10.0) * bw.LIDAR_RANGE,
            pos[1] - math.cos(1.5 * i / 10.0) * bw.LIDAR_RANGE,
        )
        u.world.RayCast(lidar, lidar.p1, lidar.p2)
    j = u.joints
    state = [
        u.hull.angle,
        2.0 * u.hull.angularVelocity / bw.FPS,
        0.3 * vel.x * (bw.VIEWPORT_W / bw.SCALE) / bw.FPS,
        0.3 * vel.y * (bw.VIEWPORT_H / bw.SCALE) / bw.FPS,
        j[0].angle,
        j[0].speed / bw.SPEED_HIP,
        j[1].angle + 1.0,
        j[1].speed / bw.SPEED_KNEE,
        1.0 if u.legs[1].ground_contact else 0.0,
        j[2].angle,
        j[2].speed / bw.SPEED_HIP,
        j[3].angle + 1.0,
        j[3].speed / bw.SPEED_KNEE,
        1.0 if u.legs[3].ground_contact else 0.0,
    ]
    return np.array(state + [lidar.fraction for lidar in u.lidar], dtype=np.float32)


@dataclasses.dataclass(frozen=True)
class Bipedal(Box2DTeleport):
    name: ClassVar[str] = "bipedal"
    env_attributes: ClassVar[tuple[str, ...]] = ("game_over", "prev_shaping", "scroll")
    state_type: ClassVar[pa.StructType] = replay_state_type(
        pa.list_(pa.float32()),
        terrain_y=pa.list_(pa.float64()),
        terrain_from=pa.int64(),
        hull_x=pa.float64(),
        **teleport_fields(env_attributes),
    )
    world_step: ClassVar[tuple[float, int, int]] = (1.0 / bw.FPS, 6 * 30, 2 * 30)
    random_after_restore: ClassVar[bool] = False  # the terrain and the push are drawn at reset only

    env_id: str = "BipedalWalker-v3"

    def make_base_env(self) -> gym.Env:
        return gym.make(self.env_id)

    #: slope damping of the relaxed terrain (π-fuzz: 0.7 against the default 0.8)
    roughness: float = 0.7
    #: terrain steps between the hull and the first regenerated point
    margin: int = 5

    def _before_reset(self, u: gym.Env) -> None:
        fresh_world(u)

    def dynamic_bodies(self, u: gym.Env) -> list:
        return [u.hull, *u.legs]

    def contact_legs(self, u: gym.Env) -> list:
        return [u.legs[1], u.legs[3]]  # the lower legs

    def _override_keys(self) -> tuple[str, ...]:
        return ("terrain_y", "terrain_from")

    def _unrelaxed(self, u: gym.Env) -> dict[str, Any]:
        return {"terrain_y": np.array(u.terrain_y, dtype=np.float64), "terrain_from": -1}

    def _extra(self, u: gym.Env) -> dict[str, Any]:
        return {"hull_x": float(u.hull.position.x)}

    def _apply_override(self, u: gym.Env, override: dict[str, Any]) -> None:
        # u.terrain holds the edge bodies in reverse order: edge i is terrain[-1 - i].
        ys, start = [float(y) for y in override["terrain_y"]], int(override["terrain_from"])
        edges = list(reversed(u.terrain))
        for i in range(start - 1, bw.TERRAIN_LENGTH - 1):
            u.world.DestroyBody(edges[i])
            poly = [(u.terrain_x[i], ys[i]), (u.terrain_x[i + 1], ys[i + 1])]
            u.fd_edge.shape.vertices = poly
            edges[i] = u.world.CreateStaticBody(fixtures=u.fd_edge)
            edges[i].color1 = edges[i].color2 = (76, 255 if i % 2 == 0 else 204, 76)
            u.terrain_poly[i] = (poly + [(poly[1][0], 0), (poly[0][0], 0)], (102, 153, 76))
        u.terrain = list(reversed(edges))
        u.terrain_y = ys

    def _observe(self, env: gym.Env, obs: Any) -> np.ndarray:
        return walker_observation(env.unwrapped)

    def outcome(self, env: gym.Env, reward: float, terminated: bool, truncated: bool, info: dict) -> str:
        """Reached the end of the course / fell (the hull touched the ground) or walked off its start /
        the 1600-step limit."""
        if not terminated:
            return TIMEOUT
        u = env.unwrapped
        return FAILURE if u.game_over or u.hull.position[0] < 0 else SUCCESS

    def relax(self, state: StateRecord, rng: np.random.Generator) -> StateRecord:
        if int(state["override_at"]) >= 0:
            raise NotRelaxable("this bipedal state is already relaxed")
        start = max(math.ceil(float(state["hull_x"]) / bw.TERRAIN_STEP) + self.margin, 2)
        if start >= bw.TERRAIN_LENGTH - 1:
            raise NotRelaxable("the walker is at the end of the course; no terrain is left ahead")
        return {
            **state,
            "override_at": len(state["actions"]),
            "terrain_y": regenerate_terrain(state["terrain_y"], start, self.roughness, rng),
            "terrain_from": start,
        }


DOMAIN = Bipedal
