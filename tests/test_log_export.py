"""`botlab log export --format mcap|tum|kitti`: read back with the mcap library, evo's formats, bad input."""

from __future__ import annotations

import json
import math
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from botlab.logs import LogWriter
from botlab.logs import lcm_protobuf as lp
from botlab.logs.mcap_export import export_mcap
from botlab.msgs import registry
from botlab.msgs.mbot_lcm_msgs import (exploration_status_t, lidar_t, mbot_imu_t, occupancy_grid_t, particle_t,
                                       particles_t, path2D_t, pose2D_t, slam_status_t)

from conftest import REPO, shared_path

T0 = 1_700_000_000_000_000


def _pose(utime, x, y, theta) -> pose2D_t:
    p = pose2D_t()
    p.utime, p.x, p.y, p.theta = int(utime), float(x), float(y), float(theta)
    return p


def _sample_log(path: Path) -> Path:
    """A log with every kind of field: fixed arrays, strings, nested arrays, big arrays, plus noise."""
    rng = np.random.default_rng(0)
    with LogWriter(path) as log:
        for k in range(100):
            t = T0 + k * 20_000
            log.write("TRUE_POSE", t, _pose(t, 0.01 * k, math.sin(k / 10), 0.05 * k))
            if k % 2 == 0:
                log.write("SLAM_POSE", t + 3, _pose(t, 0.01 * k + 0.002, math.sin(k / 10) - 0.001, 0.05 * k))
            imu = mbot_imu_t()
            imu.utime, imu.gyro, imu.accel, imu.temp = t, [0.1, -0.2, k], [1.0, 2.0, 9.8], 31.5
            log.write("MBOT_IMU", t, imu)
            if k % 10 == 0:
                scan = lidar_t()
                n = 90
                scan.utime, scan.num_ranges = t, n
                scan.ranges = (1 + rng.random(n)).astype(np.float32).tolist()
                scan.thetas = (np.arange(n) * 2 * np.pi / n).astype(np.float32).tolist()
                scan.times = [t + 1000 * i for i in range(n)]
                scan.intensities = [47.0] * n
                log.write("LIDAR", t, scan)
                parts = particles_t()
                parts.utime, parts.num_particles = t, 5
                for i in range(5):
                    p = particle_t()
                    p.pose, p.parent_pose, p.weight = _pose(t, i, -i, 0.1 * i), _pose(t - 1, i, i, 0.0), 0.2
                    parts.particles.append(p)
                log.write("SLAM_PARTICLES", t, parts)
            if k % 50 == 0:
                grid = occupancy_grid_t()
                grid.utime, grid.origin_x, grid.origin_y, grid.meters_per_cell = t, -1.0, -2.0, 0.05
                grid.width, grid.height = 8, 6
                grid.num_cells = 48
                grid.cells = rng.integers(-127, 128, 48).tolist()
                log.write("SLAM_MAP", t, grid)
                status = slam_status_t()
                status.utime, status.slam_mode, status.map_path = t, 2, "maps/current.map"
                log.write("SLAM_STATUS", t, status)
                expl = exploration_status_t()
                expl.utime, expl.state, expl.status = t, 1, 0
                log.write("EXPLORATION_STATUS", t, expl)
        path_msg = path2D_t()
        path_msg.utime, path_msg.path_length, path_msg.path = T0, 2, [_pose(0, 0, 0, 0), _pose(0, 1, 1, 1)]
        log.write("CONTROLLER_PATH", T0, path_msg)
        log.write("LCM_SELF_TEST", T0, b"lcm self test")
        log.write("MYSTERY", T0, b"\x01" * 16)
    return path


def _read_mcap(path: Path):
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
    from mcap.reader import make_reader

    reader = make_reader(open(path, "rb"), validate_crcs=True)
    summary = reader.get_summary()
    classes = {}
    for schema in summary.schemas.values():
        assert schema.encoding == "protobuf"
        pool = descriptor_pool.DescriptorPool()
        for proto in descriptor_pb2.FileDescriptorSet.FromString(schema.data).file:
            pool.Add(proto)
        classes[schema.id] = message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))
    out = []
    for schema, channel, message in reader.iter_messages(log_time_order=True):
        out.append((channel.topic, schema.name, message.log_time, classes[schema.id].FromString(message.data)))
    return summary, out


def _same(lcm_value, proto_value, tol=0.0) -> None:
    """An LCM decoded value against its protobuf reading, recursively."""
    if hasattr(lcm_value, "__slots__"):
        for name, _dims in zip(lcm_value.__slots__, lcm_value.__dimensions__):
            _same(getattr(lcm_value, name), getattr(proto_value, name), tol)
    elif isinstance(lcm_value, (list, tuple)):
        assert len(lcm_value) == len(proto_value)
        for a, b in zip(lcm_value, proto_value):
            _same(a, b, tol)
    elif isinstance(lcm_value, float):
        assert proto_value == pytest.approx(lcm_value, rel=1e-7, abs=1e-12)
    else:
        assert lcm_value == proto_value


def test_mcap_holds_every_message_with_its_schema_and_the_same_values(tmp_path: Path) -> None:
    log = _sample_log(tmp_path / "sample.log")
    result = export_mcap(str(log), str(tmp_path / "sample.mcap"))
    assert result.skipped == Counter({"LCM_SELF_TEST": 1, "MYSTERY": 1})
    summary, messages = _read_mcap(tmp_path / "sample.mcap")
    from botlab.logs.reader import read_events

    expected = [(e.channel, e.timestamp, registry.decode(e.data)) for e in read_events(log)
                if e.channel not in ("LCM_SELF_TEST", "MYSTERY")]
    raw = [m for m in messages if not m[0].startswith("/")]
    assert len(raw) == len(expected) == sum(result.messages.values())
    assert summary.statistics.message_count == len(messages)
    by_topic = {}
    for topic, schema, t_ns, value in raw:
        by_topic.setdefault(topic, []).append((schema, t_ns, value))
    for channel, t, msg in expected:  # same order within a channel, same time, every field equal
        schema, t_ns, value = by_topic[channel].pop(0)
        assert schema == lp.proto_name(type(msg)) and t_ns == t * 1000
        _same(msg, value)
    assert {c.topic for c in summary.channels.values()} >= {
        "/foxglove/LIDAR", "/foxglove/SLAM_MAP", "/foxglove/SLAM_POSE", "/foxglove/TRUE_POSE", "/tf",
        "/foxglove/CONTROLLER_PATH"}


def test_foxglove_topics_use_the_well_known_schemas(tmp_path: Path) -> None:
    log = _sample_log(tmp_path / "sample.log")
    export_mcap(str(log), str(tmp_path / "sample.mcap"))
    _, messages = _read_mcap(tmp_path / "sample.mcap")
    schemas = {topic: schema for topic, schema, _, _ in messages if topic.startswith("/")}
    assert schemas == {"/foxglove/LIDAR": "foxglove.LaserScan", "/foxglove/SLAM_MAP": "foxglove.Grid",
                       "/foxglove/SLAM_POSE": "foxglove.PoseInFrame", "/foxglove/TRUE_POSE": "foxglove.PoseInFrame",
                       "/foxglove/CONTROLLER_PATH": "foxglove.PosesInFrame", "/tf": "foxglove.FrameTransform"}
    scans = [v for topic, _, _, v in messages if topic == "/foxglove/LIDAR"]
    raw_scans = [v for topic, _, _, v in messages if topic == "LIDAR"]
    assert len(scans) == 10 and len(scans[0].ranges) == 90 and scans[0].frame_id == "base_link"
    assert np.allclose(scans[0].ranges, raw_scans[0].ranges)  # evenly spaced, counter-clockwise already
    assert scans[0].end_angle == pytest.approx(2 * np.pi * 89 / 90)
    grid = [v for topic, _, _, v in messages if topic == "/foxglove/SLAM_MAP"][0]
    raw_grid = [v for topic, _, _, v in messages if topic == "SLAM_MAP"][0]
    assert np.array_equal(np.frombuffer(grid.data, np.int8), np.asarray(raw_grid.cells))
    assert grid.column_count == 8 and grid.cell_size.x == pytest.approx(0.05) and grid.pose.position.y == -2.0
    tf = [v for topic, _, _, v in messages if topic == "/tf"]
    assert len(tf) == 50 and tf[0].parent_frame_id == "map" and tf[0].child_frame_id == "base_link"  # from SLAM_POSE
    pose = [v for topic, _, _, v in messages if topic == "/foxglove/TRUE_POSE"][7]
    assert 2 * math.atan2(pose.pose.orientation.z, pose.pose.orientation.w) == pytest.approx(0.35)
    assert pose.timestamp.seconds == (T0 + 7 * 20_000) // 1_000_000


def test_mcap_of_the_2017_drive_square_log_has_every_decodable_event(tmp_path: Path) -> None:
    log = shared_path("data", "botlab_logs", "sweep_drive_square_10mx10m_5cm.log")
    result = export_mcap(str(log), str(tmp_path / "sq.mcap"))
    summary, messages = _read_mcap(tmp_path / "sq.mcap")
    assert sum(result.messages.values()) == 6702 and result.skipped == Counter({"LCM_SELF_TEST": 1})
    assert len([m for m in messages if not m[0].startswith("/")]) == 6702
    assert result.profile.name == "W20" and result.tf_channel == "SLAM_POSE"
    assert len(summary.schemas) == len({s for _, s, _, _ in messages})


class _Done:
    def __init__(self, returncode: int, stdout: str, stderr: str):
        self.returncode, self.stdout, self.stderr = returncode, stdout, stderr


def _run(capsys, *args) -> _Done:
    """`botlab ARGS` in this process (as the console script runs it), with its exit code and output."""
    from botlab.cli import main

    capsys.readouterr()
    code = main([str(a) for a in args])
    out = capsys.readouterr()
    return _Done(code, out.out, out.err)


def _ate(est_path: Path, ref_path: Path) -> float:
    est, ref = np.loadtxt(est_path), np.loadtxt(ref_path)
    inside = (est[:, 0] >= ref[0, 0]) & (est[:, 0] <= ref[-1, 0])
    x = np.interp(est[inside, 0], ref[:, 0], ref[:, 1])
    y = np.interp(est[inside, 0], ref[:, 0], ref[:, 2])
    return float(np.sqrt(np.mean((est[inside, 1] - x) ** 2 + (est[inside, 2] - y) ** 2)))


def _check_tum_matches_rms(log: Path, tmp_path: Path, capsys) -> None:
    for channel in ("SLAM_POSE", "TRUE_POSE"):
        done = _run(capsys, "log", "export", str(log), "--format", "tum", "-c", channel, "-o", str(tmp_path / f"{channel}.tum"))
        assert done.returncode == 0, done.stderr
        assert "clock: utime" in done.stderr
    text = (tmp_path / "SLAM_POSE.tum").read_text()
    assert text.startswith("# botlab log export") and "clock utime" in text.splitlines()[0]
    est = np.loadtxt(tmp_path / "SLAM_POSE.tum")
    assert est.shape[1] == 8 and np.all(np.diff(est[:, 0]) > 0)
    rms = _run(capsys, "rms", str(log), "--clock", "utime", "--align", "none", "--frame", "none", "--json")
    assert rms.returncode == 0, rms.stderr
    expected = json.loads(rms.stdout)["rms_position_m"]
    assert abs(_ate(tmp_path / "SLAM_POSE.tum", tmp_path / "TRUE_POSE.tum") - expected) < 1e-4


def test_tum_export_gives_the_same_trajectory_error_as_botlab_rms(tmp_path: Path, capsys) -> None:
    _check_tum_matches_rms(_sample_log(tmp_path / "sample.log"), tmp_path, capsys)


def test_tum_of_the_demo_log_gives_botlab_rms(tmp_path: Path, capsys) -> None:
    demo = REPO / "logs" / "demo.log"
    if not demo.exists():
        pytest.skip("logs/demo.log is absent (make demo writes it)")
    _check_tum_matches_rms(demo, tmp_path, capsys)


def test_tum_is_sorted_one_pose_per_time_and_kitti_holds_the_poses(tmp_path: Path, capsys) -> None:
    log = tmp_path / "shuffled.log"
    with LogWriter(log) as w:
        for t, x in ((300, 3.0), (100, 1.0), (200, 2.0), (200, 9.0), (400, 4.0)):
            w.write("SLAM_POSE", T0, _pose(T0 + t, x, -x, x / 10))
    done = _run(capsys, "log", "export", str(log), "--format", "tum", "-o", str(tmp_path / "s.tum"))
    assert done.returncode == 0 and "1 pose(s) at an already-seen time dropped" in done.stderr
    tum = np.loadtxt(tmp_path / "s.tum")
    assert tum[:, 1].tolist() == [1.0, 2.0, 3.0, 4.0]
    assert np.allclose(2 * np.arctan2(tum[:, 6], tum[:, 7]), [0.1, 0.2, 0.3, 0.4])
    done = _run(capsys, "log", "export", str(log), "--format", "kitti", "-o", str(tmp_path / "s.kitti"))
    assert done.returncode == 0, done.stderr
    kitti = np.loadtxt(tmp_path / "s.kitti").reshape(-1, 3, 4)
    assert np.allclose(kitti[:, 0, 3], [1, 2, 3, 4]) and np.allclose(kitti[:, 1, 3], [-1, -2, -3, -4])
    assert np.allclose(np.arctan2(kitti[:, 1, 0], kitti[:, 0, 0]), [0.1, 0.2, 0.3, 0.4])
    assert np.allclose(np.loadtxt(tmp_path / "s.times.txt"), (T0 + np.array([100, 200, 300, 400])) / 1e6)


@pytest.mark.parametrize("fmt", ["mcap", "tum", "kitti"])
def test_an_unwritable_output_is_a_clear_error(tmp_path: Path, fmt: str, capsys) -> None:
    log = _sample_log(tmp_path / "sample.log")
    for out in ("/proc/botlab_export.out", str(tmp_path / "no" / "such" / "dir" / "x.out"), str(tmp_path)):
        done = _run(capsys, "log", "export", str(log), "--format", fmt, "-c", "TRUE_POSE", "-o", out)
        assert done.returncode == 2, done.stderr
        assert "cannot write" in done.stderr and "Traceback" not in done.stderr


def test_a_truncated_log_is_exported_up_to_the_break(tmp_path: Path, capsys) -> None:
    log = _sample_log(tmp_path / "sample.log")
    data = log.read_bytes()
    (tmp_path / "cut.log").write_bytes(data[:len(data) // 2])
    done = _run(capsys, "log", "export", str(tmp_path / "cut.log"), "--format", "mcap", "-o", str(tmp_path / "cut.mcap"))
    assert done.returncode == 2 and "Traceback" not in done.stderr
    _, messages = _read_mcap(tmp_path / "cut.mcap")
    assert 0 < len([m for m in messages if not m[0].startswith("/")]) < 250
    done = _run(capsys, "log", "export", str(tmp_path / "cut.log"), "--format", "tum", "-o", str(tmp_path / "cut.tum"))
    assert done.returncode in (0, 2) and "Traceback" not in done.stderr


def test_every_botlab_type_converts_to_protobuf_and_back() -> None:
    """All 35 types, defaults and filled-in values, against the LCM classes' own decoding."""
    from botlab.msgs import java

    rng = np.random.default_rng(4)
    for path in java.sources():
        cls = registry.type_named(f"{path.parent.name}.{path.stem}")
        reader = lp.message_classes(cls)[lp.proto_name(cls)]
        msg = cls()
        _fill_random(msg, rng)
        for sample in (cls(), msg):
            data = sample.encode()
            encoded, _ = lp.encode_many(cls, [data, data])
            assert encoded[0] == encoded[1] is not None, cls
            _same(cls.decode(data), reader.FromString(encoded[0]))
        assert lp.encode_many(cls, [data[:-1]])[0] == [None]  # cut short: left out, not guessed


def _fill_random(msg, rng) -> None:
    """Give every field of an LCM message a value (variable arrays get 3 elements)."""
    for dims in msg.__dimensions__:
        length_fields = {d for d in (dims or []) if isinstance(d, str)}
        for lf in length_fields:
            setattr(msg, lf, 3)
    for name, typename, dims in zip(msg.__slots__, msg.__typenames__, msg.__dimensions__):
        if any(name in (d2 or []) for d2 in msg.__dimensions__ if d2):
            continue
        count = None
        if dims:
            count = int(np.prod([d if isinstance(d, int) else getattr(msg, d) for d in dims]))

        def one():
            if typename in ("int8_t", "byte"):
                return int(rng.integers(-100, 100)) if typename == "int8_t" else int(rng.integers(0, 255))
            if typename in ("int16_t", "int32_t", "int64_t"):
                return int(rng.integers(-30000, 30000))
            if typename in ("float", "double"):
                return float(np.float32(rng.normal()))
            if typename == "boolean":
                return bool(rng.integers(0, 2))
            if typename == "string":
                return "botlab ✓"
            sub = lp._resolve(typename)()
            _fill_random(sub, rng)
            return sub

        if count is None:
            setattr(msg, name, one())
        elif len(dims) == 1:
            value = [one() for _ in range(count)]
            setattr(msg, name, bytes(value) if typename == "byte" else value)
        else:
            setattr(msg, name, [[one() for _ in range(dims[1] if isinstance(dims[1], int) else getattr(msg, dims[1]))]
                                for _ in range(dims[0] if isinstance(dims[0], int) else getattr(msg, dims[0]))])
