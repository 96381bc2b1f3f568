"""Load and save a grid by file extension: .map, .png, .pgm (+ .yaml beside it), .yaml (ROS map_server)."""

from __future__ import annotations

import os
from pathlib import Path

from botlab.maps.errors import MapFormatError
from botlab.maps.grid import OccupancyGrid
from botlab.maps.images import read_image_map, save_png
from botlab.maps.mapfile import read_map, write_map
from botlab.maps.ros_map import read_ros_map, write_ros_map

READABLE = (".map", ".yaml", ".yml", ".pgm", ".png")
WRITABLE = (".map", ".png", ".pgm", ".yaml", ".yml")


def load_grid(path: str | os.PathLike, meters_per_cell: float | None = None,
              origin: tuple[float, float] | None = None) -> OccupancyGrid:
    """Read any supported map file. An image with a ROS .yaml of the same name uses it for the
    geometry; a bare image takes meters_per_cell (default 0.05) and origin (default: centred)."""

    path = Path(path)
    ext = path.suffix.lower()
    if ext == ".map":
        return read_map(path)
    if ext in (".yaml", ".yml"):
        return read_ros_map(path)
    if ext in (".pgm", ".png"):
        for sidecar in (path.with_suffix(".yaml"), path.with_suffix(".yml")):
            if sidecar.exists() and meters_per_cell is None and origin is None:
                return read_ros_map(sidecar)
        ox, oy = origin if origin is not None else (None, None)
        return read_image_map(path, meters_per_cell or 0.05, ox, oy)
    raise MapFormatError(str(path), f"unknown map file type {ext or '(none)'!r}; use one of {', '.join(READABLE)}")


def save_grid(grid: OccupancyGrid, path: str | os.PathLike) -> list[Path]:
    """Write the grid in the format its extension names; returns the files written (.pgm writes its .yaml)."""
    path = Path(path)
    ext = path.suffix.lower()
    if ext == ".map":
        write_map(grid, path)
        return [path]
    if ext == ".png":
        save_png(grid, path)
        return [path]
    if ext == ".pgm":
        return [path, write_ros_map(grid, path)]
    if ext in (".yaml", ".yml"):
        pgm = path.with_suffix(".pgm")
        return [pgm, write_ros_map(grid, pgm, path)]
    raise MapFormatError(str(path), f"unknown map file type {ext or '(none)'!r}; use one of {', '.join(WRITABLE)}")
