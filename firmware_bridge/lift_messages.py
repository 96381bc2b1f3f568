"""The lift's messages, converted in one place: MBOT_LIFT_CMD in, MBOT_LIFT_STATE out.

MBOT_LIFT_CMD reuses the MBot's point3D_t: `z` is the fork height wanted (m above the
bottom stop; x and y are ignored). MBOT_LIFT_HOME is a timestamp_t. MBOT_LIFT_STATE is
botlab_msgs.lift_state_t.
"""

from __future__ import annotations

import math

from botlab.msgs.botlab_msgs import lift_state_t
from botlab.msgs.mbot_lcm_msgs import point3D_t, timestamp_t


def lift_command(utime: int, height: float) -> point3D_t:
    msg = point3D_t()
    msg.utime, msg.x, msg.y, msg.z = int(utime), 0.0, 0.0, float(height)
    return msg


def lift_home_request(utime: int) -> timestamp_t:
    msg = timestamp_t()
    msg.utime = int(utime)
    return msg


def lift_target(msg) -> float:
    """The height a lift command asks for (NaN when the message carries none)."""
    z = getattr(msg, "z", math.nan)
    return float(z) if isinstance(z, (int, float)) else math.nan


def lift_state_message(utime: int, status) -> lift_state_t:
    """A LiftStatus as lift_state_t."""
    msg = lift_state_t()
    msg.utime = int(utime)
    msg.state, msg.homed = int(status.state), bool(status.homed)
    msg.height, msg.target = float(status.height), float(status.target)
    msg.velocity, msg.duty = float(status.velocity), float(status.duty)
    msg.clamped, msg.requested = bool(status.clamped), float(status.requested)
    msg.reason = str(status.reason)
    return msg
