"""An RPLidar (A2-like) behind a pseudo-terminal, fed by the simulator's lidar raycasts.

`RPLidarEmulator` is the device: it answers the serial protocol (stop, reset, get info, get health,
get sample rate, scan, express scan, motor PWM) and, while scanning with its motor running, streams
each revolution the simulator casts (`feed`) as standard nodes or express capsules over the next
revolution's time, in the device's own order (clockwise angles from 0). It has the interface of the
virtual board (write / read / in_waiting), so `PtyBoard` puts it on a pty; `PtyRPLidar` adds
unplugging and plugging back in at the same path.

Faults, for the driver's tests:
- `corrupt_prob` / `inject("corrupt")`: flip bits in a packet. An express capsule gets one flipped
  payload bit (its checksum catches it); a standard node also gets its check bit flipped, because its
  two check bits are all the standard format has, and a flip elsewhere is undetectable by any driver;
- `cut_prob` / `inject("cut")`: send only the first bytes of a packet;
- `stall("until_reset")`: stop mid-scan and ignore requests until a RESET; `stall("dead")`: never
  answer again (the motor board still takes PWM commands);
- `PtyRPLidar.unplug()` / `replug()`: the port disappears and comes back (the device powers up idle).
"""

from __future__ import annotations

import threading
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from botlab.lidar import protocol as p
from botlab.sim.pty_board import PtyBoard

BANNER = b"RP LIDAR System.\r\nFirmware Ver 1.29 - rtm, HW Ver 7\r\nModel: 28\r\n"


@dataclass(frozen=True)
class RPLidarEmulatorParams:
    model: int = 0x28                # A2
    firmware: tuple[int, int] = (1, 29)
    hardware: int = 7
    serial: str = "B0A1C2D3E4F5061728394A5B6C7D8E9F"
    health_status: int = p.HEALTH_GOOD
    health_error_code: int = 0
    corrupt_prob: float = 0.0        # per packet
    cut_prob: float = 0.0            # per packet
    quality: int = 47                # reported for a return (standard scan)


@dataclass
class EmulatorCounters:
    requests: dict[int, int] = field(default_factory=dict)
    bad_requests: int = 0
    revolutions_fed: int = 0
    revolutions_sent: int = 0
    packets_sent: int = 0
    packets_corrupted: int = 0
    packets_cut: int = 0
    motor_stops: int = 0             # SET_MOTOR_PWM 0 while the motor ran


class RPLidarEmulator:
    def __init__(self, params: RPLidarEmulatorParams | None = None, rng: np.random.Generator | None = None):
        self.params = params or RPLidarEmulatorParams()
        self.rng = rng or np.random.default_rng(0)
        self.counters = EmulatorCounters()
        self.motor_pwm = 0
        self.mode: str | None = None          # None, "standard", "express"
        self.stalled: str | None = None       # None, "until_reset", "dead"
        self.health = p.Health(self.params.health_status, self.params.health_error_code)
        self.truth: deque = deque(maxlen=64)  # (cw angles deg, distances mm) of each revolution sent
        self._forced: deque[str] = deque()
        self._in = bytearray()
        self._out = bytearray()
        self._schedule: deque[tuple[int, bytes]] = deque()   # (due utime, packet)
        self._express_queue: list[tuple[float, float, int]] = []  # (angle, distance, due) awaiting a capsule
        self._first_revolution = False

    # ---- the byte interface (VirtualBoard's) ----
    @property
    def in_waiting(self) -> int:
        return len(self._out)

    def read(self, n: int) -> bytes:
        data = bytes(self._out[:n])
        del self._out[:n]
        return data

    def write(self, data: bytes) -> int:
        self._in += data
        while True:
            parsed = p.parse_request(self._in)
            if parsed is None:
                break
            cmd, payload, used = parsed
            del self._in[:used]
            self._handle(cmd, payload)
        return len(data)

    @property
    def motor_running(self) -> bool:
        return self.motor_pwm > 0

    # ---- faults ----
    def inject(self, kind: str, count: int = 1) -> None:
        if kind not in ("corrupt", "cut"):
            raise ValueError("inject corrupt or cut")
        self._forced.extend([kind] * count)

    def stall(self, how: str = "until_reset") -> None:
        if how not in ("until_reset", "dead"):
            raise ValueError("stall until_reset or dead")
        self.stalled = how
        self._idle()

    def power_cycle(self) -> None:
        """Unplugged: everything stops; it powers up idle, motor off."""
        self._idle()
        self.motor_pwm = 0
        self._in.clear()
        self._out.clear()
        self.stalled = None

    # ---- requests ----
    def _handle(self, cmd: int, payload: bytes) -> None:
        if cmd < 0:
            self.counters.bad_requests += 1
            return
        self.counters.requests[cmd] = self.counters.requests.get(cmd, 0) + 1
        if cmd == p.SET_MOTOR_PWM and len(payload) == 2:
            pwm = int.from_bytes(payload, "little")
            if pwm == 0 and self.motor_pwm > 0:
                self.counters.motor_stops += 1
            self.motor_pwm = pwm
            return
        if self.stalled == "dead" or (self.stalled == "until_reset" and cmd != p.RESET):
            return
        if cmd == p.STOP:
            self._idle()
        elif cmd == p.RESET:
            self._idle()
            self.stalled = None
            self._out += BANNER
        elif cmd == p.GET_INFO:
            info = p.DeviceInfo(self.params.model, self.params.firmware, self.params.hardware, self.params.serial)
            self._out += p.encode_descriptor(20, p.MODE_SINGLE, p.TYPE_INFO) + p.encode_info(info)
        elif cmd == p.GET_HEALTH:
            self._out += p.encode_descriptor(3, p.MODE_SINGLE, p.TYPE_HEALTH) + p.encode_health(self.health)
        elif cmd == p.GET_SAMPLERATE:
            self._out += p.encode_descriptor(4, p.MODE_SINGLE, p.TYPE_SAMPLERATE) + bytes((0xF4, 0x01, 0xFA, 0x00))
        elif cmd in (p.SCAN, p.FORCE_SCAN):
            self._start("standard")
        elif cmd == p.EXPRESS_SCAN:
            self._start("express")

    def _start(self, mode: str) -> None:
        self._idle()
        self.mode = mode
        self._first_revolution = True
        if mode == "standard":
            self._out += p.encode_descriptor(p.NODE_LEN, p.MODE_MULTIPLE, p.TYPE_SCAN)
        else:
            self._out += p.encode_descriptor(p.CAPSULE_LEN, p.MODE_MULTIPLE, p.TYPE_EXPRESS)

    def _idle(self) -> None:
        self.mode = None
        self._schedule.clear()
        self._express_queue.clear()

    # ---- scans ----
    def feed(self, scan) -> None:
        """A revolution cast by the simulator (a lidar_t: counter-clockwise thetas, per-ray times), to be
        sent over the next revolution's time; ignored unless scanning with the motor running."""
        if self.mode is None or self.stalled or not self.motor_running or scan.num_ranges < 2:
            return
        self.counters.revolutions_fed += 1
        times = np.asarray(scan.times, dtype=np.int64)
        n = len(times)
        period = (int(times[-1]) - int(times[0])) * n // (n - 1)
        cw = (360.0 - np.degrees(np.asarray(scan.thetas, dtype=np.float64))) % 360.0
        cw = np.round(cw * 64.0) / 64.0 % 360.0  # the device's angle resolution
        order = np.argsort(cw, kind="stable")
        angles = cw[order]
        dist = np.asarray(scan.ranges, dtype=np.float64)[order] * 1000.0
        dist = np.where(np.isfinite(dist) & (dist > 0), dist, 0.0)
        due = int(times[-1]) + (period * np.arange(1, n + 1)) // n
        start = 0
        if self._first_revolution:  # a scan starts wherever the head happens to be
            start = int(self.rng.integers(0, n // 2))
            self._first_revolution = False
        self.truth.append((angles.copy(), dist.copy()))
        self.counters.revolutions_sent += 1
        q = self.params.quality
        for i in range(start, n):
            if self.mode == "standard":
                node = p.encode_node(i == 0, q if dist[i] > 0 else 0, angles[i], dist[i])
                self._schedule.append((int(due[i]), node))
            else:
                self._express_queue.append((float(angles[i]), float(np.round(dist[i])), int(due[i])))
        if self.mode == "express":
            self._pack_capsules()

    def _pack_capsules(self) -> None:
        q = self._express_queue
        k = p.MEASUREMENTS_PER_CAPSULE
        while len(q) > k:
            start = q[0][0]
            span = (q[k][0] - start) % 360.0
            offsets = []
            for j in range(k):
                nominal = start + span * j / k
                offsets.append(int(max(0, min(63, round(((nominal - q[j][0] + 180.0) % 360.0 - 180.0) * 8.0)))))
            capsule = p.encode_capsule(start, False, [m[1] for m in q[:k]], offsets)
            self._schedule.append((q[k - 1][2], capsule))
            del q[:k]

    def step_to(self, utime: int) -> None:
        """Send the packets due by `utime` (with the faults asked for)."""
        while self._schedule and self._schedule[0][0] <= utime:
            _, packet = self._schedule.popleft()
            self._out += self._damage(packet)
            self.counters.packets_sent += 1

    def _damage(self, packet: bytes) -> bytes:
        prm = self.params
        kind = self._forced.popleft() if self._forced else None
        if kind is None and prm.corrupt_prob > 0 and self.rng.random() < prm.corrupt_prob:
            kind = "corrupt"
        if kind is None and prm.cut_prob > 0 and self.rng.random() < prm.cut_prob:
            kind = "cut"
        if kind == "corrupt":
            self.counters.packets_corrupted += 1
            data = bytearray(packet)
            if len(data) == p.NODE_LEN:
                data[1] ^= 0x01
                data[int(self.rng.integers(1, p.NODE_LEN))] ^= 1 << int(self.rng.integers(1, 8))
            else:
                data[int(self.rng.integers(2, len(data)))] ^= 1 << int(self.rng.integers(0, 8))
            return bytes(data)
        if kind == "cut":
            self.counters.packets_cut += 1
            return packet[:int(self.rng.integers(1, len(packet)))]
        return packet


class PtyRPLidar:
    """The emulator on a pty (at `link` when given), which can be unplugged and plugged back in
    (from another thread too: pumping and plugging are serialised)."""

    def __init__(self, emulator: RPLidarEmulator, link: str | None = None):
        self.emulator = emulator
        self.link = link
        self.pty: PtyBoard | None = PtyBoard(emulator, link=link)
        self.unplugs = 0
        self._lock = threading.Lock()

    @property
    def path(self) -> str:
        return self.link or (self.pty.path if self.pty else "")

    @property
    def master(self) -> int:
        pty = self.pty
        return pty.master if pty else -1

    def pump_in(self) -> int:
        with self._lock:
            return self.pty.pump_in() if self.pty else 0

    def pump_out(self) -> int:
        with self._lock:
            return self.pty.pump_out() if self.pty else 0

    def unplug(self) -> None:
        with self._lock:
            if self.pty is not None:
                self.pty.close()
                self.pty = None
                self.unplugs += 1
            self.emulator.power_cycle()

    def replug(self) -> None:
        with self._lock:
            if self.pty is None:
                self.pty = PtyBoard(self.emulator, link=self.link)

    def close(self) -> None:
        with self._lock:
            if self.pty is not None:
                self.pty.close()
                self.pty = None
