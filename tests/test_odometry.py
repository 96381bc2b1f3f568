"""Odometry: the report's equations 1-2 and gyrodometry, kernel vs a plain reference, and real logs.

The logs in ../shared/data/odometry_logs come from an F22 MBot whose build differs from
the Classic of COMPAT.md; its constants are fitted from the log itself (and asserted),
then recomputing from the encoders must reproduce the robot's own ODOMETRY channel.
"""

from __future__ import annotations

import glob
import math

import numpy as np
import pytest
from conftest import shared_path

from firmware_bridge.log_odometry import (F22_GEOMETRY, F22_ODOMETRY, LogOdometry, compare, fit_constants,
                                          read_log_odometry, recompute)
from firmware_bridge.odometry import Odometry
from firmware_bridge.odometry_kernels import integrate_odometry
from firmware_bridge.params import OdometryParams, RobotGeometry


def reference_odometry(dsl, dsr, dg, thr, rel, base, use_gyro, only_moving, x, y, th):
    """Plain Python: eq. 1 (dtheta, dd), gyro swap above the threshold, eq. 2 with the mid heading."""
    out = []
    for a, b, g, t in zip(dsl, dsr, dg, thr):
        dtheta = (b - a) / base
        dd = (a + b) / 2
        moving = a != 0 or b != 0
        if use_gyro and not math.isnan(g) and (moving or not only_moving) and abs(g - dtheta) > t + rel * abs(g):
            dtheta = g
        x += dd * math.cos(th + dtheta / 2)
        y += dd * math.sin(th + dtheta / 2)
        th = math.atan2(math.sin(th + dtheta), math.cos(th + dtheta))
        out.append((x, y, th))
    return np.array(out)


@pytest.mark.parametrize("use_gyro", [False, True])
def test_kernel_matches_reference(use_gyro):
    rng = np.random.default_rng(3)
    n = 2000
    dsl = rng.integers(-30, 30, n) * 7e-5
    dsr = dsl + rng.integers(-5, 5, n) * 7e-5
    dsl[::50] = 0.0
    dsr[::50] = 0.0
    dg = (dsr - dsl) / 0.15572 + rng.normal(0, 0.003, n)
    dg[::7] = np.nan
    thr = np.full(n, 0.002)
    got, n_gyro = integrate_odometry(dsl, dsr, dg, thr, 0.05, 0.15572, use_gyro, True, 0.1, -0.2, 3.0)
    ref = reference_odometry(dsl, dsr, dg, thr, 0.05, 0.15572, use_gyro, True, 0.1, -0.2, 3.0)
    np.testing.assert_allclose(got, ref, atol=1e-9)
    assert (n_gyro > 100) == use_gyro


def test_straight_line_and_turn_in_place():
    g = RobotGeometry()
    odo = Odometry(g, OdometryParams(gyrodometry=False))
    ticks_per_m = 1.0 / g.meters_per_tick
    for _ in range(100):  # 1 m straight
        odo.update(ticks_per_m / 100, ticks_per_m / 100, 0.02)
    assert odo.x == pytest.approx(1.0, rel=1e-9) and abs(odo.y) < 1e-12 and odo.theta == 0.0
    # Quarter turn in place: each wheel travels b/2 * pi/2.
    arc_ticks = (g.wheel_base / 2) * (math.pi / 2) * ticks_per_m
    for _ in range(50):
        odo.update(-arc_ticks / 50, arc_ticks / 50, 0.02)
    assert odo.theta == pytest.approx(math.pi / 2, abs=1e-9)
    assert odo.x == pytest.approx(1.0, abs=1e-12)
    # Then 0.5 m "forward" goes along +y.
    for _ in range(50):
        odo.update(ticks_per_m / 100, ticks_per_m / 100, 0.02)
    assert (odo.x, odo.y) == (pytest.approx(1.0, abs=1e-9), pytest.approx(0.5, abs=1e-9))


def test_arc_midpoint_rule_is_exact_for_constant_curvature_to_second_order():
    """A circle of radius R: many small steps of eq. 1-2 land on the circle."""
    g = RobotGeometry()
    odo = Odometry(g, OdometryParams(gyrodometry=False))
    R = 0.5
    steps = 400
    arc = math.pi / 2 * R / steps  # centre distance per step
    dl = arc * (R - g.wheel_base / 2) / R / g.meters_per_tick
    dr = arc * (R + g.wheel_base / 2) / R / g.meters_per_tick
    for _ in range(steps):
        odo.update(dl, dr, 0.02)
    assert odo.x == pytest.approx(R, abs=1e-6) and odo.y == pytest.approx(R, abs=1e-6)
    assert odo.theta == pytest.approx(math.pi / 2, abs=1e-9)


def test_gyrodometry_takes_the_gyro_only_beyond_the_threshold():
    g = RobotGeometry()
    p = OdometryParams(gyrodometry=True, gyro_threshold_rad_s=0.1)
    odo = Odometry(g, p)
    odo.update(100, 100, 0.02, dtheta_gyro=0.0019)  # 0.0019 < 0.1 rad/s * 0.02 s: encoders
    assert odo.theta == 0.0 and odo.gyro_steps == 0
    odo.update(100, 100, 0.02, dtheta_gyro=0.05)  # a slip: the gyro saw a turn the wheels did not
    assert odo.theta == pytest.approx(0.05) and odo.gyro_steps == 1
    odo.update(0, 0, 0.02, dtheta_gyro=0.05)  # parked: gyro bias is not integrated
    assert odo.theta == pytest.approx(0.05)
    odo.update(100, 100, 0.02)  # no IMU frame this step (NaN): encoders
    assert odo.gyro_steps == 1


def test_reset():
    odo = Odometry(RobotGeometry(), OdometryParams())
    odo.update(1000, 900, 0.02)
    odo.reset(1.0, 2.0, -1.0)
    assert (odo.x, odo.y, odo.theta) == (1.0, 2.0, -1.0)


# ------------------------------------------------------------------ real logs

def _logs():
    return sorted(glob.glob(str(shared_path("data", "odometry_logs") / "*.log")))


def test_log_constants_are_the_f22_robot():
    """The fitted constants: 1.6111e-4 m/tick (2 pi 0.04 / 1560) and a 0.155 m wheel base."""
    for path in _logs():
        mpt, base = fit_constants(read_log_odometry(path))
        if math.isnan(mpt):  # rotation_test: the robot never drives straight
            continue
        assert mpt == pytest.approx(F22_GEOMETRY.meters_per_tick, rel=1e-4)
        assert base == pytest.approx(F22_GEOMETRY.wheel_base, rel=1e-4)
        # ... not the Classic constants of COMPAT.md (3744 ticks, r 0.04185): 2.3x fewer m per tick.
        assert mpt / RobotGeometry().meters_per_tick == pytest.approx(2.294, abs=0.01)


def test_recomputed_odometry_reproduces_each_logs_own_odometry(capsys):
    rows = []
    for path in _logs():
        log = read_log_odometry(path)
        poses, n_gyro = recompute(log, F22_GEOMETRY, F22_ODOMETRY)
        c = compare(log, poses, n_gyro)
        plain, _ = recompute(log, F22_GEOMETRY, OdometryParams(gyrodometry=False))
        p = compare(log, plain, 0)
        rows.append((path.rsplit("/", 1)[-1], c, p))
        # Within 6 mm and 5 mrad over up to 3.9 m of driving and 10 rad of turning.
        assert c.max_position_error < 0.008, (path, c)
        assert c.max_heading_error < 0.006, (path, c)
        # The robot used gyrodometry: without it the heading is clearly off.
        assert p.max_heading_error > 5 * c.max_heading_error
    with capsys.disabled():
        print("\nlog                        path m  pos err max/final mm  heading err max/final mrad  gyro steps"
              "  | encoders only: pos mm, heading mrad")
        for name, c, p in rows:
            print(f"{name:26s} {c.path_length:6.2f}  {1e3 * c.max_position_error:7.2f} / {1e3 * c.final_position_error:5.2f}"
                  f"      {1e3 * c.max_heading_error:7.2f} / {1e3 * c.final_heading_error:5.2f}"
                  f"            {c.gyro_steps:4d}/{c.steps:4d}  | {1e3 * p.max_position_error:6.1f}, "
                  f"{1e3 * p.max_heading_error:6.1f}")


# ------------------------------------------------------------------ the F22 firmware's rule (issue 13)

def _seam_log(yaw_before: float, yaw_after: float) -> LogOdometry:
    """Two encoder steps driving 50 ticks a wheel, the IMU yaw crossing the +-pi seam in the second."""
    from firmware_bridge.log_odometry import LogOdometry

    nan3 = (math.nan,) * 3
    return LogOdometry(utime=np.array([0, 20000, 40000]), delta_left=np.array([0.0, 50.0, 60.0]),
                       delta_right=np.array([0.0, 50.0, 40.0]), yaw=np.array([yaw_before, yaw_before, yaw_after]),
                       robot_pose=np.array([(0.0, 0.0, math.pi - 0.01), nan3, nan3]))


def test_f22_rule_takes_the_unwrapped_yaw_change_across_the_seam():
    """The firmware differences tb[2] as it comes: across +-pi the change reads ~ -2 pi, the rule takes it,
    and the step's mid heading is off by pi, so its distance goes backwards. Wrapped, it goes forwards."""
    log = _seam_log(math.pi - 0.01, -math.pi + 0.01)
    firmware, n_fw = recompute(log, F22_GEOMETRY, F22_ODOMETRY)
    from dataclasses import replace
    wrapped, n_wr = recompute(log, F22_GEOMETRY, replace(F22_ODOMETRY, gyro_yaw_unwrapped=False))
    # The heading ends the same either way (the yaw), once clamped to (-pi, pi].
    assert math.cos(firmware[-1, 2] - (-math.pi + 0.01)) == pytest.approx(1.0)
    assert math.cos(wrapped[-1, 2] - (-math.pi + 0.01)) == pytest.approx(1.0)
    assert n_fw == n_wr == 1
    step_fw = firmware[2, 0] - firmware[1, 0]
    step_wr = wrapped[2, 0] - wrapped[1, 0]
    assert step_wr < 0 < step_fw  # heading ~pi: forward is -x; the firmware's mid heading is ~0
    assert abs(step_fw) == pytest.approx(abs(step_wr), rel=1e-3)
    assert OdometryParams().gyro_yaw_unwrapped is False  # botlab's own default stays the wrapped rule


def test_f22_rule_reproduces_the_four_logs_within_5_mm_and_5_mrad():
    """Issue 13 finding 4: the robot's rule (constants F22_GEOMETRY, F22_ODOMETRY) within 5 mm / 5 mrad
    of each log's own ODOMETRY. On main (33cd883) drive_square_one_loop was 5.90 mm off: where the
    yaw crosses +-pi, the robot integrated the step along the unwrapped (pi-off) mid heading."""
    paths = _logs()
    if not paths:
        pytest.skip("../shared/data/odometry_logs absent")
    for path in paths:
        log = read_log_odometry(path)
        c = compare(log, *recompute(log, F22_GEOMETRY, F22_ODOMETRY))
        assert c.max_position_error < 0.005, (path, c)
        assert c.max_heading_error < 0.005, (path, c)
