"""The error a truncated or corrupt log raises, after every good event before it was yielded."""

from __future__ import annotations

from botlab.errors import BotlabError


class LogFormatError(BotlabError):
    """A log that breaks at byte `offset`, after `events_read` good events."""

    def __init__(self, path: str, events_read: int, offset: int, reason: str):
        self.path = str(path)
        self.events_read = events_read
        self.offset = offset
        self.reason = reason
        super().__init__(
            f"{self.path}: {reason} at byte {offset}; {events_read} good event(s) were read before it"
        )
