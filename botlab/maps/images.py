"""Occupancy grids as images: PNG, overlays (the ROS map_server pair is botlab.maps.ros_map).

Pixels are `127 - log_odds`: occupied (127) black, free (-128) white, unknown (0)
grey 127. The mapping is one-to-one, so a map exported to PGM/PNG and read back gives
the same numbers. Images are y up: row y=0 of the grid is the bottom row of the image.
"""

from __future__ import annotations

import os

import numpy as np

from botlab.maps.errors import MapFormatError
from botlab.maps.grid import OccupancyGrid


def grid_to_gray(grid: OccupancyGrid) -> np.ndarray:
    """uint8 (height, width) image, y up: 127 - log-odds (occupied dark, free white, unknown grey)."""
    return np.ascontiguousarray((127 - grid.cells.astype(np.int16)).astype(np.uint8)[::-1])


def gray_to_cells(gray: np.ndarray) -> np.ndarray:
    """Inverse of grid_to_gray: int8 cells indexed [y, x] from a y-up grey image."""
    return np.ascontiguousarray((127 - gray.astype(np.int16)).astype(np.int8)[::-1])


def grid_to_image(grid: OccupancyGrid) -> np.ndarray:
    """uint8 BGR (height, width, 3) image of the grid, y up, to draw overlays on (pixel row = height-1-cy)."""
    gray = grid_to_gray(grid)
    return np.repeat(gray[:, :, None], 3, axis=2)


def _imwrite(path: str, image: np.ndarray) -> None:
    import cv2

    try:
        ok = cv2.imwrite(path, image)
    except cv2.error as exc:
        raise MapFormatError(path, f"cannot write image: {exc}") from None
    if not ok:
        raise MapFormatError(path, "cannot write image (unknown extension or unwritable directory)")


def save_png(grid: OccupancyGrid, path: str | os.PathLike) -> None:
    """The grid as a greyscale PNG, y up."""
    _imwrite(os.fspath(path), grid_to_gray(grid))


def read_image(path: str, missing: str = "no such image file") -> np.ndarray:
    """An 8-bit image as stored (grey, BGR or BGRA); MapFormatError when it is absent or not 8-bit."""
    import cv2

    if not os.path.exists(path):
        raise MapFormatError(path, missing)
    image = cv2.imread(path, cv2.IMREAD_UNCHANGED)
    if image is None:
        raise MapFormatError(path, "not an image OpenCV can read")
    if image.dtype != np.uint8:
        raise MapFormatError(path, f"expected an 8-bit image, got {image.dtype}")
    return image


def _read_gray(path: str) -> np.ndarray:
    import cv2

    image = read_image(path)
    if image.ndim == 3:
        image = cv2.cvtColor(image, cv2.COLOR_BGRA2GRAY if image.shape[2] == 4 else cv2.COLOR_BGR2GRAY)
    return image


def read_image_map(path: str | os.PathLike, meters_per_cell: float = 0.05,
                   origin_x: float | None = None, origin_y: float | None = None) -> OccupancyGrid:
    """A grid from a PNG/PGM written by save_png (pixels 127 - log-odds); centred on (0, 0) by default."""
    gray = _read_gray(os.fspath(path))
    cells = gray_to_cells(gray)
    h, w = cells.shape
    ox = -w * meters_per_cell / 2 if origin_x is None else origin_x
    oy = -h * meters_per_cell / 2 if origin_y is None else origin_y
    return OccupancyGrid(cells, float(ox), float(oy), float(meters_per_cell))
