"""botlab.maps: the grid type, .map read/write, images, ROS export, LCM conversion, and bad files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from botlab.maps import (MapFormatError, OccupancyGrid, format_map, grid_to_image, read_image_map, read_map,
                         read_ros_map, save_png, write_map, write_ros_map)
from botlab.msgs.mbot_lcm_msgs.occupancy_grid_t import occupancy_grid_t


def _grid(seed: int = 0, width: int = 7, height: int = 5) -> OccupancyGrid:
    rng = np.random.default_rng(seed)
    cells = rng.integers(-128, 128, size=(height, width)).astype(np.int8)
    return OccupancyGrid(cells, -1.25, 2.5, 0.05)


def test_world_to_cell_is_a_truncating_cast() -> None:
    grid = OccupancyGrid.empty(10, 10, 0.05, -5, -5)
    assert (grid.width, grid.height) == (200, 200)
    assert grid.world_to_cell(0.0, 0.0) == (100, 100)
    assert grid.world_to_cell(-4.999, 4.999) == (0, 199)
    # C's int() truncates toward zero: just below the origin is still cell 0, as in the original botlab.
    assert grid.world_to_cell(-5.01, -5.04) == (0, 0)
    assert grid.world_to_cell(-5.06, -5.0) == (-1, 0)
    xs, ys = grid.world_to_cell(np.array([-5.01, 0.0, 4.999]), np.array([0.0, 0.024, -5.06]))
    assert xs.tolist() == [0, 100, 199] and ys.tolist() == [100, 100, -1]
    for x, y in [(-5.01, 0.0), (0.0, 0.024), (4.999, -5.06)]:
        assert grid.world_to_cell(x, y) == (int((x + 5) / 0.05), int((y + 5) / 0.05))


def test_cell_to_world_is_the_cell_centre_and_in_bounds() -> None:
    grid = OccupancyGrid.empty(2, 1, 0.1, 0.0, 0.0)
    assert grid.cell_to_world(0, 0) == pytest.approx((0.05, 0.05))
    assert grid.world_to_cell(*grid.cell_to_world(13, 7)) == (13, 7)
    assert grid.in_bounds(19, 9) and not grid.in_bounds(20, 0) and not grid.in_bounds(0, -1)
    assert grid.in_bounds(np.array([0, 20, 5]), np.array([0, 0, 10])).tolist() == [True, False, False]
    wx, wy = grid.cell_to_world(np.arange(3), np.zeros(3))
    assert wx.tolist() == pytest.approx([0.05, 0.15, 0.25])


def test_empty_is_unknown_and_centred() -> None:
    grid = OccupancyGrid.empty(4, 2, 0.05)
    assert grid.cells.shape == (40, 80) and grid.cells.dtype == np.int8 and not grid.cells.any()
    assert (grid.origin_x, grid.origin_y) == (-2.0, -1.0)


def test_grid_rejects_bad_cells() -> None:
    with pytest.raises(ValueError):
        OccupancyGrid(np.zeros(5, np.int8), 0, 0, 0.05)
    with pytest.raises(ValueError):
        OccupancyGrid(np.full((2, 2), 200), 0, 0, 0.05)
    with pytest.raises(ValueError):
        OccupancyGrid(np.zeros((2, 2), np.int8), 0, 0, 0.0)
    assert OccupancyGrid(np.full((2, 2), -3), 0, 0, 1).cells.dtype == np.int8


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), width=st.integers(1, 30), height=st.integers(1, 30))
def test_map_text_round_trip(seed: int, width: int, height: int) -> None:
    grid = _grid(seed, width, height)
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "g.map"
        write_map(grid, path)
        back = read_map(path)
    assert np.array_equal(back.cells, grid.cells)
    assert (back.origin_x, back.origin_y, back.meters_per_cell) == (grid.origin_x, grid.origin_y, grid.meters_per_cell)


def test_map_text_is_the_original_layout() -> None:
    grid = OccupancyGrid(np.array([[1, -2, 0], [127, -128, 5]], np.int8), -5.0, -7.5, 0.05)
    assert format_map(grid) == "-5 -7.5 3 2 0.05\n1 -2 0 \n127 -128 5 \n"


def test_message_round_trip_and_byte_slicing() -> None:
    grid = _grid(3, 9, 4)
    msg = grid.to_message(utime=1234)
    assert (msg.width, msg.height, msg.num_cells, msg.utime) == (9, 4, 36, 1234)
    data = msg.encode()
    assert grid.to_bytes(1234) == data
    for back in (OccupancyGrid.from_message(occupancy_grid_t.decode(data)), OccupancyGrid.from_message(data)):
        assert np.array_equal(back.cells, grid.cells)
        assert back.origin_x == pytest.approx(grid.origin_x) and back.meters_per_cell == pytest.approx(0.05)
    # cell (x=2, y=1) sits at index y*width + x in the message
    assert msg.cells[1 * 9 + 2] == grid.cells[1, 2]


def test_message_with_inconsistent_sizes_is_rejected() -> None:
    msg = _grid().to_message()
    msg.width = 3
    with pytest.raises(ValueError):
        OccupancyGrid.from_message(msg)
    with pytest.raises(ValueError):
        OccupancyGrid.from_bytes(_grid().to_bytes()[:-1])


def test_image_is_y_up(tmp_path: Path) -> None:
    cells = np.zeros((4, 3), np.int8)
    cells[0, 0] = 127  # bottom-left in the world: occupied
    cells[3, 2] = -128  # top-right: free
    grid = OccupancyGrid(cells, 0, 0, 0.1)
    image = grid_to_image(grid)
    assert image.shape == (4, 3, 3) and image.dtype == np.uint8
    assert image[3, 0].tolist() == [0, 0, 0]  # bottom-left pixel dark
    assert image[0, 2].tolist() == [255, 255, 255]  # top-right pixel white
    assert image[1, 1].tolist() == [127, 127, 127]  # unknown grey
    save_png(grid, tmp_path / "g.png")
    import cv2

    assert np.array_equal(cv2.imread(str(tmp_path / "g.png"), cv2.IMREAD_GRAYSCALE), image[:, :, 0])
    assert np.array_equal(read_image_map(tmp_path / "g.png", 0.1, 0, 0).cells, cells)


def test_ros_pair_round_trip_and_thresholds(tmp_path: Path) -> None:
    grid = _grid(5, 11, 6)
    yaml_path = write_ros_map(grid, tmp_path / "m.pgm")
    text = yaml_path.read_text()
    for key in ("image: m.pgm", "resolution: 0.05", "origin: [-1.25, 2.5, 0]", "negate: 0",
                "occupied_thresh:", "free_thresh:"):
        assert key in text
    pgm = (tmp_path / "m.pgm").read_bytes()
    assert pgm.startswith(b"P5\n") and pgm.endswith(bytes((127 - grid.cells.astype(int))[::-1].astype(np.uint8)))
    back = read_ros_map(yaml_path)
    assert np.array_equal(back.cells, grid.cells) and back.origin_y == 2.5
    # map_server's own rule on our pixels gives botlab's classes (>0 occupied, <0 free, 0 unknown)
    fields = dict(line.split(": ", 1) for line in text.splitlines())
    occ = (255 - (127 - grid.cells.astype(float))) / 255.0
    ros = np.where(occ > float(fields["occupied_thresh"]), 1, np.where(occ < float(fields["free_thresh"]), -1, 0))
    assert np.array_equal(ros, np.sign(grid.cells))


def test_ros_trinary_map_from_elsewhere(tmp_path: Path) -> None:
    pixels = np.array([[0, 205, 254]], np.uint8)
    (tmp_path / "t.pgm").write_bytes(b"P5\n# CREATOR: map_saver.cpp 0.050 m/pix\n3 1\n255\n" + pixels.tobytes())
    (tmp_path / "t.yaml").write_text("image: t.pgm\nresolution: 0.050000\norigin: [-10.0, -10.0, 0.0]\n"
                                     "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    grid = read_ros_map(tmp_path / "t.yaml")
    assert grid.cells.tolist() == [[127, 0, -127]] and grid.origin_x == -10.0


# --- malformed .map files ----------------------------------------------------------------

GOOD = "0 0 3 2 0.05\n1 2 3 \n4 5 6 \n"


@pytest.mark.parametrize("text, line, words", [
    ("0 0 3 0.05\n1 2 3\n", 1, "header"),
    ("0 0 3.5 2 0.05\n1 2 3\n4 5 6\n", 1, "integers"),
    ("0 0 3 2 -1\n1 2 3\n4 5 6\n", 1, "meters_per_cell"),
    ("x 0 3 2 0.05\n1 2 3\n4 5 6\n", 1, "numbers"),
    ("0 0 3 2 0.05\n1 2 3\n4 5\n", 3, "short row"),
    ("0 0 3 2 0.05\n1 2 3 4\n4 5 6\n", 2, "long row"),
    ("0 0 3 2 0.05\n1 2 3\n", 3, "1 row(s)"),
    ("0 0 3 2 0.05\n1 2 3\n4 5 6\n7 8 9\n", 4, "3 row(s)"),
    ("0 0 3 2 0.05\n1 2 3\n4 5.5 6\n", 3, "'5.5'"),
    ("0 0 3 2 0.05\n1 2 3\n4 5 128\n", 3, "outside int8"),
    ("0 0 3 2 0.05\n1 -129 3\n4 5 6\n", 2, "outside int8"),
    ("", 1, "empty"),
    ("0 0 100000 100000 0.05\n1 2 3\n", 1, "too few values"),  # no 10 GB allocation for a lying header
])
def test_malformed_map_names_the_line(tmp_path: Path, text: str, line: int, words: str) -> None:
    path = tmp_path / "bad.map"
    path.write_text(text)
    with pytest.raises(MapFormatError) as info:
        read_map(path)
    assert info.value.line == line
    assert f"line {line}" in str(info.value) and words in str(info.value)


def test_good_small_map_and_trailing_blank_lines(tmp_path: Path) -> None:
    path = tmp_path / "ok.map"
    path.write_text(GOOD + "\n\n")
    assert read_map(path).cells.tolist() == [[1, 2, 3], [4, 5, 6]]


def test_binary_garbage_and_missing_map(tmp_path: Path) -> None:
    path = tmp_path / "bin.map"
    path.write_bytes(bytes(range(256)))
    with pytest.raises(MapFormatError):
        read_map(path)
    with pytest.raises(MapFormatError, match="no such map file"):
        read_map(tmp_path / "absent.map")


@settings(max_examples=150, deadline=None)
@given(data=st.data())
def test_mangled_map_text_is_a_grid_or_a_map_format_error(data) -> None:
    """Delete, insert or replace a few characters anywhere: never an exception other than MapFormatError."""
    import tempfile

    text = list(format_map(_grid(1, 4, 3)))
    for _ in range(data.draw(st.integers(1, 4))):
        pos = data.draw(st.integers(0, len(text)))
        op = data.draw(st.sampled_from(["delete", "insert", "replace"]))
        char = data.draw(st.sampled_from(list("0123456789 -+.\nxe\t\x00é")))
        if op == "insert":
            text.insert(pos, char)
        elif text and pos < len(text):
            if op == "delete":
                del text[pos]
            else:
                text[pos] = char
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "m.map"
        path.write_bytes("".join(text).encode("utf-8"))
        try:
            grid = read_map(path)
        except MapFormatError as exc:
            assert exc.line is None or exc.line >= 1
            return
    assert grid.cells.dtype == np.int8 and grid.cells.shape == (grid.height, grid.width)
