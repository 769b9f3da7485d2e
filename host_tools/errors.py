"""Errors that the command line turns into one line and exit status 2."""

from __future__ import annotations

from contextlib import contextmanager
from typing import Iterator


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


@contextmanager
def about(path: str) -> Iterator[None]:
    """Errors raised while analysing a log name its file, not "log": the analysis never knows the path."""
    try:
        yield
    except LogFormatError:
        raise  # a reader's errors name the file and offset already
    except UsageError as exc:
        msg = str(exc)
        if msg.startswith("log ("):  # "log (cfclient) has no signal ..." -> "FILE (cfclient) has no signal ..."
            msg = path + msg[3:]
        elif not msg.startswith(path):
            msg = f"{path}: {msg}"
        raise UsageError(msg) from None
