"""Pictures of maps with trajectories on them (replay, simulator, exploration share them)."""

from botlab.viz.trajectories import TrajectoryStyle, draw_trajectories, save_trajectories_png

__all__ = ["TrajectoryStyle", "draw_trajectories", "save_trajectories_png"]
