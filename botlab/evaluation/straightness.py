"""How straight a map's long walls are: a check of global consistency.

A particle filter that keeps the error of its first traversal bends long corridors (the Intel
map's bowed by about a metre); a consistent map keeps them straight. The occupied cells go
through a probabilistic Hough transform that only accepts a segment whose cells lie within
about one cell of a straight line, with gaps (doors) up to max_gap_m: the long straight wall
segments it finds, and their total length, say how much of the map is straight. A wall bowed
by a metre over 20 m gives no segment longer than a few metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from botlab.maps import OccupancyGrid


@dataclass
class StraightWalls:
    segments: list[tuple[float, float, float, float]]  # world x0, y0, x1, y1 of each segment
    lengths_m: list[float]

    @property
    def longest_m(self) -> float:
        return max(self.lengths_m, default=0.0)

    def describe(self, min_length_m: float) -> str:
        top = ", ".join(f"{v:.1f}" for v in sorted(self.lengths_m, reverse=True)[:6])
        return (f"{len(self.lengths_m)} straight wall segments of at least {min_length_m:g} m (within one cell of "
                f"a line), longest {top} m")


def straight_walls(grid: OccupancyGrid, min_length_m: float = 10.0, max_gap_m: float = 1.0) -> StraightWalls:
    import cv2

    occupied = (grid.cells > 0).astype(np.uint8) * 255
    res = grid.meters_per_cell
    found = cv2.HoughLinesP(occupied, rho=1, theta=math.radians(0.25), threshold=int(0.5 * min_length_m / res),
                            minLineLength=int(min_length_m / res), maxLineGap=int(max_gap_m / res))
    segments, lengths = [], []
    if found is not None:
        for x0, y0, x1, y1 in np.asarray(found).reshape(-1, 4):
            seg = (grid.origin_x + (x0 + 0.5) * res, grid.origin_y + (y0 + 0.5) * res,
                   grid.origin_x + (x1 + 0.5) * res, grid.origin_y + (y1 + 0.5) * res)
            segments.append(seg)
            lengths.append(math.hypot(seg[2] - seg[0], seg[3] - seg[1]))
    return StraightWalls(segments, lengths)
