"""The padded search grid shared by the search kernels: neighbour tables, padding and a binary heap on plain arrays.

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
