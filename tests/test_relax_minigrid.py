"""MiniGrid relaxations change the relaxed attribute only, and make the state easier."""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import pytest
from minigrid.core.constants import COLOR_TO_IDX, OBJECT_TO_IDX

from pifuzz_rllib.core import domains
from pifuzz_rllib.core.domains.minigrid_common import EMPTY_CELL, grid_array

EMPTY = list(EMPTY_CELL)
OBJECTS = {OBJECT_TO_IDX[t] for t in ("key", "ball", "box")}


def plain(d, state) -> dict:
    """``state`` as plain Python values, as Arrow reads it back."""
    return pa.array([state], type=d.state_type).to_pylist()[0]


def start(d, seed: int = 0) -> dict:
    """The plain record of a freshly reset env of ``d``."""
    env = d.make_env()
    env.reset(seed=seed)
    return plain(d, d.snapshot(env))


def changed_cells(before: dict, after: dict) -> list[tuple[int, int]]:
    a, b = grid_array(before), grid_array(after)
    return [tuple(int(v) for v in ij) for ij in np.argwhere((a != b).any(axis=2))]


def without(state: dict, *keys: str) -> dict:
    return {k: v for k, v in state.items() if k not in keys}


@pytest.fixture
def goto():
    return domains.get("goto-object", size=8, num_objs=4, remove=2)


@pytest.fixture
def dyn():
    return domains.get("dynamic-obstacles", remove=2)


def test_goto_relax_empties_exactly_remove_distractor_cells(goto):
    s = start(goto)
    r = plain(goto, goto.relax(s, np.random.default_rng(0)))
    cells = changed_cells(s, r)
    assert len(cells) == goto.remove
    assert all(grid_array(r)[c].tolist() == EMPTY for c in cells)


def test_goto_relax_removes_only_objects_other_than_the_target(goto):
    s = start(goto)
    r = plain(goto, goto.relax(s, np.random.default_rng(1)))
    target = (OBJECT_TO_IDX[s["target_type"]], COLOR_TO_IDX[s["target_color"]])
    removed = [tuple(int(v) for v in grid_array(s)[c][:2]) for c in changed_cells(s, r)]
    assert all(t in OBJECTS and (t, c) != target for t, c in removed)


def test_goto_relax_keeps_the_target_cell(goto):
    s = start(goto)
    r = plain(goto, goto.relax(s, np.random.default_rng(1)))
    assert tuple(s["target_pos"]) not in changed_cells(s, r)


def test_goto_relax_keeps_everything_but_the_grid(goto):
    s = start(goto)
    r = plain(goto, goto.relax(s, np.random.default_rng(2)))
    assert without(r, "grid") == without(s, "grid")


def test_goto_relax_removes_what_is_left_when_fewer_than_remove(goto):
    one_left = plain(goto, goto.relax(start(goto), np.random.default_rng(3)))  # 3 distractors - 2
    r = plain(goto, goto.relax(one_left, np.random.default_rng(3)))
    assert len(changed_cells(one_left, r)) == 1


def test_goto_without_distractors_is_not_relaxable():
    d = domains.get("goto-object")  # 2 objects: one distractor
    once = d.relax(start(d), np.random.default_rng(4))
    with pytest.raises(domains.NotRelaxable):
        d.relax(once, np.random.default_rng(4))


def test_dynamic_relax_empties_exactly_remove_ball_cells(dyn):
    s = start(dyn)
    r = plain(dyn, dyn.relax(s, np.random.default_rng(0)))
    cells = changed_cells(s, r)
    assert len(cells) == dyn.remove
    assert all(grid_array(s)[c][0] == OBJECT_TO_IDX["ball"] for c in cells)
    assert all(grid_array(r)[c].tolist() == EMPTY for c in cells)


def test_dynamic_relax_drops_the_same_balls_from_the_obstacle_list_in_order(dyn):
    s = start(dyn)
    r = plain(dyn, dyn.relax(s, np.random.default_rng(5)))
    gone = {tuple(c) for c in changed_cells(s, r)}
    assert r["obstacles"] == [p for p in s["obstacles"] if tuple(p) not in gone]


def test_dynamic_relax_keeps_everything_but_the_balls(dyn):
    s = start(dyn)
    r = plain(dyn, dyn.relax(s, np.random.default_rng(6)))
    assert without(r, "grid", "obstacles") == without(s, "grid", "obstacles")


def test_dynamic_without_balls_is_not_relaxable():
    d = domains.get("dynamic-obstacles", remove=3)  # 6x6: 3 balls
    empty = d.relax(start(d), np.random.default_rng(7))
    assert empty["obstacles"] == []
    with pytest.raises(domains.NotRelaxable):
        d.relax(empty, np.random.default_rng(7))
