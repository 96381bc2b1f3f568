"""Acceleration limits on the commanded velocities: what makes a path replacement or a stop smooth."""

from __future__ import annotations


def rate_limit(current: float, target: float, max_rate: float, dt: float) -> float:
    """`target`, but moved from `current` by at most max_rate * dt."""
    step = max_rate * dt
    return current + max(-step, min(step, target - current))




def final_turn(error: float, coast: float, tolerance: float) -> float | None:
    """The heading error to steer on in a final rotation, None when it should stop now.

    It steers on the error left after the turn still to come (`coast`, signed: ControllerNode.coast), so the
    command eases off as the drive's lag builds up and the robot lands on the heading. It stops once that
    predicted error is within half the tolerance (the robot ends inside the band, not on its edge) or has
    changed sign (stopping now overshoots least).
    """
    ahead = error - coast
    if abs(ahead) <= 0.5 * tolerance or ahead * error < 0.0:
        return None
    return ahead
