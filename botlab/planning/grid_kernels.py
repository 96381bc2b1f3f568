"""Kernels on occupancy grids: the bounding box of known cells, distance finishing, line of sight, coarse costs.

Exploration maps are mostly unknown early on: free and occupied cells sit inside the
box of known cells, so the distance transform and frontier search need only that box.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from botlab.planning.line_kernels import line_blocked


@njit(cache=True)
def _row_has_known(row):
    acc = np.uint8(0)
    for x in range(row.shape[0]):  # an OR reduction over a range: vectorises
        acc |= np.uint8(row[x] != 0)
    return acc != 0


@njit(cache=True)
def known_bbox(cells):
    """(x0, y0, x1, y1), exclusive ends, of the cells != 0; (0, 0, 0, 0) when every cell is unknown.

    Rows are scanned from each end to the first known one, then the known rows are ORed into one
    row of columns: vectorised passes, about 5x faster than NumPy's any() over rows then columns.
    """
    h, w = cells.shape
    y0 = 0
    while y0 < h and not _row_has_known(cells[y0]):
        y0 += 1
    if y0 == h:
        return 0, 0, 0, 0
    y1 = h
    while not _row_has_known(cells[y1 - 1]):
        y1 -= 1
    cols = np.zeros(w, np.uint8)
    for y in range(y0, y1):
        row = cells[y]
        for x in range(w):
            cols[x] |= np.uint8(row[x] != 0)
    x0 = 0
    while cols[x0] == 0:
        x0 += 1
    x1 = w
    while cols[x1 - 1] == 0:
        x1 -= 1
    return x0, y0, x1, y1


@njit(cache=True)
def finish_distances(dist, cells, meters_per_cell):
    """In place: cell distances to meters on free cells (log-odds < 0), 0 on unknown and occupied cells.

    OpenCV's exact transform is at times one float32 step off the correctly rounded distance,
    and not the same from call to call (its threads split the rows differently). A distance
    in cells is the square root of an integer, so that integer is recovered (rounding d^2;
    float32 is far finer than 1 in d^2 below 2000 cells) and its square root rounded once:
    the same result on every call, and the same as the planner's bounded pass.
    """
    h, w = cells.shape
    scale = np.float32(meters_per_cell)
    for y in range(h):
        for x in range(w):
            if cells[y, x] < 0:
                d = np.float64(dist[y, x])
                if d < np.inf:
                    d = np.sqrt(np.floor(d * d + 0.5))
                dist[y, x] = np.float32(d) * scale
            else:
                dist[y, x] = 0.0


@njit(cache=True)
def first_in_sight(blocked, width, cand_x, cand_y, region_x, region_y):
    """Index of the first candidate cell whose nearest region cell (squared distance, the first on ties, as
    np.argmin) it sees: no blocked cell on the segment between them (line_blocked); -1 when none does."""
    for i in range(cand_x.shape[0]):
        tx = cand_x[i]
        ty = cand_y[i]
        best = -1
        bd = 0
        for j in range(region_x.shape[0]):
            dx = region_x[j] - tx
            dy = region_y[j] - ty
            d2 = dx * dx + dy * dy
            if best < 0 or d2 < bd:
                best = j
                bd = d2
        if not line_blocked(blocked, width, tx, ty, region_x[best], region_y[best]):
            return i
    return -1


@njit(cache=True)
def coarse_step_costs(cost_padded, pw, height, width, ds, x0, y0, x1, y1, use_mean):
    """Padded flat float32 step costs of the grid coarser by ds (row length cw + 2, cw = ceil(width / ds)).

    Coarse cell (X, Y) covers fine cells [Y ds, Y ds + ds) x [X ds, X ds + ds): it is passable when any of
    them has a finite step cost and costs ds x their minimum (use_mean: mean) finite cost; +inf elsewhere
    and on the border. Only fine cells in [y0:y1, x0:x1] (the box of known cells) are read: outside it
    every fine cost is +inf.
    """
    cw = (width + ds - 1) // ds
    ch = (height + ds - 1) // ds
    cpw = cw + 2
    out = np.full((ch + 2) * cpw, np.inf, np.float32)
    cx0 = x0 // ds
    cy0 = y0 // ds
    cx1 = min(cw, (x1 + ds - 1) // ds)
    cy1 = min(ch, (y1 + ds - 1) // ds)
    if not use_mean and ds == 2:
        # the common case unrolled: a partial block on the right or bottom edge reads the padded grid's +inf
        # border (column width + 1, row height + 1) in place of its missing cells; ~2x faster than the loop below
        n = cx1 - cx0
        two = np.float32(2.0)
        for cy in range(cy0, cy1):
            r0 = (2 * cy + 1) * pw + 1 + 2 * cx0
            a = cost_padded[r0:r0 + 2 * n]  # slices indexed from range(): no wraparound checks, so it vectorises
            b = cost_padded[r0 + pw:r0 + pw + 2 * n]
            o = out[(cy + 1) * cpw + 1 + cx0:(cy + 1) * cpw + 1 + cx1]
            for i in range(n):
                p = a[2 * i]
                q = a[2 * i + 1]
                r = b[2 * i]
                t = b[2 * i + 1]
                p = p if p < q else q
                r = r if r < t else t
                o[i] = two * (p if p < r else r)
        return out
    if not use_mean:  # min() needs no finite test (+inf never wins)
        for cy in range(cy0, cy1):
            ny = min(ds, height - cy * ds)
            r0 = (cy * ds + 1) * pw + 1
            row = (cy + 1) * cpw + 1
            for cx in range(cx0, cx1):
                nx = min(ds, width - cx * ds)
                b = np.float32(np.inf)
                for dy in range(ny):
                    base = r0 + dy * pw + cx * ds
                    for dx in range(nx):
                        b = min(b, cost_padded[base + dx])
                out[row + cx] = ds * b
        return out
    for cy in range(cy0, cy1):
        fy0 = cy * ds
        fy1 = min(height, fy0 + ds)
        for cx in range(cx0, cx1):
            fx0 = cx * ds
            fx1 = min(width, fx0 + ds)
            best = np.inf
            total = 0.0
            n = 0
            for fy in range(fy0, fy1):
                row = (fy + 1) * pw + 1
                for fx in range(fx0, fx1):
                    c = cost_padded[row + fx]
                    if c < np.inf:
                        n += 1
                        total += c
                        if c < best:
                            best = c
            if n > 0:
                out[(cy + 1) * cpw + cx + 1] = ds * (total / n if use_mean else best)
    return out
