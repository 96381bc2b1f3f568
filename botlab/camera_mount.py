"""Where the MBot's camera sits on the robot, and the rotation between its frame and the robot's.

Camera frame: OpenCV's (x right, y down, z along the optical axis). Robot frame: x
forward, y left, z up, origin on the floor under the wheel axle's centre. The camera
looks forward, pitched down by `pitch` so that it sees cubes on the floor in front of
the forks and is not blocked by the lift at its lowest (the team report's layout).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class CameraMount:
    x: float = 0.06       # m forward of the axle
    y: float = 0.0        # m to the left
    z: float = 0.12       # m above the floor
    pitch: float = math.radians(18.0)   # rad, down from the horizontal
    fx: float = 1266.2    # px: the report's intrinsics at 1280 x 720 (for field of view and tag pixel size)
    width: int = 1280
    height: int = 720

    def rotation(self) -> np.ndarray:
        """R (3x3): camera-frame vectors to robot-frame vectors (columns: the camera axes in the robot frame)."""
        cp, sp = math.cos(self.pitch), math.sin(self.pitch)
        x_cam = (0.0, -1.0, 0.0)
        y_cam = (-sp, 0.0, -cp)
        z_cam = (cp, 0.0, -sp)
        return np.array([x_cam, y_cam, z_cam]).T

    def translation(self) -> np.ndarray:
        return np.array([self.x, self.y, self.z])

    @property
    def half_fov(self) -> tuple[float, float]:
        """Half the horizontal and vertical field of view (rad)."""
        return math.atan(self.width / 2 / self.fx), math.atan(self.height / 2 / self.fx)


CAMERA_MOUNT = CameraMount()
