"""Planning and exploration: obstacle distances, A* with pruning, frontiers, the explore-and-return node.

Heavy pieces (numba kernels, OpenCV) load with the modules that use them.
"""

from botlab.planning.astar import PlanResult, Planner, plan_path
from botlab.planning.distances import DistanceGrid, obstacle_distances
from botlab.planning.params import ExplorerParams, FrontierParams, PlannerParams

__all__ = [
    "DistanceGrid", "ExplorerParams", "FrontierParams", "PlanResult", "Planner", "PlannerParams",
    "obstacle_distances", "plan_path",
]
