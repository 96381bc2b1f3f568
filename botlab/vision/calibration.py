"""Intrinsic calibration from views of a board, with the checks ROS camera_calibration users expect.

`calibrate_views` runs cv2.calibrateCamera on the found views and reports K, distortion,
the RMS reprojection error overall and per view, and how much of the image the
pattern covered. A poor set is refused with its reason (CalibrationRefused, exit 2):
too few views, the pattern found in too few images, low coverage, error too high.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from botlab.errors import BotlabError
from botlab.vision.boards import BoardSpec
from botlab.vision.camera_model import CameraModel
from botlab.vision.detector import as_gray


class CalibrationRefused(BotlabError):
    """The views cannot give a trustworthy calibration; the message says why and what to do."""


@dataclass(frozen=True)
class CalibrationParams:
    """Acceptance rules (`[vision.calibration]` in a TOML file)."""

    min_views: int = 10               # views with the pattern found
    min_found_fraction: float = 0.5   # of the images given
    min_coverage: float = 0.5         # fraction of a 4x4 grid of image cells that pattern points fell in
    max_rms_px: float = 1.0           # overall RMS reprojection error
    grid: int = 4                     # coverage is counted on a grid x grid tiling of the image

    def __post_init__(self) -> None:
        if not (self.min_views >= 1 and 0 <= self.min_found_fraction <= 1 and 0 <= self.min_coverage
                and self.max_rms_px > 0 and self.grid >= 1):
            raise BotlabError(f"calibration rules out of range: {self}")


class View(NamedTuple):
    name: str
    image_points: np.ndarray      # (n, 2) float32
    object_points: np.ndarray     # (n, 3) float32


class Calibration(NamedTuple):
    camera: CameraModel
    rms_px: float
    per_view_px: list[tuple[str, float]]
    coverage: float
    views: int
    images: int


def find_views(board: BoardSpec, images: list[tuple[str, np.ndarray]]) -> tuple[list[View], tuple[int, int]]:
    """The views in which the board is found, and the common image size (BotlabError if sizes differ)."""
    views, size = [], None
    for name, image in images:
        gray = as_gray(image)
        if size is None:
            size = (gray.shape[1], gray.shape[0])
        elif (gray.shape[1], gray.shape[0]) != size:
            raise BotlabError(f"{name} is {gray.shape[1]}x{gray.shape[0]}, the first image {size[0]}x{size[1]}: "
                              f"calibrate one camera at one resolution")
        found = board.find(gray)
        if found is not None:
            views.append(View(name, *found))
    if size is None:
        raise CalibrationRefused("no images to calibrate from")
    return views, size


def coverage(views: list[View], size: tuple[int, int], grid: int = 4) -> float:
    """Fraction of a grid x grid tiling of the image that holds at least one pattern point."""
    hit = np.zeros((grid, grid), bool)
    w, h = size
    for v in views:
        gx = np.clip((v.image_points[:, 0] / w * grid).astype(int), 0, grid - 1)
        gy = np.clip((v.image_points[:, 1] / h * grid).astype(int), 0, grid - 1)
        hit[gy, gx] = True
    return float(hit.mean())


def calibrate_views(views: list[View], size: tuple[int, int], images: int,
                    params: CalibrationParams | None = None, name: str = "camera") -> Calibration:
    import cv2

    p = params or CalibrationParams()
    if images and len(views) / images < p.min_found_fraction:
        raise CalibrationRefused(f"the pattern was found in only {len(views)} of {images} images "
                                 f"(need {p.min_found_fraction:.0%}): check --pattern, --board and the lighting")
    if len(views) < p.min_views:
        raise CalibrationRefused(f"too few views: the pattern was found in {len(views)} images, need at least "
                                 f"{p.min_views} (tilt and move the board between views)")
    cover = coverage(views, size, p.grid)
    if cover < p.min_coverage:
        raise CalibrationRefused(f"low coverage: the pattern touched {cover:.0%} of the image (need "
                                 f"{p.min_coverage:.0%}); move the board into the corners and edges too")
    obj = [v.object_points.reshape(-1, 1, 3) for v in views]
    img = [v.image_points.reshape(-1, 1, 2) for v in views]
    rms, K, dist, rvecs, tvecs = cv2.calibrateCamera(obj, img, size, None, None)
    per_view = []
    for v, r, t in zip(views, rvecs, tvecs):
        proj, _ = cv2.projectPoints(v.object_points, r, t, K, dist)
        err = np.sqrt(np.mean(np.sum((proj.reshape(-1, 2) - v.image_points) ** 2, axis=1)))
        per_view.append((v.name, float(err)))
    if not (np.isfinite(rms) and rms <= p.max_rms_px):
        worst = ", ".join(f"{n} {e:.2f} px" for n, e in sorted(per_view, key=lambda x: -x[1])[:3])
        raise CalibrationRefused(f"reprojection error too high: {rms:.3f} px RMS (limit {p.max_rms_px} px); "
                                 f"worst views: {worst}. Remove blurred views or check the board's dimensions")
    camera = CameraModel(K, dist.ravel(), size[0], size[1], name)
    return Calibration(camera, float(rms), per_view, cover, len(views), images)


def calibrate_images(board: BoardSpec, images: list[tuple[str, np.ndarray]],
                     params: CalibrationParams | None = None, name: str = "camera") -> Calibration:
    views, size = find_views(board, images)
    return calibrate_views(views, size, len(images), params, name)
