"""Pose-graph SLAM (`--backend graph`): scan-to-submap matching, loop closure, sparse optimisation."""

from botlab.slam.graph.backend import GraphSlam
from botlab.slam.graph.params import GraphParams
from botlab.slam.graph.pose_graph import Edge, PoseGraph

__all__ = ["Edge", "GraphParams", "GraphSlam", "PoseGraph"]
