"""`botlab plan` and the A* harness: case parsing errors name file and line, exit codes, one-path PNG."""

from __future__ import annotations

import numpy as np
import pytest

from botlab.cli import main
from botlab.maps.grid import OccupancyGrid
from botlab.experiments import plan_cases as harness


def write_map(path, grid: OccupancyGrid) -> None:
    lines = [f"{grid.origin_x} {grid.origin_y} {grid.width} {grid.height} {grid.meters_per_cell}"]
    lines += [" ".join(str(int(v)) for v in row) for row in grid.cells]
    path.write_text("\n".join(lines) + "\n")


def small_world(tmp_path):
    cells = np.full((30, 40), -100, np.int8)
    cells[[0, -1], :] = 100
    cells[:, [0, -1]] = 100
    cells[:20, 20] = 100
    grid = OccupancyGrid(cells, 0.0, 0.0, 0.05)
    write_map(tmp_path / "room.map", grid)
    return grid


def test_read_cases_errors_name_file_and_line(tmp_path):
    p = tmp_path / "room_poses.txt"
    p.write_text("2\n0 0 1 1 1\n0 0 1 x 1\n")
    with pytest.raises(harness.CaseFormatError, match=r"room_poses.txt, line 3"):
        harness.read_cases(p)
    p.write_text("3\n0 0 1 1 1\n")
    with pytest.raises(harness.CaseFormatError, match=r"line 3: expected 3 cases"):
        harness.read_cases(p)
    p.write_text("1\n0 0 1 1 2\n")
    with pytest.raises(harness.CaseFormatError, match=r"line 2: should_exist"):
        harness.read_cases(p)
    p.write_text("one\n")
    with pytest.raises(harness.CaseFormatError, match=r"line 1"):
        harness.read_cases(p)
    p.write_text("1\n0.5 0.5 1.5 1 1\n")
    assert harness.read_cases(p)[0] == harness.Case((0.5, 0.5), (1.5, 1.0), True, 2)


def test_plan_test_passes_fails_and_reports(tmp_path, capsys):
    small_world(tmp_path)
    (tmp_path / "room_poses.txt").write_text("3\n0.3 0.3 1.7 0.3 1\n0.3 0.3 0.01 0.3 0\n0.3 0.3 5 5 0\n")
    assert main(["plan", "test", str(tmp_path), "--repeats", "2"]) == 0
    out = capsys.readouterr().out
    assert "3 of 3 cases passed" in out and "Median" in out and "room" in out
    # a case that wrongly expects no path is named
    (tmp_path / "room_poses.txt").write_text("1\n0.3 0.3 1.7 0.3 0\n")
    assert main(["plan", "test", str(tmp_path), "--repeats", "1"]) == 1
    out = capsys.readouterr().out
    assert "FAILED: room line 2" in out


def test_plan_test_bad_case_file_is_an_error(tmp_path, capsys):
    small_world(tmp_path)
    (tmp_path / "room_poses.txt").write_text("1\n0.3 0.3 oops 0.3 1\n")
    assert main(["plan", "test", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "room_poses.txt, line 2" in err and "Traceback" not in err
    assert main(["plan", "test", str(tmp_path / "missing")]) == 2


def test_plan_one_path_prints_and_writes_png(tmp_path, capsys):
    small_world(tmp_path)
    png = tmp_path / "out.png"
    assert main(["plan", str(tmp_path / "room.map"), "--start", "0.3", "0.3", "--goal", "1.7", "0.3",
                 "--png", str(png)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("path:") and png.stat().st_size > 0
    import cv2

    img = cv2.imread(str(png))
    assert img is not None and img.shape[0] > 30
    # no path: exit 1 with the reason
    assert main(["plan", str(tmp_path / "room.map"), "--start", "0.3", "0.3", "--goal", "9", "9", "--no-png"]) == 1
    assert "goal is outside the map" in capsys.readouterr().out
    assert main(["plan", str(tmp_path / "room.map")]) == 2  # needs --start/--goal


def test_explore_command_runs_and_stops(capsys):
    assert main(["explore", "--url", "memq://", "--duration", "0.3"]) == 0
    assert "exploring on memq://" in capsys.readouterr().err
    assert main(["explore", "--url", "memq://", "--duration", "0.1", "--profile", "X"]) == 2
