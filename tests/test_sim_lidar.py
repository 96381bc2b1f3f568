"""Simulated lidar: scan shape, CCW thetas, per-ray times, rays cast from the moving pose, dropouts."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from botlab.geometry import wrap_angle
from botlab.sim.lidar import Lidar, LidarParams
from botlab.sim.world import load_world

EXACT = LidarParams(range_noise_std=0.0, dropout_prob=0.0)


def sweep(lidar, poses_at):
    """Feed 2 ms steps with poses from poses_at(t_us) until one scan completes."""
    t = 0
    while True:
        scans = lidar.observe(t, poses_at(t), t + 2000, poses_at(t + 2000))
        t += 2000
        if scans:
            return scans[0]


def test_scan_shape_angles_and_times():
    world = load_world("empty")
    lidar = Lidar(world, LidarParams(), np.random.default_rng(0))
    scan = sweep(lidar, lambda t: np.array([0.0, 0.0, 0.0]))
    n = LidarParams().num_rays
    assert scan.num_ranges == n == len(scan.ranges) == len(scan.thetas) == len(scan.times) == len(scan.intensities)
    assert 300 <= n <= 400
    thetas = np.array(scan.thetas)
    assert thetas[0] == 0.0 and np.all(np.diff(thetas) > 0) and thetas[-1] < 2 * math.pi  # counter-clockwise
    times = np.array(scan.times)
    assert scan.utime == times[0] == 0 and np.all(np.diff(times) > 0)
    assert times[-1] - times[0] == pytest.approx(1e6 / 8 * (n - 1) / n, abs=1)  # 8 Hz, spread across the scan
    ranges = np.array(scan.ranges)
    assert np.all((ranges == 0) | ((ranges > 1.9) & (ranges < 2.9)))  # a 4 m box around the origin


def test_ranges_match_raycast_when_still():
    world = load_world("arena")
    pose = np.array([0.3, -0.2, 0.7])
    lidar = Lidar(world, EXACT, np.random.default_rng(0))
    scan = sweep(lidar, lambda t: pose)
    want = world.raycast(pose[0], pose[1], pose[2] + np.array(scan.thetas, dtype=np.float64), EXACT.max_range)
    np.testing.assert_allclose(scan.ranges, want.astype(np.float32), atol=1e-5)


def test_moving_robot_casts_each_ray_from_its_own_pose():
    world = load_world("empty")
    lidar = Lidar(world, EXACT, np.random.default_rng(0))
    speed = 1.0  # m/s along +x: the robot moves 0.125 m during one scan

    def pose(t):
        return np.array([speed * t * 1e-6 - 0.5, 0.0, 0.0])

    scan = sweep(lidar, pose)
    times = np.array(scan.times) * 1e-6
    xs = speed * times - 0.5
    want = world.raycast(xs, np.zeros_like(xs), np.array(scan.thetas, dtype=np.float64), EXACT.max_range)
    np.testing.assert_allclose(scan.ranges, want, atol=1e-5)
    # the forward ray sees the wall from the first pose, the last rays from a pose 0.125 m further
    assert scan.ranges[0] == pytest.approx(2.5, abs=1e-5)
    i_back = len(scan.thetas) // 2  # theta = pi: looking back at the -x wall
    assert scan.ranges[i_back] == pytest.approx(xs[i_back] + 2.0, abs=1e-5)


def test_noise_dropouts_and_max_range():
    world = load_world("arena")
    params = LidarParams(dropout_prob=0.2, max_range=3.0)
    lidar = Lidar(world, params, np.random.default_rng(1))
    scan = sweep(lidar, lambda t: np.array([0.0, 0.0, 0.0]))
    ranges = np.array(scan.ranges)
    intens = np.array(scan.intensities)
    assert np.all((ranges == 0) == (intens == 0))
    clean = world.raycast(0.0, 0.0, np.array(scan.thetas, dtype=np.float64), 3.0)
    in_range = clean < 3.0
    assert 40 < in_range.sum() < len(ranges) - 40
    assert np.all(ranges[~in_range] == 0)  # nothing within max range: no return
    assert 0.1 < np.mean(ranges[in_range] == 0) < 0.35  # dropouts among rays that hit
    omit = Lidar(world, dataclasses.replace(params, omit_invalid=True), np.random.default_rng(1))
    scan2 = sweep(omit, lambda t: np.array([0.0, 0.0, 0.0]))
    assert scan2.num_ranges == int(np.sum(ranges > 0)) and min(scan2.ranges) > 0
    # noise is there but small
    good = ranges > 0
    err = ranges[good] - clean[good]
    assert 0.003 < np.std(err) < 0.02


def test_scans_follow_one_another_without_gaps():
    world = load_world("maze")
    lidar = Lidar(world, LidarParams(), np.random.default_rng(0))
    scans = []
    for k in range(0, 1_000_000, 2000):
        scans += lidar.observe(k, np.zeros(3), k + 2000, np.zeros(3))
    assert len(scans) == 8
    assert [s.utime for s in scans] == [i * 125_000 for i in range(8)]
    assert all(wrap_angle(s.thetas[1] - s.thetas[0]) > 0 for s in scans)
