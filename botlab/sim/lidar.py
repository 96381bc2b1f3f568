"""A simulated RPLidar: rays cast from the pose at each ray's own time, as the robot moves.

Defaults follow an RPLidar A1 through the F23+ driver (COMPAT.md): about 8 scans a
second, thetas increasing counter-clockwise from 0 (world angle = pose.theta + theta),
per-ray times spread across the scan, Gaussian range noise, a 12 m maximum, and rays
without a return (nothing in range, too close, or a random dropout) reported as range 0
with intensity 0 (or omitted, with `omit_invalid`). The scan's utime is its first ray's time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from botlab.msgs.mbot_lcm_msgs import lidar_t
from botlab.sim.world import World


@dataclass(frozen=True)
class LidarParams:
    scan_hz: float = 8.0
    num_rays: int = 360
    max_range: float = 12.0          # m; beyond it no return
    min_range: float = 0.15          # m; nearer returns are dropped by the device
    range_noise_std: float = 0.01    # m
    dropout_prob: float = 0.01       # chance a ray returns nothing
    intensity: float = 47.0          # what a good return reports (RPLidar quality)
    omit_invalid: bool = False       # drop rays without a return instead of sending range 0


class Lidar:
    """Collects rays as physics steps go by; `observe` returns each finished scan."""

    def __init__(self, world: World, params: LidarParams, rng: np.random.Generator, start_utime: int = 0):
        if params.num_rays < 1 or not params.scan_hz > 0:
            from botlab.errors import BotlabError

            raise BotlabError("lidar needs num_rays >= 1 and scan_hz > 0")
        self.world = world
        self.params = params
        self.rng = rng
        self.period_us = int(round(1e6 / params.scan_hz))
        n = params.num_rays
        self.thetas = (2.0 * np.pi / n) * np.arange(n)
        self.offsets_us = (np.arange(n, dtype=np.int64) * self.period_us) // n
        self.scan_start = int(start_utime)
        self._next_ray = 0
        self._ranges = np.zeros(n)
        self._times = self.scan_start + self.offsets_us
        self.scans = 0

    def observe(self, t0: int, pose0, t1: int, pose1) -> list[lidar_t]:
        """Cast the rays whose times fall in (t0, t1] from poses interpolated between pose0 and pose1."""
        out: list[lidar_t] = []
        span = max(1, t1 - t0)
        while True:
            times = self._times
            i0 = self._next_ray
            i1 = int(np.searchsorted(times, t1, side="right"))
            if i1 > i0:
                f = (times[i0:i1] - t0) / span
                f = np.clip(f, 0.0, 1.0)
                dth = (pose1[2] - pose0[2] + math.pi) % (2 * math.pi) - math.pi
                xs = pose0[0] + f * (pose1[0] - pose0[0])
                ys = pose0[1] + f * (pose1[1] - pose0[1])
                th = pose0[2] + f * dth
                self._ranges[i0:i1] = self.world.raycast(xs, ys, th + self.thetas[i0:i1], self.params.max_range)
                self._next_ray = i1
            if self._next_ray < self.params.num_rays:
                return out
            out.append(self._finish())

    def _finish(self) -> lidar_t:
        p = self.params
        n = p.num_rays
        ranges = self._ranges + self.rng.normal(0.0, p.range_noise_std, size=n)
        valid = (self._ranges < p.max_range) & (ranges >= p.min_range) & (self.rng.random(n) >= p.dropout_prob)
        ranges = np.where(valid, ranges, 0.0)
        keep = valid if p.omit_invalid else np.ones(n, dtype=bool)
        msg = lidar_t()
        msg.utime = int(self._times[0])
        msg.num_ranges = int(keep.sum())
        msg.ranges = ranges[keep].astype(np.float32).tolist()
        msg.thetas = self.thetas[keep].astype(np.float32).tolist()
        msg.times = self._times[keep].tolist()
        msg.intensities = np.where(valid, p.intensity, 0.0)[keep].astype(np.float32).tolist()
        self.scans += 1
        self.scan_start += self.period_us
        self._times = self.scan_start + self.offsets_us
        self._next_ray = 0
        return msg
