"""A zero drive command on LCM: what the supervisor sends before it stops the bridge."""

from __future__ import annotations

import lcm

from botlab.channels import get_profile
from botlab.wire.generations import generation


def zero_drive_message(profile_name: str, utime: int):
    """The stop command in the profile's own type (twist2D_t for F24, mbot_motor_command_t for W20)."""
    return generation(get_profile(profile_name)).drive_command(utime, 0.0, 0.0)


def publish_zero_drive(url: str, profile_name: str, repeats: int = 3) -> None:
    profile = get_profile(profile_name)
    lc = lcm.LCM(url)
    # unstamped (utime 0): the nodes' wire layer never drops it as out of their time window, whatever clock
    # the stack runs on (a simulator at 4x is minutes ahead of this wall clock)
    for _ in range(repeats):
        lc.publish(profile.drive_command, zero_drive_message(profile_name, 0).encode())
