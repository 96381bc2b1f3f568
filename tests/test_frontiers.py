"""Frontier detection, grouping, targets and ranking against slow references."""

from __future__ import annotations

import heapq
import math

import numpy as np
import pytest

from botlab.maps.grid import OccupancyGrid
from botlab.planning import search_kernels as kern
from botlab.planning.astar import SQRT2, Planner
from botlab.planning.frontiers import find_frontiers, frontier_mask
from botlab.planning.params import FrontierParams, PlannerParams


def reference_mask(cells):
    h, w = cells.shape
    out = np.zeros((h, w), np.uint8)
    for y in range(h):
        for x in range(w):
            if cells[y, x] < 0 and any(
                    0 <= y + dy < h and 0 <= x + dx < w and cells[y + dy, x + dx] == 0
                    for dy in (-1, 0, 1) for dx in (-1, 0, 1)):
                out[y, x] = 1
    return out


def reference_regions(mask):
    """8-connected regions by flood fill: list of sets of (x, y)."""
    seen = set()
    regions = []
    h, w = mask.shape
    for y, x in zip(*np.nonzero(mask)):
        if (x, y) in seen:
            continue
        stack, region = [(x, y)], set()
        seen.add((x, y))
        while stack:
            cx, cy = stack.pop()
            region.add((cx, cy))
            for dx in (-1, 0, 1):
                for dy in (-1, 0, 1):
                    nx, ny = cx + dx, cy + dy
                    if 0 <= nx < w and 0 <= ny < h and mask[ny, nx] and (nx, ny) not in seen:
                        seen.add((nx, ny))
                        stack.append((nx, ny))
        regions.append(region)
    return regions


def reference_sweep(cost2d, start):
    h, w = cost2d.shape
    dist = np.full((h, w), np.inf)
    dist[start[1], start[0]] = 0.0
    heap = [(0.0, start)]
    while heap:
        d, (x, y) = heapq.heappop(heap)
        if d > dist[y, x]:
            continue
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                if dx == dy == 0:
                    continue
                nx, ny = x + dx, y + dy
                if 0 <= nx < w and 0 <= ny < h and np.isfinite(cost2d[ny, nx]):
                    nd = d + cost2d[ny, nx] * (SQRT2 if dx and dy else 1.0)
                    if nd < dist[ny, nx]:
                        dist[ny, nx] = nd
                        heapq.heappush(heap, (nd, (nx, ny)))
    return dist


def partly_known_grid(seed=0, size=60):
    rng = np.random.default_rng(seed)
    truth = np.full((size, size), -90, np.int8)
    truth[[0, -1], :] = 90
    truth[:, [0, -1]] = 90
    truth[rng.random((size, size)) < 0.03] = 90
    truth[size // 2, 5:size - 15] = 90  # a long wall
    yy, xx = np.mgrid[0:size, 0:size]
    known = (xx - 20) ** 2 + (yy - 20) ** 2 < 18 ** 2
    known |= (xx > 40) & (yy > 40)  # a separate known island
    cells = np.where(known, truth, 0).astype(np.int8)
    cells[18:23, 18:23] = -90  # the robot's spot is free
    return OccupancyGrid(cells, 0.0, 0.0, 0.05)


@pytest.mark.parametrize("seed", range(4))
def test_frontier_mask_and_regions_match_reference(seed):
    grid = partly_known_grid(seed)
    mask = frontier_mask(grid.cells)
    np.testing.assert_array_equal(mask, reference_mask(grid.cells))
    result = find_frontiers(grid, grid.cell_to_world(20, 20), PlannerParams(), FrontierParams(min_frontier_cells=1))
    ours = sorted(sorted(zip(*np.nonzero(result.labels == f.label))) for f in result.frontiers + result.unreachable)
    ref = sorted(sorted((y, x) for x, y in r) for r in reference_regions(mask))
    assert ours == ref


@pytest.mark.parametrize("seed", range(4))
def test_sweep_costs_match_reference_dijkstra(seed):
    grid = partly_known_grid(seed)
    planner = Planner(grid, PlannerParams(robot_radius=0.05, max_distance_with_cost=0.4, obstacle_cost_weight=2.0))
    planner.sweep((20, 20))
    ref = reference_sweep(planner.cost_flat.reshape(grid.height, grid.width), (20, 20))
    ours = planner.swept_costs()
    np.testing.assert_array_equal(np.isfinite(ours), np.isfinite(ref))
    np.testing.assert_allclose(ours[np.isfinite(ref)], ref[np.isfinite(ref)], rtol=1e-9)
    # the heap Dijkstra kernel agrees
    w = planner._work
    gen = w.next_gen()
    kern.dijkstra(planner.cost_padded, planner.pw, planner.padded_index(20, 20), SQRT2, w.g, w.parent, w.pos,
                  w.stamp, gen, w.keys, w.items)
    heap_costs = kern.swept_costs(w.g, w.stamp, gen, planner.pw, grid.width, grid.height)
    np.testing.assert_allclose(heap_costs[np.isfinite(ref)], ref[np.isfinite(ref)], rtol=1e-9)


def test_targets_are_safe_reached_and_ranked_by_path_cost():
    grid = partly_known_grid(1)
    params = FrontierParams()
    result = find_frontiers(grid, grid.cell_to_world(20, 20), PlannerParams(), params)
    planner = result.planner
    assert result.frontiers, "expected reachable frontiers"
    costs = result.costs
    for f in result.frontiers:
        tx, ty = f.target_cell
        assert planner.is_safe_cell(tx, ty) and np.isfinite(costs[ty, tx])
        assert f.cost == pytest.approx(costs[ty, tx])
        assert f.size >= params.min_frontier_cells
        # the target is in the region (or within the search radius of it)
        ys, xs = np.nonzero(result.labels == f.label)
        assert np.min(np.hypot(xs - tx, ys - ty)) * grid.meters_per_cell <= params.target_search_radius + 1e-9
        # the sweep's tree gives a path that costs exactly the rank cost
        path = result.path_to(planner, f)
        assert tuple(path[-1]) == (tx, ty) and planner.path_cost(path) == pytest.approx(f.cost)
    assert [f.cost for f in result.frontiers] == sorted(f.cost for f in result.frontiers)
    # the island in the corner is known but cut off from the robot: its frontiers are unreachable
    assert any(f.centroid[0] > 2.0 and f.centroid[1] > 2.0 for f in result.unreachable)


def test_ranking_follows_path_cost_not_straight_line():
    """A frontier just behind a wall is near in a straight line but far by path: it must rank later."""
    cells = np.full((40, 80), -90, np.int8)
    cells[[0, -1], :] = 90
    cells[:, [0, -1]] = 90
    cells[:, 30] = 90
    cells[28:39, 30] = -90  # door at the far end of the wall
    cells[15:25, 33:36] = 0  # unknown pocket just behind the wall (2 cells away in x)
    cells[15:25, 75:79] = 0  # unknown pocket far away on the robot's side... of the far wall
    cells[:, 60] = 90
    cells[1:5, 60] = -90
    cells[15:25, 5:8] = 0  # an unknown pocket on the robot's side, farther in a straight line
    grid = OccupancyGrid(cells, 0.0, 0.0, 0.05)
    robot = grid.cell_to_world(26, 20)
    result = find_frontiers(grid, robot, PlannerParams(), FrontierParams())
    first = result.frontiers[0]
    assert first.centroid[0] < 0.5  # the pocket on the robot's side (x ~ 0.3 m), not the one behind the wall
    behind = [f for f in result.frontiers if 1.6 < f.centroid[0] < 1.9]
    assert behind and behind[0].cost > first.cost
    straight = [math.dist(robot, f.centroid) for f in (first, behind[0])]
    assert straight[0] > straight[1]  # straight-line distance would have ranked them the other way


def test_unsafe_centroid_gets_nearest_safe_region_cell():
    cells = np.full((40, 40), -90, np.int8)
    cells[[0, -1], :] = 90
    cells[:, [0, -1]] = 90
    cells[1:39, 30:39] = 0  # unknown strip on the right
    cells[20, 25:30] = 90  # a wall stub right on the frontier's centroid
    grid = OccupancyGrid(cells, 0.0, 0.0, 0.05)
    result = find_frontiers(grid, grid.cell_to_world(10, 20), PlannerParams(), FrontierParams())
    assert len(result.frontiers) >= 1
    for f in result.frontiers:
        tx, ty = f.target_cell
        assert result.planner.is_safe_cell(tx, ty)


def test_no_target_behind_a_wall():
    """A frontier pocket whose only nearby reached cells are behind a wall is unreachable, not a target."""
    cells = np.full((40, 80), -90, np.int8)
    cells[[0, -1], :] = 90
    cells[:, [0, -1]] = 90
    cells[:, 30] = 90  # no door
    cells[15:25, 32:36] = 0
    grid = OccupancyGrid(cells, 0.0, 0.0, 0.05)
    result = find_frontiers(grid, grid.cell_to_world(20, 20), PlannerParams(), FrontierParams())
    assert result.frontiers == [] and len(result.unreachable) == 1


def test_robot_in_unsafe_cell_reports_all_unreachable():
    grid = partly_known_grid(0)
    cells = grid.cells.copy()
    cells[20, 21] = 100  # an obstacle right next to the robot
    grid = OccupancyGrid(cells, 0.0, 0.0, 0.05)
    result = find_frontiers(grid, grid.cell_to_world(20, 20), PlannerParams(), FrontierParams())
    assert result.frontiers == [] and result.unreachable and result.reachable_cells == 0
