"""Pose-graph SLAM parameters (TOML section [slam_graph]), defaults measured on the Intel dataset and the MBot logs."""

from __future__ import annotations

import math
from dataclasses import dataclass

from botlab.errors import BotlabError


@dataclass
class GraphParams:
    # --- matching grid ---
    resolution: float = 0.03
    """Cell size (m) of the matching grids (finer than the map: the refinement interpolates it)."""
    sigma: float = 0.04
    """Std dev (m) of a point about a wall in the matching grid."""
    max_match_range: float = 30.0
    """Scan points farther than this (m) are not matched (and not beyond the sensor's SLAM range)."""
    segment_gap: float = 0.3
    """Neighbouring beams whose points are closer than this (m; more at long range, see matching.py)
    are joined into a wall segment of the submap."""

    # --- front end: scan to local submap ---
    local_nodes: int = 12
    """The local submap holds the last this many nodes."""
    window_xy: float = 0.3
    """Search half-width (m) about the odometry prediction."""
    window_theta: float = math.radians(12.0)
    """Search half-width (rad) about the odometry prediction."""
    angle_step: float = math.radians(0.5)
    """Angle step (rad) of the correlative search (the refinement goes below it)."""
    wide_window_xy: float = 1.0
    """When the search scores below min_score: searched again this wide (m)..."""
    wide_window_theta: float = math.radians(35.0)
    """...and this wide (rad): odometry that slipped or jumped."""
    min_score: float = 0.35
    """Mean grid value per point (0..1) below which a match is not trusted."""
    refine_iterations: int = 20
    """Gauss-Newton steps of the refinement."""
    min_translation: float = 0.0
    """A scan adds a node only when the robot moved this far (m) or turned min_rotation since the last node."""
    min_rotation: float = 0.0

    # --- loop closure ---
    loop_min_separation: int = 25
    """Candidates are nodes at least this many nodes older."""
    loop_radius: float = 4.0
    """Candidates lie within this distance (m) of the new node's estimate..."""
    loop_radius_per_meter: float = 0.05
    """...plus this much per metre travelled since them (drift)."""
    loop_window_xy: float = 1.0
    """Search half-width (m) of a loop-closure match."""
    loop_window_theta: float = math.radians(20.0)
    """Search half-width (rad) of a loop-closure match."""
    loop_range: float = 12.0
    """Points of the new scan nearer than this (m) are matched for a loop closure (and the submap is cut
    to where they can land): smaller grids, and the near points are the sharp ones."""
    loop_submap_nodes: int = 5
    """A candidate's submap: it and this many nodes either side."""
    loop_min_score: float = 0.55
    """Mean grid value per point a loop-closure match needs."""
    loop_candidates: int = 2
    """At most this many candidates matched per new node (the nearest, spread along the trajectory)."""
    loop_skip_recent: int = 4
    """A candidate within loop_submap_nodes of a node closed from one of the last this many nodes is skipped."""
    loop_every: int = 2
    """Try loop closure every this many nodes."""

    # --- optimisation ---
    sigma_xy: float = 0.02
    """Std dev (m) of a matched edge."""
    sigma_theta: float = math.radians(0.5)
    """Std dev (rad) of a matched edge."""
    odometry_sigma_xy: float = 0.3
    """Std dev (m) of an edge from odometry alone (the match failed)."""
    odometry_sigma_theta: float = math.radians(10.0)
    cauchy_scale: float = 3.0
    """Cauchy kernel scale (in sigmas) on loop-closure edges: a wrong closure weighs little."""
    optimize_iterations: int = 3
    """Gauss-Newton iterations per optimisation (warm-started from the last; the end of a run does more)."""
    optimize_every: int = 10
    """Optimise at most every this many nodes, when closures were added since the last time."""

    final_iterations: int = 20
    """Gauss-Newton iterations at the end of the input."""

    # --- output ---
    max_map_range: float = 30.0
    """Rays are traced into the map up to this (m; and not beyond the sensor's SLAM range)."""
    max_pose_step_xy: float = 0.1
    """SLAM_POSE moves at most this far (m) per scan beyond the odometry after a closure moves the
    estimate, so the controller sees a continuous pose (the optimised trajectory is exact)."""
    max_pose_step_theta: float = math.radians(3.0)

    def validate(self) -> None:
        problems = []
        if not (self.resolution > 0 and self.sigma > 0 and self.max_match_range > 0):
            problems.append("resolution, sigma and max_match_range must be positive")
        if self.local_nodes < 1 or self.loop_submap_nodes < 0 or self.loop_candidates < 0 or self.loop_every < 1:
            problems.append("local_nodes and loop_every >= 1, loop_submap_nodes and loop_candidates >= 0")
        if not (self.window_xy >= 0 and self.window_theta >= 0 and self.angle_step > 0):
            problems.append("windows must be >= 0 and angle_step > 0")
        if not (self.sigma_xy > 0 and self.sigma_theta > 0 and self.odometry_sigma_xy > 0 and self.odometry_sigma_theta > 0):
            problems.append("edge sigmas must be positive")
        if problems:
            raise BotlabError("[slam_graph] " + "; ".join(problems))
