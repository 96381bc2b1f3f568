"""Recompute a recorded robot's odometry from its encoder (and IMU) messages, and fit its constants.

Used to check that our odometry equations reproduce a real MBot's own ODOMETRY
channel (../shared/data/odometry_logs) and to find the constants (metres per tick,
wheel base) of a robot whose build differs from the Classic of COMPAT.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from firmware_bridge.params import OdometryParams, RobotGeometry

#: The F22 MBot of ../shared/data/odometry_logs (fitted, see fit_constants): 20-count encoders on
#: the 78:1 gearbox (1560 ticks per wheel turn), 80 mm wheels, 155 mm wheel base.
F22_GEOMETRY = RobotGeometry(ticks_per_rev=1560.0, wheel_radius=0.04, wheel_base=0.155)
#: Its firmware's gyrodometry rule: the fused IMU yaw change (tb[2] - last tb[2], not wrapped, as the
#: F22 Pico firmware computes it) replaces the encoders' heading change whenever they differ by more
#: than 10 % of the yaw change (threshold read off the logs), while a wheel turns.
F22_ODOMETRY = OdometryParams(gyrodometry=True, gyro_threshold_rad_s=0.0, gyro_relative_threshold=0.1,
                              gyro_only_when_moving=True, gyro_source="yaw", gyro_yaw_unwrapped=True)


@dataclass
class LogOdometry:
    """Per encoder message: its utime, tick deltas, the IMU yaw at it, and the robot's own pose."""

    utime: np.ndarray
    delta_left: np.ndarray
    delta_right: np.ndarray
    yaw: np.ndarray  # NaN where no IMU message shares the encoder's utime
    robot_pose: np.ndarray  # (n, 3), NaN rows where the log has no odometry at that utime


def read_log_odometry(path: str | Path) -> LogOdometry:
    """Encoders, IMU yaw and odometry of a log (W20 or F24 names/types), matched by utime."""
    from botlab.errors import BotlabError
    from botlab.logs import iter_messages

    enc, imu, odo = [], {}, {}
    for ev, m in iter_messages(path, channels={"MBOT_ENCODERS", "MBOT_IMU", "ODOMETRY", "MBOT_ODOMETRY"}):
        if ev.channel == "MBOT_ENCODERS":
            if hasattr(m, "left_delta"):
                enc.append((m.utime, m.left_delta, m.right_delta, m.leftticks, m.rightticks))
            else:
                enc.append((m.utime, m.delta_ticks[0], m.delta_ticks[1], m.ticks[0], m.ticks[1]))
        elif ev.channel == "MBOT_IMU":
            angles = m.tb_angles if hasattr(m, "tb_angles") else m.angles_rpy
            imu[m.utime] = angles[2]
        else:
            odo[m.utime] = (m.x, m.y, m.theta)
    if len(enc) < 2:
        raise BotlabError(f"{path}: needs MBOT_ENCODERS messages to recompute odometry ({len(enc)} found)")
    e = np.array(enc, dtype=np.float64)
    dl, dr = _gap_proof_deltas(e[:, 1], e[:, 3]), _gap_proof_deltas(e[:, 2], e[:, 4])
    nan3 = (math.nan,) * 3
    return LogOdometry(
        utime=e[:, 0].astype(np.int64),
        delta_left=dl,
        delta_right=dr,
        yaw=np.array([imu.get(int(u), math.nan) for u in e[:, 0]]),
        robot_pose=np.array([odo.get(int(u), nan3) for u in e[:, 0]], dtype=np.float64),
    )


def _gap_proof_deltas(delta: np.ndarray, ticks: np.ndarray) -> np.ndarray:
    """Per-message tick deltas that include the deltas of messages the logger dropped.

    The logs lose an encoder message now and then (a 40 ms utime gap) while the robot's
    own odometry integrated it. The cumulative counter survives the gap: in the F22 logs
    `ticks` is the count before the message's own delta (ticks[k+1] - ticks[k] ==
    delta[k]); in others it may include it. Whichever reading matches the deltas on more
    messages is used to rebuild each step's delta from the counter.
    """
    before = np.diff(ticks[1:]) == delta[1:-1]  # ticks[k+1] - ticks[k] == delta[k]
    after = np.diff(ticks) == delta[1:]  # ticks[k] - ticks[k-1] == delta[k]
    total = ticks + delta if before.sum() > after.sum() else ticks.copy()
    out = delta.copy()
    out[1:] = np.diff(total)
    return out


def recompute(log: LogOdometry, geometry: RobotGeometry, params: OdometryParams) -> tuple[np.ndarray, int]:
    """Our odometry over the log, started at the robot's first pose: (poses (n, 3), gyro steps)."""
    from firmware_bridge.odometry_kernels import integrate_odometry

    mpt = geometry.meters_per_tick
    dyaw = np.diff(log.yaw)  # NaN stays NaN: no gyro that step
    if not params.gyro_yaw_unwrapped:
        dyaw = (dyaw + math.pi) % (2 * math.pi) - math.pi
    if params.gyro_source != "yaw":
        dyaw[:] = math.nan  # the logs carry no usable gyro rates (all zero), only the fused yaw
    dt = np.diff(log.utime) * 1e-6
    start = log.robot_pose[0]
    x0, y0, t0 = (0.0, 0.0, 0.0) if np.isnan(start).any() else map(float, start)
    poses, n_gyro = integrate_odometry(
        log.delta_left[1:] * mpt, log.delta_right[1:] * mpt, dyaw, params.gyro_threshold_rad_s * dt,
        params.gyro_relative_threshold, geometry.wheel_base, params.gyrodometry, params.gyro_only_when_moving,
        x0, y0, t0)
    return np.vstack([[x0, y0, t0], poses]), n_gyro


@dataclass
class OdometryComparison:
    max_position_error: float  # m
    final_position_error: float
    max_heading_error: float  # rad
    final_heading_error: float
    path_length: float  # m travelled by the robot's own odometry
    gyro_steps: int
    steps: int


def compare(log: LogOdometry, poses: np.ndarray, n_gyro: int) -> OdometryComparison:
    ok = ~np.isnan(log.robot_pose).any(axis=1)
    ref, est = log.robot_pose[ok], poses[ok]
    dpos = np.hypot(ref[:, 0] - est[:, 0], ref[:, 1] - est[:, 1])
    dth = np.abs((ref[:, 2] - est[:, 2] + math.pi) % (2 * math.pi) - math.pi)
    path = float(np.hypot(np.diff(ref[:, 0]), np.diff(ref[:, 1])).sum())
    return OdometryComparison(float(dpos.max()), float(dpos[-1]), float(dth.max()), float(dth[-1]), path,
                              n_gyro, len(poses) - 1)


def fit_constants(log: LogOdometry) -> tuple[float, float]:
    """(metres per tick, wheel base) that explain the robot's own pose increments.

    Distance: the robot's step length along its mid-step heading over the mean tick delta.
    Wheel base: metres per tick over the heading change per tick difference, on the steps
    where the heading did not come from the IMU yaw (gyrodometry).
    """
    p = log.robot_pose
    th = np.unwrap(p[:, 2])
    dth = np.diff(th)
    mid = th[:-1] + 0.5 * dth
    d = np.diff(p[:, :2], axis=0)
    along = d[:, 0] * np.cos(mid) + d[:, 1] * np.sin(mid)
    s = 0.5 * (log.delta_left[1:] + log.delta_right[1:])
    q = log.delta_right[1:] - log.delta_left[1:]
    dyaw = np.diff(np.unwrap(np.nan_to_num(log.yaw)))
    moving = np.abs(s) >= 5
    mpt = float(np.median(along[moving] / s[moving])) if moving.any() else math.nan
    enc_steps = (np.abs(q) >= 4) & (np.abs(dth - dyaw) > 1e-4)
    rad_per_diff = float(np.median(dth[enc_steps] / q[enc_steps])) if enc_steps.any() else math.nan
    return mpt, mpt / rad_per_diff if rad_per_diff else math.nan
