"""Regulated pure pursuit: steer along the arc through a lookahead point, slowing where it must.

After Macenski et al., "Regulated Pure Pursuit for Robot Path Tracking" (Nav2):
- lookahead distance = speed * lookahead_time, clamped to [min_lookahead, max_lookahead];
- curvature kappa = 2 * y_l / L^2 of the arc to the lookahead point (robot frame);
- speed scaled down when the turning radius 1/kappa is below regulated_min_radius,
  and within approach_distance of the goal, never above the speed from which the
  robot can still stop at the goal within the deceleration limit;
- rotate in place first when the lookahead point is more than
  rotate_to_heading_angle off the heading; at the goal, rotate to the final heading.
It does not stop at waypoints, which is what makes it faster than RTR on winding paths.
"""

from __future__ import annotations

import math

from botlab.control.kernels import closest_point, lookahead_point
from botlab.control.limits import final_turn
from botlab.control.params import PurePursuitParams
from botlab.control.path import Path
from botlab.geometry import wrap_angle

TRACK, ROTATE, FINAL, DONE = "track", "rotate", "final", "done"


def arc_curvature(x: float, y: float, theta: float, lx: float, ly: float) -> tuple[float, float, float]:
    """(kappa, heading error, distance) of the circular arc from pose (x, y, theta) through point (lx, ly)."""
    dx, dy = lx - x, ly - y
    c, s = math.cos(theta), math.sin(theta)
    xr, yr = c * dx + s * dy, -s * dx + c * dy
    d2 = xr * xr + yr * yr
    kappa = 0.0 if d2 <= 0.0 else 2.0 * yr / d2
    return kappa, math.atan2(yr, xr), math.sqrt(d2)


def lookahead_distance(speed: float, p: PurePursuitParams) -> float:
    """Lookahead that grows with speed, within [min_lookahead, max_lookahead]."""
    return min(max(abs(speed) * p.lookahead_time, p.min_lookahead), p.max_lookahead)


def regulated_speed(kappa: float, remaining: float, p: PurePursuitParams, decel: float) -> float:
    """Cruise speed reduced by curvature and by the approach to the goal (remaining path length)."""
    v = p.desired_linear_speed
    radius = math.inf if kappa == 0.0 else 1.0 / abs(kappa)
    if radius < p.regulated_min_radius:
        v *= radius / p.regulated_min_radius
    if remaining < p.approach_distance:
        v *= remaining / p.approach_distance
    v = max(v, p.min_regulated_speed)
    if decel > 0.0:
        v = min(v, math.sqrt(2.0 * decel * max(remaining, 0.0)) + p.min_regulated_speed)
    return min(v, p.desired_linear_speed)


class PurePursuitController:
    """Regulated pure pursuit over a Path; keeps its progress (closest point) between updates."""

    name = "pp"

    def __init__(self, params: PurePursuitParams | None = None, decel: float = 0.0):
        self.params = params or PurePursuitParams()
        self.decel = decel  # m/s^2, the node's linear acceleration limit (for the stop-in-time bound)
        self.path: Path | None = None
        self.seg, self.t = 0, 0.0
        self.phase = DONE
        self.lookahead = (0.0, 0.0)  # last lookahead point, for plots and tests

    def set_path(self, path: Path, x: float, y: float) -> None:
        """Follow `path` from its point closest to (x, y) (the earliest, where a path crosses itself)."""
        self.path = path
        self.phase = TRACK
        self.seg, self.t = 0, 0.0
        if len(path) > 1:
            self.seg, self.t, _ = closest_point(path.xs, path.ys, path.cum, x, y, 0, 0.0, math.inf)

    def update(self, x: float, y: float, theta: float, speed: float = 0.0,
               coast: float = 0.0) -> tuple[float, float, bool]:
        """Commanded (v, w, done) for pose (x, y, theta) while moving at `speed` (the last command); coast: the turn
        still to come after a zero command (rad, signed), so the final rotation stops ahead of it."""
        p = self.params
        path = self.path
        if path is None or self.phase == DONE or len(path) < 2:
            return 0.0, 0.0, True
        gx, gy = path.xs[-1], path.ys[-1]
        goal_dist = math.hypot(gx - x, gy - y)
        if self.phase != FINAL:
            self.seg, self.t, _ = closest_point(path.xs, path.ys, path.cum, x, y, self.seg, self.t, p.search_window)
            remaining = path.length - path.arc_length_at(self.seg, self.t)
            near_end = remaining <= 3 * p.goal_tolerance  # a path may start where it ends (the square)
            overshot = remaining <= 1e-9 and goal_dist < 3 * p.goal_tolerance
            if (goal_dist <= p.goal_tolerance and near_end) or overshot:
                self.phase = FINAL
        if self.phase == FINAL:
            ahead = final_turn(wrap_angle(path.thetas[-1] - theta), coast, p.heading_tolerance)
            if ahead is None:
                self.phase = DONE
                return 0.0, 0.0, True
            w = math.copysign(max(abs(p.rotate_gain * ahead), p.min_angular_speed), ahead)
            return 0.0, max(-p.max_angular_speed, min(p.max_angular_speed, w)), False
        lx, ly, _, _, _ = lookahead_point(path.xs, path.ys, self.seg, self.t, x, y, lookahead_distance(speed, p))
        self.lookahead = (lx, ly)
        kappa, heading_error, _ = arc_curvature(x, y, theta, lx, ly)
        limit = p.rotate_exit_angle if self.phase == ROTATE else p.rotate_to_heading_angle
        if abs(heading_error) > limit:
            self.phase = ROTATE
            w = math.copysign(max(abs(p.rotate_gain * heading_error), p.min_angular_speed), heading_error)
            return 0.0, max(-p.max_angular_speed, min(p.max_angular_speed, w)), False
        self.phase = TRACK
        v = regulated_speed(kappa, max(remaining, goal_dist), p, self.decel)
        w = v * kappa
        if abs(w) > p.max_angular_speed:  # keep the arc, slow down along it
            v *= p.max_angular_speed / abs(w)
            w = math.copysign(p.max_angular_speed, w)
        return v, w, False

