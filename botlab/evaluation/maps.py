"""How close two occupancy grids are: overlap of occupied and free cells, and wall-to-wall distances.

Used to compare a replay's map with the course staff's `.map` of the same log. Both
grids must share resolution and origin (the classic 10 m x 10 m at 0.05 m); cells are
classed occupied (> 0), free (< 0) or unknown (0), as botlab does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from botlab.errors import BotlabError
from botlab.maps import OccupancyGrid


@dataclass(frozen=True)
class MapComparison:
    occupied_ours: int
    occupied_theirs: int
    occupied_iou: float  # |both occupied| / |either occupied|
    free_iou: float
    class_agreement: float  # share of cells known in either map whose class (occ/free/unknown) agrees
    mean_wall_distance_m: float  # symmetric mean distance from an occupied cell to the other map's nearest one
    walls_within_one_cell: float  # share of occupied cells (both ways) within one cell of the other map's walls

    def describe(self) -> str:
        return (f"occupied cells {self.occupied_ours} vs {self.occupied_theirs}, IoU {self.occupied_iou:.3f}; "
                f"free IoU {self.free_iou:.3f}; class agreement {100 * self.class_agreement:.2f}% of known cells; "
                f"walls {self.mean_wall_distance_m * 100:.1f} cm apart on average, "
                f"{100 * self.walls_within_one_cell:.1f}% within one cell")


def _distance_to(mask: np.ndarray) -> np.ndarray:
    """Distance in cells from every cell to the nearest True cell of `mask` (inf when mask is empty)."""
    import cv2

    if not mask.any():
        return np.full(mask.shape, np.inf)
    return cv2.distanceTransform((~mask).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)


def compare_maps(ours: OccupancyGrid, theirs: OccupancyGrid) -> MapComparison:
    if (ours.width, ours.height) != (theirs.width, theirs.height) or not np.isclose(
            ours.meters_per_cell, theirs.meters_per_cell) or not (
            np.isclose(ours.origin_x, theirs.origin_x) and np.isclose(ours.origin_y, theirs.origin_y)):
        raise BotlabError(
            f"the maps do not share a grid: {ours.width}x{ours.height} at {ours.meters_per_cell} m from "
            f"({ours.origin_x}, {ours.origin_y}) vs {theirs.width}x{theirs.height} at {theirs.meters_per_cell} m "
            f"from ({theirs.origin_x}, {theirs.origin_y})")
    a, b = ours.cells, theirs.cells
    occ_a, occ_b = a > 0, b > 0
    free_a, free_b = a < 0, b < 0

    def iou(x, y):
        union = np.count_nonzero(x | y)
        return float(np.count_nonzero(x & y) / union) if union else 1.0

    known = (a != 0) | (b != 0)
    agree = float(np.mean(np.sign(a[known]) == np.sign(b[known]))) if known.any() else 1.0
    d_to_b, d_to_a = _distance_to(occ_b), _distance_to(occ_a)
    both = np.concatenate([d_to_b[occ_a], d_to_a[occ_b]])
    mean_d = float(np.mean(both)) * ours.meters_per_cell if both.size else 0.0
    within = float(np.mean(both <= 1.0)) if both.size else 1.0
    return MapComparison(int(occ_a.sum()), int(occ_b.sum()), iou(occ_a, occ_b), iou(free_a, free_b), agree, mean_d, within)
