"""FrontierView: the value object a Planner hands frontier search, and that frontiers reads nothing else of it."""

from __future__ import annotations

import ast
import dataclasses
from pathlib import Path

import numpy as np
import pytest

from botlab.maps import OccupancyGrid
from botlab.planning.astar import Planner
from botlab.planning.distances import DistanceGrid
from botlab.planning.frontier_view import FrontierView, padded_width
from botlab.planning.params import PlannerParams

PARAMS = PlannerParams(robot_radius=0.1, max_distance_with_cost=0.3)


def room():
    """A 3 m x 2 m map at 0.05 m: free inside a wall ring, unknown around it, a pillar in the middle."""
    grid = OccupancyGrid.empty(4.0, 3.0, 0.05, -2.0, -1.5)
    grid.cells[5:55, 10:70] = 100
    grid.cells[6:54, 11:69] = -100
    grid.cells[28:32, 38:42] = 100
    return grid


def test_the_view_shares_the_planners_arrays_and_is_frozen():
    planner = Planner(room(), PARAMS)
    view = planner.frontier_view
    assert isinstance(view, FrontierView)
    assert view.step_costs is planner.cost_padded and view.grid is planner.dgrid
    assert (view.width, view.height, view.pw, view.mpc) == (planner.width, planner.height, planner.pw, planner.mpc)
    assert view.known_box == planner.known_box and view.min_step == planner.min_step
    with pytest.raises(dataclasses.FrozenInstanceError):
        view.min_step = 1.0  # type: ignore[misc]


def test_safe_flags_and_indices_agree_with_the_planner():
    planner = Planner(room(), PARAMS)
    view = planner.frontier_view
    safe = planner.safe
    for cx, cy in [(0, 0), (12, 7), (20, 20), (40, 30), (68, 53), (79, 59)]:
        assert view.is_safe_cell(cx, cy) == bool(safe[cy, cx]) == planner.is_safe_cell(cx, cy)
        assert view.padded_index(cx, cy) == planner.padded_index(cx, cy)
    assert not view.is_safe_cell(-1, 0) and not view.is_safe_cell(view.width, 0)
    x0, y0, x1, y1 = view.known_box
    flags = view.safe_in_box(x0, y0, x1, y1)
    assert flags is view.safe_box  # the distance pass's own flags, not a copy
    assert flags.shape == (y1 - y0, padded_width(x1 - x0))
    assert np.array_equal(flags[:, :x1 - x0].astype(bool), safe[y0:y1, x0:x1])
    assert not flags[:, x1 - x0:].any()
    other = view.safe_in_box(x0 + 3, y0 + 2, x1 - 1, y1 - 4)  # any other box: made from the costs
    assert np.array_equal(other[:, :x1 - 1 - x0 - 3].astype(bool), safe[y0 + 2:y1 - 4, x0 + 3:x1 - 1])


def test_line_of_sight_blocks_on_occupied_cells_or_on_unknown_without_a_map():
    grid = room()
    view = Planner(grid, PARAMS).frontier_view
    assert np.array_equal(view.blocked_flat.astype(bool), (grid.cells > 0).ravel())
    assert view.blocked_flat is view.blocked_flat  # made once
    d = np.full((10, 12), 1.0, np.float32)
    d[4, :6] = 0.0
    distance_only = Planner(DistanceGrid(d, 0.0, 0.0, 0.1), PARAMS).frontier_view
    assert distance_only.occupied is None and distance_only.known_box is None and distance_only.safe_box is None
    assert np.array_equal(distance_only.blocked_flat.astype(bool), (d <= 0).ravel())


def test_frontiers_reads_only_the_view_of_a_planner():
    """frontiers.py may ask a Planner for its view and for an exact cell path, nothing else of it."""
    import botlab.planning.frontiers as fr

    tree = ast.parse(Path(fr.__file__).read_text())
    used = {node.attr for node in ast.walk(tree)
            if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id == "planner"}
    assert used <= {"frontier_view", "cell_path"}, used
