"""One node in its own OS process on a real LCM URL (udpm:// on the robot).

This is the only place that reads the wall clock for a node. `on_time` gets the time
of the messages the node hears (MessageClock): on a robot that is the robot's clock,
against `botlab sim --speed N` it is simulated time. SIGTERM / Ctrl-C end the loop
after the node's `shutdown` has run (so the bridge can command the motors to zero).
"""

from __future__ import annotations

import os
import signal
import time
from typing import Any
from collections.abc import Callable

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


class MessageClock:
    """The clock of the messages a node hears, carried forward by the wall clock between them.

    Before the first stamped message it is the wall clock. It never runs backwards, so a
    message stamped late (another host's clock, a replayed log) cannot rewind a node's timers.
    `speed` scales the wall time between messages (a simulator running N times faster).
    """

    def __init__(self, wall: Callable[[], int] = None, speed: float = 1.0):
        self._wall = wall or wall_utime
        self.speed = speed
        self._msg_utime: int | None = None
        self._wall_at_msg = 0
        self._last = 0

    def saw(self, utime: Any) -> None:
        if isinstance(utime, int) and utime > 0 and (self._msg_utime is None or utime > self._msg_utime):
            self._msg_utime = utime
            self._wall_at_msg = self._wall()

    def now(self) -> int:
        wall = self._wall()
        if self._msg_utime is None:
            t = wall
        else:
            t = self._msg_utime + int((wall - self._wall_at_msg) * self.speed)
        self._last = max(self._last, t)
        return self._last


def run_node(make_node: Callable[[LcmBus], Node], url: str | None = None,
             until: Callable[[], bool] | None = None) -> Node:
    """Build the node on a bus, serve its subscriptions until SIGTERM/SIGINT (or `until()`), shut down."""
    lc = lcm.LCM(lcm_url(url))
    bus = LcmBus(lc)
    node = make_node(bus)
    stats = {"dropped": 0}
    clock = MessageClock()

    def count_drop() -> None:
        stats["dropped"] += 1

    def timed(handler):
        def handle(msg) -> None:
            clock.saw(getattr(msg, "utime", None))
            handler(msg)

        return handle

    for channel, handler in node.subscriptions().items():
        lc.subscribe(channel, registry.decoding(timed(handler), count_drop))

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
                node.on_time(clock.now())
                next_tick = now + node.tick_us
    finally:
        node.shutdown()
        for s, handler in old.items():
            signal.signal(s, handler)
    return node
