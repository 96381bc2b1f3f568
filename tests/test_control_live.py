"""`botlab control` as a live process on UDP multicast (ttl=0, a port of its own): path + poses in, commands out."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from botlab.control.path import to_message
from botlab.msgs.mbot_lcm_msgs import pose2D_t, twist2D_t


def test_live_controller_drives_and_stops_on_ctrl_c():
    lcm = pytest.importorskip("lcm")
    port = 20000 + os.getpid() % 20000
    url = f"udpm://239.255.76.67:{port}?ttl=0"
    try:
        lc = lcm.LCM(url)
    except Exception as exc:  # no multicast here
        pytest.skip(f"no UDP multicast: {exc}")
    got: list[twist2D_t] = []
    lc.subscribe("MBOT_VEL_CMD", lambda ch, data: got.append(twist2D_t.decode(data)))
    proc = subprocess.Popen([sys.executable, "-m", "botlab", "control", "--url", url, "--pose-channel", "TRUE_POSE"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.time() + 20
        path = to_message([0.0, 1.0, 2.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]).encode()
        k = 0
        while time.time() < deadline and not any(m.vx > 0 for m in got):
            if proc.poll() is not None:
                break
            if k % 10 == 0:
                lc.publish("CONTROLLER_PATH", path)  # until the process is up and subscribed
            p = pose2D_t()
            p.utime = time.time_ns() // 1000  # the live node's clock is the wall clock
            lc.publish("TRUE_POSE", p.encode())
            lc.handle_timeout(20)
            k += 1
        assert any(m.vx > 0 for m in got), proc.stderr.read() if proc.poll() is not None else "no command"
        got.clear()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=10)
        assert proc.returncode == 0 and "Traceback" not in err
        end = time.time() + 1
        while time.time() < end:
            lc.handle_timeout(50)
        assert got and (got[-1].vx, got[-1].wz) == (0.0, 0.0)  # shutdown (or stale watchdog) stops the robot
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
