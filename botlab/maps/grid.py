"""OccupancyGrid: int8 log-odds cells in a NumPy array, indexed [y, x], with its place in the world.

Log-odds follow the botlab convention: -128..-1 free, 0 unknown, 1..127 occupied.
World <-> cell goes through the grid's GridFrame (botlab.maps.frame): a truncating cast,
exactly as the original C++ botlab, and a point that is not finite is never a cell.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np

from botlab.maps.frame import GridFrame, cell_to_world_point, cells_inside, world_to_cell_index
from botlab.msgs.mbot_lcm_msgs.occupancy_grid_t import occupancy_grid_t

# occupancy_grid_t after the fingerprint: utime, origin_x, origin_y, meters_per_cell, width, height, num_cells
_MSG_HEADER = struct.Struct(">qfffiii")
_FINGERPRINT = occupancy_grid_t._get_packed_fingerprint()
CELLS_OFFSET = 8 + _MSG_HEADER.size  # the cells of an encoded occupancy_grid_t start here


@dataclass(eq=False)
class OccupancyGrid:
    cells: np.ndarray  # int8, shape (height, width), indexed [y, x]; row y=0 is the bottom of the world
    origin_x: float  # world x of the lower-left corner of cell (0, 0), meters
    origin_y: float
    meters_per_cell: float

    def __post_init__(self) -> None:
        cells = np.asarray(self.cells)
        if cells.ndim != 2:
            raise ValueError(f"cells must be 2-D (height, width), got shape {cells.shape}")
        if cells.dtype != np.int8:
            if not np.issubdtype(cells.dtype, np.integer) or (cells.size and (cells.min() < -128 or cells.max() > 127)):
                raise ValueError("cells must be integers in -128..127 (int8 log-odds)")
            cells = cells.astype(np.int8)
        self.cells = cells
        if not (np.isfinite(self.meters_per_cell) and self.meters_per_cell > 0):
            raise ValueError(f"meters_per_cell must be a finite positive number, got {self.meters_per_cell}")
        if not (np.isfinite(self.origin_x) and np.isfinite(self.origin_y)):
            raise ValueError("origin must be finite")

    @property
    def width(self) -> int:
        return int(self.cells.shape[1])

    @property
    def height(self) -> int:
        return int(self.cells.shape[0])

    @classmethod
    def empty(cls, width_m: float, height_m: float, meters_per_cell: float = 0.05,
              origin_x: float | None = None, origin_y: float | None = None) -> OccupancyGrid:
        """An all-unknown grid covering width_m x height_m; centred on (0, 0) unless an origin is given."""
        width = int(round(width_m / meters_per_cell))
        height = int(round(height_m / meters_per_cell))
        if width <= 0 or height <= 0:
            raise ValueError(f"a {width_m} x {height_m} m grid at {meters_per_cell} m/cell has no cells")
        ox = -width * meters_per_cell / 2 if origin_x is None else origin_x
        oy = -height * meters_per_cell / 2 if origin_y is None else origin_y
        return cls(np.zeros((height, width), np.int8), float(ox), float(oy), float(meters_per_cell))

    @property
    def frame(self) -> GridFrame:
        """Where the grid lies (origin, cell size, width, height): its world <-> cell rule."""
        return GridFrame(self.origin_x, self.origin_y, self.meters_per_cell, self.width, self.height)

    def world_to_cell(self, x, y):
        """Cell (cx, cy) of world point(s) (x, y): truncating cast, as COMPAT.md; arrays give int64 arrays.
        A point that is not finite maps to (-1, -1), outside every grid (GridFrame's NaN rule; its functions are
        called on the grid's numbers, so a query in a loop builds no frame)."""
        return world_to_cell_index(x, y, self.origin_x, self.origin_y, self.meters_per_cell)

    def cell_to_world(self, cx, cy):
        """World point at the centre of cell(s) (cx, cy)."""
        return cell_to_world_point(cx, cy, self.origin_x, self.origin_y, self.meters_per_cell)

    def in_bounds(self, cx, cy):
        """Whether cell(s) (cx, cy) lie inside the grid (element-wise for arrays)."""
        return cells_inside(cx, cy, self.width, self.height)

    def copy(self) -> OccupancyGrid:
        return OccupancyGrid(self.cells.copy(), self.origin_x, self.origin_y, self.meters_per_cell)

    def counts(self) -> dict[str, int]:
        """Number of occupied (> 0), free (< 0) and unknown (== 0) cells."""
        occupied = int(np.count_nonzero(self.cells > 0))
        free = int(np.count_nonzero(self.cells < 0))
        return {"occupied": occupied, "free": free, "unknown": self.cells.size - occupied - free}

    # --- LCM occupancy_grid_t -------------------------------------------------------------
    def to_message(self, utime: int = 0) -> occupancy_grid_t:
        msg = occupancy_grid_t()
        msg.utime = int(utime)
        msg.origin_x, msg.origin_y = float(self.origin_x), float(self.origin_y)
        msg.meters_per_cell = float(self.meters_per_cell)
        msg.width, msg.height = self.width, self.height
        msg.num_cells = self.cells.size
        msg.cells = self.cells.ravel().tolist()  # plain ints: struct.pack is fastest on them
        return msg

    def to_bytes(self, utime: int = 0) -> bytes:
        """The encoded occupancy_grid_t, built straight from the array (same bytes as to_message().encode())."""
        header = _MSG_HEADER.pack(int(utime), self.origin_x, self.origin_y, self.meters_per_cell,
                                  self.width, self.height, self.cells.size)
        return _FINGERPRINT + header + np.ascontiguousarray(self.cells).tobytes()

    @classmethod
    def from_message(cls, msg) -> OccupancyGrid:
        """From an occupancy_grid_t (either generation, or the F22 slam variant) or its encoded bytes."""
        if isinstance(msg, (bytes, bytearray, memoryview)):
            return cls.from_bytes(msg)
        width, height = int(msg.width), int(msg.height)
        if width <= 0 or height <= 0 or width * height != msg.num_cells or len(msg.cells) != msg.num_cells:
            raise ValueError(f"occupancy grid {width}x{height} carries {msg.num_cells} cells ({len(msg.cells)} sent)")
        cells = np.asarray(msg.cells, dtype=np.int8).reshape(height, width)
        return cls(cells, float(msg.origin_x), float(msg.origin_y), float(msg.meters_per_cell))

    @classmethod
    def from_bytes(cls, data) -> OccupancyGrid:
        """From an encoded occupancy_grid_t, slicing the cells out of the bytes without per-cell work."""
        data = memoryview(data)
        if bytes(data[:8]) != _FINGERPRINT:
            raise ValueError("not an occupancy_grid_t (fingerprint differs)")
        if len(data) < CELLS_OFFSET:
            raise ValueError(f"occupancy_grid_t needs at least {CELLS_OFFSET} bytes, got {len(data)}")
        _, ox, oy, mpc, width, height, num_cells = _MSG_HEADER.unpack_from(data, 8)
        if width <= 0 or height <= 0 or width * height != num_cells or len(data) < CELLS_OFFSET + num_cells:
            raise ValueError(f"occupancy grid {width}x{height} with {num_cells} cells in {len(data)} bytes")
        cells = np.frombuffer(data, dtype=np.int8, count=num_cells, offset=CELLS_OFFSET).reshape(height, width).copy()
        return cls(cells, float(ox), float(oy), float(mpc))
