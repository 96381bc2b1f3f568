"""Odometry kernels: the team report's equations 1-2 with gyrodometry, on plain scalars and arrays."""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True)
def wrap(a):
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@numba.njit(cache=True)
def odometry_step(x, y, theta, ds_left, ds_right, dtheta_gyro, wheel_base, threshold, rel_threshold,
                  use_gyro, only_when_moving):
    """One step: returns (x, y, theta, used_gyro). ds_* in m; dtheta_gyro in rad (NaN: no gyro).

    Eq. 1: dtheta = (ds_r - ds_l) / b, dd = (ds_r + ds_l) / 2. Gyrodometry replaces dtheta by
    the gyro's when |dtheta_gyro - dtheta| > threshold + rel_threshold * |dtheta_gyro|
    (and, if only_when_moving, a wheel turned). Eq. 2: dx = dd cos(theta + dtheta/2),
    dy = dd sin(theta + dtheta/2).
    """
    dtheta = (ds_right - ds_left) / wheel_base
    dd = 0.5 * (ds_right + ds_left)
    used = False
    moving = ds_left != 0.0 or ds_right != 0.0
    if (use_gyro and not math.isnan(dtheta_gyro) and (moving or not only_when_moving)
            and abs(dtheta_gyro - dtheta) > threshold + rel_threshold * abs(dtheta_gyro)):
        dtheta = dtheta_gyro
        used = True
    mid = theta + 0.5 * dtheta
    x += dd * math.cos(mid)
    y += dd * math.sin(mid)
    theta = wrap(theta + dtheta)
    return x, y, theta, used


@numba.njit(cache=True)
def integrate_odometry(ds_left, ds_right, dtheta_gyro, thresholds, rel_threshold, wheel_base, use_gyro,
                       only_when_moving, x0, y0, theta0):
    """Poses after each step, shape (n, 3), and how many steps used the gyro (thresholds: per step)."""
    n = ds_left.shape[0]
    out = np.empty((n, 3))
    x, y, theta = x0, y0, theta0
    n_gyro = 0
    for i in range(n):
        x, y, theta, used = odometry_step(x, y, theta, ds_left[i], ds_right[i], dtheta_gyro[i],
                                          wheel_base, thresholds[i], rel_threshold, use_gyro, only_when_moving)
        if used:
            n_gyro += 1
        out[i, 0] = x
        out[i, 1] = y
        out[i, 2] = theta
    return out, n_gyro
