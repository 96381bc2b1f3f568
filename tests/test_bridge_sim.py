"""The bridge against botlab.sim's virtual board, in one deterministic in-process runtime.

- a 2 pi rad/s wheel-speed step settles within 2 % with the calibrated feed-forward and
  falls well short without it (the report: 6.20 vs 3.15 rad/s);
- 1 m straight then 90 degrees in place: odometry within 2 % in distance and 3 % in heading
  of TRUE_POSE; with wheel slip on, gyrodometry's heading error is at most half that of
  plain encoder odometry computed from the same encoder frames.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from botlab.experiments.bridge_sim import BridgeSim, heading_error
from botlab.msgs import registry
from botlab.msgs.mbot_lcm_msgs import mbot_motor_vel_t, twist2D_t
from botlab.sim.params import SimParams
from botlab.sim.physics import SlipParams
from firmware_bridge.odometry import Odometry
from firmware_bridge.params import BridgeParams, OdometryParams

TARGET = 2 * math.pi


def step_response(feed_forward: bool, cutoff_hz: float | None = None, seconds: float = 6.0):
    params = BridgeParams()
    params.control.feed_forward = feed_forward
    if cutoff_hz is not None:
        params.control.lowpass_cutoff_hz = cutoff_hz
    s = BridgeSim(bridge_params=params)
    cmd = mbot_motor_vel_t()
    cmd.velocity = [TARGET, TARGET, 0.0]
    trace = []
    s.run(seconds, command=lambda t: ("MBOT_MOTOR_VEL_CMD", cmd),
          on_step=lambda s: trace.append((s.t * 1e-6, *s.sim.physics.omega)), step_us=2000)
    return np.array(trace)


def settle_time(trace: np.ndarray, target: float, band: float = 0.02) -> float:
    """Time after which both true wheel speeds stay within band of the target."""
    outside = np.nonzero((np.abs(trace[:, 1:] - target) / target > band).any(axis=1))[0]
    return float(trace[outside[-1], 0]) if len(outside) else 0.0


def test_wheel_speed_step_with_and_without_feed_forward(capsys):
    ff = step_response(True)
    t_settle = settle_time(ff, TARGET)
    final = ff[ff[:, 0] > 4.0, 1:]
    err = np.abs(final.mean(axis=0) - TARGET) / TARGET
    accel = np.abs(np.diff(ff[:, 1:], axis=0) / np.diff(ff[:, 0])[:, None])
    assert t_settle < 2.0
    assert (np.abs(final - TARGET) / TARGET < 0.02).all()
    assert ff[:, 1:].max() < TARGET * 1.02  # no overshoot
    # Smooth: the low-pass limits the acceleration (an unfiltered step starts at ~100 rad/s^2).
    assert accel.max() < 60.0
    no_ff = step_response(False)
    end = no_ff[no_ff[:, 0] > 4.0, 1:].mean(axis=0)
    assert (end < 0.6 * TARGET).all()
    slow = step_response(True, cutoff_hz=0.25, seconds=8.0)
    t_slow = settle_time(slow, TARGET)
    assert t_slow > 2 * t_settle  # why the default cutoff is 1 Hz, not the report's 0.25 Hz
    with capsys.disabled():
        print(f"\n2 pi rad/s step (true wheel speeds from the simulator):\n"
              f"  feed-forward, 1 Hz low-pass: settles within 2 % at {t_settle:.2f} s, mean error after 4 s "
              f"L {100 * err[0]:.2f} % R {100 * err[1]:.2f} %, peak {ff[:, 1:].max():.3f} rad/s, "
              f"max acceleration {accel.max():.1f} rad/s^2\n"
              f"  feed-forward, 0.25 Hz low-pass (the report's): settles at {t_slow:.2f} s\n"
              f"  no feed-forward: L {end[0]:.2f} rad/s, R {end[1]:.2f} rad/s (report: 3.15)")


def _twist(vx, wz):
    m = twist2D_t()
    m.vx, m.wz = vx, wz
    return "MBOT_VEL_CMD", m


def drive_straight_then_turn(seed: int = 0, slip_rate: float = 0.0, gyrodometry: bool = True):
    """1 m at 0.2 m/s, stop, 90 degrees at 1 rad/s, stop; stopping on the bridge's own odometry."""
    sp = SimParams(lidar_enabled=False)
    if slip_rate:
        sp = dataclasses.replace(sp, physics=dataclasses.replace(sp.physics, slip=SlipParams(rate_hz=slip_rate)))
    params = BridgeParams()
    params.odometry.gyrodometry = gyrodometry
    s = BridgeSim(seed=seed, bridge_params=params, sim_params=sp)
    plain = Odometry(params.geometry, OdometryParams(gyrodometry=False))

    def on_encoders(_ch, data):
        e = registry.decode(data)
        plain.update(e.delta_ticks[0], e.delta_ticks[1], e.delta_time * 1e-6)

    s.rt.lc.subscribe("MBOT_ENCODERS", on_encoders)
    lag = 1 / (2 * math.pi * params.control.lowpass_cutoff_hz)  # the low-pass keeps going this long
    s.run(20, command=lambda t: _twist(0.2, 0.0), until=lambda s: s.bridge.odometry.x >= 1.0 - 0.2 * lag)
    s.run(1.5, command=lambda t: _twist(0.0, 0.0))
    s.run(20, command=lambda t: _twist(0.0, 1.0), until=lambda s: s.bridge.odometry.theta >= math.pi / 2 - lag)
    s.run(1.5, command=lambda t: _twist(0.0, 0.0))
    tx, ty, tth = s.true_pose()
    ox, oy, oth = s.odometry()
    d_true, d_odo = math.hypot(tx, ty), math.hypot(ox, oy)
    return {
        "d_true": d_true, "th_true": tth, "d_odo": d_odo, "th_odo": oth,
        "dist_err": abs(d_odo - d_true) / d_true,
        "head_err": heading_error(oth, tth), "plain_head_err": heading_error(plain.theta, tth),
        "slips": s.sim.physics.slip_events, "gyro_steps": s.bridge.odometry.gyro_steps,
    }


def test_one_metre_and_ninety_degrees_against_true_pose(capsys):
    r = drive_straight_then_turn()
    assert r["d_true"] == pytest.approx(1.0, abs=0.05)
    assert r["th_true"] == pytest.approx(math.pi / 2, abs=0.1)
    assert r["dist_err"] < 0.02
    assert r["head_err"] / r["th_true"] < 0.03
    with capsys.disabled():
        print(f"\n1 m + 90 deg, no slip: true d {r['d_true']:.4f} m, theta {r['th_true']:.4f} rad; odometry d "
              f"{r['d_odo']:.4f} m ({100 * r['dist_err']:.2f} %), theta {r['th_odo']:.4f} rad "
              f"({100 * r['head_err'] / r['th_true']:.2f} %)")


@pytest.mark.slow
def test_gyrodometry_halves_the_heading_error_under_slip(capsys):
    rows = [drive_straight_then_turn(seed=seed, slip_rate=1.0) for seed in range(6)]
    gyro = np.array([r["head_err"] for r in rows])
    plain = np.array([r["plain_head_err"] for r in rows])
    assert all(r["slips"] > 0 for r in rows)
    assert gyro.mean() <= 0.5 * plain.mean()
    assert np.median(gyro / plain) <= 0.5
    with capsys.disabled():
        print("\nslip 1 event/s, 6 seeds: heading error |odometry - TRUE_POSE| (rad)")
        for seed, r in enumerate(rows):
            print(f"  seed {seed}: {r['slips']:2d} slips, gyrodometry {r['head_err']:.4f} ({r['gyro_steps']} gyro "
                  f"steps), encoders only {r['plain_head_err']:.4f}, distance error {100 * r['dist_err']:.1f} %")
        print(f"  mean: gyrodometry {gyro.mean():.4f}, encoders only {plain.mean():.4f} "
              f"(ratio {gyro.mean() / plain.mean():.2f})")
