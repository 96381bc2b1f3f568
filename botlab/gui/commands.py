"""What a browser may ask, parsed and checked before anything acts on it.

A message from the page is one JSON object with a type `t`. `parse_command` turns
it into one of the frozen command types below or raises CommandError with a message
that the page shows as is: nothing malformed, non-finite or out of range goes further.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass


class CommandError(ValueError):
    """A browser message that cannot be a command: answered with its text, counted, never acted on."""


@dataclass(frozen=True)
class Auth:
    token: str


@dataclass(frozen=True)
class Drive:
    """Teleop: body velocity wanted now (the page repeats it while keys are held)."""
    vx: float
    wz: float


@dataclass(frozen=True)
class EStop:
    """engaged=True: zero the drive at once and hold it; False: release (nothing resumes by itself)."""
    engaged: bool


@dataclass(frozen=True)
class Goal:
    x: float
    y: float
    theta: float | None


@dataclass(frozen=True)
class SlamMode:
    """SLAM reset into a mode: full, mapping, localization (on map_path, a .map on the robot)."""
    mode: str
    map_path: str
    retain_pose: bool


@dataclass(frozen=True)
class Explore:
    """run=False pauses the robot (path stopped, drive held at zero); True resumes the explorer's path."""
    run: bool


@dataclass(frozen=True)
class SaveMap:
    name: str


@dataclass(frozen=True)
class Player:
    """Log mode: play, pause, speed (value = factor), seek (value = seconds from the start), open (name)."""
    action: str
    value: float = 0.0
    name: str = ""


@dataclass(frozen=True)
class Disconnected:
    """Not from the page: its socket closed (the node stops a robot that socket was driving)."""


@dataclass(frozen=True)
class Silent:
    """Not from the page: it drove, then sent no drive message for `seconds` (wall time): the dead-man."""
    seconds: float


SLAM_MODES = ("full", "mapping", "localization")
PLAYER_ACTIONS = ("play", "pause", "speed", "seek", "open")
NEEDS_AUTH = (Drive, EStop, Goal, SlamMode, Explore, SaveMap, Player)
_NAME = re.compile(r"^[A-Za-z0-9_.-]{1,64}$")
_MAX_PATH = 512
MAX_SPEED_FACTOR = 64.0


def _number(obj: dict, key: str, lo: float = -1e6, hi: float = 1e6, default: float | None = None) -> float:
    value = obj.get(key, default)
    if value is None:
        raise CommandError(f"'{key}' is missing")
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise CommandError(f"'{key}' must be a number, not {type(value).__name__}")
    value = float(value)
    if not math.isfinite(value):
        raise CommandError(f"'{key}' must be finite")
    if not lo <= value <= hi:
        raise CommandError(f"'{key}' = {value:g} is outside {lo:g}..{hi:g}")
    return value


def _text(obj: dict, key: str, limit: int, default: str | None = None) -> str:
    value = obj.get(key, default)
    if not isinstance(value, str):
        raise CommandError(f"'{key}' must be a string")
    if len(value) > limit:
        raise CommandError(f"'{key}' is longer than {limit} characters")
    return value


def _flag(obj: dict, key: str, default: bool | None = None) -> bool:
    value = obj.get(key, default)
    if not isinstance(value, bool):
        raise CommandError(f"'{key}' must be true or false")
    return value


def parse_command(text: str | bytes, max_linear: float, max_angular: float):
    """The command a browser message carries; CommandError when it is not one."""
    if isinstance(text, (bytes, bytearray)):
        raise CommandError("binary messages are not accepted: send JSON text")
    try:
        obj = json.loads(text)
    except (ValueError, RecursionError):
        raise CommandError("not JSON") from None
    if not isinstance(obj, dict):
        raise CommandError("a message must be a JSON object with a type 't'")
    kind = obj.get("t")
    if kind == "auth":
        return Auth(_text(obj, "token", 256))
    if kind == "drive":
        return Drive(_number(obj, "vx", -max_linear, max_linear), _number(obj, "wz", -max_angular, max_angular))
    if kind == "stop":
        return Drive(0.0, 0.0)
    if kind == "estop":
        return EStop(_flag(obj, "on", True))
    if kind == "goal":
        theta = obj.get("theta")
        return Goal(_number(obj, "x"), _number(obj, "y"),
                    None if theta is None else _number(obj, "theta", -2 * math.pi, 2 * math.pi))
    if kind == "slam":
        mode = _text(obj, "mode", 16)
        if mode not in SLAM_MODES:
            raise CommandError(f"slam mode must be one of {', '.join(SLAM_MODES)}, not {mode!r}")
        map_path = _text(obj, "map", _MAX_PATH, "")
        if mode == "localization" and not map_path:
            raise CommandError("localization needs a map: give the path of a .map file on the robot")
        return SlamMode(mode, map_path, _flag(obj, "retain_pose", False))
    if kind == "explore":
        return Explore(_flag(obj, "run"))
    if kind == "save_map":
        name = _text(obj, "name", 64, "botlab_map")
        if not _NAME.match(name):
            raise CommandError("a map name may hold only letters, digits, '_', '-' and '.'")
        return SaveMap(name)
    if kind == "player":
        action = _text(obj, "action", 8)
        if action not in PLAYER_ACTIONS:
            raise CommandError(f"player action must be one of {', '.join(PLAYER_ACTIONS)}, not {action!r}")
        if action == "speed":
            return Player(action, _number(obj, "value", 1.0 / MAX_SPEED_FACTOR, MAX_SPEED_FACTOR))
        if action == "seek":
            return Player(action, _number(obj, "value", 0.0, 1e7))
        if action == "open":
            name = _text(obj, "name", 255)
            if "/" in name or "\\" in name or name.startswith(".") or not name.endswith(".log"):
                raise CommandError("open takes the name of a .log file the server listed")
            return Player(action, name=name)
        return Player(action)
    if kind is None:
        raise CommandError("the message has no type 't'")
    raise CommandError(f"unknown message type {str(kind)[:32]!r}")
