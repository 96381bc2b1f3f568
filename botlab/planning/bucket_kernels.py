"""Bucket-queue Dijkstra sweeps (Dinitz) on the padded step-cost grid: whole-map sweeps and target sweeps for frontiers."""

from __future__ import annotations

import numpy as np
from numba import njit

from botlab.planning.heap_kernels import DX, DY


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
