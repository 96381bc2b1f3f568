"""A small MCAP writer that takes all messages at once: chunked (lz4), indexed, with a summary.

The `mcap` library's writer costs tens of microseconds a message in Python, more than the rest of an
export together; this one lays the records of a whole chunk out with numpy (one header array, one
join), so a big log is written in a few milliseconds. The file follows the MCAP spec
(https://mcap.dev/spec): magic, Header, Schema and Channel records, Chunks each followed by their
MessageIndex records, DataEnd, then the summary (Schemas, Channels, Statistics, ChunkIndexes,
SummaryOffsets) and the Footer, with CRCs. The tests read it back with the `mcap` library.
"""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass
from typing import BinaryIO

import numpy as np

MAGIC = b"\x89MCAP0\r\n"
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06
OP_MESSAGE_INDEX, OP_CHUNK_INDEX, OP_STATISTICS, OP_SUMMARY_OFFSET, OP_DATA_END = 0x07, 0x08, 0x0B, 0x0E, 0x0F
CHUNK_BYTES = 4 << 20
_MSG_HEADER = np.dtype([("op", "u1"), ("len", "<u8"), ("channel", "<u2"), ("seq", "<u4"), ("log", "<u8"),
                        ("pub", "<u8")])


def _s(text: str) -> bytes:
    b = text.encode()
    return struct.pack("<I", len(b)) + b


def _record(op: int, body: bytes) -> bytes:
    return struct.pack("<BQ", op, len(body)) + body


@dataclass(frozen=True)
class Schema:
    id: int
    name: str
    encoding: str
    data: bytes

    def record(self) -> bytes:
        return _record(OP_SCHEMA, struct.pack("<H", self.id) + _s(self.name) + _s(self.encoding)
                       + struct.pack("<I", len(self.data)) + self.data)


@dataclass(frozen=True)
class Channel:
    id: int
    schema_id: int
    topic: str
    message_encoding: str

    def record(self) -> bytes:
        return _record(OP_CHANNEL, struct.pack("<HH", self.id, self.schema_id) + _s(self.topic)
                       + _s(self.message_encoding) + struct.pack("<I", 0))


def write_mcap(out: BinaryIO, schemas: list[Schema], channels: list[Channel], channel_ids: np.ndarray,
               log_times: np.ndarray, data: list[bytes], library: str = "botlab", compress: bool = True) -> int:
    """Write every message (channel id, log time in ns, bytes; publish time = log time), ordered by log
    time (stable); returns the bytes written."""
    import lz4.frame

    order = np.argsort(log_times, kind="stable")
    channel_ids = np.asarray(channel_ids, dtype=np.uint16)[order]
    log_times = np.asarray(log_times, dtype=np.uint64)[order]
    data = [data[i] for i in order]
    sizes = np.fromiter((len(d) for d in data), dtype=np.uint64, count=len(data))

    written = 0
    crc = 0

    def put(b: bytes) -> None:
        nonlocal written, crc
        out.write(b)
        crc = zlib.crc32(b, crc)
        written += len(b)

    put(MAGIC)
    put(_record(OP_HEADER, _s("") + _s(library)))
    for s in schemas:
        put(s.record())
    for c in channels:
        put(c.record())

    compression = "lz4" if compress else ""  # lz4 frames: a few times faster than zstd, what Foxglove reads too
    chunk_indexes: list[bytes] = []
    n = len(data)
    record_sizes = sizes + _MSG_HEADER.itemsize
    start = 0
    while start < n:
        # one chunk: messages until CHUNK_BYTES of records
        ends = np.cumsum(record_sizes[start:])
        stop = start + max(1, int(np.searchsorted(ends, CHUNK_BYTES, side="right")))
        head = np.zeros(stop - start, _MSG_HEADER)
        head["op"] = OP_MESSAGE
        head["len"] = sizes[start:stop] + (_MSG_HEADER.itemsize - 9)
        head["channel"] = channel_ids[start:stop]
        head["seq"] = np.arange(start, stop, dtype=np.uint32)
        head["log"] = log_times[start:stop]
        head["pub"] = log_times[start:stop]
        hb = head.tobytes()
        w = _MSG_HEADER.itemsize
        parts: list = [None] * (2 * (stop - start))
        parts[0::2] = [hb[k:k + w] for k in range(0, len(hb), w)]
        parts[1::2] = data[start:stop]
        records = b"".join(parts)
        offsets = np.concatenate([[0], np.cumsum(record_sizes[start:stop])[:-1]]).astype(np.uint64)
        stored = lz4.frame.compress(records) if compress else records
        t0, t1 = int(log_times[start]), int(log_times[stop - 1])
        chunk_body = (struct.pack("<QQQI", t0, t1, len(records), zlib.crc32(records)) + _s(compression)
                      + struct.pack("<Q", len(stored)) + stored)
        chunk_start = written
        put(_record(OP_CHUNK, chunk_body))
        chunk_length = written - chunk_start
        index_offsets = []
        index_start = written
        chunk_channels = channel_ids[start:stop]
        for cid in np.unique(chunk_channels):
            mask = chunk_channels == cid
            entries = np.empty(int(mask.sum()), np.dtype([("t", "<u8"), ("o", "<u8")]))
            entries["t"] = log_times[start:stop][mask]
            entries["o"] = offsets[mask]
            eb = entries.tobytes()
            index_offsets.append(struct.pack("<HQ", int(cid), written))
            put(_record(OP_MESSAGE_INDEX, struct.pack("<HI", int(cid), len(eb)) + eb))
        offsets_map = b"".join(index_offsets)
        chunk_indexes.append(_record(OP_CHUNK_INDEX, struct.pack("<QQQQ", t0, t1, chunk_start, chunk_length)
                                     + struct.pack("<I", len(offsets_map)) + offsets_map
                                     + struct.pack("<Q", written - index_start) + _s(compression)
                                     + struct.pack("<QQ", len(stored), len(records))))
        start = stop

    put(_record(OP_DATA_END, struct.pack("<I", crc)))

    summary_start = written
    summary = bytearray()
    groups = []

    def group(op: int, records: list[bytes]) -> None:
        if records:
            groups.append((op, summary_start + len(summary), sum(len(r) for r in records)))
            for r in records:
                summary.extend(r)

    group(OP_SCHEMA, [s.record() for s in schemas])
    group(OP_CHANNEL, [c.record() for c in channels])
    counts = np.bincount(channel_ids.astype(np.int64), minlength=max((c.id for c in channels), default=0) + 1)
    per_channel = b"".join(struct.pack("<HQ", c.id, int(counts[c.id])) for c in channels)
    t_start = int(log_times[0]) if n else 0
    t_end = int(log_times[-1]) if n else 0
    group(OP_STATISTICS, [_record(OP_STATISTICS, struct.pack("<QHIIIIQQ", n, len(schemas), len(channels), 0, 0,
                                                             len(chunk_indexes), t_start, t_end)
                                  + struct.pack("<I", len(per_channel)) + per_channel)])
    group(OP_CHUNK_INDEX, chunk_indexes)
    summary_offset_start = summary_start + len(summary)
    for op, at, length in groups:
        summary.extend(_record(OP_SUMMARY_OFFSET, struct.pack("<BQQ", op, at, length)))
    footer_head = struct.pack("<BQQQ", OP_FOOTER, 20, summary_start, summary_offset_start)
    summary_crc = zlib.crc32(bytes(summary) + footer_head)
    out.write(bytes(summary) + footer_head + struct.pack("<I", summary_crc) + MAGIC)
    return written + len(summary) + len(footer_head) + 4 + len(MAGIC)
