"""`botlab launch sim` as real processes in a private network namespace: rates, restart, clean stop."""

from __future__ import annotations

import json
import sys

import pytest

from conftest import REPO, run_in_netns


@pytest.mark.slow
@pytest.mark.netns
def test_launch_sim_runs_every_node_restarts_a_killed_slam_and_stops_within_3_s() -> None:
    probe = [sys.executable, "-m", "botlab.launch.probe", "--seconds", "30", "--kill", "slam", "--kill-at", "12",
             "--", sys.executable, "-m", "botlab", "launch", "sim", "--speed", "1"]
    done = run_in_netns(probe, timeout=120, cwd=REPO)
    assert done.returncode == 0, done.stderr[-3000:]
    report = json.loads(done.stdout)
    log = report.pop("launch_log")
    print(json.dumps(report, indent=1))
    rates = report["rates_hz"]
    # the simulator's sensors, the bridge's odometry and SLAM's outputs at their rates
    assert 7.0 < rates["LIDAR"] < 9.0, rates
    assert 40 < rates["TRUE_POSE"] < 60 and 40 < rates["MBOT_ODOMETRY"] < 60, rates
    assert rates["SLAM_POSE"] > 7.0 and 0.5 < rates["SLAM_MAP"] < 1.5, rates
    assert report["counts"]["EXPLORATION_STATUS"] > 10 and report["counts"]["MBOT_VEL_CMD"] > 10
    assert set(report["pids"]) == {"sim", "bridge", "slam", "control", "explore"}, log
    # the killed SLAM came back, and the robot was stopped while no pose arrived
    assert "slam" in report["restarted"], log
    assert len(report["pids"]["slam"]) == 2
    assert report["pose_gap_s"] is not None and report["pose_gap_s"] < 10
    assert report["drive_during_gap_max_abs"] in (None, 0.0), report
    # SIGTERM: everything gone within 3 s, the last drive command zero
    assert report["launch_exit_code"] == 0
    assert report["all_processes_gone_s"] < 3.0 and not report["processes_left"], log
    assert report["last_drive"] == [0.0, 0.0]
