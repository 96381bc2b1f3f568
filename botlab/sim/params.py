"""All simulator parameters in one dataclass tree: `[sim]` in a TOML file, e.g. `[sim.lidar] num_rays = 330`."""

from __future__ import annotations

from dataclasses import dataclass, field

from botlab.sensors import LidarSensor
from botlab.sim.board import BoardParams
from botlab.sim.lidar import LidarParams
from botlab.sim.physics import PhysicsParams


@dataclass(frozen=True)
class SimParams:
    physics: PhysicsParams = field(default_factory=PhysicsParams)
    board: BoardParams = field(default_factory=BoardParams)
    lidar: LidarParams = field(default_factory=LidarParams)
    sensor: LidarSensor = field(default_factory=LidarSensor)
    """Where the lidar sits on the robot ([sim.sensor], as [sensor] for SLAM): rays are cast from there."""
    lidar_enabled: bool = True
    true_pose_hz: float = 50.0            # TRUE_POSE rate
    odometry_hz: float = 50.0             # direct drive only: perfect MBOT_ODOMETRY rate
    command_timeout_us: int = 500_000     # direct drive only: wheels stop without MBOT_VEL_CMD for this long
