"""The virtual board: framing round trip through firmware_bridge's decoder, rates, watchdog, port behaviour."""

from __future__ import annotations

import math

import numpy as np
import pytest
import serial

from botlab.sim.board import BoardParams, VirtualBoard
from botlab.sim.physics import TICKS_PER_REV
from botlab.sim.world import load_world
from firmware_bridge import payloads, topics
from firmware_bridge.framing import FrameDecoder, encode_frame


def sync(board, utime=0):
    board.write(encode_frame(topics.MBOT_TIMESYNC, payloads.timesync(utime)))


def pwm(board, left, right):
    board.write(encode_frame(topics.MBOT_MOTOR_PWM_CMD, payloads.motor_pwm(board.utime, left, right)))


def approx(*values):
    return pytest.approx(values, abs=1e-6)  # duties travel as float32


def decode_all(board, decoder=None):
    decoder = decoder or FrameDecoder()
    frames = decoder.feed(board.read(board.in_waiting))
    return [(f.topic, payloads.unpack(f.topic, f.payload)) for f in frames], decoder


@pytest.fixture
def board():
    return VirtualBoard(load_world("arena"), seed=3)


def test_frames_round_trip_at_board_rate(board):
    sync(board)
    pwm(board, 0.4, 0.4)
    board.step_to(1_000_000)
    msgs, decoder = decode_all(board)
    c = decoder.counters
    assert c.frames == len(msgs) == 100 and c.bytes_skipped == 0 and c.bad_payload_checksum == 0
    enc = [m for t, m in msgs if t == topics.MBOT_ENCODERS]
    imu = [m for t, m in msgs if t == topics.MBOT_IMU]
    assert len(enc) == 50 and len(imu) == 50  # 50 Hz each
    assert msgs[0][0] == topics.MBOT_ENCODERS  # encoders first when both are due
    assert [m.utime for m in enc] == list(range(20_000, 1_000_001, 20_000))
    assert all(m.delta_time == 20_000 for m in enc)
    # deltas add up to the counts, counts grow while the motors drive forward
    assert sum(m.delta_ticks[0] for m in enc) == enc[-1].ticks[0] > 0
    assert sum(m.delta_ticks[1] for m in enc) == enc[-1].ticks[1] > 0
    assert enc[-1].ticks[2] == 0
    # the encoder speed at the end is the motors' steady state for duty 0.4
    left_ff, right_ff = board.physics.feedforward()
    speed = enc[-1].delta_ticks[0] * 2 * math.pi / TICKS_PER_REV / 0.02
    assert left_ff.duty(speed) == pytest.approx(0.4, abs=0.01)
    assert board.counters.pwm_commands == 1 and board.counters.timesyncs == 1


def test_imu_gyro_sees_true_rotation(board):
    sync(board)
    pwm(board, -0.3, 0.3)  # turn in place
    board.step_to(600_000)
    msgs, _ = decode_all(board)
    gz = np.array([m.gyro[2] for t, m in msgs if t == topics.MBOT_IMU][-10:])
    assert np.mean(gz) == pytest.approx(board.physics.w + board.params.imu.gyro_bias, abs=0.01)
    assert board.physics.w > 0.5


def test_motors_off_until_timesync_and_watchdog(board):
    pwm(board, 0.5, 0.5)
    board.step_to(200_000)
    assert board.duty == (0.0, 0.0) and not board.motors_enabled  # no timesync yet
    sync(board, board.utime)
    pwm(board, 0.5, 0.5)
    assert board.duty == approx(0.5, 0.5)
    t_sync = board.utime
    board.step_to(t_sync + 1_000_000)  # exactly 1 s: still on
    assert board.duty == approx(0.5, 0.5)
    board.step_to(t_sync + 1_004_000)  # over 1 s without timesync: stopped
    assert board.duty == (0.0, 0.0) and board.counters.watchdog_stops == 1
    sync(board, board.utime)  # a fresh timesync does not resurrect the old command
    assert board.duty == (0.0, 0.0)
    pwm(board, 0.2, -0.2)
    assert board.duty == approx(0.2, -0.2)


def test_timesync_keeps_motors_running(board):
    sync(board)
    pwm(board, 0.3, 0.3)
    for k in range(1, 6):
        board.step_to(k * 900_000)
        sync(board, board.utime)
    assert board.duty == approx(0.3, 0.3) and board.counters.watchdog_stops == 0


def test_garbage_and_unknown_frames_do_not_crash(board):
    rng = np.random.default_rng(0)
    board.write(rng.integers(0, 256, 5000, dtype=np.uint8).tobytes())
    board.write(encode_frame(topics.MBOT_VEL_CMD, bytes(20)))  # valid but not for the board
    sync(board)
    pwm(board, 0.25, 0.25)
    assert board.duty == approx(0.25, 0.25)
    assert board.counters.ignored_frames >= 1


def test_polarity_and_encoder_reset():
    board = VirtualBoard(load_world("arena"), BoardParams(motor_polarity=(1, -1), encoder_polarity=(1, -1)))
    sync(board)
    pwm(board, 0.4, -0.4)  # the right motor is wired backwards: this drives straight
    board.step_to(500_000)
    assert board.duty[0] == pytest.approx(0.4) and board.duty[1] == pytest.approx(0.4)
    msgs, _ = decode_all(board)
    last = [m for t, m in msgs if t == topics.MBOT_ENCODERS][-1]
    assert last.ticks[0] > 0 and last.ticks[1] < 0  # and its encoder counts down
    reset = payloads.encoders(board.utime, (1000, 2000, 0), (0, 0, 0), 0)
    board.write(encode_frame(topics.MBOT_ENCODERS_RESET, reset))
    board.step_to(520_000)
    msgs, _ = decode_all(board)
    enc = [m for t, m in msgs if t == topics.MBOT_ENCODERS][-1]
    assert abs(enc.ticks[0] - 1000) < 200 and abs(enc.ticks[1] - 2000) < 200
    assert enc.ticks[0] - 1000 == enc.delta_ticks[0]


def test_serial_like_interface(board):
    sync(board)
    board.step_to(40_000)
    n = board.in_waiting
    assert n > 0
    first = board.read(3)
    assert first == b"\xff\xfe" + bytes([48])  # an encoder frame: 48-byte payload
    assert board.in_waiting == n - 3
    board.reset_input_buffer()
    assert board.in_waiting == 0 and board.read(10) == b""
    board.close()
    with pytest.raises(serial.SerialException):
        board.read(1)
    with pytest.raises(serial.SerialException):
        board.write(b"x")


def test_unread_output_is_bounded():
    board = VirtualBoard(load_world("empty"), BoardParams(output_buffer_bytes=1000))
    board.step_to(2_000_000)
    assert board.in_waiting == 1000 and board.counters.bytes_dropped > 0
    msgs, decoder = decode_all(board)
    assert len(msgs) >= 5  # what is left still decodes after resynchronising
