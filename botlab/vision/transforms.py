"""Rigid transforms in 3-D as 4x4 matrices, and the conversions the LCM pose3D_t needs.

Frames: the robot (x forward, y left, z up, as the 2-D pose), the camera (OpenCV: x
right, y down, z forward) and a tag (origin at its centre, x right, y up, z out of
its printed face, the corner order of cv2.SOLVEPNP_IPPE_SQUARE).
"""

from __future__ import annotations

import math

import numpy as np


def rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1.0, 0], [-s, 0, c]])


def rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll) (the ROS / pose3D_t convention)."""
    return rot_z(yaw) @ rot_y(pitch) @ rot_x(roll)


def matrix_rpy(R: np.ndarray) -> tuple[float, float, float]:
    """(roll, pitch, yaw) of R = Rz Ry Rx."""
    pitch = math.asin(max(-1.0, min(1.0, -float(R[2, 0]))))
    roll = math.atan2(float(R[2, 1]), float(R[2, 2]))
    yaw = math.atan2(float(R[1, 0]), float(R[0, 0]))
    return roll, pitch, yaw


def matrix_quat(R: np.ndarray) -> tuple[float, float, float, float]:
    """Unit quaternion (w, x, y, z) of a rotation matrix, w >= 0."""
    m = np.asarray(R, dtype=np.float64)
    w = math.sqrt(max(0.0, 1.0 + m[0, 0] + m[1, 1] + m[2, 2])) / 2
    x = math.copysign(math.sqrt(max(0.0, 1.0 + m[0, 0] - m[1, 1] - m[2, 2])) / 2, m[2, 1] - m[1, 2])
    y = math.copysign(math.sqrt(max(0.0, 1.0 - m[0, 0] + m[1, 1] - m[2, 2])) / 2, m[0, 2] - m[2, 0])
    z = math.copysign(math.sqrt(max(0.0, 1.0 - m[0, 0] - m[1, 1] + m[2, 2])) / 2, m[1, 0] - m[0, 1])
    n = math.sqrt(w * w + x * x + y * y + z * z) or 1.0
    return w / n, x / n, y / n, z / n


def make_transform(R: np.ndarray, t) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = np.asarray(t, dtype=np.float64).ravel()
    return T


def invert(T: np.ndarray) -> np.ndarray:
    R, t = T[:3, :3], T[:3, 3]
    return make_transform(R.T, -R.T @ t)


def planar(x: float, y: float, theta: float, z: float = 0.0) -> np.ndarray:
    """The 3-D transform of a 2-D pose (robot on the floor)."""
    return make_transform(rot_z(theta), (x, y, z))


def upright_pose(x: float, y: float, z: float, facing: float) -> np.ndarray:
    """The pose of a tag on a vertical surface: centre (x, y, z), its face looking towards heading `facing`.

    Tag z (out of the face) along the heading, tag y up, tag x = y cross z.
    """
    normal = np.array([math.cos(facing), math.sin(facing), 0.0])
    up = np.array([0.0, 0.0, 1.0])
    return make_transform(np.column_stack([np.cross(up, normal), up, normal]), (x, y, z))


def rotation_angle(R: np.ndarray) -> float:
    """Angle (rad) of a rotation matrix: for the angular error between two rotations, R1.T @ R2."""
    return math.acos(max(-1.0, min(1.0, (float(np.trace(R)) - 1.0) / 2.0)))


# The camera's OpenCV axes expressed in a robot-like frame (x forward, y left, z up):
# camera x = -y (right), camera y = -z (down), camera z = +x (forward).
CAMERA_AXES_IN_BODY = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
