"""ROS map_server YAML + PGM: layouts ROS tools write, trinary / scale / raw, negate, thresholds."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from botlab.maps import MapFormatError, OccupancyGrid, read_ros_map, write_ros_map
from botlab.maps.convert import load_grid, save_grid

# the layout yaml-cpp emitters (nav2's map_saver and others) write: block-list origin; plus comments
NAV2_YAML = """# saved by a ROS map saver
image: {image}
mode: {mode}
resolution: 0.05   # metres per pixel
origin:
  - -10
  - -7.5
  - 0
negate: {negate}
occupied_thresh: 0.65
free_thresh: 0.196
"""


def _pgm(path: Path, pixels: np.ndarray, comment: str = "# CREATOR: map_saver.cpp 0.050 m/pix") -> None:
    h, w = pixels.shape
    path.write_bytes(f"P5\n{comment}\n{w} {h}\n255\n".encode() + pixels.astype(np.uint8).tobytes())


def _write(tmp_path: Path, pixels, mode="trinary", negate=0, image="map.pgm") -> Path:
    _pgm(tmp_path / "map.pgm", np.asarray(pixels))
    yaml = tmp_path / "map.yaml"
    yaml.write_text(NAV2_YAML.format(image=image, mode=mode, negate=negate))
    return yaml


def test_a_nav2_map_with_block_list_origin_and_comments_loads(tmp_path: Path) -> None:
    # top image row is the map's last row (y up); map_saver's 0 / 205 / 254
    yaml = _write(tmp_path, [[0, 205, 254], [254, 254, 0]])
    grid = read_ros_map(yaml)
    assert (grid.origin_x, grid.origin_y, grid.meters_per_cell) == (-10.0, -7.5, 0.05)
    assert grid.cells.tolist() == [[-127, -127, 127], [127, 0, -127]]
    assert np.array_equal(load_grid(tmp_path / "map.pgm").cells, grid.cells)  # the .pgm finds its YAML


def test_flow_list_quoted_image_and_ros1_numbers(tmp_path: Path) -> None:
    _pgm(tmp_path / "m.pgm", np.array([[0, 254]]))
    (tmp_path / "m.yaml").write_text('image: "m.pgm"\nresolution: 0.100000\norigin: [-1.000000, 2.000000, 0.000000]\n'
                                     "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n\n")
    grid = read_ros_map(tmp_path / "m.yaml")
    assert grid.cells.tolist() == [[127, -127]] and grid.origin_y == 2.0 and grid.meters_per_cell == 0.1


def test_thresholds_and_the_three_modes(tmp_path: Path) -> None:
    # occ = (255 - p) / 255 for p = 0, 60, 127, 180, 230, 254: 1.0, .765, .502, .294, .098, .004;
    # occupied above 0.65, free below 0.196
    pixels = [[0, 60, 127, 180, 230, 254]]
    trinary = read_ros_map(_write(tmp_path, pixels, "trinary")).cells.tolist()
    assert trinary == [[127, 67, 0, 0, -103, -127]]
    scale = read_ros_map(_write(tmp_path, pixels, "scale")).cells.tolist()
    assert scale == [[127, 67, 0, -53, -103, -127]]  # in between: the grey level itself
    raw = read_ros_map(_write(tmp_path, [[0, 50, 100, 255]], "raw")).cells.tolist()
    assert raw == [[-127, 0, 127, 0]]


def test_negate_inverts_the_image(tmp_path: Path) -> None:
    plain = read_ros_map(_write(tmp_path, [[0, 205, 254]], negate=0)).cells
    inverted = read_ros_map(_write(tmp_path, [[255, 50, 1]], negate=1)).cells
    assert np.array_equal(np.sign(plain), np.sign(inverted)) and inverted.tolist() == [[127, 0, -127]]


def test_scale_mode_transparent_pixels_are_unknown(tmp_path: Path) -> None:
    import cv2

    rgba = np.zeros((1, 3, 4), np.uint8)
    rgba[0, :, :3] = np.array([0, 180, 254])[:, None]
    rgba[0, :, 3] = [255, 0, 255]
    cv2.imwrite(str(tmp_path / "map.png"), rgba)
    yaml = tmp_path / "map.yaml"
    yaml.write_text(NAV2_YAML.format(image="map.png", mode="scale", negate=0))
    assert read_ros_map(yaml).cells.tolist() == [[127, 0, -127]]


def test_botlab_export_round_trips_exactly_through_the_same_reader(tmp_path: Path) -> None:
    rng = np.random.default_rng(2)
    grid = OccupancyGrid(rng.integers(-128, 128, (40, 30)).astype(np.int8), -1.25, 2.5, 0.05)
    for name in ("a.pgm", "b.yaml"):
        save_grid(grid, tmp_path / name)
    for yaml in (tmp_path / "a.yaml", tmp_path / "b.yaml"):
        back = read_ros_map(yaml)
        assert np.array_equal(back.cells, grid.cells)
        assert (back.origin_x, back.origin_y, back.meters_per_cell) == (-1.25, 2.5, 0.05)
    write_ros_map(read_ros_map(tmp_path / "a.yaml"), tmp_path / "c.pgm")
    assert (tmp_path / "c.pgm").read_bytes().split(b"\n", 2)[2] == (tmp_path / "a.pgm").read_bytes().split(b"\n", 2)[2]


@pytest.mark.parametrize("text, message", [
    ("image: m.pgm\nresolution: 0.05\norigin: [0, 0]\n", "origin must be"),
    ("image: m.pgm\nresolution: fast\norigin: [0, 0, 0]\n", "resolution must be a number"),
    ("image: m.pgm\norigin: [0, 0, 0]\n", "lacks 'resolution'"),
    ("image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nmode: fuzzy\n", "mode must be"),
    ("image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 2\n", "negate must be"),
    ("image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0.5]\n", "rotated map origins"),
    ("image: [m.pgm\nresolution: 0.05\n", "not valid YAML"),
    ("- just\n- a list\n", "mapping"),
    ("image: missing.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n", "no such image"),
    ("image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nfree_thresh: 0.9\noccupied_thresh: 0.1\n", "thresholds"),
])
def test_bad_map_yaml_is_a_clear_error(tmp_path: Path, text: str, message: str) -> None:
    _pgm(tmp_path / "m.pgm", np.array([[0]]))
    (tmp_path / "bad.yaml").write_text(text)
    with pytest.raises(MapFormatError, match=message):
        read_ros_map(tmp_path / "bad.yaml")
