"""Fixed test routes: the drive square, and a winding tour through the corridors of maps/maze.world.

The maze tour goes from the maze's start (the center cell, facing +x) to its far
dead end at (1.6, -0.8) through the center of every 0.8 m corridor cell on the way
(20 waypoints, 9 turns, 15.2 m; found by breadth-first search over the maze's
cells, every waypoint 0.4 m from the walls beside it), the way a pruned planner
path would: a waypoint per cell. `turns_only=True` keeps only the cells where it
turns (10 waypoints), RTR's best case.
"""

from __future__ import annotations

import numpy as np

from botlab.control.path import square_path

MAZE_TOUR_XY = (
    (0.0, 0.0), (0.0, -0.8), (-0.8, -0.8), (-0.8, 0.0), (-0.8, 0.8), (0.0, 0.8), (0.8, 0.8),
    (0.8, 1.6), (0.0, 1.6), (-0.8, 1.6), (-1.6, 1.6), (-1.6, 0.8), (-1.6, 0.0), (-1.6, -0.8),
    (-1.6, -1.6), (-0.8, -1.6), (0.0, -1.6), (0.8, -1.6), (1.6, -1.6), (1.6, -0.8),
)


def with_headings(xy, final_heading: float | None = None) -> np.ndarray:
    """(n, 3) poses from (n, 2) points, each heading along the segment leaving it (the last keeps the previous)."""
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    th = np.zeros(len(xy))
    if len(xy) > 1:
        d = np.diff(xy, axis=0)
        th[:-1] = np.arctan2(d[:, 1], d[:, 0])
        th[-1] = th[-2]
    if final_heading is not None:
        th[-1] = final_heading
    return np.column_stack([xy, th])


def turning_points(xy) -> np.ndarray:
    """The first, last and every point where the direction changes."""
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    if len(xy) < 3:
        return xy
    d = np.diff(xy, axis=0)
    turn = np.abs(d[1:, 0] * d[:-1, 1] - d[1:, 1] * d[:-1, 0]) > 1e-9
    return xy[np.concatenate(([True], turn, [True]))]


def maze_tour(turns_only: bool = False) -> np.ndarray:
    """The winding maze route as (n, 3) poses."""
    xy = turning_points(MAZE_TOUR_XY) if turns_only else MAZE_TOUR_XY
    return with_headings(xy)


def square(size: float = 1.0, loops: int = 4, start=(0.0, 0.0, 0.0)) -> np.ndarray:
    """The drive square as (n, 3) poses."""
    return np.column_stack(square_path(size, loops, start))
