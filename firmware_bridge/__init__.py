"""The serial bridge to the MBot control board: framing, wheel control, odometry.

Light on import (the simulator imports the framing): `framing`, `payloads` and
`topics` load at once; `BridgeNode`, `BridgeParams` and `Calibration` on first use.
"""

from firmware_bridge.framing import Frame, FrameDecoder, encode_frame

__all__ = ["Frame", "FrameDecoder", "encode_frame", "BridgeNode", "BridgeParams", "Calibration"]


def __getattr__(name: str):
    if name == "BridgeNode":
        from firmware_bridge.node import BridgeNode

        return BridgeNode
    if name == "BridgeParams":
        from firmware_bridge.params import BridgeParams

        return BridgeParams
    if name == "Calibration":
        from firmware_bridge.calibration import Calibration

        return Calibration
    raise AttributeError(f"module 'firmware_bridge' has no attribute {name!r}")
