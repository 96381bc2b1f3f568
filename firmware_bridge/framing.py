"""The serial framing of the MBot control board link (COMPAT.md, "Serial link").

A frame is ``FF FE len_lo len_hi cs(len) topic_lo topic_hi payload cs(topic, payload)``
with ``cs(bytes) = 255 - sum(bytes) % 256``. `FrameDecoder` is a byte-stream parser
that survives garbage: anything that is not a complete valid frame is skipped and
counted, and decoding resumes at the next sync pair, so a noisy or freshly opened
serial port never stalls the bridge.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

from firmware_bridge.topics import PAYLOAD_SIZES

SYNC = 0xFF
HEADER_LEN = 7  # FF FE len_lo len_hi cs topic_lo topic_hi
FOOTER_LEN = 1  # payload checksum
#: Largest payload the decoder accepts: every real topic is under 255 bytes (COMPAT.md);
#: a larger length is treated as a corrupt header, so a corrupt length can delay the
#: frames behind it by at most this many bytes, never by 64 KiB.
MAX_PAYLOAD = 255


class Frame(NamedTuple):
    topic: int
    payload: bytes


def checksum(data: bytes | bytearray | memoryview) -> int:
    """The link's checksum: 255 - (sum of the bytes mod 256)."""
    return 255 - (sum(data) % 256)


def encode_frame(topic: int, payload: bytes) -> bytes:
    """One frame carrying `payload` on `topic` (ids are 16-bit, payloads up to MAX_PAYLOAD)."""
    n = len(payload)
    if not 0 <= topic <= 0xFFFF:
        raise ValueError(f"topic id {topic} does not fit in 16 bits")
    if n > MAX_PAYLOAD:
        raise ValueError(f"payload of {n} bytes exceeds the {MAX_PAYLOAD}-byte limit")
    length = bytes((n & 0xFF, n >> 8))
    topic_bytes = bytes((topic & 0xFF, topic >> 8))
    body = topic_bytes + bytes(payload)
    return b"\xff\xfe" + length + bytes((checksum(length),)) + body + bytes((checksum(body),))


@dataclass
class DecoderCounters:
    """Why bytes were dropped; `bytes_skipped` counts every byte not part of a delivered frame."""

    frames: int = 0
    bad_header_checksum: int = 0
    bad_payload_checksum: int = 0
    unknown_topic: int = 0
    wrong_size: int = 0
    truncated: int = 0
    bytes_skipped: int = 0


def _has_header(buf: bytearray, lo: int, hi: int) -> bool:
    """Is there a whole header (sync pair + valid length checksum) inside buf[lo:hi]?"""
    i = buf.find(b"\xff\xfe", lo, hi)
    while i >= 0:
        if i + 4 < hi and checksum(buf[i + 2 : i + 4]) == buf[i + 4]:
            return True
        i = buf.find(b"\xff\xfe", i + 1, hi)
    return False


class FrameDecoder:
    """Incremental decoder: `feed(bytes)` returns the complete valid frames found so far.

    Rules, applied at each candidate sync pair ``FF FE``:
      - header checksum wrong (or length > MAX_PAYLOAD): counted as bad_header_checksum;
        skip one byte and look for the next sync pair;
      - payload checksum wrong: bad_payload_checksum, skip one byte (a valid frame may
        start inside the bad one);
      - topic unknown: unknown_topic; payload size different from the topic's struct
        size (when `check_sizes`): wrong_size (a short frame); both skip one byte;
      - payload checksum wrong and a whole valid header (sync pair + length checksum)
        lies inside the frame: the frame was cut short by the next one; counted as truncated
        instead, skip one byte (so the next frame is still found);
      - a frame whose bytes have not all arrived waits in the buffer; `flush()` (the
        stream ended) counts it as truncated too.
    Bytes before a sync pair are skipped and counted in bytes_skipped.
    """

    def __init__(self, known_topics: set[int] | None = None, check_sizes: bool = True):
        self.known_topics = set(PAYLOAD_SIZES) if known_topics is None else set(known_topics)
        self.check_sizes = check_sizes
        self.counters = DecoderCounters()
        self._buf = bytearray()

    def feed(self, data: bytes) -> list[Frame]:
        buf = self._buf
        buf += data
        out: list[Frame] = []
        c = self.counters
        pos = 0
        n = len(buf)
        while True:
            start = buf.find(b"\xff\xfe", pos)
            if start < 0:
                # Keep a trailing FF: it may be the first half of a sync pair.
                keep = n - 1 if n > pos and buf[n - 1] == SYNC else n
                c.bytes_skipped += keep - pos
                pos = keep
                break
            c.bytes_skipped += start - pos
            pos = start
            if n - pos < HEADER_LEN:
                break
            len_lo, len_hi, cs_len = buf[pos + 2], buf[pos + 3], buf[pos + 4]
            length = len_lo | (len_hi << 8)
            if checksum(buf[pos + 2 : pos + 4]) != cs_len or length > MAX_PAYLOAD:
                c.bad_header_checksum += 1
                c.bytes_skipped += 1
                pos += 1
                continue
            end = pos + HEADER_LEN + length + FOOTER_LEN
            if end > n:
                break
            body = buf[pos + 5 : end - 1]
            if checksum(body) != buf[end - 1]:
                if _has_header(buf, pos + 2, end):
                    c.truncated += 1  # a new frame starts inside this one: it was cut short
                else:
                    c.bad_payload_checksum += 1
                c.bytes_skipped += 1
                pos += 1
                continue
            topic = body[0] | (body[1] << 8)
            # An unknown topic or a wrong size despite both checksums: count it, but resume one
            # byte later as for a bad checksum (8-bit checksums pass by chance on garbage, and a
            # real frame may start inside).
            if topic not in self.known_topics:
                c.unknown_topic += 1
                c.bytes_skipped += 1
                pos += 1
                continue
            if self.check_sizes and topic in PAYLOAD_SIZES and PAYLOAD_SIZES[topic] != length:
                c.wrong_size += 1
                c.bytes_skipped += 1
                pos += 1
                continue
            out.append(Frame(topic, bytes(body[2:])))
            c.frames += 1
            pos = end
        del buf[:pos]
        return out

    @property
    def pending(self) -> int:
        """Bytes buffered waiting for the rest of a frame."""
        return len(self._buf)

    def flush(self) -> None:
        """The stream ended (port closed): what is buffered can never complete; count and drop it."""
        if self._buf:
            if self._buf.find(b"\xff\xfe") >= 0:
                self.counters.truncated += 1
            self.counters.bytes_skipped += len(self._buf)
            self._buf.clear()
