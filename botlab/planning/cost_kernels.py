"""The planner's cost of one step into a cell from its obstacle distance, per cell and over a grid."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def cost_grid(dist, safe_threshold, radius, max_cost_distance, weight, exponent, meters_per_cell):
    """Padded flat step costs (meters x cost per meter; +inf forbidden or border) from (height, width) distances.

    Cost per meter: 1 + weight * ((max - d) / (max - radius)) ** exponent where d < max; +inf where d <= safe_threshold.
    """
    h, w = dist.shape
    pw = w + 2
    out = np.full((h + 2) * pw, np.inf, np.float32)
    for y in range(h):
        row = (y + 1) * pw + 1
        for x in range(w):
            out[row + x] = step_cost(dist[y, x], safe_threshold, radius, max_cost_distance, weight, exponent,
                                     meters_per_cell)
    return out


@njit(cache=True)
def step_cost(d, safe_threshold, radius, max_cost_distance, weight, exponent, meters_per_cell):
    """The cost of a straight step into a cell at obstacle distance d (meters): +inf when d <= safe_threshold,
    else meters_per_cell x (1 + weight * ((max - d) / (max - radius)) ** exponent where d < max)."""
    if d <= safe_threshold:
        return np.inf
    c = 1.0
    span = max_cost_distance - radius
    if d < max_cost_distance and span > 0.0 and weight > 0.0:
        frac = (max_cost_distance - d) / span
        if frac > 1.0:
            frac = 1.0
        c += weight * (frac if exponent == 1.0 else frac ** exponent)
    return c * meters_per_cell
