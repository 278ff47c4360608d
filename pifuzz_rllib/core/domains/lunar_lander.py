"""``lunar-lander``: Gymnasium's LunarLander-v3, discrete actions, raw 8-D observation.

State: restored exactly by seed + action replay (see ``replay``); the engine
dispersion draws continue from the replayed ``np_random``. With ``restore_by:
teleport``, restored without replay and nearly exactly (see ``teleport``): the
lander and its two legs; not with wind on.

Relaxation (π-fuzz): the helipad height is redrawn from U(H/12, H/4), i.e. at
or below the default H/4, and the rest of the terrain is redrawn with it: the
chunk heights are drawn as the env draws them, U(0, H/2), scaled by the new
pad height over the default one, and each surface point is kept under the old
one (the pointwise minimum), so no point of the surface rises.
The lander is not moved. The shaping baseline (``prev_shaping``) is recomputed
under the new pad, so the first step's reward does not jump.

Why easier: the lander is further above the pad and every hill is lower, so
it has more height, and more time, to cancel its velocity before touchdown.

Not a strict superset of solutions: a policy that would have touched down
now has farther to fall and may land faster; and the redrawn terrain can put
a bump where the old one was flat. The observation's y and the shaping are
measured from the pad, so the same physical state reads as "higher".
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
import pyarrow as pa
from gymnasium.envs.box2d import lunar_lander as ll

from pifuzz_rllib.core.domains.base import FAILURE, SUCCESS, TIMEOUT, StateRecord
from pifuzz_rllib.core.domains.replay import replay_state_type
from pifuzz_rllib.core.domains.teleport import Box2DTeleport, teleport_fields
from pifuzz_rllib.core.errors import NotRelaxable

W = ll.VIEWPORT_W / ll.SCALE
H = ll.VIEWPORT_H / ll.SCALE
CHUNKS = 11
CHUNK_X = [W / (CHUNKS - 1) * i for i in range(CHUNKS)]
WORLD_STEP = (1.0 / ll.FPS, 6 * 30, 2 * 30)  # LunarLander's own world step: time, velocity and position iterations
PAD = range(CHUNKS // 2 - 2, CHUNKS // 2 + 3)  # chunk heights set to the helipad's


def lander_state(u: gym.Env) -> list[float]:
    """LunarLander's state vector (float64), computed exactly as its ``step`` does."""
    pos, vel = u.lander.position, u.lander.linearVelocity
    return [
        (pos.x - ll.VIEWPORT_W / ll.SCALE / 2) / (ll.VIEWPORT_W / ll.SCALE / 2),
        (pos.y - (u.helipad_y + ll.LEG_DOWN / ll.SCALE)) / (ll.VIEWPORT_H / ll.SCALE / 2),
        vel.x * (ll.VIEWPORT_W / ll.SCALE / 2) / ll.FPS,
        vel.y * (ll.VIEWPORT_H / ll.SCALE / 2) / ll.FPS,
        u.lander.angle,
        20.0 * u.lander.angularVelocity / ll.FPS,
        1.0 if u.legs[0].ground_contact else 0.0,
        1.0 if u.legs[1].ground_contact else 0.0,
    ]


def lander_observation(u: gym.Env) -> np.ndarray:
    """The 8-D observation of LunarLander's current state (as ``step`` returns it)."""
    return np.array(lander_state(u), dtype=np.float32)


def shaping(state: list[float]) -> float:
    """LunarLander's potential-based shaping term, as its ``step`` computes it."""
    return (
        -100 * np.sqrt(state[0] * state[0] + state[1] * state[1])
        - 100 * np.sqrt(state[2] * state[2] + state[3] * state[3])
        - 100 * abs(state[4])
        + 10 * state[6]
        + 10 * state[7]
    )


def physics_step(u: gym.Env, action: int) -> None:
    """The physics of LunarLander's ``step`` for a discrete action without wind or rendering.

    The same RNG draws, impulses and world step in the same float order, without
    the observation and reward: the replay of a restore (twice as fast).
    """
    tip = (math.sin(u.lander.angle), math.cos(u.lander.angle))
    side = (-tip[1], tip[0])
    dispersion = [u.np_random.uniform(-1.0, +1.0) / ll.SCALE for _ in range(2)]
    if action == 2:
        ox = tip[0] * (ll.MAIN_ENGINE_Y_LOCATION / ll.SCALE + 2 * dispersion[0]) + side[0] * dispersion[1]
        oy = -tip[1] * (ll.MAIN_ENGINE_Y_LOCATION / ll.SCALE + 2 * dispersion[0]) - side[1] * dispersion[1]
        impulse_pos = (u.lander.position[0] + ox, u.lander.position[1] + oy)
        m_power = 1.0
        u.lander.ApplyLinearImpulse(
            (-ox * ll.MAIN_ENGINE_POWER * m_power, -oy * ll.MAIN_ENGINE_POWER * m_power), impulse_pos, True
        )
    elif action in (1, 3):
        direction, s_power = action - 2, 1.0
        ox = tip[0] * dispersion[0] + side[0] * (3 * dispersion[1] + direction * ll.SIDE_ENGINE_AWAY / ll.SCALE)
        oy = -tip[1] * dispersion[0] - side[1] * (3 * dispersion[1] + direction * ll.SIDE_ENGINE_AWAY / ll.SCALE)
        impulse_pos = (
            u.lander.position[0] + ox - tip[0] * 17 / ll.SCALE,
            u.lander.position[1] + oy + tip[1] * ll.SIDE_ENGINE_HEIGHT / ll.SCALE,
        )
        u.lander.ApplyLinearImpulse(
            (-ox * ll.SIDE_ENGINE_POWER * s_power, -oy * ll.SIDE_ENGINE_POWER * s_power), impulse_pos, True
        )
    u.world.Step(*WORLD_STEP)


def smooth_terrain(height: np.ndarray) -> list[float]:
    """The chunk points LunarLander builds its surface from (its own smoothing)."""
    return [0.33 * (height[i - 1] + height[i] + height[i + 1]) for i in range(CHUNKS)]


@dataclasses.dataclass(frozen=True)
class LunarLander(Box2DTeleport):
    name: ClassVar[str] = "lunar-lander"
    env_attributes: ClassVar[tuple[str, ...]] = ("game_over", "prev_shaping")
    state_type: ClassVar[pa.StructType] = replay_state_type(
        pa.int64(), helipad_y=pa.float64(), terrain_y=pa.list_(pa.float64()), **teleport_fields(env_attributes)
    )
    world_step: ClassVar[tuple[float, int, int]] = WORLD_STEP

    env_id: str = "LunarLander-v3"

    def make_base_env(self) -> gym.Env:
        return gym.make(self.env_id)

    has_guard: ClassVar[bool] = True

    def dynamic_bodies(self, u: gym.Env) -> list:
        return [u.lander, *u.legs]

    def contact_legs(self, u: gym.Env) -> list:
        return u.legs

    def _teleportable(self, u: gym.Env) -> bool:
        return not u.enable_wind  # the wind's indices are not recorded

    def _override_keys(self) -> tuple[str, ...]:
        return ("helipad_y", "terrain_y")

    def _unrelaxed(self, u: gym.Env) -> dict[str, Any]:
        ys = [p[0][1] for p in u.sky_polys] + [u.sky_polys[-1][1][1]]
        return {"helipad_y": float(u.helipad_y), "terrain_y": np.array(ys, dtype=np.float64)}

    def _apply_override(self, u: gym.Env, override: dict[str, Any]) -> None:
        ys = [float(y) for y in override["terrain_y"]]
        u.world.DestroyBody(u.moon)
        u.moon = u.world.CreateStaticBody(shapes=ll.edgeShape(vertices=[(0, 0), (W, 0)]))
        u.sky_polys = []
        for i in range(CHUNKS - 1):
            p1, p2 = (CHUNK_X[i], ys[i]), (CHUNK_X[i + 1], ys[i + 1])
            u.moon.CreateEdgeFixture(vertices=[p1, p2], density=0, friction=0.1)
            u.sky_polys.append([p1, p2, (p2[0], H), (p1[0], H)])
        u.moon.color1 = u.moon.color2 = (0.0, 0.0, 0.0)
        u.helipad_y = float(override["helipad_y"])
        u.prev_shaping = shaping(lander_state(u))

    def _observe(self, env: gym.Env, obs: Any) -> np.ndarray:
        return lander_observation(env.unwrapped)

    def guard(self, env: gym.Env) -> bool:
        """π-fuzz's guard: the lander is at least H/6 above the pad (not already falling onto it)."""
        u = env.unwrapped
        return u.lander.position.y - u.helipad_y >= H / 6

    def outcome(self, env: gym.Env, reward: float, terminated: bool, truncated: bool, info: dict) -> str:
        """Landed at rest (the body asleep) / crashed (the hull touched the ground) or flew off the screen /
        the 1000-step limit."""
        if not terminated:
            return TIMEOUT
        u = env.unwrapped
        return FAILURE if u.game_over or abs(lander_state(u)[0]) >= 1.0 else SUCCESS

    def _replay(self, env: gym.Env, actions: list, obs: Any) -> Any:
        u = env.unwrapped
        if u.continuous or u.enable_wind or u.render_mode is not None or not actions:
            return super()._replay(env, actions, obs)
        for a in actions:
            physics_step(u, a)
        state = lander_state(u)
        u.prev_shaping = shaping(state)  # what the last step would have left
        return np.array(state, dtype=np.float32)

    def relax(self, state: StateRecord, rng: np.random.Generator) -> StateRecord:
        if int(state["override_at"]) >= 0:
            raise NotRelaxable("this lunar-lander state is already relaxed")
        helipad_y = float(rng.uniform(H / 12, H / 4))
        height = rng.uniform(0, H / 2, size=CHUNKS + 1) * (helipad_y / (H / 4))
        height[list(PAD)] = helipad_y
        terrain_y = np.minimum(smooth_terrain(height), np.asarray(state["terrain_y"], dtype=np.float64))
        return {**state, "override_at": len(state["actions"]), "helipad_y": helipad_y, "terrain_y": terrain_y}


DOMAIN = LunarLander
