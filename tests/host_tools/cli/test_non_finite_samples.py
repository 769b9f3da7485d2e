"""One NaN sample in a flight's signals does not hide the trial: analyze, replay and the vehicle
evidence read it as the line between its neighbours, and say so."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from cfclient_way import write_cfclient_session
from host_tools.cli.commands import main
from host_tools.logs.flightlog import FlightLog
from sim_harness.trial.config import TrialConfig
from sim_harness.trial.run import run_trial


@pytest.fixture(scope="module")
def trial():
    return run_trial(TrialConfig(strategy="flip-and-flap", v0_mps=2.0), record=True)


def _with_nan(path, column: str, after_ms: float) -> float:
    """Set the first sample of `column` after `after_ms` (ms on the file's clock) to nan; its time."""
    lines = path.read_text().splitlines()
    head = lines[0].split(",")
    j = head.index(column)
    for k, ln in enumerate(lines[1:], start=1):
        f = ln.split(",")
        if float(f[0]) > after_ms:
            f[j] = "nan"
            lines[k] = ",".join(f)
            path.write_text("\n".join(lines) + "\n")
            return float(f[0])
    raise AssertionError("no sample after the impact")


def _impact_ms(imu) -> float:
    rows = np.loadtxt(imu, delimiter=",", skiprows=1)
    return float(rows[int(np.argmin(rows[:, 1])), 0])  # the largest deceleration along body x


@pytest.mark.parametrize("column", ["gyro.y", "acc.x"])
def test_that_a_nan_just_after_the_impact_leaves_the_trial_perched(trial, tmp_path, capsys, column):
    imu, state = write_cfclient_session(trial.log, tmp_path)
    _with_nan(imu, column, _impact_ms(imu) - (10 if column == "acc.x" else -10))
    assert main(["analyze", str(imu.parent), "--json"]) == 0
    got = capsys.readouterr()
    doc = json.loads(got.out)
    assert doc["perched"] == 1 and doc["no_trial"] == 0
    assert f"{column} has 1 non-finite samples" in got.err
    assert f"the non-finite samples of {column} are read as the line between their neighbours" in got.err
    assert main(["analyze", str(imu.parent)]) == 0
    assert not re.search(r"\bnan\b", capsys.readouterr().out)


def test_that_replay_of_a_log_with_a_nan_prints_finite_figures(trial, tmp_path, capsys):
    imu, _ = write_cfclient_session(trial.log, tmp_path)
    _with_nan(imu, "acc.x", _impact_ms(imu) - 10)
    assert main(["replay", str(imu.parent)]) == 0
    out = capsys.readouterr().out
    assert "1 detection(s)" in out
    assert not re.search(r"\bnan\b", out)


def test_that_mending_interpolates_between_the_neighbours_and_holds_the_ends():
    log = FlightLog.from_blocks({"imu": {"t_s": [0.0, 0.01, 0.02, 0.03],
                                         "gyro.y": [np.nan, 2.0, np.inf, 6.0], "acc.x": [1.0, 1.0, 1.0, 1.0]}})
    mended, names = log.with_finite(["gyro.y", "acc.x"])
    assert names == ("gyro.y",)
    assert mended.signal("gyro.y")[1].tolist() == [2.0, 2.0, 4.0, 6.0]
    assert np.isnan(log.signal("gyro.y")[1][0])  # the log itself is what was logged


def test_that_a_signal_with_no_finite_sample_is_left_as_logged():
    log = FlightLog.from_blocks({"imu": {"t_s": [0.0, 0.01], "gyro.y": [np.nan, np.nan]}})
    mended, names = log.with_finite(["gyro.y"])
    assert names == () and mended is log
