"""botlab.viz: a map with trajectories drawn where they are, cropped, with a legend; clear errors."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from botlab.errors import BotlabError
from botlab.maps import OccupancyGrid
from botlab.viz import TrajectoryStyle, draw_trajectories, save_trajectories_png
from botlab.viz.trajectories import crop_box, world_to_pixels


def room() -> OccupancyGrid:
    g = OccupancyGrid.empty(4.0, 4.0, 0.05, -2.0, -2.0)  # 80 x 80 cells
    g.cells[10:70, 10:70] = -50
    g.cells[10, 10:70] = g.cells[69, 10:70] = 100
    return g


def test_trajectory_is_drawn_at_its_world_position_y_up():
    g = room()
    line = np.array([[-1.0, 1.0, 0.0], [1.0, 1.0, 0.0]])  # y = +1: the upper half of the picture
    img = draw_trajectories(g, [TrajectoryStyle("path", line, (0, 0, 255))], crop=False)
    band = img.shape[0] - 80 * 10  # 800 px picture (scale 10) below the legend band
    assert band > 0 and img.shape[1] == 800
    col, row = world_to_pixels(g, np.array([[0.0, 1.0]]), 10)[0]
    px = img[band + int(row), int(col)]
    assert px[2] > 200 and px[0] < 60  # red
    # the same place in the lower half stays map-coloured (free at -50: grey 127 + 50)
    col2, row2 = world_to_pixels(g, np.array([[0.0, -1.0]]), 10)[0]
    assert tuple(int(v) for v in img[band + int(row2), int(col2)]) == (177, 177, 177)
    assert row < row2  # y up


def test_crop_keeps_the_known_map_and_the_trajectories():
    g = room()
    box = crop_box(g, [TrajectoryStyle("t", np.array([[1.9, 1.9, 0.0]]))])
    assert box[0] == 0 and box[1] == 0  # 10 cells margin around x, y = 10
    assert box[2] == 80 and box[3] == 80  # the pose in cell 78 reaches the edge with its margin
    assert crop_box(OccupancyGrid.empty(1, 1, 0.05), []) == (0, 0, 20, 20)


def test_save_png_reads_back_and_bad_paths_are_clear_errors(tmp_path):
    g = room()
    styles = [TrajectoryStyle("a", np.array([[0, 0, 0], [0.5, 0.5, 0]])), TrajectoryStyle("empty", np.empty((0, 3)))]
    path = tmp_path / "m.png"
    img = save_trajectories_png(g, path, styles, title="test")
    back = cv2.imread(str(path))
    assert back is not None and back.shape == img.shape
    with pytest.raises(BotlabError):
        save_trajectories_png(g, tmp_path / "missing_dir" / "m.png", styles)
    with pytest.raises(BotlabError):
        save_trajectories_png(g, tmp_path / "m.unknownext", styles)


def test_non_finite_poses_are_skipped_not_fatal():
    g = room()
    bad = np.array([[0, 0, 0], [np.nan, 1, 0], [1, 1, 0]])
    img = draw_trajectories(g, [TrajectoryStyle("nan", bad)])
    assert img.dtype == np.uint8 and img.ndim == 3
