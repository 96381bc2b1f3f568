"""botlab.evaluation.compare_maps: overlap and wall distances between two grids."""

from __future__ import annotations

import pytest

from botlab.errors import BotlabError
from botlab.evaluation import compare_maps
from botlab.maps import OccupancyGrid, read_map
from conftest import shared_path


def walls(shift: int = 0) -> OccupancyGrid:
    g = OccupancyGrid.empty(4.0, 4.0, 0.05, -2.0, -2.0)
    g.cells[10:70, 10:70] = -40
    g.cells[10 + shift, 10:70] = 90
    g.cells[10:70, 69] = 90
    return g


def test_identical_maps_agree_fully():
    c = compare_maps(walls(), walls())
    assert c.occupied_iou == 1.0 and c.free_iou == 1.0 and c.class_agreement == 1.0
    assert c.mean_wall_distance_m == 0.0 and c.walls_within_one_cell == 1.0


def test_a_wall_one_cell_off_is_within_one_cell():
    c = compare_maps(walls(0), walls(1))
    assert c.occupied_iou < 0.6
    assert c.walls_within_one_cell == 1.0
    assert 0.0 < c.mean_wall_distance_m <= 0.05
    assert "IoU" in c.describe()


def test_grids_that_do_not_line_up_are_a_clear_error():
    with pytest.raises(BotlabError):
        compare_maps(walls(), OccupancyGrid.empty(4.0, 4.0, 0.025, -2.0, -2.0))


def test_staff_maps_of_the_two_logs_differ():
    a = read_map(shared_path("data", "botlab_logs", "sweep_convex_10mx10m_5cm.map"))
    b = read_map(shared_path("data", "botlab_logs", "sweep_drive_square_10mx10m_5cm.map"))
    assert compare_maps(a, a).occupied_iou == 1.0
    assert compare_maps(a, b).occupied_iou < 0.5
