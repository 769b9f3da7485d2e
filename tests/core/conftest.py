"""Shared fixtures of the core's tests: the compiled core (skips when no C compiler)."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def ff():
    """(ffi, lib) of the release build of the core."""
    try:
        from sim_harness._ffcore import ffi, lib
    except ImportError as exc:  # pragma: no cover - no compiler
        pytest.skip(f"the core's cffi extension cannot be built: {exc}")
    return ffi, lib
