"""Fixtures for the radio tests: a fake Crazyflie per test, short cflib timeouts."""

from __future__ import annotations

import contextlib
import functools
import signal
import sys
import threading
import time
from pathlib import Path
from typing import Callable, Iterator

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from sim_harness.vehicle.crtp import APP_PARAM_DEFAULTS, RehearsalVehicle, VehicleOptions  # noqa: E402

from host_tools import names  # noqa: E402
from host_tools.radio.trial import Timeouts, TrialRequest  # noqa: E402

# Short enough for a quick suite, long enough for a loaded 2-core machine.
TEST_TIMEOUTS = Timeouts(connect_s=5.0, reply_s=1.0, log_start_s=3.0, silence_s=0.4, stop_s=1.0,
                         hover_settle_s=0.1)

# `flipflap fly` keeps the user's 2 s reply wait; over loopback on a loaded test machine (load ~6 on
# 2 cores) cflib measured round trips of 2.4 s, so the CLI tests wait longer for each param reply.
CLI_TEST_REPLY_S = 6.0

TRIAL_PARAMS = {"flipflap.strategy": 1.0, "flipflap.pitch": 25.0, "flipflap.thrust": 0.43,
                "flipflap.duration": 1.5, "flipflap.kd": 1.2}


def request(fake, timeout_s: float = 4.0, takeoff_m: float | None = None, **params: float) -> TrialRequest:
    return TrialRequest(uri=fake.uri, params={**TRIAL_PARAMS, **params}, timeout_s=timeout_s,
                        timeouts=TEST_TIMEOUTS, takeoff_m=takeoff_m)


@contextlib.contextmanager
def ctrl_c_raises() -> Iterator[None]:
    """Ctrl-C raises KeyboardInterrupt inside, however the suite was started (a background job
    or nohup ignores SIGINT)."""
    old = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


def csv_rows(folder: Path) -> int:
    return sum(len(p.read_text().splitlines()) - 1 for p in folder.glob("*.csv"))


def originals_back(fake, wait_s: float = 0.0) -> None:
    """Every param the fake started with holds its value again (the app's tumble restore may take `wait_s`)."""
    for name in APP_PARAM_DEFAULTS:
        assert fake.params[name] == pytest.approx(fake.initial_params[name], rel=1e-6), name
    deadline = time.monotonic() + wait_s
    while fake.params[names.TUMBLE_CHECK_PARAM] != 1 and time.monotonic() < deadline:
        time.sleep(0.05)
    assert fake.params[names.TUMBLE_CHECK_PARAM] == 1


@pytest.fixture
def make_fake() -> Iterator[Callable[..., RehearsalVehicle]]:
    fakes: list[RehearsalVehicle] = []

    def make(**kw: object) -> RehearsalVehicle:
        fake = RehearsalVehicle(VehicleOptions(**kw))  # type: ignore[arg-type]
        fakes.append(fake)
        return fake

    yield make
    for fake in fakes:
        fake.close()


@pytest.fixture
def patient_cli_replies(monkeypatch: pytest.MonkeyPatch) -> None:
    """`flipflap fly` in this test waits CLI_TEST_REPLY_S for each param reply (a test-only setting)."""
    from host_tools.cli import fly

    monkeypatch.setattr(fly, "Timeouts", functools.partial(Timeouts, reply_s=CLI_TEST_REPLY_S))


@pytest.fixture(autouse=True)
def no_cflib_threads_left() -> Iterator[None]:
    """cflib's latency ping thread is not a daemon: a link left open would hang the suite at exit."""
    yield
    deadline = time.monotonic() + 2.0
    while time.monotonic() < deadline:
        alive = [t.name for t in threading.enumerate() if t.name == "ping_thread"]
        if not alive:
            return
        time.sleep(0.05)
    pytest.fail(f"cflib threads still running after the test: {alive}")


@pytest.fixture(autouse=True)
def only_radio_commands(monkeypatch: pytest.MonkeyPatch) -> None:
    """The real `flipflap` main(), with only fly, flash and vehicle in its table.

    cli.build_parser imports every command module; a module of another part
    that is mid-change must not fail these tests.
    """
    from host_tools.cli import commands as cli

    monkeypatch.setattr(cli, "COMMANDS", tuple(c for c in cli.COMMANDS if c[0] in ("fly", "flash", "vehicle")))
