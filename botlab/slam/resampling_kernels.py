"""Numba kernels of the particle filter: low-variance resampling, and the action model's sampling."""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True)
def low_variance_indices(weights, u0):
    """Indices of a low-variance (systematic) resample of normalised `weights` with offset u0 in [0, 1).

    Particle i is drawn floor or ceil of n * w_i times: the expected count is exactly n * w_i.
    """
    n = weights.size
    out = np.empty(n, dtype=np.int64)
    step = 1.0 / n
    u = u0 * step
    c = weights[0]
    i = 0
    for m in range(n):
        target = u + m * step
        while target > c and i < n - 1:
            i += 1
            c += weights[i]
        out[m] = i
    return out


@numba.njit(cache=True)
def gather(src, idx, dst):
    for k in range(idx.size):
        dst[k] = src[idx[k]]


@numba.njit(cache=True, fastmath=True)
def apply_rtr(x, y, theta, noise, r1, tr, r2, r1_std, tr_std, r2_std):
    """Move particles in place by the rotate-translate-rotate motion, noise (3, n) standard normals."""
    for i in range(x.size):
        s_r1 = r1 + r1_std * noise[0, i]
        s_tr = tr + tr_std * noise[1, i]
        s_r2 = r2 + r2_std * noise[2, i]
        h = theta[i] + s_r1
        x[i] += s_tr * math.cos(h)
        y[i] += s_tr * math.sin(h)
        t = h + s_r2
        theta[i] = (t + math.pi) % (2.0 * math.pi) - math.pi
