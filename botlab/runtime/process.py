"""One node in its own OS process on a real LCM URL (udpm:// on the robot), timed by the wall clock.

This is the only place that reads the wall clock for a node: `on_time` gets the
current time in microseconds, and SIGTERM / Ctrl-C end the loop after the node's
`shutdown` has run (so the bridge can command the motors to zero).
"""

from __future__ import annotations

import os
import signal
import time
from typing import Any, Callable

import lcm

from botlab.msgs import registry
from botlab.runtime.node import Node

DEFAULT_URL = "udpm://239.255.76.67:7667?ttl=0"


def lcm_url(url: str | None = None) -> str:
    """The URL given, else $LCM_DEFAULT_URL, else the robots' one-host multicast URL."""
    return url or os.environ.get("LCM_DEFAULT_URL") or DEFAULT_URL


class LcmBus:
    def __init__(self, lc: lcm.LCM):
        self._lc = lc

    def publish(self, channel: str, msg: Any) -> None:
        self._lc.publish(channel, msg.encode())


def wall_utime() -> int:
    return time.time_ns() // 1000


def run_node(make_node: Callable[[LcmBus], Node], url: str | None = None,
             until: Callable[[], bool] | None = None) -> Node:
    """Build the node on a bus, serve its subscriptions until SIGTERM/SIGINT (or `until()`), shut down."""
    lc = lcm.LCM(lcm_url(url))
    bus = LcmBus(lc)
    node = make_node(bus)
    stats = {"dropped": 0}

    def count_drop() -> None:
        stats["dropped"] += 1

    for channel, handler in node.subscriptions().items():
        lc.subscribe(channel, registry.decoding(handler, count_drop))

    stopping = {"flag": False}

    def stop(_signum, _frame):
        stopping["flag"] = True

    old = {s: signal.signal(s, stop) for s in (signal.SIGTERM, signal.SIGINT)}
    try:
        next_tick = wall_utime()
        errors = 0
        while not stopping["flag"] and not (until and until()):
            now = wall_utime()
            wait_ms = max(0, (next_tick - now) // 1000)
            try:
                lc.handle_timeout(int(min(wait_ms, 50)))
                errors = 0
            except OSError:
                # a signal interrupting the wait (EINTR) raises before its handler has run:
                # loop to let it set the flag; a persistent error is re-raised
                errors += 1
                if errors > 3:
                    raise
                continue
            now = wall_utime()
            if now >= next_tick:
                node.on_time(now)
                next_tick = now + node.tick_us
    finally:
        node.shutdown()
        for s, handler in old.items():
            signal.signal(s, handler)
    return node
