"""A pose channel as a TUM or KITTI trajectory file, for evo and the usual SLAM benchmarks.

- TUM: one line per pose, `timestamp tx ty tz qx qy qz qw`, the timestamp in seconds;
- KITTI: one line per pose, the 3x4 matrix [R | t] row by row, without times; the times go to
  `<name>.times.txt` beside it (seconds, one per line), as in the KITTI odometry set.

Poses are planar (z = 0, a rotation about z), sorted by time, one per time (the first in log
order). The clock is stated in the TUM header comment and on the command line: `utime` (the
message's own stamp, the default) or `event` (the logger's receive time).
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from botlab.errors import BotlabError
from botlab.evaluation.metrics import sorted_unique
from botlab.evaluation.trajectory import read_tracks

CLOCKS = {"utime": "message utime", "event": "logger receive timestamp"}


@dataclass
class TrajectoryExport:
    path: str
    channel: str
    clock: str
    poses: int
    dropped_duplicates: int
    times_path: str | None = None


def load_trajectory(log_path: str, channel: str, clock: str = "utime") -> tuple[np.ndarray, np.ndarray, int]:
    """(times in us, poses (n, 3), duplicates dropped) of a pose channel, sorted by time."""
    if clock not in CLOCKS:
        raise BotlabError(f"unknown clock {clock!r}; choose {' or '.join(CLOCKS)}")
    tracks, _ = read_tracks(log_path, [channel])
    track = tracks.get(channel)
    if track is None or track.size == 0:
        raise BotlabError(f"{log_path}: no poses on channel {channel!r}")
    times = track.utimes if clock == "utime" else track.event_times
    t, p = sorted_unique(times, track.poses)
    return t, p, int(track.size - t.size)


def _open(path: str):
    try:
        return open(path, "w")
    except OSError as exc:
        raise BotlabError(f"cannot write {path}: {exc.strerror or exc}") from None


def write_tum(log_path: str, channel: str, out_path: str, clock: str = "utime") -> TrajectoryExport:
    t, p, dup = load_trajectory(log_path, channel, clock)
    half = p[:, 2] / 2.0
    rows = np.column_stack([t / 1e6, p[:, 0], p[:, 1], np.zeros(len(t)), np.zeros(len(t)), np.zeros(len(t)),
                            np.sin(half), np.cos(half)])
    with _open(out_path) as fh:
        fh.write(f"# botlab log export {os.path.basename(log_path)} {channel}: clock {clock} "
                 f"({CLOCKS[clock]}), seconds\n# timestamp tx ty tz qx qy qz qw\n")
        np.savetxt(fh, rows, fmt=["%.6f"] + ["%.9g"] * 7)
    return TrajectoryExport(out_path, channel, clock, len(t), dup)


def write_kitti(log_path: str, channel: str, out_path: str, clock: str = "utime") -> TrajectoryExport:
    t, p, dup = load_trajectory(log_path, channel, clock)
    c, s = np.cos(p[:, 2]), np.sin(p[:, 2])
    z = np.zeros(len(t))
    rows = np.column_stack([c, -s, z, p[:, 0], s, c, z, p[:, 1], z, z, z + 1.0, z])
    times_path = os.path.splitext(out_path)[0] + ".times.txt"
    with _open(out_path) as fh:
        np.savetxt(fh, rows, fmt="%.9g")
    with _open(times_path) as fh:
        np.savetxt(fh, t / 1e6, fmt="%.6f")
    return TrajectoryExport(out_path, channel, clock, len(t), dup, times_path)
