"""`botlab launch sim --lidar emulated`: the whole stack with LIDAR through botlab's RPLidar driver."""

from __future__ import annotations

import json
import sys

import pytest

from conftest import REPO, run_in_netns


@pytest.mark.slow
@pytest.mark.netns
def test_launch_sim_runs_the_stack_through_the_driver_and_the_emulated_rplidar() -> None:
    probe = [sys.executable, "-m", "botlab.launch.probe", "--seconds", "25",
             "--", sys.executable, "-m", "botlab", "launch", "sim", "--lidar", "emulated"]
    done = run_in_netns(probe, timeout=120, cwd=REPO)
    assert done.returncode == 0, done.stderr[-3000:]
    report = json.loads(done.stdout)
    log = report.pop("launch_log")
    print(json.dumps(report, indent=1))
    assert set(report["pids"]) == {"sim", "bridge", "slam", "control", "explore", "lidar"}, log
    rates = report["rates_hz"]
    # one LIDAR message per revolution at the simulator's 8 Hz: from the driver only (not doubled)
    assert 7.0 < rates["LIDAR"] < 9.0, rates
    assert rates.get("SLAM_POSE", 0) > 7.0 and report["counts"].get("SLAM_MAP", 0) >= 3, rates
    assert report["launch_exit_code"] == 0 and not report["restarted"], log
    # the stop budget itself is test_launch_sim's; here the lidar driver must not hold it up on a loaded machine
    assert report["all_processes_gone_s"] < 5.0 and not report["processes_left"], log
    assert "botlab lidar: stopped, motor stopped" in log
