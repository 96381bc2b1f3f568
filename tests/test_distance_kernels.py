"""The planner's bounded distance and cost pass against slow references: exact within the limit, +inf beyond."""

from __future__ import annotations

import math

import numpy as np
import pytest

from botlab.maps.grid import OccupancyGrid
from botlab.planning import distance_kernels as dk
from botlab.planning import cost_kernels
from botlab.planning.astar import SAFETY_EPS, Planner, distances_and_costs
from botlab.planning.distances import obstacle_distances
from botlab.planning.params import PlannerParams


def reference_distances(cells: np.ndarray, mpc: float) -> np.ndarray:
    """float32 meters, correctly rounded (sqrt in float64, then float32 times the float32 cell size)."""
    occ = np.argwhere(cells > 0)
    out = np.zeros(cells.shape, np.float32)
    for y, x in np.argwhere(cells < 0):
        if len(occ) == 0:
            out[y, x] = np.inf
            continue
        d2 = int(((occ - (y, x)) ** 2).sum(axis=1).min())
        out[y, x] = np.float32(math.sqrt(d2)) * np.float32(mpc)
    return out


def sparse_grid(seed, h=45, w=60, p_wall=0.01, unknown=0.05):
    rng = np.random.default_rng(seed)
    cells = np.full((h, w), -80, np.int8)
    cells[rng.random((h, w)) < p_wall] = 90
    cells[rng.random((h, w)) < unknown] = 0
    return cells


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("max_cost", [0.3, 0.55, 1.0])
def test_bounded_distances_exact_within_the_limit_and_inf_beyond(seed, max_cost):
    cells = sparse_grid(seed, 60, 80, p_wall=0.003 * (0.3 / max_cost) ** 2 + 0.0005)
    grid = OccupancyGrid(cells, 0.0, 0.0, 0.05)
    params = PlannerParams(max_distance_with_cost=max_cost, prune_clearance=0.15)
    dg, cost, box, safe = distances_and_costs(grid, params, params.robot_radius + SAFETY_EPS)
    ref = reference_distances(cells, 0.05)
    limit_cells = math.ceil(params.distance_limit / 0.05)
    assert dg.limit == pytest.approx(limit_cells * 0.05)
    within = ref <= limit_cells * np.float32(0.05)
    np.testing.assert_array_equal(dg.distances[within], ref[within])  # bit for bit
    assert np.isinf(dg.distances[~within]).all() and (ref[~within] > dg.limit).all()
    assert (~within).any() and (within & (cells < 0)).any()  # both cases occur
    # the costs equal cost_grid() on the exact distances everywhere (beyond the limit is one meter's cost)
    expected = cost_kernels.cost_grid(ref, params.robot_radius + SAFETY_EPS, params.robot_radius, max_cost,
                              params.obstacle_cost_weight, params.distance_cost_exponent, 0.05)
    np.testing.assert_array_equal(cost, expected)
    x0, y0, x1, y1 = box
    np.testing.assert_array_equal(safe[:, :x1 - x0], np.isfinite(expected.reshape(62, 82)[y0 + 1:y1 + 1, x0 + 1:x1 + 1]))
    assert safe.shape[1] % 8 == 0 and not safe[:, x1 - x0:].any()


def test_obstacle_distances_are_correctly_rounded_and_equal_the_bounded_pass():
    """OpenCV alone is at times one float32 step off (and not the same from call to call): finish_distances
    rounds once from the recovered integer d^2, so both paths give the correctly rounded distance."""
    cells = sparse_grid(3, 80, 90, p_wall=0.03)
    grid = OccupancyGrid(cells, -1.0, -2.0, 0.05)
    planner = Planner(grid, PlannerParams())
    d = planner.dgrid.distances
    exact = obstacle_distances(grid)
    np.testing.assert_array_equal(exact, reference_distances(cells, 0.05))
    fin = np.isfinite(d)
    np.testing.assert_array_equal(d[fin], exact[fin])
    assert (exact[~fin] > planner.dgrid.limit).all()


def test_known_island_in_unknown_grid_and_empty_maps():
    rng = np.random.default_rng(5)
    cells = np.zeros((120, 150), np.int8)
    island = np.full((30, 41), -60, np.int8)
    island[rng.random(island.shape) < 0.02] = 70
    cells[40:70, 90:131] = island
    dg, cost, box, safe = distances_and_costs(OccupancyGrid(cells, 0, 0, 0.05), PlannerParams(), 0.1 + SAFETY_EPS)
    assert box == (90, 40, 131, 70)
    ref = reference_distances(cells, 0.05)
    fin = np.isfinite(dg.distances)
    np.testing.assert_array_equal(dg.distances[fin], ref[fin])
    assert (dg.distances[cells >= 0] == 0).all()
    # every cell unknown: nothing free, nothing safe
    dg, cost, box, safe = distances_and_costs(OccupancyGrid(np.zeros((5, 5), np.int8), 0, 0, 0.05), PlannerParams(), 0.1)
    assert not dg.distances.any() and np.isinf(cost).all()
    # free cells and no obstacle at all: +inf distance, one meter's cost
    free = np.full((6, 7), -10, np.int8)
    dg, cost, box, safe = distances_and_costs(OccupancyGrid(free, 0, 0, 0.05), PlannerParams(), 0.1)
    assert np.isinf(dg.distances).all()
    assert (cost.reshape(8, 9)[1:-1, 1:-1] == np.float32(0.05)).all()


def test_wide_limit_falls_back_to_the_exact_transform():
    cells = sparse_grid(1, 40, 40, p_wall=0.01)
    grid = OccupancyGrid(cells, 0, 0, 0.01)  # 1 m at 1 cm cells: 100 cells, beyond the bounded pass
    params = PlannerParams(max_distance_with_cost=1.0)
    assert math.ceil(params.distance_limit / 0.01) > dk.MAX_LIMIT_CELLS
    planner = Planner(grid, params)
    assert planner.dgrid.limit == math.inf
    np.testing.assert_array_equal(planner.dgrid.distances, obstacle_distances(grid))


def test_column_distances_match_reference():
    rng = np.random.default_rng(2)
    box = np.where(rng.random((30, 23)) < 0.05, 50, -50).astype(np.int8)
    col = dk.column_distances(box, 7)
    for y in range(30):
        for x in range(23):
            ys = np.flatnonzero(box[:, x] > 0)
            expected = min(7, np.abs(ys - y).min()) if len(ys) else 7
            assert col[y, x] == expected
