"""Which message types a channel may carry, by its role in either profile (COMPAT.md): the fingerprint check.

A valid message of another type on a channel (a pose on LIDAR, a path on the drive
command) decodes fine and then crashes the node that reads the wrong fields: the wire
layer drops it. A channel with no role (a custom pose channel) takes any known type.
"""

from __future__ import annotations

from functools import cache

from botlab.channels import PROFILES
from botlab.msgs import registry

# role -> type names (F24 first; the W20 names on the same role)
ROLE_TYPES: dict[str, tuple[str, ...]] = {
    "lidar": ("mbot_lcm_msgs.lidar_t",),
    "odometry": ("mbot_lcm_msgs.pose2D_t", "mbot_classic.odometry_t", "mbot_classic.pose_xyt_t"),
    "odometry_reset": ("mbot_lcm_msgs.pose2D_t", "mbot_classic.reset_odometry_t"),
    "drive_command": ("mbot_lcm_msgs.twist2D_t", "mbot_classic.mbot_motor_command_t"),
    "encoders": ("mbot_lcm_msgs.mbot_encoders_t", "mbot_classic.mbot_encoder_t", "mbot_classic.mbot_encoder_2017_t"),
    "imu": ("mbot_lcm_msgs.mbot_imu_t", "mbot_classic.mbot_imu_t"),
    "timesync": ("mbot_lcm_msgs.timestamp_t",),
    "slam_pose": ("mbot_lcm_msgs.pose2D_t", "mbot_classic.pose_xyt_t"),
    "slam_map": ("mbot_lcm_msgs.occupancy_grid_t", "mbot_classic.occupancy_grid_slam_t"),
    "slam_particles": ("mbot_lcm_msgs.particles_t",),
    "slam_status": ("mbot_lcm_msgs.slam_status_t",),
    "controller_path": ("mbot_lcm_msgs.path2D_t", "mbot_classic.robot_path_t"),
    "exploration_status": ("mbot_lcm_msgs.exploration_status_t", "mbot_classic.exploration_status_t"),
    "true_pose": ("mbot_lcm_msgs.pose2D_t", "mbot_classic.pose_xyt_t"),
    "system_reset": ("mbot_lcm_msgs.mbot_slam_reset_t",),
    "path_request": ("mbot_lcm_msgs.planner_request_t", "mbot_lcm_msgs.pose2D_t", "mbot_classic.pose_xyt_t"),
    "motor_pwm_cmd": ("mbot_lcm_msgs.mbot_motor_pwm_t",),
    "motor_vel_cmd": ("mbot_lcm_msgs.mbot_motor_vel_t",),
    "motor_vel": ("mbot_lcm_msgs.mbot_motor_vel_t",),
    "motor_pwm": ("mbot_lcm_msgs.mbot_motor_pwm_t",),
    "body_vel": ("mbot_lcm_msgs.twist2D_t",),
    "apriltags": ("mbot_lcm_msgs.mbot_apriltag_array_t",),
    "apriltags_world": ("mbot_lcm_msgs.mbot_apriltag_array_t",),
    "camera_jpeg": ("botlab_msgs.camera_jpeg_t",),
    "lift_command": ("mbot_lcm_msgs.point3D_t",),
    "lift_home": ("mbot_lcm_msgs.timestamp_t",),
    "exploration_pause": ("mbot_lcm_msgs.timestamp_t",),
    "exploration_resume": ("mbot_lcm_msgs.timestamp_t",),
    "lift_state": ("botlab_msgs.lift_state_t",),
    "heavy_lift_status": ("botlab_msgs.heavy_lift_status_t",),
}


def roles_of(channel: str) -> set[str]:
    """The roles a channel name plays in any profile (usually one)."""
    return {role for p in PROFILES.values() if (role := p.role_of(channel)) is not None}


@cache
def accepted_fingerprints(channel: str) -> frozenset[bytes] | None:
    """Fingerprints a channel may carry, or None when any known type will do (a channel with no role)."""
    roles = roles_of(channel)
    if not roles:
        return None
    out = set()
    for role in roles:
        for name in ROLE_TYPES.get(role, ()):
            out.add(registry.type_named(name)._get_packed_fingerprint())
    return frozenset(out) if out else None


def expected_names(channel: str) -> str:
    roles = roles_of(channel)
    return ", ".join(n.split(".")[1] for role in sorted(roles) for n in ROLE_TYPES.get(role, ()))
