"""LCM log files: fast event reading, typed message iteration, writing, inventories."""

from botlab.logs.errors import LogFormatError
from botlab.logs.inventory import ChannelStats, LogInventory, inventory
from botlab.logs.messages import MessageIterator, iter_messages
from botlab.logs.reader import LogEvent, log_channels, read_events
from botlab.logs.writer import LogWriter

__all__ = ["ChannelStats", "LogInventory", "inventory", "LogEvent", "LogFormatError", "LogWriter", "MessageIterator", "iter_messages", "log_channels", "read_events"]
