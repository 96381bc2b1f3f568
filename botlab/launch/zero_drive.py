"""A zero drive command on LCM: what the supervisor sends before it stops the bridge."""

from __future__ import annotations

import lcm

from botlab.channels import get_profile


def zero_drive_message(profile_name: str, utime: int):
    """The stop command in the profile's own type (twist2D_t for F24, mbot_motor_command_t for W20)."""
    if get_profile(profile_name).name == "W20":
        from botlab.msgs.mbot_classic import mbot_motor_command_t

        msg = mbot_motor_command_t()
        msg.trans_v = msg.angular_v = 0.0
    else:
        from botlab.msgs.mbot_lcm_msgs import twist2D_t

        msg = twist2D_t()
        msg.vx = msg.vy = msg.wz = 0.0
    msg.utime = utime
    return msg


def publish_zero_drive(url: str, profile_name: str, repeats: int = 3) -> None:
    profile = get_profile(profile_name)
    lc = lcm.LCM(url)
    # unstamped (utime 0): the nodes' wire layer never drops it as out of their time window, whatever clock
    # the stack runs on (a simulator at 4x is minutes ahead of this wall clock)
    for _ in range(repeats):
        lc.publish(profile.drive_command, zero_drive_message(profile_name, 0).encode())
