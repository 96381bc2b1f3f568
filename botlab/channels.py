"""Channel names of the two MBot generations (COMPAT.md, Channels), as profiles.

F24 is the default; W20 is picked when a log carries its names (ODOMETRY,
MBOT_MOTOR_COMMAND). Code never spells a channel name: it asks a profile.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from collections.abc import Iterable


@dataclass(frozen=True)
class ChannelProfile:
    name: str
    lidar: str = "LIDAR"
    odometry: str = "MBOT_ODOMETRY"
    odometry_reset: str = "MBOT_ODOMETRY_RESET"
    drive_command: str = "MBOT_VEL_CMD"
    encoders: str = "MBOT_ENCODERS"
    imu: str = "MBOT_IMU"
    timesync: str = "MBOT_TIMESYNC"
    slam_pose: str = "SLAM_POSE"
    slam_map: str = "SLAM_MAP"
    slam_map_delta: str = "SLAM_MAP_DELTA"  # botlab: the changed part of SLAM_MAP between snapshots
    slam_particles: str = "SLAM_PARTICLES"
    slam_status: str = "SLAM_STATUS"
    controller_path: str = "CONTROLLER_PATH"
    exploration_status: str = "EXPLORATION_STATUS"
    true_pose: str = "TRUE_POSE"
    system_reset: str = "MBOT_SYSTEM_RESET"
    path_request: str = "PATH_REQUEST"
    motor_pwm_cmd: str = "MBOT_MOTOR_PWM_CMD"
    motor_vel_cmd: str = "MBOT_MOTOR_VEL_CMD"
    motor_vel: str = "MBOT_MOTOR_VEL"
    motor_pwm: str = "MBOT_MOTOR_PWM"
    body_vel: str = "MBOT_VEL"
    apriltags: str = "MBOT_APRILTAG_ARRAY"              # tag poses in the camera frame (mbot_apriltag_array_t)
    apriltags_world: str = "MBOT_APRILTAG_ARRAY_WORLD"  # the same tags in the world (SLAM) frame
    camera_jpeg: str = "MBOT_CAMERA_JPEG"              # JPEG frames for viewers (botlab_msgs.camera_jpeg_t)
    # The fork lift (motor index 2), botlab's own: point3D_t (z = fork height, m) to go to a height,
    # timestamp_t to home against the bottom stop, botlab_msgs.lift_state_t out of the bridge.
    lift_command: str = "MBOT_LIFT_CMD"
    lift_home: str = "MBOT_LIFT_HOME"
    # Exploration paused and resumed (botlab's own, timestamp_t each): the explorer stops the robot and its
    # clocks (no goal times out while paused), then plans afresh.
    exploration_pause: str = "EXPLORATION_PAUSE"
    exploration_resume: str = "EXPLORATION_RESUME"
    lift_state: str = "MBOT_LIFT_STATE"
    heavy_lift_status: str = "HEAVY_LIFT_STATUS"  # botlab_msgs.heavy_lift_status_t
    lidar_clockwise: bool = False
    """The generation's lidar convention (COMPAT.md): W20 ray angle = pose.theta - thetas[i], whatever order
    the thetas come in; F24 pose.theta + thetas[i]."""

    def roles(self) -> dict[str, str]:
        """Role -> channel name, for every role of this profile."""
        return {f.name: getattr(self, f.name) for f in fields(self) if f.name not in ("name", "lidar_clockwise")}

    def role_of(self, channel: str) -> str | None:
        """The role a channel name plays in this profile ('odometry' for ODOMETRY in W20), or None."""
        for role, name in self.roles().items():
            if name == channel:
                return role
        return None


F24 = ChannelProfile(name="F24")
W20 = ChannelProfile(
    name="W20",
    odometry="ODOMETRY",
    odometry_reset="RESET_ODOMETRY",
    drive_command="MBOT_MOTOR_COMMAND",
    path_request="BOTGUI_GOAL",
    lidar_clockwise=True,
)
PROFILES = {"F24": F24, "W20": W20}

# Channels that only one generation uses: their presence in a log decides the profile.
_W20_ONLY = {"ODOMETRY", "MBOT_MOTOR_COMMAND", "RESET_ODOMETRY"}
_F24_ONLY = {"MBOT_ODOMETRY", "MBOT_VEL_CMD", "MBOT_ODOMETRY_RESET", "SLAM_STATUS", "MBOT_SYSTEM_RESET"}


def detect_profile(channels: Iterable[str]) -> ChannelProfile:
    """The profile whose generation-specific channels the given channel names use (F24 on a tie)."""
    names = set(channels)
    return W20 if len(names & _W20_ONLY) > len(names & _F24_ONLY) else F24


def explain_profile(channels: Iterable[str]) -> tuple[ChannelProfile, list[str]]:
    """detect_profile, plus the generation-specific channel names that decided it (sorted)."""
    names = set(channels)
    profile = detect_profile(names)
    evidence = names & (_W20_ONLY if profile is W20 else _F24_ONLY)
    return profile, sorted(evidence)


def get_profile(name: str) -> ChannelProfile:
    try:
        return PROFILES[name.upper()]
    except KeyError:
        from botlab.errors import BotlabError

        raise BotlabError(f"unknown channel profile {name!r}; choose one of {', '.join(PROFILES)}") from None
