"""CARMEN import (`botlab convert carmen`): every message kind, plain and gzipped, the laser's mounting
pose, and bad input named by its line (exit 2 when the whole log is unusable)."""

from __future__ import annotations

import gzip
import math
from pathlib import Path

import numpy as np
import pytest

from botlab.cli import main
from botlab.datasets import CarmenError, convert_carmen, read_carmen
from botlab.logs import read_events
from botlab.msgs import registry
from botlab.sensors import read_sidecar
from conftest import shared_path

T = 976052890.25


def _flaser(t: float, pose=(1.0, 2.0, 0.5), n: int = 180, ranges=None) -> str:
    r = ranges if ranges is not None else [1.5] * n
    values = " ".join(str(v) for v in r)
    p = " ".join(str(v) for v in pose)
    return f"FLASER {n} {values} {p} {p} {t:.6f} nohost {t + 0.01:.6f}"


def _robotlaser(t: float, laser, robot, n: int = 90) -> str:
    values = " ".join(["2.0"] * n)
    lp = " ".join(str(v) for v in laser)
    rp = " ".join(str(v) for v in robot)
    # type start fov res maxrange accuracy remission_mode n ranges nrem laser robot tv rv fwd side turn t host lt
    return (f"ROBOTLASER1 0 -1.5708 3.14159 0.0349 50.0 0.01 0 {n} {values} 0 {lp} {rp} 0.1 0.0 0.5 0.2 0.0 "
            f"{t:.6f} nohost {t:.6f}")


def _write(path: Path, lines: list[str], gz: bool = False) -> Path:
    text = "\n".join(lines) + "\n"
    if gz:
        with gzip.open(path, "wt") as fh:
            fh.write(text)
    else:
        path.write_text(text)
    return path


def _channels(path: Path) -> dict[str, list]:
    out: dict[str, list] = {}
    for ev in read_events(path):
        out.setdefault(ev.channel, []).append((ev.timestamp, registry.decode(ev.data)))
    return out


@pytest.mark.parametrize("gz", [False, True])
def test_flaser_log_converts_to_lidar_and_odometry(tmp_path, gz):
    src = _write(tmp_path / ("in.clf.gz" if gz else "in.clf"),
                 ["# comment", "PARAM robot_width 0.5", _flaser(T), _flaser(T + 1.0, (1.5, 2.0, 0.6))], gz)
    result = convert_carmen(src, tmp_path / "out.log")
    assert (result.scans, result.odometry) == (2, 2)
    ch = _channels(tmp_path / "out.log")
    assert set(ch) == {"LIDAR", "MBOT_ODOMETRY"}
    stamp, scan = ch["LIDAR"][0]
    assert scan.utime == int(round(T * 1e6)) and stamp == int(round((T + 0.01) * 1e6))
    assert scan.num_ranges == 180
    assert scan.thetas[0] == pytest.approx(-math.pi / 2, abs=1e-6)
    assert scan.thetas[1] - scan.thetas[0] == pytest.approx(math.radians(1.0), abs=1e-6)  # counter-clockwise
    _, odo = ch["MBOT_ODOMETRY"][1]
    assert (odo.x, odo.y, odo.theta) == pytest.approx((1.5, 2.0, 0.6), abs=1e-6)
    assert result.log.skipped == {"PARAM": 1}


def test_no_return_and_nan_ranges_become_zero_and_are_counted(tmp_path):
    ranges = [1.0] * 180
    ranges[3] = 81.83
    ranges[7] = float("nan")
    src = _write(tmp_path / "in.clf", [_flaser(T, ranges=["nan" if isinstance(v, float) and math.isnan(v) else v
                                                           for v in ranges])])
    result = convert_carmen(src, tmp_path / "out.log")
    scan = _channels(tmp_path / "out.log")["LIDAR"][0][1]
    assert scan.ranges[3] == 0.0 and scan.ranges[7] == 0.0 and scan.ranges[0] == pytest.approx(1.0)
    assert result.log.lasers[0].nonfinite == 1 and result.log.lasers[0].no_return == 1
    assert "non-finite" in result.describe()


def test_robotlaser_carries_the_mounting_offset_odom_and_truepos(tmp_path):
    robot = (1.0, 1.0, math.pi / 2)
    laser = (1.0, 1.1, math.pi / 2)  # 0.1 m ahead of the robot, which faces +y
    lines = [
        f"ODOM 1.0 1.0 1.5708 0.1 0.0 0.0 {T - 0.05:.6f} nohost {T - 0.05:.6f}",
        _robotlaser(T, laser, robot),
        f"ODOM 1.0 1.1 1.5708 0.1 0.0 0.0 {T + 0.05:.6f} nohost {T + 0.05:.6f}",
        f"TRUEPOS 5 6 0.1 1 1 1.5708 {T:.6f} nohost {T:.6f}",
        f"RAWLASER1 0 -1.5708 3.14159 0.0349 50.0 0.01 0 3 1 2 3 0 {T + 0.1:.6f} nohost {T + 0.1:.6f}",
    ]
    result = convert_carmen(_write(tmp_path / "in.clf", lines), tmp_path / "out.log")
    assert (result.sensor.x, result.sensor.y, result.sensor.yaw) == pytest.approx((0.1, 0.0, 0.0), abs=1e-9)
    assert result.sensor.max_range == 50.0 and result.sensor.beams == 90
    assert result.odometry_source == "ODOM lines" and result.odometry == 2 and result.truth == 1
    ch = _channels(tmp_path / "out.log")
    assert len(ch["LIDAR"]) == 2 and len(ch["TRUE_POSE"]) == 1
    assert ch["LIDAR"][1][1].num_ranges == 3
    assert ch["LIDAR"][0][1].thetas[1] - ch["LIDAR"][0][1].thetas[0] == pytest.approx(0.0349, abs=1e-6)
    stamps = [s for c in ch.values() for s, _ in c]
    assert sorted(stamps) == [ev.timestamp for ev in read_events(tmp_path / "out.log")]  # in time order


def test_bad_lines_are_named_and_dropped(tmp_path):
    lines = [_flaser(T), "FLASER 180 1.0 2.0", "ODOM 1 2", _flaser(T + 1)]
    log = read_carmen(_write(tmp_path / "in.clf", lines))
    assert len(log.lasers) == 2 and log.bad_lines == 2
    assert log.problems[0].startswith("line 2: FLASER ranges: needs 182 fields")
    assert log.problems[1].startswith("line 3: ODOM")


def test_cli_convert_writes_log_and_sensor_description(tmp_path, capsys):
    src = _write(tmp_path / "in.clf", [_flaser(T), "FLASER 3 1 2", _flaser(T + 1)])
    assert main(["convert", "carmen", str(src), str(tmp_path / "out.log"), "--laser-offset", "0.095", "0", "0"]) == 0
    out = capsys.readouterr().out
    assert "line 2: FLASER" in out and "1 unreadable lines dropped" in out
    sensor = read_sidecar(tmp_path / "out.log")
    assert sensor.x == pytest.approx(0.095) and sensor.beams == 180
    assert main(["convert", "carmen", str(src), str(tmp_path / "out.log")]) == 2  # exists, no --force


@pytest.mark.parametrize("lines, message", [
    ([], "no laser scan"),
    (["ODOM 1 2 0 0 0 0 1.0 h 1.0", "FLASER 5 1 2"], "no laser scan"),
    (["RAWLASER1 0 -1.5708 3.14159 0.0349 50.0 0.01 0 3 1 2 3 0 1.0 h 1.0"], "no odometry"),
])
def test_unusable_logs_exit_2_with_a_reason(tmp_path, capsys, lines, message):
    src = _write(tmp_path / "in.clf", lines)
    with pytest.raises(CarmenError, match=message):
        convert_carmen(src, tmp_path / "out.log")
    assert main(["convert", "carmen", str(src), str(tmp_path / "o2.log")]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "o2.log").exists()


def test_garbage_bytes_exit_2(tmp_path, capsys):
    src = tmp_path / "junk.clf"
    src.write_bytes(np.random.default_rng(0).integers(0, 256, 4000, dtype=np.uint8).tobytes())
    assert main(["convert", "carmen", str(src), str(tmp_path / "o.log")]) == 2
    assert "no laser scan" in capsys.readouterr().err


def test_intel_log_converts():
    src = shared_path("data", "carmen", "intel_raw_odometry.clf")
    if not src.is_file():
        pytest.skip("shared Intel dataset absent")
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        result = convert_carmen(src, Path(d) / "intel.log")
        assert result.scans == 910 and result.odometry == 910 and result.log.bad_lines == 0
        assert result.sensor.beams == 180 and result.sensor.max_range == pytest.approx(81.83)
        assert 2650 < result.seconds < 2652
