"""A* planner: obstacle distances (COMPAT case), optimality against a slow reference, no-path reasons, pruning."""

from __future__ import annotations

import heapq
import math

import numpy as np
import pytest

from botlab.maps.grid import OccupancyGrid
from botlab.planning import astar_kernels, heap_kernels, line_kernels
from botlab.planning.astar import (GOAL_BLOCKED, GOAL_OUTSIDE, START_BLOCKED, START_OUTSIDE, UNREACHABLE, Planner,
                                   cell_path_cost, plan_path)
from botlab.planning.distances import DistanceGrid, obstacle_distances
from botlab.planning.params import PlannerParams

SQRT2 = math.sqrt(2.0)


# --- reference implementations (slow, obviously correct) -------------------------------------
def reference_distances(cells: np.ndarray, mpc: float) -> np.ndarray:
    occ = np.argwhere(cells > 0)
    out = np.zeros(cells.shape)
    for y, x in np.argwhere(cells < 0):
        out[y, x] = np.sqrt(((occ - (y, x)) ** 2).sum(axis=1)).min() * mpc if len(occ) else np.inf
    return out


def reference_cost(cost: np.ndarray, start: tuple[int, int], goal: tuple[int, int], diag: float = SQRT2) -> float:
    """Dijkstra with heapq on the 8-connected grid: entering cell b costs cost[b] (x diag on diagonals)."""
    h, w = cost.shape
    best = {start: 0.0}
    heap = [(0.0, start)]
    done = set()
    while heap:
        d, (x, y) = heapq.heappop(heap)
        if (x, y) in done:
            continue
        done.add((x, y))
        if (x, y) == goal:
            return d
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                if dx == dy == 0:
                    continue
                nx, ny = x + dx, y + dy
                if not (0 <= nx < w and 0 <= ny < h) or not np.isfinite(cost[ny, nx]):
                    continue
                nd = d + cost[ny, nx] * (diag if dx and dy else 1.0)
                if nd < best.get((nx, ny), math.inf):
                    best[(nx, ny)] = nd
                    heapq.heappush(heap, (nd, (nx, ny)))
    return math.inf


def random_grid(rng, h=24, w=30, p_wall=0.12, mpc=0.05) -> OccupancyGrid:
    cells = np.full((h, w), -100, np.int8)
    cells[rng.random((h, w)) < p_wall] = 100
    cells[rng.random((h, w)) < 0.03] = 0  # some unknown cells
    return OccupancyGrid(cells, -1.0, -0.5, mpc)


# --- obstacle distances --------------------------------------------------------------------
def test_obstacle_distance_compat_case():
    """COMPAT.md: 25x25 at 0.1 m, walls at index 1 and 23 (+50), interior free (-50), outside unknown (0)."""
    cells = np.zeros((25, 25), np.int8)
    cells[1:24, 1:24] = 50
    cells[2:23, 2:23] = -50
    grid = OccupancyGrid(cells, 0.0, 0.0, 0.1)
    dist = obstacle_distances(grid)
    assert dist.dtype == np.float32
    ref = np.zeros((25, 25))
    for y in range(2, 23):
        for x in range(2, 23):
            ref[y, x] = min(x - 1, 23 - x, y - 1, 23 - y) * 0.1  # the nearest wall cell is straight across
    np.testing.assert_allclose(dist, ref, atol=1e-4)
    assert (dist[cells >= 0] == 0).all()


def test_obstacle_distances_match_brute_force_on_random_grids():
    rng = np.random.default_rng(1)
    for _ in range(5):
        grid = random_grid(rng, 20, 17, p_wall=0.05, mpc=0.05)
        np.testing.assert_allclose(obstacle_distances(grid), reference_distances(grid.cells, 0.05), atol=1e-5)


def test_obstacle_distances_on_a_small_known_island_in_a_large_unknown_grid():
    """Only the box of known cells is transformed: the result equals the whole-grid brute force."""
    rng = np.random.default_rng(5)
    cells = np.zeros((120, 150), np.int8)
    island = np.full((14, 19), -60, np.int8)
    island[rng.random(island.shape) < 0.1] = 70
    cells[40:54, 90:109] = island
    grid = OccupancyGrid(cells, 0, 0, 0.05)
    np.testing.assert_allclose(obstacle_distances(grid), reference_distances(cells, 0.05), atol=1e-5)
    assert not obstacle_distances(OccupancyGrid(np.zeros((5, 5), np.int8), 0, 0, 0.05)).any()


def test_no_obstacle_gives_infinite_distance_on_free_cells():
    cells = np.full((5, 6), -10, np.int8)
    cells[0, 0] = 0
    d = obstacle_distances(OccupancyGrid(cells, 0, 0, 0.05))
    assert d[0, 0] == 0 and np.isinf(d[1:, :]).all()


# --- optimality ----------------------------------------------------------------------------
@pytest.mark.parametrize("seed", range(12))
def test_astar_cost_is_optimal_against_reference_dijkstra(seed):
    rng = np.random.default_rng(seed)
    grid = random_grid(rng)
    params = PlannerParams(robot_radius=0.05, max_distance_with_cost=0.3, obstacle_cost_weight=2.0,
                           distance_cost_exponent=float(rng.choice([1.0, 2.0])))
    planner = Planner(grid, params)
    cost2d = planner.cost_flat.reshape(grid.height, grid.width)
    free = np.argwhere(np.isfinite(cost2d))
    for _ in range(6):
        (sy, sx), (gy, gx) = free[rng.integers(len(free), size=2)]
        start_xy = grid.cell_to_world(sx, sy)
        goal_xy = grid.cell_to_world(gx, gy)
        result = planner.plan(start_xy, goal_xy)
        ref = reference_cost(cost2d, (sx, sy), (gx, gy))
        if math.isinf(ref):
            assert not result.ok and result.reason == UNREACHABLE
            continue
        assert result.ok, result.reason
        # the same float32 step costs, summed in float64 by both: optimal up to the 1e-12 tie-break factor
        assert result.cost == pytest.approx(ref, rel=1e-9)
        # the cell path is 8-connected, safe, from start to goal, and costs what was reported
        cells = result.cells
        assert tuple(cells[0]) == (sx, sy) and tuple(cells[-1]) == (gx, gy)
        assert np.isfinite(cost2d[cells[:, 1], cells[:, 0]]).all()
        assert cell_path_cost(planner.cost_flat, grid.width, cells, SQRT2) == pytest.approx(result.cost, rel=1e-9)


def test_chebyshev_mode_matches_reference_and_pyastar2d():
    """diag factor 1 (pyastar2d's cost model): same optimum as the reference and as pyastar2d."""
    pyastar2d = pytest.importorskip("pyastar2d")
    rng = np.random.default_rng(7)
    for _ in range(8):
        h, w = 20, 26
        weights = rng.integers(1, 9, size=(h, w)).astype(np.float32)
        weights[rng.random((h, w)) < 0.15] = np.inf
        weights[0, 0] = weights[-1, -1] = 1.0
        padded = heap_kernels.pad_grid(weights.astype(np.float64))
        n = len(padded)
        g, keys = np.empty(n), np.empty(n)
        parent, pos, items = (np.empty(n, np.int32) for _ in range(3))
        stamp = np.zeros(n, np.int32)
        goal = h * (w + 2) + w  # padded index of (w-1, h-1)
        cost, _ = astar_kernels.astar(padded, w + 2, (w + 2) + 1, goal, 1.0, 1.0, g, parent, pos, stamp, 1, keys, items)
        ref = reference_cost(weights.astype(np.float64), (0, 0), (w - 1, h - 1), diag=1.0)
        theirs = pyastar2d.astar_path(weights, (0, 0), (h - 1, w - 1), allow_diagonal=True)
        if math.isinf(ref):
            assert math.isinf(cost) and theirs is None
            continue
        assert cost == pytest.approx(ref, abs=1e-9)
        theirs_cost = cell_path_cost(weights.ravel().astype(np.float64), w, np.asarray(theirs)[:, ::-1], 1.0)
        assert theirs_cost == pytest.approx(ref, abs=1e-9)


# --- no-path reasons -----------------------------------------------------------------------
def corridor_grid() -> OccupancyGrid:
    """4 m x 2 m at 0.05 m: a wall across x = 2 m with a gap, a closed-off pocket on the right."""
    cells = np.full((40, 80), -100, np.int8)
    cells[[0, -1], :] = 100
    cells[:, [0, -1]] = 100
    cells[:, 40] = 100
    cells[15:25, 40] = -100  # gap
    cells[5:15, 60] = 100  # pocket walls
    cells[5, 60:79] = 100
    cells[15, 60:79] = 100
    cells[30:35, 5:10] = 0  # unknown patch
    return OccupancyGrid(cells, 0.0, 0.0, 0.05)


def test_no_path_reasons():
    grid = corridor_grid()
    planner = Planner(grid, PlannerParams())
    assert planner.plan((-1.0, 1.0), (1.0, 1.0)).reason == START_OUTSIDE
    assert planner.plan((1.0, 1.0), (5.0, 1.0)).reason == GOAL_OUTSIDE
    assert planner.plan((0.02, 1.0), (1.0, 1.0)).reason == START_BLOCKED  # in the wall cell
    assert planner.plan((1.0, 1.0), (2.0, 0.3)).reason == GOAL_BLOCKED  # next to the wall
    assert planner.plan((1.0, 1.0), (0.35, 1.6)).reason == GOAL_BLOCKED  # unknown cell
    assert planner.plan((1.0, 1.0), (3.5, 0.5)).reason == UNREACHABLE  # closed pocket
    r = planner.plan((1.0, 1.0), (float("nan"), 1.0))
    assert not r.ok and "finite" in r.reason
    ok = planner.plan((1.0, 1.0), (3.0, 1.6))
    assert ok.ok and len(ok.poses) >= 2
    msg = planner.plan((1.0, 1.0), (3.5, 0.5)).to_message(5)
    assert msg.path_length == 1  # "no path" per COMPAT: a path of length 1 or less


def test_plan_path_function_and_message():
    grid = corridor_grid()
    result = plan_path(grid, (1.0, 1.0), (3.0, 1.6), goal_theta=0.5)
    assert result.ok
    msg = result.to_message(123)
    assert msg.path_length == len(result.poses) and msg.path[-1].theta == pytest.approx(0.5)
    assert msg.path[0].x == pytest.approx(1.0) and msg.path[-1].x == pytest.approx(3.0)
    # also accepts a DistanceGrid
    assert plan_path(DistanceGrid.from_grid(grid), (1.0, 1.0), (3.0, 1.6)).cost == pytest.approx(result.cost)


# --- pruning -------------------------------------------------------------------------------
def test_pruning_keeps_safety_and_removes_clustered_points():
    grid = corridor_grid()
    planner = Planner(grid, PlannerParams())
    result = planner.plan((0.5, 0.5), (3.0, 1.8))
    assert result.ok
    raw = result.cells
    poses = result.poses
    assert len(poses) < len(raw) / 5  # far fewer way-points than cells
    assert planner.path_is_safe(poses)  # every segment crosses only safe cells
    seg = np.linalg.norm(np.diff(poses[:, :2], axis=0), axis=1)
    assert seg.min() >= PlannerParams().min_waypoint_spacing - 1e-9
    # headings point along the path
    d = np.diff(poses[:, :2], axis=0)
    np.testing.assert_allclose(poses[:-1, 2], np.arctan2(d[:, 1], d[:, 0]))
    # unpruned: every cell, the same ends
    full = planner.poses_from_cells(raw, (0.5, 0.5), (3.0, 1.8), prune=False)
    assert len(full) == len(raw) and planner.path_is_safe(full)


def test_line_min_distance_matches_dense_sampling():
    rng = np.random.default_rng(3)
    dist = rng.random((30, 40)).astype(np.float32)
    flat = dist.ravel()
    for _ in range(200):
        x0, x1 = rng.integers(0, 40, 2)
        y0, y1 = rng.integers(0, 30, 2)
        got = line_kernels.line_min_distance(flat, 40, x0, y0, x1, y1)
        t = np.linspace(0, 1, 4000)
        px = x0 + 0.5 + t * (x1 - x0)
        py = y0 + 0.5 + t * (y1 - y0)
        # cells whose interior the segment enters (sample points strictly inside a cell)
        inside = (np.abs(px - np.round(px)) > 1e-3) & (np.abs(py - np.round(py)) > 1e-3)
        cells = set(zip(np.floor(px[inside]).astype(int), np.floor(py[inside]).astype(int)))
        cells.add((x0, y0))
        ref = min(dist[y, x] for x, y in cells)
        assert got == pytest.approx(ref)


def test_shared_astar_cases_all_pass():
    from conftest import shared_path

    from botlab.experiments import plan_cases as harness

    directory = shared_path("data", "astar")
    outcomes = []
    for _name, map_path, poses_path in harness.find_maps(directory):
        outcomes += harness.run_map(map_path, poses_path, PlannerParams(), repeats=1)
    failing = [f"{o.map_name} line {o.case.line}: {o.message}" for o in outcomes if not o.passed]
    assert len(outcomes) == 27 and not failing, failing


def test_ties_go_deep_on_open_ground():
    """In open space every octile path is optimal: tie-breaking on h keeps A* on one of them (no flooding)."""
    cells = np.full((120, 120), -100, np.int8)
    grid = OccupancyGrid(cells, 0.0, 0.0, 0.05)
    planner = Planner(grid, PlannerParams())
    for goal in ((5.5, 1.2), (3.0, 5.9), (0.3, 5.0)):
        result = planner.plan((0.2, 0.3), goal)
        assert result.ok and result.expanded <= 2 * len(result.cells), (goal, result.expanded, len(result.cells))
        assert len(result.poses) == 2  # pruned to a straight segment
