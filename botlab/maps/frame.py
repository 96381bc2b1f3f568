"""GridFrame: where a grid lies in the world (origin, cell size, width, height) and its one cell rule.

Every grid of botlab (OccupancyGrid, the planner's DistanceGrid, the simulator's world
grids) maps world points to cells through this type, so they agree at cell edges and on
points that are not numbers:

- World to cell is a truncating cast, int((x - origin_x) / meters_per_cell), exactly as
  COMPAT.md and the original C++ botlab (so x slightly below the origin still maps to cell 0).
- The NaN rule: a coordinate that is not finite (NaN, +-inf, or too far for an int64 cell)
  is never a cell. It maps to (-1, -1), which `contains` rejects for every frame; it never
  raises, so a stray NaN pose cannot crash a node that asks where it is.

Numba kernels take the frame's numbers (origin_x, origin_y, meters_per_cell, width, height)
as plain arguments; `as_tuple` hands them over in that order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

_FAR = float(1 << 62)  # beyond any grid: a cell this far (or not finite) reads as (-1, -1)
OUTSIDE = (-1, -1)
"""The cell of a point that is not finite: outside every frame."""
_SCALARS = (int, float, np.floating, np.integer)  # bool is an int: a point, as numpy would read it
_INTS = (int, np.integer)


def world_to_cell_index(x: Any, y: Any, origin_x: float, origin_y: float, meters_per_cell: float) -> Any:
    """The one world-to-cell rule on plain numbers (GridFrame.world_to_cell without a frame object).

    Scalars give a tuple of ints, arrays a tuple of int64 arrays; a non-finite coordinate gives -1, -1."""
    if isinstance(x, _SCALARS) and isinstance(y, _SCALARS):  # one point: plain float arithmetic, the same IEEE result
        sx = (float(x) - origin_x) / meters_per_cell
        sy = (float(y) - origin_y) / meters_per_cell
        return (int(sx), int(sy)) if abs(sx) < _FAR and abs(sy) < _FAR else OUTSIDE
    fx = (np.asarray(x, dtype=np.float64) - origin_x) / meters_per_cell
    fy = (np.asarray(y, dtype=np.float64) - origin_y) / meters_per_cell
    with np.errstate(invalid="ignore"):
        bad = ~(np.abs(fx) < _FAR) | ~(np.abs(fy) < _FAR)
    if fx.ndim == 0 and fy.ndim == 0:
        return OUTSIDE if bad else (int(fx), int(fy))
    fx, fy, bad = np.broadcast_arrays(fx, fy, bad)
    cx = np.where(bad, -1, np.trunc(np.where(bad, 0.0, fx))).astype(np.int64)
    cy = np.where(bad, -1, np.trunc(np.where(bad, 0.0, fy))).astype(np.int64)
    return cx, cy


def cell_to_world_point(cx: Any, cy: Any, origin_x: float, origin_y: float, meters_per_cell: float) -> Any:
    """World point at the centre of cell(s) (cx, cy): floats for scalars, float64 arrays for arrays."""
    wx = origin_x + (np.asarray(cx, dtype=np.float64) + 0.5) * meters_per_cell
    wy = origin_y + (np.asarray(cy, dtype=np.float64) + 0.5) * meters_per_cell
    if wx.ndim == 0 and wy.ndim == 0:
        return float(wx), float(wy)
    return wx, wy


def cells_inside(cx: Any, cy: Any, width: int, height: int) -> Any:
    """Whether cell(s) (cx, cy) lie in a width x height grid: a bool for scalars, a bool array for arrays."""
    if isinstance(cx, _INTS) and isinstance(cy, _INTS):
        return bool(0 <= cx < width and 0 <= cy < height)
    cx, cy = np.asarray(cx), np.asarray(cy)
    inside = (cx >= 0) & (cx < width) & (cy >= 0) & (cy < height)
    return bool(inside) if inside.ndim == 0 else inside


@dataclass(frozen=True, slots=True)
class GridFrame:
    """A grid's place in the world: the lower-left corner of cell (0, 0), the cell size and the cell counts."""

    origin_x: float
    """World x of the lower-left corner of cell (0, 0), meters."""
    origin_y: float
    meters_per_cell: float
    width: int
    """Cells along x (columns)."""
    height: int
    """Cells along y (rows)."""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.meters_per_cell) and self.meters_per_cell > 0):
            raise ValueError(f"meters_per_cell must be a finite positive number, got {self.meters_per_cell}")
        if not (math.isfinite(self.origin_x) and math.isfinite(self.origin_y)):
            raise ValueError(f"origin must be finite, got ({self.origin_x}, {self.origin_y})")
        if self.width < 0 or self.height < 0:
            raise ValueError(f"a grid has no negative size, got {self.width} x {self.height}")

    @classmethod
    def of(cls, grid: Any) -> GridFrame:
        """The frame of anything with origin_x, origin_y, meters_per_cell, width and height (a grid, a message)."""
        if isinstance(grid, GridFrame):
            return grid
        return cls(float(grid.origin_x), float(grid.origin_y), float(grid.meters_per_cell),
                   int(grid.width), int(grid.height))

    def world_to_cell(self, x: Any, y: Any) -> Any:
        """Cell (cx, cy) of world point(s): truncating cast; a non-finite coordinate gives (-1, -1) (module doc)."""
        return world_to_cell_index(x, y, self.origin_x, self.origin_y, self.meters_per_cell)

    def cell_to_world(self, cx: Any, cy: Any) -> Any:
        """World point at the centre of cell(s) (cx, cy)."""
        return cell_to_world_point(cx, cy, self.origin_x, self.origin_y, self.meters_per_cell)

    def contains(self, cx: Any, cy: Any) -> Any:
        """Whether cell(s) (cx, cy) lie inside the frame (element-wise for arrays); (-1, -1) never does."""
        return cells_inside(cx, cy, self.width, self.height)

    def contains_point(self, x: Any, y: Any) -> Any:
        """Whether world point(s) fall in a cell of the frame (by world_to_cell: NaN never does)."""
        return self.contains(*self.world_to_cell(x, y))

    def cell_centres(self) -> tuple[np.ndarray, np.ndarray]:
        """World x of every column's centre and world y of every row's centre (float64 arrays)."""
        xs = self.origin_x + (np.arange(self.width) + 0.5) * self.meters_per_cell
        ys = self.origin_y + (np.arange(self.height) + 0.5) * self.meters_per_cell
        return xs, ys

    def as_tuple(self) -> tuple[float, float, float, int, int]:
        """(origin_x, origin_y, meters_per_cell, width, height) as plain numbers, for kernels."""
        return float(self.origin_x), float(self.origin_y), float(self.meters_per_cell), int(self.width), int(self.height)
