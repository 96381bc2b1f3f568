"""Numba kernels on wall segments: exact ray casting, point clearance, grid rasterisation.

Segments are an (n, 4) float64 array of x1, y1, x2, y2. Every kernel is exact
geometry (no marching), so a lidar range or a clearance is right to float precision.
The slow references these are tested against live in tests/test_sim_world.py.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True)
def _ray_segment_t(px, py, dx, dy, ax, ay, bx, by):
    """Distance t >= 0 along the unit ray p + t*d to segment a-b, or -1.0 when it misses."""
    ex = bx - ax
    ey = by - ay
    wx = ax - px
    wy = ay - py
    denom = dx * ey - dy * ex
    if denom != 0.0:
        t = (wx * ey - wy * ex) / denom
        u = (wx * dy - wy * dx) / denom
        if t >= 0.0 and u >= 0.0 and u <= 1.0:
            return t
        return -1.0
    # parallel: a hit only when collinear, then at the nearer end ahead (or 0 when inside)
    if wx * dy - wy * dx != 0.0:
        return -1.0
    ta = wx * dx + wy * dy
    tb = (bx - px) * dx + (by - py) * dy
    tmin = min(ta, tb)
    tmax = max(ta, tb)
    if tmax < 0.0:
        return -1.0
    return max(tmin, 0.0)


@numba.njit(cache=True)
def raycast(xs, ys, angles, max_range, segments, out):
    """out[i] = distance from (xs[i], ys[i]) along angles[i] to the first wall, capped at max_range."""
    n = angles.shape[0]
    m = segments.shape[0]
    for i in range(n):
        px = xs[i]
        py = ys[i]
        dx = np.cos(angles[i])
        dy = np.sin(angles[i])
        best = max_range
        for j in range(m):
            t = _ray_segment_t(px, py, dx, dy, segments[j, 0], segments[j, 1], segments[j, 2], segments[j, 3])
            if t >= 0.0 and t < best:
                best = t
        out[i] = best
    return out


@numba.njit(cache=True)
def _point_segment_distance(px, py, ax, ay, bx, by):
    ex = bx - ax
    ey = by - ay
    len2 = ex * ex + ey * ey
    if len2 > 0.0:
        u = ((px - ax) * ex + (py - ay) * ey) / len2
        u = min(1.0, max(0.0, u))
    else:
        u = 0.0
    qx = ax + u * ex - px
    qy = ay + u * ey - py
    return np.sqrt(qx * qx + qy * qy)


@numba.njit(cache=True)
def distance_to_segments(xs, ys, segments, out):
    """out[i] = Euclidean distance from (xs[i], ys[i]) to the nearest segment (inf when none)."""
    n = xs.shape[0]
    m = segments.shape[0]
    for i in range(n):
        best = np.inf
        for j in range(m):
            d = _point_segment_distance(xs[i], ys[i], segments[j, 0], segments[j, 1], segments[j, 2], segments[j, 3])
            if d < best:
                best = d
        out[i] = best
    return out


@numba.njit(cache=True)
def _clip_to_cell(ax, ay, bx, by, x0, y0, x1, y1):
    """True when segment a-b meets the half-open cell [x0, x1) x [y0, y1) (Liang-Barsky clip)."""
    dx = bx - ax
    dy = by - ay
    t0 = 0.0
    t1 = 1.0
    ps = (-dx, dx, -dy, dy)
    qs = (ax - x0, x1 - ax, ay - y0, y1 - ay)
    for k in range(4):
        p = ps[k]
        q = qs[k]
        if p == 0.0:
            if q < 0.0:
                return False
        else:
            r = q / p
            if p < 0.0:
                if r > t1:
                    return False
                if r > t0:
                    t0 = r
            else:
                if r < t0:
                    return False
                if r < t1:
                    t1 = r
    # what is left lies in the closed cell; drop it when it lies wholly on the open (upper) edges
    cx0 = ax + t0 * dx
    cx1 = ax + t1 * dx
    cy0 = ay + t0 * dy
    cy1 = ay + t1 * dy
    if cx0 >= x1 and cx1 >= x1:
        return False
    if cy0 >= y1 and cy1 >= y1:
        return False
    return True


@numba.njit(cache=True)
def rasterize_segments(segments, origin_x, origin_y, meters_per_cell, width, height, out, value):
    """Set out[cy, cx] = value for every cell a segment passes through (a 4-connected supercover)."""
    m = segments.shape[0]
    for j in range(m):
        # work in cell units so that cell (i, k) is exactly [i, i+1) x [k, k+1)
        ax = (segments[j, 0] - origin_x) / meters_per_cell
        ay = (segments[j, 1] - origin_y) / meters_per_cell
        bx = (segments[j, 2] - origin_x) / meters_per_cell
        by = (segments[j, 3] - origin_y) / meters_per_cell
        i0 = max(0, int(np.floor(min(ax, bx))))
        i1 = min(width - 1, int(np.floor(max(ax, bx))))
        k0 = max(0, int(np.floor(min(ay, by))))
        k1 = min(height - 1, int(np.floor(max(ay, by))))
        for k in range(k0, k1 + 1):
            for i in range(i0, i1 + 1):
                if _clip_to_cell(ax, ay, bx, by, float(i), float(k), float(i + 1), float(k + 1)):
                    out[k, i] = value
    return out
