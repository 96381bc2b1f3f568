"""Full SLAM against the simulator's ground truth (botlab.experiments.simcheck): the maze, bridge odometry.

The previous model (cell-centre likelihood, top-10 % estimate, resampling every update) drifted
to 6.7 cm RMS (8.4 cm max) in these 50 s; the sub-cell likelihood and the defaults of SlamParams
hold it near 1 cm.
"""

from __future__ import annotations

import numpy as np
import pytest

from botlab.experiments.simcheck import route_for, run_check, slam_params_from


@pytest.mark.slow
def test_full_slam_in_the_maze_with_bridge_odometry_stays_within_centimetres():
    res = run_check("maze", seed=0, duration_s=50.0, laps=1, odometry="bridge")
    print("\n" + res.report(10.0))
    assert res.counters["scans_processed"] >= 0.95 * res.counters["scans_received"] > 350
    assert res.counters["core_filter_updates"] > 300  # it drove
    assert res.rms < 0.02 and float(res.pos_err.max()) < 0.035 and res.rms_heading < np.radians(1.0)
    # no drift: the last 20 s are no worse than the whole run allows
    late = res.pos_err[res.times > 30.0]
    assert late.size > 100 and float(np.sqrt(np.mean(late ** 2))) < 0.02


def test_distorted_odometry_is_what_slam_gets_and_slam_still_holds():
    """5 % long, 5 % over-turning odometry (30 s of the arena): odometry decimetres off, SLAM centimetres."""
    res = run_check("arena", seed=1, duration_s=30.0, laps=1, odometry="bridge", odometry_scale=1.05, turn_scale=1.05)
    odo = float(np.sqrt(np.mean(res.odo_pos_err ** 2)))
    print(f"\narena 30 s, odometry x1.05 / turns x1.05: SLAM RMS {100 * res.rms:.2f} cm, odometry {100 * odo:.1f} cm")
    assert odo > 0.1 and res.rms < 0.02


def test_routes_and_overrides():
    maze = route_for("maze", 2)
    assert maze.shape[1] == 3 and np.allclose(maze[0, :2], 0.0) and np.allclose(maze[-1, :2], 0.0)
    p = slam_params_from({"sensor_sigma": "0.05", "subcell_likelihood": "false", "num_particles": "200"})
    assert p.sensor_sigma == 0.05 and p.subcell_likelihood is False and p.num_particles == 200
    with pytest.raises(SystemExit):
        slam_params_from({"no_such_field": "1"})
