"""`botlab demo`: the whole stack explores the simulated maze with full SLAM and comes home."""

from __future__ import annotations

from pathlib import Path

import pytest

from botlab.demo import DemoParams, run_demo
from botlab.logs import read_events


@pytest.mark.slow
def test_demo_explores_the_maze_maps_it_and_returns_home(tmp_path: Path) -> None:
    result = run_demo(DemoParams(), tmp_path)
    print(result.summary())
    assert result.completed, result.state_sequence
    assert result.state_sequence[0].startswith("INITIALIZING")
    assert result.state_sequence[-1] == "COMPLETED_EXPLORATION/COMPLETE"
    assert "RETURNING_HOME/IN_PROGRESS" in result.state_sequence
    assert result.mapped_fraction >= 0.95
    assert result.home_error_m < 0.05
    assert not result.collided
    assert result.slam_rms_m < 0.05
    assert result.scans > 100
    # the log is a real lcm-logger file holding the stack's traffic
    channels = {e.channel for e in read_events(result.outputs["log"])}
    assert {"LIDAR", "TRUE_POSE", "MBOT_ODOMETRY", "MBOT_VEL_CMD", "SLAM_POSE", "SLAM_MAP",
            "CONTROLLER_PATH", "EXPLORATION_STATUS"} <= channels
    assert result.outputs["map"].stat().st_size > 0 and result.outputs["png"].stat().st_size > 0


def test_same_seed_same_demo(tmp_path: Path) -> None:
    """Deterministic in the in-process runtime: the same seed records the same bytes."""
    short = DemoParams(max_sim_s=8.0)
    a = run_demo(short, tmp_path / "a")
    b = run_demo(short, tmp_path / "b")
    assert a.outputs["log"].read_bytes() == b.outputs["log"].read_bytes()
    assert (a.slam_rms_m, a.home_error_m, a.scans) == (b.slam_rms_m, b.home_error_m, b.scans)
    c = run_demo(DemoParams(max_sim_s=8.0, seed=1), tmp_path / "c")
    assert c.outputs["log"].read_bytes() != a.outputs["log"].read_bytes()
