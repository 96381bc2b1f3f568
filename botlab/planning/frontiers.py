"""Frontiers: free cells next to unknown ones, grouped into regions, each with a reachable target, ranked by path cost.

A frontier cell is a free cell (log-odds < 0) with an unknown neighbour (log-odds 0,
8-neighbourhood). Regions come from OpenCV's connected components; regions under
`min_frontier_cells` are dropped. One Dijkstra sweep from the robot over the safe cells
(the planner's cost, so ranks follow real path cost, not straight-line distance) gives
the cost to every cell; a region's target is its centroid cell if that is safe and
reached, else its reached safe cell nearest the centroid, else a reached safe cell
within `target_search_radius` of the region. Regions with no such cell are unreachable.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import cv2
import numpy as np

from botlab.planning import grid_kernels as gk
from botlab.planning import search_kernels as kern
from botlab.planning.astar import Planner
from botlab.planning.params import FrontierParams, PlannerParams

MAX_LOS_CANDIDATES = 16  # nearest reached cells tried for line of sight when a region has no reached cell


@dataclass(frozen=True)
class Frontier:
    size: int  # cells in the region
    centroid: tuple[float, float]  # world (x, y) of the region's centroid
    target: tuple[float, float] | None  # world (x, y) of its target cell centre, None when unreachable
    target_cell: tuple[int, int] | None
    cost: float  # path cost from the robot to the target (math.inf when unreachable)
    label: int  # component label in FrontierResult.labels


@dataclass(eq=False)
class FrontierResult:
    frontiers: list[Frontier]  # reachable regions, cheapest first
    unreachable: list[Frontier]  # regions kept by size but with no reachable safe target
    labels: np.ndarray  # int32 (height, width) component labels of frontier cells (0: none)
    planner: Planner
    reachable_cells: int = 0
    timing_us: dict = field(default_factory=dict)

    @property
    def costs(self) -> np.ndarray:
        """float64 (height, width) swept cost from the robot (+inf where not reached); valid until the planner searches again."""
        return self.planner.swept_costs()

    def path_to(self, planner: Planner, frontier: Frontier) -> np.ndarray:
        """(n, 2) cells of the optimal path from the robot to the frontier's target (the sweep's parent tree;
        valid until the planner searches again)."""
        return planner.swept_path(frontier.target_cell)


def frontier_mask(cells: np.ndarray) -> np.ndarray:
    """uint8 mask of free cells that touch an unknown cell (8-neighbourhood; outside the map is not unknown)."""
    return kern.frontier_cells(np.ascontiguousarray(cells, dtype=np.int8))[0]


def find_frontiers(grid, robot_xy, planner_params: PlannerParams | None = None,
                   params: FrontierParams | None = None, planner: Planner | None = None,
                   start_cell: tuple[int, int] | None = None) -> FrontierResult:
    """Frontier regions of `grid` ranked by path cost from robot_xy (pass `planner` to reuse its cost grid).

    start_cell overrides the sweep's start (e.g. the nearest safe cell when the robot's own
    cell is within the robot radius of an obstacle).
    """
    params = params or FrontierParams()
    timing = {}
    t0 = time.perf_counter()
    if planner is None:
        planner = Planner(grid, planner_params or PlannerParams())
    t1 = time.perf_counter()
    timing["distances"] = (t1 - t0) * 1e6
    cells = np.ascontiguousarray(grid.cells, dtype=np.int8)
    h, w = cells.shape
    # frontier cells are free, so inside the box of known cells; their unknown neighbours at most one cell out
    kx0, ky0, kx1, ky1 = gk.known_bbox(cells)
    kx0, ky0, kx1, ky1 = max(0, kx0 - 1), max(0, ky0 - 1), min(w, kx1 + 1), min(h, ky1 + 1)
    mask = np.zeros((h, w), np.uint8)
    bx0 = bx1 = by0 = by1 = 0
    if kx1 > kx0:
        sub, bx0, by0, bx1, by1 = kern.frontier_cells(np.ascontiguousarray(cells[ky0:ky1, kx0:kx1]))
        mask[ky0:ky1, kx0:kx1] = sub
        bx0, bx1, by0, by1 = bx0 + kx0, bx1 + kx0, by0 + ky0, by1 + ky0
    labels = np.zeros((h, w), np.int32)
    n_labels = 1
    stats = np.zeros((1, 7), np.int64)
    if bx1 > bx0:
        # label only the bounding box of the frontier cells (much smaller than the map early on)
        n_labels, crop = cv2.connectedComponents(mask[by0:by1, bx0:bx1], connectivity=params.connectivity,
                                                 ltype=cv2.CV_32S)
        labels[by0:by1, bx0:bx1] = crop
        stats = gk.label_stats(crop, n_labels)
        stats[:, [3, 5]] += bx0
        stats[:, [4, 6]] += by0
    t2 = time.perf_counter()
    timing["detect"] = (t2 - t1) * 1e6
    if start_cell is None:
        start_cell = planner.dgrid.world_to_cell(*robot_xy)
    settled = 0
    swept = planner.is_safe_cell(*start_cell)
    if swept:
        settled = planner.sweep(start_cell)
    t3 = time.perf_counter()
    timing["sweep"] = (t3 - t2) * 1e6
    reachable, unreachable = [], []
    radius_cells = int(math.ceil(params.target_search_radius / planner.mpc))
    for label in range(1, n_labels):
        size = int(stats[label, 0])
        if size < params.min_frontier_cells:
            continue
        fx, fy = stats[label, 1] / size + bx0, stats[label, 2] / size + by0
        centroid_world = (float(grid.origin_x + (fx + 0.5) * planner.mpc), float(grid.origin_y + (fy + 0.5) * planner.mpc))
        target = None
        if swept:
            target = _target_cell(planner, labels, label, stats[label], (fx, fy), radius_cells)
        if target is None:
            unreachable.append(Frontier(size, centroid_world, None, None, math.inf, label))
            continue
        (tx, ty), cost = target
        wx, wy = planner.dgrid.cell_to_world(tx, ty)
        reachable.append(Frontier(size, centroid_world, (float(wx), float(wy)), (tx, ty), cost, label))
    reachable.sort(key=lambda f: (f.cost, -f.size))
    timing["targets"] = (time.perf_counter() - t3) * 1e6
    return FrontierResult(reachable, unreachable, labels, planner, settled, timing)


def _clear_flat(planner: Planner) -> np.ndarray:
    """float32 flat: 0 on occupied cells, 1 elsewhere, for line-of-sight checks (kept on the planner: one map)."""
    clear = getattr(planner, "_clear_flat", None)
    if clear is None:
        occ = planner.occupied_flat
        if occ is None:  # a planner built from distances only: unknown cells block the view too
            occ = planner.dist_flat <= 0
        clear = (~occ).astype(np.float32)
        planner._clear_flat = clear
    return clear


def _target_cell(planner: Planner, labels, label, stat, centroid, radius_cells):
    """((x, y), cost): the centroid cell if reached, else the reached region cell nearest the centroid,
    else a reached cell within radius_cells of the region nearest the centroid; None when there is none."""
    h, w = labels.shape
    cx, cy = int(centroid[0]), int(centroid[1])
    if 0 <= cx < w and 0 <= cy < h and labels[cy, cx] == label:
        c = planner.swept_costs(cx, cy, cx + 1, cy + 1)[0, 0]
        if np.isfinite(c):
            return (cx, cy), float(c)
    x0, y0, x1, y1 = (int(v) for v in stat[3:7])
    costs = planner.swept_costs(x0, y0, x1, y1)
    ok = (labels[y0:y1, x0:x1] == label) & np.isfinite(costs)
    if not ok.any():
        # widen the box and accept reached cells within radius_cells of the region
        x0, y0 = max(0, x0 - radius_cells), max(0, y0 - radius_cells)
        x1, y1 = min(w, x1 + radius_cells), min(h, y1 + radius_cells)
        region = (labels[y0:y1, x0:x1] == label).astype(np.uint8)
        k = 2 * radius_cells + 1
        near = cv2.dilate(region, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k))) > 0
        costs = planner.swept_costs(x0, y0, x1, y1)
        ok = near & np.isfinite(costs)
        if not ok.any():
            return None
        # only cells that see the region (no occupied cell in between): never a target behind a wall
        ys, xs = np.nonzero(ok)
        order = np.argsort((xs + x0 - centroid[0]) ** 2 + (ys + y0 - centroid[1]) ** 2)
        clear = _clear_flat(planner)
        rys, rxs = np.nonzero(region)
        for i in order[:MAX_LOS_CANDIDATES]:
            tx, ty = int(xs[i] + x0), int(ys[i] + y0)
            j = int(np.argmin((rxs + x0 - tx) ** 2 + (rys + y0 - ty) ** 2))
            if kern.line_min_distance(clear, w, tx, ty, int(rxs[j] + x0), int(rys[j] + y0)) > 0:
                return (tx, ty), float(costs[ys[i], xs[i]])
        return None
    ys, xs = np.nonzero(ok)
    i = int(np.argmin((xs + x0 - centroid[0]) ** 2 + (ys + y0 - centroid[1]) ** 2))
    return (int(xs[i] + x0), int(ys[i] + y0)), float(costs[ys[i], xs[i]])
