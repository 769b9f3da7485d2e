"""A flight log that starts at speed has no impact speed from its IMU, and stays off a speed axis;
flights group by the strategy their motors show, never a flip pooled with a flip-and-flap."""

from __future__ import annotations

import json

import pytest

from cfclient_way import write_cfclient_session
from host_tools.analysis.metrics import trial_metrics
from host_tools.cli.commands import main
from host_tools.logs.logio import read_log
from sim_harness.trial.config import TrialConfig
from sim_harness.trial.run import run_trial


def _flight(tmp_path, strategy: str, v0_mps: float) -> str:
    res = run_trial(TrialConfig(strategy=strategy, v0_mps=v0_mps), record=True)
    return str(write_cfclient_session(res.log, tmp_path / f"{strategy}-{v0_mps:g}")[0].parent)


@pytest.mark.parametrize("v0_mps", [0.5, 3.0])
def test_that_a_log_starting_at_speed_has_an_unknown_impact_speed_not_a_small_one(tmp_path, v0_mps):
    # The audit: the integral from an assumed standstill gave 0.044-0.051 m/s for 0.5-3 m/s trials.
    m = trial_metrics(read_log(_flight(tmp_path, "flip-and-flap", v0_mps)))
    assert m.trial and m.impact_speed_mps is None
    assert m.impact_speed_method.startswith("unknown: the log starts during the approach (pitch -30 deg")


def test_that_analyze_groups_flights_by_the_strategy_their_motors_show(tmp_path, capsys):
    flights = [_flight(tmp_path, "flip", 2.0), _flight(tmp_path, "flip-and-flap", 2.0)]
    assert main(["analyze", *flights, "--json"]) == 0
    groups = json.loads(capsys.readouterr().out)["groups"]
    assert [(g["strategy"], g["n"]) for g in groups] == [("flip", 1), ("flip-and-flap", 1)]
    assert main(["analyze", *flights]) == 0
    out = capsys.readouterr().out
    assert "flip (from the motors), speed not logged, wall not logged: perched 0/1" in out
    assert "flip-and-flap (from the motors), speed not logged, wall not logged: perched 1/1" in out


def test_that_a_success_plot_leaves_flights_of_unknown_speed_off_the_axis_and_says_so(tmp_path, capsys):
    flight = _flight(tmp_path, "flip-and-flap", 2.0)
    assert main(["plot", "--kind", "success", flight, "-o", str(tmp_path / "s.png")]) == 2
    err = capsys.readouterr().err
    assert f"{flight}: left off the speed axis, its impact speed is unknown (unknown: the log starts" in err
    assert "none of the 1 logs holds a trial with a known impact speed (1 trial without one)" in err
    assert not (tmp_path / "s.png").exists()
