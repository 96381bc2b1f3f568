"""Controller parameters: one dataclass per controller, nested under `[controller]` in a TOML file.

Defaults are sized for the MBot Classic (wheel radius 0.042 m, about 0.5 m/s top
wheel speed) and shared by both controllers where they mean the same thing
(speed caps, acceleration limits), so that comparing RTR and pure pursuit is fair.
The report (section II.A.4) gives RTR's control law but not its gains; the gains
here were tuned in the simulator.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class RTRParams:
    """Rotate-translate-rotate (report eq. 3): w = Kw*alpha, v = Kv*d, then w = Kw*beta."""

    kw: float = 3.0  # 1/s, angular gain on alpha (rotate / heading correction) and beta (final rotation)
    kv: float = 1.5  # 1/s, linear gain on the distance d to the waypoint
    max_linear_speed: float = 0.3  # m/s, speed cap while translating
    max_angular_speed: float = 2.0  # rad/s, cap on every rotation
    min_linear_speed: float = 0.04  # m/s, floor while translating, so v = Kv*d reaches the tolerance in finite time
    min_angular_speed: float = 0.3  # rad/s, floor while rotating in place, for the same reason
    position_tolerance: float = 0.02  # m, a waypoint is reached within this distance
    heading_tolerance: float = 0.03  # rad, a rotation in place ends within this angle
    realign_angle: float = 0.5  # rad, while driving, |alpha| beyond this goes back to rotating in place
    start_skip_distance: float = 0.1  # m, a new path passing this near the robot is joined where it passes


@dataclass
class PurePursuitParams:
    """Regulated pure pursuit (Macenski et al. 2023, Nav2's regulated_pure_pursuit) sized for the MBot."""

    desired_linear_speed: float = 0.3  # m/s, cruise speed (the same cap as RTR's)
    max_angular_speed: float = 2.0  # rad/s
    lookahead_time: float = 0.8  # s, lookahead distance = speed * lookahead_time ...
    min_lookahead: float = 0.15  # m ... clamped to [min_lookahead, max_lookahead]
    max_lookahead: float = 0.35  # m
    regulated_min_radius: float = 0.15  # m, below this turning radius the speed scales down by radius/this
    min_regulated_speed: float = 0.06  # m/s, floor of the curvature and approach regulation
    approach_distance: float = 0.25  # m, within this path length of the goal the speed scales down
    rotate_to_heading_angle: float = 0.8  # rad, heading error to the lookahead point beyond which it turns in place
    rotate_exit_angle: float = 0.3  # rad, a turn in place goes on until the heading error is below this
    rotate_gain: float = 3.0  # 1/s, w = rotate_gain * heading error when turning in place
    min_angular_speed: float = 0.3  # rad/s, floor of an in-place rotation
    goal_tolerance: float = 0.02  # m, the goal position is reached within this distance
    heading_tolerance: float = 0.03  # rad, the final heading is reached within this angle
    search_window: float = 0.6  # m of path ahead of the last closest point in which the closest point is searched


@dataclass
class ControllerParams:
    """The controller node: which controller, where the pose comes from, safety timeouts, limits."""

    controller: str = "auto"  # "auto" (pure pursuit for paths of more than two poses, else RTR), "pp" or "rtr"
    pose_channel: str = ""  # channel of the global pose; empty means the profile's SLAM_POSE
    use_odometry: bool = True  # control on odometry, corrected by the latest global pose (the original's scheme)
    slam_timeout: float = 0.3  # s of message time without a global pose after which odometry alone is used
    stale_pose: float = 0.5  # s of message time without any pose after which commands are zero
    # s without the global pose, once one was heard, after which the robot stops until it returns
    # (a crashed SLAM must not leave the robot dead-reckoning through a map frame it no longer
    # tracks); 0 keeps driving on odometry alone. Odometry-only runs (no SLAM ever) are unaffected.
    slam_lost_stop: float = 1.0
    max_linear_accel: float = 1.0  # m/s^2, limit on the change of commanded v (both ways)
    max_angular_accel: float = 8.0  # rad/s^2, limit on the change of commanded w (both ways)
    max_step: float = 0.1  # s, longest time step credited to the acceleration limits (after a gap)
    # the last clamp on every published command (NaN-safe: a non-finite command is zero); above both
    # controllers' own caps, so it only ever acts on a fault
    max_linear_speed: float = 0.5  # m/s
    max_angular_speed: float = 3.0  # rad/s
    rtr: RTRParams = field(default_factory=RTRParams)
    pure_pursuit: PurePursuitParams = field(default_factory=PurePursuitParams)
