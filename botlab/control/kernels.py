"""Hot path geometry for the controllers, on plain arrays: closest point, lookahead point, cross-track.

A path is a polyline (xs, ys) with cumulative arc length `cum` (cum[0] = 0).
Segment i runs from vertex i to vertex i+1, and a point on it is (i, t) with t in [0, 1].
Searches go forward from the progress already made, so a path that crosses itself
(the drive square, driven four times) is followed loop by loop.
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True)
def _project(ax, ay, bx, by, px, py):
    """Parameter t in [0, 1] of the point of segment a-b closest to p, and its squared distance."""
    dx = bx - ax
    dy = by - ay
    den = dx * dx + dy * dy
    t = 0.0
    if den > 0.0:
        t = ((px - ax) * dx + (py - ay) * dy) / den
        if t < 0.0:
            t = 0.0
        elif t > 1.0:
            t = 1.0
    qx = ax + t * dx - px
    qy = ay + t * dy - py
    return t, qx * qx + qy * qy


@numba.njit(cache=True)
def closest_point(xs, ys, cum, px, py, seg_start, t_start, window):
    """Closest point (seg, t, distance) to p on the path from (seg_start, t_start) over `window` m of arc length.

    Segments are searched while their start lies within the window; the point never
    moves backwards past (seg_start, t_start). A one-vertex path returns (0, 0, |p - v0|).
    """
    n = xs.shape[0]
    if n < 2:
        return 0, 0.0, math.hypot(xs[0] - px, ys[0] - py)
    s0 = cum[seg_start] + t_start * (cum[seg_start + 1] - cum[seg_start])
    best_seg = seg_start
    best_t = t_start
    best_d2 = np.inf
    i = seg_start
    while i < n - 1:
        if i > seg_start and cum[i] > s0 + window:
            break
        t, d2 = _project(xs[i], ys[i], xs[i + 1], ys[i + 1], px, py)
        if i == seg_start and t < t_start:
            t = t_start
            qx = xs[i] + t * (xs[i + 1] - xs[i]) - px
            qy = ys[i] + t * (ys[i + 1] - ys[i]) - py
            d2 = qx * qx + qy * qy
        if d2 < best_d2:
            best_d2 = d2
            best_seg = i
            best_t = t
        i += 1
    return best_seg, best_t, math.sqrt(best_d2)


@numba.njit(cache=True)
def lookahead_point(xs, ys, seg, t, px, py, lookahead):
    """First point along the path after (seg, t) at distance `lookahead` from p: (x, y, seg, t, found).

    When the point (seg, t) is already `lookahead` or farther from p it is returned
    itself; when the whole rest of the path is nearer than `lookahead` the last
    vertex is returned with found = False.
    """
    n = xs.shape[0]
    if n < 2:
        return xs[0], ys[0], 0, 0.0, False
    ax = xs[seg] + t * (xs[seg + 1] - xs[seg])
    ay = ys[seg] + t * (ys[seg + 1] - ys[seg])
    r2 = lookahead * lookahead
    if (ax - px) ** 2 + (ay - py) ** 2 >= r2:
        return ax, ay, seg, t, True
    i = seg
    while i < n - 1:
        bx = xs[i + 1]
        by = ys[i + 1]
        if (bx - px) ** 2 + (by - py) ** 2 >= r2:
            # |a - p| < L <= |b - p|: the circle crosses a-b once; take the root in (0, 1].
            dx = bx - ax
            dy = by - ay
            fx = ax - px
            fy = ay - py
            qa = dx * dx + dy * dy
            qb = 2.0 * (fx * dx + fy * dy)
            qc = fx * fx + fy * fy - r2
            u = (-qb + math.sqrt(max(qb * qb - 4.0 * qa * qc, 0.0))) / (2.0 * qa)
            if u > 1.0:
                u = 1.0
            x = ax + u * dx
            y = ay + u * dy
            # express the point as (i, t) on the original segment i
            sx = xs[i + 1] - xs[i]
            sy = ys[i + 1] - ys[i]
            den = sx * sx + sy * sy
            ti = 1.0 if den == 0.0 else ((x - xs[i]) * sx + (y - ys[i]) * sy) / den
            return x, y, i, min(max(ti, 0.0), 1.0), True
        ax = bx
        ay = by
        i += 1
    return xs[n - 1], ys[n - 1], n - 2, 1.0, False


@numba.njit(cache=True)
def distances_to_polyline(xs, ys, qx, qy):
    """Distance from each point (qx[k], qy[k]) to the nearest point of the whole polyline."""
    m = qx.shape[0]
    n = xs.shape[0]
    out = np.empty(m)
    for k in range(m):
        best = np.inf
        if n == 1:
            best = (xs[0] - qx[k]) ** 2 + (ys[0] - qy[k]) ** 2
        for i in range(n - 1):
            _t, d2 = _project(xs[i], ys[i], xs[i + 1], ys[i + 1], qx[k], qy[k])
            if d2 < best:
                best = d2
        out[k] = math.sqrt(best)
    return out


def warm_up() -> None:
    """Compile (or load from cache) every kernel now, so the first path is not delayed by the JIT."""
    xs = np.array([0.0, 1.0])
    ys = np.array([0.0, 0.0])
    cum = np.array([0.0, 1.0])
    closest_point(xs, ys, cum, 0.5, 0.1, 0, 0.0, 1.0)
    lookahead_point(xs, ys, 0, 0.0, 0.5, 0.1, 0.2)
