"""Nodes and the runtimes that wire them to LCM (in-process on memq, or one process per node)."""

from botlab.runtime.inprocess import InProcessBus, InProcessRuntime
from botlab.runtime.node import Bus, Node, RecordingBus
from botlab.runtime.process import LcmBus, MessageClock, lcm_url, run_node

__all__ = ["Bus", "InProcessBus", "InProcessRuntime", "LcmBus", "MessageClock", "Node", "RecordingBus", "lcm_url",
           "run_node"]
