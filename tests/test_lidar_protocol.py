"""RPLidar protocol, stream parser and revolution assembly, on bytes made here (no port)."""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest

from botlab.channels import F24, W20
from botlab.lidar import protocol as p
from botlab.lidar.assembly import ScanAssembler, lidar_message
from botlab.lidar.stream import Measurement, ScanStream
from botlab.sim.rplidar_pty import RPLidarEmulator, RPLidarEmulatorParams
from botlab.msgs.mbot_lcm_msgs import lidar_t


def test_request_checksum_is_the_xor_of_every_byte_before_it() -> None:
    assert p.request(p.STOP) == b"\xa5\x25"
    pkt = p.motor_pwm_request(660)
    assert pkt[:3] == bytes((0xA5, 0xF0, 2)) and struct.unpack("<H", pkt[3:5])[0] == 660
    assert pkt[5] == 0xA5 ^ 0xF0 ^ 2 ^ pkt[3] ^ pkt[4]
    assert p.parse_request(pkt) == (p.SET_MOTOR_PWM, pkt[3:5], 6)
    assert p.parse_request(b"\x00\x00" + p.request(p.GET_HEALTH)) == (p.GET_HEALTH, b"", 4)
    assert p.parse_request(pkt[:-1] + bytes((pkt[-1] ^ 1,)))[0] == -1
    assert p.parse_request(pkt[:4]) is None


def test_descriptor_info_and_health_round_trip() -> None:
    d = p.parse_descriptor(p.encode_descriptor(84, p.MODE_MULTIPLE, p.TYPE_EXPRESS))
    assert d == p.Descriptor(84, p.MODE_MULTIPLE, p.TYPE_EXPRESS)
    with pytest.raises(p.ProtocolError):
        p.parse_descriptor(b"\xa5\x00" + bytes(5))
    info = p.DeviceInfo(0x18, (1, 29), 7, "00112233445566778899AABBCCDDEEFF")
    assert p.parse_info(p.encode_info(info)) == info and info.model_name == "A1"
    assert p.parse_health(p.encode_health(p.Health(2, 0x8001))) == p.Health(2, 0x8001)


def test_standard_node_round_trip_and_check_bits() -> None:
    node = p.encode_node(True, 47, 123.453125, 1234.25)
    assert p.parse_node(node) == (True, 47, 123.453125, 1234.25)
    assert not p.parse_node(p.encode_node(False, 10, 0.0, 0.0))[0]
    bad = bytearray(node)
    bad[1] ^= 1
    with pytest.raises(p.ProtocolError):
        p.parse_node(bad)


def _reference_capsule_angles(start: float, nxt: float, offsets_q3) -> list[float]:
    """Slamtec's integer arithmetic (q8 start angles, q16 steps, q3 offsets), for comparison."""
    a_q8, b_q8 = int(round(start * 64)) << 2, int(round(nxt * 64)) << 2
    diff = b_q8 - a_q8 + (360 << 8 if a_q8 > b_q8 else 0)
    inc_q16, cur = diff << 3, a_q8 << 8
    out = []
    for off in offsets_q3:
        out.append(((cur - (off << 13)) >> 10) / 64.0 % 360.0)
        cur += inc_q16
    return out


def test_express_capsule_round_trip_and_angles_match_the_sdk_arithmetic() -> None:
    rng = np.random.default_rng(3)
    dists = rng.integers(0, 16000, 32).tolist()
    offs = rng.integers(0, 64, 32).tolist()
    raw = p.encode_capsule(350.5, True, dists, offs)
    assert len(raw) == p.CAPSULE_LEN
    cap = p.parse_capsule(raw)
    assert cap.new_scan and cap.start_angle_deg == 350.5
    assert list(cap.distances_mm) == dists and list(cap.offsets_q3) == offs
    nxt = p.parse_capsule(p.encode_capsule(10.25, False, dists, offs))
    ours = p.capsule_angles(cap, nxt)
    ref = _reference_capsule_angles(350.5, 10.25, offs)
    assert np.allclose(np.unwrap(np.radians(ours)), np.unwrap(np.radians(ref)), atol=math.radians(1 / 32))
    bad = bytearray(raw)
    bad[40] ^= 0x10
    with pytest.raises(p.ProtocolError, match="checksum"):
        p.parse_capsule(bad)


def _emulated_bytes(express: bool, revolutions: int = 12, **faults) -> tuple[bytes, RPLidarEmulator, list]:
    """What the emulator sends for `revolutions` revolutions of a known scan (360 rays at 1 degree)."""
    emu = RPLidarEmulator(RPLidarEmulatorParams(**faults), np.random.default_rng(5))
    emu.write(p.motor_pwm_request(660) + (p.express_scan_request() if express else p.request(p.SCAN)))
    emu.read(p.DESCRIPTOR_LEN)
    n = 360
    ranges = 1.0 + 0.5 * np.abs(np.sin(np.arange(n) / 20.0))
    for k in range(revolutions):
        m = lidar_t()
        m.num_ranges = n
        m.thetas = (np.arange(n) * np.pi / 180).tolist()
        m.ranges = ranges.tolist()
        m.times = (k * 100_000 + np.arange(n) * 100_000 // n).tolist()
        m.intensities = [47.0] * n
        emu.feed(m)
    emu.step_to(10 ** 12)
    return emu.read(10 ** 8), emu, [ranges]


def _truth_mm(angle_cw_deg: float, ranges) -> float:
    ccw = round((360.0 - angle_cw_deg) % 360.0) % 360
    return ranges[ccw] * 1000.0


@pytest.mark.parametrize("express", [False, True])
def test_stream_is_the_same_whatever_the_chunks(express: bool) -> None:
    data, _, _ = _emulated_bytes(express, corrupt_prob=0.01, cut_prob=0.01)
    whole = ScanStream(express)
    expected = whole.feed(data)
    chunked = ScanStream(express)
    rng = np.random.default_rng(0)
    got, i = [], 0
    while i < len(data):
        j = i + int(rng.integers(1, 300))
        got += chunked.feed(data[i:j])
        i = j
    assert got == expected and chunked.counters == whole.counters


@pytest.mark.parametrize("express", [False, True])
def test_clean_stream_gives_every_ray_at_its_true_angle_and_range(express: bool) -> None:
    data, emu, (ranges,) = _emulated_bytes(express)
    stream = ScanStream(express)
    ms = stream.feed(data)
    assert stream.counters.bad_packets == 0 and stream.counters.bytes_dropped == 0
    assert len(ms) > 10 * 360 - (32 if express else 0)
    tol = 1.0 if express else 0.25
    for m in ms:
        assert abs(m.angle_deg - round(m.angle_deg)) < 1e-6
        assert abs(m.distance_mm - _truth_mm(m.angle_deg, ranges)) <= tol


@pytest.mark.parametrize("express", [False, True])
def test_corrupt_and_cut_packets_are_dropped_and_counted(express: bool) -> None:
    data, emu, (ranges,) = _emulated_bytes(express, revolutions=30, corrupt_prob=0.02, cut_prob=0.02)
    stream = ScanStream(express)
    ms = stream.feed(data)
    c = emu.counters
    assert c.packets_corrupted > 3 and c.packets_cut > 3
    # every damaged packet costs a resynchronisation (two close together may share one)
    assert stream.counters.bad_packets >= 0.8 * (c.packets_corrupted + c.packets_cut)
    assert stream.counters.bytes_dropped > 0
    tol = 1.0 if express else 0.25
    wrong = [m for m in ms if abs(m.angle_deg - round(m.angle_deg)) > 1e-6
             or abs(m.distance_mm - _truth_mm(m.angle_deg, ranges)) > tol]
    assert len(wrong) <= 0.002 * len(ms), wrong[:5]
    assert len(ms) > 0.9 * 28 * 360


def test_assembly_one_message_per_revolution_in_each_profile() -> None:
    def rev(start_flag=True):
        return [Measurement(float(a), 1000.0 + a, 47, start_flag and a == 0) for a in range(0, 360, 2)]

    for profile in (F24, W20):
        asm = ScanAssembler(profile, min_rays=50)
        assert asm.add(rev()[90:], 1_000_000) == []  # a partial first revolution
        out = asm.add(rev(), 1_100_000) + asm.add(rev(), 1_200_000) + asm.add(rev()[:1], 1_300_000)
        assert len(out) == 2 and asm.counters.partial_dropped == 1
        msg = out[0]
        assert msg.num_ranges == 180 and msg.utime == 1_100_000
        thetas = np.asarray(msg.thetas)
        if profile is F24:  # counter-clockwise, increasing, per-ray times
            assert np.all(np.diff(thetas) > 0) and len(set(msg.times)) == 180
            # device angle a (clockwise) is 2pi - a counter-clockwise; its range travels with it
            i = int(np.argmin(np.abs(thetas - math.radians(360 - 90))))
            assert msg.ranges[i] == pytest.approx(1.090)
        else:  # clockwise, 2pi down to 0, one time
            assert np.all(np.diff(thetas) < 0) and set(msg.times) == {1_100_000}
            i = int(np.argmin(np.abs(thetas - math.radians(90))))
            assert msg.ranges[i] == pytest.approx(1.090)
        assert max(msg.times) < 1_200_000


def test_short_revolutions_are_dropped_and_keep_every_decimates() -> None:
    asm = ScanAssembler(F24, min_rays=100, keep_every=3)
    rev = [Measurement(float(a), 500.0, 47, a == 0) for a in range(360)]
    out = asm.add(rev, 0) + asm.add(rev, 100) + asm.add(rev[:20] + rev[:1], 200)
    assert [m.num_ranges for m in out] == [120, 120]  # the first began at a revolution start: complete
    assert asm.counters.short_dropped == 1
    single = lidar_message([10.0], [0.0], [0], [5], F24)
    assert single.ranges == [0.0] and single.intensities == [0.0]
