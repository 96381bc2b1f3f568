"""Issue 13, finding 2: the original harness's robot-radius boundary in its float arithmetic, and the escape.

The tests of the boundary and the escape failed on main 33cd883 ("start is blocked").
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from botlab.planning.astar import START_BLOCKED, Planner
from botlab.bench.plan import edge_gap_map, fine_boundary_map
from botlab.experiments.plan_cases import Case, is_safe_cell, judge
from botlab.planning.params import PlannerParams
from botlab.planning.safety import counted_offset, recovered_square

NO_ESCAPE = PlannerParams(escape_radius=0.0)


def test_the_float_arithmetic_on_both_sides_of_the_boundary():
    # 0.05f is above 0.05: 2 cells come out above 0.1 and are not counted
    assert float(np.float32(0.05)) * 2 > 0.1
    assert not counted_offset(4, 0.1, 0.05)
    assert counted_offset(2, 0.1, 0.05)  # sqrt(2) cells = 0.0707 m
    # 0.02f is below 0.02: 5 cells come out below 0.1 and are counted
    assert float(np.float32(0.02)) * 5 < 0.1
    assert counted_offset(25, 0.1, 0.02)
    assert not counted_offset(26, 0.1, 0.02)
    # 0.04f is below 0.04 too: 2 cells at 0.08 m are counted
    assert counted_offset(4, 0.08, 0.04) and not counted_offset(4, 0.1, 0.05)
    for k in (0, 1, 2, 4, 5, 25, 101):  # the squared offset comes back from a stored float32 distance
        d = np.float32(np.float32(math.sqrt(k)) * np.float32(0.05))
        assert recovered_square(d, 0.05) == k


def test_harness_is_safe_cell_follows_the_original_boundary():
    cells = np.full((20, 20), -127, np.int8)
    cells[10, 10] = 127
    assert is_safe_cell(cells, 12, 10, 0.1, 0.05)  # 2 cells: 0.10000000149 > 0.1, not counted
    assert not is_safe_cell(cells, 11, 11, 0.1, 0.05)  # sqrt 2 cells
    assert not is_safe_cell(cells, 15, 10, 0.1, 0.02)  # 5 cells at 0.02 m: 0.0999999978, counted


def test_start_exactly_at_the_radius_is_planned_from_as_the_original_does():
    grid, cases = edge_gap_map()
    case = next(c for c in cases if c.name.startswith("start 2 cells"))
    planner = Planner(grid, NO_ESCAPE)
    result = planner.plan(case.start, case.goal)
    assert result.ok, result.reason
    assert not result.escaped and result.note == ""
    assert tuple(result.poses[0, :2]) == case.start
    ok, message = judge(grid, Case(case.start, case.goal, True, 1), result.poses)
    assert ok, message
    # its neighbours are still checked by the planner's own rule: every cell after the start is safe
    assert all(planner.is_safe_cell(int(x), int(y)) for x, y in result.cells[1:])


def test_start_inside_the_radius_is_refused_without_escape_and_escapes_with_it():
    for grid, cases in (edge_gap_map(), fine_boundary_map()):
        case = next(c for c in cases if c.expect == "escape")
        assert Planner(grid, NO_ESCAPE).plan(case.start, case.goal).reason == START_BLOCKED
        planner = Planner(grid, PlannerParams())
        result = planner.plan(case.start, case.goal)
        assert result.ok and result.escaped, result.reason
        assert "within the robot radius" in result.note and "nearest safe cell" in result.note
        np.testing.assert_array_equal(result.poses[0, :2], case.start)
        np.testing.assert_allclose(result.poses[1, :2], result.escape)
        ecx, ecy = grid.world_to_cell(*result.escape)
        assert planner.is_safe_cell(ecx, ecy)
        # the nearest: no safe cell is closer to the start cell
        scx, scy = grid.world_to_cell(*case.start)
        safe = planner.safe
        ys, xs = np.nonzero(safe)
        nearest = np.hypot(xs - scx, ys - scy).min()
        assert math.hypot(ecx - scx, ecy - scy) == pytest.approx(nearest)
        assert planner.path_is_safe(result.poses[1:])  # from the escape cell on, the usual safe path


def test_a_start_in_a_wall_is_refused_even_with_escape():
    grid, cases = edge_gap_map()
    wall = (0.0, 0.0)  # the wall across the middle
    assert grid.cells[grid.world_to_cell(*wall)[1], grid.world_to_cell(*wall)[0]] > 0
    result = Planner(grid, PlannerParams()).plan(wall, cases[0].goal)
    assert not result.ok and result.reason == START_BLOCKED
