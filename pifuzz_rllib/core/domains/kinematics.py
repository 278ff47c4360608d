"""highway-env's Kinematics observation computed with numpy, and observed once a step.

``KinematicObservation.observe`` builds pandas DataFrames every step: every
observed vehicle's ``to_dict`` (all 13 features, lane offsets included), then
``lmap`` and ``clip`` column by column. That was about 40% of a highway-fast
step here, and ``AbstractEnv.step`` observes once more than the traffic
domains need (see ``ObserveAfterStep``).

``NumpyKinematics.observe`` returns the same float32 array: the same vehicles
(``close_objects_to``, as highway-env calls it), the same vehicle properties,
the same ``utils.lmap`` and clip in float64, then the cast. Only the selected
features are computed. Cases it does not cover (shuffled order, road objects,
unknown features) fall back to highway-env's own ``observe``.
``tests/test_kinematics.py`` checks both equal, bit for bit, over random
episodes of both traffic domains and their observation options.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import Any

import gymnasium as gym
import numpy as np
import pandas as pd
from highway_env import utils
from highway_env.envs.common.observation import KinematicObservation

# Feature -> (vehicle property, index), as ``Vehicle.to_dict`` reads them.
_SOURCES: dict[str, tuple[str, int | None]] = {
    "x": ("position", 0),
    "y": ("position", 1),
    "vx": ("velocity", 0),
    "vy": ("velocity", 1),
    "heading": ("heading", None),
    "cos_h": ("direction", 0),
    "sin_h": ("direction", 1),
    "cos_d": ("destination_direction", 0),
    "sin_d": ("destination_direction", 1),
    "long_off": ("lane_offset", 0),
    "lat_off": ("lane_offset", 1),
    "ang_off": ("lane_offset", 2),
}
_INTENTIONS = {"cos_d", "sin_d"}
_RELATIVE = ("x", "y", "vx", "vy")  # what ``to_dict(origin)`` subtracts


def observed(obs: KinematicObservation) -> list[Any]:
    """The road objects ``obs`` observes besides its observer, nearest first, as highway-env selects them."""
    close = obs.env.road.close_objects_to(
        obs.observer_vehicle,
        obs.env.PERCEPTION_DISTANCE,
        count=obs.vehicles_count - 1,
        see_behind=obs.see_behind,
        sort=obs.order == "sorted",
        vehicles_only=not obs.include_obstacles,
    )
    return close[-obs.vehicles_count + 1 :]


def feature_row(v: Any, features: list[str], intentions: bool) -> np.ndarray:
    """``v.to_dict(observe_intentions=intentions)`` restricted to ``features``, as float64."""
    props: dict[str, Any] = {}
    row = np.zeros(len(features))
    for j, f in enumerate(features):
        if f == "presence":
            row[j] = 1.0
        elif f in _INTENTIONS and not intentions:
            continue
        else:
            prop, i = _SOURCES[f]
            if prop not in props:
                props[prop] = getattr(v, prop)
            row[j] = props[prop] if i is None else props[prop][i]
    return row


class NumpyKinematics(KinematicObservation):
    """``KinematicObservation`` with the same output, computed without pandas.

    While ``deferred`` is set, ``observe`` returns zeros: ``ObserveAfterStep``
    sets it around ``env.step``, whose own observation it discards.
    """

    deferred: bool = False

    def covers(self) -> bool:
        """Whether this env's observation is one ``observe`` computes itself (else it defers to highway-env)."""
        known = set(self.features) <= set(_SOURCES) | {"presence"}
        return known and self.order == "sorted" and not self.env.road.objects

    def observe(self) -> np.ndarray:
        shape = (self.vehicles_count, len(self.features))  # self.space(), without building a Box each step
        if self.deferred:
            return np.zeros(shape, dtype=np.float32)
        if not self.env.road or not self.covers():
            return super().observe()
        ego = self.observer_vehicle
        rows = [feature_row(ego, self.features, True)]
        relative = [j for j, f in enumerate(self.features) if f in _RELATIVE] if not self.absolute else []
        for v in observed(self):
            row = feature_row(v, self.features, self.observe_intentions)
            row[relative] -= rows[0][relative]
            rows.append(row)
        obs = np.zeros(shape)
        obs[: len(rows)] = rows
        if self.normalize:
            self._normalize(obs[: len(rows)])
        return obs.astype(np.float32)

    def _normalize(self, obs: np.ndarray) -> None:
        """``normalize_obs`` on the observed rows, in place (padding rows stay 0, as in highway-env)."""
        if not self.features_range:
            super().normalize_obs(pd.DataFrame())  # sets highway-env's default ranges
        for feature, (low, high) in self.features_range.items():
            if feature in self.features:
                j = self.features.index(feature)
                obs[:, j] = utils.lmap(obs[:, j], [low, high], [-1, 1])
                if self.clip:
                    obs[:, j] = np.clip(obs[:, j], -1, 1)


class ObserveAfterStep(gym.Wrapper):
    """Observe the state a step ends in, once, with ``NumpyKinematics``.

    intersection-v0 observes *before* it clears and spawns vehicles at the end
    of ``step``, so its observation is one spawn stale and is not a function of
    the state; a restored env could not return it. This wrapper observes once
    the step is over, and defers the env's own observation, which nothing
    reads (``AbstractEnv._info`` does not; highway-v0's is the same array).
    Each reset builds a new Kinematics observation type; the wrapper makes it
    a ``NumpyKinematics``.
    """

    def reset(self, **kwargs: Any):
        out = self.env.reset(**kwargs)
        obs_type = self.env.unwrapped.observation_type
        if type(obs_type) is KinematicObservation:
            obs_type.__class__ = NumpyKinematics  # same state, numpy observe
        return out

    def step(self, action: Any):
        obs_type = self.env.unwrapped.observation_type
        with _deferred(obs_type):
            _, reward, terminated, truncated, info = self.env.step(action)
        return obs_type.observe(), reward, terminated, truncated, info


@contextlib.contextmanager
def _deferred(obs_type: Any) -> Iterator[None]:
    """Let ``obs_type`` skip its observations inside the block, if it is a ``NumpyKinematics``."""
    if not isinstance(obs_type, NumpyKinematics):
        yield
        return
    obs_type.deferred = True
    try:
        yield
    finally:
        obs_type.deferred = False
