"""While numba compiles, the node's heartbeat goes on from a thread: a cold JIT cache is not a hang."""

from __future__ import annotations

import os

import numba

from botlab.runtime import heartbeat


def test_a_compile_inside_a_handler_keeps_the_heartbeat_fresh(tmp_path, monkeypatch):
    monkeypatch.setattr(heartbeat, "_compile_beats", None)
    path = tmp_path / "beat"
    path.touch()
    heartbeat.Heartbeat(str(path), period_s=0.01)
    os.utime(path, (0, 0))  # stale: only the thread can freshen it from here on

    @numba.njit(cache=False)
    def fresh_kernel(n):  # not compiled before: the call below compiles it
        total = 0.0
        for i in range(n):
            total += (i % 7) * 0.5
        return total

    assert fresh_kernel(10) == sum((i % 7) * 0.5 for i in range(10))
    assert path.stat().st_mtime > 0  # touched while the main thread was compiling


def test_without_a_compile_nothing_beats_for_the_node(tmp_path, monkeypatch):
    """A handler stuck in a loop must still leave the file stale: the thread beats only during compiles."""
    import time

    monkeypatch.setattr(heartbeat, "_compile_beats", None)
    path = tmp_path / "beat"
    path.touch()
    heartbeat.Heartbeat(str(path), period_s=0.01)
    os.utime(path, (0, 0))
    time.sleep(0.2)
    assert path.stat().st_mtime == 0
