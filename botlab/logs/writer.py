"""Writing lcm-logger files that lcm-logplayer and lcm.EventLog play."""

from __future__ import annotations

import os
from typing import Any

from botlab.logs.reader import HEADER, MAX_CHANNEL_LENGTH, SYNC_WORD


class LogWriter:
    """`with LogWriter(path) as log: log.write("LIDAR", utime, msg)`; event numbers count from 0.

    `msg_or_bytes` is an LCM message (anything with .encode()) or its encoded bytes.
    """

    def __init__(self, path: str | os.PathLike):
        self.path = os.fspath(path)
        self._file = open(self.path, "wb")
        self.events_written = 0

    def write(self, channel: str, timestamp: int, msg_or_bytes: Any) -> None:
        data = msg_or_bytes if isinstance(msg_or_bytes, (bytes, bytearray, memoryview)) else msg_or_bytes.encode()
        name = channel.encode("utf-8")
        if not 0 < len(name) <= MAX_CHANNEL_LENGTH:
            raise ValueError(f"channel name must be 1..{MAX_CHANNEL_LENGTH} bytes, got {len(name)}")
        self._file.write(HEADER.pack(SYNC_WORD, self.events_written, int(timestamp), len(name), len(data)))
        self._file.write(name)
        self._file.write(data)
        self.events_written += 1

    def flush(self) -> None:
        """Push buffered events to the file (a crash after this loses nothing written before)."""
        self._file.flush()

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()

    def __enter__(self) -> LogWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
