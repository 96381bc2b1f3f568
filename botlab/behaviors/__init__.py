"""Behaviours for the course's events, as nodes: the Heavy Lift state machine and what it needs."""

from botlab.behaviors.cube_tracker import CubeTracker, TrackedCube
from botlab.behaviors.heavy_lift import STATE_NAMES, HeavyLiftNode
from botlab.behaviors.params import HeavyLiftParams

__all__ = ["CubeTracker", "HeavyLiftNode", "HeavyLiftParams", "STATE_NAMES", "TrackedCube"]
