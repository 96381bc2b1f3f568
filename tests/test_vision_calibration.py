"""Calibration on images the simulated camera renders with a known K and distortion, for every pattern."""

from __future__ import annotations

import numpy as np
import pytest

from botlab.sim.camera_views import render_board_views
from botlab.vision.boards import BoardSpec
from botlab.vision.calibration import CalibrationParams, CalibrationRefused, calibrate_images
from botlab.vision.camera_model import CameraModel, load_camera_info, report_camera, save_camera_info

TRUE = CameraModel(report_camera().K, [-0.12, 0.04, 0.0008, -0.0005, 0.0], 1280, 720, "truth")

BOARDS = {
    "chessboard": BoardSpec("chessboard", 9, 6, 0.03),
    "circles": BoardSpec("circles", 7, 6, 0.035),
    "acircles": BoardSpec("acircles", 4, 11, 0.02),
    "charuco": BoardSpec("charuco", 8, 6, 0.035, 0.026),
}


@pytest.mark.parametrize("pattern", sorted(BOARDS))
def test_calibration_recovers_known_intrinsics(pattern):
    board = BOARDS[pattern]
    views = render_board_views(board, TRUE, views=24, seed=3)
    cal = calibrate_images(board, [(name, image) for name, image, _ in views])
    assert cal.views >= 20
    est = np.array([cal.camera.fx, cal.camera.fy, cal.camera.cx, cal.camera.cy])
    truth = np.array([TRUE.fx, TRUE.fy, TRUE.cx, TRUE.cy])
    assert np.all(np.abs(est / truth - 1) < 0.005), est
    assert cal.rms_px < 0.3
    assert abs(cal.camera.dist[0] - TRUE.dist[0]) < 0.02  # k1, the term that matters at this distortion
    assert cal.coverage >= 0.5


def test_too_few_views_is_refused_with_the_reason():
    board = BOARDS["circles"]
    views = render_board_views(board, TRUE, views=4, seed=1)
    with pytest.raises(CalibrationRefused, match="too few views"):
        calibrate_images(board, [(n, i) for n, i, _ in views])


def test_pattern_not_found_is_refused():
    blank = [(f"b{k}", np.full((240, 320), 128, np.uint8)) for k in range(12)]
    with pytest.raises(CalibrationRefused, match="found in only 0 of 12"):
        calibrate_images(BOARDS["chessboard"], blank)


def test_low_coverage_is_refused():
    board = BOARDS["circles"]
    views = render_board_views(board, TRUE, views=12, seed=2)
    with pytest.raises(CalibrationRefused, match="coverage"):
        calibrate_images(board, [(n, i) for n, i, _ in views], CalibrationParams(min_views=5, min_coverage=1.01))


def test_camera_info_round_trip(tmp_path):
    path = save_camera_info(TRUE, tmp_path / "cam.yaml", {"reprojection_error_px": 0.1})
    back = load_camera_info(path)
    assert np.allclose(back.K, TRUE.K) and np.allclose(back.dist, TRUE.dist)
    assert (back.width, back.height) == (1280, 720)
    text = path.read_text()
    for key in ("camera_matrix", "distortion_coefficients", "image_width", "rectification_matrix",
                "projection_matrix", "distortion_model"):
        assert key in text
