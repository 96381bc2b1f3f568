"""The SLAM node's outgoing messages (botlab.slam.messages) decode to what they were built from."""

from __future__ import annotations

import numpy as np

from botlab.maps import OccupancyGrid
from botlab.msgs.mbot_lcm_msgs import occupancy_grid_t, particles_t, pose2D_t, slam_status_t
from botlab.slam.messages import GridMessage, ParticleCloud, particles_message, pose_message, status_message
from botlab.slam.particles import Particles


def test_pose_message_round_trips():
    got = pose2D_t.decode(pose_message(123, (1.5, -2.0, 0.25)).encode())
    assert (got.utime, got.x, got.y, got.theta) == (123, 1.5, -2.0, 0.25)


def test_particle_cloud_encodes_as_particles_t():
    cloud = ParticleCloud(77, [0.5, 1.0], [2.0, -1.0], [0.0, 3.0], [0.25, 0.75])
    got = particles_t.decode(cloud.encode())
    assert got.utime == 77 and got.num_particles == 2
    assert [(p.pose.x, p.pose.y, p.weight) for p in got.particles] == [(0.5, 2.0, 0.25), (1.0, -1.0, 0.75)]
    assert got.particles[1].parent_pose.theta == np.float32(3.0)


def test_particles_message_subsamples_evenly_or_sends_none():
    parts = Particles(1000)
    parts.x[:] = np.arange(1000.0)
    cloud = particles_message(5, parts, 200)
    assert cloud is not None and cloud.num_particles == 200
    assert cloud.x[0] == 0.0 and cloud.x[-1] == 999.0 and np.all(np.diff(cloud.x) > 0)
    assert particles_message(5, parts, 5000).num_particles == 1000
    assert particles_message(5, parts, 0) is None


def test_grid_message_slices_the_grid_bytes():
    grid = OccupancyGrid.empty(1.0, 0.5, 0.1, -0.5, 0.25)
    grid.cells[2, 3] = 100
    message = GridMessage(grid, 9)
    decoded = occupancy_grid_t.decode(message.encode())
    assert (decoded.utime, decoded.width, decoded.height) == (9, grid.width, grid.height)
    assert np.array_equal(message.cells.reshape(grid.height, grid.width), grid.cells)
    assert np.array_equal(message.grid().cells, grid.cells)


def test_status_message():
    got = slam_status_t.decode(status_message(4, 2, "maps/a.map").encode())
    assert (got.utime, got.slam_mode, got.map_path) == (4, 2, "maps/a.map")
