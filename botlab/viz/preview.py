"""A small picture of a large map: cropped to what was seen, occupancy kept when shrinking (walls stay)."""

from __future__ import annotations

import os

import numpy as np

from botlab.maps import OccupancyGrid


def map_preview(grid: OccupancyGrid, max_side: int = 800) -> np.ndarray:
    """uint8 image (y up) of the known part of the grid, at most max_side pixels a side, in three classes:
    black where any cell it covers is occupied (a wall stays a wall), white where one is free, grey unknown."""
    known = np.nonzero(grid.cells != 0)
    if known[0].size == 0:
        return np.full((1, 1), 127, dtype=np.uint8)
    y0, y1, x0, x1 = known[0].min(), known[0].max() + 1, known[1].min(), known[1].max() + 1
    cells = grid.cells[y0:y1, x0:x1].astype(np.int16)
    k = max(1, int(np.ceil(max(cells.shape) / max_side)))
    h, w = (cells.shape[0] + k - 1) // k, (cells.shape[1] + k - 1) // k
    padded = np.zeros((h * k, w * k), dtype=np.int16)
    padded[:cells.shape[0], :cells.shape[1]] = cells
    blocks = padded.reshape(h, k, w, k).swapaxes(1, 2).reshape(h, w, k * k)
    most, least = blocks.max(axis=2), blocks.min(axis=2)
    shown = np.where(most > 0, 0, np.where(least < 0, 255, 160)).astype(np.uint8)
    return np.ascontiguousarray(shown[::-1])


def save_map_preview(grid: OccupancyGrid, path: str | os.PathLike, max_side: int = 800) -> None:
    import cv2

    cv2.imwrite(os.fspath(path), map_preview(grid, max_side), [cv2.IMWRITE_PNG_COMPRESSION, 9])
