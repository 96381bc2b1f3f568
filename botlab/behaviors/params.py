"""Heavy Lift parameters: `[heavy_lift]` in a TOML file (nested `[heavy_lift.planner]`)."""

from __future__ import annotations

from dataclasses import dataclass, field

from botlab.planning.params import PlannerParams
from botlab.robot import MBOT


def _planner() -> PlannerParams:
    # the forks reach 0.16 m ahead of the axle and sweep a 0.162 m circle when turning in place
    return PlannerParams(robot_radius=0.18)


@dataclass(frozen=True)
class HeavyLiftParams:
    cubes_wanted: int = 3
    """Stack this many cubes, then stop (COMPLETED)."""
    drop_x: float = 0.0
    drop_y: float = 0.0
    """The drop zone's centre (m, map frame): the stack is built there."""
    planner: PlannerParams = field(default_factory=_planner)
    cube_size: float = 0.038
    """Edge of the cubes (m): the stack's height and the cube centre behind a tag."""
    pre_grasp_distance: float = 0.42
    """The A* leg ends with the robot's centre this far in front of the cube's face-centre line (m)."""
    grasp_distance: float = 0.117
    """Robot centre to cube centre when the cube sits on the forks against the carriage face (m): fork base
    0.100 + half a cube, less 2 mm so the face squares the cube."""
    blind_distance: float = 0.30
    """Closer than this the tag leaves the camera's view: the last estimate guides the drive-in (m)."""
    servo_speed: float = 0.10
    """Forward speed of the visual-servo approach and of the drive-in (m/s)."""
    servo_turn_gain: float = 2.0
    """Turn rate per radian of bearing error to the servo's aim point (1/s)."""
    servo_lookahead: float = 0.12
    """The aim point lies this far ahead of the robot along the approach line (m)."""
    back_out_distance: float = 0.25
    """After setting a cube down, reverse this far before turning (m)."""
    verify_back_distance: float = 0.15
    """After lifting, reverse this far and look: a cube still on the floor there was not picked up (m)."""
    carry_height: float = 0.02
    """Fork height while carrying (m)."""
    stack_clearance: float = 0.015
    """The carried cube's bottom this far above the stack's top while moving over it (m)."""
    set_down_depth: float = 0.002
    """Lower the forks this far below the stack's top so that the cube settles on it (m)."""
    tag_lost_s: float = 1.5
    """A tag not seen for this long while servoing (before the blind part) is lost: search again."""
    cube_jump: float = 0.08
    """A cube seen this far from its estimate has been moved: the estimate restarts there (m)."""
    max_attempts: int = 3
    """Approaches of one cube before it is given up as unreachable."""
    leg_timeout_s: float = 45.0
    """A path leg or a servo that takes longer than this has failed."""
    leg_stall_s: float = 3.0
    """A leg at rest away from its goal this long after it started has ended short: it failed."""
    max_leg_resends: int = 20
    """A leg on which the robot never moves is sent again (a controller still starting) up to this many times,
    leg_stall_s apart, before the behaviour fails for want of a controller."""
    arrive_distance: float = 0.06
    arrive_heading: float = 0.05
    """An A* leg has arrived within this distance (m) and heading (rad) of its goal, the robot at rest."""
    spin_speed: float = 0.8
    """Turn rate while looking around for tags (rad/s)."""
    search_timeout_s: float = 240.0
    """Searching this long in one go without finding a cube to fetch: FAILED (with what was given up)."""
    viewpoint_spacing: float = 0.7
    """Search viewpoints lie on a lattice this coarse over the known free space (m)."""
    wall_margin: float = 0.02
    """Direct driving stops when the body comes within robot radius + this of a mapped obstacle (m)."""
    robot_radius: float = MBOT.radius
    """The body's radius for the direct-driving wall check (m); the planner's band is `planner.robot_radius`."""
    max_accel: float = 0.5
    """Rate limit of the direct commands (m/s^2; the turn rate 4x this in rad/s^2)."""
    pose_lag_s: float = 0.5
    """Poses older than this (behind the other messages' time) are stale: direct driving stops until SLAM
    catches up; a tag frame newer than the latest pose by less than this uses it while the robot is at rest."""
    status_period_us: int = 500_000
