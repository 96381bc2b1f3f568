"""Likelihood-field sensor model: a log-likelihood table from the map, particles scored on it.

The table holds, for each cell, -0.5 (d / sigma)^2 where d is the distance to the nearest
occupied cell clipped at sensor_max_distance (cv2.distanceTransform, exact L2). When the
map changes only the window around the cells whose classification flipped is recomputed:
a distance clipped at R depends only on obstacles within R, so recomputing a window
grown by 2R and writing back the part grown by R is exact.
"""

from __future__ import annotations

import cv2
import numpy as np

from botlab.slam.params import SlamParams
from botlab.slam.sensor_kernels import (
    score_particles, score_particles_bilinear, score_particles_bilinear_serial, score_particles_serial,
)


class LikelihoodField:
    def __init__(self, params: SlamParams):
        self.params = params
        self.table: np.ndarray | None = None
        self.origin_x = 0.0
        self.origin_y = 0.0
        self.meters_per_cell = 1.0
        self.full_rebuilds = 0
        self.partial_rebuilds = 0
        self.floor_ll = -0.5 * (params.sensor_max_distance / params.sensor_sigma) ** 2

    def _ll(self, dist_cells: np.ndarray) -> np.ndarray:
        d = np.minimum(dist_cells * self.meters_per_cell, self.params.sensor_max_distance)
        return (-0.5 / self.params.sensor_sigma**2) * d * d

    def _distances(self, occupied: np.ndarray) -> np.ndarray:
        # distanceTransform measures the distance to the nearest ZERO pixel: obstacles are 0.
        src = np.where(occupied, 0, 255).astype(np.uint8)
        return cv2.distanceTransform(src, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)

    def rebuild(self, grid) -> None:
        """Recompute the whole table from an OccupancyGrid."""
        self.origin_x = float(grid.origin_x)
        self.origin_y = float(grid.origin_y)
        self.meters_per_cell = float(grid.meters_per_cell)
        occupied = grid.cells > self.params.occupied_threshold
        if not occupied.any():
            self.table = np.full(grid.cells.shape, self.floor_ll, dtype=np.float32)
        else:
            self.table = self._ll(self._distances(occupied)).astype(np.float32)
        self.full_rebuilds += 1

    def update(self, grid, box) -> None:
        """Recompute the table around box (minx, miny, maxx, maxy) of cells whose occupancy flipped."""
        if self.table is None or self.table.shape != grid.cells.shape:
            self.rebuild(grid)
            return
        minx, miny, maxx, maxy = (int(v) for v in box)
        if maxx < minx:
            return
        r = int(np.ceil(self.params.sensor_max_distance / self.meters_per_cell)) + 1
        h, w = grid.cells.shape
        ax0, ay0 = max(minx - 2 * r, 0), max(miny - 2 * r, 0)
        ax1, ay1 = min(maxx + 2 * r + 1, w), min(maxy + 2 * r + 1, h)
        occupied = grid.cells[ay0:ay1, ax0:ax1] > self.params.occupied_threshold
        if occupied.any():
            ll = self._ll(self._distances(occupied))
        else:
            ll = np.full(occupied.shape, self.floor_ll)
        bx0, by0 = max(minx - r, 0), max(miny - r, 0)
        bx1, by1 = min(maxx + r + 1, w), min(maxy + r + 1, h)
        self.table[by0:by1, bx0:bx1] = ll[by0 - ay0 : by1 - ay0, bx0 - ax0 : bx1 - ax0]
        self.partial_rebuilds += 1

    def score(self, x, y, theta, ex, ey, out=None) -> np.ndarray:
        """Sum of per-ray log-likelihoods for each particle (ex, ey: ray end points, scan-pose frame)."""
        if self.table is None:
            raise RuntimeError("likelihood field has no map yet")
        if out is None:
            out = np.empty(x.size, dtype=np.float64)
        parallel = x.size * ex.size >= self.params.parallel_min_work
        if self.params.interpolate_likelihood:
            kernel = score_particles_bilinear if parallel else score_particles_bilinear_serial
        else:
            kernel = score_particles if parallel else score_particles_serial
        kernel(x, y, theta, ex, ey, self.table, self.origin_x, self.origin_y, 1.0 / self.meters_per_cell,
               self.floor_ll, out)
        return out
