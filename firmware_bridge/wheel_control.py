"""The wheel controller of the team report's cascade, stepped once per encoder frame.

    (vx, wz) command --[body PID on vx, wz: command + kp * (command - measured)]-->
    wheel speed targets (inverse kinematics) --[first-order low-pass]--> w_cmd
    duty = feed_forward(w_cmd) + wheel PID(w_cmd - w_measured), clamped to [-1, 1]

The wheel PID output is added in duty units, which is what makes the report's
numbers consistent: without feed-forward, duty = 0.09 * error alone drives a wheel to
only about half of a 2 pi rad/s target (the report measured 3.15 rad/s), while the
calibrated feed-forward does most of the work and the PID trims the rest.
A wheel-speed mode (MBOT_MOTOR_VEL_CMD) skips the body loops.
"""

from __future__ import annotations

from typing import NamedTuple

from botlab.safety import clamp_finite
from firmware_bridge.calibration import Calibration
from firmware_bridge.params import RobotGeometry, WheelControlParams
from firmware_bridge.pid import LowPass, Pid


class WheelCommand(NamedTuple):
    duty_left: float
    duty_right: float
    speed_cmd_left: float  # rad/s, after the low-pass (what the wheel loops track)
    speed_cmd_right: float


def body_to_wheels(vx: float, wz: float, geometry: RobotGeometry) -> tuple[float, float]:
    """Wheel speeds (rad/s, + forward) for a body velocity (m/s, rad/s CCW)."""
    half = 0.5 * geometry.wheel_base
    r = geometry.wheel_radius
    return (vx - wz * half) / r, (vx + wz * half) / r


def wheels_to_body(w_left: float, w_right: float, geometry: RobotGeometry) -> tuple[float, float]:
    r = geometry.wheel_radius
    return 0.5 * r * (w_left + w_right), r * (w_right - w_left) / geometry.wheel_base


def _clamp(x: float, lim: float) -> float:
    return clamp_finite(x, lim)


class WheelController:
    def __init__(self, params: WheelControlParams, geometry: RobotGeometry, calibration: Calibration):
        self.params = params
        self.geometry = geometry
        self.calibration = calibration
        self.vx_pid = Pid(params.vx)
        self.wz_pid = Pid(params.wz)
        self.wheel_pids = (Pid(params.left), Pid(params.right))
        self.lowpass = (LowPass(params.lowpass_cutoff_hz), LowPass(params.lowpass_cutoff_hz))

    def reset(self) -> None:
        """Forget all state (after a watchdog stop or a reconnect): the next command ramps from rest."""
        for p in (self.vx_pid, self.wz_pid, *self.wheel_pids):
            p.reset()
        for f in self.lowpass:
            f.reset(0.0)

    def step_body(self, vx: float, wz: float, w_left: float, w_right: float, dt: float) -> WheelCommand:
        """One control step for a body velocity command, given the measured wheel speeds (rad/s)."""
        if self.params.body_loops:
            vx_meas, wz_meas = wheels_to_body(w_left, w_right, self.geometry)
            vx = vx + self.vx_pid.step(vx - vx_meas, dt)
            wz = wz + self.wz_pid.step(wz - wz_meas, dt)
        tl, tr = body_to_wheels(vx, wz, self.geometry)
        return self.step_wheels(tl, tr, w_left, w_right, dt)

    def step_wheels(self, target_left: float, target_right: float, w_left: float, w_right: float,
                    dt: float) -> WheelCommand:
        """One control step for wheel speed targets (rad/s)."""
        p = self.params
        out = []
        cmds = []
        for i, (target, measured) in enumerate(((target_left, w_left), (target_right, w_right))):
            cmd = self.lowpass[i].step(_clamp(target, p.max_wheel_speed), dt)
            duty = self.wheel_pids[i].step(cmd - measured, dt)
            if p.feed_forward:
                duty += self.calibration.wheel(i).duty(cmd)
            out.append(_clamp(duty, p.max_duty))
            cmds.append(cmd)
        return WheelCommand(out[0], out[1], cmds[0], cmds[1])
