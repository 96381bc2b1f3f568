"""The robot's description (TOML section [robot]): the one place for the MBot's dimensions and mounts.

Footprint radius, wheel radius and base, encoder resolution, the lidar's mount and
range (botlab.sensors.LidarSensor, also its own [sensor] section for datasets) and
the camera's mount. The planner, the controller checks, the simulator, the bridge,
the vision mount and the demo take their defaults from `MBOT`; a [robot] table
(`load_robot`) describes another robot with the same fields, and every command
loads its parameters through `load_for_robot`, so `--config`'s [robot] reaches them.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

from botlab.config import load_section
from botlab.errors import BotlabError
from botlab.sensors import MBOT_LIDAR, LidarSensor


@dataclass(frozen=True)
class CameraPlacement:
    """The camera's pose on the robot, meters and radians (x forward, y left, z up; pitch > 0 tilts it down)."""

    x: float = 0.08
    """Ahead of the robot's centre (between the wheels)."""
    y: float = 0.0
    z: float = 0.10
    """Above the floor."""
    roll: float = 0.0
    pitch: float = math.radians(10.0)
    yaw: float = 0.0


@dataclass(frozen=True)
class RobotDescription:
    """An MBot Classic by default (COMPAT.md)."""

    radius: float = 0.1
    """Footprint radius (m): the planner's forbidden band, the simulator's collision disk, clearance checks."""
    wheel_radius: float = 0.04185
    """Drive wheel radius (m)."""
    wheel_base: float = 0.15572
    """Distance between the wheel contact points (m), 2 x the half wheel base 0.07786."""
    ticks_per_rev: float = 3744.0
    """Encoder ticks per wheel turn: 48 counts per motor turn x the 78:1 gearbox."""
    lidar: LidarSensor = field(default_factory=lambda: MBOT_LIDAR)
    """The scanner's mount and range (also the [sensor] section datasets carry)."""
    camera: CameraPlacement = field(default_factory=CameraPlacement)
    """Where the camera sits (botlab.vision.mount.CameraMount's defaults)."""

    @property
    def half_wheel_base(self) -> float:
        return self.wheel_base / 2.0

    def validate(self) -> None:
        sizes = (self.radius, self.wheel_radius, self.wheel_base, self.ticks_per_rev)
        if not all(math.isfinite(v) and v > 0 for v in sizes):
            raise BotlabError(f"[robot] radius, wheel_radius, wheel_base and ticks_per_rev must be > 0 (got {sizes})")
        self.lidar.validate()


MBOT = RobotDescription()


def load_robot(path: str | Path | None) -> RobotDescription:
    """The [robot] table of a TOML config ([robot.lidar], [robot.camera] inside), MBOT where absent."""
    robot = load_section(RobotDescription, path, "robot")
    robot.validate()
    return robot


T = TypeVar("T")

#: a parameter field of this name holds this robot dimension (where it still holds the MBot's value)
_DIMENSIONS = {"wheel_radius": "wheel_radius", "wheel_base": "wheel_base", "half_wheel_base": "half_wheel_base",
               "ticks_per_rev": "ticks_per_rev"}
#: a `robot_radius` field is the body plus the margin its part chose (the explorer's 0.15 m, the lift's 0.18 m
#: around the MBot's 0.1 m): for another robot it keeps that margin around the new radius
_MARGINED = "robot_radius"
_CAMERA_FIELDS = tuple(f.name for f in dataclasses.fields(CameraPlacement))


def apply_robot(params: T, robot: RobotDescription) -> T:
    """`params` (a dataclass tree) for `robot`: every field that holds the MBot's value of a dimension.

    By field name (wheel_radius, wheel_base, half_wheel_base, ticks_per_rev where they hold the MBot's
    value; robot_radius keeps its margin over the body), a LidarSensor or RobotDescription field, and a
    camera mount (a dataclass with CameraPlacement's fields); recursing into nested dataclasses. Any other
    value a part chose for itself is kept, and for the MBot itself nothing changes. Needs no import of the
    parts: it reads only field names and values.
    """
    if robot == MBOT or not dataclasses.is_dataclass(params) or isinstance(params, type):
        return params
    if isinstance(params, RobotDescription):
        return robot  # type: ignore[return-value]
    if isinstance(params, LidarSensor):
        return robot.lidar if params == MBOT.lidar else params  # type: ignore[return-value]
    changes: dict[str, Any] = {}
    names = [f.name for f in dataclasses.fields(params) if f.init]
    if set(_CAMERA_FIELDS) <= set(names) and all(getattr(params, n) == getattr(MBOT.camera, n) for n in _CAMERA_FIELDS):
        changes.update({n: getattr(robot.camera, n) for n in _CAMERA_FIELDS})
    for name in names:
        value = getattr(params, name)
        dimension = _DIMENSIONS.get(name)
        if name == _MARGINED and isinstance(value, float):
            changes[name] = robot.radius if value == MBOT.radius else max(0.0, value + robot.radius - MBOT.radius)
        elif dimension is not None and isinstance(value, (int, float)) and value == getattr(MBOT, dimension):
            changes[name] = type(value)(getattr(robot, dimension))
        elif dataclasses.is_dataclass(value) and not isinstance(value, type):
            inner = apply_robot(value, robot)
            if inner is not value:
                changes[name] = inner
    return dataclasses.replace(params, **changes) if changes else params


def load_for_robot(cls: type[T], path: str | Path | None, section: str) -> T:
    """Parameters `cls` of a command: the [robot] of the TOML file at `path` first, then its [section] over them.

    So a section's own key (say [planner] robot_radius) still wins over [robot], and with no file
    (or no [robot]) the parameters are exactly `load_section`'s."""
    return load_section(cls, path, section, base=apply_robot(cls(), load_robot(path)))
