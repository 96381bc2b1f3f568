"""A node's heartbeat for the supervisor: the event loop touches a file, so a hung handler shows as a stale file.

`botlab launch` gives each node the path in $BOTLAB_HEARTBEAT; without it this is a no-op.
"""

from __future__ import annotations

import os
import time


class Heartbeat:
    def __init__(self, path: str | None = None, period_s: float = 0.25):
        self.path = path if path is not None else os.environ.get("BOTLAB_HEARTBEAT") or None
        self.period_s = period_s
        self._last = -1e18

    def beat(self) -> None:
        """Touch the file, at most every `period_s` (cheap enough to call on every loop turn)."""
        if self.path is None:
            return
        now = time.monotonic()
        if now - self._last < self.period_s:
            return
        self._last = now
        try:
            with open(self.path, "a"):
                pass
            os.utime(self.path)
        except OSError:
            self.path = None  # the supervisor's directory is gone: it is stopping us anyway
