"""Turn the bytes of a running scan into measurements, dropping (and counting) what is damaged.

A serial link loses and flips bytes. The standard scan's nodes carry only two check bits, so a
node is taken only when the node after it also has good check bits and an angle a little ahead
(a misaligned read, whose 'angles' are other fields and barely move, rarely passes both); otherwise one byte is dropped
and the search goes on. Express capsules carry a checksum; a capsule whose successor is missing
(its angles could not be interpolated honestly) is dropped rather than guessed.

Every drop is counted in `StreamCounters`: `bad_packets` counts resynchronisations (a run of
dropped bytes is one), `bytes_dropped` the bytes thrown away.
"""

from __future__ import annotations

from dataclasses import dataclass

from botlab.lidar import protocol as p

FAR_NODES_TO_JUMP = 3   # after a gap, the stream is believed once this many nodes agree
MAX_NODE_STEP_DEG = 20.0  # the next node is ahead, by at most this much (a few rays lost in between)


@dataclass
class StreamCounters:
    measurements: int = 0
    bad_packets: int = 0       # resynchronisations: corrupt, cut or misaligned packets
    bytes_dropped: int = 0
    capsules_dropped: int = 0  # express capsules lost in a gap (no angles for their measurements)


@dataclass(frozen=True)
class Measurement:
    angle_deg: float     # device angle, clockwise, [0, 360)
    distance_mm: float   # 0: no return
    quality: int
    new_scan: bool       # the device's start-of-revolution flag (standard scan only)


class ScanStream:
    """Feed bytes in, get measurements out; `express` picks the packet format."""

    def __init__(self, express: bool):
        self.express = express
        self.counters = StreamCounters()
        self._buf = bytearray()
        self._resyncing = False
        self._prev_capsule: p.Capsule | None = None
        self._capsule_span: float | None = None  # degrees a capsule covers, once seen
        self._last_angle: float | None = None
        self._far = 0  # self-consistent nodes in a row that are far from the last one taken

    def reset(self) -> None:
        """Forget partial data (after a restart of the scan)."""
        self._buf.clear()
        self._resyncing = False
        self._prev_capsule = None
        self._last_angle = None

    def feed(self, data: bytes) -> list[Measurement]:
        self._buf += data
        out = self._express() if self.express else self._standard()
        self.counters.measurements += len(out)
        return out

    def _drop(self, n: int = 1) -> None:
        self.counters.bytes_dropped += n
        if not self._resyncing:
            self.counters.bad_packets += 1
            self._resyncing = True

    def _standard(self) -> list[Measurement]:
        buf, out, i = self._buf, [], 0
        n = p.NODE_LEN
        while len(buf) - i >= 2 * n:
            if p.node_is_valid(buf[i], buf[i + 1]) and p.node_is_valid(buf[i + n], buf[i + n + 1]):
                new_scan, quality, angle, dist = p.parse_node(buf, i)
                next_angle = p.parse_node(buf, i + n)[2]
                if angle < 360.0 and 0.0 < (next_angle - angle) % 360.0 <= MAX_NODE_STEP_DEG \
                        and self._follows(angle, new_scan):
                    out.append(Measurement(angle, dist, quality, new_scan))
                    self._last_angle = angle
                    self._resyncing = False
                    i += n
                    continue
            self._drop()
            i += 1
        del buf[:i]
        return out

    def _follows(self, angle: float, new_scan: bool) -> bool:
        """Does a node at `angle` plausibly come after the last one taken? A revolution starts where the
        angle wraps (a start flag further on is damage); a node far from the last one is taken only when
        the stream keeps arriving there (after a real gap, not a chance match in noise)."""
        last = self._last_angle
        if last is None:
            return True
        if new_scan and not angle < last - 180.0:
            return False
        if 0.0 < (angle - last) % 360.0 <= MAX_NODE_STEP_DEG:
            self._far = 0
            return True
        self._far += 1
        if self._far >= FAR_NODES_TO_JUMP:
            self._far = 0
            return True
        return False

    def _express(self) -> list[Measurement]:
        buf, out, i = self._buf, [], 0
        n = p.CAPSULE_LEN
        while len(buf) - i >= n:
            try:
                capsule = p.parse_capsule(buf, i)
            except p.ProtocolError:
                self._drop()
                i += 1
                continue
            self._resyncing = False
            i += n
            out += self._finish_previous(capsule)
            self._prev_capsule = capsule
        del buf[:i]
        return out

    def _finish_previous(self, capsule: p.Capsule) -> list[Measurement]:
        prev = self._prev_capsule
        if prev is None or capsule.new_scan:
            return []
        span = (capsule.start_angle_deg - prev.start_angle_deg) % 360.0
        if self._capsule_span is not None and span > 1.6 * self._capsule_span:
            self.counters.capsules_dropped += 1  # a capsule went missing in between
            return []
        self._capsule_span = span if self._capsule_span is None else 0.8 * self._capsule_span + 0.2 * span
        angles = p.capsule_angles(prev, capsule)
        return [Measurement(a, float(d), p.EXPRESS_QUALITY if d else 0, False) for a, d in zip(angles, prev.distances_mm)]
