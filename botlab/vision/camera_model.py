"""The pinhole camera model (K, distortion, image size) and its ROS `camera_info` YAML file.

Every part that needs a camera model (detection pose, the node, the simulated camera,
extrinsics) reads it through `load_camera_info`, so one file from `botlab vision
calibrate` serves them all, and so does a file written by ROS camera_calibration.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from botlab.errors import BotlabError

# The team report's calibration of the MBot camera (section III-B1), at 1280x720.
REPORT_K = ((1266.2, 0.0, 645.1), (0.0, 1268.8, 370.9), (0.0, 0.0, 1.0))
REPORT_SIZE = (1280, 720)


class CameraInfoError(BotlabError):
    """A camera_info file that cannot be used: the message names the file and the field."""


@dataclass(frozen=True)
class CameraModel:
    """K (3x3), distortion coefficients (plumb_bob k1 k2 p1 p2 k3, or more), image width and height."""

    K: np.ndarray
    dist: np.ndarray = field(default_factory=lambda: np.zeros(5))
    width: int = REPORT_SIZE[0]
    height: int = REPORT_SIZE[1]
    name: str = "camera"

    def __post_init__(self) -> None:
        K = np.asarray(self.K, dtype=np.float64)
        dist = np.asarray(self.dist, dtype=np.float64).ravel()
        where = f"camera model {self.name!r}"
        if K.shape != (3, 3) or not np.all(np.isfinite(K)):
            raise CameraInfoError(f"{where}: camera_matrix must be 3x3 finite numbers, got shape {K.shape}")
        if not (K[0, 0] > 0 and K[1, 1] > 0):
            raise CameraInfoError(f"{where}: focal lengths fx={K[0, 0]}, fy={K[1, 1]} must be positive")
        if K[1, 0] != 0 or K[2, 0] != 0 or K[2, 1] != 0 or K[2, 2] != 1:
            raise CameraInfoError(f"{where}: camera_matrix must be [fx s cx; 0 fy cy; 0 0 1], got {K.tolist()}")
        if dist.size not in (0, 4, 5, 8, 12, 14) or not np.all(np.isfinite(dist)):
            raise CameraInfoError(f"{where}: distortion_coefficients must be 4, 5, 8, 12 or 14 finite numbers, "
                                  f"got {dist.size}")
        if int(self.width) <= 0 or int(self.height) <= 0:
            raise CameraInfoError(f"{where}: image size {self.width}x{self.height} must be positive")
        if not (0 <= K[0, 2] <= self.width and 0 <= K[1, 2] <= self.height):
            raise CameraInfoError(f"{where}: principal point ({K[0, 2]}, {K[1, 2]}) lies outside the "
                                  f"{self.width}x{self.height} image")
        K.setflags(write=False)
        dist.setflags(write=False)
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "dist", dist if dist.size else np.zeros(5))
        object.__setattr__(self, "width", int(self.width))
        object.__setattr__(self, "height", int(self.height))

    @property
    def fx(self) -> float:
        return float(self.K[0, 0])

    @property
    def fy(self) -> float:
        return float(self.K[1, 1])

    @property
    def cx(self) -> float:
        return float(self.K[0, 2])

    @property
    def cy(self) -> float:
        return float(self.K[1, 2])

    @property
    def size(self) -> tuple[int, int]:
        return self.width, self.height

    def scaled(self, width: int, height: int) -> CameraModel:
        """The same camera at another resolution (K scaled, distortion unchanged)."""
        sx, sy = width / self.width, height / self.height
        K = self.K.copy()
        K[0] *= sx
        K[1] *= sy
        return CameraModel(K, self.dist, width, height, self.name)

    def project(self, points_cam: np.ndarray) -> np.ndarray:
        """Pixel coordinates (n, 2) of camera-frame points (n, 3) (OpenCV axes: x right, y down, z forward)."""
        import cv2

        pts = np.asarray(points_cam, dtype=np.float64).reshape(-1, 1, 3)
        px, _ = cv2.projectPoints(pts, np.zeros(3), np.zeros(3), self.K, self.dist)
        return px.reshape(-1, 2)


def report_camera() -> CameraModel:
    """The team report's MBot camera: K at 1280x720, no distortion given."""
    return CameraModel(np.array(REPORT_K), np.zeros(5), *REPORT_SIZE, name="mbot_report")


# ---- ROS camera_info YAML ----------------------------------------------------------------
def _matrix(rows: int, cols: int, data: Any) -> dict[str, Any]:
    return {"rows": rows, "cols": cols, "data": [float(v) for v in np.asarray(data, dtype=np.float64).ravel()]}


def camera_info_dict(model: CameraModel) -> dict[str, Any]:
    """The ROS camera_info layout (what camera_calibration writes as ost.yaml)."""
    P = np.hstack([model.K, np.zeros((3, 1))])
    return {
        "image_width": model.width,
        "image_height": model.height,
        "camera_name": model.name,
        "camera_matrix": _matrix(3, 3, model.K),
        "distortion_model": "plumb_bob" if model.dist.size == 5 else "rational_polynomial",
        "distortion_coefficients": _matrix(1, model.dist.size, model.dist),
        "rectification_matrix": _matrix(3, 3, np.eye(3)),
        "projection_matrix": _matrix(3, 4, P),
    }


def save_camera_info(model: CameraModel, path: str | Path, extra: dict[str, Any] | None = None) -> Path:
    """Write the camera_info YAML (plus `extra` keys, e.g. the calibration's reprojection error)."""
    path = Path(path)
    data = camera_info_dict(model)
    if extra:
        data.update(extra)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(yaml.safe_dump(data, sort_keys=False))
    tmp.replace(path)  # never leave a half-written calibration behind
    return path


def _read_matrix(data: dict[str, Any], key: str, where: str, rows: int | None, cols: int | None) -> np.ndarray:
    entry = data.get(key)
    if not isinstance(entry, dict) or "data" not in entry:
        raise CameraInfoError(f"{where}: {key} must be a mapping with rows, cols and data")
    try:
        values = np.array([float(v) for v in entry["data"]], dtype=np.float64)
        r, c = int(entry.get("rows", rows or 1)), int(entry.get("cols", cols or values.size))
    except (TypeError, ValueError):
        raise CameraInfoError(f"{where}: {key}.data must be a list of numbers") from None
    if (rows is not None and r != rows) or (cols is not None and c != cols) or r * c != values.size:
        raise CameraInfoError(f"{where}: {key} must be {rows or r}x{cols or c} with {(rows or r) * (cols or c)} "
                              f"numbers, got rows={r} cols={c} and {values.size} numbers")
    return values.reshape(r, c)


def parse_camera_info(data: Any, where: str = "camera_info") -> CameraModel:
    """A CameraModel from a loaded camera_info mapping; CameraInfoError says what is wrong."""
    if not isinstance(data, dict):
        raise CameraInfoError(f"{where}: not a camera_info mapping (image_width, camera_matrix, ...)")
    for key in ("image_width", "image_height", "camera_matrix"):
        if key not in data:
            raise CameraInfoError(f"{where}: missing {key}")
    K = _read_matrix(data, "camera_matrix", where, 3, 3)
    dist = (_read_matrix(data, "distortion_coefficients", where, 1, None).ravel()
            if "distortion_coefficients" in data else np.zeros(5))
    try:
        width, height = int(data["image_width"]), int(data["image_height"])
    except (TypeError, ValueError):
        raise CameraInfoError(f"{where}: image_width and image_height must be integers") from None
    try:
        return CameraModel(K, dist, width, height, str(data.get("camera_name", "camera")))
    except CameraInfoError as exc:
        raise CameraInfoError(f"{where}: {exc}") from None


def load_camera_info(path: str | Path) -> CameraModel:
    """Read a ROS camera_info YAML file; CameraInfoError (exit 2) on anything malformed."""
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise CameraInfoError(f"camera_info file {path} not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise CameraInfoError(f"cannot read camera_info file {path}: {exc}") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise CameraInfoError(f"{path}: not valid YAML: {str(exc).splitlines()[0]}") from None
    return parse_camera_info(data, str(path))
