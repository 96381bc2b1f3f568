"""One lidar scan in the robot frame, validated: counter-clockwise angles, per-ray times.

W20 and the 2017 logs have clockwise thetas (ray angle = theta - thetas[i]) and one
timestamp for every ray; F23+ have counter-clockwise thetas and per-ray times
(COMPAT.md, "Lidar angle conventions"). Whatever the source, a Scan has CCW angles.
Bad rays (NaN, inf, zero or negative, shorter than the minimum, longer than the
maximum) are dropped and counted; a message whose arrays disagree raises ScanError.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


class ScanError(ValueError):
    """A lidar message that cannot be a scan (mismatched array lengths): drop and count it."""


@dataclass
class Scan:
    utime: int
    ranges: np.ndarray  # float64 (n,), meters, all valid
    angles: np.ndarray  # float64 (n,), robot frame, counter-clockwise
    times: np.ndarray  # int64 (n,), microseconds
    num_raw: int = 0
    dropped: dict[str, int] = field(default_factory=dict)

    @property
    def num_rays(self) -> int:
        return int(self.ranges.size)

    @property
    def num_dropped(self) -> int:
        return int(sum(self.dropped.values()))

    @classmethod
    def from_arrays(
        cls,
        utime: int,
        ranges,
        angles,
        times=None,
        *,
        clockwise: bool = False,
        min_range: float = 0.1,
        max_range: float = np.inf,
    ) -> Scan:
        """Scan from raw arrays (times None: every ray at utime)."""
        r = np.asarray(ranges, dtype=np.float64).ravel()
        a = np.asarray(angles, dtype=np.float64).ravel()
        if times is None or len(times) == 0:
            t = np.full(r.size, int(utime), dtype=np.int64)
        else:
            t = np.asarray(times, dtype=np.int64).ravel()
        if not (r.size == a.size == t.size):
            raise ScanError(f"lidar arrays disagree: {r.size} ranges, {a.size} angles, {t.size} times")
        if clockwise:
            a = -a
        bad_angle = ~np.isfinite(a)
        nonfinite = ~np.isfinite(r)
        with np.errstate(invalid="ignore"):
            nonpositive = ~nonfinite & (r <= 0.0)
            short = ~nonfinite & ~nonpositive & (r < min_range)
            long_ = ~nonfinite & (r > max_range)
        keep = ~(bad_angle | nonfinite | nonpositive | short | long_)
        dropped = {
            "nonfinite": int(np.count_nonzero(nonfinite)),
            "nonpositive": int(np.count_nonzero(nonpositive)),
            "short": int(np.count_nonzero(short)),
            "long": int(np.count_nonzero(long_)),
            "bad_angle": int(np.count_nonzero(bad_angle & ~(nonfinite | nonpositive | short | long_))),
        }
        a = np.arctan2(np.sin(a[keep]), np.cos(a[keep]))
        return cls(int(utime), r[keep].copy(), a, t[keep].copy(), int(r.size), dropped)

    @classmethod
    def from_lidar(cls, msg, clockwise: bool, min_range: float = 0.1, max_range: float = np.inf) -> Scan:
        """Scan from a lidar_t message; clockwise=True for W20/2017 logs."""
        n = int(msg.num_ranges)
        if n < 0 or len(msg.ranges) != n or len(msg.thetas) != n or (len(msg.times) not in (0, n)):
            raise ScanError(
                f"lidar_t num_ranges={n} but {len(msg.ranges)} ranges, {len(msg.thetas)} thetas, "
                f"{len(msg.times)} times"
            )
        return cls.from_arrays(
            msg.utime, msg.ranges, msg.thetas, msg.times, clockwise=clockwise, min_range=min_range, max_range=max_range
        )


def admit(scan: Scan, last_utime: int | None, min_rays: int, stats: dict[str, int]) -> bool:
    """Whether a SLAM back end takes this scan: enough rays, and newer than the last one taken (else the
    reason is counted in stats: scans_skipped_few_rays, scans_out_of_order)."""
    if scan.num_rays < max(1, min_rays):
        stats["scans_skipped_few_rays"] += 1
        return False
    if last_utime is not None and scan.utime <= last_utime:
        stats["scans_out_of_order"] += 1
        return False
    return True
