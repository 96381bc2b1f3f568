"""A simulated calibration session: a board held at random poses in front of the simulated camera.

Each view keeps the board wholly inside the image (as a person calibrating would) at
0.35 to 0.9 m, tilted up to 35 degrees, so that the set covers the image and
constrains the distortion; the poses are drawn from `seed`.
"""

from __future__ import annotations

import math

import numpy as np

from botlab.sim.camera import CameraRenderParams, SimCamera
from botlab.vision.boards import BoardSpec
from botlab.vision.camera_model import CameraModel
from botlab.vision.transforms import make_transform, rot_x, rot_y, rot_z


def board_corners_in_camera(board: BoardSpec, camera_from_board: np.ndarray, picture) -> np.ndarray:
    """(4, 3) camera-frame corners of the board picture (TL, TR, BR, BL of its image)."""
    pts = np.array([[picture.x0, picture.y0, 0, 1], [picture.x1, picture.y0, 0, 1],
                    [picture.x1, picture.y1, 0, 1], [picture.x0, picture.y1, 0, 1]])
    return (camera_from_board @ pts.T).T[:, :3]


def random_board_pose(board: BoardSpec, camera: CameraModel, rng: np.random.Generator,
                      distance=(0.35, 0.9), max_tilt_deg: float = 35.0, margin_px: float = 15.0) -> np.ndarray:
    """A camera-from-board transform with every board feature inside the image."""
    obj = board.object_points().astype(np.float64)
    centre = obj.mean(axis=0)
    for _ in range(1000):
        tilt = math.radians(max_tilt_deg)
        R = rot_z(rng.uniform(-0.35, 0.35)) @ rot_y(rng.uniform(-tilt, tilt)) @ rot_x(rng.uniform(-tilt, tilt))
        z = rng.uniform(*distance)
        u, v = rng.uniform(0.15, 0.85) * camera.width, rng.uniform(0.15, 0.85) * camera.height
        ray = np.linalg.solve(camera.K, [u, v, 1.0])
        t = ray / ray[2] * z - R @ centre
        T = make_transform(R, t)
        cam_pts = (R @ obj.T).T + t
        if np.any(cam_pts[:, 2] <= 0.05):
            continue
        px = camera.project(cam_pts)
        if np.all((px >= margin_px) & (px <= [camera.width - margin_px, camera.height - margin_px])):
            return T
    raise RuntimeError("no board pose fits the image: the board is too large for this camera")


def render_board_views(board: BoardSpec, camera: CameraModel, views: int = 25, seed: int = 0,
                       render: CameraRenderParams | None = None, pixels_per_meter: float = 3000.0):
    """[(name, image, camera_from_board)] of `views` random views of the board."""
    rng = np.random.default_rng(seed)
    sim = SimCamera(camera, render, seed)
    picture = board.picture(pixels_per_meter)
    out = []
    for k in range(views):
        T = random_board_pose(board, camera, rng)
        frame = sim.render(np.eye(4), walls=None, boards=[(picture.image, board_corners_in_camera(board, T, picture))])
        out.append((f"view{k:02d}", frame.image, T))
    return out
