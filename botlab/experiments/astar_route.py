"""A planner's path through a simulator world: botlab.planning's A* on the world's ground-truth grid."""

from __future__ import annotations

import dataclasses

import numpy as np

from botlab.errors import BotlabError
from botlab.planning import PlannerParams, plan_path

# Inflation for the route: the robot's radius (0.1 m) plus 0.1 m for following error and
# for pruned shortcuts, which may pass a wall end closer than the cells they replace.
ROUTE_INFLATION = 0.2  # m, PlannerParams.robot_radius
ROUTE_PRUNE_CLEARANCE = 0.25  # m, PlannerParams.prune_clearance


def plan_route(world, start_xy, goal_xy, meters_per_cell: float = 0.05) -> np.ndarray:
    """(n, 3) poses of the A* path from start to goal on `world` rasterized at `meters_per_cell`."""
    params = dataclasses.replace(PlannerParams(), robot_radius=ROUTE_INFLATION, prune_clearance=ROUTE_PRUNE_CLEARANCE)
    result = plan_path(world.rasterize(meters_per_cell), tuple(start_xy), tuple(goal_xy), params)
    if not result.ok:
        raise BotlabError(f"A* found no path from {tuple(start_xy)} to {tuple(goal_xy)}: {result.reason}")
    return np.asarray(result.poses, dtype=np.float64)
