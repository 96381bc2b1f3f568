"""Numba kernels of the likelihood-field sensor model: score every particle over a scan's rays.

Each kernel exists twice: parallel over particles (prange) for large counts, and serial for
small ones, where waking threads on a busy 2-core machine costs more than the work. The
two are the same loop; they are spelled out separately so numba's cache keeps them apart.
"""

from __future__ import annotations

import math

import numba


@numba.njit(cache=True, inline="always", fastmath=True)
def _nearest(px, py, ptheta, ex, ey, table, ox, oy, inv_res, floor_ll):
    height, width = table.shape
    c = math.cos(ptheta)
    s = math.sin(ptheta)
    bx = (px - ox) * inv_res
    by = (py - oy) * inv_res
    cr = c * inv_res
    sr = s * inv_res
    acc = 0.0
    for j in range(ex.size):
        fx = bx + cr * ex[j] - sr * ey[j]
        fy = by + sr * ex[j] + cr * ey[j]
        if fx >= 0.0 and fy >= 0.0 and fx < width and fy < height:
            acc += table[int(fy), int(fx)]
        else:
            acc += floor_ll
    return acc


@numba.njit(cache=True, inline="always", fastmath=True)
def _bilinear(px, py, ptheta, ex, ey, table, ox, oy, inv_res, floor_ll):
    height, width = table.shape
    c = math.cos(ptheta)
    s = math.sin(ptheta)
    bx = (px - ox) * inv_res - 0.5
    by = (py - oy) * inv_res - 0.5
    cr = c * inv_res
    sr = s * inv_res
    acc = 0.0
    for j in range(ex.size):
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
    return acc


@numba.njit(cache=True, parallel=True, fastmath=True)
def score_particles(px, py, ptheta, ex, ey, table, ox, oy, inv_res, floor_ll, out):
    """out[i] = sum over rays j of table[cell of particle i (+) (ex[j], ey[j])].

    (ex, ey) are the ray end points in the frame of the scan-time robot pose; end points
    off the grid score floor_ll (the likelihood of an outlier ray). Parallel over particles.
    """
    for i in numba.prange(px.size):
        out[i] = _nearest(px[i], py[i], ptheta[i], ex, ey, table, ox, oy, inv_res, floor_ll)


@numba.njit(cache=True, fastmath=True)
def score_particles_serial(px, py, ptheta, ex, ey, table, ox, oy, inv_res, floor_ll, out):
    """score_particles on one thread."""
    for i in range(px.size):
        out[i] = _nearest(px[i], py[i], ptheta[i], ex, ey, table, ox, oy, inv_res, floor_ll)


@numba.njit(cache=True, parallel=True, fastmath=True)
def score_particles_bilinear(px, py, ptheta, ex, ey, table, ox, oy, inv_res, floor_ll, out):
    """As score_particles, with the table bilinearly interpolated between cell centres."""
    for i in numba.prange(px.size):
        out[i] = _bilinear(px[i], py[i], ptheta[i], ex, ey, table, ox, oy, inv_res, floor_ll)


@numba.njit(cache=True, fastmath=True)
def score_particles_bilinear_serial(px, py, ptheta, ex, ey, table, ox, oy, inv_res, floor_ll, out):
    """score_particles_bilinear on one thread."""
    for i in range(px.size):
        out[i] = _bilinear(px[i], py[i], ptheta[i], ex, ey, table, ox, oy, inv_res, floor_ll)


@numba.njit(cache=True, inline="always", fastmath=True)
def _subcell(px, py, ptheta, ex, ey, nearest, pieces, ox, oy, inv_res, coef, clip2, floor_ll):
    height, width = nearest.shape
    c = math.cos(ptheta)
    s = math.sin(ptheta)
    bx = (px - ox) * inv_res
    by = (py - oy) * inv_res
    cr = c * inv_res
    sr = s * inv_res
    acc = 0.0
    for j in range(ex.size):
        fx = bx + cr * ex[j] - sr * ey[j]
        fy = by + sr * ex[j] + cr * ey[j]
        if fx >= 0.0 and fy >= 0.0 and fx < width and fy < height:
            k = nearest[int(fy), int(fx)]
            if k >= 0:
                dx = fx - pieces[k, 0]
                dy = fy - pieces[k, 1]
                tx = pieces[k, 2]
                ty = pieces[k, 3]
                along = dx * tx + dy * ty
                across = dy * tx - dx * ty
                beyond = abs(along) - pieces[k, 4]
                if beyond < 0.0:
                    beyond = 0.0
                d2 = across * across + beyond * beyond
                acc += coef * (d2 if d2 < clip2 else clip2)
            else:
                acc += floor_ll
        else:
            acc += floor_ll
    return acc


@numba.njit(cache=True, parallel=True, fastmath=True)
def score_particles_subcell(px, py, ptheta, ex, ey, nearest, pieces, ox, oy, inv_res, coef, clip2, floor_ll, out):
    """out[i] = sum over rays of coef * min(d^2, clip2), d (cells) from the ray's end point to the wall
    piece of the occupied cell nearest to the end point's cell.

    nearest[cy, cx] is the flat index of that occupied cell (-1: none within the clip distance:
    floor_ll). pieces[k] = (centre x, centre y, direction x, direction y, half-length) of cell k's
    piece in cell units (half-length 0: a point). Parallel over particles.
    """
    for i in numba.prange(px.size):
        out[i] = _subcell(px[i], py[i], ptheta[i], ex, ey, nearest, pieces, ox, oy, inv_res, coef, clip2, floor_ll)


@numba.njit(cache=True, fastmath=True)
def score_particles_subcell_serial(px, py, ptheta, ex, ey, nearest, pieces, ox, oy, inv_res, coef, clip2, floor_ll,
                                   out):
    """score_particles_subcell on one thread."""
    for i in range(px.size):
        out[i] = _subcell(px[i], py[i], ptheta[i], ex, ey, nearest, pieces, ox, oy, inv_res, coef, clip2, floor_ll)
