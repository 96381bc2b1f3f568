"""Channel profiles: names per generation, detection from a log's channels, roles."""

from __future__ import annotations

from pathlib import Path

import pytest

from botlab.channels import F24, PROFILES, W20, detect_profile, explain_profile, get_profile
from botlab.errors import BotlabError
from botlab.logs import LogWriter, log_channels


def test_profiles_carry_the_compat_names() -> None:
    assert (F24.odometry, F24.drive_command, F24.odometry_reset) == ("MBOT_ODOMETRY", "MBOT_VEL_CMD", "MBOT_ODOMETRY_RESET")
    assert (W20.odometry, W20.drive_command, W20.odometry_reset) == ("ODOMETRY", "MBOT_MOTOR_COMMAND", "RESET_ODOMETRY")
    for role in ("lidar", "encoders", "imu", "timesync", "slam_pose", "slam_map", "controller_path", "true_pose"):
        assert getattr(F24, role) == getattr(W20, role)
    assert set(PROFILES) == {"F24", "W20"}


@pytest.mark.parametrize("channels, expected", [
    ({"LIDAR", "ODOMETRY", "MBOT_MOTOR_COMMAND", "TRUE_POSE"}, W20),
    ({"LIDAR", "MBOT_ODOMETRY", "MBOT_VEL_CMD", "SLAM_STATUS"}, F24),
    ({"LIDAR", "SLAM_POSE"}, F24),  # nothing generation-specific: the default
    (set(), F24),
    ({"ODOMETRY", "MBOT_VEL_CMD"}, F24),  # a tie goes to F24
    ({"ODOMETRY", "RESET_ODOMETRY", "MBOT_VEL_CMD"}, W20),
])
def test_detect_profile(channels: set[str], expected) -> None:
    assert detect_profile(channels) is expected
    profile, evidence = explain_profile(channels)
    assert profile is expected
    assert set(evidence) <= channels
    assert set(evidence) <= set(expected.roles().values())


def test_detect_profile_from_a_log_we_write(tmp_path: Path) -> None:
    path = tmp_path / "w20.log"
    with LogWriter(path) as log:
        log.write("ODOMETRY", 1, b"\0" * 28)
        log.write("MBOT_MOTOR_COMMAND", 2, b"\0" * 24)
        log.write("LIDAR", 3, b"\0" * 20)
    assert detect_profile(log_channels(path)) is W20
    assert explain_profile(log_channels(path))[1] == ["MBOT_MOTOR_COMMAND", "ODOMETRY"]


def test_roles() -> None:
    assert W20.role_of("ODOMETRY") == "odometry" and F24.role_of("ODOMETRY") is None
    assert F24.role_of("MBOT_VEL_CMD") == "drive_command"
    assert F24.roles()["slam_map"] == "SLAM_MAP" and "name" not in F24.roles()


def test_get_profile() -> None:
    assert get_profile("w20") is W20 and get_profile("F24") is F24
    with pytest.raises(BotlabError, match="F24, W20"):
        get_profile("X99")
