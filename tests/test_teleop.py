"""Teleop: key logic and dead-man alone, and `botlab teleop` driven through a pty (LCM into a log file)."""

from __future__ import annotations

import os
import pty
import subprocess
import sys
import time
from pathlib import Path

import pytest

from botlab.logs import read_events
from botlab.msgs import registry
from botlab.teleop import KeyTeleop, TeleopParams, decode_keys

REPO = Path(__file__).resolve().parents[1]


def test_held_key_drives_and_the_dead_man_stops():
    t = KeyTeleop(TeleopParams(first_hold_s=0.6, repeat_hold_s=0.25))
    t.press("w", 0.0)
    assert t.drive(0.5).vx > 0  # inside the auto-repeat delay
    for k in range(20):           # auto-repeat at 30 Hz
        t.press("w", 0.55 + k / 30)
    last = 0.55 + 19 / 30
    assert t.drive(last + 0.2).vx > 0
    assert t.drive(last + 0.26).vx == 0.0 and t.stopped_by_deadman == 1
    t.press("a", 5.0)
    c = t.drive(5.1)
    assert c.vx == 0.0 and c.wz > 0
    t.press(" ", 5.2)
    assert t.drive(5.2).wz == 0.0


def test_lift_keys_step_clamp_and_presets():
    t = KeyTeleop()
    t.lift_height = 0.12
    t.press("r", 0.0)
    t.press("r", 0.1)
    assert t.lift_target == pytest.approx(0.125)  # clamped to the soft limit
    t.press("1", 0.2)
    assert t.lift_target == 0.0
    t.press("f", 0.3)
    assert t.lift_target == 0.0
    t.press("3", 0.4)
    assert t.lift_target == pytest.approx(0.058)
    t.press("h", 0.5)
    assert t.home_requested


def test_decode_keys_arrows_and_control():
    assert decode_keys(b"w\x1b[A\x1b[Dz\x03") == ["w", "up", "left", "z", "ctrl-c"]
    assert decode_keys(b"\x1b") == ["esc"]


def test_botlab_teleop_in_a_pty(tmp_path):
    log = tmp_path / "teleop.log"
    master, slave = pty.openpty()
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.Popen([sys.executable, "-m", "botlab", "teleop", "--lcm-url", f"file://{log}?mode=w"],
                            stdin=slave, stdout=slave, stderr=subprocess.PIPE, env=env, cwd=REPO)
    os.close(slave)
    try:
        _wait_for(master, b"quit")
        t0 = time.monotonic()
        while time.monotonic() - t0 < 1.0:  # hold w for a second (a keyboard's auto-repeat)
            os.write(master, b"w")
            time.sleep(1 / 30)
        released = time.monotonic()
        time.sleep(1.0)                      # keys stop: the dead-man
        os.write(master, b"r")
        time.sleep(0.2)
        os.write(master, b"q")
        assert proc.wait(timeout=15) == 0, proc.stderr.read().decode()
    finally:
        if proc.poll() is None:
            proc.kill()
        os.close(master)
    events = [(e.timestamp, e.channel, registry.decode(e.data)) for e in read_events(log)]
    drive = [(ts, m) for ts, ch, m in events if ch == "MBOT_VEL_CMD"]
    moving = [ts for ts, m in drive if m.vx > 0]
    assert len(moving) >= 10
    t_release_us = moving[-1]
    zeros_after = [ts for ts, m in drive if ts > t_release_us and m.vx == 0.0 and m.wz == 0.0]
    assert zeros_after and zeros_after[0] - t_release_us < 400_000  # stopped within the dead-man hold
    assert moving[-1] - moving[0] > 0.6e6 and released > t0
    lift = [m for ts, ch, m in events if ch == "MBOT_LIFT_CMD"]
    assert lift and lift[0].z == pytest.approx(0.005)
    assert drive[-1][1].vx == 0.0  # quitting leaves a zero command last


def _wait_for(fd: int, text: bytes, timeout: float = 20.0) -> None:
    import select

    seen = b""
    end = time.monotonic() + timeout
    while text not in seen:
        left = end - time.monotonic()
        if left <= 0:
            raise AssertionError(f"teleop did not print {text!r}: {seen!r}")
        ready, _, _ = select.select([fd], [], [], left)
        if ready:
            seen += os.read(fd, 4096)
