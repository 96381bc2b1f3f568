"""The simulated MBot: worlds of wall segments, physics, a virtual control board, a lidar, a camera.

World geometry loads at once (`from botlab.sim import load_world`); the node, its
parameters and the kinematic unicycle on first use (botlab.faces).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from botlab.faces import lazy_face
from botlab.sim.world import World, WorldFormatError, load_world, parse_world, world_names

_all, __getattr__, __dir__ = lazy_face(__name__, {
    "SimulatorNode": "botlab.sim.node",
    "SimParams": "botlab.sim.params",
    "UnicycleSimNode": "botlab.sim.kinematic",
    "VirtualBoard": "botlab.sim.board",
})
__all__ = sorted([*_all, "World", "WorldFormatError", "load_world", "parse_world", "world_names"])

if TYPE_CHECKING:
    from botlab.sim.board import VirtualBoard
    from botlab.sim.kinematic import UnicycleSimNode
    from botlab.sim.node import SimulatorNode
    from botlab.sim.params import SimParams
