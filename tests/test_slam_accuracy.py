"""Full SLAM on the real 2017 sweep logs against OptiTrack ground truth (skipped without the data).

The measure is the one the course staff's figures use (COMPAT.md, "Clocks in logs"): our
pose estimated at each scan, placed at that scan's LIDAR logger timestamp, against
TRUE_POSE interpolated there. Staff SLAM: 0.088 m / 0.172 rad; raw odometry 0.086 / 0.195.
"""

from __future__ import annotations

import numpy as np

from conftest import shared_path

from botlab.geometry import angle_diff, interpolate_poses
from botlab.logs import iter_messages
from botlab.maps import read_map
from botlab.slam.core import SlamCore
from botlab.slam.odometry_buffer import PoseBuffer
from botlab.slam.params import SlamParams
from botlab.slam.scan import Scan
from botlab.slam.sensor_model import LikelihoodField

STAFF_RMS = (0.088, 0.172)


def replay(log, params=None, seed=0):
    """SLAM over a W20 log: each scan waits until odometry covers its utime (the robot's bursts).

    Returns the core, our poses (logger timestamp, x, y, theta, scan utime) and TRUE_POSE (utime, x, y, theta).
    """
    core = SlamCore(params or SlamParams(), seed=seed)
    odo = PoseBuffer()
    truth, est, pending = [], [], []
    for ev, msg in iter_messages(log, channels={"LIDAR", "ODOMETRY", "TRUE_POSE"}):
        if ev.channel == "ODOMETRY":
            odo.append(msg.utime, msg.x, msg.y, msg.theta)
        elif ev.channel == "TRUE_POSE":
            truth.append((msg.utime, msg.x, msg.y, msg.theta))
        else:
            pending.append((ev.timestamp, Scan.from_lidar(msg, clockwise=True)))
        while pending and odo.last_time is not None and odo.last_time >= pending[0][1].utime:
            ts, scan = pending.pop(0)
            est.append((ts, *core.update(scan, odo), scan.utime))
    for ts, scan in pending:
        est.append((ts, *core.update(scan, odo), scan.utime))
    core.odometry_log = odo
    return core, np.array(est, dtype=np.float64), np.array(truth, dtype=np.float64)


def rms_at(est, truth):
    g = interpolate_poses(truth[:, 0], truth[:, 1:], est[:, 0])
    d = np.hypot(est[:, 1] - g[:, 0], est[:, 2] - g[:, 1])
    a = angle_diff(est[:, 3], g[:, 2])
    return float(np.sqrt(np.mean(d**2))), float(np.sqrt(np.mean(a**2)))


def map_agreement(ours, theirs):
    """Share of cells known (log-odds != 0) in both maps whose occupied/free class agrees."""
    a, b = ours.cells.astype(np.int16), theirs.cells.astype(np.int16)
    both = (a != 0) & (b != 0)
    return float(np.count_nonzero(((a > 0) == (b > 0)) & both) / max(np.count_nonzero(both), 1)), int(both.sum())


def test_full_slam_beats_staff_on_drive_square():
    log = shared_path("data", "botlab_logs", "sweep_drive_square_10mx10m_5cm.log")
    core, est, truth = replay(log)
    assert core.stats["scans_processed"] == len(est) > 100
    pos, head = rms_at(est, truth)
    odo = core.odometry_log.pose_at(est[:, 4])  # raw odometry at each scan, measured the same way
    odo_pos, odo_head = rms_at(np.column_stack([est[:, 0], odo]), truth)
    # a perfect estimate of the pose at each scan's time (TRUE_POSE at utime + the best constant
    # clock offset) still scores this much: the logger timestamps lag the scans by 0.08-1.6 s
    floor = min((rms_at(np.column_stack([est[:, 0], interpolate_poses(truth[:, 0], truth[:, 1:], est[:, 4] + c)]),
                        truth), c) for c in np.arange(0, 400_001, 10_000))
    print(f"\nSLAM RMS at LIDAR logger timestamps: {pos:.4f} m, {head:.4f} rad (staff {STAFF_RMS}); "
          f"raw odometry {odo_pos:.4f} m, {odo_head:.4f} rad; perfect pose at scan time "
          f"{floor[0][0]:.4f} m, {floor[0][1]:.4f} rad (offset {floor[1] / 1000:.0f} ms)")
    assert pos < STAFF_RMS[0] and head < STAFF_RMS[1]
    assert head < odo_head
    # the robot ends at rest: there the clocks do not matter, and SLAM is far closer than that
    end = np.hypot(*(est[-1, 1:3] - truth[-1, 1:3])), abs(angle_diff(est[-1, 3], truth[-1, 3]))
    odo_end = np.hypot(*(odo[-1, :2] - truth[-1, 1:3])), abs(angle_diff(odo[-1, 2], truth[-1, 3]))
    print(f"at rest at the end: SLAM {end[0]:.4f} m {end[1]:.4f} rad; odometry {odo_end[0]:.4f} m {odo_end[1]:.4f} rad")
    assert end[0] < 0.06 and end[1] < 0.06 and end[1] < odo_end[1] / 3
    # 125 incremental likelihood-field updates equal one rebuild from the final map
    fresh = LikelihoodField(core.params)
    fresh.rebuild(core.grid)
    assert core.field.partial_rebuilds > 100
    assert core.field.table is None and fresh.table is None  # the sub-cell model scores without a table
    np.testing.assert_array_equal(core.field.nearest, fresh.nearest)  # the sub-cell model's nearest-cell labels


def test_still_robot_does_not_drift_and_map_matches_staff():
    log = shared_path("data", "botlab_logs", "sweep_convex_10mx10m_5cm.log")
    staff = read_map(shared_path("data", "botlab_logs", "sweep_convex_10mx10m_5cm.map"))
    core, est, _ = replay(log)
    drift = np.hypot(est[:, 1] - est[0, 1], est[:, 2] - est[0, 2]).max()
    assert drift < 0.01
    agreement, cells = map_agreement(core.grid, staff)
    print(f"drift {drift:.4f} m; map agreement {agreement:.4f} over {cells} cells")
    assert cells > 3000 and agreement > 0.97
