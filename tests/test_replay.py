"""botlab replay on small synthetic logs (W20 and F24 conventions), and on the real classic log when present."""

from __future__ import annotations

import hashlib

import lcm
import numpy as np
import pytest

from botlab.cli import main as cli_main
from botlab.errors import BotlabError
from botlab.logs import LogWriter, read_events
from botlab.maps import OccupancyGrid, read_map, write_map
from botlab.msgs import registry
from botlab.msgs.mbot_lcm_msgs import mbot_imu_t
from botlab.slam.node import SlamNodeParams
from botlab.slam.params import SlamMode, SlamParams
from botlab.slam.replay import default_outputs, replay
from conftest import shared_path
from test_slam_node import ODOM_US, SCAN_SHIFT_US, SCAN_US, T0, lidar_msg, pose_msg, truth

ROBOT_BEHIND_US = 170_000  # the robot's clock runs behind the logger's (COMPAT.md)
PARTICLES = SlamParams(num_particles=100)


def write_log(path, seconds=3.0, w20=True, with_truth=True, with_staff=True):
    """A robot log: odometry 50 Hz, scans 5 Hz, on a robot clock behind the logger, in bursts; TRUE_POSE on the
    logger's clock; the staff SLAM's own SLAM_POSE / SLAM_MAP; IMU and an unknown type copied through."""
    rng = np.random.default_rng(0)
    events = []
    odom_channel = "ODOMETRY" if w20 else "MBOT_ODOMETRY"
    end = T0 + int(seconds * 1e6)
    burst = 0
    delivered = 0
    for k, t in enumerate(range(T0, end, ODOM_US)):
        if k % 10 == 0:
            burst = int(rng.uniform(0, 300_000))
        robot = t - ROBOT_BEHIND_US
        delivered = max(delivered + 100, t + 20_000 + burst)  # late, in bursts, but in order (one link)
        events.append((delivered, odom_channel, pose_msg(robot, truth(t)).encode()))
        imu = mbot_imu_t()
        imu.utime = robot
        events.append((delivered + 1, "MBOT_IMU", imu.encode()))
        if (t - T0) % SCAN_US == 0:
            ts = t + SCAN_SHIFT_US
            events.append((delivered + 30_000, "LIDAR", lidar_msg(ts - ROBOT_BEHIND_US, truth(ts), clockwise=w20).encode()))
            if with_staff:
                events.append((delivered + 60_000, "SLAM_POSE", pose_msg(ts - ROBOT_BEHIND_US, truth(ts)).encode()))
    if with_truth:
        for t in range(T0, end, 10_000):
            events.append((t + 30, "TRUE_POSE", pose_msg(t, truth(t)).encode()))
    if with_staff:
        grid = OccupancyGrid.empty(10, 10, 0.05, -5, -5)
        events.append((T0 + 1_000_000, "SLAM_MAP", grid.to_bytes(T0)))
    events.append((T0 + 500_000, "SOMETHING_ELSE", b"\x01\x02\x03\x04\x05\x06\x07\x08garbage"))
    events.sort(key=lambda e: e[0])
    with LogWriter(path) as log:
        for ts, ch, data in events:
            log.write(ch, ts, data)
    return path


def digest(path) -> str:
    return hashlib.sha256(open(path, "rb").read()).hexdigest()


def test_output_log_keeps_input_events_renames_slam_channels_and_stamps_ours(tmp_path):
    src = write_log(tmp_path / "w20.log")
    before = digest(src)
    result = replay(src, params=PARTICLES, progress=False)
    assert digest(src) == before  # the input is never touched
    assert result.output_log == tmp_path / "w20_botlab.log"
    assert result.map_path.exists() and result.png_path.exists()
    assert result.profile.name == "W20" and result.lidar_clockwise is True
    inp = list(read_events(src))
    out = list(read_events(result.output_log))
    # lcm's own reader (what lcm-logplayer uses) reads it all too
    assert sum(1 for _ in lcm.EventLog(str(result.output_log), "r")) == len(out)
    ours = {"SLAM_POSE", "SLAM_MAP", "SLAM_MAP_DELTA", "SLAM_PARTICLES", "SLAM_STATUS"}
    copied = [e for e in out if e.channel not in ours]
    assert len(copied) == len(inp)
    for a, b in zip(inp, copied):
        assert b.timestamp == a.timestamp and b.data == a.data
        assert b.channel == (a.channel + "_REFERENCE" if a.channel in ours else a.channel)
    # each of our events carries the logger timestamp of the input event that made it: the one just before it
    last_input_ts = None
    scan_utimes = []
    for e in out:
        if e.channel in ours:
            assert e.timestamp == last_input_ts
        else:
            last_input_ts = e.timestamp
            if e.channel == "LIDAR":
                scan_utimes.append(registry.decode(e.data).utime)
    our_poses = [registry.decode(e.data) for e in out if e.channel == "SLAM_POSE"]
    per_scan = [p.utime for p in our_poses if p.utime in set(scan_utimes)]
    assert per_scan == scan_utimes  # a pose for every scan, with its utime
    assert result.counters["scans_processed"] == len(scan_utimes)
    assert any(e.channel == "SLAM_MAP" for e in out) and any(e.channel == "SLAM_STATUS" for e in out)
    grid = read_map(result.map_path)
    assert grid.counts()["occupied"] > 50


def test_f24_log_is_detected_and_counter_clockwise(tmp_path):
    src = write_log(tmp_path / "f24.log", w20=False, with_truth=False)
    result = replay(src, tmp_path / "out" / "f24_run.log", params=PARTICLES, progress=False)  # missing directory
    assert result.profile.name == "F24" and result.lidar_clockwise is False
    assert result.counters["scans_processed"] == 15
    from botlab.evaluation import evaluate_log

    r = evaluate_log(result.output_log)  # no TRUE_POSE: the log's own SLAM is the reference
    assert r.reference == "SLAM_POSE_REFERENCE" and r.estimate == "SLAM_POSE"


def test_outputs_go_where_asked_and_never_over_the_input(tmp_path):
    src = write_log(tmp_path / "a.log", seconds=1.0)
    assert default_outputs(src)[0].name == "a_botlab.log"
    assert [p.name for p in default_outputs(src, tmp_path / "x.log")] == ["x.log", "x.map", "x.png"]
    before = digest(src)
    with pytest.raises(BotlabError):
        replay(src, src, params=PARTICLES, progress=False)
    other = tmp_path / "precious.log"
    other.write_bytes(b"mine")
    with pytest.raises(BotlabError):
        replay(src, other, params=PARTICLES, progress=False)
    assert other.read_bytes() == b"mine" and digest(src) == before
    readonly = tmp_path / "ro"
    readonly.mkdir()
    readonly.chmod(0o555)
    try:
        with pytest.raises(BotlabError):
            replay(src, readonly / "x.log", params=PARTICLES, progress=False)
    finally:
        readonly.chmod(0o755)


def test_mapping_mode_from_true_pose_shifts_its_clock_onto_the_lidar(tmp_path):
    src = write_log(tmp_path / "m.log")
    result = replay(src, params=PARTICLES, mode="mapping", progress=False)
    assert result.mode == SlamMode.MAPPING_ONLY
    # TRUE_POSE is 170 ms ahead of the robot; what a log shows is that plus the fastest delivery of a
    # scan (50 ms in this log): the shift is estimated as the sum, 10 mm at 0.2 m/s
    assert result.reference_offset_us == pytest.approx(-(ROBOT_BEHIND_US + 50_000), abs=10_000)
    err = [np.hypot(x - truth(u + ROBOT_BEHIND_US)[0], y - truth(u + ROBOT_BEHIND_US)[1])
           for u, x, y, _ in result.scan_poses]
    assert len(err) == 15 and max(err) < 0.015
    unshifted = replay(src, tmp_path / "raw.log", params=PARTICLES, mode="mapping", progress=False,
                       node_params=SlamNodeParams(reference_offset_us=1))  # (1 us: "given", not estimated)
    err_raw = [np.hypot(x - truth(u + ROBOT_BEHIND_US)[0], y - truth(u + ROBOT_BEHIND_US)[1])
               for u, x, y, _ in unshifted.scan_poses]
    assert np.median(err_raw) > 0.03  # 170 ms of driving


def test_mapping_mode_from_the_logs_own_slam_pose(tmp_path):
    src = write_log(tmp_path / "s.log", with_truth=False)
    result = replay(src, params=PARTICLES, mode="mapping", pose_channel="SLAM_POSE", progress=False)
    assert result.counters["reference_received"] == 15
    err = [np.hypot(x - truth(u + ROBOT_BEHIND_US)[0], y - truth(u + ROBOT_BEHIND_US)[1])
           for u, x, y, _ in result.scan_poses]
    assert len(err) >= 14 and max(err) < 0.01
    with pytest.raises(BotlabError):
        replay(src, tmp_path / "t.log", params=PARTICLES, mode="mapping", progress=False)  # no TRUE_POSE


def test_localization_mode_on_a_given_map(tmp_path):
    src = write_log(tmp_path / "l.log")
    first = replay(src, tmp_path / "first.log", params=PARTICLES, progress=False)
    result = replay(src, tmp_path / "loc.log", params=PARTICLES, mode="localization",
                    map_grid=read_map(first.map_path), map_path=str(first.map_path), progress=False)
    assert result.mode == SlamMode.LOCALIZATION_ONLY
    assert np.array_equal(result.grid.cells, read_map(first.map_path).cells)  # the map is not changed
    statuses = [registry.decode(e.data) for e in read_events(result.output_log) if e.channel == "SLAM_STATUS"]
    assert statuses[0].slam_mode == 2 and statuses[0].map_path == str(first.map_path)


def test_a_truncated_log_replays_its_good_events(tmp_path):
    src = write_log(tmp_path / "t.log")
    data = src.read_bytes()
    cut = tmp_path / "cut.log"
    cut.write_bytes(data[: len(data) * 2 // 3 + 7])
    result = replay(cut, params=PARTICLES, progress=False)
    assert any("broken" in n for n in result.notes)
    assert 0 < result.counters["scans_processed"] < 15


def test_a_log_without_odometry(tmp_path):
    src = tmp_path / "noodo.log"
    with LogWriter(src) as log:
        for k in range(10):
            t = T0 + k * SCAN_US
            log.write("LIDAR", t, lidar_msg(t, truth(T0)))
    result = replay(src, params=PARTICLES, progress=False)
    assert result.counters["scans_processed"] == 10
    assert result.counters["core_scans_without_odometry"] == 10
    assert any("no MBOT_ODOMETRY" in n for n in result.notes)


def test_cli_replay_with_rms(tmp_path, capsys):
    src = write_log(tmp_path / "c.log")
    assert cli_main(["replay", str(src), "-o", str(tmp_path / "c_out.log"), "--particles", "100", "--rms", "-q"]) == 0
    out = capsys.readouterr().out
    assert "conventions W20" in out and "clockwise" in out and "trajectory: 15 per-scan poses" in out
    assert "botlab SLAM, per scan" in out and "odometry at each scan" in out and "the log's own SLAM" in out
    assert "scans' logger timestamps" in out
    write_map(OccupancyGrid.empty(10, 10, 0.05, -5, -5), tmp_path / "c.map")  # a map beside the log: compared
    assert cli_main(["replay", str(src), "-o", str(tmp_path / "c2_botlab.log"), "--particles", "50", "-q"]) == 0
    assert f"map vs {tmp_path / 'c.map'}: occupied cells" in capsys.readouterr().out
    assert cli_main(["replay", str(tmp_path / "missing.log")]) == 2
    assert cli_main(["replay", str(src), "--mode", "localization"]) == 2  # needs --map
    bad_map = tmp_path / "bad.map"
    bad_map.write_text("not a map\n")
    assert cli_main(["replay", str(src), "--mode", "localization", "--map", str(bad_map)]) == 2


@pytest.mark.slow
def test_real_log_full_slam_beats_the_staff_slam():
    """The issue's must-show: per-scan pose at its scan's logger timestamp vs TRUE_POSE, below 0.088 m / 0.172 rad."""
    log = shared_path("data", "botlab_logs", "sweep_drive_square_10mx10m_5cm.log")
    import tempfile
    from pathlib import Path

    from botlab.evaluation import evaluate_log

    with tempfile.TemporaryDirectory() as tmp:
        result = replay(log, Path(tmp) / "square.log", progress=False, write_png=False)
        assert result.profile.name == "W20" and result.lidar_clockwise is True
        assert result.counters["scans_processed"] == 125
        ours = evaluate_log(result.output_log, estimate="SLAM_POSE", clock="scan")
        staff = evaluate_log(result.output_log, estimate="SLAM_POSE_REFERENCE", clock="scan")
    assert staff.errors.rms_position == pytest.approx(0.088, abs=0.003)  # the reference is kept intact
    assert ours.errors.count == 125
    assert ours.errors.rms_position < 0.088 and ours.errors.rms_heading < 0.172


def test_replaying_a_replay_output_keeps_every_generation_apart(tmp_path):
    src = write_log(tmp_path / "g.log", seconds=1.0)
    first = replay(src, params=PARTICLES, progress=False)
    second = replay(first.output_log, tmp_path / "g2_botlab.log", params=PARTICLES, progress=False)
    channels = {e.channel for e in read_events(second.output_log)}
    assert {"SLAM_POSE", "SLAM_POSE_REFERENCE", "SLAM_POSE_REFERENCE2"} <= channels
    first_ours = [e.data for e in read_events(first.output_log) if e.channel == "SLAM_POSE"]
    kept = [e.data for e in read_events(second.output_log) if e.channel == "SLAM_POSE_REFERENCE2"]
    assert kept == first_ours  # the first replay's poses, untouched


def test_offline_runs_score_in_parallel_from_fewer_particles_unless_configured(tmp_path):
    """`botlab replay` owns the machine: parallel scoring from OFFLINE_PARALLEL_MIN_WORK, the same poses to
    rounding; a config's own parallel_min_work wins."""
    import argparse

    from botlab.slam.settings import slam_settings
    from botlab.slam.params import OFFLINE_PARALLEL_MIN_WORK, offline

    base = SlamParams()
    assert offline(base).parallel_min_work == OFFLINE_PARALLEL_MIN_WORK < base.parallel_min_work
    assert offline(base, {"parallel_min_work"}) == base

    def settings(config, offline_run):
        args = argparse.Namespace(config=config, particles=None, lidar_direction=None, global_localization=False,
                                  mode="full", map=None)
        return slam_settings(args, offline=offline_run)[0]

    assert settings(None, True).parallel_min_work == OFFLINE_PARALLEL_MIN_WORK
    assert settings(None, False).parallel_min_work == base.parallel_min_work  # live `botlab slam`
    cfg = tmp_path / "slam.toml"
    cfg.write_text("[slam]\nparallel_min_work = 5000000\nnum_particles = 300\n")
    p = settings(str(cfg), True)
    assert p.parallel_min_work == 5_000_000 and p.num_particles == 300
    # parallel and serial scoring give the same poses (to rounding: the two builds sum rays in another order)
    log = tmp_path / "in.log"
    write_log(log)
    out = []
    for work in (0, 10**12):
        r = replay(log, tmp_path / f"out{work}.log", params=SlamParams(num_particles=64, parallel_min_work=work),
                   progress=False, write_png=False, say=lambda s: None)
        out.append(np.asarray(r.scan_poses))
    np.testing.assert_allclose(out[0], out[1], rtol=0, atol=1e-9)


def test_a_config_value_of_the_wrong_kind_is_a_clear_error(tmp_path, capsys):
    """A string for an integer used to pass loading and crash in SlamParams.validate with a traceback."""
    from botlab.config import load_section
    from botlab.errors import BotlabError

    cfg = tmp_path / "bad.toml"
    cfg.write_text('[slam]\nnum_particles = "many"\n')
    with pytest.raises(BotlabError, match=r"\[slam\] num_particles must be an integer, not 'many'"):
        load_section(SlamParams, cfg, "slam")
    log = tmp_path / "in.log"
    write_log(log)
    assert cli_main(["replay", str(log), "-o", str(tmp_path / "out.log"), "--config", str(cfg)]) == 2
    assert "num_particles must be an integer" in capsys.readouterr().err
    for text, field, value in (("sensor_sigma = 1", "sensor_sigma", 1.0), ("subcell_likelihood = false",
                                                                           "subcell_likelihood", False)):
        cfg.write_text(f"[slam]\n{text}\n")
        assert getattr(load_section(SlamParams, cfg, "slam"), field) == value  # an int serves for a float
    cfg.write_text("[slam]\nsubcell_likelihood = 1\n")
    with pytest.raises(BotlabError, match="must be true or false"):
        load_section(SlamParams, cfg, "slam")
