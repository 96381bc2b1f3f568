"""Topic ids of the serial link to the MBot control board and their LCM channel names (COMPAT.md).

The id is what travels in a frame; the channel name is the F24 LCM channel the
original bridge republishes it on. Code refers to topics by these constants only.
"""

from __future__ import annotations

MBOT_TIMESYNC = 201
MBOT_ODOMETRY = 210
MBOT_ODOMETRY_RESET = 211
MBOT_VEL_CMD = 214
MBOT_IMU = 220
MBOT_ENCODERS = 221
MBOT_ENCODERS_RESET = 222
MBOT_ANALOG_IN = 223
MBOT_MOTOR_PWM_CMD = 230
MBOT_MOTOR_VEL_CMD = 231
MBOT_MOTOR_VEL = 232
MBOT_MOTOR_PWM = 233
MBOT_VEL = 234

#: topic id -> F24 channel name
CHANNELS: dict[int, str] = {
    MBOT_TIMESYNC: "MBOT_TIMESYNC",
    MBOT_ODOMETRY: "MBOT_ODOMETRY",
    MBOT_ODOMETRY_RESET: "MBOT_ODOMETRY_RESET",
    MBOT_VEL_CMD: "MBOT_VEL_CMD",
    MBOT_IMU: "MBOT_IMU",
    MBOT_ENCODERS: "MBOT_ENCODERS",
    MBOT_ENCODERS_RESET: "MBOT_ENCODERS_RESET",
    MBOT_ANALOG_IN: "MBOT_ANALOG_IN",
    MBOT_MOTOR_PWM_CMD: "MBOT_MOTOR_PWM_CMD",
    MBOT_MOTOR_VEL_CMD: "MBOT_MOTOR_VEL_CMD",
    MBOT_MOTOR_VEL: "MBOT_MOTOR_VEL",
    MBOT_MOTOR_PWM: "MBOT_MOTOR_PWM",
    MBOT_VEL: "MBOT_VEL",
}

#: F24 channel name -> topic id
TOPICS: dict[str, int] = {name: tid for tid, name in CHANNELS.items()}

#: Payload size in bytes of each topic's packed little-endian C struct.
PAYLOAD_SIZES: dict[int, int] = {
    MBOT_TIMESYNC: 8,
    MBOT_ODOMETRY: 20,
    MBOT_ODOMETRY_RESET: 20,
    MBOT_VEL_CMD: 20,
    MBOT_IMU: 76,
    MBOT_ENCODERS: 48,
    MBOT_ENCODERS_RESET: 48,
    MBOT_ANALOG_IN: 32,
    MBOT_MOTOR_PWM_CMD: 20,
    MBOT_MOTOR_VEL_CMD: 20,
    MBOT_MOTOR_VEL: 20,
    MBOT_MOTOR_PWM: 20,
    MBOT_VEL: 20,
}

# Left motor index 0, right 1 (COMPAT.md, MBot Classic); index 2 drives the fork lift (botlab.lift_geometry).
LEFT = 0
RIGHT = 1
LIFT = 2
