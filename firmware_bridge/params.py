"""Bridge parameters as dataclasses with documented defaults (load with botlab.config.load_section).

TOML layout (every table optional):

    [bridge]                 # BridgeParams scalars
    [bridge.geometry]        # RobotGeometry
    [bridge.control]         # WheelControlParams; [bridge.control.left] etc. are PidGains
    [bridge.odometry]        # OdometryParams
    [bridge.encoder_check]   # EncoderCheckParams: bounds of a plausible encoder frame
    [bridge.imu_check]       # ImuCheckParams: bounds of a plausible IMU frame
    [bridge.lift.control]    # firmware_bridge.lift.LiftControlParams (the fork lift on motor 2)
    [calibration]            # firmware_bridge.calibration.Calibration (written by `botlab calibrate`)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from botlab.robot import MBOT
from firmware_bridge.calibration import Calibration
from firmware_bridge.encoder_check import EncoderCheckParams
from firmware_bridge.imu_check import ImuCheckParams
from firmware_bridge.lift import LiftParams


@dataclass
class RobotGeometry:
    """MBot Classic constants (COMPAT.md): 78:1 gearbox x 48 counts = 3744 ticks per wheel turn."""

    ticks_per_rev: float = MBOT.ticks_per_rev
    wheel_radius: float = MBOT.wheel_radius  # m
    wheel_base: float = MBOT.wheel_base  # m, 2 x the half wheel base 0.07786

    @property
    def meters_per_tick(self) -> float:
        return 2.0 * math.pi * self.wheel_radius / self.ticks_per_rev

    @property
    def radians_per_tick(self) -> float:
        return 2.0 * math.pi / self.ticks_per_rev


@dataclass
class PidGains:
    """One loop of the cascade. Defaults: the team report's Table I (P only, kp 0.09, Tf 2.1 loop periods)."""

    kp: float = 0.09
    ki: float = 0.0
    kd: float = 0.0
    tf_periods: float = 2.1  # derivative filter time constant, in loop periods (Tf = 2.1 * loop_period)
    integrator_limit: float = 0.5  # |ki * integral| never exceeds this (anti wind-up), in output units


@dataclass
class WheelControlParams:
    """The report's cascade: body loops (vx, wz) -> wheel speed targets -> low-pass -> wheel PID + feed-forward.

    lowpass_cutoff_hz: the report used 0.25 Hz (time constant 0.64 s: a 2 pi rad/s step
    needs about 2.5 s to come within 2 %, and a robot at 0.25 m/s travels about 0.6 m
    before reaching speed, too sluggish for a path follower). The default 1.0 Hz
    (time constant 0.16 s) settles within 2 % in about 0.62 s while the largest
    acceleration it asks for, 2 pi rad/s / 0.16 s = 39 rad/s^2 (1.65 m/s^2 at the rim,
    0.17 g), stays well below what makes a Classic slip or tip. 0 disables the filter.
    """

    left: PidGains = field(default_factory=PidGains)
    right: PidGains = field(default_factory=PidGains)
    vx: PidGains = field(default_factory=PidGains)
    wz: PidGains = field(default_factory=PidGains)
    lowpass_cutoff_hz: float = 1.0
    feed_forward: bool = True  # duty = calibration(speed) + PID; False: duty = PID output alone
    body_loops: bool = True  # the vx / wz loops of the cascade
    max_duty: float = 1.0  # |duty| clamp
    max_wheel_speed: float = 15.0  # rad/s: commands are clamped to what a Classic motor can do


@dataclass
class OdometryParams:
    """Gyrodometry: use the gyro's heading change when it differs from the encoders' by more than a threshold.

    Threshold per step = gyro_threshold_rad_s * step time + gyro_relative_threshold * |gyro
    change|. gyro_threshold_rad_s is a rate (the per-step threshold is rate x step time, so it
    does not depend on the encoder frame rate): 0.1 rad/s is far above encoder
    quantisation noise at 50 Hz (one tick difference is 0.02 rad/s over a step) plus
    gyro noise, and far below a slip. gyro_source: "rate" integrates gyro[2] over the
    step; "yaw" differences the IMU's fused yaw angle (angles_rpy[2]).
    The F22 MBot that recorded ../shared/data/odometry_logs used a purely relative
    rule (absolute 0, relative 0.1, yaw source, only while a wheel turns): see
    tests/test_odometry.py. gyro_only_when_moving keeps a parked robot's heading
    from integrating gyro bias.
    gyro_yaw_unwrapped: the F22 firmware differences the fused yaw as it comes
    (``tb[2] - last_tb2``), without wrapping at +-pi. A step across the seam then
    reads as a ~2 pi turn: the rule takes it, the heading comes out right once
    clamped, but the step's mid heading is off by pi and its distance is integrated
    backwards. True reproduces that robot; False (default) wraps the difference.
    """

    gyrodometry: bool = True
    gyro_threshold_rad_s: float = 0.1
    gyro_relative_threshold: float = 0.0
    gyro_only_when_moving: bool = True
    gyro_source: str = "rate"
    gyro_yaw_unwrapped: bool = False


@dataclass
class BridgeParams:
    geometry: RobotGeometry = field(default_factory=RobotGeometry)
    control: WheelControlParams = field(default_factory=WheelControlParams)
    odometry: OdometryParams = field(default_factory=OdometryParams)
    calibration: Calibration = field(default_factory=Calibration)
    encoder_check: EncoderCheckParams = field(default_factory=EncoderCheckParams)
    imu_check: ImuCheckParams = field(default_factory=ImuCheckParams)
    lift: LiftParams = field(default_factory=LiftParams)
    command_timeout_s: float = 0.5  # motors to zero when no drive command for this long
    # MBOT_TIMESYNC to the board, about 1 Hz (COMPAT.md). Not exactly 1.0 s: the firmware cuts the
    # motors when none arrived for over 1 s, so an exact 1 s period trips it whenever a timesync is a
    # millisecond late (serial or scheduling jitter). 0.9 s leaves 100 ms of margin.
    timesync_period_s: float = 0.9
    reconnect_period_s: float = 0.5  # how often to try reopening a lost port
    max_step_s: float = 0.25  # encoder steps longer than this (a stall) do not run the controller
    baudrate: int = 115200
    publish_board_odometry: bool = False  # the board's own MBOT_ODOMETRY frames are ignored unless True
