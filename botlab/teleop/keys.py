"""Keyboard teleoperation as plain logic: keys in, drive and lift commands out, with a dead-man stop.

A terminal (or a browser) reports key presses only, never releases, and a held key
repeats after the keyboard's auto-repeat delay (about 0.5 s) at about 30 Hz. So a
first press drives for `first_hold_s` (long enough to reach the auto-repeat), each
repeat extends it by `repeat_hold_s`, and when the presses stop the command goes to
zero: the dead-man. Time is passed in (seconds), so tests and the GUI drive it alike.
"""

from __future__ import annotations

from dataclasses import dataclass

from botlab.lift_geometry import LIFT

DRIVE_KEYS = {"w": (1, 0), "up": (1, 0), "s": (-1, 0), "down": (-1, 0), "a": (0, 1), "left": (0, 1),
              "d": (0, -1), "right": (0, -1)}
HELP = ("w/s or up/down: forward/back   a/d or left/right: turn   space: stop\n"
        "r/f: lift up/down   1/2/3/4: lift to the floor / carry / stack levels   h: home the lift\n"
        "+/-: faster/slower   q, Esc or Ctrl-C: quit.  The robot stops when no key comes for a moment.")


@dataclass(frozen=True)
class TeleopParams:
    """`[teleop]`: speeds, steps and the dead-man's timing."""

    speed: float = 0.25            # m/s forward
    turn_rate: float = 1.5         # rad/s
    max_speed: float = 0.6         # m/s: the +/- keys stay below this
    speed_step: float = 0.05       # m/s per +/- press
    first_hold_s: float = 0.6      # a first press drives this long (the keyboard's auto-repeat delay)
    repeat_hold_s: float = 0.25    # each auto-repeat of the same key extends it this much
    lift_step: float = 0.005       # m per r/f press (a held key moves the lift about 15 cm/s)
    cube_size: float = 0.038       # m: the preset levels 3 and 4 are 1 and 2 cubes high
    carry_height: float = 0.02     # m: preset 2


@dataclass
class Command:
    vx: float
    wz: float


class KeyTeleop:
    """Feed `press(key, t)`; `drive(t)` is the command now (zero once the dead-man expired)."""

    def __init__(self, params: TeleopParams | None = None):
        self.params = params or TeleopParams()
        self.speed = self.params.speed
        self._dir = (0, 0)
        self._key: str | None = None
        self._until = 0.0
        self._last_press = -1e9
        self.lift_target: float | None = None
        self.lift_height: float | None = None    # the lift's reported height, when a state arrives
        self.home_requested = False
        self.quit = False
        self.stopped_by_deadman = 0

    def press(self, key: str, t: float) -> None:
        p = self.params
        if key in DRIVE_KEYS:
            repeat = key == self._key and t - self._last_press <= p.first_hold_s
            self._dir, self._key = DRIVE_KEYS[key], key
            self._until = max(self._until if repeat else t, t + (p.repeat_hold_s if repeat else p.first_hold_s))
            self._last_press = t
        elif key == " ":
            self._stop()
        elif key in ("r", "f", "pageup", "pagedown"):
            base = self.lift_target if self.lift_target is not None else (self.lift_height or 0.0)
            step = p.lift_step if key in ("r", "pageup") else -p.lift_step
            self.lift_target = LIFT.clamp(base + step)
        elif key in ("1", "2", "3", "4"):
            self.lift_target = LIFT.clamp({"1": 0.0, "2": p.carry_height, "3": p.cube_size + p.carry_height,
                                           "4": 2 * p.cube_size + p.carry_height}[key])
        elif key == "h":
            self.home_requested = True
            self.lift_target = None
        elif key in ("+", "="):
            self.speed = min(p.max_speed, self.speed + p.speed_step)
        elif key in ("-", "_"):
            self.speed = max(p.speed_step, self.speed - p.speed_step)
        elif key in ("q", "ctrl-c", "esc"):
            self._stop()
            self.quit = True

    def _stop(self) -> None:
        self._dir, self._key, self._until = (0, 0), None, 0.0

    def drive(self, t: float) -> Command:
        if self._dir != (0, 0) and t >= self._until:
            self._stop()
            self.stopped_by_deadman += 1
        fwd, turn = self._dir
        return Command(fwd * self.speed, turn * self.params.turn_rate)

    @property
    def active(self) -> bool:
        return self._dir != (0, 0)
