"""Numba kernel of the sub-cell likelihood's wall pieces: accumulate hits, refit the touched cells' pieces.

Each cell keeps the count and the first and second moments of its hits (cell units, relative to
its corner). A cell's piece is fitted on the hits of its 3 x 3 neighbourhood: the principal axis
when they spread along a line (a wall), through the projection of the cell's own mean hit on it;
otherwise the cell's mean hit point (half-length 0). See botlab.slam.sensor_model.
"""

from __future__ import annotations

import math

import numba


@numba.njit(cache=True)
def _fit(c, w, h, n, sx, sy, sxx, syy, sxy, mean_x, mean_y, tan_x, tan_y, half, min_hits, ratio, half_len):
    cy = c // w
    cx = c - cy * w
    own = n[c]
    if own <= 0.0:
        return
    N = 0.0
    Sx = 0.0
    Sy = 0.0
    Sxx = 0.0
    Syy = 0.0
    Sxy = 0.0
    for dy in range(-1, 2):
        qy = cy + dy
        if qy < 0 or qy >= h:
            continue
        for dx in range(-1, 2):
            qx = cx + dx
            if qx < 0 or qx >= w:
                continue
            q = qy * w + qx
            m = n[q]
            if m <= 0.0:
                continue
            N += m
            Sx += sx[q] + dx * m
            Sy += sy[q] + dy * m
            Sxx += sxx[q] + 2.0 * dx * sx[q] + dx * dx * m
            Syy += syy[q] + 2.0 * dy * sy[q] + dy * dy * m
            Sxy += sxy[q] + dx * sy[q] + dy * sx[q] + dx * dy * m
    mx = Sx / N
    my = Sy / N
    cxx = Sxx / N - mx * mx
    cyy = Syy / N - my * my
    cxy = Sxy / N - mx * my
    mid = 0.5 * (cxx + cyy)
    rad = math.sqrt(max(0.25 * (cxx - cyy) ** 2 + cxy * cxy, 0.0))
    big = max(mid + rad, 0.0)
    small = max(mid - rad, 0.0)
    axis = 0.5 * math.atan2(2.0 * cxy, cxx - cyy)
    tx = math.cos(axis)
    ty = math.sin(axis)
    ox = sx[c] / own
    oy = sy[c] / own
    if N >= min_hits and small < ratio * big:
        along = (ox - mx) * tx + (oy - my) * ty
        mean_x[c] = cx + mx + along * tx
        mean_y[c] = cy + my + along * ty
        half[c] = half_len
    else:
        mean_x[c] = cx + ox
        mean_y[c] = cy + oy
        half[c] = 0.0
    tan_x[c] = tx
    tan_y[c] = ty


@numba.njit(cache=True)
def add_hits(fx, fy, w, h, n, sx, sy, sxx, syy, sxy, mean_x, mean_y, tan_x, tan_y, half, stamp, tick,
             min_hits, ratio, half_len):
    """Add hits at (fx, fy) (cell units, in the grid) and refit every cell within one of a hit.

    stamp (int64, per cell) marks the cells already refitted in this call (value tick).
    Returns the number of cells refitted.
    """
    for i in range(fx.size):
        ix = int(fx[i])
        iy = int(fy[i])
        c = iy * w + ix
        ux = fx[i] - ix
        uy = fy[i] - iy
        n[c] += 1.0
        sx[c] += ux
        sy[c] += uy
        sxx[c] += ux * ux
        syy[c] += uy * uy
        sxy[c] += ux * uy
    refitted = 0
    for i in range(fx.size):
        ix = int(fx[i])
        iy = int(fy[i])
        for dy in range(-1, 2):
            qy = iy + dy
            if qy < 0 or qy >= h:
                continue
            for dx in range(-1, 2):
                qx = ix + dx
                if qx < 0 or qx >= w:
                    continue
                q = qy * w + qx
                if stamp[q] == tick:
                    continue
                stamp[q] = tick
                _fit(q, w, h, n, sx, sy, sxx, syy, sxy, mean_x, mean_y, tan_x, tan_y, half, min_hits, ratio,
                     half_len)
                refitted += 1
    return refitted

