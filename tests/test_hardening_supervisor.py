"""The supervisor's liveness watch, its exit on a node that cannot start, and no orphans even on SIGKILL."""

from __future__ import annotations

import io
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from botlab.errors import BotlabError
from botlab.launch import ProcessSpec, Supervisor, SupervisorParams
from botlab.launch.preflight import claim_recording, release_recording
from botlab.launch.probe import _alive
from botlab.launch.stack import restart_log_path

from test_launch_supervisor import SLEEPER, _until

REPO = Path(__file__).resolve().parents[1]

# beats for `beat_s`, then hangs in a handler that ignores SIGTERM (a FIFO read, a stuck driver)
HANGER = [sys.executable, "-c", (
    "import os, signal, time\n"
    "signal.signal(signal.SIGTERM, signal.SIG_IGN)\n"
    "t_end = time.monotonic() + 0.6\n"
    "while time.monotonic() < t_end:\n"
    "    open(os.environ['BOTLAB_HEARTBEAT'], 'a').close(); os.utime(os.environ['BOTLAB_HEARTBEAT']); time.sleep(0.05)\n"
    "while True: time.sleep(1)\n")]


def test_a_hung_node_is_killed_and_restarted():
    log = io.StringIO()
    sup = Supervisor([ProcessSpec("hanger", HANGER, heartbeat=True)],
                     SupervisorParams(liveness_timeout_s=0.5, backoff_initial_s=0.05), log=log)
    sup.start()
    try:
        first = sup.pid("hanger")
        assert _until(lambda: sup.children["hanger"].restarts >= 1, timeout=10, sup=sup), log.getvalue()
        assert sup.children["hanger"].hangs >= 1 and "is hung (no heartbeat" in log.getvalue()
        assert sup.pid("hanger") != first and not _alive(first)
        assert sup.fatal is None
    finally:
        sup.stop()


def test_a_node_that_cannot_start_stops_the_stack_with_its_code_and_no_crash_loop():
    bad = [sys.executable, "-c", "import sys; print('bad config', file=sys.stderr); sys.exit(2)"]
    log = io.StringIO()
    sup = Supervisor([ProcessSpec("bad", bad), ProcessSpec("ok", SLEEPER)], SupervisorParams(backoff_initial_s=0.05),
                     log=log)
    sup.start()
    try:
        assert _until(lambda: sup.fatal is not None, timeout=10, sup=sup)
        assert sup.fatal == ("bad", 2) and sup.children["bad"].restarts == 0
        assert "cannot start" in log.getvalue()
    finally:
        sup.stop()


def test_launch_with_a_bad_config_exits_2_at_once(tmp_path):
    cfg = tmp_path / "bad.toml"
    cfg.write_text("[slam]\nnum_particles = -5\nunknown_key = 1\n")
    t0 = time.monotonic()
    r = subprocess.run([sys.executable, "-m", "botlab", "launch", "sim", "--config", str(cfg)], cwd=REPO,
                       capture_output=True, text=True, timeout=60, env=dict(os.environ, PYTHONPATH=str(REPO)))
    assert r.returncode == 2 and "unknown parameter" in r.stderr and "started" not in r.stderr
    assert time.monotonic() - t0 < 30


SUPERVISE = (
    "import json, sys, time\n"
    "from botlab.launch import ProcessSpec, Supervisor\n"
    "spec = [sys.executable, '-c', 'import time\\nwhile True: time.sleep(0.05)']\n"
    "sup = Supervisor([ProcessSpec(f'c{i}', spec) for i in range(3)])\n"
    "sup.start()\n"
    "print(json.dumps([sup.pid(f'c{i}') for i in range(3)]), flush=True)\n"
    "while True:\n"
    "    sup.poll(); time.sleep(0.05)\n"
)


def test_sigkill_of_the_supervisor_leaves_no_orphan():
    proc = subprocess.Popen([sys.executable, "-c", SUPERVISE], stdout=subprocess.PIPE, text=True, cwd=REPO,
                            env=dict(os.environ, PYTHONPATH=str(REPO)), start_new_session=True)
    pids = json.loads(proc.stdout.readline())
    assert all(_alive(p) for p in pids)
    assert all(os.getpgid(p) == os.getpgid(proc.pid) for p in pids)  # children in the supervisor's group
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    t0 = time.monotonic()
    while any(_alive(p) for p in pids) and time.monotonic() - t0 < 5:
        time.sleep(0.02)
    gone_s = time.monotonic() - t0
    assert not any(_alive(p) for p in pids), "orphans left"
    assert gone_s < 2.0


def test_one_recorder_per_file_and_never_over_an_existing_log(tmp_path):
    path = tmp_path / "run.log"
    lock = claim_recording(path)
    try:
        with pytest.raises(BotlabError, match="another botlab launch"):
            claim_recording(path)
    finally:
        release_recording(lock)
    path.write_bytes(b"an earlier recording")
    with pytest.raises(BotlabError, match="already exists"):
        claim_recording(path)
    assert restart_log_path(path, 2) == tmp_path / "run.restart2.log"
