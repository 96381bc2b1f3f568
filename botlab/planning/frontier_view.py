"""FrontierView: what frontier search needs of a Planner's map, handed over as one small value object.

The frontier finder sweeps the planner's own step costs (so ranks follow real path cost) and reads
its safe flags and grid geometry; it gets them here, read-only, instead of reaching into the
Planner. Arrays are shared with the planner (no copies): a view lives as long as its map.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from botlab.planning.distances import DistanceGrid


def padded_width(width: int) -> int:
    """The row length of a safe-flag box: width rounded up to a multiple of 8 (rows read as 64-bit words)."""
    return (width + 7) // 8 * 8


@dataclass(frozen=True, eq=False)
class FrontierView:
    """A planner's map as frontiers see it (Planner.frontier_view).

    Padded arrays have a one-cell +inf border: cell (cx, cy) is index (cy + 1) * pw + cx + 1 (padded_index).
    """

    grid: DistanceGrid
    """Geometry (origin, meters_per_cell, width, height) and the obstacle distances (m, 0 on occupied/unknown)."""
    step_costs: np.ndarray
    """float32, (height + 2) * (width + 2): the cost of entering each cell with a straight step, +inf unsafe."""
    min_step: float
    """The cheapest step as stored (float32 of one cell at cost 1 per meter)."""
    obstacle_cost_weight: float
    """PlannerParams.obstacle_cost_weight: a step costs 1 to 1 + weight per meter."""
    known_box: tuple[int, int, int, int] | None
    """(x0, y0, x1, y1) of the known cells, None when the planner was built from distances only."""
    safe_box: np.ndarray | None
    """uint8 safe flags of known_box (rows padded to padded_width), None when not made by the distance pass."""
    occupied: np.ndarray | None
    """bool, height * width: occupied cells, None when the planner was built from distances only."""

    @property
    def width(self) -> int:
        return self.grid.width

    @property
    def height(self) -> int:
        return self.grid.height

    @property
    def mpc(self) -> float:
        return self.grid.meters_per_cell

    @property
    def pw(self) -> int:
        """Row length of the padded arrays."""
        return self.grid.width + 2

    def padded_index(self, cx: int, cy: int) -> int:
        return (cy + 1) * self.pw + cx + 1

    def is_safe_cell(self, cx: int, cy: int) -> bool:
        return self.grid.in_bounds(cx, cy) and bool(self.step_costs[self.padded_index(cx, cy)] < math.inf)

    def safe_in_box(self, x0: int, y0: int, x1: int, y1: int) -> np.ndarray:
        """uint8 (y1 - y0, w8), 1 on the safe cells of [y0:y1, x0:x1], 0 beyond column x1 - x0; rows padded to
        w8, a multiple of 8, so a row reads as 64-bit words. The bounded pass's own flags for the known box,
        else made from the costs."""
        if self.safe_box is not None and self.known_box is not None and (x0, y0, x1, y1) == tuple(self.known_box):
            return self.safe_box
        h, w = self.height, self.width
        out = np.zeros((y1 - y0, padded_width(x1 - x0)), np.uint8)
        out[:, :x1 - x0] = np.isfinite(self.step_costs.reshape(h + 2, w + 2)[y0 + 1:y1 + 1, x0 + 1:x1 + 1])
        return out

    @cached_property
    def blocked_flat(self) -> np.ndarray:
        """uint8 flat, nonzero on cells that block line of sight: a view of the occupied flags (no pass over the
        map); a view built from distances only also blocks on unknown cells (made once, on first use)."""
        if self.occupied is not None:
            return self.occupied.view(np.uint8)
        return (np.ascontiguousarray(self.grid.distances, dtype=np.float32).ravel() <= 0).view(np.uint8)
