"""Each domain's episode outcome (success, failure, time-out), read from the env's own signals in scripted
scenes: an independent judge (where the agent is, what the env reports) against ``Domain.outcome``."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.envs.box2d import bipedal_walker as bw
from minigrid.core.world_object import Ball

from pifuzz_rllib.core import domains
from pifuzz_rllib.core.domains.base import FAILURE, SUCCESS, TIMEOUT, set_elapsed_steps
from pifuzz_rllib.examples.heuristics import lunar_lander


def run(domain, env, act, obs, limit=3000):
    """Step ``act(obs)`` until the episode ends; the outcome and the last step's return values."""
    for _ in range(limit):
        obs, r, term, trunc, info = env.step(act(obs))
        if term or trunc:
            return domain.outcome(env, float(r), term, trunc, info), r, term, trunc
    raise AssertionError("the episode did not end")


# -- lunar-lander -----------------------------------------------------------------


def test_lunar_lander_a_lander_that_does_nothing_crashes():
    d = domains.get("lunar-lander")
    env = d.make_env()
    obs, _ = env.reset(seed=0)
    outcome, r, term, _ = run(d, env, lambda o: 0, obs)
    assert (outcome, r, term) == (FAILURE, -100, True) and env.unwrapped.game_over


def test_lunar_lander_the_heuristic_lands_at_rest():
    d = domains.get("lunar-lander")
    env = d.make_env()
    obs, _ = env.reset(seed=1)
    outcome, r, term, _ = run(d, env, lunar_lander, obs)
    assert (outcome, r, term) == (SUCCESS, 100, True) and not env.unwrapped.lander.awake


def test_lunar_lander_flying_off_the_screen_is_a_failure():
    d = domains.get("lunar-lander")
    env = d.make_env()
    env.reset(seed=0)
    u = env.unwrapped
    u.lander.position = (-1.0, u.lander.position.y)  # past the left edge: |x| >= 1 after the step
    outcome, r, term, _ = run(d, env, lambda o: 0, None, limit=1)
    assert (outcome, r, term) == (FAILURE, -100, True) and not u.game_over


def test_lunar_lander_the_step_limit_is_a_time_out():
    d = domains.get("lunar-lander")
    env = d.make_env()
    obs, _ = env.reset(seed=1)
    set_elapsed_steps(env, 999)  # LunarLander-v3 stops at 1000 steps
    outcome, _, term, trunc = run(d, env, lunar_lander, obs, limit=1)
    assert (outcome, term, trunc) == (TIMEOUT, False, True)


# -- bipedal ----------------------------------------------------------------------


def test_bipedal_walking_past_the_end_of_the_course_is_a_success():
    d = domains.get("bipedal")
    env = d.make_env()
    obs, _ = env.reset(seed=0)
    u = env.unwrapped
    end = (bw.TERRAIN_LENGTH - bw.TERRAIN_GRASS) * bw.TERRAIN_STEP
    dx = end + 0.5 - u.hull.position.x
    for body in [u.hull, *u.legs]:  # the walker carried, whole, to just past the end
        body.position = (body.position.x + dx, body.position.y + u.terrain_y[-1] - u.terrain_y[0])
    outcome, r, term, _ = run(d, env, lambda o: np.zeros(4, dtype=np.float32), obs, limit=1)
    assert (outcome, term) == (SUCCESS, True) and r > -100 and not u.game_over


def test_bipedal_a_walker_that_does_nothing_falls_when_pushed_over():
    d = domains.get("bipedal")
    env = d.make_env()
    obs, _ = env.reset(seed=0)
    env.unwrapped.hull.angle = 2.0  # tipped over: the hull meets the ground
    outcome, r, term, _ = run(d, env, lambda o: np.zeros(4, dtype=np.float32), obs)
    assert (outcome, r, term) == (FAILURE, -100, True) and env.unwrapped.game_over


def test_bipedal_the_step_limit_is_a_time_out():
    d = domains.get("bipedal")
    env = d.make_env()
    obs, _ = env.reset(seed=0)
    set_elapsed_steps(env, 1599)  # BipedalWalker-v3 stops at 1600 steps
    outcome, _, term, trunc = run(d, env, lambda o: np.zeros(4, dtype=np.float32), obs, limit=1)
    assert (outcome, term, trunc) == (TIMEOUT, False, True)


# -- MiniGrid ---------------------------------------------------------------------


def minigrid(name, **options):
    d = domains.get(name, **options)
    env = d.make_env()
    env.reset(seed=0)
    return d, env, env.unwrapped


def test_dynamic_obstacles_reaching_the_goal_is_a_success():
    d, env, u = minigrid("dynamic-obstacles")
    for b in u.obstacles:  # no ball in the way
        u.grid.set(*b.cur_pos, None)
    u.obstacles = []
    u.agent_pos, u.agent_dir = (u.width - 2, u.height - 3), 1  # above the goal, facing down
    outcome, r, term, _ = run(d, env, lambda o: 2, None, limit=1)
    assert (outcome, term) == (SUCCESS, True) and r > 0


def test_dynamic_obstacles_walking_into_a_ball_is_a_failure():
    d, env, u = minigrid("dynamic-obstacles")
    ball = Ball()
    u.grid.set(2, 1, ball)
    ball.cur_pos = (2, 1)
    u.obstacles = [ball]
    u.agent_pos, u.agent_dir = (1, 1), 0  # the ball just right of the agent
    u._np_random = np.random.default_rng(0)
    u.grid.set(1, 2, Ball())  # block the ball's moves except staying: every cell around it is taken
    u.grid.set(3, 1, Ball())
    u.grid.set(2, 2, Ball())
    outcome, r, term, _ = run(d, env, lambda o: 2, None, limit=1)
    assert (outcome, r, term) == (FAILURE, -1, True)


def test_minigrid_max_steps_is_a_time_out():
    d, env, u = minigrid("dynamic-obstacles")
    u.step_count = u.max_steps - 1
    outcome, _, term, trunc = run(d, env, lambda o: 0, None, limit=1)  # turn left: nothing else happens
    assert (outcome, term, trunc) == (TIMEOUT, False, True)


def test_goto_object_done_beside_the_target_is_a_success_and_elsewhere_a_failure():
    d, env, u = minigrid("goto-object")
    tx, ty = u.target_pos
    beside = next(
        (x, y) for x, y in [(tx - 1, ty), (tx + 1, ty), (tx, ty - 1), (tx, ty + 1)] if u.grid.get(x, y) is None
    )
    u.agent_pos = beside
    outcome, r, term, _ = run(d, env, lambda o: 6, None, limit=1)  # MiniGrid's done
    assert (outcome, term) == (SUCCESS, True) and r > 0

    d, env, u = minigrid("goto-object")
    tx, ty = u.target_pos
    far = next(
        (x, y)
        for x in range(1, u.width - 1)
        for y in range(1, u.height - 1)
        if abs(x - tx) + abs(y - ty) > 1 and u.grid.get(x, y) is None
    )
    u.agent_pos = far
    outcome, r, term, _ = run(d, env, lambda o: 6, None, limit=1)
    assert (outcome, r, term) == (FAILURE, 0, True)


# -- traffic ----------------------------------------------------------------------


def traffic(name):
    """highway-env's own env (highway's reference simulator), whose vehicles the tests move by hand."""
    d = domains.get(name, **({"sim": "highway-env"} if name == "highway" else {}))
    env = d.make_env()
    env.reset(seed=0)
    return d, env, env.unwrapped


@pytest.mark.parametrize("name", ["highway", "intersection"])
def test_traffic_a_car_driven_into_the_ego_is_a_crash(name):
    d, env, u = traffic(name)
    other = next(v for v in u.road.vehicles if v is not u.vehicle)
    other.position = u.vehicle.position.copy()  # on top of the ego: the next step's collision check hits
    other.heading = u.vehicle.heading
    outcome, _, term, _ = run(d, env, lambda o: 1, None, limit=1)
    assert (outcome, term) == (FAILURE, True) and u.vehicle.crashed


def test_highway_surviving_the_whole_episode_is_a_success():
    d, env, u = traffic("highway")
    u.road.vehicles = [u.vehicle]  # nobody to crash into
    outcome, _, term, trunc = run(d, env, lambda o: 1, None, limit=200)
    assert (outcome, term, trunc) == (SUCCESS, False, True) and not u.vehicle.crashed


def test_intersection_arriving_is_a_success_and_standing_still_a_time_out():
    d, env, u = traffic("intersection")
    u.road.vehicles = [u.vehicle]
    u.config["spawn_probability"] = 0.0  # no traffic at all
    outcome, _, term, _ = run(d, env, lambda o: 2, None, limit=200)  # FASTER
    assert (outcome, term) == (SUCCESS, True) and u.has_arrived(u.vehicle)

    d, env, u = traffic("intersection")
    u.road.vehicles = [u.vehicle]
    u.config["spawn_probability"] = 0.0
    outcome, _, term, trunc = run(d, env, lambda o: 0, None, limit=200)  # SLOWER: stops before the crossing
    assert (outcome, term, trunc) == (TIMEOUT, False, True) and not u.has_arrived(u.vehicle)
