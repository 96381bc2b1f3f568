"""Numba kernels for grid search: a binary heap on plain arrays, A*, a Dijkstra sweep, line of sight.

The search graph is the 8-connected grid of a flat, *padded* `step_cost` array: the
grid with a one-cell border of +inf, row length pw = width + 2, so neighbours need no
bounds checks (cell (x, y) is index (y + 1) * pw + x + 1). Moving into cell b costs
step_cost[b] for a straight step and step_cost[b] * diag_factor for a diagonal one;
+inf marks a forbidden cell. With h_scale <= min(step_cost) the octile heuristic
h_scale * (max + (diag - 1) * min) of |dx|, |dy| is admissible and consistent.
Ties in f go to the smaller h (the deeper node), which keeps open regions from being
flooded: the heap key is g + (1 + TIE_EPS) * h, a weighted A* whose result is within a
factor 1 + TIE_EPS (1e-12) of the optimum, far below any tolerance that matters.
Step costs are float32 (fewer cache lines: searches mostly run on cold caches); g and
heap keys are float64, so sums of float32 steps stay exact and equal-cost paths tie. Per-cell work arrays carry a generation stamp (2 gen = open, 2 gen + 1 = closed), so a
new search costs nothing per cell of the map.
"""

from __future__ import annotations

import numpy as np
from numba import njit

# neighbour offsets: 4 straight moves first, then 4 diagonals
DX = np.array([1, -1, 0, 0, 1, 1, -1, -1], dtype=np.int64)
DY = np.array([0, 0, 1, -1, 1, -1, 1, -1], dtype=np.int64)
TIE_EPS = 1e-12
MAX_GEN = 1 << 29  # stamps are int32: renew the arrays before 2 * gen + 1 overflows


def pad_grid(values: np.ndarray, fill: float = np.inf) -> np.ndarray:
    """Flat float32 copy of a (height, width) grid with a one-cell border of `fill`."""
    h, w = values.shape
    out = np.full((h + 2, w + 2), fill, np.float32)
    out[1:-1, 1:-1] = values
    return out.ravel()


@njit(cache=True)
def _sift_up(keys, items, pos, i):
    k = keys[i]
    it = items[i]
    while i > 0:
        p = (i - 1) >> 1
        kp = keys[p]
        if kp <= k:
            break
        keys[i] = kp
        items[i] = items[p]
        pos[items[i]] = i
        i = p
    keys[i] = k
    items[i] = it
    pos[it] = i


@njit(cache=True)
def _sift_down(keys, items, pos, i, size):
    k = keys[i]
    it = items[i]
    while True:
        c = 2 * i + 1
        if c >= size:
            break
        r = c + 1
        if r < size and keys[r] < keys[c]:
            c = r
        kc = keys[c]
        if k <= kc:
            break
        keys[i] = kc
        items[i] = items[c]
        pos[items[i]] = i
        i = c
    keys[i] = k
    items[i] = it
    pos[it] = i


@njit(cache=True)
def _octile(dx, dy, diag_factor):
    if dx < 0:
        dx = -dx
    if dy < 0:
        dy = -dy
    if dx > dy:
        return dx + (diag_factor - 1.0) * dy
    return dy + (diag_factor - 1.0) * dx


@njit(cache=True, inline="always")
def _heuristic(cell, gx, gy, pw, diag_factor, h_scale, lm_dist, lm_active, lm_goal):
    """max(octile lower bound, the active landmarks' bounds d(L, goal) - d(L, cell)): each consistent, so the
    max is (a landmark that cannot reach the goal has lm_goal -inf and bounds nothing)."""
    cy = cell // pw
    h = h_scale * _octile(cell - cy * pw - gx, cy - gy, diag_factor)
    for j in range(lm_active.shape[0]):
        v = lm_goal[j] - lm_dist[lm_active[j], cell]
        if v > h:
            h = v
    return h


@njit(cache=True)
def _search(step_cost, pw, start, goal, diag_factor, h_scale, g, parent, pos, stamp, gen, keys, items,
            lm_dist, lm_active, lm_goal):
    """A* (goal >= 0) or a full Dijkstra sweep (goal < 0, h = 0) on the padded grid; returns (goal cost, pops).

    lm_dist (K, n): landmark distances d(L, cell); lm_active (A,): the rows used, lm_goal (A,) their
    d(L, goal) (-inf: a landmark that cannot reach the goal); A = 0 for the octile heuristic alone."""
    off = np.empty(8, np.int64)
    for k in range(8):
        off[k] = DY[k] * pw + DX[k]
    hw = 1.0 + TIE_EPS
    if goal < 0:
        hw = 0.0
        gx = 0
        gy = 0
    else:
        gx = goal % pw
        gy = goal // pw
    open_mark = 2 * gen
    closed_mark = open_mark + 1
    stamp[start] = open_mark
    g[start] = 0.0
    parent[start] = -1
    keys[0] = hw * _heuristic(start, gx, gy, pw, diag_factor, h_scale, lm_dist, lm_active, lm_goal)
    items[0] = start
    pos[start] = 0
    size = 1
    pops = 0
    while size > 0:
        cur = items[0]
        size -= 1
        if size > 0:
            keys[0] = keys[size]
            items[0] = items[size]
            pos[items[0]] = 0
            _sift_down(keys, items, pos, 0, size)
        stamp[cur] = closed_mark
        pops += 1
        if cur == goal:
            return g[cur], pops
        gc = g[cur]
        for k in range(8):
            nb = cur + off[k]
            c = step_cost[nb]
            if not c < np.inf:
                continue
            s = stamp[nb]
            if s == closed_mark:
                continue
            if k >= 4:
                c *= diag_factor
            ng = gc + c
            if s != open_mark:
                stamp[nb] = open_mark
                g[nb] = ng
                parent[nb] = cur
                keys[size] = ng + hw * _heuristic(nb, gx, gy, pw, diag_factor, h_scale, lm_dist, lm_active, lm_goal)
                items[size] = nb
                pos[nb] = size
                size += 1
                _sift_up(keys, items, pos, size - 1)
            elif ng < g[nb]:
                p = pos[nb]
                keys[p] += ng - g[nb]
                g[nb] = ng
                parent[nb] = cur
                _sift_up(keys, items, pos, p)
    if goal < 0:
        return 0.0, pops
    return np.inf, pops


@njit(cache=True)
def astar(step_cost, pw, start, goal, diag_factor, h_scale, g, parent, pos, stamp, gen, keys, items):
    """A* from padded index `start` to `goal`: (cost, expansions); cost +inf when unreachable.

    g (float64), parent, pos, stamp (int32), keys (float64), items (int32) are work
    arrays of the padded size; g and parent are valid where stamp >= 2 * gen.
    """
    no_landmarks = np.empty((0, 1), np.float64)
    none = np.empty(0, np.int64)
    return _search(step_cost, pw, start, goal, diag_factor, h_scale, g, parent, pos, stamp, gen, keys, items,
                   no_landmarks, none, np.empty(0, np.float64))


@njit(cache=True)
def astar_landmarks(step_cost, pw, start, goal, diag_factor, h_scale, lm_dist, lm_active, lm_goal, g, parent, pos,
                    stamp, gen, keys, items):
    """astar() guided by landmarks (ALT): h = max(octile, max_L d(L, goal) - d(L, cell)), still consistent
    (d(L, .) are exact costs from L under the same step costs), so the cost is the same optimum.
    lm_dist (K, n) float64 from landmark_row(); lm_active (A,) int64 the rows to use; lm_goal (A,) their
    values at the goal, -inf where not finite."""
    return _search(step_cost, pw, start, goal, diag_factor, h_scale, g, parent, pos, stamp, gen, keys, items,
                   lm_dist, lm_active, lm_goal)


@njit(cache=True)
def landmark_row(g, stamp, gen, lm_dist, j, nearest):
    """Store a sweep's costs as landmark j's row (+inf where the sweep did not reach), lower `nearest` (each
    cell's cost from its nearest landmark so far) and return the reached cell farthest from every landmark:
    the next landmark (farthest-point placement), or -1 when none is reached beyond the landmarks."""
    closed_mark = 2 * gen + 1
    best = -1
    best_d = 0.0
    for i in range(g.shape[0]):
        if stamp[i] == closed_mark:
            d = g[i]
            lm_dist[j, i] = d
            if d < nearest[i]:
                nearest[i] = d
            if nearest[i] > best_d:
                best_d = nearest[i]
                best = i
        else:
            lm_dist[j, i] = np.inf
    return best


@njit(cache=True)
def dijkstra(step_cost, pw, start, diag_factor, g, parent, pos, stamp, gen, keys, items):
    """Costs from `start` to every reachable cell: g where stamp == 2 * gen + 1 (closed), else unreachable."""
    _, settled = _search(step_cost, pw, start, -1, diag_factor, 0.0, g, parent, pos, stamp, gen, keys, items,
                         np.empty((0, 1), np.float64), np.empty(0, np.int64), np.empty(0, np.float64))
    return settled


@njit(cache=True)
def swept_costs(g, stamp, gen, pw, width, height):
    """(height, width) float64 costs of a Dijkstra sweep (+inf where not reached), unpadded."""
    out = np.full((height, width), np.inf)
    closed_mark = 2 * gen + 1
    for y in range(height):
        row = (y + 1) * pw + 1
        for x in range(width):
            if stamp[row + x] == closed_mark:
                out[y, x] = g[row + x]
    return out


@njit(cache=True)
def trace_back(parent, goal, pw):
    """(n, 2) int64 unpadded cells (x, y) from the root of the parent tree to padded index `goal`."""
    n = 0
    c = goal
    while c >= 0:
        n += 1
        c = parent[c]
    out = np.empty((n, 2), dtype=np.int64)
    c = goal
    for i in range(n - 1, -1, -1):
        out[i, 0] = c % pw - 1
        out[i, 1] = c // pw - 1
        c = parent[c]
    return out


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


@njit(cache=True)
def dijkstra_buckets(step_cost, pw, start, diag_factor, delta, nbuckets, g, parent, nxt, prv, stamp, gen):
    """Exact Dijkstra sweep with a bucket queue (Dinitz): bucket width `delta` <= the cheapest step.

    A cell in the bucket being emptied cannot be improved by another cell of the same
    bucket (that would add at least delta), so each bucket's cells are final in any
    order: O(1) per queue operation instead of a heap's O(log n). Cells live in
    doubly-linked lists (nxt/prv) so an improvement moves a cell between buckets.
    `nbuckets` must be a power of two above (max step cost * diag_factor) / delta + 1
    (a mask, not a division, picks the bucket). Results as dijkstra().
    """
    off = np.empty(8, np.int64)
    for k in range(8):
        off[k] = DY[k] * pw + DX[k]
    head = np.full(nbuckets, -1, np.int64)
    mask = nbuckets - 1
    inv = 1.0 / delta
    open_mark = 2 * gen
    closed_mark = open_mark + 1
    stamp[start] = open_mark
    g[start] = 0.0
    parent[start] = -1
    nxt[start] = -1
    prv[start] = -1
    head[0] = start
    queued = 1
    settled = 0
    k = 0
    while queued > 0:
        b = k & mask
        while head[b] >= 0:
            cur = head[b]
            nh = nxt[cur]
            head[b] = nh
            if nh >= 0:
                prv[nh] = -1
            stamp[cur] = closed_mark
            queued -= 1
            settled += 1
            gc = g[cur]
            for q in range(8):
                nb = cur + off[q]
                s = stamp[nb]
                if s == closed_mark:
                    continue
                c = step_cost[nb]
                if not c < np.inf:
                    continue
                if q >= 4:
                    c *= diag_factor
                ng = gc + c
                if s == open_mark:
                    if ng >= g[nb]:
                        continue
                    # unlink from its current bucket
                    p = prv[nb]
                    n2 = nxt[nb]
                    if p >= 0:
                        nxt[p] = n2
                    else:
                        head[np.int64(g[nb] * inv) & mask] = n2
                    if n2 >= 0:
                        prv[n2] = p
                else:
                    stamp[nb] = open_mark
                    queued += 1
                g[nb] = ng
                parent[nb] = cur
                nbk = np.int64(g[nb] * inv) & mask  # from the stored value, as the unlink above
                h0 = head[nbk]
                nxt[nb] = h0
                prv[nb] = -1
                if h0 >= 0:
                    prv[h0] = nb
                head[nbk] = nb
        k += 1
    return settled


@njit(cache=True)
def cost_grid(dist, safe_threshold, radius, max_cost_distance, weight, exponent, meters_per_cell):
    """Padded flat step costs (meters x cost per meter; +inf forbidden or border) from (height, width) distances.

    Cost per meter: 1 + weight * ((max - d) / (max - radius)) ** exponent where d < max; +inf where d <= safe_threshold.
    """
    h, w = dist.shape
    pw = w + 2
    out = np.full((h + 2) * pw, np.inf, np.float32)
    for y in range(h):
        row = (y + 1) * pw + 1
        for x in range(w):
            out[row + x] = step_cost(dist[y, x], safe_threshold, radius, max_cost_distance, weight, exponent,
                                     meters_per_cell)
    return out


@njit(cache=True)
def step_cost(d, safe_threshold, radius, max_cost_distance, weight, exponent, meters_per_cell):
    """The cost of a straight step into a cell at obstacle distance d (meters): +inf when d <= safe_threshold,
    else meters_per_cell x (1 + weight * ((max - d) / (max - radius)) ** exponent where d < max)."""
    if d <= safe_threshold:
        return np.inf
    c = 1.0
    span = max_cost_distance - radius
    if d < max_cost_distance and span > 0.0 and weight > 0.0:
        frac = (max_cost_distance - d) / span
        if frac > 1.0:
            frac = 1.0
        c += weight * (frac if exponent == 1.0 else frac ** exponent)
    return c * meters_per_cell


@njit(cache=True)
def sweep_target_costs(step_cost, pw, start, diag_factor, delta, nbuckets, targets, g, closed, touched, stack,
                       counts, cap):
    """Costs only (no parent tree): sweep_targets()'s search for a sweep whose paths are not traced back
    (the frontier ranking's coarse sweep). Same costs; about 14 % faster (measured on the 9 m bench map).

    Buckets are stacks in `stack` (int32, nbuckets x cap; `counts` int64 (nbuckets,), zeros, left so),
    with lazy deletion: an improved cell is pushed again and its stale entry skipped when popped
    (closed), so no links to keep; the 8 moves are written out with unsigned offsets. Returns (cells
    settled, cells touched, targets settled), or (-1, cells touched, 0) when a bucket would overflow
    `cap` (grow it and sweep again; g, closed and touched then need reset_sweep()).
    """
    umask = np.uint64(nbuckets - 1)
    ucap = np.uint64(cap)
    upw = np.uint64(pw)
    one = np.uint64(1)
    inv = 1.0 / delta
    n_targets = targets.shape[0]
    us = np.uint64(start)
    g[us] = 0.0
    stack[0] = start
    counts[0] = 1
    touched[0] = start
    n_touched = 1
    queued = 1
    settled = 0
    t = 0
    k = 0
    overflow = False
    while queued > 0 and not overflow:
        b = np.uint64(k) & umask
        base = b * ucap
        while counts[b] > 0:
            counts[b] -= 1
            queued -= 1
            cur = np.uint64(stack[base + np.uint64(counts[b])])
            if closed[cur]:
                continue  # a stale entry: the cell was improved and settled from a later push
            closed[cur] = 1
            settled += 1
            gc = g[cur]
            for q in range(8):  # DX/DY order
                if q == 0:
                    nb = cur + one
                elif q == 1:
                    nb = cur - one
                elif q == 2:
                    nb = cur + upw
                elif q == 3:
                    nb = cur - upw
                elif q == 4:
                    nb = cur + upw + one
                elif q == 5:
                    nb = cur - upw + one
                elif q == 6:
                    nb = cur + upw - one
                else:
                    nb = cur - upw - one
                c = np.float64(step_cost[nb])
                if q >= 4:
                    c *= diag_factor
                ng = gc + c
                old = g[nb]
                if ng < old:  # +inf cost (forbidden, border) and settled cells never pass
                    nbk = np.uint64(ng * inv) & umask
                    if np.uint64(counts[nbk]) >= ucap:
                        overflow = True
                        break
                    if old == np.inf:
                        touched[n_touched] = nb
                        n_touched += 1
                    g[nb] = ng
                    stack[nbk * ucap + np.uint64(counts[nbk])] = nb
                    counts[nbk] += 1
                    queued += 1
            if overflow:
                break
        if overflow:
            break
        while t < n_targets and closed[targets[t]]:
            t += 1
        if t == n_targets:
            break
        k += 1
    for i in range(nbuckets):
        counts[i] = 0
    if overflow:
        return -1, n_touched, 0
    return settled, n_touched, t


@njit(cache=True)
def reset_sweep(g, closed, touched, n_touched):
    """Undo a sweep_targets() run: g back to +inf and closed to 0 on the cells it touched (cheaper than a refill)."""
    for i in range(n_touched):
        c = touched[i]
        g[c] = np.inf
        closed[c] = 0


@njit(cache=True)
def sweep_targets(step_cost, pw, start, diag_factor, delta, nbuckets, targets, g, parent, closed, touched,
                  head, nxt, prv, via, relax_q, relax_n):
    """dijkstra_buckets() that stops once every cell of `targets` (padded indices) is settled.

    The same search (bucket width `delta` <= the cheapest step, each bucket a stack in the
    doubly-linked lists nxt/prv, neighbours in DX/DY order, the first of equal costs kept), so
    every settled cell gets the same cost and parent; but +inf in g marks an unvisited cell
    (no generation stamps), so one comparison `ng < g[nb]` rejects forbidden, settled and
    not-improved neighbours alike, and the closed flag is read only for an improvement.
    g (float64, +inf) and closed (uint8, 0) must come clean: reset_sweep() undoes a sweep from
    the `touched` list (int32, the cells whose g became finite). head (int64, nbuckets) must be
    -1 and is left so. Targets are checked after each bucket, so a few more cells may settle.
    Returns (cells settled, cells touched, targets settled): all targets settled, or the sweep
    ran to the end (every reachable cell settled) when the last is below len(targets).

    A settled cell relaxes only the moves relax_q[via[cell], :relax_n[via[cell]]] (int64 (9, 8),
    in DX/DY order), via[cell] (uint8, written with parent; 8 at the start) being the move that
    reached it: relax_tables() leaves out the neighbours its parent reaches strictly cheaper
    directly, whose relaxation could not improve them. Same costs, parents and order as all 8.
    """
    # indices that are known >= 0 are cast to uint64: numba then skips its negative-index wraparound step,
    # ~10 % of the sweep (measured on the 9 m bench map)
    off = np.empty(8, np.int64)
    for k in range(8):
        off[k] = DY[k] * pw + DX[k]
    umask = np.uint64(nbuckets - 1)
    inv = 1.0 / delta
    n_targets = targets.shape[0]
    g[start] = 0.0
    parent[start] = -1
    via[start] = 8
    touched[0] = start
    n_touched = 1
    nxt[start] = -1
    prv[start] = -1
    head[0] = start
    queued = 1
    settled = 0
    t = 0
    k = 0
    while queued > 0:
        b = np.uint64(k) & umask
        while head[b] >= 0:
            cur = np.uint64(head[b])
            nh = nxt[cur]
            head[b] = nh
            if nh >= 0:
                prv[np.uint64(nh)] = -1
            closed[cur] = 1
            queued -= 1
            settled += 1
            gc = g[cur]
            vc = np.uint64(via[cur])
            for j in range(relax_n[vc]):
                q = relax_q[vc, j]
                nb = np.uint64(np.int64(cur) + off[q])
                c = np.float64(step_cost[nb])
                if q >= 4:
                    c *= diag_factor
                ng = gc + c
                gn = g[nb]
                if not ng < gn:
                    continue
                if closed[nb]:
                    continue
                via[nb] = q
                if gn == np.inf:
                    touched[n_touched] = nb
                    n_touched += 1
                    queued += 1
                else:
                    p = prv[nb]
                    n2 = nxt[nb]
                    if p >= 0:
                        nxt[np.uint64(p)] = n2
                    else:
                        head[np.uint64(gn * inv) & umask] = n2
                    if n2 >= 0:
                        prv[np.uint64(n2)] = p
                g[nb] = ng
                parent[nb] = cur
                nbk = np.uint64(ng * inv) & umask
                h0 = head[nbk]
                nxt[nb] = h0
                prv[nb] = -1
                if h0 >= 0:
                    prv[np.uint64(h0)] = nb
                head[nbk] = nb
        while t < n_targets and closed[targets[t]]:
            t += 1
        if t == n_targets:
            break
        k += 1
    for b in range(nbuckets):
        head[b] = -1
    return settled, n_touched, t


def relax_tables(max_cost_ratio: float, diag_factor: float) -> tuple[np.ndarray, np.ndarray]:
    """(relax_q int64 (9, 8), relax_n int64 (9,)): per move that reached a cell (8: the start), the moves
    sweep_targets() relaxes from it, in DX/DY order.

    A cell c reached from parent p by move d skips neighbour v = c + e when v is p or next to p
    and going p -> v directly costs strictly less than p -> c -> v for any step costs whose
    ratio (dearest / cheapest) is at most max_cost_ratio: p (settled before c, so already
    relaxed v, or skipped it for the same reason further up the tree) has then given v a
    lower cost, and the relaxation from c cannot improve it. Moving into a cell costs
    step * 1 (straight) or step * diag_factor (diagonal); with the planner's costs (ratio
    1 + obstacle weight <= 2) a straight-reached cell relaxes 3 moves, a diagonal-reached one 5.
    """
    def factor(dx, dy):
        return diag_factor if dx and dy else 1.0

    relax_q = np.zeros((9, 8), np.int64)
    relax_n = np.zeros(9, np.int64)
    for d in range(9):
        n = 0
        for e in range(8):
            skip = False
            if d < 8:
                rx, ry = int(DX[d] + DX[e]), int(DY[d] + DY[e])  # v - p
                if max(abs(rx), abs(ry)) <= 1:
                    if rx == 0 and ry == 0:
                        skip = True  # the parent itself: settled
                    else:
                        # direct: f_pv * s_v; via c: f_d * s_c + f_e * s_v, s_v <= max_cost_ratio * s_c
                        extra = factor(rx, ry) - factor(DX[e], DY[e])
                        skip = extra <= 0 or extra * max_cost_ratio < factor(DX[d], DY[d]) * (1 - 1e-9)
            if not skip:
                relax_q[d, n] = e
                n += 1
        relax_n[d] = n
    return relax_q, relax_n
