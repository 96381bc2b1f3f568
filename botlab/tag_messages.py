"""MBOT_APRILTAG_ARRAY (mbot_apriltag_array_t) to and from botlab's tag values, in one place.

Each detection's pose3D_t is the tag's pose in the camera frame (OpenCV: x right, y
down, z forward), in metres: x, y, z the tag centre; angles_quat (w, x, y, z) the
rotation of the tag frame, which is solvePnP IPPE_SQUARE's (x right and y up as one
faces the tag, z out of its face toward the viewer); angles_rpy the same rotation as
roll, pitch, yaw (x-y-z extrinsic). Any tag source (the vision node on a camera, the
simulator's ground-truth tag sensor) publishes this, and any behaviour reads it
through `observations()`, which puts each tag in the robot frame by the camera mount.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from botlab.camera_mount import CAMERA_MOUNT, CameraMount
from botlab.msgs.mbot_lcm_msgs import mbot_apriltag_array_t, mbot_apriltag_t, pose3D_t


class TagObservation(NamedTuple):
    """One tag seen from the robot: its centre and its face's outward normal (yaw), in the robot frame."""

    tag_id: int
    x: float
    y: float
    z: float
    normal_yaw: float
    distance: float      # from the camera (m)


def rotation_to_quaternion(r: np.ndarray) -> tuple[float, float, float, float]:
    """(w, x, y, z) of a rotation matrix (Shepperd's method)."""
    m = np.asarray(r, dtype=np.float64)
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    if trace > 0:
        s = math.sqrt(trace + 1.0) * 2
        q = (0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s)
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2]) * 2
        q = ((m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s)
    elif m[1, 1] > m[2, 2]:
        s = math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2]) * 2
        q = ((m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s)
    else:
        s = math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1]) * 2
        q = ((m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s)
    return tuple(float(v) for v in q)


def quaternion_to_rotation(q) -> np.ndarray:
    w, x, y, z = (float(v) for v in q)
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if not n > 0 or not math.isfinite(n):
        raise ValueError("not a rotation quaternion")
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _rpy(r: np.ndarray) -> tuple[float, float, float]:
    pitch = math.asin(max(-1.0, min(1.0, -r[2, 0])))
    return math.atan2(r[2, 1], r[2, 2]), pitch, math.atan2(r[1, 0], r[0, 0])


def tag_array_message(utime: int, detections) -> mbot_apriltag_array_t:
    """Message from (tag_id, position (3,) in the camera frame, rotation (3, 3) tag -> camera) triples."""
    msg = mbot_apriltag_array_t()
    msg.utime = int(utime)
    out = []
    for tag_id, position, rotation in detections:
        det = mbot_apriltag_t()
        det.tag_id = int(tag_id)
        pose = pose3D_t()
        pose.utime = int(utime)
        pose.x, pose.y, pose.z = (float(v) for v in position)
        pose.angles_rpy = list(_rpy(rotation))
        pose.angles_quat = list(rotation_to_quaternion(rotation))
        det.pose = pose
        out.append(det)
    msg.detections = out
    msg.array_size = len(out)
    return msg


def observations(msg, mount: CameraMount = CAMERA_MOUNT) -> list[TagObservation]:
    """The detections of an MBOT_APRILTAG_ARRAY message in the robot frame; malformed ones are skipped."""
    r_rc, t_rc = mount.rotation(), mount.translation()
    out = []
    for det in list(getattr(msg, "detections", []))[: max(0, int(getattr(msg, "array_size", 0)))]:
        p = det.pose
        position = np.array([p.x, p.y, p.z], dtype=np.float64)
        if not np.isfinite(position).all() or position[2] <= 0:
            continue
        try:
            r_ct = quaternion_to_rotation(p.angles_quat)
        except ValueError:
            continue
        centre = r_rc @ position + t_rc
        normal = r_rc @ r_ct[:, 2]
        if math.hypot(normal[0], normal[1]) < 0.3:
            continue  # a tag lying flat: not a cube's side
        out.append(TagObservation(int(det.tag_id), float(centre[0]), float(centre[1]), float(centre[2]),
                                  math.atan2(normal[1], normal[0]), float(np.linalg.norm(position))))
    return out
