"""Numba kernels of the likelihood-field sensor model: score every particle over a scan's rays."""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True, parallel=True, fastmath=True)
def score_particles(px, py, ptheta, ex, ey, table, ox, oy, inv_res, floor_ll, out):
    """out[i] = sum over rays j of table[cell of particle i (+) (ex[j], ey[j])].

    (ex, ey) are the ray end points in the frame of the scan-time robot pose; end points
    off the grid score floor_ll (the likelihood of an outlier ray). Parallel over particles.
    """
    height, width = table.shape
    n = px.size
    m = ex.size
    for i in numba.prange(n):
        c = math.cos(ptheta[i])
        s = math.sin(ptheta[i])
        bx = (px[i] - ox) * inv_res
        by = (py[i] - oy) * inv_res
        cr = c * inv_res
        sr = s * inv_res
        acc = 0.0
        for j in range(m):
            fx = bx + cr * ex[j] - sr * ey[j]
            fy = by + sr * ex[j] + cr * ey[j]
            if fx >= 0.0 and fy >= 0.0 and fx < width and fy < height:
                acc += table[int(fy), int(fx)]
            else:
                acc += floor_ll
        out[i] = acc


@numba.njit(cache=True, parallel=True, fastmath=True)
def score_particles_bilinear(px, py, ptheta, ex, ey, table, ox, oy, inv_res, floor_ll, out):
    """As score_particles, with the table bilinearly interpolated between cell centres."""
    height, width = table.shape
    n = px.size
    m = ex.size
    for i in numba.prange(n):
        c = math.cos(ptheta[i])
        s = math.sin(ptheta[i])
        bx = (px[i] - ox) * inv_res - 0.5
        by = (py[i] - oy) * inv_res - 0.5
        cr = c * inv_res
        sr = s * inv_res
        acc = 0.0
        for j in range(m):
            fx = bx + cr * ex[j] - sr * ey[j]
            fy = by + sr * ex[j] + cr * ey[j]
            if fx >= 0.0 and fy >= 0.0 and fx < width - 1 and fy < height - 1:
                ix = int(fx)
                iy = int(fy)
                ax = fx - ix
                ay = fy - iy
                v0 = table[iy, ix] * (1.0 - ax) + table[iy, ix + 1] * ax
                v1 = table[iy + 1, ix] * (1.0 - ax) + table[iy + 1, ix + 1] * ax
                acc += v0 * (1.0 - ay) + v1 * ay
            else:
                acc += floor_ll
        out[i] = acc
