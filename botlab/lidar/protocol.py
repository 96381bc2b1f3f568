"""The RPLidar A1/A2/A3 serial protocol: requests, response descriptors, and the scan packets, both ways.

Slamtec's protocol (the A-series "interface protocol and application notes"):

- a request is `A5 cmd` or, with a payload, `A5 cmd size payload checksum` (XOR of every byte before it);
- a response starts with a 7-byte descriptor `A5 5A len30|mode2 (little-endian) type`, then one
  answer (single mode) or answers of `len` bytes until the next request (multiple mode: scans);
- a standard-scan node is 5 bytes: quality<<2 | !S<<1 | S, angle_q6 (15 bits) << 1 | C=1, distance_q2;
- a (legacy) express-scan capsule is 84 bytes: two sync/checksum bytes, the start angle (q6, bit 15 =
  new scan), then 16 cabins of two distances (mm, 14 bits) and two angle offsets (q3). A capsule's 32
  angles are interpolated between its start angle and the next capsule's, so they are known one
  capsule late.

This module only turns bytes into values and values into bytes (the driver and the emulator share
it); it never reads a port. Angles are the device's: degrees, clockwise seen from above, 0 at the
front (the cable side's opposite). Distances are millimetres, 0 = no return.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

SYNC = 0xA5
SYNC2 = 0x5A
DESCRIPTOR_LEN = 7
NODE_LEN = 5
CAPSULE_LEN = 84
MEASUREMENTS_PER_CAPSULE = 32

# requests
STOP = 0x25
RESET = 0x40
SCAN = 0x20
FORCE_SCAN = 0x21
EXPRESS_SCAN = 0x82
GET_INFO = 0x50
GET_HEALTH = 0x52
GET_SAMPLERATE = 0x59
SET_MOTOR_PWM = 0xF0  # A2/A3 accessory board; A1 runs its motor from DTR

# response data types
TYPE_INFO = 0x04
TYPE_HEALTH = 0x06
TYPE_SAMPLERATE = 0x15
TYPE_SCAN = 0x81
TYPE_EXPRESS = 0x82

MODE_SINGLE = 0
MODE_MULTIPLE = 1

HEALTH_GOOD, HEALTH_WARNING, HEALTH_ERROR = 0, 1, 2
HEALTH_NAMES = {HEALTH_GOOD: "good", HEALTH_WARNING: "warning", HEALTH_ERROR: "error"}

DEFAULT_MOTOR_PWM = 660
EXPRESS_QUALITY = 0x2F  # express data carries no quality; Slamtec's SDK reports 47 for a return
MAX_MOTOR_PWM = 1023


class ProtocolError(ValueError):
    """Bytes that are not what the protocol says should be there."""


def request(cmd: int, payload: bytes = b"") -> bytes:
    """One request packet."""
    if not payload:
        return bytes((SYNC, cmd))
    body = bytes((SYNC, cmd, len(payload))) + payload
    checksum = 0
    for b in body:
        checksum ^= b
    return body + bytes((checksum,))


def motor_pwm_request(pwm: int) -> bytes:
    return request(SET_MOTOR_PWM, struct.pack("<H", max(0, min(MAX_MOTOR_PWM, int(pwm)))))


def express_scan_request() -> bytes:
    return request(EXPRESS_SCAN, bytes(5))  # working mode 0 (legacy express), reserved


def parse_request(buf: bytes | bytearray) -> tuple[int, bytes, int] | None:
    """The first request in `buf` as (cmd, payload, bytes consumed), skipping bytes before a sync;
    None when it is incomplete. A request with a bad checksum is consumed with cmd -1."""
    start = buf.find(bytes((SYNC,)))
    if start < 0:
        return (-1, b"", len(buf)) if buf else None
    if len(buf) < start + 2:
        return None
    cmd = buf[start + 1]
    if cmd < 0x80:  # commands from 0x80 up carry a payload: size, payload, checksum
        return cmd, b"", start + 2
    if len(buf) < start + 3:
        return None
    size = buf[start + 2]
    end = start + 3 + size + 1
    if len(buf) < end:
        return None
    body = bytes(buf[start:end - 1])
    checksum = 0
    for b in body:
        checksum ^= b
    if checksum != buf[end - 1]:
        return -1, b"", end
    return cmd, body[3:], end


@dataclass(frozen=True)
class Descriptor:
    length: int
    mode: int
    data_type: int


def encode_descriptor(length: int, mode: int, data_type: int) -> bytes:
    return bytes((SYNC, SYNC2)) + struct.pack("<I", (length & 0x3FFFFFFF) | (mode << 30)) + bytes((data_type,))


def parse_descriptor(data: bytes) -> Descriptor:
    if len(data) != DESCRIPTOR_LEN or data[0] != SYNC or data[1] != SYNC2:
        raise ProtocolError(f"not a response descriptor: {data.hex(' ') or 'nothing'}")
    word = struct.unpack_from("<I", data, 2)[0]
    return Descriptor(word & 0x3FFFFFFF, word >> 30, data[6])


@dataclass(frozen=True)
class DeviceInfo:
    model: int
    firmware: tuple[int, int]
    hardware: int
    serial: str

    @property
    def model_name(self) -> str:
        return {1: "A1", 2: "A2", 3: "A3"}.get(self.model >> 4, f"model 0x{self.model:02x}")

    def __str__(self) -> str:
        return (f"RPLidar {self.model_name} (model 0x{self.model:02x}) firmware {self.firmware[0]}.{self.firmware[1]:02d}"
                f" hardware {self.hardware} serial {self.serial}")


def encode_info(info: DeviceInfo) -> bytes:
    serial = bytes.fromhex(info.serial)
    return bytes((info.model, info.firmware[1], info.firmware[0], info.hardware)) + serial.ljust(16, b"\0")[:16]


def parse_info(data: bytes) -> DeviceInfo:
    if len(data) != 20:
        raise ProtocolError(f"device info is 20 bytes, got {len(data)}")
    return DeviceInfo(data[0], (data[2], data[1]), data[3], data[4:20].hex().upper())


@dataclass(frozen=True)
class Health:
    status: int
    error_code: int

    @property
    def name(self) -> str:
        return HEALTH_NAMES.get(self.status, f"unknown ({self.status})")


def encode_health(health: Health) -> bytes:
    return struct.pack("<BH", health.status, health.error_code)


def parse_health(data: bytes) -> Health:
    if len(data) != 3:
        raise ProtocolError(f"health is 3 bytes, got {len(data)}")
    status, code = struct.unpack("<BH", data)
    return Health(status, code)


# ---- standard scan -------------------------------------------------------------------------

def encode_node(new_scan: bool, quality: int, angle_deg: float, distance_mm: float) -> bytes:
    """One standard-scan node (angle to 1/64 degree, distance to 1/4 mm)."""
    s = 1 if new_scan else 0
    angle_q6 = int(round(angle_deg * 64.0)) % (360 * 64)
    dist_q2 = max(0, min(0xFFFF, int(round(distance_mm * 4.0))))
    return struct.pack("<BHH", ((quality & 0x3F) << 2) | ((1 - s) << 1) | s, (angle_q6 << 1) | 1, dist_q2)


def node_is_valid(b0: int, b1: int) -> bool:
    """The two check bits of a standard node: S and !S differ, and C is set."""
    return ((b0 ^ (b0 >> 1)) & 1) == 1 and (b1 & 1) == 1


def parse_node(data: bytes | bytearray, at: int = 0) -> tuple[bool, int, float, float]:
    """(new_scan, quality, angle_deg, distance_mm) of the node at `at`; ProtocolError on bad check bits."""
    b0, b1 = data[at], data[at + 1]
    if not node_is_valid(b0, b1):
        raise ProtocolError("standard node check bits wrong")
    angle_q6 = (b1 >> 1) | (data[at + 2] << 7)
    dist_q2 = data[at + 3] | (data[at + 4] << 8)
    return bool(b0 & 1), b0 >> 2, angle_q6 / 64.0, dist_q2 / 4.0


# ---- express scan --------------------------------------------------------------------------

@dataclass(frozen=True)
class Capsule:
    start_angle_deg: float
    new_scan: bool
    distances_mm: tuple[int, ...]   # 32
    offsets_q3: tuple[int, ...]     # 32, angle offsets in 1/8 degree (subtracted)


def _checksum(body: bytes | bytearray) -> int:
    c = 0
    for b in body:
        c ^= b
    return c


def encode_capsule(start_angle_deg: float, new_scan: bool, distances_mm, offsets_q3) -> bytes:
    """One 84-byte express capsule of 32 measurements."""
    if len(distances_mm) != MEASUREMENTS_PER_CAPSULE or len(offsets_q3) != MEASUREMENTS_PER_CAPSULE:
        raise ValueError("a capsule holds 32 measurements")
    angle_q6 = int(round(start_angle_deg * 64.0)) % (360 * 64)
    body = bytearray(struct.pack("<H", angle_q6 | (0x8000 if new_scan else 0)))
    for c in range(16):
        d1, d2 = (max(0, min(0x3FFF, int(round(distances_mm[2 * c + k])))) for k in (0, 1))
        o1, o2 = (max(0, min(63, int(offsets_q3[2 * c + k]))) for k in (0, 1))
        body += struct.pack("<HHB", (d1 << 2) | (o1 >> 4), (d2 << 2) | (o2 >> 4), (o1 & 0xF) | ((o2 & 0xF) << 4))
    cs = _checksum(body)
    return bytes((0xA0 | (cs & 0xF), 0x50 | (cs >> 4))) + bytes(body)


def capsule_sync_ok(b0: int, b1: int) -> bool:
    return (b0 >> 4) == 0xA and (b1 >> 4) == 0x5


def parse_capsule(data: bytes | bytearray, at: int = 0) -> Capsule:
    """The capsule at `at`; ProtocolError on a bad sync or checksum."""
    b0, b1 = data[at], data[at + 1]
    if not capsule_sync_ok(b0, b1):
        raise ProtocolError("express capsule sync nibbles wrong")
    body = data[at + 2:at + CAPSULE_LEN]
    if _checksum(body) != ((b0 & 0xF) | ((b1 & 0xF) << 4)):
        raise ProtocolError("express capsule checksum wrong")
    start = struct.unpack_from("<H", body, 0)[0]
    dists: list[int] = []
    offs: list[int] = []
    for c in range(16):
        w1, w2, o = struct.unpack_from("<HHB", body, 2 + 5 * c)
        dists += [w1 >> 2, w2 >> 2]
        offs += [(o & 0xF) | ((w1 & 0x3) << 4), (o >> 4) | ((w2 & 0x3) << 4)]
    return Capsule((start & 0x7FFF) / 64.0, bool(start & 0x8000), tuple(dists), tuple(offs))


def capsule_angles(capsule: Capsule, next_capsule: Capsule) -> list[float]:
    """The 32 measurement angles of `capsule` (degrees in [0, 360)), from its start angle and the next one's."""
    diff = next_capsule.start_angle_deg - capsule.start_angle_deg
    if diff < 0:
        diff += 360.0
    step = diff / MEASUREMENTS_PER_CAPSULE
    return [(capsule.start_angle_deg + step * k - capsule.offsets_q3[k] / 8.0) % 360.0
            for k in range(MEASUREMENTS_PER_CAPSULE)]
