"""botlab.evaluation and `botlab rms`: errors on synthetic trajectories with known offsets, and the real log."""

from __future__ import annotations

import json

import numpy as np
import pytest

from botlab.cli import main as cli_main
from botlab.evaluation import PoseTrack, ScanTimes, evaluate_log, evaluate_tracks, pose_errors
from botlab.evaluation.clocks import estimate_offset, scan_match
from botlab.evaluation.metrics import align_first_pose
from botlab.geometry import wrap_angle
from botlab.logs import LogWriter
from botlab.msgs.mbot_lcm_msgs import lidar_t, pose2D_t
from conftest import shared_path

T0 = 1_500_000_000_000_000  # a realistic epoch in us


def truth(t_us):
    """A robot driving a circle of radius 1 m at 0.5 rad/s: heading wraps through +-pi."""
    s = (np.asarray(t_us, dtype=np.float64) - T0) / 1e6
    w = 0.5
    return np.column_stack([np.cos(w * s), np.sin(w * s), wrap_angle(w * s + np.pi / 2)])


def test_constant_offsets_give_their_rms_and_max():
    t = T0 + np.arange(0, 20_000_000, 10_000)
    ref = truth(t)
    est_t = T0 + np.arange(5_000, 19_000_000, 100_000)
    est = truth(est_t)
    est[:, 0] += 0.1
    est[:, 2] = wrap_angle(est[:, 2] + 0.05)
    e = pose_errors(t, ref, est_t, est)
    assert e.count == est_t.size and e.skipped == 0
    assert e.rms_position == pytest.approx(0.1, abs=2e-4)  # chord interpolation of a circle: tiny error
    assert e.max_position == pytest.approx(0.1, abs=2e-4)
    assert e.rms_heading == pytest.approx(0.05, abs=1e-9)
    assert e.max_heading == pytest.approx(0.05, abs=1e-9)


def test_heading_interpolates_across_the_pi_wrap():
    t = np.array([0.0, 1.0])
    ref = np.array([[0, 0, np.pi - 0.1], [0, 0, -np.pi + 0.1]])  # +0.2 rad through the wrap
    e = pose_errors(t, ref, [0.5], [[0, 0, np.pi]])
    assert e.max_heading == pytest.approx(0.0, abs=1e-9)


def test_estimates_outside_the_reference_or_in_its_gaps_are_skipped_when_asked():
    t = np.array([0.0, 1e5, 2e5, 1.2e6, 1.3e6])
    ref = np.zeros((5, 3))
    est_t = np.array([-1.0, 5e4, 7e5, 1.25e6, 2e6])
    est = np.zeros((5, 3))
    assert pose_errors(t, ref, est_t, est).skipped == 2
    e = pose_errors(t, ref, est_t, est, max_gap_us=5e5)
    assert e.skipped == 3 and e.count == 2


def test_align_first_pose_removes_a_rigid_frame_change():
    t = T0 + np.arange(0, 5_000_000, 50_000)
    ref = truth(t)
    # the same trajectory seen from a frame rotated by 1 rad and shifted (3, -2)
    c, s = np.cos(1.0), np.sin(1.0)
    est = np.column_stack([c * ref[:, 0] - s * ref[:, 1] + 3, s * ref[:, 0] + c * ref[:, 1] - 2, wrap_angle(ref[:, 2] + 1)])
    moved = align_first_pose(ref[0], est)
    np.testing.assert_allclose(moved[:, :2], ref[:, :2], atol=1e-9)
    np.testing.assert_allclose(wrap_angle(moved[:, 2] - ref[:, 2]), 0, atol=1e-9)


def test_scan_match_prefers_the_scan_utime_then_the_last_ray():
    scans = ScanTimes.from_lists([100, 200], [1000, 2000], [1000, 2000], [1200, 2200])
    track = PoseTrack.from_lists("P", [0, 1, 2, 3, 4], [1100, 1200, 1000, 2200, 5000], np.zeros((5, 3)))
    poses, scan_idx = scan_match(track, scans)
    assert poses.tolist() == [2, 3] and scan_idx.tolist() == [0, 1]


def _robot_log(path, rng, offset_us=170_000, frame=None):
    """TRUE_POSE on the logger's clock; LIDAR and SLAM_POSE on a robot clock `offset_us` behind.

    Scans reach the logger 5 ms after they are taken; the SLAM poses (exact truth at
    the scan time) arrive in bursts up to 0.4 s late, as in the classic logs.
    """
    with LogWriter(path) as log:
        events = []
        for t in range(T0, T0 + 20_000_000, 10_000):
            p = pose2D_t()
            p.utime, (p.x, p.y, p.theta) = t, truth(t)[0]
            events.append((t + 50, "TRUE_POSE", p))
        for _k, t in enumerate(range(T0 + 100_000, T0 + 19_000_000, 200_000)):
            scan = lidar_t()
            scan.utime = t - offset_us
            scan.num_ranges = 3
            scan.ranges, scan.thetas, scan.intensities = [1.0] * 3, [0.0, 1.0, 2.0], [0.0] * 3
            scan.times = [scan.utime + i for i in range(3)]
            events.append((t + 5_000, "LIDAR", scan))
            p = pose2D_t()
            x, y, th = truth(t)[0]
            if frame is not None:
                c, s = np.cos(frame[2]), np.sin(frame[2])
                x, y, th = c * x - s * y + frame[0], s * x + c * y + frame[1], wrap_angle(th + frame[2])
            p.utime, p.x, p.y, p.theta = scan.utime + 2, x, y, th
            events.append((t + 20_000 + int(rng.uniform(0, 400_000)), "SLAM_POSE", p))
        for ts, ch, msg in sorted(events, key=lambda e: e[0]):
            log.write(ch, ts, msg)


def test_clocks_on_a_log_with_a_robot_clock_behind_and_bursts(tmp_path):
    path = tmp_path / "robot.log"
    _robot_log(path, np.random.default_rng(1))
    scan = evaluate_log(path)
    assert scan.clock == "scan" and scan.reference == "TRUE_POSE" and scan.estimate == "SLAM_POSE"
    # 5 ms of scan delivery at 0.5 m/s: 2.5 mm
    assert scan.errors.rms_position < 0.004 and scan.errors.rms_heading < 0.004
    assert "scans' logger timestamps" in scan.describe()
    event = evaluate_log(path, clock="event")
    assert event.errors.rms_position > 5 * scan.errors.rms_position  # bursts hurt
    raw = evaluate_log(path, clock="utime", align="none", frame="none")
    assert raw.errors.rms_position == pytest.approx(2 * np.sin(0.5 * 0.17 / 2), rel=0.02)  # 170 ms of arc
    searched = evaluate_log(path, clock="utime", align="search")
    assert searched.estimate_offset_us == pytest.approx(170_000, abs=1_000)
    assert searched.errors.rms_position < 0.002
    assert "searched" in searched.describe()


def test_estimate_offset_uses_logger_minus_utime():
    track = PoseTrack.from_lists("P", [110, 220, 330, 1440], [0, 100, 200, 300], np.zeros((4, 3)))
    assert estimate_offset(track, "median") == pytest.approx(120 + 5)
    assert estimate_offset(track, "none") == 0.0
    assert estimate_offset(track, "floor") == pytest.approx(110, abs=1)


def test_frame_auto_moves_an_estimate_that_starts_elsewhere(tmp_path):
    path = tmp_path / "frame.log"
    _robot_log(path, np.random.default_rng(2), frame=(2.0, -1.0, 0.7))
    auto = evaluate_log(path)
    assert "moved into the reference frame" in auto.frame_detail
    assert auto.errors.rms_position < 0.01
    kept = evaluate_log(path, frame="none")
    assert kept.errors.rms_position > 1.0


def test_track_level_api_and_channel_errors(tmp_path):
    ref = PoseTrack.from_lists("R", [0, 1000], [0, 1000], [[0, 0, 0], [1, 0, 0]])
    est = PoseTrack.from_lists("E", [500], [500], [[0.5, 0.1, 0]])
    r = evaluate_tracks(ref, est, frame="none")
    assert r.clock == "event" and r.errors.rms_position == pytest.approx(0.1)
    path = tmp_path / "only_truth.log"
    with LogWriter(path) as log:
        p = pose2D_t()
        log.write("TRUE_POSE", 1, p)
    assert cli_main(["rms", str(path)]) == 2
    assert cli_main(["rms", str(path), "--estimate", "NOPE"]) == 2


def test_cli_prints_clock_and_json(tmp_path, capsys):
    path = tmp_path / "robot.log"
    _robot_log(path, np.random.default_rng(3))
    assert cli_main(["rms", str(path)]) == 0
    out = capsys.readouterr().out
    assert "clock: scan" in out and "position error: RMS" in out
    assert cli_main(["rms", str(path), "--clock", "utime", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["clock"] == "utime" and "median" in d["clock_detail"]


# COMPAT.md figures on the classic log: (estimate, clock) -> (RMS m, RMS rad)
COMPAT_FIGURES = [
    ("SLAM_POSE", "scan", 0.088, 0.172),
    ("SLAM_POSE", "event", 0.082, 0.180),
    ("ODOMETRY", "event", 0.086, 0.195),
]


@pytest.mark.parametrize("estimate,clock,rms_m,rms_rad", COMPAT_FIGURES)
def test_reproduces_compat_figures_on_the_real_log(estimate, clock, rms_m, rms_rad):
    log = shared_path("data", "botlab_logs", "sweep_drive_square_10mx10m_5cm.log")
    r = evaluate_log(log, estimate=estimate, clock=clock)
    assert r.reference == "TRUE_POSE"
    assert r.errors.rms_position == pytest.approx(rms_m, abs=0.003)
    assert r.errors.rms_heading == pytest.approx(rms_rad, abs=0.003)
    assert "same frame" in r.frame_detail  # the estimate starts in the OptiTrack frame (5 mm, 0.01 rad)


def test_scan_clock_floor_is_zero_without_delivery_jitter_and_large_with_bursts(tmp_path):
    from botlab.evaluation.rms import scan_clock_floor

    t = T0 + np.arange(0, 10_000_000, 10_000)
    ref = truth(t)
    scan_utimes = T0 + np.arange(100_000, 9_000_000, 200_000) - 170_000
    steady = ScanTimes.from_lists(scan_utimes + 170_000 + 30_000, scan_utimes)  # constant 30 ms delivery
    m, rad, off = scan_clock_floor(t, ref, steady)
    assert m < 1e-3 and rad < 1e-3 and off == pytest.approx(200_000)
    bursts = np.random.default_rng(0).uniform(0, 400_000, scan_utimes.size).astype(np.int64)
    jittery = ScanTimes.from_lists(scan_utimes + 200_000 + bursts, scan_utimes)
    m2, _, _ = scan_clock_floor(t, ref, jittery)
    assert m2 > 0.03  # 0.5 m/s times ~0.1 s of spread
    path = tmp_path / "robot.log"
    _robot_log(path, np.random.default_rng(1))
    report = evaluate_log(path)
    assert report.floor is not None and report.floor[0] < 0.004  # this log's scans arrive 5 ms after they are taken
    assert "floor of this clock" in report.describe()


def test_real_log_floor_of_the_scan_clock():
    """On the classic log a perfect per-scan estimate placed at the LIDAR logger timestamps scores ~0.078 m."""
    log = shared_path("data", "botlab_logs", "sweep_drive_square_10mx10m_5cm.log")
    r = evaluate_log(log)  # the staff SLAM_POSE on the scan clock
    assert r.floor is not None
    assert r.floor[0] == pytest.approx(0.078, abs=0.003) and r.floor[1] == pytest.approx(0.169, abs=0.003)


def test_a_truncated_log_is_evaluated_up_to_the_damage_with_a_note(tmp_path):
    path = tmp_path / "robot.log"
    _robot_log(path, np.random.default_rng(4))
    data = path.read_bytes()
    cut = tmp_path / "cut.log"
    cut.write_bytes(data[: len(data) // 2 + 3])
    r = evaluate_log(cut)
    assert r.errors.count > 10 and any("broken" in n for n in r.notes)
    assert "note: the log is broken" in r.describe()


def test_one_clock_holds_through_a_few_late_deliveries_but_not_a_robot_clock():
    """botlab's own logs: message utimes and logger timestamps are one clock, even when a busy machine delivers
    some messages late (a live `botlab launch sim` recording: 5 % of scans 24-106 ms late, median 3.8 ms).
    A robot's log: scans at least 53 ms late (median 132-162 ms on the 2017 logs)."""
    from botlab.evaluation.rms import one_clock

    rng = np.random.default_rng(0)
    t = np.arange(1000, dtype=np.int64) * 20_000

    def track(lag):
        return PoseTrack("TRUE_POSE", t + lag, t, np.zeros((t.size, 3)))

    def scans(lag):
        s = t[::10]
        return ScanTimes(s + lag[::10], s, s - 100_000, s)

    small = rng.integers(0, 5_000, t.size)
    tail = small.copy()
    tail[rng.random(t.size) < 0.08] = 60_000  # 8 % delivered 60 ms late
    assert one_clock(track(small), scans(small))
    assert one_clock(track(tail), scans(tail))
    robot = 50_000 + rng.integers(0, 400_000, t.size)
    assert not one_clock(track(small), scans(robot))
