"""The message generations (botlab.wire.generations): each builds its own types, and nodes never test a name."""

from __future__ import annotations

import ast
import math
from pathlib import Path

import numpy as np
import pytest

from botlab.channels import F24, W20
from botlab.msgs import registry
from botlab.wire.generations import generation

REPO = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("profile, drive, path, goal, status", [
    (F24, "mbot_lcm_msgs.twist2D_t", "mbot_lcm_msgs.path2D_t", "mbot_lcm_msgs.planner_request_t",
     "mbot_lcm_msgs.exploration_status_t"),
    (W20, "mbot_classic.mbot_motor_command_t", "mbot_classic.robot_path_t", "mbot_classic.pose_xyt_t",
     "mbot_classic.exploration_status_t"),
])
def test_each_generation_builds_its_own_types_and_they_decode(profile, drive, path, goal, status):
    gen = generation(profile)
    cmd = gen.drive_command(7, 0.25, -0.5)
    assert registry.type_name(type(cmd)) == drive and gen.drive_of(cmd) == (0.25, -0.5)
    p = gen.path(9, np.array([[0.0, 0.0, 0.0], [1.0, 2.0, 0.5]]))
    assert registry.type_name(type(p)) == path and p.path_length == 2 and p.path[1].y == 2.0
    assert registry.type_name(type(gen.goal_request(3, 1.0, 2.0, None))) == goal
    s = gen.exploration_status(5, 1, 0, team_number=11)
    assert registry.type_name(type(s)) == status and (s.state, s.status) == (1, 0)
    assert getattr(s, "team_number", 11) == 11  # only W20 carries it
    for msg in (cmd, p, s):
        assert registry.decode(msg.encode()).encode() == msg.encode()  # each is a real, whole message


def test_a_goal_without_heading():
    assert math.isnan(generation(F24).goal_request(3, 1.0, 2.0, None).goal.theta)  # F24: NaN = no heading wanted
    assert generation(W20).goal_request(3, 1.0, 2.0, None).theta == 0.0  # W20's bare pose has no such value


def test_a_generation_by_name_and_an_unknown_one():
    assert generation("w20") is generation(W20)
    with pytest.raises(KeyError):
        generation("F99")


def test_no_module_outside_the_wire_layer_tests_the_generation_s_name():
    """`profile.name == "W20"` and `profile is W20` belong to botlab.wire.generations (and channels) only."""
    found = []
    allowed = {REPO / "botlab" / "wire" / "generations.py", REPO / "botlab" / "channels.py"}
    for path in sorted((REPO / "botlab").rglob("*.py")) + sorted((REPO / "firmware_bridge").rglob("*.py")):
        if path in allowed or "msgs" in path.relative_to(REPO).parts[:2]:
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Compare) and any(
                    isinstance(c, ast.Constant) and c.value in ("W20", "F24") for c in node.comparators):
                found.append(f"{path.relative_to(REPO)}:{node.lineno}")
            if isinstance(node, ast.Compare) and any(isinstance(op, (ast.Is, ast.IsNot)) for op in node.ops) and any(
                    isinstance(c, ast.Name) and c.id in ("W20", "F24") for c in node.comparators):
                found.append(f"{path.relative_to(REPO)}:{node.lineno}")
    assert found == []
