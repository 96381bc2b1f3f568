"""Obstacle distance grid: meters from every free cell to the nearest occupied cell (OpenCV's exact L2 transform).

Occupied means log-odds > 0, free < 0, unknown == 0 (COMPAT.md). Unknown and occupied
cells get distance 0, so they are never safe to drive through. Cells outside the map
are not obstacles (the original A* test treats them as log-odds 0). A map with no
occupied cell gives +inf on its free cells.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


def obstacle_distances(grid) -> np.ndarray:
    """float32 (height, width) meters to the nearest occupied cell centre; 0 on unknown and occupied cells."""
    cells = np.asarray(grid.cells)
    occupied = cells > 0
    free = cells < 0
    if not occupied.any():
        out = np.zeros(cells.shape, np.float32)
        out[free] = np.inf
        return out
    # distanceTransform measures to the nearest zero pixel: zero exactly on the occupied cells
    src = np.where(occupied, 0, 1).astype(np.uint8)
    dist = cv2.distanceTransform(src, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    dist *= np.float32(grid.meters_per_cell)
    dist[~free] = 0.0
    return dist


@dataclass(eq=False)
class DistanceGrid:
    """Obstacle distances with the grid geometry they belong to (what the planner needs from a map)."""

    distances: np.ndarray  # float32 (height, width), meters
    origin_x: float
    origin_y: float
    meters_per_cell: float

    @classmethod
    def from_grid(cls, grid) -> "DistanceGrid":
        return cls(obstacle_distances(grid), float(grid.origin_x), float(grid.origin_y), float(grid.meters_per_cell))

    @property
    def width(self) -> int:
        return int(self.distances.shape[1])

    @property
    def height(self) -> int:
        return int(self.distances.shape[0])

    def world_to_cell(self, x: float, y: float) -> tuple[int, int]:
        """Truncating cast, as COMPAT.md and the original; NaN maps outside the grid."""
        fx = (float(x) - self.origin_x) / self.meters_per_cell
        fy = (float(y) - self.origin_y) / self.meters_per_cell
        if not (np.isfinite(fx) and np.isfinite(fy)):
            return -1, -1
        return int(fx), int(fy)

    def cell_to_world(self, cx, cy):
        wx = self.origin_x + (np.asarray(cx, dtype=np.float64) + 0.5) * self.meters_per_cell
        wy = self.origin_y + (np.asarray(cy, dtype=np.float64) + 0.5) * self.meters_per_cell
        return wx, wy

    def in_bounds(self, cx: int, cy: int) -> bool:
        return 0 <= cx < self.width and 0 <= cy < self.height
