"""A map with trajectories drawn on it, as a PNG: what a replay or a run looked like at a glance.

The map is drawn y up (botlab.maps.grid_to_image), scaled up by an integer factor so
that lines are visible, trajectories as coloured polylines with a start circle and an
end cross, and a legend. Poses outside the map are clipped by the drawing, not dropped.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from botlab.errors import BotlabError
from botlab.maps import OccupancyGrid, grid_to_image

# BGR colours, distinguishable on grey maps
COLOURS = [(0, 0, 230), (200, 120, 0), (0, 170, 0), (180, 0, 180), (0, 140, 255), (120, 120, 0)]
TARGET_SIZE_PX = 800  # the longer side of the picture is scaled up to about this
MAX_SCALE = 16


@dataclass(frozen=True)
class TrajectoryStyle:
    label: str
    poses: np.ndarray  # (n, 3) or (n, 2) world x, y[, theta]
    colour: tuple[int, int, int] | None = None  # BGR; None picks the next of COLOURS
    thickness: int = 2
    points_only: bool = False  # draw each pose as a marker (goals, targets) instead of a line


def _scale_for(grid: OccupancyGrid) -> int:
    return int(max(1, min(MAX_SCALE, TARGET_SIZE_PX // max(grid.width, grid.height, 1))))


def world_to_pixels(grid: OccupancyGrid, xy: np.ndarray, scale: int) -> np.ndarray:
    """Pixel (column, row) of world points in the scaled, y-up image (continuous: sub-cell positions kept)."""
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    col = (xy[:, 0] - grid.origin_x) / grid.meters_per_cell * scale
    row = (grid.height - (xy[:, 1] - grid.origin_y) / grid.meters_per_cell) * scale
    return np.column_stack([col, row])


def crop_box(grid: OccupancyGrid, trajectories: Sequence[TrajectoryStyle], margin_cells: int = 10) -> tuple[int, int, int, int]:
    """(x0, y0, x1, y1) cells around the known part of the map and the trajectories (whole map if empty)."""
    ys, xs = np.nonzero(grid.cells != 0)
    pts = [np.column_stack([xs, ys])] if xs.size else []
    for t in trajectories:
        p = np.asarray(t.poses, dtype=np.float64)
        p = p.reshape(-1, p.shape[-1]) if p.size else np.empty((0, 2))
        p = p[np.all(np.isfinite(p[:, :2]), axis=1)]
        if p.size:
            cx, cy = grid.world_to_cell(p[:, 0], p[:, 1])
            pts.append(np.column_stack([cx, cy]))
    if not pts:
        return 0, 0, grid.width, grid.height
    allp = np.concatenate(pts)
    x0 = int(max(0, allp[:, 0].min() - margin_cells))
    y0 = int(max(0, allp[:, 1].min() - margin_cells))
    x1 = int(min(grid.width, allp[:, 0].max() + margin_cells + 1))
    y1 = int(min(grid.height, allp[:, 1].max() + margin_cells + 1))
    if x1 <= x0 or y1 <= y0:
        return 0, 0, grid.width, grid.height
    return x0, y0, x1, y1


def draw_trajectories(grid: OccupancyGrid, trajectories: Sequence[TrajectoryStyle], title: str = "",
                      crop: bool = True) -> np.ndarray:
    """BGR uint8 image of the grid (cropped to what is known) with the trajectories and a legend."""
    import cv2

    if crop:
        x0, y0, x1, y1 = crop_box(grid, trajectories)
        sub = OccupancyGrid(grid.cells[y0:y1, x0:x1].copy(), grid.origin_x + x0 * grid.meters_per_cell,
                            grid.origin_y + y0 * grid.meters_per_cell, grid.meters_per_cell)
    else:
        sub = grid
    scale = _scale_for(sub)
    image = cv2.resize(grid_to_image(sub), (sub.width * scale, sub.height * scale), interpolation=cv2.INTER_NEAREST)
    shift = 4  # sub-pixel drawing
    legend: list[tuple[str, tuple[int, int, int]]] = []
    for i, t in enumerate(trajectories):
        colour = t.colour if t.colour is not None else COLOURS[i % len(COLOURS)]
        poses = np.asarray(t.poses, dtype=np.float64)
        noun = "points" if t.points_only else "poses"
        legend.append((f"{t.label} ({poses.shape[0] if poses.ndim == 2 else 0} {noun})", colour))
        if poses.ndim != 2 or poses.shape[0] == 0:
            continue
        finite = np.all(np.isfinite(poses[:, :2]), axis=1)
        px = np.round(world_to_pixels(sub, poses[finite, :2], scale) * (1 << shift)).astype(np.int32)
        if t.points_only:
            for p in px:
                cv2.circle(image, (int(p[0]), int(p[1])), 6 << shift, colour, t.thickness, cv2.LINE_AA, shift)
            continue
        if px.shape[0] >= 2:
            cv2.polylines(image, [px.reshape(-1, 1, 2)], False, colour, t.thickness, cv2.LINE_AA, shift)
        if px.shape[0]:
            cv2.circle(image, tuple(int(v) for v in px[0]), 5 << shift, colour, 2, cv2.LINE_AA, shift)
            cv2.drawMarker(image, tuple(int(v) >> shift for v in px[-1]), colour, cv2.MARKER_CROSS, 12, 2)
    # legend and scale bar on a white band at the top
    band = 22 * (len(legend) + (1 if title else 0)) + 30
    canvas = np.full((image.shape[0] + band, max(image.shape[1], 360), 3), 255, np.uint8)
    canvas[band:, : image.shape[1]] = image
    y = 18
    if title:
        cv2.putText(canvas, title, (8, y), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
        y += 22
    for text, colour in legend:
        cv2.line(canvas, (8, y - 5), (38, y - 5), colour, 3)
        cv2.putText(canvas, text, (46, y), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
        y += 22
    metre_px = int(round(scale / sub.meters_per_cell))
    cv2.line(canvas, (8, y), (8 + metre_px, y), (0, 0, 0), 2)
    cv2.putText(canvas, "1 m", (14 + metre_px, y + 5), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
    return canvas


def save_trajectories_png(grid: OccupancyGrid, path: str | os.PathLike, trajectories: Sequence[TrajectoryStyle],
                          title: str = "", crop: bool = True) -> np.ndarray:
    """Draw (draw_trajectories) and write a PNG; returns the image. BotlabError when it cannot be written."""
    import cv2


    image = draw_trajectories(grid, trajectories, title, crop)
    try:
        ok = cv2.imwrite(os.fspath(path), image)
    except cv2.error as exc:
        raise BotlabError(f"cannot write {path}: {exc}") from None
    if not ok:
        raise BotlabError(f"cannot write {path} (is the directory writable, does the name end in .png?)")
    return image
