"""Numba kernels for grid search: an indexed binary heap on plain arrays, A*, a Dijkstra sweep, line of sight.

The search graph is the 8-connected grid of a flat `step_cost` array (row-major,
index y * width + x): moving into cell b costs step_cost[b] for a straight step and
step_cost[b] * diag_factor for a diagonal one; +inf marks a forbidden cell. With
h_scale <= min(step_cost) the octile heuristic h_scale * (max + (diag - 1) * min)
of |dx|, |dy| is admissible and consistent, so the first time the goal is popped its
cost is optimal. Ties in f go to the smaller h (deeper node), which keeps open
regions from being flooded.
"""

from __future__ import annotations

import numpy as np
from numba import njit

# neighbour offsets: 4 straight moves first, then 4 diagonals
DX = np.array([1, -1, 0, 0, 1, 1, -1, -1], dtype=np.int64)
DY = np.array([0, 0, 1, -1, 1, -1, 1, -1], dtype=np.int64)

CLOSED = -2
UNSEEN = -1


@njit(cache=True)
def _sift_up(keys, ties, items, pos, i):
    k = keys[i]
    t = ties[i]
    it = items[i]
    while i > 0:
        p = (i - 1) >> 1
        kp = keys[p]
        if kp < k or (kp == k and ties[p] <= t):
            break
        keys[i] = kp
        ties[i] = ties[p]
        items[i] = items[p]
        pos[items[i]] = i
        i = p
    keys[i] = k
    ties[i] = t
    items[i] = it
    pos[it] = i


@njit(cache=True)
def _sift_down(keys, ties, items, pos, i, size):
    k = keys[i]
    t = ties[i]
    it = items[i]
    while True:
        c = 2 * i + 1
        if c >= size:
            break
        r = c + 1
        if r < size and (keys[r] < keys[c] or (keys[r] == keys[c] and ties[r] < ties[c])):
            c = r
        kc = keys[c]
        if k < kc or (k == kc and t <= ties[c]):
            break
        keys[i] = kc
        ties[i] = ties[c]
        items[i] = items[c]
        pos[items[i]] = i
        i = c
    keys[i] = k
    ties[i] = t
    items[i] = it
    pos[it] = i


@njit(cache=True)
def _pop(keys, ties, items, pos, size):
    """Remove the minimum; returns (item, new size). Marks the item CLOSED."""
    top = items[0]
    size -= 1
    if size > 0:
        keys[0] = keys[size]
        ties[0] = ties[size]
        items[0] = items[size]
        pos[items[0]] = 0
        _sift_down(keys, ties, items, pos, 0, size)
    pos[top] = CLOSED
    return top, size


@njit(cache=True)
def _octile(dx, dy, diag_factor):
    if dx < 0:
        dx = -dx
    if dy < 0:
        dy = -dy
    if dx > dy:
        return dx + (diag_factor - 1.0) * dy
    return dy + (diag_factor - 1.0) * dx


@njit(cache=True)
def astar(step_cost, width, height, start, goal, diag_factor, h_scale, g, parent, pos, stamp, gen,
          keys, ties, items):
    """A* from cell `start` to cell `goal`; fills g (cost so far) and parent. Returns (goal cost, expansions).

    g, parent, pos, keys, ties, items are work arrays of size width * height (any contents);
    a cell's g and pos are valid only where stamp == gen, so a new search with a new `gen`
    needs no O(cells) reset. The goal cost is +inf when the goal cannot be reached.
    """
    gx = goal % width
    gy = goal // width
    stamp[start] = gen
    g[start] = 0.0
    parent[start] = -1
    keys[0] = h_scale * _octile(start % width - gx, start // width - gy, diag_factor)
    ties[0] = keys[0]
    items[0] = start
    pos[start] = 0
    size = 1
    expanded = 0
    while size > 0:
        cur, size = _pop(keys, ties, items, pos, size)
        expanded += 1
        if cur == goal:
            return g[goal], expanded
        cx = cur % width
        cy = cur // width
        gc = g[cur]
        for k in range(8):
            nx = cx + DX[k]
            ny = cy + DY[k]
            if nx < 0 or ny < 0 or nx >= width or ny >= height:
                continue
            nb = ny * width + nx
            c = step_cost[nb]
            if not c < np.inf:
                continue
            if stamp[nb] != gen:
                stamp[nb] = gen
                g[nb] = np.inf
                pos[nb] = UNSEEN
            p = pos[nb]
            if p == CLOSED:
                continue
            if k >= 4:
                c *= diag_factor
            ng = gc + c
            if ng < g[nb]:
                g[nb] = ng
                parent[nb] = cur
                hh = h_scale * _octile(nx - gx, ny - gy, diag_factor)
                if p == UNSEEN:
                    keys[size] = ng + hh
                    ties[size] = hh
                    items[size] = nb
                    pos[nb] = size
                    size += 1
                    _sift_up(keys, ties, items, pos, size - 1)
                else:
                    keys[p] = ng + hh
                    _sift_up(keys, ties, items, pos, p)
    return np.inf, expanded


@njit(cache=True)
def dijkstra(step_cost, width, height, start, diag_factor, g, parent, pos, keys, ties, items):
    """Costs from `start` to every reachable cell (g, +inf elsewhere) and the parent tree; returns settled count."""
    n = width * height
    for i in range(n):
        g[i] = np.inf
        pos[i] = UNSEEN
        parent[i] = -1
    g[start] = 0.0
    keys[0] = 0.0
    ties[0] = 0.0
    items[0] = start
    pos[start] = 0
    size = 1
    settled = 0
    while size > 0:
        cur, size = _pop(keys, ties, items, pos, size)
        settled += 1
        cx = cur % width
        cy = cur // width
        gc = g[cur]
        for k in range(8):
            nx = cx + DX[k]
            ny = cy + DY[k]
            if nx < 0 or ny < 0 or nx >= width or ny >= height:
                continue
            nb = ny * width + nx
            p = pos[nb]
            if p == CLOSED:
                continue
            c = step_cost[nb]
            if not c < np.inf:
                continue
            if k >= 4:
                c *= diag_factor
            ng = gc + c
            if ng < g[nb]:
                g[nb] = ng
                parent[nb] = cur
                if p == UNSEEN:
                    keys[size] = ng
                    ties[size] = 0.0
                    items[size] = nb
                    pos[nb] = size
                    size += 1
                    _sift_up(keys, ties, items, pos, size - 1)
                else:
                    keys[p] = ng
                    _sift_up(keys, ties, items, pos, p)
    return settled


@njit(cache=True)
def trace_back(parent, goal):
    """Cell indices from the root of the parent tree to `goal`."""
    n = 0
    c = goal
    while c >= 0:
        n += 1
        c = parent[c]
    out = np.empty(n, dtype=np.int64)
    c = goal
    for i in range(n - 1, -1, -1):
        out[i] = c
        c = parent[c]
    return out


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
        # compare (0.5 + ix) / nx with (0.5 + iy) / ny without division
        lhs = (1 + 2 * ix) * ny
        rhs = (1 + 2 * iy) * nx
        if lhs == rhs:
            # passes exactly through a corner: a diagonal step, as the 8-connected search takes it
            x += sx
            y += sy
            ix += 1
            iy += 1
        elif lhs < rhs:
            x += sx
            ix += 1
        else:
            y += sy
            iy += 1
        d = dist[y * width + x]
        if d < best:
            best = d
    return best


@njit(cache=True)
def prune_path(cells_x, cells_y, dist, width, radius, tolerance, cap, min_spacing_cells):
    """Indices of the way-points kept by line-of-sight shortcuts along a cell path.

    From each kept way-point the path is followed as far as a straight segment stays
    safe (every touched cell farther than `radius` from obstacles) and no closer to
    obstacles than the stretch of path it replaces minus `tolerance` (clearances above
    `cap` count as cap, so a shortcut may give up clearance beyond `cap`). The first and last cells are always kept.
    A second pass drops way-points closer than `min_spacing_cells` to a neighbour
    whenever the segment that replaces them is still safe.
    """
    n = cells_x.shape[0]
    keep = np.empty(n, dtype=np.int64)
    m = 0
    keep[m] = 0
    m += 1
    i = 0
    while i < n - 1:
        j = i + 1
        sub_min = min(dist[cells_y[i] * width + cells_x[i]], cap)
        d = dist[cells_y[j] * width + cells_x[j]]
        sub_min = min(sub_min, d)
        while j + 1 < n:
            d = min(dist[cells_y[j + 1] * width + cells_x[j + 1]], cap)
            need = min(sub_min, d) - tolerance
            lm = line_min_distance(dist, width, cells_x[i], cells_y[i], cells_x[j + 1], cells_y[j + 1])
            if lm <= radius or lm < need:
                break
            sub_min = min(sub_min, d)
            j += 1
        keep[m] = j
        m += 1
        i = j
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
