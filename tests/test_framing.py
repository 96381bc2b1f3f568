"""Framing and payloads of the serial link: round trips, resync after garbage, exact counters.

The fuzz tests build streams whose content is known (valid frames, garbage free of
sync bytes, and each kind of corrupted frame), so every counter has an exact expected
value; a megabyte stream of unrestricted random bytes is checked against a slow,
plainly written reference decoder and for conservation of bytes.
"""

from __future__ import annotations

import random
import struct

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from firmware_bridge import payloads, topics as T
from firmware_bridge.framing import FrameDecoder, checksum, encode_frame

KNOWN = sorted(T.PAYLOAD_SIZES)


def test_checksum_definition():
    assert checksum(b"") == 255
    assert checksum(bytes([1, 2])) == 252
    assert checksum(bytes([200, 100])) == 255 - (300 % 256)


def test_encode_frame_layout_matches_compat():
    payload = bytes(range(20))
    f = encode_frame(230, payload)
    assert f[:2] == b"\xff\xfe"
    assert f[2] == 20 and f[3] == 0
    assert f[4] == 255 - (20 % 256)
    assert f[5] == 230 and f[6] == 0
    assert f[7:-1] == payload
    assert f[-1] == 255 - ((230 + sum(payload)) % 256)
    assert len(f) == 8 + 20


@pytest.mark.parametrize("topic", KNOWN)
def test_payload_roundtrip_every_topic(topic):
    rnd = random.Random(topic)
    layout = payloads.LAYOUTS[topic]
    # Build a random valid tuple from the struct's own format.
    fmt = layout.struct.format
    raw = bytes(rnd.getrandbits(8) for _ in range(layout.struct.size))
    values = list(struct.unpack(fmt, raw))
    values = [0.5 * i if isinstance(v, float) else v for i, v in enumerate(values)]  # avoid NaN
    packed = struct.pack(fmt, *values)
    msg = payloads.unpack(topic, packed)
    assert isinstance(msg, layout.msg_type)
    assert payloads.pack(topic, msg) == packed
    assert len(packed) == T.PAYLOAD_SIZES[topic]
    # The LCM message it became encodes (right field types and array sizes).
    assert type(msg).decode(msg.encode()).encode() == msg.encode()


def test_struct_sizes_of_compat():
    assert [T.PAYLOAD_SIZES[t] for t in (T.MBOT_TIMESYNC, T.MBOT_ODOMETRY, T.MBOT_VEL_CMD, T.MBOT_MOTOR_PWM_CMD,
                                         T.MBOT_MOTOR_VEL, T.MBOT_ENCODERS, T.MBOT_IMU, T.MBOT_ANALOG_IN)] == [
        8, 20, 20, 20, 20, 48, 76, 32]


def test_encoder_field_order():
    p = struct.pack("<q3q3ii", 7, 1, -2, 3, 4, -5, 6, 4545)
    m = payloads.unpack(T.MBOT_ENCODERS, p)
    assert (m.utime, list(m.ticks), list(m.delta_ticks), m.delta_time) == (7, [1, -2, 3], [4, -5, 6], 4545)


def test_wrong_payload_size_is_a_clear_error():
    with pytest.raises(payloads.PayloadError, match="expected 48"):
        payloads.unpack(T.MBOT_ENCODERS, b"\x00" * 20)
    with pytest.raises(payloads.PayloadError, match="no payload layout"):
        payloads.unpack(999, b"")


# ---------------------------------------------------------------- stream construction

_NO_FF = bytes(range(255)) + b"\xfe"  # translate table: 0xFF -> 0xFE


def _random_payload(rnd: random.Random, size: int, allow_ff: bool = True) -> bytes:
    data = rnd.randbytes(size)
    return data if allow_ff else data.translate(_NO_FF)


def _garbage(rnd: random.Random, n: int) -> bytes:
    """Random bytes with no 0xFF, so they can never start a frame."""
    return rnd.randbytes(n).translate(_NO_FF)


def _valid(rnd: random.Random) -> tuple[bytes, tuple[int, bytes]]:
    topic = rnd.choice(KNOWN)
    payload = _random_payload(rnd, T.PAYLOAD_SIZES[topic])
    return encode_frame(topic, payload), (topic, payload)


def _corrupt(rnd: random.Random, kind: str) -> bytes:
    """A corrupted frame whose bytes other than its sync pair contain no 0xFF."""
    while True:
        topic = rnd.choice(KNOWN)
        payload = _random_payload(rnd, T.PAYLOAD_SIZES[topic], allow_ff=False)
        if kind == "unknown":
            topic = rnd.choice([100, 202, 300, 0x1234])
        if kind == "wrong_size":
            payload = payload[: rnd.randint(0, len(payload) - 1)]
        f = bytearray(encode_frame(topic, payload))
        if kind == "header":
            f[4] = (f[4] + rnd.randint(1, 200)) % 255
        elif kind == "payload":
            f[-1] = (f[-1] + rnd.randint(1, 200)) % 255
        if 0xFF not in f[2:]:
            return bytes(f)


def _truncated(rnd: random.Random, following: bytes) -> bytes:
    """A frame cut short (its header intact), chosen so the cut cannot pass the checksum by accident."""
    while True:
        topic = rnd.choice(KNOWN)
        f = encode_frame(topic, _random_payload(rnd, T.PAYLOAD_SIZES[topic], allow_ff=False))
        if 0xFF in f[2:]:
            continue
        cut = f[: rnd.randint(7, len(f) - 5)]  # the next header lies wholly inside the cut frame
        joined = cut + following
        need = len(f)
        if len(joined) >= need and checksum(joined[5 : need - 1]) != joined[need - 1]:
            return cut


def build_stream(rnd: random.Random, n_items: int):
    """(stream bytes, expected frames, expected counters) from a random mix of items."""
    kinds = ["valid", "garbage", "header", "payload", "unknown", "wrong_size", "truncated"]
    items: list[tuple[str, bytes, tuple | None]] = []
    for _ in range(n_items):
        kind = rnd.choice(kinds)
        if kind == "valid":
            f, fr = _valid(rnd)
            items.append((kind, f, fr))
        elif kind == "garbage":
            items.append((kind, _garbage(rnd, rnd.randint(1, 40)), None))
        elif kind == "truncated":
            # A cut frame is recognisable as such when the next frame's header starts inside it.
            items.append((kind, b"", None))  # filled in once the next item is known
            f, fr = _valid(rnd)
            items.append(("valid", f, fr))
        else:
            items.append((kind, _corrupt(rnd, kind), None))
    # A tail of garbage, so every frame's full extent is in the stream (a cut frame at the very
    # end would, rightly, wait for more bytes).
    items.append(("garbage", _garbage(rnd, 300), None))
    for i in range(len(items) - 2, -1, -1):
        if items[i][0] == "truncated":
            following, j = b"", i + 1
            while len(following) < 200 and j < len(items):  # the tail garbage makes 200 always reachable
                following += items[j][1]
                j += 1
            items[i] = ("truncated", _truncated(rnd, following), None)
    expected = {"header": 0, "payload": 0, "unknown": 0, "wrong_size": 0, "truncated": 0}
    frames = []
    for kind, _, fr in items:
        if kind in expected:
            expected[kind] += 1
        if fr is not None:
            frames.append(fr)
    stream = b"".join(b for _, b, _ in items)
    return stream, frames, expected


def _feed_in_chunks(dec: FrameDecoder, stream: bytes, rnd: random.Random, max_chunk: int):
    out = []
    i = 0
    while i < len(stream):
        n = rnd.randint(1, max_chunk)
        out += dec.feed(stream[i : i + n])
        i += n
    return out


def _check(stream, frames, expected, dec, got):
    c = dec.counters
    assert [(f.topic, f.payload) for f in got] == frames
    assert c.frames == len(frames)
    assert c.bad_header_checksum == expected["header"]
    assert c.bad_payload_checksum == expected["payload"]
    assert c.unknown_topic == expected["unknown"]
    assert c.wrong_size == expected["wrong_size"]
    assert c.truncated == expected["truncated"]
    delivered = sum(len(p) + 8 for _, p in frames)
    assert c.bytes_skipped + delivered + dec.pending == len(stream)


@settings(max_examples=200, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n_items=st.integers(1, 60), max_chunk=st.integers(1, 300))
def test_fuzz_counters_exact(seed, n_items, max_chunk):
    rnd = random.Random(seed)
    stream, frames, expected = build_stream(rnd, n_items)
    dec = FrameDecoder()
    got = _feed_in_chunks(dec, stream, rnd, max_chunk)
    _check(stream, frames, expected, dec, got)
    assert dec.pending == 0


@given(data=st.binary(max_size=2000), chunk=st.integers(1, 64))
@settings(max_examples=300, deadline=None)
def test_arbitrary_bytes_never_crash_and_bytes_are_conserved(data, chunk):
    dec = FrameDecoder()
    got = []
    for i in range(0, len(data), chunk):
        got += dec.feed(data[i : i + chunk])
    dec.flush()
    assert dec.counters.bytes_skipped + sum(len(f.payload) + 8 for f in got) == len(data)
    assert dec.pending == 0


@pytest.mark.slow
def test_megabytes_of_structured_noise(capsys):
    rnd = random.Random(4)
    stream, frames, expected = build_stream(rnd, 40_000)
    assert len(stream) > 1_000_000
    dec = FrameDecoder()
    got = _feed_in_chunks(dec, stream, rnd, 4096)
    _check(stream, frames, expected, dec, got)
    assert len(frames) > 5000
    with capsys.disabled():
        print(f"\n{len(stream)} bytes, {len(frames)} valid frames, expected {expected}; got {dec.counters}")


# ---------------------------------------------------------------- unrestricted random bytes

def reference_decode(stream: bytes, known: set[int], sizes: dict[int, int]):
    """Slow, plainly written decoder with the same rules (the test's oracle)."""
    frames, counts = [], {"header": 0, "payload": 0, "unknown": 0, "wrong_size": 0, "truncated": 0}
    i, n = 0, len(stream)

    def header_ok(j, hi=n):
        return j + 4 < hi and stream[j] == 0xFF and stream[j + 1] == 0xFE and \
            255 - ((stream[j + 2] + stream[j + 3]) % 256) == stream[j + 4]

    while i + 1 < n:
        if not (stream[i] == 0xFF and stream[i + 1] == 0xFE):
            i += 1
            continue
        if i + 7 > n:
            break
        length = stream[i + 2] + 256 * stream[i + 3]
        if not header_ok(i) or length > 255:
            counts["header"] += 1
            i += 1
            continue
        end = i + 8 + length
        if end > n:
            break
        body = stream[i + 5 : end - 1]
        if 255 - (sum(body) % 256) != stream[end - 1]:
            if any(header_ok(j, end) for j in range(i + 2, end)):
                counts["truncated"] += 1
            else:
                counts["payload"] += 1
            i += 1
            continue
        topic = body[0] + 256 * body[1]
        if topic not in known:
            counts["unknown"] += 1
            i += 1
        elif sizes[topic] != length:
            counts["wrong_size"] += 1
            i += 1
        else:
            frames.append((topic, bytes(body[2:])))
            i = end
    return frames, counts


def test_megabytes_of_random_bytes_mixed_with_frames_match_reference(capsys):
    rnd = random.Random(11)
    parts, inserted = [], []
    total = 0
    while total < 2_000_000:
        g = rnd.randbytes(rnd.randint(0, 400))
        # Sprinkle sync pairs into the garbage so the header/payload checks are exercised.
        if rnd.random() < 0.5:
            k = rnd.randint(0, max(0, len(g) - 2))
            g = g[:k] + b"\xff\xfe" + g[k + 2 :]
        if rnd.random() < 0.3:  # a plausible header: the payload checks are exercised too
            n = rnd.randint(0, 120)
            g += b"\xff\xfe" + bytes((n, 0, 255 - n)) + rnd.randbytes(rnd.randint(0, 150))
        f, fr = _valid(rnd)
        parts += [g, f]
        inserted.append(fr)
        total += len(g) + len(f)
    stream = b"".join(parts)
    dec = FrameDecoder()
    got = [(f.topic, f.payload) for f in _feed_in_chunks(dec, stream, rnd, 8192)]
    ref_frames, ref = reference_decode(stream, set(T.PAYLOAD_SIZES), T.PAYLOAD_SIZES)
    assert got == ref_frames
    c = dec.counters
    assert (c.bad_header_checksum, c.bad_payload_checksum, c.unknown_topic, c.wrong_size, c.truncated) == (
        ref["header"], ref["payload"], ref["unknown"], ref["wrong_size"], ref["truncated"])
    # Every inserted valid frame came out, in order (garbage may add none: checked by subsequence).
    it = iter(got)
    assert all(fr in it for fr in inserted)
    assert c.bad_header_checksum > 100 and c.bad_payload_checksum + c.truncated > 10
    dec.flush()
    assert c.bytes_skipped + sum(len(p) + 8 for _, p in got) == len(stream)
    with capsys.disabled():
        print(f"\n{len(stream)} bytes, {len(inserted)} valid frames inserted, {len(got)} decoded; counters "
              f"(= reference decoder): {c}")


def test_resync_after_garbage_and_split_frame():
    f = encode_frame(T.MBOT_TIMESYNC, payloads.timesync(123))
    dec = FrameDecoder()
    assert dec.feed(b"\x00\xff\xff\xfe\x01" + f[:3]) == []
    out = dec.feed(f[3:] + f)
    assert [payloads.unpack(x.topic, x.payload).utime for x in out] == [123, 123]
    assert dec.counters.bad_header_checksum == 1
