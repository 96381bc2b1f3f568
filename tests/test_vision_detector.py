"""Tag detection: simulated frames against their ground truth, the shared photographs against the reference."""

from __future__ import annotations

import math

import numpy as np
import pytest

from botlab.sim.camera import CameraRenderParams, SimCamera, TagPlacement, world_from_camera
from botlab.vision.corner_refine import refine_quads
from botlab.vision.detector import DetectorParams, TagDetector
from botlab.vision.mount import CameraMount
from botlab.vision.pose import estimate_pose
from botlab.vision.transforms import rotation_angle, rot_z
from tests.conftest import shared_path


def _frame(tags, seed=0, params=None):
    cam = SimCamera(params=params, seed=seed)
    T = world_from_camera(0.0, 0.0, 0.0, CameraMount().robot_from_camera())
    return cam, cam.render(T, tags)


def _tilted(tag_id, x, y, spin, size=0.05):
    tag = TagPlacement.upright(tag_id, x, y, 0.08, math.pi + 0.3 * y, size)
    pose = tag.pose.copy()
    pose[:3, :3] = pose[:3, :3] @ rot_z(spin)
    return TagPlacement(tag_id, pose, size)


def test_ids_and_corners_match_the_simulated_truth():
    tags = [_tilted(5, 0.6, 0.1, 0.0), _tilted(17, 0.8, -0.2, 0.7), _tilted(300, 1.2, 0.45, 2.0)]
    _, frame = _frame(tags)
    found = TagDetector().detect(frame.image)
    assert sorted(d.tag_id for d in found) == [5, 17, 300]
    for det in found:
        truth = next(t for t in frame.truth if t.tag_id == det.tag_id)
        assert np.abs(det.corners - truth.corners).max() < 0.15  # order TL TR BR BL, sub-pixel


def test_refinement_is_closer_to_truth_than_the_decoder_corners():
    _, frame = _frame([_tilted(9, 0.7, 0.05, 0.4)])
    raw = TagDetector(DetectorParams(refine_corners=False)).detect(frame.image)[0]
    refined = TagDetector().detect(frame.image)[0]
    truth = frame.truth[0].corners
    assert np.linalg.norm(refined.corners - truth, axis=1).mean() < 0.5 * np.linalg.norm(raw.corners - truth, axis=1).mean()


def test_refine_quads_against_a_slow_reference_edge_fit():
    """The vectorised edge fit against a per-pixel reference: the 50 % crossing of each row's profile."""
    img = np.full((200, 200), 220.0)
    img[50:150, 60:140] = 30.0  # black square, edges at 59.5 / 139.5 (x) and 49.5 / 149.5 (y)
    import cv2

    blurred = np.clip(cv2.GaussianBlur(img, (0, 0), 1.0), 0, 255).astype(np.uint8)
    start = np.array([[[61.0, 51.0], [138.0, 50.5], [138.6, 148.0], [60.4, 148.7]]])
    out = refine_quads(blurred, start)[0]
    expected = np.array([[59.5, 49.5], [139.5, 49.5], [139.5, 149.5], [59.5, 149.5]])
    assert np.abs(out - expected).max() < 0.05


def test_no_tags_in_an_empty_or_noise_frame():
    rng = np.random.default_rng(0)
    assert TagDetector().detect(np.full((480, 640), 128, np.uint8)) == []
    assert TagDetector().detect(rng.integers(0, 256, (480, 640), dtype=np.uint8)) == []


def test_bgr_and_gray_give_the_same_tags():
    _, frame = _frame([_tilted(2, 0.6, 0.0, 0.2)])
    import cv2

    bgr = cv2.cvtColor(frame.image, cv2.COLOR_GRAY2BGR)
    a, b = TagDetector().detect(frame.image), TagDetector().detect(bgr)
    assert [d.tag_id for d in a] == [d.tag_id for d in b] == [2]


@pytest.mark.parametrize("distance", [0.3, 0.5, 1.0])
def test_pose_from_simulated_frames(distance):
    # the face turned 20 degrees from the camera: a squarely facing tag's tilt is ill-conditioned (see bench vision)
    tag = TagPlacement.upright(4, distance, 0.0, 0.1, math.pi + 0.35, 0.05)
    cam = SimCamera(seed=2)
    T_wc = world_from_camera(0.0, 0.0, 0.0, CameraMount(x=0.0, z=0.1, pitch=0.0).robot_from_camera())
    frame = cam.render(T_wc, [tag])
    det = TagDetector().detect(frame.image)[0]
    pose = estimate_pose(det.corners, 0.05, cam.camera, det.tag_id)
    truth = frame.truth[0].camera_from_tag
    err = np.linalg.norm(pose.camera_from_tag[:3, 3] - truth[:3, 3])
    ang = math.degrees(rotation_angle(pose.camera_from_tag[:3, :3].T @ truth[:3, :3]))
    assert err < 0.01
    assert ang < 1.0


def test_shared_photographs_match_the_reference():
    folder = shared_path("data", "vision", "apriltag")
    import cv2

    from botlab.bench.vision import read_reference, score

    detector = TagDetector(DetectorParams(refine_corners=False))
    for image in sorted(folder.glob("*.jpg")):
        ref = read_reference(image.with_suffix(".txt"))
        found = [d.corners for d in detector.detect(cv2.imread(str(image), cv2.IMREAD_GRAYSCALE))]
        hits, extra, errors = score(found, ref)
        assert extra == 0
        assert hits == len(ref)
        assert np.mean(errors) < 0.1


def test_render_noise_and_blur_are_seeded():
    tags = [_tilted(1, 0.6, 0.0, 0.0)]
    _, a = _frame(tags, seed=4)
    _, b = _frame(tags, seed=4)
    _, c = _frame(tags, seed=5)
    assert np.array_equal(a.image, b.image) and not np.array_equal(a.image, c.image)
    _, sharp = _frame(tags, params=CameraRenderParams(blur_sigma=0.0, noise_std=0.0))
    assert len(np.unique(sharp.image[:50, :50])) == 1  # a flat backdrop without noise
