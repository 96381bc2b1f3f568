"""Planning and exploration: obstacle distances, A* with pruning, frontiers, the explore-and-return node.

Public names load on first use (botlab.faces), so importing botlab.planning.params
does not pull in numba or OpenCV.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from botlab.faces import lazy_face

__all__, __getattr__, __dir__ = lazy_face(__name__, {
    "DistanceGrid": "botlab.planning.distances",
    "obstacle_distances": "botlab.planning.distances",
    "PlanResult": "botlab.planning.astar",
    "Planner": "botlab.planning.astar",
    "plan_path": "botlab.planning.astar",
    "Frontier": "botlab.planning.frontiers",
    "FrontierFinder": "botlab.planning.frontiers",
    "FrontierResult": "botlab.planning.frontiers",
    "find_frontiers": "botlab.planning.frontiers",
    "FrontierView": "botlab.planning.frontier_view",
    "ExplorerNode": "botlab.planning.explorer",
    "ExplorerParams": "botlab.planning.params",
    "FrontierParams": "botlab.planning.params",
    "PlannerParams": "botlab.planning.params",
})

if TYPE_CHECKING:
    from botlab.planning.astar import Planner, PlanResult, plan_path
    from botlab.planning.distances import DistanceGrid, obstacle_distances
    from botlab.planning.explorer import ExplorerNode
    from botlab.planning.frontier_view import FrontierView
    from botlab.planning.frontiers import Frontier, FrontierFinder, FrontierResult, find_frontiers
    from botlab.planning.params import ExplorerParams, FrontierParams, PlannerParams
