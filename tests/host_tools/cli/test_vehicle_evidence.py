"""Which vehicle flew this log: `log info`, `replay` and `calibrate` say it, with the evidence."""

from __future__ import annotations

import json

import pytest

from host_tools.cli.commands import main
from host_tools.logs import logio
from logs_fixtures import fixture
from sim_harness.vehicles import synthetic as syn
from sim_harness.vehicles.profile import load_vehicle


def test_that_log_info_names_the_imu_of_log05_with_its_noise_against_both_datasheets(capsys):
    assert main(["log", "info", str(fixture("log05"))]) == 0
    line = capsys.readouterr().out.strip().splitlines()[-1]
    assert line.startswith("  IMU most likely bmi088: noise at rest")
    assert "mpu9250" in line and "largest |acc|" in line


def test_that_replay_warns_when_the_log_looks_like_another_imu_than_the_vehicles(tmp_path, capsys):
    log = syn.rest_log(load_vehicle("cf20"), 4.0, seed=9)
    rec = tmp_path / "rest"
    logio.write_recording(rec, {b.name: {"t_s": b.t_s, **b.values} for b in log.blocks}, {}, (), source="synthetic")
    assert main(["replay", str(rec), "--vehicle", "cf21"]) == 0
    out = capsys.readouterr().out
    assert "IMU most likely mpu9250" in out and "warning: --vehicle cf21 has a bmi088" in out
    assert main(["replay", str(rec), "--vehicle", "cf20", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["imu_evidence"]["most_likely"] == "mpu9250" and doc["vehicle"] == "cf20"


def test_that_a_log_without_a_rest_stretch_is_undecided_unless_its_range_decides(capsys):
    assert main(["log", "info", str(fixture("log30")), "--json"]) == 0
    ev = json.loads(capsys.readouterr().out)["imu_evidence"]
    assert ev["rest_s"] is None and ev["most_likely"] is None and ev["max_abs_acc_g"] < 16.0


def test_that_animate_draws_a_flight_log_with_the_vehicles_arms(tmp_path):
    from host_tools.cli.animate import _vehicle_geometry

    f = tmp_path / "wide.toml"
    f.write_text('[vehicle]\nname = "wide"\nbase = "cf20"\n[airframe]\narm_m = { value = 0.0707107, source = "ruler" }\n')
    g = _vehicle_geometry(str(f))
    assert g.rotor_x_m == pytest.approx((0.05, -0.05), rel=1e-5) and "wide" in g.source
    assert _vehicle_geometry("cf20").rotor_x_m[0] == pytest.approx(0.046 / 2**0.5)
