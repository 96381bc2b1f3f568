"""Clamps that a NaN cannot slip through: every command that reaches a motor passes one.

Python's `max(-lim, min(lim, x))` returns `lim` for x = NaN (every comparison with NaN
is false), so a NaN duty became full duty. Here a non-finite value is no command at all.
"""

from __future__ import annotations

import math


def clamp_finite(value: float, limit: float) -> float:
    """`value` clamped to [-limit, limit]; 0.0 when value (or limit) is NaN or infinite."""
    try:
        x = float(value)
        lim = abs(float(limit))
    except (TypeError, ValueError):
        return 0.0
    if not (math.isfinite(x) and math.isfinite(lim)):
        return 0.0
    return -lim if x < -lim else lim if x > lim else x
