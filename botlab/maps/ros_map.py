"""ROS map_server maps: the YAML (read with PyYAML, any layout a ROS tool writes) and its image.

Reading follows map_server's image loader (ROS 1 map_server and ROS 2 nav2_map_server agree):
each pixel's colour is the mean of its colour channels, inverted when `negate` is set, and
`occ = (255 - colour) / 255`; then, by `mode`,
- trinary (the default): occ > occupied_thresh occupied, occ < free_thresh free, else unknown;
- scale: the same two ends, and in between the grey level itself (a pixel with alpha < 255 unknown);
- raw: the pixel is the occupancy 0..100 (anything above 100 unknown).
Cells become botlab log-odds: a class is kept exactly, and inside it the value is
`127 - colour` (occupied at least +1, free at most -1, unknown 0), so a map botlab wrote comes back
to the same numbers and a map_saver map (0 / 254 / 205) gives +127 / -127 / 0. Raw occupancy o
becomes round(127 (2 o / 100 - 1)).

Writing gives a binary PGM (P5, y up, pixel 127 - log-odds) and a YAML whose thresholds reproduce
botlab's rule (log-odds > 0 occupied, < 0 free, 0 unknown).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from botlab.maps.errors import MapFormatError
from botlab.maps.grid import OccupancyGrid
from botlab.maps.images import grid_to_gray, read_image

# occ of log-odds 0 is 128/255 = 0.50196, of +1 is 0.50588, of -1 is 0.49804.
ROS_OCCUPIED_THRESH = 0.504
ROS_FREE_THRESH = 0.5
# map_saver's values, the defaults when a YAML leaves them out
DEFAULT_OCCUPIED_THRESH = 0.65
DEFAULT_FREE_THRESH = 0.196
MODES = ("trinary", "scale", "raw")


def _number(value: float) -> str:
    return f"{value:g}"


def write_ros_map(grid: OccupancyGrid, pgm_path: str | os.PathLike, yaml_path: str | os.PathLike | None = None,
                  occupied_thresh: float = ROS_OCCUPIED_THRESH, free_thresh: float = ROS_FREE_THRESH) -> Path:
    """Write the map_server pair: binary PGM (P5) and its YAML (beside it unless yaml_path). Returns the YAML path."""
    pgm_path = Path(pgm_path)
    yaml_path = pgm_path.with_suffix(".yaml") if yaml_path is None else Path(yaml_path)
    gray = grid_to_gray(grid)
    header = f"P5\n# botlab occupancy grid, {_number(grid.meters_per_cell)} m/pix\n{grid.width} {grid.height}\n255\n"
    try:
        pgm_path.write_bytes(header.encode("ascii") + gray.tobytes())
    except OSError as exc:
        raise MapFormatError(str(pgm_path), f"cannot write: {exc.strerror}") from None
    image = os.path.relpath(pgm_path, yaml_path.parent) if pgm_path.is_absolute() == yaml_path.is_absolute() \
        else str(pgm_path)
    yaml_text = (
        f"image: {image}\n"
        f"mode: trinary\n"
        f"resolution: {_number(grid.meters_per_cell)}\n"
        f"origin: [{_number(grid.origin_x)}, {_number(grid.origin_y)}, 0]\n"
        f"negate: 0\n"
        f"occupied_thresh: {occupied_thresh:g}\n"
        f"free_thresh: {free_thresh:g}\n"
    )
    try:
        yaml_path.write_text(yaml_text)
    except OSError as exc:
        raise MapFormatError(str(yaml_path), f"cannot write: {exc.strerror}") from None
    return yaml_path


def read_ros_yaml(path: str) -> dict[str, Any]:
    """The map YAML's fields, checked: image, resolution, origin (x, y, yaw), negate, thresholds, mode."""
    try:
        text = Path(path).read_text()
    except FileNotFoundError:
        raise MapFormatError(path, "no such map YAML file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise MapFormatError(path, f"cannot read: {exc}") from None
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        raise MapFormatError(path, f"not valid YAML: {getattr(exc, 'problem', None) or exc}",
                             mark.line + 1 if mark is not None else None) from None
    if not isinstance(doc, dict):
        raise MapFormatError(path, "a map YAML is a mapping of keys (image, resolution, origin, ...)")
    for key in ("image", "resolution", "origin"):
        if key not in doc:
            raise MapFormatError(path, f"map YAML lacks '{key}'")
    fields: dict[str, Any] = {"image": doc["image"]}
    if not isinstance(fields["image"], str) or not fields["image"]:
        raise MapFormatError(path, f"image must be a file name, got {doc['image']!r}")
    origin = doc["origin"]
    if not isinstance(origin, (list, tuple)) or len(origin) != 3:
        raise MapFormatError(path, f"origin must be [x, y, yaw], got {origin!r}")
    try:
        fields["origin"] = [_real(v, "origin") for v in origin]
        fields["resolution"] = _real(doc["resolution"], "resolution")
        fields["occupied_thresh"] = _real(doc.get("occupied_thresh", DEFAULT_OCCUPIED_THRESH), "occupied_thresh")
        fields["free_thresh"] = _real(doc.get("free_thresh", DEFAULT_FREE_THRESH), "free_thresh")
    except ValueError as exc:
        raise MapFormatError(path, str(exc)) from None
    negate = doc.get("negate", 0)
    if negate not in (0, 1, True, False):
        raise MapFormatError(path, f"negate must be 0 or 1, got {negate!r}")
    fields["negate"] = bool(negate)
    mode = str(doc.get("mode", "trinary")).lower()
    if mode not in MODES:
        raise MapFormatError(path, f"mode must be one of {', '.join(MODES)}, got {doc.get('mode')!r}")
    fields["mode"] = mode
    if fields["resolution"] <= 0:
        raise MapFormatError(path, f"resolution must be positive, got {fields['resolution']}")
    if not 0 <= fields["free_thresh"] <= fields["occupied_thresh"] <= 1:
        raise MapFormatError(path, "thresholds must satisfy 0 <= free_thresh <= occupied_thresh <= 1")
    return fields


def _real(value: Any, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{name} must be a number, got {value!r}")
    return float(value)


def _read_pixels(path: str) -> tuple[np.ndarray, np.ndarray | None]:
    """(colour: mean of the colour channels, float (h, w); alpha or None), as map_server reads an image."""
    image = read_image(path, "no such image file (named by the map YAML)")
    if image.ndim == 2:
        return image.astype(np.float64), None
    colour = image[:, :, :3].astype(np.float64).mean(axis=2)
    alpha = image[:, :, 3] if image.shape[2] == 4 else None
    return colour, alpha


def pixels_to_cells(colour: np.ndarray, alpha: np.ndarray | None, mode: str, negate: bool,
                    occupied_thresh: float, free_thresh: float) -> np.ndarray:
    """int8 log-odds, image rows (row 0 at the top), from pixels under the YAML's rules."""
    if negate:
        colour = 255.0 - colour
    if mode == "raw":
        occ = np.round(colour)
        cells = np.where(occ > 100, 0, np.round(127.0 * (2.0 * occ / 100.0 - 1.0)))
        return cells.astype(np.int8)
    value = np.round(127.0 - colour)
    occ = (255.0 - colour) / 255.0
    occupied, free = occ > occupied_thresh, occ < free_thresh
    between = 0.0 if mode == "trinary" else value
    cells = np.where(occupied, np.maximum(value, 1), np.where(free, np.minimum(value, -1), between))
    if mode == "scale" and alpha is not None:
        cells = np.where(~occupied & ~free & (alpha < 255), 0, cells)
    return cells.astype(np.int8)  # 127 - colour spans -128..127


def read_ros_map(yaml_path: str | os.PathLike) -> OccupancyGrid:
    """A grid from a map_server YAML and its image (see the module's rules)."""
    yaml_path = os.fspath(yaml_path)
    fields = read_ros_yaml(yaml_path)
    x, y, yaw = fields["origin"]
    if abs(yaw) > 1e-9:
        raise MapFormatError(yaml_path, f"rotated map origins (yaw {yaw}) are not supported: botlab grids are "
                                        "axis-aligned")
    image_path = os.path.expanduser(fields["image"])
    if not os.path.isabs(image_path):
        image_path = os.path.join(os.path.dirname(yaml_path), image_path)
    colour, alpha = _read_pixels(image_path)
    cells = pixels_to_cells(colour, alpha, fields["mode"], fields["negate"], fields["occupied_thresh"],
                            fields["free_thresh"])
    try:
        return OccupancyGrid(np.ascontiguousarray(cells[::-1]), x, y, fields["resolution"])
    except ValueError as exc:
        raise MapFormatError(yaml_path, str(exc)) from None
