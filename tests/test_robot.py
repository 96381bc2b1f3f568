"""The robot description (botlab.robot): one place for the MBot's dimensions, read by every part."""

from __future__ import annotations

import ast
import math
from pathlib import Path

import pytest

from botlab.errors import BotlabError
from botlab.robot import MBOT, CameraPlacement, RobotDescription, load_robot
from botlab.sensors import MBOT_LIDAR

REPO = Path(__file__).resolve().parents[1]


def test_the_mbot_classic_defaults():
    assert (MBOT.radius, MBOT.wheel_radius, MBOT.wheel_base, MBOT.ticks_per_rev) == (0.1, 0.04185, 0.15572, 3744.0)
    assert MBOT.half_wheel_base == 0.07786
    assert MBOT.lidar is MBOT_LIDAR and MBOT.lidar.mount == (0.0, 0.0, 0.0)
    assert MBOT.camera == CameraPlacement(0.08, 0.0, 0.10, 0.0, math.radians(10.0), 0.0)


def test_every_part_takes_its_defaults_from_the_description():
    from botlab.experiments.control_checks import ROBOT_RADIUS
    from botlab.demo.run import DemoParams
    from botlab.planning.params import PlannerParams
    from botlab.sim.physics import TICKS_PER_REV, PhysicsParams
    from botlab.vision.mount import CameraMount
    from firmware_bridge.fake_board import FakeBoard
    from firmware_bridge.params import RobotGeometry

    physics = PhysicsParams()
    assert (physics.wheel_radius, physics.half_wheel_base, physics.robot_radius) == (
        MBOT.wheel_radius, MBOT.half_wheel_base, MBOT.radius)
    assert TICKS_PER_REV == MBOT.ticks_per_rev == physics.ticks_per_rev
    assert PlannerParams().robot_radius == MBOT.radius == ROBOT_RADIUS == DemoParams().robot_radius
    assert RobotGeometry() == RobotGeometry(MBOT.ticks_per_rev, MBOT.wheel_radius, MBOT.wheel_base)
    board = FakeBoard()
    assert (board.ticks_per_rev, board.wheel_radius, board.wheel_base) == (
        MBOT.ticks_per_rev, MBOT.wheel_radius, MBOT.wheel_base)
    mount = CameraMount()
    camera = MBOT.camera
    assert (mount.x, mount.y, mount.z, mount.roll, mount.pitch, mount.yaw) == (
        camera.x, camera.y, camera.z, camera.roll, camera.pitch, camera.yaw)


def test_the_dimensions_are_written_down_once():
    """No other library module spells the MBot's wheel geometry or encoder resolution as a number."""
    numbers = {0.04185, 0.07786, 0.15572, 3744}
    found = []
    for path in sorted((REPO / "botlab").rglob("*.py")) + sorted((REPO / "firmware_bridge").rglob("*.py")):
        if path.name == "robot.py" and path.parent.name == "botlab":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Constant) and type(node.value) in (int, float) and node.value in numbers:
                found.append(f"{path.relative_to(REPO)}:{node.lineno} {node.value}")
    assert found == []


def test_a_robot_table_describes_another_robot(tmp_path):
    config = tmp_path / "robot.toml"
    config.write_text("[robot]\nradius = 0.2\nwheel_base = 0.3\n[robot.lidar]\nx = 0.05\n[robot.camera]\nz = 0.2\n")
    robot = load_robot(config)
    assert (robot.radius, robot.wheel_base, robot.half_wheel_base) == (0.2, 0.3, 0.15)
    assert robot.lidar.mount == (0.05, 0.0, 0.0) and robot.camera.z == 0.2
    assert robot.wheel_radius == MBOT.wheel_radius
    assert load_robot(None) == MBOT == RobotDescription()


@pytest.mark.parametrize("table, message", [
    ("[robot]\nwheel_radius = 0\n", "must be > 0"),
    ("[robot]\nradius = -0.1\n", "must be > 0"),
    ("[robot]\nwheels = 2\n", "wheels"),
    ("[robot.lidar]\nmin_range = 20.0\n", "min_range"),
])
def test_a_bad_robot_table_is_a_clear_error(tmp_path, table, message):
    config = tmp_path / "robot.toml"
    config.write_text(table)
    with pytest.raises(BotlabError, match=message):
        load_robot(config)
