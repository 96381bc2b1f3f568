"""Payloads of the serial link: the packed little-endian C structs of COMPAT.md <-> LCM messages.

The board does not speak LCM encoding; it sends its C structs raw
(`__attribute__((packed))`, little-endian). Each topic maps to one struct layout and
one mbot_lcm_msgs type; `pack(topic, msg)` and `unpack(topic, payload)` convert.
"""

from __future__ import annotations

import struct
from typing import Any, NamedTuple
from collections.abc import Callable

from botlab.msgs.mbot_lcm_msgs import (
    mbot_analog_t,
    mbot_encoders_t,
    mbot_imu_t,
    mbot_motor_pwm_t,
    mbot_motor_vel_t,
    pose2D_t,
    timestamp_t,
    twist2D_t,
)
from firmware_bridge import topics as T


class PayloadError(ValueError):
    """A payload of the wrong size for its topic, or a topic with no known struct."""


class Layout(NamedTuple):
    struct: struct.Struct
    msg_type: type
    to_tuple: Callable[[Any], tuple]
    from_tuple: Callable[[tuple], Any]


def _timestamp_from(v: tuple) -> timestamp_t:
    m = timestamp_t()
    (m.utime,) = v
    return m


def _pose_from(v: tuple) -> pose2D_t:
    m = pose2D_t()
    m.utime, m.x, m.y, m.theta = v
    return m


def _twist_from(v: tuple) -> twist2D_t:
    m = twist2D_t()
    m.utime, m.vx, m.vy, m.wz = v
    return m


def _pwm_from(v: tuple) -> mbot_motor_pwm_t:
    m = mbot_motor_pwm_t()
    m.utime = v[0]
    m.pwm = list(v[1:4])
    return m


def _vel_from(v: tuple) -> mbot_motor_vel_t:
    m = mbot_motor_vel_t()
    m.utime = v[0]
    m.velocity = list(v[1:4])
    return m


def _enc_from(v: tuple) -> mbot_encoders_t:
    m = mbot_encoders_t()
    m.utime = v[0]
    m.ticks = list(v[1:4])
    m.delta_ticks = list(v[4:7])
    m.delta_time = v[7]
    return m


def _imu_from(v: tuple) -> mbot_imu_t:
    m = mbot_imu_t()
    m.utime = v[0]
    m.gyro = list(v[1:4])
    m.accel = list(v[4:7])
    m.mag = list(v[7:10])
    m.angles_rpy = list(v[10:13])
    m.angles_quat = list(v[13:17])
    m.temp = v[17]
    return m


def _analog_from(v: tuple) -> mbot_analog_t:
    m = mbot_analog_t()
    m.utime = v[0]
    m.raw = list(v[1:5])
    m.volts = list(v[5:9])
    return m


_TIMESTAMP = Layout(struct.Struct("<q"), timestamp_t, lambda m: (m.utime,), _timestamp_from)
_POSE = Layout(struct.Struct("<q3f"), pose2D_t, lambda m: (m.utime, m.x, m.y, m.theta), _pose_from)
_TWIST = Layout(struct.Struct("<q3f"), twist2D_t, lambda m: (m.utime, m.vx, m.vy, m.wz), _twist_from)
_PWM = Layout(struct.Struct("<q3f"), mbot_motor_pwm_t, lambda m: (m.utime, *m.pwm[:3]), _pwm_from)
_VEL = Layout(struct.Struct("<q3f"), mbot_motor_vel_t, lambda m: (m.utime, *m.velocity[:3]), _vel_from)
_ENC = Layout(
    struct.Struct("<q3q3ii"),
    mbot_encoders_t,
    lambda m: (m.utime, *m.ticks[:3], *m.delta_ticks[:3], m.delta_time),
    _enc_from,
)
_IMU = Layout(
    struct.Struct("<q3f3f3f3f4ff"),
    mbot_imu_t,
    lambda m: (m.utime, *m.gyro[:3], *m.accel[:3], *m.mag[:3], *m.angles_rpy[:3], *m.angles_quat[:4], m.temp),
    _imu_from,
)
_ANALOG = Layout(struct.Struct("<q4h4f"), mbot_analog_t, lambda m: (m.utime, *m.raw[:4], *m.volts[:4]), _analog_from)

#: topic id -> struct layout and message type
LAYOUTS: dict[int, Layout] = {
    T.MBOT_TIMESYNC: _TIMESTAMP,
    T.MBOT_ODOMETRY: _POSE,
    T.MBOT_ODOMETRY_RESET: _POSE,
    T.MBOT_VEL_CMD: _TWIST,
    T.MBOT_IMU: _IMU,
    T.MBOT_ENCODERS: _ENC,
    T.MBOT_ENCODERS_RESET: _ENC,
    T.MBOT_ANALOG_IN: _ANALOG,
    T.MBOT_MOTOR_PWM_CMD: _PWM,
    T.MBOT_MOTOR_VEL_CMD: _VEL,
    T.MBOT_MOTOR_VEL: _VEL,
    T.MBOT_MOTOR_PWM: _PWM,
    T.MBOT_VEL: _TWIST,
}

assert all(LAYOUTS[t].struct.size == T.PAYLOAD_SIZES[t] for t in LAYOUTS)


def _layout(topic: int) -> Layout:
    try:
        return LAYOUTS[topic]
    except KeyError:
        raise PayloadError(f"no payload layout for topic {topic}") from None


def pack(topic: int, msg: Any) -> bytes:
    """The packed little-endian struct of `msg` for `topic` (floats rounded to float32)."""
    layout = _layout(topic)
    try:
        return layout.struct.pack(*layout.to_tuple(msg))
    except (struct.error, TypeError, AttributeError) as exc:
        raise PayloadError(f"cannot pack {type(msg).__name__} for topic {topic}: {exc}") from None


def unpack(topic: int, payload: bytes) -> Any:
    """The mbot_lcm_msgs message a topic's payload carries; PayloadError on a wrong size."""
    layout = _layout(topic)
    if len(payload) != layout.struct.size:
        raise PayloadError(f"topic {topic} payload is {len(payload)} bytes, expected {layout.struct.size}")
    return layout.from_tuple(layout.struct.unpack(payload))


# Convenience builders used by the bridge and the simulator.
def timesync(utime: int) -> bytes:
    return _TIMESTAMP.struct.pack(int(utime))


def motor_pwm(utime: int, left: float, right: float, third: float = 0.0) -> bytes:
    return _PWM.struct.pack(int(utime), float(left), float(right), float(third))


def encoders(utime: int, ticks: tuple, delta_ticks: tuple, delta_time: int) -> bytes:
    return _ENC.struct.pack(int(utime), *ticks[:3], *delta_ticks[:3], int(delta_time))
