"""Map loading and drawing for the planning tools, through botlab.maps."""

from __future__ import annotations

import numpy as np

from botlab.errors import BotlabError
from botlab.maps import grid_to_image, read_map


def load_map(path):
    """An OccupancyGrid from a .map file (botlab.maps.read_map: a malformed file names the file and line)."""
    return read_map(path)


def grid_image(grid) -> np.ndarray:
    """BGR uint8 image of the grid with y up (botlab.maps.grid_to_image)."""
    return grid_to_image(grid)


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
