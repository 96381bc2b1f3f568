"""Teleoperation: keys to drive and lift commands with a dead-man stop (the terminal here, the web GUI later)."""

from botlab.teleop.keys import HELP, Command, KeyTeleop, TeleopParams
from botlab.teleop.terminal import RawTerminal, decode_keys

__all__ = ["HELP", "Command", "KeyTeleop", "RawTerminal", "TeleopParams", "decode_keys"]
