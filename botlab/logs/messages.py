"""Typed iteration over a log: (event, decoded message), decoded by fingerprint."""

from __future__ import annotations

import logging
import os
from collections import Counter
from typing import Any
from collections.abc import Iterable, Iterator

from botlab.logs.reader import LogEvent, read_events
from botlab.msgs import registry

_log = logging.getLogger(__name__)


class MessageIterator:
    """Iterator of (LogEvent, message) that counts what it skipped, per channel.

    unknown: events whose fingerprint no botlab type has; undecodable: known
    fingerprint but a body that does not decode; internal: LCM's own channels
    (LCM_SELF_TEST, LCM_TUNNEL_INTROSPECT), skipped silently.
    """

    def __init__(self, path: str | os.PathLike, channels: Iterable[str] | None = None):
        self.path = path
        self.channels = None if channels is None else frozenset(channels)
        self.unknown: Counter[str] = Counter()
        self.undecodable: Counter[str] = Counter()
        self.internal: Counter[str] = Counter()
        self._it = self._generate()

    def __iter__(self) -> MessageIterator:
        return self

    def __next__(self) -> tuple[LogEvent, Any]:
        return next(self._it)

    @property
    def skipped(self) -> int:
        return sum(self.unknown.values()) + sum(self.undecodable.values())

    def _generate(self) -> Iterator[tuple[LogEvent, Any]]:
        wanted = self.channels
        internal = registry.LCM_INTERNAL_CHANNELS
        for event in read_events(self.path):
            if wanted is not None and event.channel not in wanted:
                continue
            if event.channel in internal:
                self.internal[event.channel] += 1
                continue
            try:
                msg = registry.decode(event.data)
            except ValueError as exc:
                if not self.undecodable[event.channel]:
                    _log.warning("%s: event %d on %s does not decode: %s", self.path, event.eventnum, event.channel, exc)
                self.undecodable[event.channel] += 1
                continue
            if msg is None:
                if not self.unknown[event.channel]:
                    _log.warning("%s: unknown fingerprint %s on %s, skipped", self.path, event.data[:8].hex(), event.channel)
                self.unknown[event.channel] += 1
                continue
            yield event, msg


def iter_messages(path: str | os.PathLike, channels: Iterable[str] | None = None) -> MessageIterator:
    """(event, message) for every decodable event (of `channels`, when given).

    Unknown fingerprints and bodies that do not decode are skipped and counted on the
    returned iterator (.unknown, .undecodable). A broken log raises LogFormatError
    after the last good event.
    """
    return MessageIterator(path, channels)
