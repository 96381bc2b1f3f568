"""The plausible time window around a node's clock: far-future and far-past stamps are dropped, never followed.

In one process (tests, the demo) the runtime's simulated clock is the node's clock
and is always trusted (from its first advance on). A node in its own process has only the stamps it hears (its
MessageClock), so it anchors on agreement: it trusts no stamp until
`anchor_messages` consecutive stamped messages agree with each other, so a single
message from 10^12 us in the future can never become its clock, even as the first
message after a restart. If the whole bus moves to another clock (the simulator was
restarted) the node follows once no in-window message arrived for `reanchor_after_s`
wall seconds while agreeing out-of-window ones kept coming; a flood next to live
traffic never meets that condition.
"""

from __future__ import annotations

import time
from typing import Callable

from botlab.wire.params import WireParams

OK, FUTURE, PAST, UNANCHORED = "ok", "future", "past", "unanchored"


class TimeWindow:
    def __init__(self, params: WireParams, now: Callable[[], int], anchored: bool = True,
                 on_anchor: Callable[[int], None] | None = None, wall: Callable[[], float] = time.monotonic):
        self.params = params
        self._now = now
        self.anchored = anchored
        self._on_anchor = on_anchor
        self._wall = wall
        self._candidates: list[tuple[int, float]] = []  # (utime, wall s) of agreeing out-of-window stamps
        self._last_in_window = wall()
        self.reanchors = 0

    def _agrees(self, a: tuple[int, float], b: tuple[int, float]) -> bool:
        """b's stamp is where a's clock would be at b's wall time, within the window."""
        expected = a[0] + (b[1] - a[1]) * 1e6
        d = b[0] - expected
        return -self.params.max_past_s * 1e6 <= d <= self.params.max_future_s * 1e6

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
                self._candidates.clear()
                return OK
            verdict = FUTURE if d > 0 else PAST
        else:
            verdict = UNANCHORED
        cands = self._candidates
        if cands and not self._agrees(cands[-1], (utime, wall)):
            cands.clear()
        cands.append((utime, wall))
        del cands[:-self.params.anchor_messages]
        enough = len(cands) >= self.params.anchor_messages
        if enough and (not self.anchored or wall - self._last_in_window >= self.params.reanchor_after_s):
            self.reanchors += int(self.anchored)
            self.anchored = True
            self._last_in_window = wall
            cands.clear()
            if self._on_anchor:
                self._on_anchor(utime)
            return OK
        return verdict
