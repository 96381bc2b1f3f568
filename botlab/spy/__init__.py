"""`botlab spy --tui`: a terminal view of the LCM channels (the lcm-spy jar is botlab.msgs.java)."""

from botlab.spy.monitor import ChannelMonitor, ChannelRow, render, summarize

__all__ = ["ChannelMonitor", "ChannelRow", "render", "summarize"]
