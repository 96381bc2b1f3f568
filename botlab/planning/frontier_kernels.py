"""Kernels for frontier regions: the frontier cells of a box, grouped with union-find, and each region's target.

Frontier cells are a thin set (a few thousand of a 400 x 400 map), so the regions come from
one raster pass that finds them and joins each to its already-seen neighbours (union-find
with the smaller index as root), rather than labelling the whole box image: the statistics
and the target search then walk the frontier cells only. Cells come out in raster order with
their region label; labels are numbered in the raster order of each region's first cell.
The safe cells the robot reaches are labelled the same way, as row runs.

Measured on the 9 m bench map (numba 0.68): a numba call passing arrays costs
~35 ns (their reference counts), so the hot loops write the union-find steps out instead of
calling helpers; regions 49 us (cv2.connectedComponents + stats + candidates: ~300 us), safe
regions 60 us (cv2.connectedComponents: 100-170 us).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def _root(parent, i):
    while parent[i] != i:
        parent[i] = parent[parent[i]]  # path halving
        i = parent[i]
    return i


@njit(cache=True)
def _join(parent, a, b):
    ra = _root(parent, a)
    rb = _root(parent, b)
    if ra < rb:
        parent[rb] = ra
    elif rb < ra:
        parent[ra] = rb


@njit(cache=True)
def frontier_regions(cells, x0, y0, x1, y1, connectivity):
    """Frontier cells of the box [y0:y1, x0:x1] of `cells` (int8, the whole map) grouped into regions.

    A frontier cell is free (< 0) with an unknown (== 0) 8-neighbour inside the map. Regions join
    frontier cells that touch (connectivity 8, or 4: sides only). Returns (xs, ys, labels, stats):
    int64 map coordinates and int32 labels (1 ..) of the cells in raster order, and stats (int64,
    row = label, row 0 unused): area, sum of x, sum of y, x0, y0, x1, y1 (exclusive ends).
    """
    h, w = cells.shape
    bw = x1 - x0
    cap = max(0, (y1 - y0) * bw)
    xs = np.empty(cap, np.int64)
    ys = np.empty(cap, np.int64)
    parent = np.empty(cap, np.int64)
    prev = np.full(bw + 2, -1, np.int64)  # index of the frontier cell above (x - x0 + 1), -1 for none
    cur = np.full(bw + 2, -1, np.int64)
    # unknown flags of three rows ORed over the box's columns and one more each side (0 outside the map)
    xa = max(0, x0 - 1)
    xb = min(w, x1 + 1)
    unknown = np.zeros(bw + 2, np.uint8)
    u = unknown[xa - (x0 - 1):xb - (x0 - 1)]
    bw8 = (bw + 7) // 8 * 8
    flag = np.zeros(bw8, np.uint8)  # padded to whole 64-bit words, read eight flags at a time
    flag_words = flag.view(np.uint64)
    n = 0
    row_first = 0  # index of the first frontier cell of the row above
    for y in range(y0, y1):
        above = cells[y - 1 if y > 0 else y, xa:xb]
        here = cells[y, xa:xb]
        below = cells[y + 1 if y < h - 1 else y, xa:xb]
        for i in range(xb - xa):  # slices and range indices: this vectorises
            u[i] = (above[i] == 0) | (here[i] == 0) | (below[i] == 0)
        row = cells[y, x0:x1]
        for i in range(bw):
            flag[i] = (row[i] < 0) & ((unknown[i] | unknown[i + 1] | unknown[i + 2]) != 0)
        this_first = n
        for wi in range(bw8 // 8):
            if flag_words[wi] == 0:
                continue  # eight cells without a frontier cell: the common case
            for i in range(8 * wi, 8 * wi + 8):
                if flag[i] == 0:
                    continue
                xs[n] = x0 + i
                ys[n] = y
                # join the new cell with its seen neighbours: left, above, then above-left and above-right (8);
                # written out here: a call to a helper taking `parent` costs ~35 ns, three times the work
                rn = n
                parent[n] = n
                for j in range(4 if connectivity == 8 else 2):
                    m = cur[i] if j == 0 else (prev[i + 1] if j == 1 else (prev[i] if j == 2 else prev[i + 2]))
                    if m < 0:
                        continue
                    while parent[m] != m:
                        parent[m] = parent[parent[m]]  # path halving
                        m = parent[m]
                    if m < rn:
                        parent[rn] = m
                        rn = m
                    elif m > rn:
                        parent[m] = rn
                cur[i + 1] = n
                n += 1
        # the row above's entries are cleared (only where set) and its array serves the next row
        for k in range(row_first, this_first):
            prev[xs[k] - x0 + 1] = -1
        row_first = this_first
        prev, cur = cur, prev
    labels = np.empty(n, np.int32)
    n_labels = 0
    for i in range(n):
        r = i
        while parent[r] != r:
            r = parent[r]
        if r == i:
            n_labels += 1
            labels[i] = n_labels
        else:
            labels[i] = labels[r]  # r < i: already labelled
    stats = np.zeros((n_labels + 1, 7), np.int64)
    for k in range(1, n_labels + 1):
        stats[k, 3] = w
        stats[k, 4] = h
    for i in range(n):
        k = labels[i]
        x = xs[i]
        y = ys[i]
        stats[k, 0] += 1
        stats[k, 1] += x
        stats[k, 2] += y
        stats[k, 3] = min(stats[k, 3], x)
        stats[k, 4] = min(stats[k, 4], y)
        stats[k, 5] = max(stats[k, 5], x + 1)
        stats[k, 6] = max(stats[k, 6], y + 1)
    return xs[:n], ys[:n], labels, stats


@njit(cache=True)
def _reached(row_start, run_x0, run_x1, run_root, start_root, x, y):
    i = run_at(row_start, run_x0, run_x1, x, y)
    return i >= 0 and run_root[i] == start_root


@njit(cache=True)
def region_targets(xs, ys, labels, width, keep, fx, fy, row_start, run_x0, run_x1, run_root, start_root, rx0, ry0,
                   pw):
    """Per label: padded index (row length pw) of the region's target among the cells the robot reaches, else -1.

    That is the centroid cell (int of the centroid) when it is a cell of the region and reached,
    else the region's reached cell nearest the centroid (squared distance, the first in raster
    order on ties); -1 when no cell of the region is reached. xs, ys, labels: the frontier cells
    in raster order (frontier_regions); a cell is reached when it lies in a run of the safe regions
    (row_start .. run_root: safe_run_regions of the box from (rx0, ry0)) whose root is start_root;
    only labels with keep[label] count.
    """
    n = keep.shape[0]
    out = np.full(n, -1, np.int64)
    best = np.full(n, np.inf)
    todo = np.zeros(n, np.uint8)
    keys = ys * width + xs  # increasing: raster order
    any_todo = False
    for k in range(1, n):
        if not keep[k]:
            continue
        cx = int(fx[k])
        cy = int(fy[k])
        key = cy * width + cx
        lo = 0
        hi = keys.shape[0]
        while lo < hi:  # the first cell at or after the centroid in raster order
            mid = (lo + hi) // 2
            if keys[mid] < key:
                lo = mid + 1
            else:
                hi = mid
        if (lo < keys.shape[0] and keys[lo] == key and labels[lo] == k
                and _reached(row_start, run_x0, run_x1, run_root, start_root, cx - rx0, cy - ry0)):
            out[k] = (cy + 1) * pw + cx + 1
            continue
        todo[k] = 1
        any_todo = True
    if not any_todo:
        return out
    # the cells and each row's runs are both in x order: walk them side by side (a lookup per cell costs ~10x)
    m = xs.shape[0]
    nrows = row_start.shape[0] - 1
    i = 0
    while i < m:
        y = ys[i]
        by = y - ry0
        r = row_start[by] if 0 <= by < nrows else 0
        re = row_start[by + 1] if 0 <= by < nrows else 0
        while i < m and ys[i] == y:
            k = labels[i]
            bx = xs[i] - rx0
            while r < re and run_x1[r] <= bx:
                r += 1
            if todo[k] != 0 and r < re and run_x0[r] <= bx and run_root[r] == start_root:
                ddx = np.float64(xs[i]) - fx[k]
                ddy = np.float64(y) - fy[k]
                d2 = ddx * ddx + ddy * ddy
                if d2 < best[k]:
                    best[k] = d2
                    out[k] = (y + 1) * pw + xs[i] + 1
            i += 1
    return out


ALL_SAFE = np.uint64(0x0101010101010101)  # eight safe flags (1) read as one word


@njit(cache=True)
def safe_run_regions(safe, width):
    """The 8-connected regions of the safe cells of a box as labelled row runs.

    `safe`: uint8 (h, w8), 1 on safe cells of columns [0, width), 0 elsewhere, w8 a multiple of 8
    (FrontierView.safe_in_box). Returns (row_start int64 (h + 1), run_x0, run_x1, run_root: int64 per
    run): the runs of row y are row_start[y] .. row_start[y + 1] - 1, in x order, covering
    [run_x0, run_x1); two runs share a root exactly when their cells are 8-connected through
    safe cells. The rows are read eight cells at a time, skipping words that are all safe or all
    not, so this costs a few thousand steps where labelling the image visits every cell.
    """
    h, w8 = safe.shape
    words = safe.view(np.uint64)
    nw = w8 // 8
    cap = h * ((width + 1) // 2) + 1
    row_start = np.empty(h + 1, np.int64)
    x0s = np.empty(cap, np.int64)
    x1s = np.empty(cap, np.int64)
    n = 0
    for y in range(h):
        row_start[y] = n
        wrow = words[y]
        row = safe[y]
        start = -1  # the open run's first column, -1 when none
        for i in range(nw):
            v = wrow[i]
            if v == 0:
                if start >= 0:
                    x0s[n] = start
                    x1s[n] = 8 * i
                    n += 1
                    start = -1
                continue
            if v == ALL_SAFE:
                if start < 0:
                    start = 8 * i
                continue
            for x in range(8 * i, 8 * i + 8):
                if row[x] != 0:
                    if start < 0:
                        start = x
                elif start >= 0:
                    x0s[n] = start
                    x1s[n] = x
                    n += 1
                    start = -1
        if start >= 0:
            x0s[n] = start
            x1s[n] = w8
            n += 1
    row_start[h] = n
    parent = np.arange(n)
    for y in range(h - 1):
        # runs of rows y and y + 1 touch (8-connected) when their column spans overlap within one cell
        i = row_start[y]
        j = row_start[y + 1]
        ie = row_start[y + 1]
        je = row_start[y + 2]
        while i < ie and j < je:
            if x0s[i] <= x1s[j] and x0s[j] <= x1s[i]:
                _join(parent, i, j)
            if x1s[i] < x1s[j]:
                i += 1
            else:
                j += 1
    roots = np.empty(n, np.int64)
    for i in range(n):
        roots[i] = _root(parent, i)
    return row_start, x0s[:n], x1s[:n], roots


@njit(cache=True)
def run_at(row_start, run_x0, run_x1, x, y):
    """Index of the run holding cell (x, y) of the box (safe_run_regions), -1 when the cell is not safe.

    A binary search in the row's runs: for a few lookups. Walking many cells of a row, step
    through its runs alongside them instead (region_targets): a call like this one per cell
    measured ~35 ns, ten times the search it does."""
    found = -1
    if 0 <= y < row_start.shape[0] - 1:
        lo = row_start[y]
        hi = row_start[y + 1]
        while lo < hi:  # the first run ending after x
            mid = (lo + hi) // 2
            if run_x1[mid] <= x:
                lo = mid + 1
            else:
                hi = mid
        if lo < row_start[y + 1] and run_x0[lo] <= x:
            found = lo
    return found


@njit(cache=True)
def region_mask(row_start, run_x0, run_x1, run_root, root, w):
    """bool (h, w) of the box: the cells of the region with this root (safe_run_regions)."""
    h = row_start.shape[0] - 1
    out = np.zeros((h, w), np.bool_)
    for y in range(h):
        for i in range(row_start[y], row_start[y + 1]):
            if run_root[i] == root:
                out[y, run_x0[i]:run_x1[i]] = True
    return out
