"""Restarts that resume (SLAM, controller, explorer) and a SYSTEM_RESET map path that cannot hang or leak SLAM."""

from __future__ import annotations

import json
import logging
import math
import os
import threading

import numpy as np

from botlab.control.node import FOLLOW, ControllerNode
from botlab.control.path import to_message
from botlab.msgs.mbot_lcm_msgs import mbot_slam_reset_t
from botlab.planning.explorer import ExplorerNode
from botlab.runtime import RecordingBus
from botlab.runtime.state import StateFile, resume
from botlab.slam.node import SlamNodeParams
from botlab.slam.params import SlamMode

from test_slam_node import T0, drive, make_node, pose_msg, truth


def _reset(location: str) -> mbot_slam_reset_t:
    m = mbot_slam_reset_t()
    m.utime, m.slam_mode, m.slam_map_location, m.retain_pose = T0, int(SlamMode.LOCALIZATION_ONLY), location, True
    return m


def test_a_fifo_as_the_reset_map_does_not_hang_slam(tmp_path):
    fifo = tmp_path / "map.fifo"
    os.mkfifo(fifo)
    node, _ = make_node()
    done = threading.Event()

    def call():
        node.on_reset(_reset(str(fifo)))
        done.set()

    threading.Thread(target=call, daemon=True).start()
    assert done.wait(2.0), "SLAM blocked on the FIFO"
    assert node.stats["map_load_errors"] == 1 and node.mode == SlamMode.FULL_SLAM


def test_a_reset_map_that_is_no_map_is_not_read_into_the_log(tmp_path, caplog):
    secret = tmp_path / "secret.txt"
    secret.write_text("root:x:0:0:the first line must never reach the log\n")
    big = tmp_path / "big.map"
    big.write_bytes(b"0" * 2000)
    node, _ = make_node(node_params=SlamNodeParams(reset_map_max_bytes=1000))
    with caplog.at_level(logging.WARNING):
        node.on_reset(_reset(str(secret)))
        node.on_reset(_reset(str(big)))
        node.on_reset(_reset("/dev/zero"))
    assert node.stats["map_load_errors"] == 3
    text = caplog.text
    assert "the first line" not in text and "root:x" not in text
    assert "not a valid .map file" in text and "more than the 1000" in text and "not a regular file" in text


def test_a_restarted_slam_resumes_from_its_last_pose_and_map(caplog):
    node, _ = make_node()
    drive(node, 6.0)
    state = node.save_state()
    assert state is not None
    before = node.scan_poses[-1]
    restarted, _ = make_node()
    with caplog.at_level(logging.WARNING):
        what = restarted.restore_state(json.loads(json.dumps(state)))
    assert "last SLAM pose" in what
    # the robot drove on 1 s while SLAM was down: the first odometry after the restart moves the saved pose
    t = T0 + 7_000_000
    restarted.on_odometry(pose_msg(t, truth(t)))
    x, y, _ = restarted.core.pose
    tx, ty, _ = truth(t)
    assert math.hypot(x - tx, y - ty) < 0.05, (x, y, tx, ty)
    assert restarted.core.has_map and int(np.count_nonzero(restarted.core.grid.cells > 0)) > 50
    assert math.hypot(before[1] - truth(before[0])[0], before[2] - truth(before[0])[1]) < 0.05


def test_state_file_round_trip_and_a_bad_file_is_ignored(tmp_path, caplog):
    f = StateFile(str(tmp_path / "node.json"))
    f.save({"a": 1})
    assert f.load() == {"a": 1} and not list(tmp_path.glob("*.tmp"))
    (tmp_path / "node.json").write_text("{not json")
    with caplog.at_level(logging.WARNING):
        assert f.load() is None
    assert "not used" in caplog.text


def test_a_restarted_controller_takes_up_its_path():
    bus = RecordingBus()
    ctrl = ControllerNode(bus)
    ctrl.on_path(to_message([0.0, 0.5, 1.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], T0))
    ctrl.on_odometry(pose_msg(T0, (0.0, 0.0, 0.0)))
    assert ctrl.mode == FOLLOW
    state = ctrl.save_state()
    again = ControllerNode(RecordingBus())
    assert "last path (3 poses" in again.restore_state(json.loads(json.dumps(state)))
    assert again.mode == FOLLOW
    again.on_odometry(pose_msg(T0 + 20_000, (0.0, 0.0, 0.0)))
    again.on_odometry(pose_msg(T0 + 40_000, (0.0, 0.0, 0.0)))
    assert again.v > 0.0  # driving it


def test_a_restarted_explorer_keeps_its_home(tmp_path, caplog, monkeypatch):
    ex = ExplorerNode(RecordingBus())
    ex.home = (1.0, 2.0, 0.5)
    ex.state = 1
    monkeypatch.setenv("BOTLAB_STATE_DIR", str(tmp_path))
    StateFile.for_node(ex.name).save(ex.save_state())
    again = ExplorerNode(RecordingBus())
    with caplog.at_level(logging.WARNING):
        resume(again, StateFile.for_node(again.name))
    assert again.home == (1.0, 2.0, 0.5) and again.state == 1
    assert "explorer restarted: resuming from home (1.000, 2.000, 0.500)" in caplog.text
