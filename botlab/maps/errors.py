"""The error a malformed map file raises, naming the file and the line."""

from __future__ import annotations

from botlab.errors import BotlabError


class MapFormatError(BotlabError):
    """A map file that cannot be read: `line` is 1-based, or None when no line is to blame."""

    def __init__(self, path: str, message: str, line: int | None = None):
        self.path = str(path)
        self.line = line
        where = f"{self.path}, line {line}" if line is not None else self.path
        super().__init__(f"{where}: {message}")
