"""Motion control: RTR and regulated pure pursuit, and the node that turns CONTROLLER_PATH into drive commands."""

from botlab.control.node import ControllerNode
from botlab.control.params import ControllerParams, PurePursuitParams, RTRParams
from botlab.control.path import Path, square_path, to_message
from botlab.control.pure_pursuit import PurePursuitController
from botlab.control.rtr import RTRController

__all__ = [
    "ControllerNode",
    "ControllerParams",
    "Path",
    "PurePursuitController",
    "PurePursuitParams",
    "RTRController",
    "RTRParams",
    "square_path",
    "to_message",
]
