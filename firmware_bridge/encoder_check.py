"""Encoder frames checked against what a wheel can physically do, and motion taken from absolute ticks.

A frame that passes both 8-bit checksums can still be corrupt (one in 256 damaged frames
does), and a dropped frame takes its delta ticks with it. So the motion of a step is the
difference of the board's absolute tick counts between two accepted frames (nothing
lost when frames in between are dropped), over the difference of their board utimes,
and a frame is rejected when that motion is faster than `max_wheel_speed_rad_s` or its
time does not move forward by a plausible amount. When the board really jumped (it
restarted, its encoders were reset, its clock was synced), the frames after the jump
agree with each other: after `resync_frames` consecutive agreeing frames the tracker
resynchronises onto them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from firmware_bridge import topics as T


@dataclass
class EncoderCheckParams:
    """Bounds of a plausible encoder step (TOML [bridge.encoder_check])."""

    max_wheel_speed_rad_s: float = 40.0
    """A Classic's motor turns its wheel at about 15 rad/s at most; faster than this is a corrupt frame."""
    slack_ticks: int = 8
    """Ticks allowed beyond the speed bound (quantisation, the board's sampling jitter)."""
    max_gap_s: float = 2.0
    """Two accepted frames this far apart in board time (or running backwards) do not make a step."""
    resync_frames: int = 3
    resume_max_gap_s: float = 30.0
    """A restarted bridge credits the board's counts since its saved state (resume_from) across at most this long."""
    resume_max_turns: float = 4.0
    """... and at most this many wheel turns (about 1 m): with no bridge the board's watchdog has stopped the
    motors, so more is a board that restarted (its counts from zero, its clock set again by the timesync)."""
    """Consecutive mutually consistent frames that disagree with the reference: the board jumped, follow it."""


class EncoderStep(NamedTuple):
    dticks_left: int  # raw board ticks (before polarity)
    dticks_right: int
    dt_s: float  # board time between the two frames
    resynced: bool  # first step after a resync: the ticks are the frame's own delta ticks


class EncoderTracker:
    """Feed every decoded encoder frame; get the step since the last accepted one, or None (rejected)."""

    def __init__(self, params: EncoderCheckParams, ticks_per_rev: float):
        self.params = params
        self.max_ticks_per_s = params.max_wheel_speed_rad_s * ticks_per_rev / (2.0 * math.pi)
        self.max_resume_ticks = params.resume_max_turns * ticks_per_rev
        self.reference: tuple[int, int, int] | None = None  # (utime, left ticks, right ticks) last accepted
        self._candidates: list[tuple[int, int, int, int, int]] = []  # rejected frames that agree with each other
        self.rejected = 0
        self.resyncs = 0
        self._gap_once_s: float | None = None  # the longer gap allowed once after resume_from()

    def reset(self) -> None:
        """A new connection: the next frame is taken as the reference (no step)."""
        self.reference = None
        self._candidates = []

    def resume_from(self, reference: tuple[int, int, int]) -> None:
        """Take up a saved reference (utime, left, right) of a bridge that was restarted: the board counted on
        while no bridge listened, so the first frame's motion since then is credited, once, across up to
        resume_max_gap_s (and within the speed bound)."""
        self.reference = (int(reference[0]), int(reference[1]), int(reference[2]))
        self._candidates = []
        self._gap_once_s = self.params.resume_max_gap_s

    def _plausible(self, a: tuple, b: tuple) -> bool:
        dt_us = b[0] - a[0]
        max_gap_s = self._gap_once_s if self._gap_once_s is not None else self.params.max_gap_s
        if not 0 < dt_us <= max_gap_s * 1e6:
            return False
        bound = self.max_ticks_per_s * dt_us * 1e-6 + self.params.slack_ticks
        return abs(b[1] - a[1]) <= bound and abs(b[2] - a[2]) <= bound

    def _delta_plausible(self, frame: tuple, dt_us: int) -> bool:
        bound = self.max_ticks_per_s * max(dt_us, 0) * 1e-6 + self.params.slack_ticks
        return abs(frame[3]) <= bound and abs(frame[4]) <= bound

    def accept(self, msg) -> EncoderStep | None:
        frame = (int(msg.utime), int(msg.ticks[T.LEFT]), int(msg.ticks[T.RIGHT]),
                 int(msg.delta_ticks[T.LEFT]), int(msg.delta_ticks[T.RIGHT]))
        ref = self.reference
        if self._gap_once_s is not None and ref is not None:
            plausible = self._plausible(ref, frame) and max(abs(frame[1] - ref[1]),
                                                             abs(frame[2] - ref[2])) <= self.max_resume_ticks
            self._gap_once_s = None
            if plausible:
                self.reference = frame[:3]
                return EncoderStep(frame[1] - ref[1], frame[2] - ref[2], (frame[0] - ref[0]) * 1e-6, False)
            self.reference = ref = None  # the board restarted too: start afresh from this frame
        if ref is None:
            self.reference = frame[:3]
            return None if not self._delta_plausible(frame, int(msg.delta_time)) else EncoderStep(
                frame[3], frame[4], max(int(msg.delta_time), 0) * 1e-6, True)
        if self._plausible(ref, frame):
            self._candidates = []
            self.reference = frame[:3]
            return EncoderStep(frame[1] - ref[1], frame[2] - ref[2], (frame[0] - ref[0]) * 1e-6, False)
        self.rejected += 1
        cands = self._candidates
        if cands and not self._plausible(cands[-1], frame):
            cands.clear()
        cands.append(frame)
        if len(cands) < self.params.resync_frames:
            return None
        # the board jumped: follow it, crediting the motion the agreeing frames saw among themselves
        first, last = cands[0], cands[-1]
        self.resyncs += 1
        self.rejected -= len(cands)  # they were not corrupt after all
        self._candidates = []
        self.reference = last[:3]
        return EncoderStep(last[1] - first[1], last[2] - first[2], (last[0] - first[0]) * 1e-6, True)
