"""OdometryInput on its own: checks, re-basing across jumps and announced resets, the raw/continuous round trip."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest

from botlab.slam.odometry_input import OdometryInput

KEYS = ("odometry_received", "odometry_duplicates", "odometry_out_of_order", "odometry_invalid", "odometry_jumps",
        "odometry_resets_received", "odometry_resets_invalid", "resets_invalid")
GAP_US = 20_000


def make_input(**kw):
    stats = {k: 0 for k in KEYS}
    args = dict(jump_speed=2.0, jump_turn_rate=10.0, reset_window_us=1_000_000, buffer_samples=1000)
    args.update(kw)
    return OdometryInput(stats, **args), stats


def msg(utime, x, y, theta):
    return SimpleNamespace(utime=utime, x=x, y=y, theta=theta)


def drive(odo, t0, n, start_x, speed=0.2, y=0.0):
    """n samples along x at `speed` m/s from start_x, GAP_US apart; returns the next utime."""
    for i in range(n):
        odo.receive(msg(t0 + i * GAP_US, start_x + speed * i * GAP_US / 1e6, y, 0.0))
    return t0 + n * GAP_US


def test_drops_duplicates_out_of_order_and_garbage():
    odo, stats = make_input()
    assert odo.receive(msg(100, 0.0, 0.0, 0.0)).stored
    assert odo.receive(msg(100, 0.0, 0.0, 0.0)) is None
    assert odo.receive(msg(50, 0.0, 0.0, 0.0)) is None
    assert odo.receive(msg(200, math.nan, 0.0, 0.0)) is None
    assert odo.receive(SimpleNamespace(utime=300)) is None
    assert odo.receive(msg("x", 0.0, 0.0, 0.0)) is None
    assert stats["odometry_received"] == 6
    assert (stats["odometry_duplicates"], stats["odometry_out_of_order"], stats["odometry_invalid"]) == (1, 1, 3)
    assert len(odo.poses) == 1


def test_ordinary_driving_passes_through_unchanged():
    odo, stats = make_input()
    drive(odo, 0, 50, 1.0)
    assert stats["odometry_jumps"] == 0 and odo.offset is None
    assert odo.poses.last_pose() == pytest.approx((1.0 + 0.2 * 49 * 0.02, 0.0, 0.0))
    assert odo.typical_gap_s() == pytest.approx(GAP_US / 1e6)


def test_a_jump_is_read_as_no_motion_and_round_trips_to_raw():
    odo, stats = make_input()
    t = drive(odo, 0, 20, 0.0)
    held = odo.poses.last_pose()
    sample = odo.receive(msg(t, 7.0, -4.0, 1.0))  # a board restart somewhere else
    assert stats["odometry_jumps"] == 1
    assert sample.pose == pytest.approx(tuple(held))  # no motion across the jump
    nxt = odo.receive(msg(t + GAP_US, 7.0 + 0.004 * math.cos(1.0), -4.0 + 0.004 * math.sin(1.0), 1.0))
    step = math.hypot(nxt.pose[0] - held[0], nxt.pose[1] - held[1])
    assert step == pytest.approx(0.004, abs=1e-9)  # later motion continues from the held pose
    assert odo.raw(nxt.pose) == pytest.approx(nxt.raw)


def test_a_slow_sample_after_a_long_gap_is_not_a_jump():
    odo, stats = make_input()
    t = drive(odo, 0, 10, 0.0)
    odo.receive(msg(t + 2_000_000, 0.5, 0.0, 0.0))  # 2 s later, 0.32 m on: within 2 m/s
    assert stats["odometry_jumps"] == 0


def test_an_announced_reset_is_taken_up_once_however_small():
    odo, stats = make_input()
    t = drive(odo, 0, 10, 0.0)
    held = odo.poses.last_pose()
    odo.announce_reset(msg(0, 0.0, 0.0, 0.0))
    assert stats["odometry_resets_received"] == 1 and odo.pending_reset is not None
    sample = odo.receive(msg(t, 0.001, 0.0, 0.0))  # near the reset pose, not the previous sample
    assert stats["odometry_jumps"] == 1 and odo.pending_reset is None
    assert sample.pose == pytest.approx(tuple(held))


def test_a_stale_announced_reset_expires_and_bad_resets_are_counted():
    odo, stats = make_input(reset_window_us=100_000)
    t = drive(odo, 0, 5, 0.0)
    odo.announce_reset(msg(0, 9.0, 9.0, 0.0))
    drive(odo, t, 10, 0.08)
    assert odo.pending_reset is None and stats["odometry_jumps"] == 0
    odo.announce_reset(SimpleNamespace(x=1.0))
    odo.announce_reset(msg(0, math.inf, 0.0, 0.0))
    # both bad odometry resets count as bad odometry resets (a non-finite pose once went to the system resets' count)
    assert stats["odometry_resets_invalid"] == 2 and stats["resets_invalid"] == 0
    assert stats["odometry_resets_received"] == 3
