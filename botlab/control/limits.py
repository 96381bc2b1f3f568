"""Acceleration limits on the commanded velocities: what makes a path replacement or a stop smooth."""

from __future__ import annotations


def rate_limit(current: float, target: float, max_rate: float, dt: float) -> float:
    """`target`, but moved from `current` by at most max_rate * dt."""
    step = max_rate * dt
    return current + max(-step, min(step, target - current))
