"""Line of sight on grids: supercover walks for the least obstacle distance or a blocked cell, and path pruning."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def _supercover_step(ix, iy, nx, ny):
    """The next move (mx, my) in {(1,0), (0,1), (1,1)} of a supercover walk over nx x ny cells, after ix, iy moves.

    Compares (0.5 + ix) / nx with (0.5 + iy) / ny without division; a segment passing exactly
    through a cell corner steps diagonally, as the 8-connected search does.
    """
    lhs = (1 + 2 * ix) * ny
    rhs = (1 + 2 * iy) * nx
    if lhs == rhs:
        return 1, 1
    if lhs < rhs:
        return 1, 0
    return 0, 1


@njit(cache=True)
def line_min_distance(dist, width, x0, y0, x1, y1):
    """Smallest value of `dist` (flat) over the cells the segment between two cell centres crosses.

Every cell whose interior the segment enters is visited (supercover); where it passes
exactly through a cell corner it steps diagonally, as the 8-connected search does.
"""
    dx = x1 - x0
    dy = y1 - y0
    sx = 1 if dx > 0 else -1
    sy = 1 if dy > 0 else -1
    nx = abs(dx)
    ny = abs(dy)
    x = x0
    y = y0
    best = dist[y * width + x]
    ix = 0
    iy = 0
    while ix < nx or iy < ny:
        mx, my = _supercover_step(ix, iy, nx, ny)
        x += sx * mx
        y += sy * my
        ix += mx
        iy += my
        d = dist[y * width + x]
        if d < best:
            best = d
    return best


@njit(cache=True)
def line_blocked(blocked, width, x0, y0, x1, y1):
    """Whether `blocked` (flat, nonzero: blocks) is set on a cell the segment between two cell centres crosses:
    the cells line_min_distance() visits (supercover, diagonal through exact corners), stopping at the first."""
    dx = x1 - x0
    dy = y1 - y0
    sx = 1 if dx > 0 else -1
    sy = 1 if dy > 0 else -1
    nx = abs(dx)
    ny = abs(dy)
    x = x0
    y = y0
    if blocked[y * width + x] != 0:
        return True
    ix = 0
    iy = 0
    while ix < nx or iy < ny:
        mx, my = _supercover_step(ix, iy, nx, ny)
        x += sx * mx
        y += sy * my
        ix += mx
        iy += my
        if blocked[y * width + x] != 0:
            return True
    return False


@njit(cache=True)
def _shortcut_ok(cells_x, cells_y, dist, width, i, j, radius, tolerance, cap):
    """Whether the straight segment from path cell i to path cell j may replace the path between them."""
    sub_min = cap
    for q in range(i, j + 1):
        d = dist[cells_y[q] * width + cells_x[q]]
        if d < sub_min:
            sub_min = d
    lm = line_min_distance(dist, width, cells_x[i], cells_y[i], cells_x[j], cells_y[j])
    return lm > radius and lm >= sub_min - tolerance


@njit(cache=True)
def prune_path(cells_x, cells_y, dist, width, radius, tolerance, cap, min_spacing_cells):
    """Indices of the way-points kept by line-of-sight shortcuts along a cell path.

    From each kept way-point the path is followed as far as a straight segment stays
    safe (every crossed cell farther than `radius` from obstacles) and no closer to
    obstacles than the stretch of path it replaces minus `tolerance` (clearances above
    `cap` count as cap, so a shortcut may give up clearance beyond `cap`). The reach is
    found by galloping (1, 2, 4, ... cells ahead) then bisecting, and every accepted
    segment is checked. The first and last cells are always kept. A second pass drops
    way-points closer than `min_spacing_cells` to a neighbour whenever the segment that
    replaces them is still safe.
    """
    n = cells_x.shape[0]
    keep = np.empty(n, dtype=np.int64)
    m = 0
    keep[m] = 0
    m += 1
    i = 0
    while i < n - 1:
        if _shortcut_ok(cells_x, cells_y, dist, width, i, n - 1, radius, tolerance, cap):
            keep[m] = n - 1
            m += 1
            break
        good = i + 1  # a neighbour on the path is always reachable
        step = 1
        bad = n - 1
        while good + step < bad:
            if _shortcut_ok(cells_x, cells_y, dist, width, i, good + step, radius, tolerance, cap):
                good = good + step
                step *= 2
            else:
                bad = good + step
                break
        while bad - good > 1:
            mid = (good + bad) // 2
            if _shortcut_ok(cells_x, cells_y, dist, width, i, mid, radius, tolerance, cap):
                good = mid
            else:
                bad = mid
        keep[m] = good
        m += 1
        i = good
    # second pass: remove clustered way-points (too close to the previous or next kept one)
    out = np.empty(m, dtype=np.int64)
    k = 0
    out[k] = keep[0]
    k += 1
    min2 = min_spacing_cells * min_spacing_cells
    for q in range(1, m - 1):
        a = out[k - 1]
        b = keep[q]
        c = keep[q + 1]
        dab = (cells_x[b] - cells_x[a]) ** 2 + (cells_y[b] - cells_y[a]) ** 2
        dbc = (cells_x[c] - cells_x[b]) ** 2 + (cells_y[c] - cells_y[b]) ** 2
        if dab < min2 or dbc < min2:
            lm = line_min_distance(dist, width, cells_x[a], cells_y[a], cells_x[c], cells_y[c])
            if lm > radius:
                continue
        out[k] = b
        k += 1
    if m > 1:
        out[k] = keep[m - 1]
        k += 1
    return out[:k]
