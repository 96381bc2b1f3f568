"""`botlab vision ...` end to end: JSON output, calibrate -o, extrinsics, and every bad input a clear exit 2."""

from __future__ import annotations

import json
import math

import cv2
import numpy as np
import pytest

from botlab.cli import main
from botlab.sim.camera import SimCamera, TagPlacement, world_from_camera
from botlab.vision.camera_model import report_camera, save_camera_info
from botlab.vision.mount import CameraMount, load_mount


def _tag_image(tmp_path, mount: CameraMount | None = None, name="tag.png"):
    mount = mount or CameraMount()
    cam = SimCamera(seed=0)
    tag = TagPlacement.upright(5, 0.6, 0.05, 0.1, math.pi - 0.2, 0.06)
    frame = cam.render(world_from_camera(0.0, 0.0, 0.0, mount.robot_from_camera()), [tag])
    path = tmp_path / name
    cv2.imwrite(str(path), frame.image)
    return path, frame


def test_detect_json_one_object_per_image_with_pose(tmp_path, capsys):
    image, frame = _tag_image(tmp_path)
    info = save_camera_info(report_camera(), tmp_path / "cam.yaml")
    assert main(["vision", "detect", str(image), str(image), "--camera-info", str(info), "--tag-size", "0.06",
                 "--json"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 2
    obj = json.loads(lines[0])
    assert obj["image"] == str(image)
    (det,) = obj["detections"]
    assert det["id"] == 5 and np.array(det["corners"]).shape == (4, 2)
    truth = frame.truth[0].camera_from_tag[:3, 3]
    assert np.linalg.norm(np.array(det["pose"]["t"]) - truth) < 0.005


def test_detect_without_camera_model_has_no_pose(tmp_path, capsys):
    image, _ = _tag_image(tmp_path)
    assert main(["vision", "detect", str(image), "--json"]) == 0
    det = json.loads(capsys.readouterr().out)["detections"][0]
    assert "pose" not in det


def test_calibrate_writes_camera_info(tmp_path, capsys):
    from botlab.sim.camera_views import render_board_views
    from botlab.vision.boards import BoardSpec
    from botlab.vision.camera_model import load_camera_info

    folder = tmp_path / "views"
    folder.mkdir()
    for name, image, _ in render_board_views(BoardSpec("acircles", 4, 11, 0.02), report_camera(), 14, seed=5):
        cv2.imwrite(str(folder / f"{name}.png"), image)
    out = tmp_path / "camera.yaml"
    assert main(["vision", "calibrate", str(folder), "--pattern", "acircles", "--board", "4x11", "--square", "0.02",
                 "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "reprojection error" in text and "coverage" in text and "K =" in text
    model = load_camera_info(out)
    assert abs(model.fx / report_camera().fx - 1) < 0.01


def test_extrinsics_recovers_the_mount(tmp_path, capsys):
    mount = CameraMount(x=0.07, y=0.01, z=0.11, pitch=math.radians(12))
    image, _ = _tag_image(tmp_path, mount)
    info = save_camera_info(report_camera(), tmp_path / "cam.yaml")
    assert main(["vision", "extrinsics", str(image), "--camera-info", str(info), "--tag-size", "0.06",
                 "--tag-pose", "0.6", "0.05", "0.1", str(math.pi - 0.2)]) == 0
    found = load_mount(tmp_path / "cam.extrinsics.yaml")
    assert np.allclose([found.x, found.y, found.z], [mount.x, mount.y, mount.z], atol=0.005)
    assert abs(found.pitch - mount.pitch) < math.radians(1.0)


# ---- bad input: a clear message, exit 2, never a traceback ---------------------------------------
def _fails(argv, capsys, needle):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err, err


def test_unreadable_image(tmp_path, capsys):
    bad = tmp_path / "bad.jpg"
    bad.write_bytes(b"\xff\xd8 not really a jpeg")
    _fails(["vision", "detect", str(bad)], capsys, "not a readable image")
    _fails(["vision", "detect", str(tmp_path / "missing.png")], capsys, "not found")


def test_folder_with_no_pattern(tmp_path, capsys):
    for k in range(12):
        cv2.imwrite(str(tmp_path / f"blank{k}.png"), np.full((120, 160), 200, np.uint8))
    _fails(["vision", "calibrate", str(tmp_path), "--board", "9x6", "--square", "0.025"], capsys,
           "found in only 0 of 12")
    empty = tmp_path / "empty"
    empty.mkdir()
    _fails(["vision", "calibrate", str(empty), "--board", "9x6", "--square", "0.025"], capsys, "no images")


def test_camera_that_does_not_open(capsys):
    _fails(["vision", "calibrate", "--camera", "/dev/no-such-camera", "--board", "9x6", "--square", "0.025"],
           capsys, "cannot open camera")
    _fails(["vision", "node", "--camera", "/dev/no-such-camera", "--duration", "1"], capsys, "cannot open camera")


@pytest.mark.parametrize("size", ["0", "-0.05"])
def test_zero_or_negative_tag_size(tmp_path, capsys, size):
    image, _ = _tag_image(tmp_path)
    info = save_camera_info(report_camera(), tmp_path / "cam.yaml")
    _fails(["vision", "detect", str(image), "--camera-info", str(info), "--tag-size", size], capsys, "tag size")


@pytest.mark.parametrize("matrix, needle", [
    ("[1, 0, 0, 0, 1, 0, 0, 0]", "camera_matrix must be 3x3"),
    ("[0, 0, 640, 0, 1266, 360, 0, 0, 1]", "focal lengths"),
    ("[1266, 0, 640, 5, 1266, 360, 0, 0, 1]", "must be [fx s cx; 0 fy cy; 0 0 1]"),
    ("[1266, 0, 640, 0, 1266, 360, 0, 0, x]", "list of numbers"),
])
def test_camera_info_with_a_wrong_matrix(tmp_path, capsys, matrix, needle):
    image, _ = _tag_image(tmp_path)
    info = tmp_path / "bad.yaml"
    info.write_text(f"image_width: 1280\nimage_height: 720\ncamera_matrix:\n  rows: 3\n  cols: 3\n  data: {matrix}\n")
    _fails(["vision", "detect", str(image), "--camera-info", str(info), "--tag-size", "0.05"], capsys, needle)


def test_camera_info_not_yaml_or_missing(tmp_path, capsys):
    image, _ = _tag_image(tmp_path)
    info = tmp_path / "bad.yaml"
    info.write_text("camera_matrix: [unclosed\n")
    _fails(["vision", "detect", str(image), "--camera-info", str(info), "--tag-size", "0.05"], capsys, "not valid YAML")
    _fails(["vision", "detect", str(image), "--camera-info", str(tmp_path / "nope.yaml"), "--tag-size", "0.05"],
           capsys, "not found")


def test_bad_board_argument(tmp_path, capsys):
    _fails(["vision", "calibrate", str(tmp_path), "--board", "nine", "--square", "0.025"], capsys, "COLSxROWS")
    _fails(["vision", "calibrate", str(tmp_path), "--board", "9x6", "--square", "-1"], capsys, "positive")


def test_node_on_a_video_file_camera(tmp_path, capsys):
    """The robot's driver path (cv2.VideoCapture) on a recorded video: frames in, one summary line out."""
    cam = SimCamera(seed=0)
    tag = TagPlacement.upright(5, 0.6, 0.0, 0.1, math.pi, 0.06)
    video = tmp_path / "cam.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 10, (1280, 720), isColor=False)
    if not writer.isOpened():
        pytest.skip("this OpenCV build cannot write MJPG video")
    for k in range(6):
        frame = cam.render(world_from_camera(-0.02 * k, 0.0, 0.0, CameraMount().robot_from_camera()), [tag])
        writer.write(frame.image)
    writer.release()
    assert main(["vision", "node", "--camera", str(video), "--lcm-url", "memq://", "--duration", "30"]) == 0
    err = capsys.readouterr().err
    assert "vision: 6 frames" in err, err
