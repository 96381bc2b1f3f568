"""IMU frames checked against each other: the gyro rate must explain the change of the fused yaw.

A checksum-passing corrupt IMU frame with a plausible but wrong gyro rate would be
taken by gyrodometry for a wheel slip and turn the odometry's heading for good. The
board's yaw is its own integration of the same gyro, so between two frames
wrap(yaw - yaw_prev) must be about the mean rate times the time between them; a frame
where it is not is rejected. Two rejections in a row mean the reference was the bad
one (or the board's yaw was reset): the tracker follows the new frames.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from botlab.geometry import wrap_angle


@dataclass
class ImuCheckParams:
    """Bounds of a plausible IMU frame (TOML [bridge.imu_check])."""

    max_gyro_rad_s: float = 35.0
    """The IMU's full scale (2000 deg/s): beyond it a rate is corrupt."""
    yaw_tolerance_rad: float = 0.02
    """How far the yaw may differ from the integrated rate between two frames ..."""
    yaw_tolerance_rad_per_s: float = 0.5
    """... plus this much per second between them (the fusion's lag and gyro noise)."""
    max_gap_s: float = 2.0
    """Frames further apart than this (or running backwards) do not agree with each other."""


class ImuTracker:
    def __init__(self, params: ImuCheckParams):
        self.params = params
        self.reference: tuple[int, float, float] | None = None  # (utime, gyro z, yaw) last accepted
        self._misses = 0
        self.rejected = 0

    def reset(self) -> None:
        self.reference = None
        self._misses = 0

    def accept(self, utime: int, gz: float, yaw: float) -> bool:
        """True when the frame may be used (it becomes the reference)."""
        p = self.params
        if not (math.isfinite(gz) and math.isfinite(yaw)) or abs(gz) > p.max_gyro_rad_s or abs(yaw) > 4 * math.pi:
            self.rejected += 1
            return False
        ref = self.reference
        if ref is not None:
            dt = (utime - ref[0]) * 1e-6
            consistent = 0 < dt <= p.max_gap_s and abs(wrap_angle(yaw - ref[2]) - 0.5 * (ref[1] + gz) * dt) <= (
                p.yaw_tolerance_rad + p.yaw_tolerance_rad_per_s * dt)
            if not consistent:
                self._misses += 1
                if self._misses < 2:
                    self.rejected += 1
                    return False
        self._misses = 0
        self.reference = (int(utime), float(gz), float(yaw))
        return True
