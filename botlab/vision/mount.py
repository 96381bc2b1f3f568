"""Where the camera sits on the robot: the one place for the MBot's camera mount.

`CameraMount` is the robot-from-camera transform as a position and a tilt: its default
is botlab's MBot (camera at the front, 10 cm above the floor, looking ahead and tilted
down 10 degrees). `botlab vision extrinsics` measures the real one and saves it beside
the intrinsics (`<camera>.extrinsics.yaml`), and the node and the simulator read it there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from botlab.errors import BotlabError
from botlab.robot import MBOT, RobotDescription
from botlab.vision.transforms import CAMERA_AXES_IN_BODY, make_transform, matrix_rpy, rpy_matrix


@dataclass(frozen=True)
class CameraMount:
    """The camera's pose on the robot, meters and radians in the robot frame (x forward, y left, z up).

    roll/pitch/yaw rotate a camera that looks straight ahead (pitch > 0 tilts it down).
    """

    x: float = MBOT.camera.x          # ahead of the robot's centre (between the wheels)
    y: float = MBOT.camera.y
    z: float = MBOT.camera.z          # above the floor
    roll: float = MBOT.camera.roll
    pitch: float = MBOT.camera.pitch  # 10 degrees down
    yaw: float = MBOT.camera.yaw

    def __post_init__(self) -> None:
        if not all(math.isfinite(v) for v in (self.x, self.y, self.z, self.roll, self.pitch, self.yaw)):
            raise BotlabError(f"camera mount values must be finite numbers: {self}")

    def robot_from_camera(self) -> np.ndarray:
        """4x4 T_robot_camera: maps camera-frame points (OpenCV axes) into the robot frame."""
        R = rpy_matrix(self.roll, self.pitch, self.yaw) @ CAMERA_AXES_IN_BODY
        return make_transform(R, (self.x, self.y, self.z))

    @classmethod
    def from_transform(cls, T: np.ndarray) -> CameraMount:
        """The mount of a robot-from-camera transform (what extrinsics calibration finds)."""
        R_body = np.asarray(T[:3, :3]) @ CAMERA_AXES_IN_BODY.T
        roll, pitch, yaw = matrix_rpy(R_body)
        return cls(float(T[0, 3]), float(T[1, 3]), float(T[2, 3]), roll, pitch, yaw)


def extrinsics_path(camera_info: str | Path) -> Path:
    """Where the extrinsics of a camera_info file live: camera.yaml -> camera.extrinsics.yaml."""
    p = Path(camera_info)
    return p.with_name(f"{p.stem}.extrinsics.yaml")


def save_mount(mount: CameraMount, path: str | Path, extra: dict | None = None) -> Path:
    """Write the mount as YAML: the position/tilt and the 3x4 [R|t] robot-from-camera matrix."""
    path = Path(path)
    T = mount.robot_from_camera()
    data = {"frame": "robot_from_camera",
            "x": mount.x, "y": mount.y, "z": mount.z, "roll": mount.roll, "pitch": mount.pitch, "yaw": mount.yaw,
            "matrix": {"rows": 3, "cols": 4, "data": [float(v) for v in T[:3].ravel()]}}
    if extra:
        data.update(extra)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(yaml.safe_dump(data, sort_keys=False))
    tmp.replace(path)
    return path


def load_mount(path: str | Path) -> CameraMount:
    """A mount written by save_mount; BotlabError (exit 2) when the file is malformed."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise BotlabError(f"extrinsics file {path} not found (run `botlab vision extrinsics`)") from None
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise BotlabError(f"cannot read extrinsics file {path}: {str(exc).splitlines()[0]}") from None
    try:
        return CameraMount(**{k: float(data[k]) for k in ("x", "y", "z", "roll", "pitch", "yaw")})
    except (TypeError, KeyError, ValueError):
        raise BotlabError(f"{path}: extrinsics need numbers x, y, z, roll, pitch, yaw") from None


def mount_for(camera_info: str | Path | None, robot: RobotDescription = MBOT) -> CameraMount:
    """The mount saved beside a camera_info file, else the robot description's camera (the MBot's by default)."""
    if camera_info is not None and extrinsics_path(camera_info).exists():
        return load_mount(extrinsics_path(camera_info))
    c = robot.camera
    return CameraMount(c.x, c.y, c.z, c.roll, c.pitch, c.yaw)
