"""GridFrame: one world <-> cell rule for the occupancy grid, the planner's distances and the simulator's worlds."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from botlab.errors import BotlabError
from botlab.geometry import Pose2D
from botlab.maps import GridFrame, OccupancyGrid
from botlab.planning.distances import DistanceGrid
from botlab.sim.world import World, parse_world

FRAME = GridFrame(-1.0, -0.5, 0.05, 40, 30)
NAN = float("nan")


def _probe_points() -> list[tuple[float, float]]:
    """Cell edges (exact multiples of the cell size), just either side of them, outside, and not finite."""
    xs = [FRAME.origin_x + k * FRAME.meters_per_cell for k in (0, 1, 7, 39, 40, 41)]
    xs += [x + d for x in xs[:3] for d in (-1e-9, 1e-9)] + [FRAME.origin_x - 0.05, FRAME.origin_x - 0.051, 0.0]
    ys = [FRAME.origin_y + k * FRAME.meters_per_cell for k in (0, 1, 29, 30)] + [FRAME.origin_y - 1e-9, 0.3]
    bad = [NAN, math.inf, -math.inf, 1e300]
    return [(x, y) for x in xs + bad for y in ys + bad]


def test_the_three_grids_agree_on_edges_and_nan():
    grid = OccupancyGrid(np.full((FRAME.height, FRAME.width), -100, np.int8), FRAME.origin_x, FRAME.origin_y,
                         FRAME.meters_per_cell)
    grid.cells[10, 10] = 100
    dgrid = DistanceGrid.from_grid(grid)
    assert grid.frame == dgrid.frame == FRAME
    sim_frame = World._as_frame(grid)  # the simulator's grids (rasterize, reachable cells) take their frame so
    points = _probe_points()
    for x, y in points:
        want = FRAME.world_to_cell(x, y)
        assert grid.world_to_cell(x, y) == dgrid.world_to_cell(x, y) == sim_frame.world_to_cell(x, y) == want
        assert grid.in_bounds(*want) == dgrid.in_bounds(*want) == FRAME.contains(*want)
    # arrays give the same cells as one point at a time, in every grid
    xs, ys = np.array(points).T
    for cells in (grid.world_to_cell(xs, ys), dgrid.world_to_cell(xs, ys), FRAME.world_to_cell(xs, ys)):
        assert [tuple(map(int, c)) for c in zip(*cells)] == [FRAME.world_to_cell(x, y) for x, y in points]


def test_edge_rule_is_truncation_as_compat_says():
    ox, oy, mpc = FRAME.origin_x, FRAME.origin_y, FRAME.meters_per_cell
    assert FRAME.world_to_cell(ox, oy) == (0, 0)
    assert FRAME.world_to_cell(ox + mpc, oy + 29 * mpc) == (1, 29)
    assert FRAME.world_to_cell(ox - 0.01, oy - 0.01) == (0, 0)  # truncating: just below the origin is cell 0
    assert FRAME.world_to_cell(ox - 0.06, oy) == (-1, 0)
    assert not FRAME.contains(*FRAME.world_to_cell(ox + 40 * mpc, oy))
    assert FRAME.contains(*FRAME.world_to_cell(ox + 40 * mpc - 1e-9, oy))


def test_nan_is_never_a_cell():
    for x, y in ((NAN, 0.0), (0.0, NAN), (math.inf, 0.0), (0.0, -math.inf), (NAN, NAN)):
        assert FRAME.world_to_cell(x, y) == (-1, -1)
        assert FRAME.contains_point(x, y) is False
    cx, cy = FRAME.world_to_cell(np.array([0.0, NAN]), np.array([NAN, 0.1]))
    assert cx.tolist() == [-1, -1] and cy.tolist() == [-1, -1]
    assert FRAME.contains(cx, cy).tolist() == [False, False]


def test_frame_validates():
    for bad in ((0.0, 0.0, 0.0, 1, 1), (0.0, 0.0, NAN, 1, 1), (NAN, 0.0, 0.05, 1, 1), (0.0, 0.0, 0.05, -1, 1)):
        with pytest.raises(ValueError):
            GridFrame(*bad)


def test_sim_world_start_cell_uses_the_frame_rule():
    world = parse_world("box -1 -1 1 1\nstart 0 0 0\n")
    frame = world.grid_frame(0.05)
    reach = world.reachable_free_cells(frame, 0.0)
    sx, sy = frame.world_to_cell(0.0, 0.0)
    assert reach[sy, sx]
    # a wall through a point marks that point's cell (the rasterising kernel floors; inside the grid it agrees)
    grid = world.rasterize(spec=frame)
    for x, y in ((-1.0, 0.3), (1.0, -0.7), (0.2, 1.0), (0.5, -1.0)):
        cx, cy = frame.world_to_cell(x, y)
        assert grid.cells[cy, cx] > 0
    # a start that is not a number is outside every grid: a clear error, not a crash on int(nan)
    lost = World(world.segments, start=Pose2D(NAN, 0.0, 0.0))
    with pytest.raises(BotlabError, match="outside the grid"):
        lost.reachable_free_cells(frame, 0.0)
    with pytest.raises(BotlabError):
        world.rasterize(spec=object())


frames = st.builds(GridFrame, st.floats(-50, 50), st.floats(-50, 50), st.floats(0.01, 0.5),
                   st.integers(1, 400), st.integers(1, 400))


@settings(max_examples=200, deadline=None)
@given(frames, st.data())
def test_cell_round_trip(frame, data):
    cx = data.draw(st.integers(0, frame.width - 1))
    cy = data.draw(st.integers(0, frame.height - 1))
    x, y = frame.cell_to_world(cx, cy)
    assert frame.world_to_cell(x, y) == (cx, cy)
    assert frame.contains_point(x, y)


@settings(max_examples=200, deadline=None)
@given(frames, st.floats(0, 1, exclude_max=True), st.floats(0, 1, exclude_max=True))
def test_point_round_trip(frame, u, v):
    x = frame.origin_x + u * frame.width * frame.meters_per_cell
    y = frame.origin_y + v * frame.height * frame.meters_per_cell
    cell = frame.world_to_cell(x, y)
    if frame.contains(*cell):  # float rounding may put a point at the far edge into the next cell
        wx, wy = frame.cell_to_world(*cell)
        half = frame.meters_per_cell / 2 + 1e-9 * max(1.0, abs(x), abs(y))
        assert abs(wx - x) <= half and abs(wy - y) <= half
    else:
        assert cell[0] in (frame.width, -1) or cell[1] in (frame.height, -1)
