"""Which clock a comparison runs on, and how two machines' clocks are brought together.

In the classic logs TRUE_POSE is stamped by the laptop, ODOMETRY, SLAM_POSE and
LIDAR by the robot, whose clock runs 160-190 ms behind; the logger's event
timestamps are one clock for every channel but the robot's messages reach it in
bursts. The choices (COMPAT.md, "Clocks in logs"):

- ``scan``: a per-scan estimate (a SLAM pose) is placed at the logger timestamp of
  the LIDAR scan it was computed from, found by utime; one clock, no burst of the
  pose messages themselves (the issue's must-show metric).
- ``event``: every message at its own logger timestamp.
- ``utime``: every message at its own utime, shifted onto the logger's clock by a
  per-channel offset (``--align``): smooth, but the offset is an estimate.
"""

from __future__ import annotations

from enum import Enum

import numpy as np

from botlab.evaluation.trajectory import PoseTrack, ScanTimes


class ClockChoice(str, Enum):
    AUTO = "auto"
    SCAN = "scan"
    EVENT = "event"
    UTIME = "utime"


class Alignment(str, Enum):
    """How the utime clock of a channel is shifted onto the logger's clock."""

    NONE = "none"  # raw utimes
    MEDIAN = "median"  # median (event - utime): clock offset plus typical delivery delay
    FLOOR = "floor"  # 1st percentile (event - utime): clock offset plus the fastest delivery
    SEARCH = "search"  # the offset minimising position RMS against the reference


# A scan's pose must be matched by at least this share of the estimate's poses for
# `auto` to call the estimate per-scan.
PER_SCAN_SHARE = 0.8


def scan_match(track: PoseTrack, scans: ScanTimes) -> tuple[np.ndarray, np.ndarray]:
    """(pose_index, scan_index) pairs: for each scan, the estimate pose computed from it.

    A pose belongs to a scan when its utime lies in the scan's [first ray, last ray]
    time window. Per scan the best match wins: utime equal to the scan's utime, then
    equal to the last ray's time (the classic SLAM stamps that), then to the first
    ray's, then anything else in the window, earliest in the log first.
    """
    if track.size == 0 or scans.size == 0:
        return np.empty(0, np.int64), np.empty(0, np.int64)
    order = np.argsort(scans.first_ray, kind="stable")
    first = scans.first_ray[order]
    k = np.searchsorted(first, track.utimes, side="right") - 1
    valid = k >= 0
    k = np.clip(k, 0, None)
    scan_idx = order[k]
    valid &= track.utimes <= scans.last_ray[scan_idx]
    u = track.utimes
    rank = np.full(track.size, 3, dtype=np.int64)
    rank[u == scans.first_ray[scan_idx]] = 2
    rank[u == scans.last_ray[scan_idx]] = 1
    rank[u == scans.utimes[scan_idx]] = 0
    pose_idx = np.nonzero(valid)[0]
    if pose_idx.size == 0:
        return pose_idx, pose_idx.copy()
    # sort candidates by (scan, rank, log order) and keep the first per scan
    s, r = scan_idx[pose_idx], rank[pose_idx]
    lex = np.lexsort((pose_idx, r, s))
    s_sorted = s[lex]
    keep = np.ones(lex.size, dtype=bool)
    keep[1:] = s_sorted[1:] != s_sorted[:-1]
    chosen = pose_idx[lex[keep]]
    chosen_scans = s_sorted[keep]
    by_scan = np.argsort(chosen_scans, kind="stable")
    return chosen[by_scan], chosen_scans[by_scan]


def place_on_scans(track: PoseTrack, scans: ScanTimes) -> tuple[np.ndarray, np.ndarray, int]:
    """(times, poses, unmatched): per-scan estimate poses at their scan's logger timestamp."""
    pose_idx, scan_idx = scan_match(track, scans)
    return scans.event_times[scan_idx].astype(np.float64), track.poses[pose_idx], track.size - pose_idx.size


# A reference (ground truth) is placed on scans only when it is itself about one pose
# per scan (a staff SLAM_POSE): a fast ground truth (TRUE_POSE at 95 Hz) on another
# machine's clock can match scan utimes only by chance.
ONE_PER_SCAN_RATIO = 1.5


def is_per_scan(track: PoseTrack, scans: ScanTimes | None, one_per_scan: bool = False) -> bool:
    """True when a pose was computed from most scans (a SLAM pose channel, maybe with poses in between).

    one_per_scan: also require about one pose per scan (the rule for a reference).
    """
    if scans is None or track.size == 0:
        return False
    if one_per_scan and track.size > ONE_PER_SCAN_RATIO * scans.size:
        return False
    pose_idx, _ = scan_match(track, scans)
    return pose_idx.size >= PER_SCAN_SHARE * min(track.size, scans.size)


def estimate_offset(track: PoseTrack, how: Alignment | str) -> float:
    """Microseconds to add to the track's utimes to put them on the logger's clock."""
    how = Alignment(how)
    if how is Alignment.NONE or track.size == 0:
        return 0.0
    delay = (track.event_times - track.utimes).astype(np.float64)
    if how is Alignment.MEDIAN:
        return float(np.median(delay))
    if how is Alignment.FLOOR:
        return float(np.percentile(delay, 1.0))
    raise ValueError("the search alignment needs the reference: use evaluation.rms.search_offset")
