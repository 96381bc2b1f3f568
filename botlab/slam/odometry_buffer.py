"""Time-ordered robot poses (odometry or a reference such as TRUE_POSE), interpolated on demand.

SLAM needs the odometry pose at a scan's time and at each ray's time (moving laser
scan), so poses are kept in a growing buffer; samples that do not advance time are
dropped and counted rather than corrupting the interpolation.
"""

from __future__ import annotations

import math

import numpy as np

from botlab.geometry import interpolate_poses


class PoseBuffer:
    def __init__(self, max_samples: int = 100_000):
        self.max_samples = int(max_samples)
        self._t = np.empty(1024, dtype=np.int64)
        self._p = np.empty((1024, 3), dtype=np.float64)
        self._n = 0
        self.dropped_out_of_order = 0
        self.dropped_invalid = 0

    def __len__(self) -> int:
        return self._n

    @property
    def times(self) -> np.ndarray:
        return self._t[: self._n]

    @property
    def poses(self) -> np.ndarray:
        return self._p[: self._n]

    @property
    def first_time(self) -> int | None:
        return int(self._t[0]) if self._n else None

    @property
    def last_time(self) -> int | None:
        return int(self._t[self._n - 1]) if self._n else None

    def last_pose(self) -> tuple[float, float, float] | None:
        return tuple(float(v) for v in self._p[self._n - 1]) if self._n else None  # type: ignore[return-value]

    def append(self, utime: int, x: float, y: float, theta: float) -> bool:
        """Add a sample; False (and counted) when it does not advance time or is not finite."""
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(theta)):
            self.dropped_invalid += 1
            return False
        if self._n and utime <= self._t[self._n - 1]:
            self.dropped_out_of_order += 1
            return False
        if self._n == self._t.size:
            if self._n >= self.max_samples:
                keep = self._n // 2  # forget the older half: SLAM only looks back a few scans
                self._t[:keep] = self._t[self._n - keep : self._n]
                self._p[:keep] = self._p[self._n - keep : self._n]
                self._n = keep
            else:
                self._t = np.concatenate([self._t, np.empty_like(self._t)])
                self._p = np.concatenate([self._p, np.empty_like(self._p)])
        self._t[self._n] = utime
        self._p[self._n] = (x, y, theta)
        self._n += 1
        return True

    def covers(self, t0: int, t1: int | None = None) -> bool:
        """True when samples exist at or before t0 and at or after t1 (no extrapolation needed)."""
        if not self._n:
            return False
        t1 = t0 if t1 is None else t1
        return bool(self._t[0] <= t0 and self._t[self._n - 1] >= t1)

    def pose_at(self, times):
        """Pose(s) at time(s), linear with unwrapped heading; clamps outside the samples.

        Only the samples around the requested span are used, so the cost does not grow with the log.
        """
        if not self._n:
            raise LookupError("no poses in the buffer")
        at = np.asarray(times, dtype=np.float64)
        lo_t, hi_t = float(np.min(at)), float(np.max(at))
        lo = max(int(np.searchsorted(self.times, lo_t, side="right")) - 2, 0)
        hi = min(int(np.searchsorted(self.times, hi_t, side="left")) + 2, self._n)
        return interpolate_poses(self._t[lo:hi], self._p[lo:hi], times)
