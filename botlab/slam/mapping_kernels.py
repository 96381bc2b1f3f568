"""Numba kernels of the occupancy-grid update: Bresenham ray tracing and log-odds accumulation."""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True)
def bresenham_cells(x0: int, y0: int, x1: int, y1: int) -> np.ndarray:
    """Cells (k, 2) of the Bresenham line from (x0, y0) to (x1, y1), both ends included."""
    dx = abs(x1 - x0)
    dy = -abs(y1 - y0)
    sx = 1 if x0 < x1 else -1
    sy = 1 if y0 < y1 else -1
    n = max(dx, -dy) + 1
    out = np.empty((n, 2), dtype=np.int64)
    err = dx + dy
    x, y = x0, y0
    for k in range(n):
        out[k, 0] = x
        out[k, 1] = y
        e2 = 2 * err
        if e2 >= dy:
            err += dy
            x += sx
        if e2 <= dx:
            err += dx
            y += sy
    return out


@numba.njit(cache=True)
def _add(cells, x, y, delta, occ_threshold, box):
    old = np.int16(cells[y, x])
    new = old + delta
    if new > 127:
        new = 127
    elif new < -127:
        new = -127
    cells[y, x] = new
    if (old > occ_threshold) != (new > occ_threshold):
        if x < box[0]:
            box[0] = x
        if y < box[1]:
            box[1] = y
        if x > box[2]:
            box[2] = x
        if y > box[3]:
            box[3] = y


@numba.njit(cache=True)
def update_map(cells, ox, oy, inv_res, x0, y0, x1, y1, hit, hit_odds, miss_odds, occ_threshold, box):
    """Apply one scan's rays to int8 log-odds `cells` [y, x] in place.

    Ray k goes from world (x0[k], y0[k]) to (x1[k], y1[k]); every cell it passes gets
    -miss_odds, its end cell +hit_odds when hit[k] (else -miss_odds too: a free-space ray).
    Cells outside the grid are skipped; world to cell truncates, as COMPAT.md. `box` (minx, miny, maxx, maxy) grows to cover each
    cell whose occupied classification (log-odds > occ_threshold) flipped. Returns cells touched.
    """
    height, width = cells.shape
    touched = 0
    for k in range(x0.size):
        fx0 = (x0[k] - ox) * inv_res
        fy0 = (y0[k] - oy) * inv_res
        fx1 = (x1[k] - ox) * inv_res
        fy1 = (y1[k] - oy) * inv_res
        cx0 = int(fx0)
        cy0 = int(fy0)
        cx1 = int(fx1)
        cy1 = int(fy1)
        dx = abs(cx1 - cx0)
        dy = -abs(cy1 - cy0)
        sx = 1 if cx0 < cx1 else -1
        sy = 1 if cy0 < cy1 else -1
        err = dx + dy
        x, y = cx0, cy0
        while True:
            if x == cx1 and y == cy1:
                break
            if 0 <= x < width and 0 <= y < height:
                _add(cells, x, y, -miss_odds, occ_threshold, box)
                touched += 1
            e2 = 2 * err
            if e2 >= dy:
                err += dy
                x += sx
            if e2 <= dx:
                err += dx
                y += sy
        if 0 <= cx1 < width and 0 <= cy1 < height:
            _add(cells, cx1, cy1, hit_odds if hit[k] else -miss_odds, occ_threshold, box)
            touched += 1
    return touched
