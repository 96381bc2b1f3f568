"""Conversion between tag poses and the LCM messages (mbot_apriltag_array_t of pose3D_t): the one place for it."""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np

from botlab.msgs.mbot_lcm_msgs import mbot_apriltag_array_t, mbot_apriltag_t, pose3D_t
from botlab.vision.transforms import make_transform, matrix_quat, matrix_rpy, rpy_matrix


def pose3d_msg(T: np.ndarray, utime: int) -> pose3D_t:
    msg = pose3D_t()
    msg.utime = int(utime)
    msg.x, msg.y, msg.z = (float(v) for v in T[:3, 3])
    msg.angles_rpy = [float(v) for v in matrix_rpy(T[:3, :3])]
    msg.angles_quat = [float(v) for v in matrix_quat(T[:3, :3])]
    return msg


def apriltag_array_msg(utime: int, poses: Iterable[tuple[int, np.ndarray]]) -> mbot_apriltag_array_t:
    """The array message of (tag id, 4x4 pose) pairs, stamped with the frame's utime."""
    msg = mbot_apriltag_array_t()
    msg.utime = int(utime)
    msg.detections = []
    for tag_id, T in poses:
        tag = mbot_apriltag_t()
        tag.tag_id = int(tag_id)
        tag.pose = pose3d_msg(T, utime)
        msg.detections.append(tag)
    msg.array_size = len(msg.detections)
    return msg


def pose_from_msg(pose: pose3D_t) -> np.ndarray | None:
    """4x4 transform of a pose3D_t (its roll/pitch/yaw), None when a field is not finite."""
    values = (pose.x, pose.y, pose.z, *pose.angles_rpy)
    if not all(math.isfinite(float(v)) for v in values):
        return None
    return make_transform(rpy_matrix(*pose.angles_rpy), (pose.x, pose.y, pose.z))


def poses_from_array(msg: mbot_apriltag_array_t) -> list[tuple[int, np.ndarray]]:
    """(tag id, 4x4) of every finite detection in an array message."""
    out = []
    for det in msg.detections[: max(0, int(msg.array_size))]:
        T = pose_from_msg(det.pose)
        if T is not None:
            out.append((int(det.tag_id), T))
    return out
