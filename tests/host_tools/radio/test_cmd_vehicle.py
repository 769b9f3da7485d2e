"""`flipflap vehicle` served in its own process, `flipflap fly` rehearsed against it."""

from __future__ import annotations

import contextlib
import json
import socket
import subprocess
import sys
from pathlib import Path
from typing import Iterator

import pytest

from host_tools.cli.commands import main
from test_cmd_fly import fly_args


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@contextlib.contextmanager
def served(*extra: str) -> Iterator[str]:
    """A `flipflap vehicle` process for the block's length; its URI."""
    proc, uri = _serve(*extra)
    try:
        yield uri
    finally:
        _stop(proc)


def _serve(*extra: str) -> tuple[subprocess.Popen, str]:
    uri = f"udp://127.0.0.1:{_free_port()}"
    proc = subprocess.Popen([sys.executable, "-m", "host_tools.cli.commands", "vehicle", "--uri", uri,
                             "--lifetime-s", "120", *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stdout is not None
    line = proc.stdout.readline()  # printed once the socket is bound
    assert line.startswith(f"flipflap vehicle: serving {uri}"), (line, proc.stderr.read() if proc.poll() else "")
    return proc, uri


def _stop(proc: subprocess.Popen) -> None:
    proc.terminate()
    try:
        proc.wait(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(timeout=10)


def test_that_fly_perches_against_the_vehicle_at_30_percent_log_loss_and_200_ms_latency_from_connect(
        tmp_path: Path, capsys) -> None:
    # cflib's one round trip per TOC entry and param value takes longer than the fixed 15 s bound
    # that connect once had; the wait now restarts with every answer.
    with served("--log-loss", "0.3", "--latency-s", "0.2", "--from-connect") as uri:
        assert main(fly_args(uri, tmp_path / "rec")) == 0
    out = capsys.readouterr().out
    assert out.startswith("perched:") and "dropped" in out and "link latency up to" in out


def test_that_fly_perches_against_the_vehicle_through_a_0_6_s_outage_in_the_flap(tmp_path: Path, capsys) -> None:
    with served("--outage-on-phase", "flap", "--outage-s", "0.6") as uri:
        assert main(fly_args(uri, tmp_path / "rec")) == 0
    out = capsys.readouterr().out
    # 0.6 s is near fly's 0.5 s silence bound: on a loaded host the gap may read as a log stall
    # rather than an outage; either way the maneuver perches and nothing stops it.
    assert out.startswith("perched:") and ("1 link outage waited out" in out or "log stall" in out)
    meta = json.loads((tmp_path / "rec" / "flipflap.json").read_text())["meta"]
    assert meta["stops_sent"] == 0 and meta["outcome"]["outages"] + meta["outcome"]["stalls"] >= 1


def test_that_fly_fails_naming_the_reboot_when_the_vehicle_reboots_in_the_flip(tmp_path: Path, capsys) -> None:
    with served("--reboot-on-phase", "flip") as uri:
        assert main(fly_args(uri, tmp_path / "rec")) == 1
    err = capsys.readouterr().err
    assert "the vehicle rebooted during the maneuver" in err and "is up and running!" in err


def test_that_a_refused_param_is_refused_by_the_vehicle_with_the_apps_reason(tmp_path: Path, capsys) -> None:
    with served("--refuse", "flipflap.kd") as uri:
        assert main(fly_args(uri, tmp_path / "rec")) == 2
    assert "the app refused the params: flipflap.kd = 1.200 refused" in capsys.readouterr().err


@pytest.mark.parametrize(("extra", "message"), [
    (["--uri", "udp://192.168.1.5:19850"], "must be udp://127.0.0.1:PORT (loopback only)"),
    (["--log-loss", "1.5"], "--log-loss 1.5: outside 0..0.9"),
    (["--refuse", "flipflap.nope"], "--refuse flipflap.nope: not an app param"),
])
def test_that_bad_vehicle_input_is_one_line_and_exit_2(extra: list[str], message: str, capsys) -> None:
    assert main(["vehicle", "--lifetime-s", "1", *extra]) == 2
    assert message in capsys.readouterr().err
