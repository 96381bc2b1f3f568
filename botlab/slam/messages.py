"""The SLAM node's outgoing messages, built in one place: SLAM_POSE, SLAM_PARTICLES, SLAM_MAP(_DELTA), SLAM_STATUS.

SlamNode publishes only what these functions return; particle clouds and grids encode straight
from their arrays (no per-particle or per-cell objects), so a 5 Hz node stays cheap.
"""

from __future__ import annotations

import struct

import numpy as np

from botlab.maps import OccupancyGrid
from botlab.msgs.mbot_lcm_msgs import particles_t, pose2D_t, slam_status_t
from botlab.slam.particles import Particles

_PARTICLE_DTYPE = np.dtype([
    ("utime", ">i8"), ("x", ">f4"), ("y", ">f4"), ("theta", ">f4"),
    ("parent_utime", ">i8"), ("parent_x", ">f4"), ("parent_y", ">f4"), ("parent_theta", ">f4"),
    ("weight", ">f8"),
])
_PARTICLES_HEAD = struct.Struct(">qi")


class ParticleCloud:
    """A SLAM_PARTICLES message built from arrays: encodes to particles_t bytes without per-particle objects."""

    def __init__(self, utime: int, x, y, theta, weight):
        self.utime = int(utime)
        self.x, self.y, self.theta, self.weight = (np.array(a, dtype=np.float64) for a in (x, y, theta, weight))
        self.num_particles = int(self.x.size)

    def encode(self) -> bytes:
        rec = np.empty(self.num_particles, dtype=_PARTICLE_DTYPE)
        rec["utime"] = rec["parent_utime"] = self.utime
        rec["x"] = rec["parent_x"] = self.x
        rec["y"] = rec["parent_y"] = self.y
        rec["theta"] = rec["parent_theta"] = self.theta
        rec["weight"] = self.weight
        return particles_t._get_packed_fingerprint() + _PARTICLES_HEAD.pack(self.utime, self.num_particles) + rec.tobytes()

    def to_message(self) -> particles_t:
        return particles_t.decode(self.encode())


class GridMessage:
    """A SLAM_MAP message from an OccupancyGrid snapshot: occupancy_grid_t bytes sliced from the array."""

    def __init__(self, grid: OccupancyGrid, utime: int):
        self.utime = int(utime)
        self._bytes = grid.to_bytes(self.utime)
        self.origin_x, self.origin_y, self.meters_per_cell = grid.origin_x, grid.origin_y, grid.meters_per_cell
        self.width, self.height = grid.width, grid.height
        self.num_cells = grid.width * grid.height

    @property
    def cells(self) -> np.ndarray:
        return np.frombuffer(self._bytes, dtype=np.int8, offset=len(self._bytes) - self.num_cells)

    def encode(self) -> bytes:
        return self._bytes

    def grid(self) -> OccupancyGrid:
        return OccupancyGrid.from_bytes(self._bytes)


def pose_message(utime: int, pose) -> pose2D_t:
    """SLAM_POSE: the pose (x, y, theta) at utime."""
    msg = pose2D_t()
    msg.utime = int(utime)
    msg.x, msg.y, msg.theta = float(pose[0]), float(pose[1]), float(pose[2])
    return msg


def particles_message(utime: int, particles: Particles, published: int) -> ParticleCloud | None:
    """SLAM_PARTICLES: an evenly spaced subsample of at most `published` particles; None when 0 are published."""
    if published <= 0:
        return None
    n = len(particles.x)
    idx = np.linspace(0, n - 1, min(published, n)).astype(np.int64) if n > published else np.arange(n)
    return ParticleCloud(utime, particles.x[idx], particles.y[idx], particles.theta[idx], particles.weight[idx])


def status_message(utime: int, mode: int, map_path: str) -> slam_status_t:
    """SLAM_STATUS: the slam_mode in force and the map it localizes on (or that was loaded)."""
    msg = slam_status_t()
    msg.utime = int(utime)
    msg.slam_mode = int(mode)
    msg.map_path = map_path
    return msg
