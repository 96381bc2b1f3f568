"""Every shared .map round-trips; the sweep map exports to PNG and PGM/YAML the right way up."""

from __future__ import annotations

import filecmp
from pathlib import Path

import numpy as np
import pytest

from botlab.maps import read_map, read_ros_map, save_png, write_map, write_ros_map
from conftest import DATA, shared_path

SHARED_MAPS = sorted(DATA.glob("astar/*.map")) + sorted(DATA.glob("botlab_logs/*.map"))
# wide.map has one row (line 152) with two trailing spaces where the botlab writer puts one.
NOT_BYTE_IDENTICAL = {"wide.map"}


@pytest.mark.parametrize("name", [p.relative_to(DATA).as_posix() for p in SHARED_MAPS] or ["astar/maze.map"])
def test_shared_map_round_trip(tmp_path: Path, name: str) -> None:
    src = shared_path("data", name)
    grid = read_map(src)
    out = tmp_path / "out.map"
    write_map(grid, out)
    back = read_map(out)
    assert np.array_equal(back.cells, grid.cells)
    assert (back.origin_x, back.origin_y, back.meters_per_cell) == (grid.origin_x, grid.origin_y, grid.meters_per_cell)
    # the numbers in the text itself, in file order
    numbers = src.read_text().split()
    assert [int(v) for v in numbers[5:]] == grid.cells.ravel().tolist()
    if src.name not in NOT_BYTE_IDENTICAL:
        assert filecmp.cmp(src, out, shallow=False)


def test_sweep_map_exports_the_right_way_up(tmp_path: Path) -> None:
    import cv2

    grid = read_map(shared_path("data", "botlab_logs", "sweep_drive_square_10mx10m_5cm.map"))
    save_png(grid, tmp_path / "m.png")
    yaml_path = write_ros_map(grid, tmp_path / "m.pgm")
    png = cv2.imread(str(tmp_path / "m.png"), cv2.IMREAD_GRAYSCALE)
    pgm = cv2.imread(str(tmp_path / "m.pgm"), cv2.IMREAD_GRAYSCALE)
    assert png.shape == pgm.shape == (200, 200)
    assert np.array_equal(png, pgm)
    # the lowest known row of the world (smallest y) is the lowest non-grey row of the image
    known_rows = np.nonzero((grid.cells != 0).any(axis=1))[0]
    image_rows = np.nonzero((png != 127).any(axis=1))[0]
    assert image_rows.max() == 199 - known_rows.min() and image_rows.min() == 199 - known_rows.max()
    ys, xs = np.nonzero(grid.cells > 100)
    assert (png[199 - ys, xs] < 30).all()
    assert np.array_equal(read_ros_map(yaml_path).cells, grid.cells)
    assert "origin: [-5, -5, 0]" in yaml_path.read_text()
