"""Nodes and the runtimes that wire them to LCM (in-process on memq, or one process per node)."""

from botlab.runtime.node import Bus, Node, RecordingBus

__all__ = ["Bus", "Node", "RecordingBus"]
