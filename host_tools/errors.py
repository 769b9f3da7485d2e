"""Errors that the command line turns into one line and exit status 2."""

from __future__ import annotations


class UsageError(Exception):
    """Bad input from the user: a file, a field, a value out of range.

    The message must name the problem completely (file, byte offset, field,
    allowed range) because it is all the user sees.
    """


class LogFormatError(UsageError):
    """A flight log that cannot be read as its format says."""

    def __init__(self, path: str, offset: int | None, message: str) -> None:
        where = f"{path}" if offset is None else f"{path}: offset {offset}"
        super().__init__(f"{where}: {message}")
        self.path = path
        self.offset = offset
        self.detail = message
