"""Frontier detection, grouping, targets and ranking against slow references."""

from __future__ import annotations

import heapq
import math

import numpy as np
import pytest

from botlab.maps.grid import OccupancyGrid
from botlab.planning import astar_kernels, bucket_kernels, heap_kernels, line_kernels
from botlab.planning.astar import SQRT2, Planner
from botlab.planning.frontiers import FrontierFinder, find_frontiers, frontier_mask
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
    astar_kernels.dijkstra(planner.cost_padded, planner.pw, planner.padded_index(20, 20), SQRT2, w.g, w.parent, w.pos,
                  w.stamp, gen, w.keys, w.items)
    heap_costs = astar_kernels.swept_costs(w.g, w.stamp, gen, planner.pw, grid.width, grid.height)
    np.testing.assert_allclose(heap_costs[np.isfinite(ref)], ref[np.isfinite(ref)], rtol=1e-9)


def test_targets_are_safe_reached_and_ranked_by_path_cost():
    grid = partly_known_grid(1)
    params = FrontierParams(ranking_downsample=1)  # the exact sweep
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


def random_grid(seed, h=40, w=55):
    rng = np.random.default_rng(seed)
    cells = np.where(rng.random((h, w)) < 0.12, 90, -90).astype(np.int8)
    cells[rng.random((h, w)) < 0.15] = 0
    return OccupancyGrid(cells, 0.0, 0.0, 0.05)


@pytest.mark.parametrize("seed", range(6))
def test_frontier_cells_match_reference_on_noisy_maps(seed):
    grid = random_grid(seed, 13 + seed, 7 + 3 * seed)
    np.testing.assert_array_equal(frontier_mask(grid.cells), reference_mask(grid.cells))


def _sweep_work(planner):
    n = len(planner.cost_padded)
    return (np.full(n, np.inf), np.empty(n, np.int32), np.zeros(n, np.uint8), np.empty(n, np.int32),
            np.full(8, -1, np.int64), np.empty(n, np.int32), np.empty(n, np.int32), np.empty(n, np.uint8))


def sweep_case(seed):
    """(grid, planner, reference costs from cell (20, 20), padded start index) for the sweep tests."""
    grid = partly_known_grid(seed)
    planner = Planner(grid, PlannerParams(robot_radius=0.05, max_distance_with_cost=0.4, obstacle_cost_weight=2.0))
    ref = reference_sweep(planner.cost_flat.reshape(grid.height, grid.width), (20, 20))
    return grid, planner, ref, planner.padded_index(20, 20)


@pytest.mark.parametrize("seed", range(3))
def test_target_sweep_matches_reference_and_stops_early(seed):
    grid, planner, ref, start = sweep_case(seed)
    g, parent, closed, touched, head, nxt, prv, via = _sweep_work(planner)
    relax = bucket_kernels.relax_tables(3.0 * 1.000001, SQRT2)  # cost ratio 1 + weight 2
    # an unreachable target (the border): the sweep runs to the end, as the full sweep
    settled, n_touched, done = bucket_kernels.sweep_targets(planner.cost_padded, planner.pw, start, SQRT2, planner.min_step, 8,
                                                  np.array([0]), g, parent, closed, touched, head, nxt, prv, via,
                                                  *relax)
    ours = np.where(closed != 0, g, np.inf).reshape(grid.height + 2, grid.width + 2)[1:-1, 1:-1]
    np.testing.assert_array_equal(np.isfinite(ours), np.isfinite(ref))
    np.testing.assert_allclose(ours[np.isfinite(ref)], ref[np.isfinite(ref)], rtol=1e-9)
    assert done == 0 and settled == np.isfinite(ref).sum() and (head == -1).all()
    # the full bucket sweep gives the same costs and the same parent tree
    planner.sweep((20, 20))
    full = planner.swept_costs()
    np.testing.assert_array_equal(ours, full)
    w = planner._work
    reached = closed != 0
    np.testing.assert_array_equal(parent[reached], w.parent[reached])
    # reset, then stop at two near targets: their costs are exact and far fewer cells settle
    bucket_kernels.reset_sweep(g, closed, touched, n_touched)
    assert np.isinf(g).all() and not closed.any()
    ys, xs = np.nonzero((full > 0.2) & (full < 0.4))
    near = [(int(xs[0]), int(ys[0])), (int(xs[-1]), int(ys[-1]))]
    targets = np.array([planner.padded_index(x, y) for x, y in near])
    settled2, _, done2 = bucket_kernels.sweep_targets(planner.cost_padded, planner.pw, start, SQRT2, planner.min_step, 8,
                                            targets, g, parent, closed, touched, head, nxt, prv, via, *relax)
    assert done2 == 2 and settled2 < settled / 4
    for (x, y), t in zip(near, targets):
        assert closed[t] and g[t] == full[y, x]


@pytest.mark.parametrize("seed", range(3))
def test_cost_only_sweep_matches_reference_stops_early_and_reports_a_full_bucket(seed):
    grid, planner, ref, start = sweep_case(seed)
    n = len(planner.cost_padded)
    g, closed, touched = np.full(n, np.inf), np.zeros(n, np.uint8), np.empty(n, np.int32)
    counts = np.zeros(8, np.int64)

    def sweep(targets, cap):
        stack = np.empty(8 * cap, np.int32)
        return bucket_kernels.sweep_target_costs(planner.cost_padded, planner.pw, start, SQRT2, planner.min_step, 8, targets,
                                       g, closed, touched, stack, counts, cap)

    # buckets of 2 entries overflow: reported, nothing written past them, and the arrays reset cleanly
    settled, n_touched, done = sweep(np.array([0]), 2)
    assert settled == -1 and done == 0 and not counts.any()
    bucket_kernels.reset_sweep(g, closed, touched, n_touched)
    assert np.isinf(g).all() and not closed.any()
    # room enough, an unreachable target (the border): the sweep runs to the end with the reference's costs
    settled, n_touched, done = sweep(np.array([0]), n)
    ours = np.where(closed != 0, g, np.inf).reshape(grid.height + 2, grid.width + 2)[1:-1, 1:-1]
    np.testing.assert_array_equal(np.isfinite(ours), np.isfinite(ref))
    np.testing.assert_allclose(ours[np.isfinite(ref)], ref[np.isfinite(ref)], rtol=1e-9)
    assert done == 0 and settled == np.isfinite(ref).sum() and not counts.any()
    planner.sweep((20, 20))
    np.testing.assert_array_equal(ours, planner.swept_costs())  # the same costs as the linked-bucket sweep
    # two near targets: their costs exact, far fewer cells settled
    bucket_kernels.reset_sweep(g, closed, touched, n_touched)
    full = planner.swept_costs()
    ys, xs = np.nonzero((full > 0.2) & (full < 0.4))
    near = [(int(xs[0]), int(ys[0])), (int(xs[-1]), int(ys[-1]))]
    targets = np.array([planner.padded_index(x, y) for x, y in near])
    settled2, _, done2 = sweep(targets, n)
    assert done2 == 2 and settled2 < settled / 4
    for (x, y), t in zip(near, targets):
        assert closed[t] and g[t] == full[y, x]


def test_coarse_ranking_survives_a_bucket_overflow():
    """FrontierFinder grows the bucket stacks and sweeps again: the same ranking as with room to spare."""
    grid = partly_known_grid(2)
    finder = FrontierFinder()
    want = [(f.label, f.cost) for f in finder.find(grid, grid.cell_to_world(20, 20)).frontiers]
    work = next(iter(finder._works.values()))
    work.stack_cap = 1  # the next sweep starts with one entry per bucket
    sweeps = work.sweeps
    got = [(f.label, f.cost) for f in finder.find(grid, grid.cell_to_world(20, 20)).frontiers]
    assert got == want and work.stack_cap >= 8 and work.sweeps - sweeps >= 4  # it doubled three times or more


def reference_find(grid, robot_cell, planner_params, params):
    """The ranking rules on a full sweep (Planner.sweep, checked against reference_sweep above)."""
    from botlab.planning import frontiers as fr

    planner = Planner(grid, planner_params)
    regions = [r for r in reference_regions(frontier_mask(grid.cells)) if len(r) >= params.min_frontier_cells]
    if not planner.is_safe_cell(*robot_cell):
        return planner, [], sorted(len(r) for r in regions)
    planner.sweep(robot_cell)
    costs = planner.swept_costs()
    labels = np.zeros(grid.cells.shape, np.int32)
    out, lost = [], []
    for k, region in enumerate(regions, 1):
        for x, y in region:
            labels[y, x] = k
    for k, region in enumerate(regions, 1):
        cells = sorted(region, key=lambda c: (c[1], c[0]))  # raster order
        fx = sum(x for x, _ in cells) / len(cells)
        fy = sum(y for _, y in cells) / len(cells)
        cx, cy = int(fx), int(fy)
        target = None
        if (cx, cy) in region and np.isfinite(costs[cy, cx]):
            target = (cx, cy)
        else:
            best = math.inf
            for x, y in cells:
                d2 = (x - fx) ** 2 + (y - fy) ** 2
                if np.isfinite(costs[y, x]) and d2 < best:
                    best, target = d2, (x, y)
        if target is None:  # the widened search (line of sight) of frontiers._target_cell, on the full sweep
            class Full:
                swept_costs = staticmethod(planner.swept_costs)
            xs, ys = [x for x, _ in cells], [y for _, y in cells]
            stat = [len(cells), 0, 0, min(xs), min(ys), max(xs) + 1, max(ys) + 1]
            radius = int(math.ceil(params.target_search_radius / planner.mpc))
            found = fr._target_cell(planner.frontier_view, Full, labels, k, stat, (fx, fy), radius)
            target = None if found is None else found[0]
        if target is None:
            lost.append(len(cells))
        else:
            out.append((float(costs[target[1], target[0]]), -len(cells), target))
    return planner, sorted(out), sorted(lost)


@pytest.mark.parametrize("seed", range(8))
def test_early_stopped_ranking_matches_full_sweep_reference(seed):
    grid = partly_known_grid(seed) if seed % 2 == 0 else random_grid(seed)
    rng = np.random.default_rng(seed)
    pp = PlannerParams() if seed < 4 else PlannerParams(robot_radius=0.05, max_distance_with_cost=0.4,
                                                       obstacle_cost_weight=2.0)
    params = FrontierParams(min_frontier_cells=1 + 5 * (seed % 3 == 0), ranking_downsample=1)
    finder = FrontierFinder()
    for _ in range(4):
        robot = (int(rng.integers(2, grid.width - 2)), int(rng.integers(2, grid.height - 2)))
        planner, ref, ref_lost = reference_find(grid, robot, pp, params)
        result = finder.find(grid, grid.cell_to_world(*robot), params=params, planner=planner)
        assert [(f.cost, -f.size, f.target_cell) for f in result.frontiers] == ref
        assert sorted(f.size for f in result.unreachable) == ref_lost
        for f in result.frontiers:
            path = result.path_to(planner, f)
            assert tuple(path[-1]) == f.target_cell and planner.path_cost(path) == pytest.approx(f.cost)


def test_a_newer_search_invalidates_an_older_result():
    grid = partly_known_grid(0)
    finder = FrontierFinder()
    first = finder.find(grid, grid.cell_to_world(20, 20))
    assert first.frontiers
    finder.find(grid, grid.cell_to_world(21, 20))
    with pytest.raises(RuntimeError, match="overwritten"):
        first.path_to(first.planner, first.frontiers[0])


def reference_relax_keep(d, e, max_ratio):
    """Brute force: does a cell reached by move d need to relax move e, over step costs with ratio <= max_ratio?"""
    dx, dy = int(heap_kernels.DX[d] + heap_kernels.DX[e]), int(heap_kernels.DY[d] + heap_kernels.DY[e])
    if max(abs(dx), abs(dy)) > 1:
        return True
    if dx == dy == 0:
        return False
    f = lambda a, b: SQRT2 if a and b else 1.0  # noqa: E731
    for s_c in np.linspace(1.0, max_ratio, 9):
        for s_v in np.linspace(1.0, max_ratio, 9):
            if s_v / s_c > max_ratio or s_c / s_v > max_ratio:
                continue
            direct = f(dx, dy) * s_v
            via_c = f(heap_kernels.DX[d], heap_kernels.DY[d]) * s_c + f(heap_kernels.DX[e], heap_kernels.DY[e]) * s_v
            if not direct < via_c:
                return True
    return False


@pytest.mark.parametrize("ratio", [1.0, 2.0, 2.4, 3.0])
def test_relax_tables_skip_only_dominated_moves(ratio):
    relax_q, relax_n = bucket_kernels.relax_tables(ratio, SQRT2)
    assert relax_n[8] == 8 and list(relax_q[8]) == list(range(8))
    for d in range(8):
        kept = list(relax_q[d, :relax_n[d]])
        assert kept == sorted(kept)  # DX/DY order, as the full sweep
        for e in range(8):
            if e not in kept:
                assert not reference_relax_keep(d, e, ratio), (d, e)
    if ratio <= 2.0:
        assert list(relax_n[:8]) == [3, 3, 3, 3, 5, 5, 5, 5]


@pytest.mark.parametrize("seed", range(3))
def test_pruned_sweep_equals_all_eight_moves(seed):
    """Relaxing only the moves relax_tables() keeps gives the same costs, parents and cells as all 8 moves."""
    rng = np.random.default_rng(seed)
    h, w = 50, 70
    cost = (0.05 * (1.0 + rng.random((h, w)))).astype(np.float32)  # ratio < 2, like the planner's weight 1
    cost[rng.random((h, w)) < 0.15] = np.inf
    padded = heap_kernels.pad_grid(cost)
    pw = w + 2
    start = (h // 2 + 1) * pw + w // 2 + 1
    padded[start] = np.float32(0.05)
    out = []
    for ratio in (100.0, 2.0 * 1.000001):
        n = len(padded)
        g, parent, closed, touched, head, nxt, prv, via = (np.full(n, np.inf), np.empty(n, np.int32),
                                                           np.zeros(n, np.uint8), np.empty(n, np.int32),
                                                           np.full(8, -1, np.int64), np.empty(n, np.int32),
                                                           np.empty(n, np.int32), np.empty(n, np.uint8))
        settled, _, _ = bucket_kernels.sweep_targets(padded, pw, start, SQRT2, float(np.float32(0.05)), 8, np.array([0]), g,
                                           parent, closed, touched, head, nxt, prv, via,
                                           *bucket_kernels.relax_tables(ratio, SQRT2))
        out.append((settled, closed.copy(), np.where(closed != 0, g, np.inf), np.where(closed != 0, parent, -2)))
    assert out[0][0] == out[1][0] and out[0][0] > 100
    for a, b in zip(out[0][1:], out[1][1:]):
        np.testing.assert_array_equal(a, b)
    ref = reference_sweep(cost.astype(np.float64), (w // 2, h // 2))
    ours = out[1][2].reshape(h + 2, pw)[1:-1, 1:-1]
    np.testing.assert_array_equal(np.isfinite(ours), np.isfinite(ref))
    np.testing.assert_allclose(ours[np.isfinite(ref)], ref[np.isfinite(ref)], rtol=1e-9)


@pytest.mark.parametrize("seed", range(3))
def test_line_blocked_matches_line_min_distance(seed):
    rng = np.random.default_rng(seed)
    h, w = 30, 40
    occupied = rng.random((h, w)) < 0.08
    blocked = occupied.ravel().view(np.uint8)
    clear = (~occupied).astype(np.float32).ravel()
    for _ in range(300):
        x0, x1 = (int(v) for v in rng.integers(0, w, 2))
        y0, y1 = (int(v) for v in rng.integers(0, h, 2))
        assert line_kernels.line_blocked(blocked, w, x0, y0, x1, y1) == (line_kernels.line_min_distance(clear, w, x0, y0, x1, y1) <= 0)


def test_first_in_sight_matches_python_loop():
    from botlab.planning import grid_kernels as gk

    rng = np.random.default_rng(3)
    h, w = 30, 40
    for _ in range(40):
        occupied = rng.random((h, w)) < 0.1
        blocked = occupied.ravel().view(np.uint8)
        cx, cy = rng.integers(0, w, 8), rng.integers(0, h, 8)
        rx, ry = rng.integers(0, w, 5), rng.integers(0, h, 5)
        expected = -1
        for i in range(8):
            j = int(np.argmin((rx - cx[i]) ** 2 + (ry - cy[i]) ** 2))
            if not occupied.ravel()[[y * w + x for x, y in _supercover(cx[i], cy[i], rx[j], ry[j])]].any():
                expected = i
                break
        assert gk.first_in_sight(blocked, w, cx, cy, rx, ry) == expected


def _supercover(x0, y0, x1, y1):
    """Cells a segment between cell centres crosses, by sampling it finely (corner passes step diagonally)."""
    cells = [(int(x0), int(y0))]
    n = 4000
    for k in range(1, n + 1):
        t = k / n
        x, y = x0 + (x1 - x0) * t + 0.5, y0 + (y1 - y0) * t + 0.5
        c = (int(math.floor(x)), int(math.floor(y)))
        if abs(x - round(x)) < 1e-9 or abs(y - round(y)) < 1e-9:
            continue  # on a cell edge: the neighbours either side are visited by the samples around it
        if c != cells[-1]:
            cells.append(c)
    return cells


def reference_coarse_costs(cost2d, ds, use_mean):
    """(ceil(h/ds), ceil(w/ds)) coarse step costs: ds x the min (or mean) finite fine cost of each block, else +inf."""
    h, w = cost2d.shape
    ch, cw = -(-h // ds), -(-w // ds)
    out = np.full((ch, cw), np.inf)
    for cy in range(ch):
        for cx in range(cw):
            block = cost2d[cy * ds:cy * ds + ds, cx * ds:cx * ds + ds]
            ok = block[np.isfinite(block)].astype(np.float64)
            if len(ok):
                out[cy, cx] = ds * (ok.mean() if use_mean else ok.min())
    return out


@pytest.mark.parametrize("ds", [2, 3])
@pytest.mark.parametrize("use_mean", [False, True])
def test_coarse_step_costs_match_reference(ds, use_mean):
    from botlab.planning import grid_kernels as gk

    rng = np.random.default_rng(ds + 10 * use_mean)
    h, w = 23, 31  # not multiples of ds: partial blocks on the right and bottom
    cost = (0.05 * (1.0 + rng.random((h, w)))).astype(np.float32)
    cost[rng.random((h, w)) < 0.4] = np.inf
    padded = heap_kernels.pad_grid(cost)
    ref = reference_coarse_costs(cost, ds, use_mean)
    ch, cw = ref.shape
    out = gk.coarse_step_costs(padded, w + 2, h, w, ds, 0, 0, w, h, use_mean).reshape(ch + 2, cw + 2)
    assert np.isinf(out[[0, -1], :]).all() and np.isinf(out[:, [0, -1]]).all()
    np.testing.assert_array_equal(np.isfinite(out[1:-1, 1:-1]), np.isfinite(ref))
    np.testing.assert_allclose(out[1:-1, 1:-1][np.isfinite(ref)], ref[np.isfinite(ref)], rtol=1e-6)
    # a box of known cells: blocks outside it stay +inf, blocks inside are unchanged
    x0, y0, x1, y1 = 5, 4, 20, 17
    boxed = cost.copy()
    keep = np.zeros_like(cost, bool)
    keep[y0:y1, x0:x1] = True
    boxed[~keep] = np.inf
    ref_box = reference_coarse_costs(boxed, ds, use_mean)
    out_box = gk.coarse_step_costs(heap_kernels.pad_grid(boxed), w + 2, h, w, ds, x0, y0, x1, y1, use_mean)
    np.testing.assert_allclose(out_box.reshape(ch + 2, cw + 2)[1:-1, 1:-1], ref_box, rtol=1e-6)


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("ds,mode", [(2, "min"), (2, "mean"), (3, "min")])
def test_coarse_ranking_uses_fine_targets_and_coarse_reference_costs(seed, ds, mode):
    """Coarse ranking: the same frontiers and targets as the exact one; costs of a reference Dijkstra on the
    coarse grid; path_to() an exact fine path to the target."""
    grid = partly_known_grid(seed) if seed % 2 == 0 else random_grid(seed)
    pp = PlannerParams() if seed < 2 else PlannerParams(robot_radius=0.05, max_distance_with_cost=0.4,
                                                       obstacle_cost_weight=2.0)
    rng = np.random.default_rng(seed)
    finder = FrontierFinder()
    for _ in range(3):
        robot = (int(rng.integers(2, grid.width - 2)), int(rng.integers(2, grid.height - 2)))
        planner = Planner(grid, pp)
        exact = finder.find(grid, grid.cell_to_world(*robot), params=FrontierParams(min_frontier_cells=1,
                                                                                  ranking_downsample=1),
                            planner=planner)
        exact_by_label = {f.label: f for f in exact.frontiers}
        exact_costs = exact.costs.copy()
        coarse = finder.find(grid, grid.cell_to_world(*robot), params=FrontierParams(
            min_frontier_cells=1, ranking_downsample=ds, ranking_cost=mode), planner=planner)
        assert coarse.downsample == ds
        assert sorted(f.label for f in coarse.frontiers) == sorted(exact_by_label)
        assert sorted(f.size for f in coarse.unreachable) == sorted(f.size for f in exact.unreachable)
        if not coarse.frontiers:
            continue
        ref = reference_sweep(reference_coarse_costs(planner.cost_flat.reshape(grid.height, grid.width), ds,
                                                     mode == "mean"), (robot[0] // ds, robot[1] // ds))
        assert [f.cost for f in coarse.frontiers] == sorted(f.cost for f in coarse.frontiers)
        for f in coarse.frontiers:
            tx, ty = f.target_cell
            assert f.target_cell == exact_by_label[f.label].target_cell
            assert f.cost == pytest.approx(ref[ty // ds, tx // ds], rel=1e-6)  # float32 coarse steps
            assert coarse.costs[ty, tx] == pytest.approx(f.cost)
            path = coarse.path_to(planner, f)
            assert tuple(path[0]) == robot and tuple(path[-1]) == (tx, ty)
            assert planner.path_cost(path) == pytest.approx(exact_costs[ty, tx])


def test_coarse_ranking_still_ranks_by_path_cost_and_rejects_a_bad_cost_mode():
    cells = np.full((40, 80), -90, np.int8)
    cells[[0, -1], :] = 90
    cells[:, [0, -1]] = 90
    cells[:, 30] = 90
    cells[28:39, 30] = -90
    cells[15:25, 33:36] = 0
    cells[15:25, 5:8] = 0
    grid = OccupancyGrid(cells, 0.0, 0.0, 0.05)
    robot = grid.cell_to_world(26, 20)
    for ds in (1, 2, 3):
        result = find_frontiers(grid, robot, PlannerParams(), FrontierParams(ranking_downsample=ds))
        assert result.frontiers[0].centroid[0] < 0.5
    with pytest.raises(ValueError, match="ranking_cost"):
        find_frontiers(grid, robot, PlannerParams(), FrontierParams(ranking_downsample=2, ranking_cost="max"))
