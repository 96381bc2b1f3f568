"""A* landmarks (ALT): exact costs from a few far-apart cells, a lower bound on the cost to a goal that knows walls.

For a landmark L and step costs c, d(L, goal) <= d(L, cell) + d(cell, goal), so
d(L, goal) - d(L, cell) bounds the remaining cost from below and, being a difference of
exact costs, is consistent (the costs here are of entering a cell, so the bound is
taken from L, not to it). The octile bound knows no walls: behind a long wall A*
expands everything closer than the detour. Landmarks are placed farthest-point (each
the cell farthest from those placed), one exact Dijkstra sweep each, once per map.
"""

from __future__ import annotations

import numpy as np

from botlab.planning import astar_kernels, bucket_kernels


def place_landmarks(step_cost: np.ndarray, pw: int, diag_factor: float, seed: int, k: int, work) -> np.ndarray:
    """(placed, n) float64: costs from up to k landmarks in the region of padded cell `seed` (+inf elsewhere).

    `work` is an astar.SearchWork of the padded size; the sweeps use its arrays.
    """
    n = len(step_cost)
    finite = step_cost[np.isfinite(step_cost)]
    if k <= 0 or not np.isfinite(step_cost[seed]) or not len(finite):
        return np.empty((0, n), np.float64)
    delta = float(finite.min())  # bucket width: the cheapest step
    nbuckets = 1 << (int(float(finite.max()) * max(1.0, diag_factor) / delta) + 3).bit_length()
    table = np.empty((k, n), np.float64)

    def sweep(cell: int) -> int:
        gen = work.next_gen()
        bucket_kernels.dijkstra_buckets(step_cost, pw, cell, diag_factor, delta, nbuckets, work.g, work.parent, work.pos,
                              work.items, work.stamp, gen)
        return gen

    gen = sweep(seed)  # the first landmark: farthest from an arbitrary cell of the region
    nxt = astar_kernels.landmark_row(work.g, work.stamp, gen, table, 0, np.full(n, np.inf))
    nearest = np.full(n, np.inf)
    placed = 0
    while placed < k and nxt >= 0:
        gen = sweep(nxt)
        nxt = astar_kernels.landmark_row(work.g, work.stamp, gen, table, placed, nearest)
        placed += 1
    return table[:placed]


def active_landmarks(table: np.ndarray, start: int, goal: int, count: int,
                     neighbour_offsets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(rows, their costs at the goal): the `count` landmarks with the best bound at the start, for
    astar_kernels.astar_landmarks (fewer memory streams per expanded cell than all of them). A start no
    sweep entered (a root start inside the robot radius) is judged by its neighbours."""
    if len(table) == 0:
        return np.empty(0, np.int64), np.empty(0, np.float64)
    at_goal = table[:, goal]
    at_start = table[:, start]
    if not np.isfinite(at_start).all():
        at_start = table[:, start + neighbour_offsets].min(axis=1)
    ok = np.isfinite(at_goal) & np.isfinite(at_start)
    bound = np.full(len(table), -np.inf)
    bound[ok] = at_goal[ok] - at_start[ok]
    order = np.argsort(-bound, kind="stable")[:max(1, count)]
    order = order[np.isfinite(bound[order])]
    return np.ascontiguousarray(order, dtype=np.int64), np.ascontiguousarray(at_goal[order])
