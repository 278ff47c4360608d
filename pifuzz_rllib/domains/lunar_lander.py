"""``lunar-lander``: Gymnasium's LunarLander-v3, discrete actions, raw 8-D observation.

State: restored exactly by seed + action replay (see ``box2d``); the engine
dispersion draws continue from the replayed ``np_random``.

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
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
import pyarrow as pa
from gymnasium.envs.box2d import lunar_lander as ll

from pifuzz_rllib.domains.base import StateRecord
from pifuzz_rllib.domains.box2d import Box2DDomain
from pifuzz_rllib.errors import NotRelaxable

W = ll.VIEWPORT_W / ll.SCALE
H = ll.VIEWPORT_H / ll.SCALE
CHUNKS = 11
CHUNK_X = [W / (CHUNKS - 1) * i for i in range(CHUNKS)]
PAD = range(CHUNKS // 2 - 2, CHUNKS // 2 + 3)  # chunk heights set to the helipad's


def lander_observation(u: gym.Env) -> np.ndarray:
    """The 8-D observation of LunarLander's current state (as ``step`` computes it)."""
    pos, vel = u.lander.position, u.lander.linearVelocity
    return np.array(
        [
            (pos.x - W / 2) / (W / 2),
            (pos.y - (u.helipad_y + ll.LEG_DOWN / ll.SCALE)) / (H / 2),
            vel.x * (W / 2) / ll.FPS,
            vel.y * (H / 2) / ll.FPS,
            u.lander.angle,
            20.0 * u.lander.angularVelocity / ll.FPS,
            1.0 if u.legs[0].ground_contact else 0.0,
            1.0 if u.legs[1].ground_contact else 0.0,
        ],
        dtype=np.float32,
    )


def shaping(obs: np.ndarray) -> float:
    """LunarLander's potential-based shaping term of an observation."""
    s = obs.astype(np.float64)
    return float(
        -100 * np.sqrt(s[0] ** 2 + s[1] ** 2)
        - 100 * np.sqrt(s[2] ** 2 + s[3] ** 2)
        - 100 * abs(s[4])
        + 10 * s[6]
        + 10 * s[7]
    )


def smooth_terrain(height: np.ndarray) -> list[float]:
    """The chunk points LunarLander builds its surface from (its own smoothing)."""
    return [0.33 * (height[i - 1] + height[i] + height[i + 1]) for i in range(CHUNKS)]


@dataclasses.dataclass(frozen=True)
class LunarLander(Box2DDomain):
    name: ClassVar[str] = "lunar-lander"
    state_type: ClassVar[pa.StructType] = pa.struct(
        [
            ("seed", pa.int64()),
            ("actions", pa.list_(pa.int64())),
            ("override_at", pa.int64()),
            ("helipad_y", pa.float64()),
            ("terrain_y", pa.list_(pa.float64())),
            ("elapsed_steps", pa.int64()),
        ]
    )

    env_id: str = "LunarLander-v3"

    def _terrain_keys(self) -> tuple[str, ...]:
        return ("helipad_y", "terrain_y")

    def _terrain(self, u: gym.Env) -> dict[str, Any]:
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
        u.prev_shaping = shaping(lander_observation(u))

    def _observe(self, u: gym.Env) -> np.ndarray:
        return lander_observation(u)

    def relax(self, state: StateRecord, rng: np.random.Generator) -> StateRecord:
        if int(state["override_at"]) >= 0:
            raise NotRelaxable("this lunar-lander state is already relaxed")
        helipad_y = float(rng.uniform(H / 12, H / 4))
        height = rng.uniform(0, H / 2, size=CHUNKS + 1) * (helipad_y / (H / 4))
        height[list(PAD)] = helipad_y
        terrain_y = np.minimum(smooth_terrain(height), np.asarray(state["terrain_y"], dtype=np.float64))
        return {**state, "override_at": len(state["actions"]), "helipad_y": helipad_y, "terrain_y": terrain_y}


DOMAIN = LunarLander
