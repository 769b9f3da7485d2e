"""`flipflap compare FLIGHT [SIM]`: a flight logged the cfclient way against the model that produced it."""

from __future__ import annotations

import json

import pytest

from cfclient_way import write_cfclient_session
from host_tools.cli.commands import main
from host_tools.logs import logio
from sim_harness.trial.config import TrialConfig
from sim_harness.trial.run import run_trial

V0_MPS = 2.0


def _flight_and_sim(tmp_path, position: bool = False):
    res = run_trial(TrialConfig(strategy="flip-and-flap", v0_mps=V0_MPS), record=True)
    files = write_cfclient_session(res.log, tmp_path / "flight", position=position)
    sim = tmp_path / "sim"
    meta = json.loads(json.dumps(res.log.meta, default=lambda o: None))
    logio.write_recording(sim, {b.name: {"t_s": b.t_s, **b.values} for b in res.log.blocks}, meta, res.log.events,
                          source="sim")
    return str(files[0].parent), str(sim)


def _json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_that_a_flight_compared_with_the_sim_that_made_it_agrees_within_30_ms_and_a_few_degrees(tmp_path, capsys):
    flight, sim = _flight_and_sim(tmp_path)
    doc = _json(capsys, ["compare", flight, sim, "--json"])
    assert doc["flight_outcome"] == doc["sim_outcome"] == "perched" and doc["same_outcome"]
    for phase in ("flip", "flap"):
        assert abs(doc["phase_from_impact_s"][phase]["error"]) <= 0.030, phase
    # where the motors stop, before the app's settled check has held (test_segment_cfclient.PERCH_EARLY_S)
    assert -0.050 <= doc["phase_from_impact_s"]["end (perched / perched)"]["error"] <= 0.0
    assert doc["pitch_rms_deg"] < 3.0  # 100 Hz sampling and the integrated gyro's rectangle error
    assert doc["peak_pitch_rate_dps"]["flight"] == pytest.approx(doc["peak_pitch_rate_dps"]["sim"], rel=0.05)
    assert doc["theta_rms_deg"] is None and "needs sim.theta or flipflap.theta" in doc["theta_note"]


def test_that_a_rerun_takes_the_impact_speed_from_the_logged_position_unflagged(tmp_path, capsys):
    flight, _ = _flight_and_sim(tmp_path, position=True)
    doc = _json(capsys, ["compare", flight, "--json"])
    cond = doc["conditions"]
    assert cond["v0_mps"] == pytest.approx(V0_MPS, rel=0.03) and not cond["v0_estimated"]
    assert cond["v0_method"].startswith("stateEstimate.x change over") and cond["strategy"] == "flip-and-flap"
    assert doc["sim"].startswith("rerun: multilink, flip-and-flap (the rear pair ramped up after the impact)")
    assert doc["same_outcome"] and abs(doc["phase_from_impact_s"]["flap"]["error"]) <= 0.030


def test_that_a_rerun_of_a_log_that_starts_at_speed_says_the_speed_is_unknown_and_asks_for_v0(tmp_path, capsys):
    # The simulated log starts at speed: the accelerometer's integral from a still start gave ~0.05 m/s.
    flight, _ = _flight_and_sim(tmp_path)
    assert main(["compare", flight]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "impact speed is unknown (unknown: the log starts during the approach" in err[0]
    assert "give --v0" in err[0]
    assert main(["compare", flight, "--v0", str(V0_MPS)]) == 0
    assert "v0 2.00 m/s (--v0)" in capsys.readouterr().out


def test_that_compare_writes_its_figure_and_refuses_to_overwrite_it(tmp_path, capsys):
    flight, sim = _flight_and_sim(tmp_path)
    out = tmp_path / "c.png"
    assert main(["compare", flight, sim, "-o", str(out)]) == 0 and out.stat().st_size > 0
    assert main(["compare", flight, sim, "-o", str(out)]) == 2
    assert "exists; choose another or add --force" in capsys.readouterr().err


def test_that_rerun_options_beside_a_given_sim_are_refused(tmp_path, capsys):
    flight, sim = _flight_and_sim(tmp_path)
    assert main(["compare", flight, sim, "--wall", "-30"]) == 2
    assert "they go without SIM" in capsys.readouterr().err


def test_that_an_over_rotated_sim_is_compared_in_the_logs_vocabulary(tmp_path, capsys):
    # At 4 m/s the model's body hits the wall above the foot; the log of that trial shows a fall.
    res = run_trial(TrialConfig(strategy="flip-and-flap", v0_mps=4.0), record=True)
    assert res.outcome == "over_rotated"
    flight = str(write_cfclient_session(res.log, tmp_path / "flight")[0].parent)
    sim = tmp_path / "sim"
    meta = json.loads(json.dumps(res.log.meta, default=lambda o: None))
    logio.write_recording(sim, {b.name: {"t_s": b.t_s, **b.values} for b in res.log.blocks}, meta, res.log.events,
                          source="sim")
    doc = _json(capsys, ["compare", flight, str(sim), "--json"])
    assert doc["flight_outcome"] == "detached" and doc["sim_outcome"] == "over_rotated"
    assert doc["sim_outcome_as_logged"] == "detached" and doc["same_outcome"]
    assert any("the sim's over_rotated is compared as detached" in n for n in doc["notes"])
    assert main(["compare", flight, str(sim)]) == 0
    out = capsys.readouterr().out
    assert ": over_rotated (a log shows: detached)" in out and "outcome                         the same" in out
