"""Position and heading error of an estimate against ground truth interpolated at its times."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from botlab.geometry import angle_diff, compose, interpolate_poses, inverse

# By default estimates inside a gap of the reference (a tracking dropout) are still
# compared, interpolating across it, as the published figures do; `max_gap_us`
# excludes them, and `gap_count` says how many there are.
DEFAULT_MAX_GAP_US = float("inf")
NOTABLE_GAP_US = 250_000


@dataclass(frozen=True)
class PoseErrors:
    """Errors at each used estimate time; `skipped` estimates fell outside or in a gap of the reference."""

    times: np.ndarray
    position: np.ndarray  # m, Euclidean
    heading: np.ndarray  # rad, signed, wrapped
    skipped: int

    @property
    def count(self) -> int:
        return int(self.times.size)

    @property
    def rms_position(self) -> float:
        return float(np.sqrt(np.mean(self.position**2))) if self.count else float("nan")

    @property
    def max_position(self) -> float:
        return float(np.max(self.position)) if self.count else float("nan")

    @property
    def rms_heading(self) -> float:
        return float(np.sqrt(np.mean(self.heading**2))) if self.count else float("nan")

    @property
    def max_heading(self) -> float:
        return float(np.max(np.abs(self.heading))) if self.count else float("nan")


def sorted_unique(times, poses) -> tuple[np.ndarray, np.ndarray]:
    """Samples sorted by time, one per time (the first in log order): what interpolation needs."""
    times = np.asarray(times, dtype=np.float64)
    poses = np.asarray(poses, dtype=np.float64).reshape(-1, 3)
    order = np.argsort(times, kind="stable")
    t, p = times[order], poses[order]
    keep = np.ones(t.size, dtype=bool)
    keep[1:] = t[1:] != t[:-1]
    return t[keep], p[keep]


def pose_errors(ref_times, ref_poses, est_times, est_poses, max_gap_us: float = DEFAULT_MAX_GAP_US) -> PoseErrors:
    """Errors of each estimate against the reference interpolated at its time (theta unwrapped).

    Estimates before the first or after the last reference sample, or between two
    reference samples more than `max_gap_us` apart, are skipped and counted.
    """
    rt, rp = sorted_unique(ref_times, ref_poses)
    et = np.asarray(est_times, dtype=np.float64).reshape(-1)
    ep = np.asarray(est_poses, dtype=np.float64).reshape(-1, 3)
    if rt.size == 0 or et.size == 0:
        return PoseErrors(np.empty(0), np.empty(0), np.empty(0), int(et.size))
    inside = (et >= rt[0]) & (et <= rt[-1])
    k = np.clip(np.searchsorted(rt, et, side="left"), 1, max(rt.size - 1, 1))
    gap = rt[k] - rt[k - 1] if rt.size > 1 else np.zeros(et.size)
    exact = rt[np.clip(np.searchsorted(rt, et), 0, rt.size - 1)] == et
    usable = inside & ((gap <= max_gap_us) | exact)
    t, p = et[usable], ep[usable]
    truth = interpolate_poses(rt, rp, t) if t.size else np.empty((0, 3))
    position = np.hypot(p[:, 0] - truth[:, 0], p[:, 1] - truth[:, 1])
    heading = np.asarray(angle_diff(p[:, 2], truth[:, 2]), dtype=np.float64).reshape(-1)
    return PoseErrors(t, position, heading, int(et.size - t.size))


def reference_gaps(ref_times, est_times, gap_us: float = NOTABLE_GAP_US) -> tuple[int, float]:
    """(number of estimate times inside reference gaps longer than gap_us, longest such gap us)."""
    rt = np.unique(np.asarray(ref_times, dtype=np.float64))
    et = np.asarray(est_times, dtype=np.float64).reshape(-1)
    if rt.size < 2 or et.size == 0:
        return 0, 0.0
    k = np.searchsorted(rt, et, side="left")
    inside = (k > 0) & (k < rt.size)
    gaps = rt[np.clip(k, 1, rt.size - 1)] - rt[np.clip(k, 1, rt.size - 1) - 1]
    hit = inside & (gaps > gap_us) & (rt[np.clip(k, 0, rt.size - 1)] != et)
    return int(hit.sum()), float(gaps[hit].max()) if hit.any() else 0.0


def frame_offset(ref_pose, est_pose) -> tuple[float, float]:
    """(distance m, |heading| rad) between two poses: how far apart two frames start."""
    return (float(np.hypot(est_pose[0] - ref_pose[0], est_pose[1] - ref_pose[1])),
            float(abs(angle_diff(est_pose[2], ref_pose[2]))))


def align_first_pose(ref_first, est_poses) -> np.ndarray:
    """The estimate re-expressed so that its first pose coincides with `ref_first` (rigid 2-D transform)."""
    est_poses = np.asarray(est_poses, dtype=np.float64).reshape(-1, 3)
    if est_poses.shape[0] == 0:
        return est_poses.copy()
    transform = compose(tuple(ref_first), inverse(tuple(est_poses[0])))
    x, y, th = compose(transform, (est_poses[:, 0], est_poses[:, 1], est_poses[:, 2]))
    return np.column_stack([x, y, th])
