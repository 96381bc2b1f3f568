"""One object per MBot software generation: the message types a node sends, built in one place.

F24 (mbot_lcm_msgs) and W20 (the classic mbot types) name their channels apart (botlab.channels)
and also speak different types for the same thing: a drive command is twist2D_t or
mbot_motor_command_t, a path path2D_t or robot_path_t, a goal planner_request_t or a bare
pose, the exploration status carries a team number only in W20. Nodes ask their profile's
`generation(profile)` for the message and never test the profile's name themselves.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

from botlab.channels import ChannelProfile
from botlab.msgs import mbot_classic as classic
from botlab.msgs import mbot_lcm_msgs as f24


class Generation:
    """What F24 sends; W20 overrides what differs."""

    name = "F24"
    drive_type: type = f24.twist2D_t
    path_type: type = f24.path2D_t
    pose_type: type = f24.pose2D_t
    status_type: type = f24.exploration_status_t

    def drive_command(self, utime: int, v: float, w: float):
        msg = self.drive_type()
        msg.utime, msg.vx, msg.vy, msg.wz = int(utime), float(v), 0.0, float(w)
        return msg

    @staticmethod
    def drive_of(msg) -> tuple[float, float]:
        """(forward m/s, turn rad/s) of a drive command of either generation (the bridge takes both)."""
        if hasattr(msg, "trans_v"):
            return float(msg.trans_v), float(msg.angular_v)
        return float(msg.vx), float(msg.wz)

    def pose(self, utime: int, x: float, y: float, theta: float):
        msg = self.pose_type()
        msg.utime, msg.x, msg.y, msg.theta = int(utime), float(x), float(y), float(theta)
        return msg

    def path(self, utime: int, poses: Iterable) -> object:
        """CONTROLLER_PATH of (x, y, theta) poses; one pose means "no path": the controller stops."""
        msg = self.path_type()
        msg.utime = int(utime)
        msg.path = [self.pose(utime, x, y, t) for x, y, t in poses]
        msg.path_length = len(msg.path)
        return msg

    def goal_request(self, utime: int, x: float, y: float, theta: float | None):
        """A planned goal: planner_request_t with NaN heading for "no final heading wanted"."""
        goal = self.pose(utime, x, y, math.nan if theta is None else theta)
        msg = f24.planner_request_t()
        msg.utime, msg.goal, msg.require_plan = int(utime), goal, True
        return msg

    def exploration_status(self, utime: int, state: int, status: int, team_number: int = 0):
        msg = self.status_type()
        msg.utime, msg.state, msg.status = int(utime), int(state), int(status)
        return msg


    # ---- what the bridge publishes from the board's frames
    def imu(self, frame):
        """MBOT_IMU from the board's mbot_imu_t (F24 passes it on as it is)."""
        return frame

    def wheel_state(self, profile: ChannelProfile, state: WheelState) -> list[tuple[str, object]]:
        """(channel, message) of one encoder step: encoders, wheel speeds and duties, body velocity, odometry."""
        utime = int(state.utime)
        vel = f24.mbot_motor_vel_t()
        vel.utime, vel.velocity = utime, [state.speeds[0], state.speeds[1], 0.0]
        pwm = f24.mbot_motor_pwm_t()
        pwm.utime, pwm.pwm = utime, [state.duties[0], state.duties[1], 0.0]
        return [(profile.encoders, state.frame), (profile.motor_vel, vel), (profile.motor_pwm, pwm),
                (profile.body_vel, self.drive_command(utime, *state.body)),
                (profile.odometry, self.pose(utime, *state.pose))]


@dataclass(frozen=True)
class WheelState:
    """One encoder step as the bridge saw it, in SI units; `frame` is the board's mbot_encoders_t."""

    frame: Any
    ticks: tuple[int, int]          # the ticks, signed as the robot drives (encoder polarity applied)
    dticks: tuple[int, int]
    speeds: tuple[float, float]     # wheel speeds, rad/s
    cmd_speeds: tuple[float, float]  # commanded wheel speeds, rad/s
    duties: tuple[float, float]
    body: tuple[float, float]       # forward m/s, turn rad/s
    pose: tuple[float, float, float]
    wheel_radius: float

    @property
    def utime(self) -> int:
        return int(self.frame.utime)


class ClassicGeneration(Generation):
    """W20: the classic types (mbot_classic)."""

    name = "W20"
    drive_type = classic.mbot_motor_command_t
    path_type = classic.robot_path_t
    pose_type = classic.pose_xyt_t
    status_type = classic.exploration_status_t

    def drive_command(self, utime: int, v: float, w: float):
        msg = self.drive_type()
        msg.utime, msg.trans_v, msg.angular_v = int(utime), float(v), float(w)
        return msg

    def goal_request(self, utime: int, x: float, y: float, theta: float | None):
        """BOTGUI_GOAL: a bare pose (W20 has no planner request; heading 0 when none is wanted)."""
        return self.pose(utime, x, y, 0.0 if theta is None else theta)

    def exploration_status(self, utime: int, state: int, status: int, team_number: int = 0):
        msg = super().exploration_status(utime, state, status)
        msg.team_number = int(team_number)
        return msg

    def imu(self, frame):
        out = classic.mbot_imu_t()
        out.utime, out.gyro, out.accel, out.mag = frame.utime, list(frame.gyro), list(frame.accel), list(frame.mag)
        out.tb_angles, out.temp = list(frame.angles_rpy), frame.temp
        return out

    def wheel_state(self, profile: ChannelProfile, state: WheelState) -> list[tuple[str, object]]:
        """The classic three: mbot_encoder_t (16-bit deltas), MBOT_WHEEL_CTRL (speeds in m/s), odometry_t."""
        utime = state.utime
        enc = classic.mbot_encoder_t()
        enc.utime = utime
        enc.leftticks, enc.rightticks = int(state.ticks[0]), int(state.ticks[1])
        enc.left_delta, enc.right_delta = (max(-32768, min(32767, int(d))) for d in state.dticks)
        r = state.wheel_radius
        ctrl = classic.mbot_wheel_ctrl_t()
        ctrl.utime = utime
        ctrl.left_motor_pwm, ctrl.right_motor_pwm = state.duties
        ctrl.left_motor_vel_cmd, ctrl.right_motor_vel_cmd = state.cmd_speeds[0] * r, state.cmd_speeds[1] * r
        ctrl.left_motor_vel, ctrl.right_motor_vel = state.speeds[0] * r, state.speeds[1] * r
        odo = classic.odometry_t()
        odo.utime, odo.x, odo.y, odo.theta = utime, *state.pose
        return [(profile.encoders, enc), ("MBOT_WHEEL_CTRL", ctrl), (profile.odometry, odo)]


_GENERATIONS = {"F24": Generation(), "W20": ClassicGeneration()}


def generation(profile: ChannelProfile | str) -> Generation:
    """The message generation of a channel profile (or its name)."""
    name = profile if isinstance(profile, str) else profile.name
    return _GENERATIONS[name.upper()]
