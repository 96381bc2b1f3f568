"""Occupancy-grid mapping: a scan's rays (already in the world frame) into int8 log-odds."""

from __future__ import annotations

import numpy as np

from botlab.slam.mapping_kernels import update_map
from botlab.slam.params import SlamParams


class Mapper:
    def __init__(self, params: SlamParams):
        self.params = params
        self.scans_mapped = 0
        self.cells_touched = 0

    def update(self, grid, x0, y0, x1, y1, hit) -> np.ndarray:
        """Trace rays from (x0, y0) to (x1, y1) into grid.cells; returns the flipped-occupancy box."""
        box = np.array([2**31 - 1, 2**31 - 1, -1, -1], dtype=np.int64)
        p = self.params
        cells = grid.cells
        if cells.dtype != np.int8 or not cells.flags.c_contiguous:
            raise ValueError("grid cells must be C-contiguous int8")
        self.cells_touched += update_map(
            cells, float(grid.origin_x), float(grid.origin_y), 1.0 / float(grid.meters_per_cell),
            x0, y0, x1, y1, hit, int(p.hit_odds), int(p.miss_odds), int(p.occupied_threshold), box,
        )
        self.scans_mapped += 1
        return box
