"""Issue 13, finding 1: the W20 lidar direction comes from the profile, not from the order of the thetas.

Some W20 lidar drivers write thetas ascending from 0 to 2 pi (the 2017 logs descend); the ray angle is
pose.theta - thetas[i] either way (COMPAT.md). A log made from a shared 2017 log by reversing each scan's
arrays must give the same map and the same conventions line. Failed on main 33cd883 (read as
counter-clockwise: the map mirrored).
"""

from __future__ import annotations

import logging

import numpy as np
import pytest

from botlab.channels import F24, W20
from botlab.cli import main as cli_main
from botlab.logs import LogWriter, read_events
from botlab.maps import read_map
from botlab.msgs import registry
from botlab.slam.node import SlamNode, SlamNodeParams
from conftest import shared_path
from test_slam_node import lidar_msg

SHARED_LOG = ("data", "botlab_logs", "sweep_convex_10mx10m_5cm.log")


def reversed_lidar_log(src, dst) -> int:
    """Copy of a log with every LIDAR scan's arrays reversed (thetas ascending); returns the scans reversed."""
    n = 0
    with LogWriter(dst) as out:
        for ev in read_events(src):
            data = ev.data
            if ev.channel == "LIDAR":
                msg = registry.decode(data)
                for name in ("ranges", "thetas", "times", "intensities"):
                    setattr(msg, name, list(getattr(msg, name))[::-1])
                data = msg.encode()
                n += 1
            out.write(ev.channel, ev.timestamp, data)
    return n


def _replay(capsys, log, out):
    assert cli_main(["replay", str(log), "-o", str(out), "--particles", "100", "--no-png", "-q"]) == 0
    captured = capsys.readouterr()
    line = next(ln for ln in captured.out.splitlines() if ln.startswith("input:"))
    return line[line.index("conventions"):], captured.err


def test_reversed_array_w20_log_gives_the_same_map_and_conventions(tmp_path, capsys):
    src = shared_path("data", "botlab_logs", "sweep_convex_10mx10m_5cm.log")
    if not src.exists():
        pytest.skip("shared 2017 log absent")
    rev = tmp_path / "reversed.log"
    assert reversed_lidar_log(src, rev) > 100
    first = next(registry.decode(e.data) for e in read_events(rev) if e.channel == "LIDAR")
    assert np.all(np.diff(first.thetas) >= 0)  # ascending now
    line_orig, _ = _replay(capsys, src, tmp_path / "orig_out.log")
    line_rev, err = _replay(capsys, rev, tmp_path / "rev_out.log")
    assert line_orig == line_rev
    assert line_rev.startswith("conventions W20, lidar clockwise")
    assert "thetas ascending, against the W20 order" in err  # the contradiction, reported once
    a = np.sign(read_map(tmp_path / "orig_out.map").cells.astype(np.int16))
    b = np.sign(read_map(tmp_path / "rev_out.map").cells.astype(np.int16))
    differ = float(np.mean(a != b))
    assert differ < 0.005, differ


def _node(profile, direction="auto"):
    class Bus:
        def publish(self, channel, msg):
            pass

    return SlamNode(Bus(), profile=profile, node_params=SlamNodeParams(lidar_direction=direction))


def test_the_profile_decides_an_explicit_direction_wins_and_a_contradiction_is_reported_once(caplog):
    ascending = lidar_msg(0, (0.0, 0.0, 0.0), n=200, clockwise=False)
    assert np.all(np.diff(ascending.thetas) > 0)
    with caplog.at_level(logging.WARNING, logger="botlab.slam.node"):
        w20 = _node(W20)
        for k in range(3):
            ascending.utime = k + 1
            w20.on_lidar(ascending)
    assert w20.lidar_clockwise is True
    assert w20.stats["scans_thetas_against_profile"] == 3
    assert sum("against" in r.getMessage() or "by convention" in r.getMessage() for r in caplog.records) == 1
    f24 = _node(F24)
    f24.on_lidar(ascending)
    assert f24.lidar_clockwise is False and f24.stats["scans_thetas_against_profile"] == 0
    for direction, expected in (("ccw", False), ("cw", True)):
        node = _node(W20, direction)
        node.on_lidar(ascending)
        assert node.lidar_clockwise is expected and node.stats["scans_thetas_against_profile"] == 0
