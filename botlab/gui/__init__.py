"""botgui in the browser: a web server that bridges LCM to a page (map, poses, particles, lidar, path,
frontiers, status) and lets a person drive, send goals, switch SLAM modes, and scrub through logs."""

from botlab.gui.commands import CommandError, parse_command
from botlab.gui.hub import Hub
from botlab.gui.node import GuiNode
from botlab.gui.params import GuiParams
from botlab.gui.server import GuiServer
from botlab.gui.session import GuiSession, Pacer

__all__ = ["CommandError", "GuiNode", "GuiParams", "GuiServer", "GuiSession", "Hub", "Pacer", "parse_command"]
