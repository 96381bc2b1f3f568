"""Issue 13, the smaller findings: replay picture alignment, map checks before replaying, finite cell size,
one world-to-cell rule, undecodable messages counted under their own input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from botlab.cli import main as cli_main
from botlab.logs import LogWriter, read_events
from botlab.maps import OccupancyGrid, read_map
from botlab.maps.errors import MapFormatError
from botlab.msgs import registry
from botlab.planning.distances import DistanceGrid
from botlab.slam.replay import _truth_in_map_frame, replay
from test_replay import PARTICLES, write_log

OFFSET = (-1.16, 0.0)


def shifted_truth_log(src, dst):
    """The log with TRUE_POSE 1.16 m further off in x: ground truth in a frame of its own."""
    with LogWriter(dst) as out:
        for ev in read_events(src):
            data = ev.data
            if ev.channel == "TRUE_POSE":
                msg = registry.decode(data)
                msg.x += OFFSET[0]
                data = msg.encode()
            out.write(ev.channel, ev.timestamp, data)
    return dst


def test_replay_picture_draws_the_truth_in_botlabs_frame_as_rms_aligns(tmp_path):
    src = shifted_truth_log(write_log(tmp_path / "a.log"), tmp_path / "shifted.log")
    result = replay(src, params=PARTICLES, progress=False, write_png=False)
    truth = np.array([(m.x, m.y, m.theta) for e in read_events(result.output_log) if e.channel == "TRUE_POSE"
                      for m in [registry.decode(e.data)]])
    drawn, label = _truth_in_map_frame(result, truth)
    assert "moved into botlab's map frame" in label and "as botlab rms aligns" in label
    ours = result.scan_poses[:, 1:3]

    def nearest(track):  # each botlab per-scan pose's distance to the nearest drawn truth pose
        return np.array([np.hypot(*(track[:, :2] - p).T).min() for p in ours])

    # as logged the truth lies more than a metre from botlab's poses; drawn, it lies on them
    assert nearest(truth).min() > 1.0
    assert nearest(drawn).max() < 0.05


def test_replay_checks_the_map_to_compare_before_replaying(tmp_path, capsys):
    src = write_log(tmp_path / "c.log", seconds=1.0)
    bad = tmp_path / "bad.map"
    bad.write_text("not a map\n")
    out = tmp_path / "c_out.log"
    assert cli_main(["replay", str(src), "-o", str(out), "--compare-map", str(bad), "-q"]) == 2
    assert "bad.map" in capsys.readouterr().err
    assert not out.exists() and not out.with_suffix(".map").exists()  # nothing was written
    assert cli_main(["replay", str(src), "-o", str(out), "--compare-map", str(tmp_path / "none.map"), "-q"]) == 2
    assert not out.exists()


def test_a_map_header_with_an_infinite_cell_size_says_finite(tmp_path):
    path = tmp_path / "inf.map"
    path.write_text("-5 -5 2 1 inf\n0 0\n")
    with pytest.raises(MapFormatError, match="finite"):
        read_map(path)
    with pytest.raises(ValueError, match="finite"):
        OccupancyGrid(np.zeros((2, 2), np.int8), 0.0, 0.0, math.inf)


def test_world_to_cell_has_one_rule_for_points_that_are_not_finite():
    grid = OccupancyGrid.empty(1.0, 1.0, 0.05)
    dist = DistanceGrid.from_grid(grid)
    for x, y in ((math.nan, 0.0), (0.0, math.inf), (-math.inf, math.nan), (1e300, 0.0)):
        assert grid.world_to_cell(x, y) == (-1, -1) == dist.world_to_cell(x, y)
    assert grid.world_to_cell(0.01, 0.01) == dist.world_to_cell(0.01, 0.01) == (10, 10)
    cx, cy = grid.world_to_cell(np.array([0.01, math.nan]), np.array([0.01, 0.0]))
    assert cx.tolist() == [10, -1] and cy.tolist() == [10, -1]


def test_undecodable_messages_are_counted_under_their_own_input(tmp_path):
    src = write_log(tmp_path / "d.log", seconds=1.0)
    garbage = tmp_path / "garbage.log"
    junk = b"\x00" * 8 + b"not a message"
    with LogWriter(garbage) as out:
        for i, ev in enumerate(read_events(src)):
            out.write(ev.channel, ev.timestamp, ev.data)
            if i == 20:
                out.write("TRUE_POSE", ev.timestamp, junk)
                out.write("RESET_ODOMETRY", ev.timestamp, junk)
    result = replay(garbage, params=PARTICLES, progress=False, write_png=False, mode="mapping")
    c = result.counters
    assert c["odometry_invalid"] == 0
    assert c["reference_dropped"] >= 1 and c["odometry_resets_invalid"] == 1
