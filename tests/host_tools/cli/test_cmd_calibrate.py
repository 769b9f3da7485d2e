"""`flipflap calibrate` (host_tools/cli/calibrate.py) on the real logs and on simulated ones, and the
profile it writes flying in `sim`."""

from __future__ import annotations

import json

import numpy as np
import pytest

from host_tools.cli.commands import main
from host_tools.logs import logio
from logs_fixtures import fixture, flight_csv
from sim_harness.vehicles import synthetic as syn
from sim_harness.vehicles.profile import load_vehicle


def _json(capsys, argv):
    assert main(["calibrate", *argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_that_log05_is_a_bmi088_standing_still_with_its_noise_per_axis(capsys):
    out = _json(capsys, [str(fixture("log05"))])
    ests = out["logs"][0]["estimates"]
    acc, gyro = ests["acc_noise_g"], ests["gyro_noise_dps"]
    assert len(acc["value"]) == 3 and len(gyro["value"]) == 3
    assert acc["stretch_s"][1] - acc["stretch_s"][0] > 8.0  # log05 stands still for about 11 s
    ev = out["logs"][0]["imu_evidence"]
    assert ev["most_likely"] == "bmi088"
    # The figures are the log's own: the rest stretch's per-axis deviation after its linear drift.
    log = logio.read_log(fixture("log05"))
    t, x = log.signal("acc.x")
    m = (t >= acc["stretch_s"][0]) & (t <= acc["stretch_s"][1])
    k = np.arange(m.sum())
    r = x[m] - np.polyval(np.polyfit(k, x[m], 1), k)
    assert acc["value"][0] == pytest.approx(float(np.std(r, ddof=2)), rel=1e-6)


def test_that_the_flight_csv_gives_a_hover_and_a_motor_time_constant_with_uncertainties(capsys):
    out = _json(capsys, [str(flight_csv())])
    ests = out["logs"][0]["estimates"]
    assert "loop_hz" not in ests and ests["log_hz"]["value"] == pytest.approx(458.0, rel=0.05)
    # A Crazyflie 2.x weighs 27 g bare: the mass Foerster's map holds at the hover command is one.
    assert 0.025 < ests["hover_mass_kg"]["value"] < 0.045
    tau = ests["motor_tau_s"]
    assert 0.0 < tau["sigma"] and tau["stretch_s"][0] > 4.9 and tau["residual_rms"] > 0


def _recording(path, log):
    logio.write_recording(path, {b.name: {"t_s": b.t_s, **b.values} for b in log.blocks}, {}, (), source="synthetic")
    return path


def test_that_a_calibrated_profile_is_written_and_flies(tmp_path, capsys):
    p = load_vehicle("cf21")
    rest = _recording(tmp_path / "rest", syn.rest_log(p, 6.0, seed=7))
    hover = _recording(tmp_path / "hover", syn.hover_steps_log(p, 0.08, duration_s=10.0, seed=8))
    prof = tmp_path / "mine.toml"
    assert main(["calibrate", str(rest), str(hover), "--vehicle", "cf21", "-o", str(prof)]) == 0
    mine = load_vehicle(str(prof))
    assert mine.motors.tau_up_s == pytest.approx(0.08, rel=0.10)
    assert mine.sources["motors.tau_up_s"].startswith("calibrate: hover")
    assert mine.imu.gyro_noise_density_dps_per_rthz == pytest.approx(p.imu.gyro_noise_density_dps_per_rthz, rel=0.10)
    capsys.readouterr()
    assert main(["sim", "--vehicle", str(prof), "--strategy", "flip-and-flap", "--duration", "1.2", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["trials"][0]["config"]["motor_tau_up_s"] == mine.motors.tau_up_s


@pytest.mark.parametrize("argv, words", [
    (["nope.bin"], "nope.bin"),
    (["-o", "out.txt", "x"], "-o out.txt: a profile is a .toml file"),
    (["--mass", "5", "x"], "--mass must be in [0.01, 0.5] kg"),
])
def test_that_bad_input_is_one_line_and_exit_2(capsys, argv, words):
    assert main(["calibrate", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0]


def test_that_the_flight_csvs_calibrated_profile_reaches_the_wall_in_the_sim(tmp_path, capsys):
    # Its map scale (1.42 x cf20's) makes the dash read -0.72 g along body x: a zeroed start of the
    # core's running mean took that for a hit on the first tick and the foot never reached the wall.
    prof = tmp_path / "m.toml"
    assert main(["calibrate", str(flight_csv()), "-o", str(prof)]) == 0
    capsys.readouterr()
    assert main(["sim", "--vehicle", str(prof), "--duration", "1.5", "--json"]) == 0
    for trial in json.loads(capsys.readouterr().out)["trials"]:
        m = trial["metrics"]
        assert trial["outcome"] != "timed_out" and m["catches"] >= 1, trial["reason"]
        assert m["impact_detect_t_s"] >= m["contact_t_s"]


def test_that_a_profile_of_a_weighed_mass_the_sim_cannot_fly_says_so_when_written(tmp_path, capsys):
    rest = _recording(tmp_path / "rest", syn.rest_log(load_vehicle("cf20"), 6.0, seed=7))
    prof = tmp_path / "light.toml"
    assert main(["calibrate", str(rest), "--mass", "0.0296", "-o", str(prof)]) == 0
    out = capsys.readouterr().out
    assert "warning: `flipflap sim` refuses it (airframe.mass_kg 0.0296 kg differs from its chain" in out
    assert main(["calibrate", str(rest), "--mass", "0.0296", "-o", str(prof), "--json"]) == 0
    assert "no chain of that mass" in json.loads(capsys.readouterr().out)["sim_refuses"]
    assert main(["sim", "--vehicle", str(prof)]) == 2  # what the warning said
    assert main(["calibrate", str(rest), "-o", str(prof), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["sim_refuses"] is None
