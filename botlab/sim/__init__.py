"""The simulated MBot: worlds of wall segments, physics, a virtual control board, a lidar.

World geometry is importable on its own (`from botlab.sim import load_world`); the
physics, board and node modules are imported by their own names.
"""

from botlab.sim.world import GridSpec, World, WorldFormatError, load_world, parse_world, world_names

__all__ = ["GridSpec", "World", "WorldFormatError", "load_world", "parse_world", "world_names"]
