"""What a log holds: per channel the type, count, rate, size and undecodable events (`botlab log info`)."""

from __future__ import annotations

import os
from dataclasses import dataclass, field

from botlab.channels import ChannelProfile, explain_profile
from botlab.logs.errors import LogFormatError
from botlab.logs.reader import read_events
from botlab.msgs import registry


@dataclass
class ChannelStats:
    channel: str
    type_name: str  # short type name, 'lcm-internal', 'unknown <fingerprint>', or 'a | b' when mixed
    count: int = 0
    bytes: int = 0
    first: int = 0  # logger timestamps, us
    last: int = 0
    undecodable: int = 0  # known fingerprint, body that does not decode
    unknown: int = 0  # fingerprint of no botlab type (LCM's own channels are not counted)

    @property
    def rate_hz(self) -> float | None:
        span = (self.last - self.first) / 1e6
        return (self.count - 1) / span if self.count > 1 and span > 0 else None

    @property
    def mean_bytes(self) -> float:
        return self.bytes / self.count if self.count else 0.0


@dataclass
class LogInventory:
    path: str
    file_bytes: int
    events: int = 0
    start: int | None = None
    end: int | None = None
    channels: dict[str, ChannelStats] = field(default_factory=dict)
    profile: ChannelProfile | None = None
    profile_evidence: list[str] = field(default_factory=list)
    error: LogFormatError | None = None  # set when the log broke; the rest describes what was read

    @property
    def duration_s(self) -> float:
        return (self.end - self.start) / 1e6 if self.start is not None and self.end is not None else 0.0


def inventory(path: str | os.PathLike, decode: bool = True) -> LogInventory:
    """Inventory of a log; a broken log gives the inventory of its good part with .error set.

    decode=True decodes every event to count undecodable bodies (about 0.1 s for a 3 MB log).
    """
    inv = LogInventory(os.fspath(path), os.path.getsize(path) if os.path.isfile(path) else 0)
    types: dict[str, dict[bytes, str]] = {}
    internal = registry.LCM_INTERNAL_CHANNELS
    try:
        for event in read_events(path):
            stats = inv.channels.get(event.channel)
            if stats is None:
                stats = inv.channels[event.channel] = ChannelStats(event.channel, "", first=event.timestamp)
                types[event.channel] = {}
            stats.count += 1
            stats.bytes += len(event.data)
            stats.last = event.timestamp
            fingerprint = bytes(event.data[:8])
            if fingerprint not in types[event.channel]:
                types[event.channel][fingerprint] = registry.describe(event.channel, event.data)
            if event.channel not in internal:
                if registry.type_for(event.data) is None:
                    stats.unknown += 1
                elif decode:
                    try:
                        registry.decode(event.data)
                    except ValueError:
                        stats.undecodable += 1
            inv.events += 1
            if inv.start is None or event.timestamp < inv.start:
                inv.start = event.timestamp
            if inv.end is None or event.timestamp > inv.end:
                inv.end = event.timestamp
    except LogFormatError as exc:
        inv.error = exc
    for channel, names in types.items():
        inv.channels[channel].type_name = " | ".join(dict.fromkeys(names.values()))
    inv.channels = dict(sorted(inv.channels.items()))
    inv.profile, inv.profile_evidence = explain_profile(c for c in inv.channels if c not in internal)
    return inv
