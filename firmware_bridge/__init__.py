"""The serial bridge to the MBot control board: framing, wheel control, odometry.

Light on import (the simulator imports the framing): `Frame`, `FrameDecoder` and
`encode_frame` load at once, the node, parameters and calibration on first use
(botlab.faces).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from botlab.faces import lazy_face
from firmware_bridge.framing import Frame, FrameDecoder, encode_frame

_all, __getattr__, __dir__ = lazy_face(__name__, {
    "BridgeNode": "firmware_bridge.node",
    "BridgeParams": "firmware_bridge.params",
    "Calibration": "firmware_bridge.calibration",
})
__all__ = sorted([*_all, "Frame", "FrameDecoder", "encode_frame"])

if TYPE_CHECKING:
    from firmware_bridge.calibration import Calibration
    from firmware_bridge.node import BridgeNode
    from firmware_bridge.params import BridgeParams
