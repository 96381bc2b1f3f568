"""The robot-radius test of the original A* harness, in its own float arithmetic.

The original `is_safe_cell` counts an occupied cell at integer offset (dx, dy) when
``std::sqrt(dx*dx + dy*dy) * metersPerCell() <= radius``: the square root in double,
the cell size a float (the grid stores it as float) promoted to double, the radius a
double. So with 0.05 m cells and a 0.1 m radius an obstacle exactly 2 cells away is
*not* counted (2 * 0.05f = 0.10000000149 > 0.1), while with 0.04 m cells and 0.08 m
it is (2 * 0.04f = 0.0799999982 <= 0.08). The harness's pass rule and the planner's
start check both use this, so they agree with the original on its boundary.
"""

from __future__ import annotations

import math

import numpy as np


def counted_offset(k: int, robot_radius: float, meters_per_cell: float) -> bool:
    """Whether an occupied cell at squared cell offset k = dx^2 + dy^2 is within the radius (the original's test)."""
    return not (math.sqrt(k) * float(np.float32(meters_per_cell)) > robot_radius)


def recovered_square(distance: float, meters_per_cell: float) -> int:
    """The squared cell offset k behind a stored obstacle distance (float32 sqrt(k) x the float32 cell size)."""
    return int(round((float(distance) / float(np.float32(meters_per_cell))) ** 2))
