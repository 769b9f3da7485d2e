"""The study's limits by ladder and bisection (sim_harness.trial.limits)."""

from __future__ import annotations

import pytest

from sim_harness.trial import limits
from sim_harness.trial.run import TrialConfig


def test_that_the_limit_is_bisected_to_the_tolerance_and_slower_failures_are_named(monkeypatch):
    def fake(cfg, v):
        ok = (0.6 <= v <= 1.37) or v in (0.25, 3.0)  # lone perches beside the run are not the limit
        return ok, "perched" if ok else "over_rotated"

    monkeypatch.setattr(limits, "_perches", fake)
    lim = limits.max_perch_speed(TrialConfig(), tol_mps=0.01)
    assert lim.v_max_mps == pytest.approx(1.37, abs=0.01)
    assert lim.fails_below == (0.5,) and lim.failure == "over_rotated"
    assert lim.perches_above == (3.0,)


def test_that_a_case_that_never_perches_has_no_limit(monkeypatch):
    monkeypatch.setattr(limits, "_perches", lambda cfg, v: (False, "detached"))
    lim = limits.max_perch_speed(TrialConfig())
    assert lim.v_max_mps is None and lim.failure == "detached"


def test_that_the_thrust_map_row_flies_the_map_the_app_does_not(monkeypatch):
    # "app-config" resolves to the map the app builds; the row must be the other one, not a repeat.
    from sim_harness.sensors.motors import resolve_thrust_map

    seen = []
    monkeypatch.setattr(limits, "four_limits", lambda cfg, core_changes=None: seen.append(cfg.thrust_map) or {})
    monkeypatch.setattr(limits, "BRACKETS", {})
    limits.sensitivity(TrialConfig(thrust_map="app-config"))
    assert seen and seen[-1] != resolve_thrust_map("app-config")


def test_that_the_tie_rows_fly_the_cable_tie_halved_and_doubled(monkeypatch):
    seen = []
    monkeypatch.setattr(limits, "four_limits", lambda cfg, core_changes=None: seen.append((cfg.tie, cfg.tie_stiffness_scale)) or {})
    monkeypatch.setattr(limits, "BRACKETS", {})
    out = limits.sensitivity(TrialConfig())
    assert seen[:3] == [("cable-tie", 1.0), ("cable-tie", 0.5), ("cable-tie", 2.0)]
    assert list(out["tie bending"]) == ["cable tie", "cable tie x0.5", "cable tie x2"]


def test_that_every_bracket_flies_its_ends_on_the_default_trial(monkeypatch):
    seen = []
    monkeypatch.setattr(limits, "four_limits", lambda cfg, core_changes=None: seen.append(cfg) or {})
    out = limits.sensitivity(TrialConfig())
    spin = out["rotor spin-down time constant (25 ms)"]
    assert list(spin) == ["25 ms", "180 ms"]
    downs = [c.motor_tau_down_s for c in seen[:len(seen)]]
    assert 0.18 in downs and 0.025 in downs
    assert {c.tie for c in seen} >= {"paper", "cable-tie", "cable-tie-edgewise"}
    assert {c.body_contact for c in seen} == {"corners", "none"}
    assert "crazyflie42-four-legs" in {c.airframe for c in seen}
    for c in seen:
        c.validate()  # every end is a trial the model accepts


@pytest.mark.parametrize("argv", [["--thrust", "-1"], ["--thrust-map", "bogus"]])
def test_that_bad_input_to_the_limits_runner_is_one_line_and_exit_2(argv, capsys):
    assert limits._main_one_line([*argv, "--no-sensitivity"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("python -m sim_harness.trial.limits: error:")


def test_that_the_limits_runner_refuses_a_bad_out_folder_before_any_trial(tmp_path, monkeypatch, capsys):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    monkeypatch.setattr(limits, "four_limits", lambda cfg, core_changes=None: pytest.fail("a trial ran before the folder check"))
    assert limits._main_one_line(["--no-sensitivity", "--out", str(blocker)]) == 2
    assert "is not a folder" in capsys.readouterr().err
