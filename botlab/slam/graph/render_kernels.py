"""Map rendering kernel: many nodes' scans traced into one occupancy grid at their (optimised) poses."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from botlab.slam.mapping_kernels import update_map


@njit(cache=True)
def render_nodes(cells, ox, oy, inv_res, poses, nodes, mx, my, myaw, px, py, starts, counts, hit_odds, miss_odds):
    """Trace node k's rays (lidar-frame end points px/py[starts[k]:starts[k]+counts[k]]) from its lidar pose
    (poses[k] composed with the mount mx, my, myaw) into int8 log-odds `cells`, for k in `nodes`."""
    box = np.array([2**31 - 1, 2**31 - 1, -1, -1], dtype=np.int64)
    touched = 0
    for q in range(nodes.size):
        k = nodes[q]
        x, y, th = poses[k, 0], poses[k, 1], poses[k, 2]
        c, s = math.cos(th), math.sin(th)
        lx = x + c * mx - s * my
        ly = y + s * mx + c * my
        cl, sl = math.cos(th + myaw), math.sin(th + myaw)
        n = counts[k]
        st = starts[k]
        x0 = np.full(n, lx)
        y0 = np.full(n, ly)
        x1 = np.empty(n)
        y1 = np.empty(n)
        for i in range(n):
            x1[i] = lx + cl * px[st + i] - sl * py[st + i]
            y1[i] = ly + sl * px[st + i] + cl * py[st + i]
        hit = np.ones(n, dtype=np.bool_)
        touched += update_map(cells, ox, oy, inv_res, x0, y0, x1, y1, hit, hit_odds, miss_odds, 0, box)
    return touched
