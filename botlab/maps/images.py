"""Occupancy grids as images: PNG, overlays, and the ROS map_server pair (PGM + YAML).

Pixels are `127 - log_odds`: occupied (127) black, free (-128) white, unknown (0)
grey 127. The mapping is one-to-one, so a map exported to PGM/PNG and read back gives
the same numbers. Images are y up: row y=0 of the grid is the bottom row of the image.

The ROS YAML's thresholds reproduce botlab's rule (log-odds > 0 occupied, < 0 free,
0 unknown) under map_server's `occ = (255 - pixel) / 255` with negate 0.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from botlab.maps.errors import MapFormatError
from botlab.maps.grid import OccupancyGrid

# occ of log-odds 0 is 128/255 = 0.50196, of +1 is 0.50588, of -1 is 0.49804.
ROS_OCCUPIED_THRESH = 0.504
ROS_FREE_THRESH = 0.5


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


def _read_gray(path: str) -> np.ndarray:
    import cv2

    if not os.path.exists(path):
        raise MapFormatError(path, "no such image file")
    image = cv2.imread(path, cv2.IMREAD_UNCHANGED)
    if image is None:
        raise MapFormatError(path, "not an image OpenCV can read")
    if image.dtype != np.uint8:
        raise MapFormatError(path, f"expected an 8-bit image, got {image.dtype}")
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


def _yaml_number(value: float) -> str:
    return f"{value:g}"


def write_ros_map(grid: OccupancyGrid, pgm_path: str | os.PathLike, yaml_path: str | os.PathLike | None = None,
                  occupied_thresh: float = ROS_OCCUPIED_THRESH, free_thresh: float = ROS_FREE_THRESH) -> Path:
    """Write the map_server pair: binary PGM (P5) and its YAML (beside it unless yaml_path). Returns the YAML path."""
    pgm_path = Path(pgm_path)
    yaml_path = pgm_path.with_suffix(".yaml") if yaml_path is None else Path(yaml_path)
    gray = grid_to_gray(grid)
    header = f"P5\n# botlab occupancy grid, {_yaml_number(grid.meters_per_cell)} m/pix\n{grid.width} {grid.height}\n255\n"
    try:
        pgm_path.write_bytes(header.encode("ascii") + gray.tobytes())
    except OSError as exc:
        raise MapFormatError(str(pgm_path), f"cannot write: {exc.strerror}") from None
    image = os.path.relpath(pgm_path, yaml_path.parent) if pgm_path.is_absolute() == yaml_path.is_absolute() else str(pgm_path)
    yaml_text = (
        f"image: {image}\n"
        f"mode: trinary\n"
        f"resolution: {_yaml_number(grid.meters_per_cell)}\n"
        f"origin: [{_yaml_number(grid.origin_x)}, {_yaml_number(grid.origin_y)}, 0]\n"
        f"negate: 0\n"
        f"occupied_thresh: {occupied_thresh:g}\n"
        f"free_thresh: {free_thresh:g}\n"
    )
    try:
        yaml_path.write_text(yaml_text)
    except OSError as exc:
        raise MapFormatError(str(yaml_path), f"cannot write: {exc.strerror}") from None
    return yaml_path


def _parse_ros_yaml(path: str) -> dict[str, str]:
    """The flat `key: value` YAML that map_server uses (no nesting), without a YAML dependency."""
    try:
        text = Path(path).read_text()
    except FileNotFoundError:
        raise MapFormatError(path, "no such map YAML file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise MapFormatError(path, f"cannot read: {exc}") from None
    fields: dict[str, str] = {}
    for line_no, line in enumerate(text.splitlines(), 1):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        key, sep, value = line.partition(":")
        if not sep:
            raise MapFormatError(path, f"expected 'key: value', got {line[:80]!r}", line_no)
        fields[key.strip()] = value.strip().strip("'\"")
    for key in ("image", "resolution", "origin"):
        if key not in fields:
            raise MapFormatError(path, f"map YAML lacks '{key}'")
    return fields


def read_ros_map(yaml_path: str | os.PathLike) -> OccupancyGrid:
    """A grid from a map_server YAML and its image.

    Each pixel's class (occupied / free / unknown by the YAML's thresholds) is kept;
    the log-odds is 127 - pixel (negate 0) clipped into that class, so our own exports
    come back exactly and a ROS trinary map gives 127 / -127 / 0.
    """
    yaml_path = os.fspath(yaml_path)
    fields = _parse_ros_yaml(yaml_path)
    try:
        resolution = float(fields["resolution"])
        origin = [float(v) for v in fields["origin"].strip("[]").split(",")]
        negate = int(fields.get("negate", "0"))
        occupied_thresh = float(fields.get("occupied_thresh", "0.65"))
        free_thresh = float(fields.get("free_thresh", "0.196"))
    except ValueError as exc:
        raise MapFormatError(yaml_path, f"bad number in map YAML: {exc}") from None
    if len(origin) != 3:
        raise MapFormatError(yaml_path, f"origin must be [x, y, yaw], got {fields['origin']!r}")
    if abs(origin[2]) > 1e-9:
        raise MapFormatError(yaml_path, f"rotated map origins (yaw {origin[2]}) are not supported")
    image_path = fields["image"]
    if not os.path.isabs(image_path):
        image_path = os.path.join(os.path.dirname(yaml_path), image_path)
    gray = _read_gray(image_path).astype(np.int16)
    value = gray - 128 if negate else 127 - gray
    occ = (gray if negate else 255 - gray) / 255.0
    cells = np.where(occ > occupied_thresh, np.maximum(value, 1),
                     np.where(occ < free_thresh, np.minimum(value, -1), 0))
    try:
        return OccupancyGrid(np.ascontiguousarray(cells.astype(np.int8)[::-1]), origin[0], origin[1], resolution)
    except ValueError as exc:
        raise MapFormatError(yaml_path, str(exc)) from None
