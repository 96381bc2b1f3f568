"""Tag pose from its corners: cv2.solvePnP with IPPE_SQUARE (the planar-square solver), in the camera frame,
and in the world frame through the robot's 2-D pose and the camera mount."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from botlab.errors import BotlabError
from botlab.vision.camera_model import CameraModel
from botlab.vision.transforms import make_transform, planar


class TagPose(NamedTuple):
    tag_id: int
    camera_from_tag: np.ndarray      # 4x4
    reprojection_px: float           # RMS of the corners' reprojection


def check_tag_size(size: float) -> float:
    try:
        value = float(size)
    except (TypeError, ValueError):
        raise BotlabError(f"tag size must be a number of meters, got {size!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise BotlabError(f"tag size must be a positive number of meters (the black square's side), got {size}")
    return value


def tag_object_points(size: float) -> np.ndarray:
    """The black square's corners in the tag frame (x right, y up, z out of the face): TL, TR, BR, BL."""
    h = check_tag_size(size) / 2
    return np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])


def estimate_pose(corners: np.ndarray, size: float, camera: CameraModel, tag_id: int = -1) -> TagPose | None:
    """The camera-from-tag transform of a tag whose corners (TL, TR, BR, BL pixels) were detected; None if it fails."""
    import cv2

    obj = tag_object_points(size)
    img = np.asarray(corners, dtype=np.float64).reshape(4, 1, 2)
    ok, rvec, tvec = cv2.solvePnP(obj, img, camera.K, camera.dist, flags=cv2.SOLVEPNP_IPPE_SQUARE)
    if not ok or not np.all(np.isfinite(tvec)) or tvec[2, 0] <= 0:
        return None
    R, _ = cv2.Rodrigues(rvec)
    proj, _ = cv2.projectPoints(obj, rvec, tvec, camera.K, camera.dist)
    rms = float(np.sqrt(np.mean(np.sum((proj.reshape(4, 2) - img.reshape(4, 2)) ** 2, axis=1))))
    return TagPose(int(tag_id), make_transform(R, tvec.ravel()), rms)


def world_from_tag(camera_from_tag: np.ndarray, robot_pose: tuple[float, float, float],
                   robot_from_camera: np.ndarray) -> np.ndarray:
    """The tag's world pose seen by a camera mounted at `robot_from_camera` on a robot at (x, y, theta)."""
    return planar(*robot_pose) @ robot_from_camera @ camera_from_tag
