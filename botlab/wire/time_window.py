"""The plausible time window around a node's clock: far-future and far-past stamps are dropped, never followed.

In one process (tests, the demo) the runtime's simulated clock is the node's clock
and is always trusted (from its first advance on). A node in its own process has only the stamps it hears (its
MessageClock). A stamp within the window of its own wall clock (a robot, a simulator
at 1x) is trusted at once. Any other clock (a simulator at 4x, a replayed log) it
anchors on agreement: it trusts no such stamp until
`anchor_messages` stamped messages over `anchor_span_s` agree with each other, and of
several such clocks it takes the one nearest its own wall clock; so a message (or a
flood) from 10^12 us in the future never becomes its clock, even as the first thing a
restarted node hears. If the whole bus moves to another clock (the simulator was
restarted) the node follows once no in-window message arrived for `reanchor_after_s`
wall seconds while agreeing out-of-window ones kept coming, for that long too; a flood next to live
traffic never meets that condition, nor does a burst heard after the node itself was busy for seconds. A
node whose clock is the authority (one process, the simulator's own) never follows (`follow_restarts=False`).
"""

from __future__ import annotations

import time
from collections.abc import Callable

from botlab.wire.params import WireParams

OK, FUTURE, PAST, UNANCHORED = "ok", "future", "past", "unanchored"


class _Cluster:
    """Out-of-window stamps that agree with each other (one clock): the last stamp, count, first wall time."""

    __slots__ = ("utime", "wall", "count", "since")

    def __init__(self, utime: int, wall: float):
        self.utime, self.wall, self.count, self.since = utime, wall, 1, wall


class TimeWindow:
    MAX_CLUSTERS = 8

    def __init__(self, params: WireParams, now: Callable[[], int], anchored: bool = True,
                 on_anchor: Callable[[int], None] | None = None, wall: Callable[[], float] = time.monotonic,
                 wall_utime: Callable[[], int] = lambda: time.time_ns() // 1000, follow_restarts: bool = True):
        self.params = params
        self.follow_restarts = follow_restarts
        self._now = now
        self.anchored = anchored
        self._on_anchor = on_anchor
        self._wall = wall
        self._wall_utime = wall_utime
        self._clusters: list[_Cluster] = []
        self._last_in_window = wall()
        self.reanchors = 0

    def _agrees(self, c: _Cluster, utime: int, wall: float) -> bool:
        """utime is where c's clock would be at this wall time, within the window."""
        d = utime - (c.utime + (wall - c.wall) * 1e6)
        return -self.params.max_past_s * 1e6 <= d <= self.params.max_future_s * 1e6

    def _note(self, utime: int, wall: float) -> _Cluster:
        for c in self._clusters:
            if self._agrees(c, utime, wall):
                c.utime, c.wall, c.count = max(c.utime, utime), wall, c.count + 1
                return c
        c = _Cluster(utime, wall)
        self._clusters.append(c)
        if len(self._clusters) > self.MAX_CLUSTERS:
            self._clusters.remove(min(self._clusters[:-1], key=lambda k: (k.count, k.wall)))
        return c

    def _restarted(self, cluster: _Cluster, wall: float) -> bool:
        """The bus moved to another clock: nothing in-window for reanchor_after_s and the new clock heard over as
        long (a burst heard at once after a busy stretch of the node's own is not a restarted source)."""
        quiet = self.params.reanchor_after_s
        return self.follow_restarts and wall - self._last_in_window >= quiet and cluster.wall - cluster.since >= quiet

    def _choice(self, wall: float) -> _Cluster | None:
        """The clock to anchor on: of the clusters heard long and often enough, the one nearest the wall clock
        (a flood from the far future agrees with itself too, but it is not the robot's time)."""
        p = self.params
        ready = [c for c in self._clusters if c.count >= p.anchor_messages and c.wall - c.since >= p.anchor_span_s
                 and wall - c.wall <= 1.0]
        if not ready:
            return None
        wall_now = self._wall_utime()
        return min(ready, key=lambda c: abs(c.utime - wall_now))

    def check(self, utime: int) -> str:
        """OK, FUTURE, PAST or UNANCHORED for a message stamped `utime` (> 0)."""
        wall = self._wall()
        if self.anchored:
            now = self._now()
            if now <= 0:
                return OK  # a clock that has not started (a test feeding a runtime it never advances)
            d = utime - now
            if -self.params.max_past_s * 1e6 <= d <= self.params.max_future_s * 1e6:
                self._last_in_window = wall
                self._clusters.clear()
                return OK
            verdict = FUTURE if d > 0 else PAST
        else:
            d = utime - self._wall_utime()
            if -self.params.max_past_s * 1e6 <= d <= self.params.max_future_s * 1e6:
                return self._anchor(utime, wall)  # near this host's own clock (a robot, a sim at 1x): trusted
            verdict = UNANCHORED
        cluster = self._note(utime, wall)
        if self.anchored and not self._restarted(cluster, wall):
            return verdict
        choice = self._choice(wall)
        if choice is None or choice is not cluster:
            return verdict
        self.reanchors += int(self.anchored)
        return self._anchor(utime, wall)

    def _anchor(self, utime: int, wall: float) -> str:
        self.anchored = True
        self._last_in_window = wall
        self._clusters.clear()
        if self._on_anchor:
            self._on_anchor(utime)
        return OK
