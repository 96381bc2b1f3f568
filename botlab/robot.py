"""The robot's description (TOML section [robot]): the one place for the MBot's dimensions and mounts.

Footprint radius, wheel radius and base, encoder resolution, the lidar's mount and
range (botlab.sensors.LidarSensor, also its own [sensor] section for datasets) and
the camera's mount. The planner, the controller checks, the simulator, the bridge,
the vision mount and the demo take their defaults from `MBOT`; a [robot] table
(`load_robot`) describes another robot with the same fields.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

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
