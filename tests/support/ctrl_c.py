"""Ctrl-C as a terminal delivers it, whatever started the suite.

A shell starts background jobs (`make test &`, `nohup`, some CI runners) with SIGINT ignored, and
Python then installs no KeyboardInterrupt handler, nor does any Python it starts. A test that
sends Ctrl-C installs the handler it needs instead of failing or skipping there.
"""

from __future__ import annotations

import signal
from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def ctrl_c_raises() -> Iterator[None]:
    """SIGINT raises KeyboardInterrupt in this process until the block ends, then the old handler returns."""
    old = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


def child_hears_ctrl_c() -> None:
    """A subprocess preexec_fn: the child starts with SIGINT at its default, so its Python installs
    the KeyboardInterrupt handler as it does at a terminal."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
