"""Rotate-translate-rotate, the original botlab controller (report II.A.4, eq. 3).

For each waypoint in turn: rotate in place to face it (w = Kw*alpha), drive to it
with heading correction (v = Kv*d, w = Kw*alpha), and after the last one rotate to
the path's final heading (w = Kw*beta). Simple and exact on straight lines, slow on
winding paths because it stops and turns at every waypoint (report IV.A).
"""

from __future__ import annotations

import math

from botlab.control.kernels import closest_point
from botlab.control.limits import final_turn
from botlab.control.params import RTRParams
from botlab.control.path import Path
from botlab.geometry import wrap_angle

ROTATE, DRIVE, FINAL, DONE = "rotate", "drive", "final", "done"


def _clip(value: float, limit: float) -> float:
    return max(-limit, min(limit, value))


def _floor(value: float, floor: float) -> float:
    """value pushed away from zero to at least `floor` in magnitude (keeping its sign)."""
    return math.copysign(max(abs(value), floor), value)


class RTRController:
    """Waypoint-by-waypoint RTR; `phase` and `target` say where it is."""

    name = "rtr"

    def __init__(self, params: RTRParams | None = None):
        self.params = params or RTRParams()
        self.path: Path | None = None
        self.target = 0
        self.phase = DONE

    def set_path(self, path: Path, x: float, y: float) -> None:
        """Follow `path`, from the end of the segment the robot is on (within start_skip_distance), else its start.

        A planner's path starts where the robot was when it planned; driving back to
        that pose after a replan is the back-and-forth the report describes (IV.E).
        """
        self.path = path
        self.phase = ROTATE
        self.target = 0
        if len(path) > 1:
            seg, _t, d = closest_point(path.xs, path.ys, path.cum, x, y, 0, 0.0, math.inf)
            if d <= self.params.start_skip_distance:
                self.target = seg + 1

    def update(self, x: float, y: float, theta: float, coast: float = 0.0) -> tuple[float, float, bool]:
        """Commanded (v, w, done) for the pose (x, y, theta); coast: the turn still to come after a zero command
        (rad, signed), so the final rotation stops ahead of it."""
        p = self.params
        path = self.path
        if path is None or self.phase == DONE:
            return 0.0, 0.0, True
        for _ in range(len(path) + 3):  # phase changes happen within one update
            if self.phase == FINAL:
                ahead = final_turn(wrap_angle(path.thetas[-1] - theta), coast, p.heading_tolerance)
                if ahead is None:
                    self.phase = DONE
                    return 0.0, 0.0, True
                return 0.0, _clip(_floor(p.kw * ahead, p.min_angular_speed), p.max_angular_speed), False
            dx = path.xs[self.target] - x
            dy = path.ys[self.target] - y
            d = math.hypot(dx, dy)
            alpha = wrap_angle(math.atan2(dy, dx) - theta)
            passed = self.phase == DRIVE and d < 3 * p.position_tolerance and abs(alpha) > math.pi / 2
            if d <= p.position_tolerance or passed:
                self.target += 1
                self.phase = FINAL if self.target >= len(path) else ROTATE
                continue
            if self.phase == ROTATE:
                if abs(alpha) <= p.heading_tolerance:
                    self.phase = DRIVE
                    continue
                return 0.0, _clip(_floor(p.kw * alpha, p.min_angular_speed), p.max_angular_speed), False
            if abs(alpha) > p.realign_angle:  # DRIVE, but knocked off course: turn in place again
                self.phase = ROTATE
                continue
            v = min(max(p.kv * d, p.min_linear_speed), p.max_linear_speed)
            return v, _clip(p.kw * alpha, p.max_angular_speed), False
        return 0.0, 0.0, False
