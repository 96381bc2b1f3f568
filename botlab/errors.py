"""User-facing errors: the CLI prints their message and exits with their code, never a traceback."""

from __future__ import annotations


class BotlabError(Exception):
    """A problem with what the user gave us (a file, a flag, a device): say what and what to do.

    exit_code 2 is "bad input", the code every CLI command uses for malformed files.
    """

    exit_code = 2

    def __init__(self, message: str, *, exit_code: int | None = None):
        super().__init__(message)
        if exit_code is not None:
            self.exit_code = exit_code
