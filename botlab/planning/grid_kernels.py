"""Kernels on occupancy grids: the bounding box of known cells, distance finishing, region statistics.

Exploration maps are mostly unknown early on: free and occupied cells sit inside the
box of known cells, so the distance transform and frontier search need only that box.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from botlab.planning.search_kernels import line_blocked


def known_bbox(cells):
    """(x0, y0, x1, y1), exclusive ends, of the cells != 0; (0, 0, 0, 0) when every cell is unknown.

    NumPy's vectorised any() over rows then columns: about 3x faster than a scalar loop.
    """
    rows = np.flatnonzero(cells.any(axis=1))
    if rows.size == 0:
        return 0, 0, 0, 0
    y0, y1 = int(rows[0]), int(rows[-1]) + 1
    cols = np.flatnonzero(cells[y0:y1].any(axis=0))
    return int(cols[0]), y0, int(cols[-1]) + 1, y1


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
def label_stats(labels, n_labels):
    """Per label (row = label): area, sum of x, sum of y, x0, y0, x1, y1 (exclusive ends) of a label image.

    What cv2.connectedComponentsWithStats adds to connectedComponents, in one pass,
    about three times faster on sparse frontier masks.
    """
    h, w = labels.shape
    out = np.zeros((n_labels, 7), np.int64)
    for k in range(n_labels):
        out[k, 3] = w
        out[k, 4] = h
    for y in range(h):
        for x in range(w):
            k = labels[y, x]
            if k == 0:
                continue
            out[k, 0] += 1
            out[k, 1] += x
            out[k, 2] += y
            if x < out[k, 3]:
                out[k, 3] = x
            if y < out[k, 4]:
                out[k, 4] = y
            if x + 1 > out[k, 5]:
                out[k, 5] = x + 1
            if y + 1 > out[k, 6]:
                out[k, 6] = y + 1
    return out


@njit(cache=True)
def _reached(reach, rw, rh, x, y):
    return 0 <= x < rw and 0 <= y < rh and reach[y, x] != 0


@njit(cache=True)
def target_candidates(crop, bx0, by0, width, height, keep, fx, fy, reach, rx0, ry0, pw):
    """Per label: padded index (row length pw) of the region's target among the cells the robot reaches, else -1.

    That is the centroid cell when it is in the region and reached, else the region's reached
    cell nearest the centroid (squared distance, the first in raster order on ties, as
    np.argmin over np.nonzero); -1 when no cell of the region is reached. `crop` holds the
    labels of the box starting at (bx0, by0), `reach` (uint8, nonzero: reached) the box
    starting at (rx0, ry0); only labels with keep[label] count.
    """
    rh, rw = reach.shape
    n = keep.shape[0]
    ch, cw = crop.shape
    out = np.full(n, -1, np.int64)
    best = np.full(n, np.inf)
    todo = np.zeros(n, np.uint8)
    any_todo = False
    for k in range(1, n):
        if not keep[k]:
            continue
        cx = int(fx[k])
        cy = int(fy[k])
        if 0 <= cx < width and 0 <= cy < height:
            lx = cx - bx0
            ly = cy - by0
            if 0 <= lx < cw and 0 <= ly < ch and crop[ly, lx] == k and _reached(reach, rw, rh, cx - rx0, cy - ry0):
                out[k] = (cy + 1) * pw + cx + 1
                continue
        todo[k] = 1
        any_todo = True
    if not any_todo:
        return out
    for ly in range(ch):
        gy = ly + by0
        row = (gy + 1) * pw + bx0 + 1
        for lx in range(cw):
            k = crop[ly, lx]
            if k == 0 or todo[k] == 0:
                continue
            if not _reached(reach, rw, rh, lx + bx0 - rx0, gy - ry0):
                continue
            ddx = np.float64(lx + bx0) - fx[k]
            ddy = np.float64(gy) - fy[k]
            d2 = ddx * ddx + ddy * ddy
            if d2 < best[k]:
                best[k] = d2
                out[k] = row + lx
    return out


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
        for cy in range(cy0, cy1):
            r0 = (2 * cy + 1) * pw + 1
            r1 = r0 + pw
            row = (cy + 1) * cpw + 1
            for cx in range(cx0, cx1):
                f = 2 * cx
                out[row + cx] = 2 * min(min(cost_padded[r0 + f], cost_padded[r0 + f + 1]),
                                        min(cost_padded[r1 + f], cost_padded[r1 + f + 1]))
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
