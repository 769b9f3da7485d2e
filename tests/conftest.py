"""Suite-wide setup: helpers shared by several test folders live in tests/support."""

import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent / "support"))

from ctrl_c import ctrl_c_raises  # noqa: E402  (found through the line above)


@pytest.fixture
def ctrl_c() -> Iterator[None]:
    """Ctrl-C raises KeyboardInterrupt during the test, even when the suite started with SIGINT ignored."""
    with ctrl_c_raises():
        yield
