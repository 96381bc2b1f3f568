"""Map loading and drawing for the planning tools, through botlab.maps (with a minimal fallback while it is incomplete)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from botlab.errors import BotlabError


def load_map(path):
    """An OccupancyGrid from a .map file; clear BotlabError (file and line) when it is malformed."""
    try:
        from botlab.maps import read_map
    except ImportError:
        read_map = None
    if read_map is not None:
        return read_map(path)
    return _read_map_fallback(path)


def _read_map_fallback(path):
    from botlab.maps.grid import OccupancyGrid

    path = Path(path)
    try:
        lines = path.read_text().splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise BotlabError(f"cannot read map {path}: {exc}") from None
    if not lines:
        raise BotlabError(f"{path}, line 1: empty map file")
    head = lines[0].split()
    try:
        ox, oy, w, h, mpc = float(head[0]), float(head[1]), int(head[2]), int(head[3]), float(head[4])
    except (ValueError, IndexError):
        raise BotlabError(f"{path}, line 1: expected 'origin_x origin_y width height meters_per_cell'") from None
    if len(lines) < h + 1:
        raise BotlabError(f"{path}, line {len(lines) + 1}: map ends after {len(lines) - 1} of {h} rows")
    cells = np.zeros((h, w), np.int8)
    for y in range(h):
        try:
            row = np.array(lines[y + 1].split(), dtype=np.int64)
        except ValueError:
            raise BotlabError(f"{path}, line {y + 2}: not integers") from None
        if row.size != w or row.min(initial=0) < -128 or row.max(initial=0) > 127:
            raise BotlabError(f"{path}, line {y + 2}: expected {w} values in -128..127")
        cells[y] = row
    return OccupancyGrid(cells, ox, oy, mpc)


def grid_image(grid) -> np.ndarray:
    """BGR uint8 image of the grid with y up (botlab.maps.grid_to_image when available)."""
    try:
        from botlab.maps import grid_to_image
    except ImportError:
        grid_to_image = None
    if grid_to_image is not None:
        return grid_to_image(grid)
    cells = np.asarray(grid.cells).astype(np.int16)
    gray = np.clip(128 - cells, 0, 255).astype(np.uint8)
    return np.ascontiguousarray(np.repeat(gray[::-1, :, None], 3, axis=2))


def draw_path_png(grid, poses, path, start_xy=None, goal_xy=None, scale: int = 3) -> None:
    """Write a PNG of the map with the path drawn on it (green), start (blue) and goal (red)."""
    import cv2

    img = grid_image(grid)
    img = cv2.resize(img, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)
    h = grid.cells.shape[0]

    def px(x, y):
        fx = (x - grid.origin_x) / grid.meters_per_cell * scale
        fy = (h - (y - grid.origin_y) / grid.meters_per_cell) * scale
        return int(round(fx)), int(round(fy))

    pts = [px(x, y) for x, y, _ in np.asarray(poses)]
    for a, b in zip(pts[:-1], pts[1:]):
        cv2.line(img, a, b, (0, 160, 0), max(1, scale // 2), cv2.LINE_AA)
    for p in pts:
        cv2.circle(img, p, max(2, scale), (0, 120, 0), -1)
    if start_xy is not None:
        cv2.circle(img, px(*start_xy), 2 * scale, (255, 0, 0), 2)
    if goal_xy is not None:
        cv2.circle(img, px(*goal_xy), 2 * scale, (0, 0, 255), 2)
    if not cv2.imwrite(str(path), img):
        raise BotlabError(f"cannot write image {path}")
