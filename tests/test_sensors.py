"""The [sensor] lidar description: validation, the converted log's sidecar, and its mounting pose used by
the filter's mapping and by the simulator."""

from __future__ import annotations

import math

import numpy as np
import pytest

from botlab.config import from_dict
from botlab.errors import BotlabError
from botlab.sensors import LidarSensor, read_sidecar, sensor_from_table, write_sidecar
from botlab.sim.lidar import Lidar, LidarParams
from botlab.sim.world import load_world
from botlab.slam.core import SlamCore
from botlab.slam.odometry_buffer import PoseBuffer
from botlab.slam.params import SlamParams
from botlab.slam.scan import Scan


def test_defaults_are_the_mbot_and_bad_values_are_refused():
    s = LidarSensor()
    assert s.mount == (0.0, 0.0, 0.0) and s.ray_cap == 5.0 and s.beams == 360
    assert LidarSensor(slam_range=0.0, max_range=30.0).ray_cap == 30.0
    with pytest.raises(BotlabError, match="min_range < max_range"):
        sensor_from_table({"min_range": 5.0, "max_range": 4.0})
    with pytest.raises(BotlabError, match="unknown parameter"):
        sensor_from_table({"height": 0.2})


def test_sidecar_round_trip(tmp_path):
    s = LidarSensor(x=0.095, y=-0.01, yaw=0.02, max_range=81.83, slam_range=28.6, beams=180,
                    field_of_view=math.pi, start_angle=-math.pi / 2)
    write_sidecar(tmp_path / "run.log", s)
    assert (tmp_path / "run.sensor.toml").is_file()
    assert read_sidecar(tmp_path / "run.log") == s
    assert read_sidecar(tmp_path / "other.log") is None


def test_filter_maps_the_wall_where_a_mounted_lidar_saw_it():
    """A lidar 0.3 m ahead, facing the robot's left, sees a wall at x = 2 m (1.7 m ahead of the lidar)."""
    sensor = LidarSensor(x=0.3, y=0.0, yaw=math.pi / 2)
    core = SlamCore(SlamParams(num_particles=10, synthetic_scan_duration_us=0), sensor=sensor)
    angles = np.radians(np.linspace(-140, -40, 201))  # lidar frame: -90 deg is the robot's forward
    ranges = 1.7 / np.cos(angles + math.pi / 2)
    odo = PoseBuffer()
    odo.append(0, 0.0, 0.0, 0.0)
    core.update(Scan.from_arrays(0, ranges, angles), odo)
    occ_y, occ_x = np.nonzero(core.grid.cells > 0)
    x = core.grid.origin_x + (occ_x + 0.5) * core.grid.meters_per_cell
    assert occ_x.size > 10 and np.all(np.abs(x - 2.0) < 0.06)


def test_simulator_casts_from_the_mount():
    world = load_world("empty")
    exact = LidarParams(range_noise_std=0.0, dropout_prob=0.0)
    ahead = Lidar(world, exact, np.random.default_rng(0), mount=(0.2, 0.0, 0.0))
    centre = Lidar(world, exact, np.random.default_rng(0))
    pose = np.array([0.0, 0.0, 0.0])

    def scan(lidar):
        t = 0
        while True:
            out = lidar.observe(t, pose, t + 2000, pose)
            t += 2000
            if out:
                return np.array(out[0].ranges)

    a, c = scan(ahead), scan(centre)
    assert a[0] == pytest.approx(c[0] - 0.2, abs=1e-4)  # forward ray: 0.2 m shorter
    half = len(a) // 2
    assert a[half] == pytest.approx(c[half] + 0.2, abs=1e-4)  # backward ray: 0.2 m longer


def test_sim_params_take_a_sensor_table():
    from botlab.sim.params import SimParams

    p = from_dict(SimParams, {"sensor": {"x": 0.1}})
    assert p.sensor.x == 0.1
