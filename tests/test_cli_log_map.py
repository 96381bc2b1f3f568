"""`botlab log` and `botlab map`: inventories, CSV export, conversions, and exit 2 with a clear
message (never a traceback) on a truncated log, random bytes, or a malformed map."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from botlab.cli import main
from botlab.logs import LogWriter
from botlab.maps import OccupancyGrid, read_map, write_map
from botlab.msgs.mbot_lcm_msgs.lidar_t import lidar_t
from botlab.msgs.mbot_lcm_msgs.mbot_encoders_t import mbot_encoders_t
from botlab.msgs.mbot_lcm_msgs.pose2D_t import pose2D_t
from conftest import REPO, shared_path

T0 = 1_700_000_000_000_000


def _write_log(path: Path, seconds: float = 2.0) -> None:
    """50 Hz odometry, 25 Hz encoders, 5 Hz lidar, one self-test event: an F24 log of our own."""
    with LogWriter(path) as log:
        log.write("LCM_SELF_TEST", T0, b"lcm self test")
        for i in range(int(seconds * 50)):
            t = T0 + i * 20_000
            pose = pose2D_t()
            pose.utime, pose.x, pose.y, pose.theta = t, 0.01 * i, 0.0, 0.5
            log.write("MBOT_ODOMETRY", t, pose)
            if i % 2 == 0:
                enc = mbot_encoders_t()
                enc.utime, enc.ticks, enc.delta_ticks, enc.delta_time = t, [i, -i, 0], [1, -1, 0], 20_000
                log.write("MBOT_ENCODERS", t, enc)
            if i % 10 == 0:
                scan = lidar_t()
                scan.utime, scan.num_ranges = t, 4
                scan.ranges, scan.thetas = [1.0, 2.0, 3.0, 4.5], [0.0, 1.5, 3.0, 4.5]
                scan.times, scan.intensities = [t] * 4, [0.0] * 4
                log.write("LIDAR", t, scan)


@pytest.fixture
def small_log(tmp_path: Path) -> Path:
    path = tmp_path / "small.log"
    _write_log(path)
    return path


def _no_traceback(text: str) -> None:
    assert "Traceback" not in text and 'File "' not in text


def test_log_info_lists_every_channel(small_log: Path, capsys) -> None:
    assert main(["log", "info", str(small_log)]) == 0
    out, err = capsys.readouterr()
    lines = {line.split()[0]: line.split() for line in out.splitlines() if line.strip()}
    assert lines["MBOT_ODOMETRY"][1:4] == ["pose2D_t", "100", "50.0"]
    assert lines["MBOT_ENCODERS"][1:4] == ["mbot_encoders_t", "50", "25.0"]
    assert lines["LIDAR"][1:4] == ["lidar_t", "10", "5.0"]
    assert lines["LCM_SELF_TEST"][1] == "lcm-internal"
    assert "F24" in lines["profile"]
    assert "duration  1.98 s" in out


def test_log_info_json(small_log: Path, capsys) -> None:
    assert main(["log", "info", "--json", str(small_log)]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["channels"]["MBOT_ODOMETRY"]["count"] == 100
    assert info["channels"]["MBOT_ODOMETRY"]["role"] == "odometry"
    assert info["channels"]["LIDAR"]["mean_bytes"] == 8 + 8 + 4 + 4 * 4 + 4 * 4 + 4 * 8 + 4 * 4
    assert info["error"] is None


def test_log_info_counts_undecodable_events(tmp_path: Path, capsys) -> None:
    path = tmp_path / "bad_bodies.log"
    with LogWriter(path) as log:
        good = pose2D_t()
        log.write("MBOT_ODOMETRY", T0, good)
        log.write("MBOT_ODOMETRY", T0 + 1000, good.encode()[:12])  # known fingerprint, cut body
        log.write("MYSTERY", T0 + 2000, b"\xAB" * 16)
    assert main(["log", "info", "--json", str(path)]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["channels"]["MBOT_ODOMETRY"]["undecodable"] == 1
    assert info["channels"]["MYSTERY"]["unknown"] == 1
    assert info["channels"]["MYSTERY"]["type"].startswith("unknown abab")


def test_log_info_on_the_shared_sweep_log(capsys) -> None:
    path = shared_path("data", "botlab_logs", "sweep_drive_square_10mx10m_5cm.log")
    assert main(["log", "info", str(path)]) == 0
    out = capsys.readouterr().out
    rows = {line.split()[0]: line.split() for line in out.splitlines() if line.strip()}
    expected = {"TRUE_POSE": ("pose2D_t", 2428), "LIDAR": ("lidar_t", 125), "ODOMETRY": ("pose2D_t", 1240),
                "MBOT_ENCODERS": ("mbot_encoder_t", 620), "MBOT_IMU": ("mbot_classic.mbot_imu_t", 620),
                "MBOT_MOTOR_COMMAND": ("mbot_motor_command_t", 1383), "MBOT_TIMESYNC": ("timestamp_t", 25),
                "SLAM_POSE": ("pose2D_t", 118), "SLAM_PARTICLES": ("particles_t", 117),
                "SLAM_MAP": ("occupancy_grid_t", 24), "CONTROLLER_PATH": ("path2D_t", 1),
                "PATH_RECIEVED": ("mbot_message_received_t", 1), "LCM_SELF_TEST": ("lcm-internal", 1)}
    for channel, (type_name, count) in expected.items():
        assert rows[channel][1:3] == [type_name, str(count)], channel
        assert rows[channel][5] == "0", f"{channel} has undecodable events"
    assert "W20" in rows["profile"]


def test_log_export_csv(small_log: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "enc.csv"
    assert main(["log", "export", str(small_log), "--channel", "MBOT_ENCODERS", "-o", str(out)]) == 0
    rows = list(csv.DictReader(out.open()))
    assert len(rows) == 50
    assert list(rows[0])[:4] == ["eventnum", "timestamp", "utime", "ticks[0]"]
    assert rows[1]["ticks[0]"] == "2" and rows[1]["ticks[1]"] == "-2" and rows[1]["delta_time"] == "20000"
    assert int(rows[1]["timestamp"]) == T0 + 40_000
    assert "50 row(s)" in capsys.readouterr().err
    assert main(["log", "export", str(small_log), "-c", "LIDAR", "-o", str(out)]) == 0
    rows = list(csv.DictReader(out.open()))
    assert len(rows) == 10 and json.loads(rows[0]["ranges"]) == [1.0, 2.0, 3.0, 4.5]
    assert rows[0]["num_ranges"] == "4"


def test_log_export_unknown_channel(small_log: Path, capsys) -> None:
    assert main(["log", "export", str(small_log), "-c", "NOPE"]) == 2
    err = capsys.readouterr().err
    assert "no channel 'NOPE'" in err and "MBOT_ODOMETRY" in err


def test_truncated_log_reports_and_exits_2(small_log: Path, tmp_path: Path, capsys) -> None:
    data = small_log.read_bytes()
    cut = tmp_path / "cut.log"
    cut.write_bytes(data[: len(data) * 2 // 3 + 5])
    assert main(["log", "info", str(cut)]) == 2
    out, err = capsys.readouterr()
    assert "MBOT_ODOMETRY" in out  # what was read is still listed
    assert "truncated" in err and "at byte" in err and "good event(s) were read" in err
    _no_traceback(out + err)
    csv_path = tmp_path / "partial.csv"
    assert main(["log", "export", str(cut), "-c", "MBOT_ODOMETRY", "-o", str(csv_path)]) == 2
    err = capsys.readouterr().err
    assert "truncated" in err
    assert 30 < len(list(csv.DictReader(csv_path.open()))) < 100  # rows before the break are kept


def test_random_bytes_log_exits_2(tmp_path: Path, capsys) -> None:
    path = tmp_path / "random.log"
    path.write_bytes(np.random.default_rng(7).integers(0, 256, 4000, dtype=np.uint8).tobytes())
    assert main(["log", "info", str(path)]) == 2
    out, err = capsys.readouterr()
    assert "bad sync word" in err and "at byte 0" in err and "0 good event(s)" in err
    _no_traceback(out + err)
    assert main(["log", "info", str(tmp_path / "absent.log")]) == 2
    assert "no such log file" in capsys.readouterr().err


def test_map_info_and_convert(tmp_path: Path, capsys) -> None:
    cells = np.zeros((4, 6), np.int8)
    cells[0, :] = 100
    cells[1:, 1:5] = -90
    src = tmp_path / "g.map"
    write_map(OccupancyGrid(cells, -0.15, -0.1, 0.05), src)
    assert main(["map", "info", str(src)]) == 0
    out = capsys.readouterr().out
    assert "6 x 4 cells" in out and "0.05 m/cell" in out and "(-0.15, -0.1)" in out
    assert [line.split()[1] for line in out.splitlines() if line.split()[0] in ("occupied", "free", "unknown")] \
        == ["6", "12", "6"]
    for ext in ("png", "pgm", "yaml"):
        out_path = tmp_path / f"out.{ext}"
        assert main(["map", "convert", str(src), str(out_path)]) == 0
        back = tmp_path / f"back_{ext}.map"
        assert main(["map", "convert", str(out_path), str(back)]) == 0
        assert np.array_equal(read_map(back).cells, cells), ext
    assert (tmp_path / "out.yaml").exists() and (tmp_path / "out.pgm").exists()
    assert read_map(tmp_path / "back_pgm.map").origin_x == -0.15  # geometry travels in the YAML
    capsys.readouterr()


def test_map_convert_on_the_shared_sweep_map(tmp_path: Path, capsys) -> None:
    src = shared_path("data", "botlab_logs", "sweep_drive_square_10mx10m_5cm.map")
    assert main(["map", "convert", str(src), str(tmp_path / "sweep.pgm")]) == 0
    assert main(["map", "convert", str(tmp_path / "sweep.pgm"), str(tmp_path / "sweep.map")]) == 0
    assert (tmp_path / "sweep.map").read_bytes() == src.read_bytes()
    capsys.readouterr()


def test_short_row_map_exits_2(tmp_path: Path, capsys) -> None:
    path = tmp_path / "short.map"
    path.write_text("0 0 4 3 0.05\n0 0 0 0 \n0 0 0 \n0 0 0 0 \n")
    assert main(["map", "info", str(path)]) == 2
    err = capsys.readouterr().err
    assert "line 3" in err and "short row" in err and "width 4" in err
    assert main(["map", "convert", str(path), str(tmp_path / "x.png")]) == 2
    _no_traceback(capsys.readouterr().err)
    assert not (tmp_path / "x.png").exists()
    assert main(["map", "convert", str(path), str(tmp_path / "x.txt")]) == 2
    assert "unknown output map type" in capsys.readouterr().err


def test_errors_through_a_real_process(small_log: Path, tmp_path: Path) -> None:
    """The installed entry point: exit 2, one clear line on stderr, no traceback."""
    cut = tmp_path / "cut.log"
    cut.write_bytes(small_log.read_bytes()[:1234])
    bad_map = tmp_path / "short.map"
    bad_map.write_text("0 0 2 2 0.05\n1 1\n1\n")
    random_log = tmp_path / "random.log"
    random_log.write_bytes(bytes(range(256)) * 4)
    for argv, words in ([["log", "info", str(cut)], "truncated"],
                        [["log", "info", str(random_log)], "bad sync word"],
                        [["map", "info", str(bad_map)], "line 3: short row"]):
        proc = subprocess.run([sys.executable, "-m", "botlab", *argv], capture_output=True, text=True,
                              cwd=REPO, timeout=60)
        assert proc.returncode == 2, (argv, proc.stderr)
        assert words in proc.stderr
        _no_traceback(proc.stdout + proc.stderr)


def _boundaries(data: bytes) -> set[int]:
    import struct

    ends, pos = {0}, 0
    while pos < len(data):
        _, _, _, clen, dlen = struct.unpack(">Iqqii", data[pos:pos + 28])
        pos += 28 + clen + dlen
        ends.add(pos)
    return ends


_CUT_SOURCE: dict[str, bytes] = {}


def _cut_source() -> bytes:
    if "log" not in _CUT_SOURCE:
        import tempfile

        with tempfile.TemporaryDirectory() as tmp:
            _write_log(Path(tmp) / "s.log", seconds=0.2)
            _CUT_SOURCE["log"] = (Path(tmp) / "s.log").read_bytes()
    return _CUT_SOURCE["log"]


from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


@settings(max_examples=40, deadline=None)
@given(fraction=st.floats(0, 1))
def test_log_info_on_a_log_cut_at_any_byte(fraction: float) -> None:
    import contextlib
    import io
    import tempfile

    data = _cut_source()
    cut = int(fraction * len(data))
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "cut.log"
        path.write_bytes(data[:cut])
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(["log", "info", str(path)])
    _no_traceback(out.getvalue() + err.getvalue())
    if cut in _boundaries(data):
        assert code == 0 and err.getvalue() == ""
    else:
        assert code == 2
        assert "at byte" in err.getvalue() and "good event(s) were read before it" in err.getvalue()
