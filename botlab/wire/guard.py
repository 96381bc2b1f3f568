"""WireGuard: the one door between the bus and a node's handlers.

Each LCM event is decoded by fingerprint, checked against the types its channel may
carry, validated (validators.problem), checked against the time window around the
node's clock and against its channel's rate limit; only then does the handler see it.
Whatever is dropped is counted per channel and reason (`drops`), the first of each
kind is logged, and `summary()` gives one line for the node's status. A stamp moves
the node's clock (`on_accept`) only once the message passed every check.
"""

from __future__ import annotations

import logging
from collections import Counter
from typing import Any
from collections.abc import Callable

from botlab.msgs import registry
from botlab.wire import time_window as tw
from botlab.wire.params import WireParams
from botlab.wire.rate import TokenBucket, channel_rate
from botlab.wire.types import accepted_fingerprints, expected_names
from botlab.wire.validators import problem

_log = logging.getLogger("botlab.wire")

UNDECODABLE, WRONG_TYPE, INVALID, RATE = "undecodable", "wrong-type", "invalid", "rate"


class WireGuard:
    def __init__(self, params: WireParams | None = None, *, window: tw.TimeWindow | None = None,
                 rate_clock: Callable[[], int] | None = None, on_accept: Callable[[int], None] | None = None,
                 node_name: str = "node"):
        self.params = params or WireParams()
        self.window = window
        self._rate_clock = rate_clock
        self._on_accept = on_accept
        self.node_name = node_name
        self.drops: Counter[tuple[str, str]] = Counter()  # (channel, reason) -> count
        self.accepted = 0
        self._buckets: dict[str, TokenBucket] = {}
        self._crashes = 0

    @property
    def dropped(self) -> int:
        return sum(self.drops.values())

    def _drop(self, channel: str, reason: str, detail: str = "") -> None:
        key = (channel, reason)
        self.drops[key] += 1
        if self.drops[key] == 1:
            _log.warning("%s: dropping %s message on %s%s (counted; later ones are not logged)",
                         self.node_name, reason, channel, f": {detail}" if detail else "")

    def admit(self, channel: str, data: bytes) -> Any | None:
        """The decoded message if it may reach the node, else None (counted)."""
        fingerprint = bytes(data[:8])
        allowed = accepted_fingerprints(channel)
        if allowed is not None and fingerprint not in allowed and registry.type_for(data) is not None:
            self._drop(channel, WRONG_TYPE, f"{registry.describe(channel, data)}, expected {expected_names(channel)}")
            return None
        try:
            msg = registry.decode(data)
        except ValueError as exc:
            self._drop(channel, UNDECODABLE, str(exc))
            return None
        if msg is None:
            self._drop(channel, UNDECODABLE, "unknown fingerprint")
            return None
        why = problem(msg, self.params)
        if why is not None:
            self._drop(channel, INVALID, why)
            return None
        utime = getattr(msg, "utime", 0)
        stamped = isinstance(utime, int) and utime != 0
        if stamped and self.window is not None:
            verdict = self.window.check(utime) if utime > 0 else tw.PAST
            if verdict != tw.OK:
                self._drop(channel, verdict, f"utime {utime}")
                return None
        if self._rate_clock is not None:
            bucket = self._buckets.get(channel)
            if bucket is None:
                bucket = self._buckets[channel] = TokenBucket(channel_rate(channel, self.params))
            if not bucket.take(self._rate_clock()):
                self._drop(channel, RATE)
                return None
        if stamped and self._on_accept is not None:
            self._on_accept(utime)
        self.accepted += 1
        return msg

    def subscriber(self, handler: Callable[[Any], None]) -> Callable[[str, bytes], None]:
        """An LCM callback (channel, data) that admits the event and calls handler(msg)."""

        def dispatch(channel: str, data: bytes) -> None:
            msg = self.admit(channel, data)
            if msg is not None:
                handler(msg)

        return dispatch

    def summary(self) -> str:
        """'accepted N, dropped M (LIDAR future 3, ...)' for the node's status line."""
        if not self.drops:
            return f"accepted {self.accepted}, dropped 0"
        parts = ", ".join(f"{ch} {reason} {n}" for (ch, reason), n in sorted(self.drops.items()))
        return f"accepted {self.accepted}, dropped {self.dropped} ({parts})"
