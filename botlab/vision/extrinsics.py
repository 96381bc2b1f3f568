"""Camera-to-robot extrinsics from a tag at a known pose in the robot frame (the report's method).

robot_from_camera = robot_from_tag @ inverse(camera_from_tag): the tag's pose is what the
user measured, camera_from_tag what the detector sees. Several images are averaged
(translation mean, rotation the projection of the mean matrix back onto SO(3)).
"""

from __future__ import annotations

import numpy as np

from botlab.errors import BotlabError
from botlab.vision.transforms import invert, make_transform


def robot_from_camera(robot_from_tag: np.ndarray, camera_from_tags: list[np.ndarray]) -> np.ndarray:
    """The mean robot-from-camera transform over several camera_from_tag observations of one tag."""
    if not camera_from_tags:
        raise BotlabError("no observation of the tag: it must be seen in at least one image")
    estimates = [robot_from_tag @ invert(T) for T in camera_from_tags]
    t = np.mean([E[:3, 3] for E in estimates], axis=0)
    M = np.sum([E[:3, :3] for E in estimates], axis=0)
    U, _, Vt = np.linalg.svd(M)
    R = U @ np.diag([1.0, 1.0, np.linalg.det(U @ Vt)]) @ Vt
    return make_transform(R, t)


def spread(robot_from_tag: np.ndarray, camera_from_tags: list[np.ndarray]) -> float:
    """Largest distance (m) between the per-image camera positions: how consistent the images are."""
    pos = np.array([(robot_from_tag @ invert(T))[:3, 3] for T in camera_from_tags])
    return float(np.max(np.linalg.norm(pos - pos.mean(axis=0), axis=1))) if len(pos) else 0.0
