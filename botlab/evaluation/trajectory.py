"""Pose trajectories and scan times pulled out of an LCM log, with both of their clocks.

Every pose keeps its logger event timestamp and its message utime, because the two
disagree (COMPAT.md, "Clocks in logs"): which one to compare on is the clock's job,
not the reader's.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from typing import NamedTuple

import numpy as np

from botlab.evaluation.metrics import sorted_unique
from botlab.geometry import interpolate_poses
from botlab.logs import LogFormatError, read_events
from botlab.msgs import registry
from botlab.msgs.mbot_lcm_msgs import lidar_t, pose2D_t

_POSE_FINGERPRINT = pose2D_t._get_packed_fingerprint()  # also odometry_t and pose_xyt_t (same fields)
_LIDAR_FINGERPRINT = lidar_t._get_packed_fingerprint()


class PoseTrack(NamedTuple):
    """One channel's poses in log order: event_times and utimes int64 us, poses (n, 3) float64."""

    channel: str
    event_times: np.ndarray
    utimes: np.ndarray
    poses: np.ndarray

    @property
    def size(self) -> int:
        return int(self.utimes.size)

    @staticmethod
    def from_lists(channel: str, event_times, utimes, poses) -> PoseTrack:
        return PoseTrack(
            channel,
            np.asarray(event_times, dtype=np.int64).reshape(-1),
            np.asarray(utimes, dtype=np.int64).reshape(-1),
            np.asarray(poses, dtype=np.float64).reshape(-1, 3),
        )

    def select(self, mask: np.ndarray) -> PoseTrack:
        return PoseTrack(self.channel, self.event_times[mask], self.utimes[mask], self.poses[mask])


class ScanTimes(NamedTuple):
    """Each lidar scan's logger timestamp, utime, and first/last ray times (us)."""

    event_times: np.ndarray
    utimes: np.ndarray
    first_ray: np.ndarray
    last_ray: np.ndarray

    @property
    def size(self) -> int:
        return int(self.utimes.size)

    @staticmethod
    def from_lists(event_times, utimes, first_ray=None, last_ray=None) -> ScanTimes:
        utimes = np.asarray(utimes, dtype=np.int64).reshape(-1)
        return ScanTimes(
            np.asarray(event_times, dtype=np.int64).reshape(-1),
            utimes,
            utimes.copy() if first_ray is None else np.asarray(first_ray, dtype=np.int64).reshape(-1),
            utimes.copy() if last_ray is None else np.asarray(last_ray, dtype=np.int64).reshape(-1),
        )


def _decode_pose(data: bytes) -> tuple[int, float, float, float] | None:
    if bytes(data[:8]) == _POSE_FINGERPRINT:
        msg = pose2D_t.decode(data)
        return msg.utime, msg.x, msg.y, msg.theta
    msg = registry.decode(data)
    if msg is None or not all(hasattr(msg, f) for f in ("utime", "x", "y", "theta")):
        return None
    return msg.utime, msg.x, msg.y, msg.theta


def tolerant_events(path: str | os.PathLike, notes: list[str] | None):
    """read_events, but a broken tail ends the iteration with a note instead of an error (when notes is a list)."""
    try:
        yield from read_events(path)
    except LogFormatError as exc:
        if notes is None:
            raise
        notes.append(f"the log is broken ({exc.reason} at byte {exc.offset}): used its first {exc.events_read} events")


def log_channel_names(path: str | os.PathLike, notes: list[str] | None = None) -> set[str]:
    """The channels of a log (tolerating a broken tail when `notes` is given)."""
    return {e.channel for e in tolerant_events(path, notes)}


def read_tracks(
    path: str | os.PathLike, pose_channels: Iterable[str], lidar_channel: str | None = None,
    notes: list[str] | None = None,
) -> tuple[dict[str, PoseTrack], ScanTimes | None]:
    """Pose tracks of `pose_channels` (absent channels are missing from the dict) and the scans' times.

    Events that do not decode as a pose (another type on that channel, a bad body)
    are skipped; non-finite poses are skipped too. With a `notes` list, a truncated or
    corrupt log gives the tracks up to the damage and a note, instead of LogFormatError.
    """
    wanted = set(pose_channels)
    rows: dict[str, list[tuple[int, int, float, float, float]]] = {c: [] for c in wanted}
    scans: list[tuple[int, int, int, int]] = []
    for event in tolerant_events(path, notes):
        channel = event.channel
        if channel in wanted:
            try:
                pose = _decode_pose(event.data)
            except ValueError:
                continue
            if pose is not None and all(np.isfinite(pose[1:])):
                rows[channel].append((event.timestamp, *pose))
        elif lidar_channel is not None and channel == lidar_channel and bytes(event.data[:8]) == _LIDAR_FINGERPRINT:
            try:
                scan = lidar_t.decode(event.data)
            except Exception:  # a malformed scan only loses its own time
                continue
            ray_times = scan.times if len(scan.times) else (scan.utime,)
            scans.append((event.timestamp, scan.utime, min(scan.utime, min(ray_times)), max(scan.utime, max(ray_times))))
    tracks = {}
    for channel, r in rows.items():
        if r:
            a = np.array(r, dtype=np.float64)
            tracks[channel] = PoseTrack(
                channel,
                np.array([x[0] for x in r], dtype=np.int64),
                np.array([x[1] for x in r], dtype=np.int64),
                a[:, 2:5].copy(),
            )
    scan_times = None
    if lidar_channel is not None and scans:
        s = np.array(scans, dtype=np.int64)
        scan_times = ScanTimes(s[:, 0], s[:, 1], s[:, 2], s[:, 3])
    return tracks, scan_times


def at_scans(track: PoseTrack, scans: ScanTimes, name: str | None = None) -> PoseTrack:
    """The track interpolated at each scan's utime (same clock: e.g. odometry and lidar, both the robot's).

    Each pose gets the scan's utime and logger timestamp, so that it is compared exactly
    like a per-scan SLAM pose ("odometry the same way"). Scans outside the track's time
    span are left out.
    """
    t, p = sorted_unique(track.utimes, track.poses)
    if t.size == 0:
        return PoseTrack.from_lists(name or track.channel, [], [], np.empty((0, 3)))
    inside = (scans.utimes >= t[0]) & (scans.utimes <= t[-1])
    poses = interpolate_poses(t, p, scans.utimes[inside].astype(np.float64)) if inside.any() else np.empty((0, 3))
    return PoseTrack(name or f"{track.channel} at scans", scans.event_times[inside], scans.utimes[inside],
                     np.asarray(poses, dtype=np.float64).reshape(-1, 3))
