"""OdometryInput: the SLAM node's odometry intake, kept continuous across odometry resets and board restarts.

Raw odometry samples are checked (duplicates, out of order, non-finite), then re-based: a
sample that is not a motion from the previous one (the pending MBOT_ODOMETRY_RESET taking
effect, or a step faster than a robot can move over the usual gap between samples) is read as
no motion, and from there on raw odometry is composed onto the last continuous pose. The
continuous poses go into a PoseBuffer, which is what SLAM places its scans with.
"""

from __future__ import annotations

import logging
import math
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np

from botlab.geometry import compose, inverse
from botlab.slam.odometry_buffer import PoseBuffer

_log = logging.getLogger(__name__)

ODOMETRY_GAPS_KEPT = 25
"""The jump check takes the median of this many recent gaps between odometry samples as the usual one."""

Pose = tuple[float, float, float]


@dataclass(frozen=True)
class OdometrySample:
    """One accepted odometry sample: its raw pose, its continuous (re-based) pose, and whether it was stored."""

    utime: int
    raw: Pose
    pose: Pose
    stored: bool


class OdometryInput:
    """Odometry samples in, continuous poses out (`poses`); counts into `stats` (the node's counters:
    odometry_received, _duplicates, _out_of_order, _invalid, _jumps, odometry_resets_received, _invalid)."""

    def __init__(self, stats: dict[str, int], *, jump_speed: float, jump_turn_rate: float,
                 reset_window_us: int, buffer_samples: int):
        self.stats = stats
        self.jump_speed = jump_speed
        self.jump_turn_rate = jump_turn_rate
        self.reset_window_us = reset_window_us
        self.poses = PoseBuffer(buffer_samples)  # continuous: re-based across jumps
        self.offset: Pose | None = None  # pose composed onto raw odometry since the last jump (None: identity)
        self.last_raw: tuple[int, Pose] | None = None
        self.pending_reset: tuple[int, Pose] | None = None  # (utime seen, reset pose)
        self._gaps: deque[int] = deque(maxlen=ODOMETRY_GAPS_KEPT)

    def receive(self, msg: Any) -> OdometrySample | None:
        """Check, re-base and store one odometry message; None when it is dropped (and counted)."""
        self.stats["odometry_received"] += 1
        try:
            utime, x, y, theta = int(msg.utime), float(msg.x), float(msg.y), float(msg.theta)
        except (AttributeError, TypeError, ValueError):
            self.stats["odometry_invalid"] += 1
            return None
        last = self.poses.last_time
        if last is not None and utime == last:
            self.stats["odometry_duplicates"] += 1  # the classic firmware publishes each pose twice
            return None
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(theta)):
            self.stats["odometry_invalid"] += 1
            return None
        if last is not None and utime < last:
            self.stats["odometry_out_of_order"] += 1
            return None
        raw = (x, y, theta)
        if self.jumped(utime, raw):
            # read the jump as no motion: from here on raw odometry is composed onto the last continuous pose
            held = self.poses.last_pose()
            self.offset = compose(held, inverse(raw))
            self.stats["odometry_jumps"] += 1
            _log.warning("odometry jumped at utime %d (reset or board restart): re-based onto the last pose", utime)
        if self.last_raw is not None:
            self._gaps.append(utime - self.last_raw[0])
        self.last_raw = (utime, raw)
        pose = self.continuous(raw)
        return OdometrySample(utime, raw, pose, self.poses.append(utime, *pose))

    def continuous(self, raw) -> Pose:
        """The continuous pose of a raw odometry pose (the current offset applied)."""
        if self.offset is None:
            return (float(raw[0]), float(raw[1]), float(raw[2]))
        x, y, theta = (float(v) for v in compose(self.offset, raw))
        return (x, y, theta)

    def raw(self, pose) -> Pose:
        """The raw odometry pose of a continuous one (the current offset undone): what a restart compares."""
        if self.offset is None:
            return pose
        return compose(inverse(self.offset), pose)

    def announce_reset(self, msg: Any) -> None:
        """MBOT_ODOMETRY_RESET (RESET_ODOMETRY on W20): the odometry will restart from this pose; the first sample
        that takes it up is re-based, so SLAM sees no motion across the reset."""
        self.stats["odometry_resets_received"] += 1
        try:
            pose = (float(msg.x), float(msg.y), float(msg.theta))
        except (AttributeError, TypeError, ValueError):
            self.stats["odometry_resets_invalid"] += 1
            return
        if not all(math.isfinite(v) for v in pose):
            self.stats["odometry_resets_invalid"] += 1
            return
        seen = self.last_raw[0] if self.last_raw is not None else 0
        self.pending_reset = (seen, pose)

    def jumped(self, utime: int, raw) -> bool:
        """True when this raw sample is not a motion from the previous one: the pending odometry reset taking
        effect (nearer the reset pose than the previous sample), or faster than a robot can move."""
        if self.last_raw is None or self.poses.last_pose() is None:
            return False
        t0, prev = self.last_raw
        step = math.hypot(raw[0] - prev[0], raw[1] - prev[1])
        turn = abs(math.remainder(raw[2] - prev[2], math.tau))
        pending = self.pending_reset
        if pending is not None:
            seen, pose = pending
            if utime - seen > self.reset_window_us:
                self.pending_reset = None
            else:
                to_reset = math.hypot(raw[0] - pose[0], raw[1] - pose[1])
                turn_to_reset = abs(math.remainder(raw[2] - pose[2], math.tau))
                if to_reset < step or (to_reset <= step and turn_to_reset < turn):
                    self.pending_reset = None
                    return step > 0.0 or turn > 0.0
        # the time between samples, but never less than the usual one: a sample with a bad (too close)
        # timestamp is not a jump (the Intel dataset has a few); a reset moves farther than any gap allows
        dt = max(max(0, utime - t0) / 1e6, self.typical_gap_s())
        return step > self.jump_speed * dt + 0.1 or turn > self.jump_turn_rate * dt + 0.3

    def typical_gap_s(self) -> float:
        """The median time between the last raw odometry samples (s), 0 before there are a few."""
        gaps = self._gaps
        return float(np.median(gaps)) / 1e6 if len(gaps) >= 3 else 0.0
