"""MBOT_APRILTAG_ARRAY read for behaviours: each detection as a tag centre and face normal in the robot frame.

The message itself (camera-frame tag poses, solvePnP IPPE_SQUARE's tag frame: x right,
y up, z out of the face) is converted in one place, botlab.vision.messages; the camera
mount is botlab.vision.mount's. Any tag source plugs in: the vision node on a camera
(real or the simulated one) or the simulator's ground-truth tag sensor.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from botlab.vision.messages import poses_from_array
from botlab.vision.mount import CameraMount


class TagObservation(NamedTuple):
    """One tag seen from the robot: its centre and its face's outward normal (yaw), in the robot frame."""

    tag_id: int
    x: float
    y: float
    z: float
    normal_yaw: float
    distance: float      # from the camera (m)


def observations(msg, mount: CameraMount | None = None) -> list[TagObservation]:
    """The detections of an MBOT_APRILTAG_ARRAY message in the robot frame; malformed ones are skipped."""
    robot_from_camera = (mount or CameraMount()).robot_from_camera()
    out = []
    for tag_id, camera_from_tag in poses_from_array(msg):
        if camera_from_tag[2, 3] <= 0:
            continue  # behind the camera: not a detection
        T = robot_from_camera @ camera_from_tag
        normal = T[:3, 2]
        if math.hypot(normal[0], normal[1]) < 0.3:
            continue  # a tag lying flat: not a cube's side
        out.append(TagObservation(int(tag_id), float(T[0, 3]), float(T[1, 3]), float(T[2, 3]),
                                  math.atan2(normal[1], normal[0]), float(np.linalg.norm(camera_from_tag[:3, 3]))))
    return out
