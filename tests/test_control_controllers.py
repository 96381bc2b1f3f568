"""RTR phase logic (report eq. 3) and regulated pure pursuit's lookahead, curvature and speed laws."""

from __future__ import annotations

import math

import numpy as np
import pytest

from botlab.sim.kinematic import integrate_unicycle
from botlab.control.params import PurePursuitParams, RTRParams
from botlab.control.path import Path
from botlab.control.pure_pursuit import (PurePursuitController, arc_curvature, lookahead_distance,
                                         regulated_speed)
from botlab.control.rtr import DONE, DRIVE, FINAL, ROTATE, RTRController


def straight(length=1.0, final=0.0):
    return Path.from_arrays([0.0, length], [0.0, 0.0], [0.0, final])


# ---- RTR ------------------------------------------------------------------------------------------
def test_rtr_rotates_in_place_toward_the_waypoint_first():
    p = RTRParams()
    c = RTRController(p)
    c.set_path(Path.from_arrays([0.0, 0.0], [0.0, 1.0]), 0.0, 0.0)  # waypoint straight left
    v, w, done = c.update(0.0, 0.0, 0.0)
    assert c.phase == ROTATE and v == 0.0 and not done
    assert w == pytest.approx(min(p.kw * math.pi / 2, p.max_angular_speed))  # w = Kw*alpha, capped
    v, w, _ = c.update(0.0, 0.0, math.pi / 2 - 0.1)
    assert v == 0.0 and w == pytest.approx(p.kw * 0.1)


def test_rtr_drives_with_heading_correction_and_speed_cap():
    p = RTRParams()
    c = RTRController(p)
    c.set_path(straight(1.0), 0.0, 0.0)
    v, w, _ = c.update(0.0, 0.0, 0.0)
    assert c.phase == DRIVE and v == p.max_linear_speed and w == pytest.approx(0.0)  # Kv*d = 1.5 > cap
    v, w, _ = c.update(0.9, 0.0, 0.02)  # d = 0.1 m, alpha = -0.02 rad
    assert v == pytest.approx(p.kv * 0.1) and w == pytest.approx(p.kw * -0.02)
    v, _, _ = c.update(1.0 - 0.025, 0.0, 0.0)
    assert c.phase == DRIVE and v == p.min_linear_speed  # Kv*d below the floor


def test_rtr_goes_back_to_rotating_when_knocked_off_course():
    c = RTRController(RTRParams(realign_angle=0.5))
    c.set_path(straight(1.0), 0.0, 0.0)
    c.update(0.0, 0.0, 0.0)
    assert c.phase == DRIVE
    v, w, _ = c.update(0.2, 0.0, 0.8)
    assert c.phase == ROTATE and v == 0.0 and w < 0


def test_rtr_final_rotation_then_done():
    p = RTRParams()
    c = RTRController(p)
    c.set_path(straight(1.0, final=math.pi / 2), 0.0, 0.0)
    c.update(0.0, 0.0, 0.0)
    v, w, done = c.update(1.0 - p.position_tolerance / 2, 0.0, 0.0)  # at the waypoint: rotate to beta
    assert c.phase == FINAL and v == 0.0 and w == pytest.approx(p.max_angular_speed) and not done
    v, w, done = c.update(1.0, 0.0, math.pi / 2 - p.heading_tolerance / 2)
    assert c.phase == DONE and (v, w, done) == (0.0, 0.0, True)


def test_rtr_visits_waypoints_in_order_and_skips_the_start_pose():
    c = RTRController(RTRParams())
    c.set_path(Path.from_arrays([0.0, 1.0, 1.0], [0.0, 0.0, 1.0]), 0.01, 0.0)
    assert c.target == 1
    c.update(1.0, 0.0, 0.0)  # reached waypoint 1: rotate toward waypoint 2
    assert c.target == 2 and c.phase == ROTATE


def drive(ctrl, pose, dt=0.02, steps=20000, pp=False):
    x, y, th = pose
    v = 0.0
    trace = []
    for _ in range(steps):
        v, w, done = ctrl.update(x, y, th, v) if pp else ctrl.update(x, y, th)
        if done:
            return (x, y, th), trace, True
        x, y, th = integrate_unicycle(x, y, th, v, w, dt)
        trace.append((x, y, v, w))
    return (x, y, th), trace, False


def test_rtr_reaches_goal_and_heading_in_kinematic_loop():
    p = RTRParams()
    c = RTRController(p)
    c.set_path(Path.from_arrays([0.0, 1.0, 1.0], [0.0, 0.5, 1.0], [0.0, 0.0, -1.0]), 0.0, 0.0)
    (x, y, th), _, done = drive(c, (0.0, 0.0, 2.0))
    assert done
    assert math.hypot(x - 1.0, y - 1.0) <= p.position_tolerance + 1e-9
    assert abs(th + 1.0) <= p.heading_tolerance + 1e-9


# ---- pure pursuit ---------------------------------------------------------------------------------
def test_lookahead_scales_with_speed_within_bounds():
    p = PurePursuitParams(lookahead_time=0.6, min_lookahead=0.12, max_lookahead=0.3)
    assert lookahead_distance(0.0, p) == 0.12
    assert lookahead_distance(0.3, p) == pytest.approx(0.18)
    assert lookahead_distance(-0.3, p) == pytest.approx(0.18)
    assert lookahead_distance(2.0, p) == 0.3


@pytest.mark.parametrize("radius,side", [(0.5, 1), (2.0, -1), (0.2, 1)])
def test_curvature_is_the_circle_through_the_lookahead_point(radius, side):
    """Reference: a point on the circle of `radius` tangent to the heading at the robot."""
    rng = np.random.default_rng(int(radius * 10))
    for _ in range(10):
        x, y, th = rng.normal(0, 1, 3)
        phi = rng.uniform(0.1, 1.2)  # arc angle to the point
        # circle center to the robot's left (side=1) or right (side=-1)
        cx, cy = x - side * radius * math.sin(th), y + side * radius * math.cos(th)
        a0 = math.atan2(y - cy, x - cx)
        a = a0 + side * phi
        lx, ly = cx + radius * math.cos(a), cy + radius * math.sin(a)
        kappa, heading_error, dist = arc_curvature(x, y, th, lx, ly)
        assert kappa == pytest.approx(side / radius, rel=1e-9)
        assert heading_error == pytest.approx(side * phi / 2, rel=1e-9)  # chord angle is half the arc
        assert dist == pytest.approx(2 * radius * math.sin(phi / 2), rel=1e-9)


def test_speed_regulated_by_curvature_and_goal_approach():
    p = PurePursuitParams(desired_linear_speed=0.3, regulated_min_radius=0.25, approach_distance=0.25,
                          min_regulated_speed=0.06)
    assert regulated_speed(0.0, 5.0, p, 0.0) == 0.3
    assert regulated_speed(1 / 0.125, 5.0, p, 0.0) == pytest.approx(0.15)  # radius half the minimum
    assert regulated_speed(0.0, 0.125, p, 0.0) == pytest.approx(0.15)  # half the approach distance
    assert regulated_speed(1 / 0.01, 5.0, p, 0.0) == p.min_regulated_speed
    # stop-in-time bound (no approach scaling here): v <= sqrt(2 a d) + floor
    p0 = PurePursuitParams(approach_distance=0.0, min_regulated_speed=0.06)
    assert regulated_speed(0.0, 0.01, p0, 1.0) == pytest.approx(math.sqrt(2 * 1.0 * 0.01) + 0.06)
    assert regulated_speed(0.0, 0.01, p0, 0.0) == p0.desired_linear_speed


def test_pure_pursuit_rotates_in_place_when_heading_error_is_large():
    p = PurePursuitParams()
    c = PurePursuitController(p)
    c.set_path(straight(2.0), 0.0, 0.0)
    v, w, _ = c.update(0.0, 0.0, math.pi / 2)  # facing left of the path
    assert v == 0.0 and w < 0 and c.phase == "rotate"
    v, w, _ = c.update(0.0, 0.0, p.rotate_to_heading_angle - 0.1)  # still above the exit angle: keep turning
    assert v == 0.0 and w < 0
    v, w, _ = c.update(0.0, 0.0, p.rotate_exit_angle / 2)
    assert v > 0 and c.phase == "track"


def test_pure_pursuit_steers_the_arc_to_the_lookahead_point():
    p = PurePursuitParams()
    c = PurePursuitController(p)
    c.set_path(straight(3.0), 0.0, 0.0)
    v, w, _ = c.update(1.0, 0.05, 0.0, 0.3)  # 5 cm left of the path, moving at 0.3 m/s
    lx, ly = c.lookahead
    L = lookahead_distance(0.3, p)
    assert math.hypot(lx - 1.0, ly - 0.05) == pytest.approx(L, abs=1e-9) and ly == 0.0
    kappa = 2 * (-0.05) / L**2
    assert w == pytest.approx(v * kappa) and w < 0


def test_pure_pursuit_ends_with_final_heading():
    p = PurePursuitParams()
    c = PurePursuitController(p, decel=1.0)
    c.set_path(Path.from_arrays([0, 1, 1, 2], [0, 0, 1, 1], [0, 0, 0, 2.0]), 0.0, 0.0)
    (x, y, th), trace, done = drive(c, (0.0, 0.0, 0.0), pp=True)
    assert done
    assert math.hypot(x - 2, y - 1) <= 3 * p.goal_tolerance and abs(th - 2.0) <= p.heading_tolerance
    assert max(t[2] for t in trace) <= p.desired_linear_speed + 1e-12
    assert max(abs(t[3]) for t in trace) <= p.max_angular_speed + 1e-12


def test_rtr_joins_a_replanned_path_where_the_robot_is_instead_of_driving_back():
    c = RTRController(RTRParams())
    path = Path.from_arrays([0.0, 1.0, 2.0, 2.0], [0.0, 0.0, 0.0, 1.0])
    c.set_path(path, 1.3, 0.03)  # already past the first waypoint, on segment 1
    assert c.target == 2
    c.set_path(path, 1.3, 0.5)  # far from the path: start at its beginning
    assert c.target == 0


def test_pure_pursuit_joins_a_path_at_its_closest_point_even_far_along_it():
    c = PurePursuitController(PurePursuitParams())
    c.set_path(Path.from_arrays([0.0, 1.0, 2.0, 3.0], [0.0, 0.0, 0.0, 0.0]), 2.5, 0.05)
    assert c.seg == 2 and c.t == pytest.approx(0.5)
