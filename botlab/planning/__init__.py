"""Planning and exploration: obstacle distances, A* with pruning, frontiers, the explore-and-return node.

Public names load on first use (PEP 562), so importing botlab.planning.params does
not pull in numba or OpenCV.
"""

from __future__ import annotations

import importlib

_EXPORTS = {
    "DistanceGrid": "botlab.planning.distances",
    "obstacle_distances": "botlab.planning.distances",
    "PlanResult": "botlab.planning.astar",
    "Planner": "botlab.planning.astar",
    "plan_path": "botlab.planning.astar",
    "Frontier": "botlab.planning.frontiers",
    "FrontierFinder": "botlab.planning.frontiers",
    "FrontierResult": "botlab.planning.frontiers",
    "find_frontiers": "botlab.planning.frontiers",
    "ExplorerNode": "botlab.planning.explorer",
    "ExplorerParams": "botlab.planning.params",
    "FrontierParams": "botlab.planning.params",
    "PlannerParams": "botlab.planning.params",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'botlab.planning' has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)
