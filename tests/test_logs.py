"""botlab.logs: reading, writing, typed iteration, and honest errors on broken logs."""

from __future__ import annotations

import os
import shutil
import struct
import subprocess
from pathlib import Path

import lcm
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from botlab.logs import LogEvent, LogFormatError, LogWriter, iter_messages, log_channels, read_events
from botlab.logs.reader import HEADER_SIZE, SYNC_WORD
from botlab.msgs.mbot_lcm_msgs.pose2D_t import pose2D_t
from botlab.msgs.mbot_lcm_msgs.twist2D_t import twist2D_t


def _pose(utime: int, x: float) -> pose2D_t:
    msg = pose2D_t()
    msg.utime, msg.x, msg.y, msg.theta = utime, x, -x, 0.5
    return msg


def _write_small_log(path: Path, n: int = 12) -> list[tuple[str, int, bytes]]:
    """A log of n events on two channels; returns what was written."""
    written = []
    with LogWriter(path) as log:
        for i in range(n):
            if i % 3 == 0:
                msg = twist2D_t()
                msg.utime, msg.vx, msg.wz = 1000 * i, 0.1 * i, -0.2
                channel = "MBOT_VEL_CMD"
            else:
                msg, channel = _pose(1000 * i, 0.25 * i), "MBOT_ODOMETRY"
            log.write(channel, 1_700_000_000_000_000 + 1000 * i, msg)
            written.append((channel, 1_700_000_000_000_000 + 1000 * i, msg.encode()))
    return written


def _reference_reader(data: bytes) -> tuple[list[LogEvent], int]:
    """Obviously-correct reader: (good events, offset where the bytes stop parsing)."""
    events, pos = [], 0
    while pos + HEADER_SIZE <= len(data):
        sync, num, ts, clen, dlen = struct.unpack(">Iqqii", data[pos : pos + HEADER_SIZE])
        if sync != SYNC_WORD or clen <= 0 or dlen < 0 or pos + HEADER_SIZE + clen + dlen > len(data):
            break
        body = data[pos + HEADER_SIZE :]
        events.append(LogEvent(num, ts, body[:clen].decode(), body[clen : clen + dlen]))
        pos += HEADER_SIZE + clen + dlen
    return events, pos


def test_write_then_read_back(tmp_path: Path) -> None:
    path = tmp_path / "small.log"
    written = _write_small_log(path)
    events = list(read_events(path))
    assert [(e.channel, e.timestamp, e.data) for e in events] == written
    assert [e.eventnum for e in events] == list(range(len(written)))
    assert log_channels(path) == {"MBOT_VEL_CMD", "MBOT_ODOMETRY"}


def test_lcm_eventlog_reads_what_we_write(tmp_path: Path) -> None:
    path = tmp_path / "small.log"
    written = _write_small_log(path)
    got = [(e.channel, e.timestamp, bytes(e.data)) for e in lcm.EventLog(str(path), "r")]
    assert got == written


def test_we_read_what_lcm_eventlog_writes(tmp_path: Path) -> None:
    path = tmp_path / "lcm.log"
    log = lcm.EventLog(str(path), "w", overwrite=True)
    for i in range(5):
        log.write_event(1000 + i, "CH", bytes(range(i * 10)))
    log.close()
    events = list(read_events(path))
    assert [(e.timestamp, e.channel, e.data) for e in events] == [(1000 + i, "CH", bytes(range(i * 10))) for i in range(5)]


def test_lcm_logplayer_plays_our_log(tmp_path: Path) -> None:
    """lcm-logplayer from the lcm wheel replays our file into LCM's file:// provider."""
    player = shutil.which("lcm-logplayer") or os.path.join(os.path.dirname(os.sys.executable), "lcm-logplayer")
    if not os.path.exists(player):
        pytest.skip("lcm-logplayer is not installed")
    src, out = tmp_path / "in.log", tmp_path / "out.log"
    written = _write_small_log(src)
    subprocess.run([player, "-s", "1000", "-l", f"file://{out}?mode=w", str(src)], check=True, timeout=30,
                   capture_output=True)
    played = [(e.channel, e.data) for e in read_events(out)]
    assert played == [(c, d) for c, _, d in written]


def test_iter_messages_decodes_and_counts_unknown(tmp_path: Path) -> None:
    path = tmp_path / "mixed.log"
    with LogWriter(path) as log:
        log.write("MBOT_ODOMETRY", 1, _pose(1, 1.0))
        log.write("LCM_SELF_TEST", 2, b"lcm self test")
        log.write("WEIRD", 3, b"\x01" * 20)  # unknown fingerprint
        log.write("MBOT_ODOMETRY", 4, _pose(4, 4.0).encode()[:-3])  # known fingerprint, short body
        log.write("MBOT_ODOMETRY", 5, _pose(5, 5.0))
    it = iter_messages(path)
    got = [(e.channel, m.utime, m.x) for e, m in it]
    assert got == [("MBOT_ODOMETRY", 1, 1.0), ("MBOT_ODOMETRY", 5, 5.0)]
    assert it.unknown == {"WEIRD": 1}
    assert it.undecodable == {"MBOT_ODOMETRY": 1}
    assert it.internal == {"LCM_SELF_TEST": 1}
    assert it.skipped == 2
    only = iter_messages(path, channels=["WEIRD"])
    assert list(only) == [] and only.unknown == {"WEIRD": 1}


def test_empty_file_is_an_empty_log(tmp_path: Path) -> None:
    path = tmp_path / "empty.log"
    path.write_bytes(b"")
    assert list(read_events(path)) == []


def test_missing_file_is_a_user_error(tmp_path: Path) -> None:
    from botlab.errors import BotlabError

    with pytest.raises(BotlabError, match="no such log file"):
        list(read_events(tmp_path / "nope.log"))


def _read_until_error(path: Path) -> tuple[list[LogEvent], LogFormatError | None]:
    events: list[LogEvent] = []
    try:
        for event in read_events(path):
            events.append(event)
    except LogFormatError as exc:
        return events, exc
    return events, None


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(cut=st.integers(min_value=0, max_value=10_000))
def test_log_cut_at_any_byte(tmp_path: Path, cut: int) -> None:
    full = tmp_path / "full.log"
    if not full.exists():
        _write_small_log(full)
    data = full.read_bytes()
    cut %= len(data) + 1
    path = tmp_path / "cut.log"
    path.write_bytes(data[:cut])
    events, error = _read_until_error(path)
    expected, good_end = _reference_reader(data[:cut])
    assert events == expected
    if good_end == cut:  # cut exactly on an event boundary: a shorter, valid log
        assert error is None
    else:
        assert error is not None
        assert error.events_read == len(expected)
        assert error.offset == good_end
        assert "truncated" in str(error) and f"byte {good_end}" in str(error)


def test_bad_sync_word_in_the_middle(tmp_path: Path) -> None:
    path = tmp_path / "bad.log"
    _write_small_log(path, n=6)
    data = bytearray(path.read_bytes())
    events, _ = _reference_reader(bytes(data))
    third = sum(HEADER_SIZE + len(e.channel) + len(e.data) for e in events[:3])
    data[third] ^= 0xFF
    path.write_bytes(bytes(data))
    got, error = _read_until_error(path)
    assert got == events[:3]
    assert error is not None and error.events_read == 3 and error.offset == third
    assert "sync word" in str(error)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.binary(min_size=1, max_size=4096))
def test_random_bytes_raise_log_format_error(tmp_path: Path, data: bytes) -> None:
    path = tmp_path / "random.log"
    path.write_bytes(data)
    events, error = _read_until_error(path)
    expected, good_end = _reference_reader(data)
    assert events == expected
    assert (error is None) == (good_end == len(data))


def test_flatten_columns_for_nested_fixed_and_variable_fields() -> None:
    import json

    from botlab.logs.flatten import flatten
    from botlab.msgs.mbot_lcm_msgs.mbot_imu_t import mbot_imu_t
    from botlab.msgs.mbot_lcm_msgs.mbot_slam_reset_t import mbot_slam_reset_t
    from botlab.msgs.mbot_lcm_msgs.particle_t import particle_t
    from botlab.msgs.mbot_lcm_msgs.particles_t import particles_t

    imu = mbot_imu_t()
    imu.utime, imu.gyro, imu.angles_quat = 7, [0.1, 0.2, 0.3], [1.0, 0.0, 0.0, 0.0]
    cols = flatten(mbot_imu_t.decode(imu.encode()))
    assert list(cols)[:4] == ["utime", "gyro[0]", "gyro[1]", "gyro[2]"]
    assert cols["gyro[1]"] == 0.2  # float32 printed without float64 noise (0.200000003)
    assert cols["angles_quat[0]"] == 1.0 and "angles_quat[3]" in cols and cols["temp"] == 0.0

    reset = mbot_slam_reset_t()
    reset.utime, reset.slam_mode, reset.slam_map_location, reset.retain_pose = 1, 3, "maps/a,b.map", True
    assert flatten(reset) == {"utime": 1, "slam_mode": 3, "slam_map_location": "maps/a,b.map", "retain_pose": 1}

    cloud = particles_t()
    cloud.utime, cloud.num_particles = 5, 2
    for i in range(2):
        p = particle_t()
        p.pose = _pose(i, float(i))
        p.parent_pose = _pose(i, 0.0)
        p.weight = 0.5
        cloud.particles.append(p)
    cols = flatten(particles_t.decode(cloud.encode()))
    assert list(cols) == ["utime", "num_particles", "particles"]
    particles = json.loads(cols["particles"])
    assert particles[1]["pose"]["x"] == 1.0 and particles[1]["pose"]["y"] == -1.0 and particles[0]["weight"] == 0.5
