"""Kernels for the planner's bounded obstacle distances and step costs in one pass over the known box.

The planner's cost only looks at obstacle distances below a limit (max_distance_with_cost,
the pruning clearance): beyond it every cell costs 1 per meter. So the planner needs the
exact Euclidean distance only up to `limit` cells, and a brute-force separable transform
bounded by that limit is cheaper than a full exact transform: a column pass (distance to
the nearest occupied cell in the same column, clipped), then per row the minimum of
k^2 + column^2 over the 2 limit + 1 columns around each cell, in float32 rows that
vectorise. The same pass writes the distances in meters and the padded step costs, through
lookup tables indexed by the squared distance: the distances correctly rounded (OpenCV's
exact transform is sometimes one float32 step off), the costs as cost_kernels.cost_grid()
computes them from those distances.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from botlab.planning.cost_kernels import step_cost

MAX_LIMIT_CELLS = 32
"""Widest bound for the brute-force row pass (its cost grows with the bound): on the 400 x 400 bench map it
takes about half the time of OpenCV's exact transform plus cost_grid() at 20 cells and as long at about 40."""


@njit(cache=True, fastmath=True)
def column_distances(box, far):
    """float32 (h, w): cells from each cell of `box` (int8, C-contiguous) to the nearest occupied cell (> 0)
    in its column, clipped at `far`. Two passes over rows (down, then up), so each runs along memory.

    Small integers held in float32 (exact) and indices straight from range(): numba widens
    int16/int32 sums to int64, checks offset indices for wraparound, and branches in min(),
    each of which stops the loops from vectorising (about 5x slower).
    """
    bh, bw = box.shape
    col = np.empty((bh, bw), np.float32)
    farv = np.float32(far)
    for x in range(bw):
        col[0, x] = np.float32(0.0) if box[0, x] > 0 else farv
    for y in range(1, bh):
        for x in range(bw):
            v = col[y - 1, x] + np.float32(1.0)
            v = v if v < farv else farv
            col[y, x] = np.float32(0.0) if box[y, x] > 0 else v
    for y in range(bh - 2, -1, -1):
        for x in range(bw):
            v = col[y + 1, x] + np.float32(1.0)
            if v < col[y, x]:
                col[y, x] = v
    return col


@njit(cache=True)
def distance_luts(limit, meters_per_cell, safe_threshold, radius, max_cost_distance, weight, exponent):
    """(meters, step cost) float32 per squared cell distance 0 .. limit^2: the distance correctly rounded
    (float32 sqrt, times the float32 cell size, as obstacle_distances() scales), and its cost as cost_grid().
    Two more entries: limit^2 + 1 for beyond the limit (+inf, one meter's cost: limit >= max_cost_distance),
    limit^2 + 2 for a cell that is not free (0, +inf)."""
    n = limit * limit + 1
    meters = np.empty(n + 2, np.float32)
    cost = np.empty(n + 2, np.float32)
    meters[n] = np.inf  # beyond the limit: farther than max_cost_distance, 1 per meter
    cost[n] = np.float32(meters_per_cell)
    meters[n + 1] = 0.0  # unknown or occupied
    cost[n + 1] = np.inf
    scale = np.float32(meters_per_cell)
    for m in range(n):
        d = np.float32(np.sqrt(np.float64(m))) * scale
        meters[m] = d
        cost[m] = step_cost(d, safe_threshold, radius, max_cost_distance, weight, exponent, meters_per_cell)
    return meters, cost


@njit(cache=True, fastmath=True)
def _row_min_squares(sq, best, limit, xa, xb):
    """best[x] = min over |k| <= limit of k^2 + sq[limit + x + k] for x in [xa, xb) (float32, all finite).

    Slices and conditional expressions: the form numba vectorises (min() on offset indices runs
    about 7x slower; so does an early exit between taps, measured). Taps go in pairs, so each
    pass over the row loads and stores best once for two of them (~10 % faster)."""
    n = xb - xa
    out = best[xa:xb]
    mid = sq[limit + xa:limit + xb]
    for x in range(n):
        out[x] = mid[x]
    k = 1
    while k + 1 <= limit:
        k1 = np.float32(k * k)
        k2 = np.float32((k + 1) * (k + 1))
        lo1 = sq[limit + xa - k:limit + xb - k]
        hi1 = sq[limit + xa + k:limit + xb + k]
        lo2 = sq[limit + xa - k - 1:limit + xb - k - 1]
        hi2 = sq[limit + xa + k + 1:limit + xb + k + 1]
        for x in range(n):
            a = lo1[x]
            b = hi1[x]
            c = (a if a < b else b) + k1
            a = lo2[x]
            b = hi2[x]
            d = (a if a < b else b) + k2
            c = c if c < d else d
            o = out[x]
            out[x] = c if c < o else o
        k += 2
    if k <= limit:  # an odd limit's last tap
        kk = np.float32(k * k)
        lo = sq[limit + xa - k:limit + xb - k]
        hi = sq[limit + xa + k:limit + xb + k]
        for x in range(n):
            a = lo[x]
            b = hi[x]
            c = (a if a < b else b) + kk
            o = out[x]
            out[x] = c if c < o else o


@njit(cache=True)
def bounded_distance_costs(cells, x0, y0, x1, y1, limit, meters_lut, cost_lut, dist, cost_padded, safe):
    """Fill dist (float32 (h, w), zeros), cost_padded (float32 flat (h + 2) (w + 2), +inf) and safe (uint8
    (y1 - y0, >= x1 - x0), zeros: 1 where the cost is finite, for labelling the safe regions) on the box.

    Free cells (< 0) within `limit` cells of an occupied cell get their exact distance in meters
    and its step cost (distance_luts() by squared cell distance); farther free cells get +inf
    distance and one meter's cost; unknown and occupied cells 0 and +inf. Every occupied cell must
    lie inside the box [y0:y1, x0:x1] (the box of known cells). Serial: a version with the rows
    over two threads (numba prange) took 445 us median on the 9 m bench map against 460 us for
    this one, too little for taking the second core from SLAM.
    """
    bh = y1 - y0
    bw = x1 - x0
    if bh <= 0 or bw <= 0:
        return
    w = cells.shape[1]
    pw = w + 2
    far = limit + 1
    box = np.ascontiguousarray(cells[y0:y1, x0:x1])
    col = column_distances(box, far)
    # column distance squared with `limit` cells of padding each side: padding plus any k^2 stays beyond limit^2
    sq = np.full(bw + 2 * limit, np.float32(far * far), np.float32)
    best = np.empty(bw, np.float32)
    beyond = np.float32(limit * limit + 1)
    not_free = limit * limit + 2
    mid = sq[limit:limit + bw]
    for y in range(bh):
        row = box[y]
        xa = 0
        while xa < bw and row[xa] >= 0:
            xa += 1
        if xa == bw:
            continue  # no free cell in this row: nothing to write
        xb = bw
        while row[xb - 1] >= 0:
            xb -= 1
        # only the free cells' span needs distances; the columns within `limit` of it feed them
        ca = max(0, xa - limit)
        cb = min(bw, xb + limit)
        for x in range(ca, cb):
            mid[x] = col[y, x] * col[y, x]
        _row_min_squares(sq, best, limit, xa, xb)
        gy = y0 + y
        drow = dist[gy, x0 + xa:x0 + xb]
        crow = cost_padded[(gy + 1) * pw + x0 + xa + 1:(gy + 1) * pw + x0 + xb + 1]
        srow = safe[y, xa:xb]
        for x in range(xb - xa):
            # branch-free: beyond the limit reads entry limit^2 + 1 (+inf, one meter's cost), a cell that is not
            # free limit^2 + 2 (0, +inf)
            b = best[xa + x]
            m = np.int64(b if b < beyond else beyond)
            m = m if row[xa + x] < 0 else not_free
            drow[x] = meters_lut[m]
            c = cost_lut[m]
            crow[x] = c
            srow[x] = c < np.inf
