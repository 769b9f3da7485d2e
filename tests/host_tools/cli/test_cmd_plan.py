"""`flipflap plan` (host_tools/cli/plan.py): the approach a setting flies, its inverse, the paper's check."""

from __future__ import annotations

import json

import pytest

from host_tools.cli.commands import main


def _json(capsys, argv):
    assert main(["plan", *argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_that_plan_defaults_to_the_papers_settings_and_states_its_result(capsys):
    out = _json(capsys, ["--wall", "-30"])
    assert out["paper"]["max_perch_speed_mps"] == 2.8
    assert {r["drag"] for r in out["rows"]} == {"rotor", "rotor+form"}
    for r in out["rows"]:
        assert r["settings"]["pitch_deg"] == 25.0 and r["settings"]["thrust_cmd"] == 50000.0
        assert r["prediction"]["reached"] and r["prediction"]["normal_speed_mps"] > 0


def test_that_the_speed_inverse_prints_a_thrust_that_flies_it(capsys):
    out = _json(capsys, ["--speed", "2.5", "--distance", "2.0"])
    for r in out["rows"]:
        assert r["solved"] == "thrust"
        assert r["prediction"]["normal_speed_mps"] == pytest.approx(2.5, abs=0.01)


def test_that_a_battery_dependent_map_is_shown_at_both_ends_of_the_battery_bracket(capsys):
    out = _json(capsys, ["--vehicle", "cf21"])
    assert sorted({r["battery_V"] for r in out["rows"]}) == [3.4, 3.7, 4.2]
    v = {r["battery_V"]: r["prediction"]["normal_speed_mps"] for r in out["rows"] if r["drag"] == "rotor"}
    assert v[4.2] > v[3.7] > v[3.4]


def test_that_plan_prints_one_line_per_prediction_and_the_papers_line(capsys):
    assert main(["plan"]) == 0
    # Fig. 8's 52,000 at 30 deg holds 94 % of the 42 g weight (it sinks 0.27 m): each prediction warns so
    lines = [line for line in capsys.readouterr().out.strip().splitlines() if not line.startswith("  warning:")]
    assert len(lines) == 3 and lines[-1].startswith("paper (Fig. 8, wall 0 deg)")
    assert "normal speed" in lines[0] and "height change" in lines[0]


@pytest.mark.parametrize("argv, words", [
    (["--pitch", "80"], "--pitch must be in [0, 60] deg"),
    (["--wall", "10"], "--wall 10: the paper flew only 0 and -30"),
    (["--speed", "2", "--thrust", "50000", "--distance", "1"], "leave one of --thrust, --distance out"),
    (["--vehicle", "nope"], "--vehicle nope"),
])
def test_that_bad_input_is_one_line_and_exit_2(capsys, argv, words):
    assert main(["plan", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0]


def test_that_a_thrust_that_cannot_hold_the_weight_is_warned_with_the_command_that_would(capsys):
    assert main(["plan", "--thrust", "10000"]) == 0
    out = capsys.readouterr().out
    assert "warning: thrust 10000 cannot hold the weight at 30 deg" in out
    rows = _json(capsys, ["--thrust", "10000"])["rows"]
    for r in rows:
        w = r["weight"]
        assert not w["holds_weight"] and w["vertical_thrust_N"] < 0.2 * w["weight_N"]
        assert 10000 < w["level_thrust_cmd"] < 65535
        assert r["prediction"]["height_change_m"] < -10.0  # the sink the warning is about


def test_that_a_thrust_that_holds_the_weight_is_not_warned(capsys):
    assert main(["plan", "--thrust", "60000"]) == 0
    assert "warning" not in capsys.readouterr().out
    assert all(r["weight"]["holds_weight"] for r in _json(capsys, ["--thrust", "60000"])["rows"])
