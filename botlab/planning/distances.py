"""Obstacle distance grid: meters from every free cell to the nearest occupied cell (OpenCV's exact L2 transform).

Occupied means log-odds > 0, free < 0, unknown == 0 (COMPAT.md). Unknown and occupied
cells get distance 0, so they are never safe to drive through. Cells outside the map
are not obstacles (the original A* test treats them as log-odds 0). A map with no
occupied cell gives +inf on its free cells.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from botlab.maps.frame import GridFrame, cell_to_world_point, cells_inside, world_to_cell_index
from botlab.planning import grid_kernels as gk


def obstacle_distances(grid) -> np.ndarray:
    """float32 (height, width) meters to the nearest occupied cell centre; 0 on unknown and occupied cells.

    Only the bounding box of the known cells is transformed: every free cell and every
    occupied cell lies inside it, so the result is the same as over the whole grid.
    """
    cells = np.ascontiguousarray(grid.cells, dtype=np.int8)
    out = np.zeros(cells.shape, np.float32)
    x0, y0, x1, y1 = gk.known_bbox(cells)
    if x1 <= x0:
        return out
    box = cells[y0:y1, x0:x1]
    occupied = box > 0
    if not occupied.any():
        out[y0:y1, x0:x1][box < 0] = np.inf
        return out
    # distanceTransform measures to the nearest zero pixel: zero exactly on the occupied cells
    src = (~occupied).view(np.uint8)
    dist = cv2.distanceTransform(src, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    gk.finish_distances(dist, np.ascontiguousarray(box), float(grid.meters_per_cell))
    out[y0:y1, x0:x1] = dist
    return out


@dataclass(eq=False)
class DistanceGrid:
    """Obstacle distances with the grid geometry they belong to (what the planner needs from a map)."""

    distances: np.ndarray  # float32 (height, width), meters
    origin_x: float
    origin_y: float
    meters_per_cell: float
    limit: float = math.inf
    """Distances are exact up to this (meters); a free cell farther from every obstacle holds +inf
    (the planner's bounded transform: its cost and checks never look beyond the limit)."""

    @classmethod
    def from_grid(cls, grid) -> DistanceGrid:
        return cls(obstacle_distances(grid), float(grid.origin_x), float(grid.origin_y), float(grid.meters_per_cell))

    @property
    def width(self) -> int:
        return int(self.distances.shape[1])

    @property
    def height(self) -> int:
        return int(self.distances.shape[0])

    @property
    def frame(self) -> GridFrame:
        """Where the distances lie: the same world <-> cell rule (and NaN rule) as OccupancyGrid's."""
        return GridFrame(self.origin_x, self.origin_y, self.meters_per_cell, self.width, self.height)

    def world_to_cell(self, x: float, y: float) -> tuple[int, int]:
        """Truncating cast, as COMPAT.md and the original; a point that is not finite maps to (-1, -1).
        (GridFrame's rule on the grid's numbers: the planner asks in loops, so no frame is built per query.)"""
        return world_to_cell_index(x, y, self.origin_x, self.origin_y, self.meters_per_cell)

    def cell_to_world(self, cx, cy):
        return cell_to_world_point(cx, cy, self.origin_x, self.origin_y, self.meters_per_cell)

    def in_bounds(self, cx: int, cy: int) -> bool:
        return cells_inside(cx, cy, self.width, self.height)
