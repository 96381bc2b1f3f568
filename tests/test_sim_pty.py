"""The virtual board behind a pty, opened with pyserial; and `botlab sim` as a real process."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
import serial

from botlab.sim.board import VirtualBoard
from botlab.sim.pty_board import PtyBoard
from botlab.sim.world import load_world
from firmware_bridge import payloads, topics
from firmware_bridge.framing import FrameDecoder, encode_frame

REPO = Path(__file__).resolve().parents[1]


def read_frames(port, decoder, want, timeout=5.0, pump=None):
    frames = []
    deadline = time.monotonic() + timeout
    while len(frames) < want and time.monotonic() < deadline:
        if pump:
            pump()
        data = port.read(port.in_waiting or 1)
        frames += decoder.feed(data)
    return frames


def test_pty_board_readable_with_pyserial(tmp_path):
    board = VirtualBoard(load_world("empty"), seed=0)
    link = str(tmp_path / "mbot_sim")
    pty = PtyBoard(board, link=link)
    try:
        with serial.Serial(link, 115200, timeout=0.05) as port:
            # binary bytes that a cooked tty would mangle (CR, ^C, ^D, 0x7f) must pass unchanged
            port.write(encode_frame(topics.MBOT_TIMESYNC, payloads.timesync(0x0D03047F)))
            port.write(encode_frame(topics.MBOT_MOTOR_PWM_CMD, payloads.motor_pwm(0, 0.4, 0.4)))
            port.flush()
            deadline = time.monotonic() + 2
            while board.counters.pwm_commands == 0 and time.monotonic() < deadline:
                pty.pump_in()
            assert board.counters.timesyncs == 1 and board.counters.pwm_commands == 1
            assert board.decoder.counters.bytes_skipped == 0
            board.step_to(500_000)
            pty.pump_out()
            decoder = FrameDecoder()
            frames = read_frames(port, decoder, 50)
            assert len(frames) == 50 and decoder.counters.bytes_skipped == 0
            enc = [payloads.unpack(f.topic, f.payload) for f in frames if f.topic == topics.MBOT_ENCODERS]
            assert len(enc) == 25 and enc[-1].ticks[0] > enc[0].ticks[0] > 0
    finally:
        pty.close()
    assert not os.path.lexists(link)


def test_pty_drops_output_nobody_reads():
    board = VirtualBoard(load_world("empty"))
    pty = PtyBoard(board)
    try:
        for k in range(1, 200):
            board.step_to(k * 100_000)
            pty.pump_out()
        assert pty.bytes_dropped > 0  # never blocks the simulation
    finally:
        pty.close()


@pytest.mark.slow
def test_botlab_sim_process_serves_a_pty():
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([sys.executable, "-m", "botlab", "sim", "--world", "maze", "--lcm-url", "memq://",
                             "--duration", "30", "--status", "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=REPO)
    try:
        line = proc.stdout.readline()
        assert line.startswith("pty: /dev/"), line + proc.stderr.read()
        path = line.split(":", 1)[1].strip()
        with serial.Serial(path, 115200, timeout=0.1) as port:
            port.write(encode_frame(topics.MBOT_TIMESYNC, payloads.timesync(0)))
            port.write(encode_frame(topics.MBOT_MOTOR_PWM_CMD, payloads.motor_pwm(0, 0.5, 0.5)))
            decoder = FrameDecoder()
            frames = read_frames(port, decoder, 60, timeout=10)
            enc = [payloads.unpack(f.topic, f.payload) for f in frames if f.topic == topics.MBOT_ENCODERS]
            assert len(enc) >= 20
            assert enc[-1].ticks[0] > 0 and enc[-1].utime > enc[0].utime
    finally:
        proc.terminate()
        proc.wait(timeout=10)
    assert proc.returncode == 0


def test_botlab_sim_writes_a_log_in_simulated_time(tmp_path, capsys):
    from botlab.cli import main
    from botlab.logs import iter_messages

    log = tmp_path / "sim.log"
    rc = main(["sim", "--world", "arena", "--speed", "0", "--duration", "2", "--lcm-url", "memq://",
               "--log", str(log), "--status", "0"])
    assert rc == 0
    assert capsys.readouterr().out.startswith("pty: /dev/")
    events = list(iter_messages(log))
    counts = {}
    for event, _msg in events:
        counts[event.channel] = counts.get(event.channel, 0) + 1
    assert counts == {"TRUE_POSE": 101, "LIDAR": 16}
    stamps = [event.timestamp for event, _ in events]
    true_pose = [(event.timestamp, msg.utime) for event, msg in events if event.channel == "TRUE_POSE"]
    # simulated time, started at the wall clock: 2 s of it, however fast it ran
    assert stamps == sorted(stamps) and 1_990_000 <= stamps[-1] - stamps[0] <= 2_000_000
    assert abs(stamps[0] - time.time() * 1e6) < 60e6
    assert all(stamp == utime for stamp, utime in true_pose)


def test_botlab_sim_bad_world_is_a_user_error(capsys):
    from botlab.cli import main

    assert main(["sim", "--world", "nowhere", "--lcm-url", "memq://"]) == 2
    assert "known worlds" in capsys.readouterr().err


def test_pty_survives_client_reconnect():
    board = VirtualBoard(load_world("empty"))
    pty = PtyBoard(board)
    try:
        for attempt in range(2):
            with serial.Serial(pty.path, 115200, timeout=0.05) as port:
                port.reset_input_buffer()
                port.write(encode_frame(topics.MBOT_TIMESYNC, payloads.timesync(attempt)))
                port.flush()
                deadline = time.monotonic() + 2
                while board.counters.timesyncs <= attempt and time.monotonic() < deadline:
                    pty.pump_in()
                assert board.counters.timesyncs == attempt + 1
                board.step_to(board.utime + 100_000)
                pty.pump_out()
                frames = read_frames(port, FrameDecoder(), 10)
                assert len(frames) == 10
    finally:
        pty.close()
