"""Per-channel rate limits (token buckets on the node's clock): a flood of one channel cannot swamp a node."""

from __future__ import annotations

from botlab.wire.params import WireParams
from botlab.wire.types import roles_of


def channel_rate(channel: str, p: WireParams) -> float:
    roles = roles_of(channel)
    if "lidar" in roles:
        return p.lidar_hz
    if "slam_map" in roles:
        return p.map_hz
    if roles & {"system_reset", "odometry_reset"}:
        return p.reset_hz
    if "controller_path" in roles:
        return p.path_hz
    return p.default_hz


class TokenBucket:
    """`rate` messages per second on average, bursts of one second's worth (at least 3)."""

    def __init__(self, rate_hz: float):
        self.rate = float(rate_hz)
        self.capacity = max(3.0, self.rate)
        self.tokens = self.capacity
        self._last_us: int | None = None

    def take(self, now_us: int) -> bool:
        if self._last_us is not None and now_us > self._last_us:
            self.tokens = min(self.capacity, self.tokens + (now_us - self._last_us) * 1e-6 * self.rate)
        if self._last_us is None or now_us > self._last_us:
            self._last_us = now_us
        if self.tokens >= 1.0:
            self.tokens -= 1.0
            return True
        return False
