"""Tag tracking between frames, the code check it rests on, and the pose accuracy the simulated camera allows."""

from __future__ import annotations

import math

import numpy as np
import pytest

from botlab.bench.vision_tracking import TAGS, WALLS, simulated_frames
from botlab.errors import BotlabError
from botlab.sim.camera import CameraRenderParams, SimCamera, TagPlacement, world_from_camera
from botlab.vision.corner_refine import refine_quads_checked
from botlab.vision.detector import TagDetector
from botlab.vision.mount import CameraMount
from botlab.vision.pose import estimate_pose
from botlab.vision.tag_verify import code_errors
from botlab.vision.tracking import TagTracker, TrackingParams
from botlab.vision.transforms import rotation_angle


@pytest.fixture(scope="module")
def drive():
    return simulated_frames(16)


def _pairs(a, b):
    """For each detection of a, the largest corner distance to b's detection of the same tag (inf if none)."""
    out = []
    for d in a:
        same = [np.linalg.norm(o.corners - d.corners, axis=1).max() for o in b if o.tag_id == d.tag_id]
        out.append(min(same) if same else np.inf)
    return out


def test_tracking_finds_the_whole_frame_searchs_tags_with_its_corners(drive):
    full = TagDetector()
    tracker = TagTracker(TagDetector(), TrackingParams(full_every=8, newcomers=True))
    ids = {t.tag_id for t in TAGS}
    for image in drive:
        a, b = full.detect(image), tracker.detect(image)
        assert max(_pairs(a, b), default=0.0) < 0.1  # every tag of the whole-frame search, at its corners
        assert {d.tag_id for d in b} <= ids            # anything more is a real tag (one at the image's edge)
    assert tracker.full_searches < len(drive) / 2  # most frames were followed, not searched


def test_a_tag_gone_from_its_place_makes_a_whole_frame_search_on_the_same_frame():
    cam = SimCamera(seed=1)
    T_wc = world_from_camera(0.0, 0.0, 0.0, CameraMount().robot_from_camera())
    tag = TagPlacement.upright(9, 0.7, 0.0, 0.08, math.pi, 0.06)
    moved = TagPlacement.upright(9, 0.7, 0.15, 0.08, math.pi, 0.06)  # jumps ~ 270 px: no follow reaches it
    tracker = TagTracker(TagDetector(), TrackingParams(full_every=50))
    first = tracker.detect(cam.render(T_wc, [tag]).image)
    frame = cam.render(T_wc, [moved])
    second = tracker.detect(frame.image)
    assert [d.tag_id for d in first] == [9] and [d.tag_id for d in second] == [9]
    assert np.abs(second[0].corners - frame.truth[0].corners).max() < 0.2
    assert tracker.lost == 1 and tracker.full_searches == 2
    assert tracker.detect(cam.render(T_wc, []).image) == []  # and a tag that left: nothing reported


def test_a_tag_coming_into_view_is_found_at_the_next_whole_frame_search_or_at_once_with_newcomers():
    cam = SimCamera(seed=2)
    T_wc = world_from_camera(0.0, 0.0, 0.0, CameraMount().robot_from_camera())
    a = TagPlacement.upright(4, 0.8, 0.1, 0.08, math.pi, 0.06)
    b = TagPlacement.upright(8, 0.8, -0.15, 0.08, math.pi, 0.06)
    frames = [cam.render(T_wc, [a]).image] + [cam.render(T_wc, [a, b]).image] * 3
    late = TagTracker(TagDetector(), TrackingParams(full_every=3))
    assert [[d.tag_id for d in late.detect(f)] for f in frames] == [[4], [4], [4], [4, 8]]  # searched at frame 3
    at_once = TagTracker(TagDetector(), TrackingParams(full_every=3, newcomers=True))
    assert [[d.tag_id for d in at_once.detect(f)] for f in frames] == [[4], [4, 8], [4, 8], [4, 8]]


def test_tracking_off_searches_every_frame(drive):
    tracker = TagTracker(TagDetector(), TrackingParams(enabled=False))
    for image in drive[:3]:
        tracker.detect(image)
    assert tracker.full_searches == 3 and tracker.window_searches == 0


def test_tracking_parameters_are_checked():
    with pytest.raises(BotlabError):
        TrackingParams(full_every=0)
    with pytest.raises(BotlabError):
        TrackingParams(margin_px=-1)


def test_code_check_tells_the_tag_from_another_id_a_turn_and_a_blank(drive):
    image = drive[0]
    for det in TagDetector().detect(image):
        assert code_errors(image, det.corners, det.tag_id) == 0
        assert code_errors(image, det.corners, (det.tag_id + 1) % 587) > 5
        assert code_errors(image, np.roll(det.corners, 1, axis=0), det.tag_id) > 5
    blank = np.full_like(image, 128)
    assert code_errors(blank, TagDetector().detect(image)[0].corners, 3) == 36


def test_edge_fit_reaching_a_cell_recovers_corners_three_pixels_off():
    cam = SimCamera(seed=3)
    T_wc = world_from_camera(0.0, 0.0, 0.0, CameraMount().robot_from_camera())
    frame = cam.render(T_wc, [TagPlacement.upright(21, 0.6, 0.05, 0.08, math.pi + 0.3, 0.06)], WALLS)
    truth = frame.truth[0].corners
    start = truth + [5.0, -4.5]
    near, held_near = refine_quads_checked(frame.image, start[None], 3)
    far, held_far = refine_quads_checked(frame.image, start[None], 3, reach_cells=0.9)
    assert held_far[0] and np.abs(far[0] - truth).max() < 0.1
    assert not (held_near[0] and np.abs(near[0] - truth).max() < 0.1)  # the usual window does not reach


def _edge_error(supersample: int, phase: float, depth: float, size: float = 0.04) -> float:
    """A frontal tag's left edge put at u = 400 + phase: where its pixels' covered fractions place it, minus that."""
    params = CameraRenderParams(blur_sigma=0.0, noise_std=0.0, supersample=supersample)
    cam = SimCamera(params=params)
    K = cam.camera.K
    u = 400.0 + phase
    x = (u - K[0, 2]) * depth / K[0, 0] + size / 2  # camera axes: the tag's centre, its face towards the camera
    tag = TagPlacement(1, np.array([[1, 0, 0, x], [0, -1, 0, 0.0], [0, 0, -1, depth], [0, 0, 0, 1]]), size)
    frame = cam.render(np.eye(4), [tag])
    assert abs(frame.truth[0].corners[0, 0] - u) < 1e-6
    row = frame.image[int(round(frame.truth[0].corners[:, 1].mean())), 397:404].astype(float)
    white = (row - params.tag_black) / (params.tag_white - params.tag_black)  # white quiet zone left of the edge
    return float(396.5 + white.sum() - u)


def test_simulated_pixels_integrate_over_their_area_so_edges_sit_where_the_geometry_puts_them():
    phases, depths = (0.1, 0.3, 0.5, 0.7, 0.9), (0.5, 1.2)
    area = [abs(_edge_error(4, p, d)) for p in phases for d in depths]
    point = [abs(_edge_error(1, p, d)) for p in phases for d in depths]
    assert max(area) < 0.02          # gray-level rounding only
    assert max(point) > 0.1          # point samples (the renderer before): edges off with their sub-pixel phase


def test_tag_pose_at_half_a_meter_within_a_centimeter_and_a_degree_over_random_poses():
    """The issue's figure (`botlab bench vision --section pose`: 0.85 deg the worst of 1000 poses). A tag seen
    almost face-on is the hard case: its tilt rests on sub-pixel foreshortening, so the tail is loose."""
    rng = np.random.default_rng(7)
    cam = SimCamera(seed=7)
    mount = CameraMount()
    T_wc = world_from_camera(0.0, 0.0, 0.0, mount.robot_from_camera())
    detector = TagDetector()
    pos, ang = [], []
    for _ in range(40):
        bearing = rng.uniform(-0.35, 0.35)
        tag = TagPlacement.upright(int(rng.integers(0, 587)), 0.5 * math.cos(bearing) + mount.x,
                                   0.5 * math.sin(bearing), rng.uniform(0.03, 0.12),
                                   math.pi + bearing + rng.uniform(-0.7, 0.7), 0.04)
        frame = cam.render(T_wc, [tag])
        det = [d for d in detector.detect(frame.image) if d.tag_id == tag.tag_id][0]
        est = estimate_pose(det.corners, 0.04, cam.camera).camera_from_tag
        truth = frame.truth[0].camera_from_tag
        pos.append(float(np.linalg.norm(est[:3, 3] - truth[:3, 3])))
        ang.append(math.degrees(rotation_angle(est[:3, :3].T @ truth[:3, :3])))
    assert max(pos) < 0.01 and max(ang) < 1.0 and float(np.mean(ang)) < 0.15


def test_bench_scene_has_tags_in_view():
    assert len(TAGS) == 7 and WALLS.shape == (3, 4)


def test_tracking_settings_load_from_the_vision_toml_section(tmp_path):
    from botlab.config import load_section
    from botlab.vision.node import VisionNode, VisionParams

    good = tmp_path / "good.toml"
    good.write_text("[vision.tracking]\nfull_every = 3\nnewcomers = true\n")
    params = load_section(VisionParams, good, "vision")
    assert params.tracking == TrackingParams(full_every=3, newcomers=True)
    from botlab.runtime.inprocess import InProcessRuntime

    assert VisionNode(InProcessRuntime().bus, params=params).tracker.params.full_every == 3
    bad = tmp_path / "bad.toml"
    bad.write_text("[vision.tracking]\nbogus = 1\n")
    with pytest.raises(BotlabError, match="bogus"):
        load_section(VisionParams, bad, "vision")
