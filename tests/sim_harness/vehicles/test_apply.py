"""A profile onto the simulation: cf20 changes nothing, cf21 and a user's file fly and are recorded."""

from __future__ import annotations

import json
from dataclasses import MISSING, fields

import pytest

from host_tools.cli.commands import main
from host_tools.thrust import foerster_thrust_N
from sim_harness.sensors.imu import ImuParams
from sim_harness.trial.config import TrialConfig
from sim_harness.vehicles.apply import imu_params, raw_thrust_scale, trial_overrides
from sim_harness.vehicles.profile import load_vehicle
from sim_harness.vehicles.thrust import motor_thrust_N

DEFAULTS = {f.name: f.default for f in fields(TrialConfig) if f.default is not MISSING}


def test_that_cf20_sets_the_trial_defaults_so_the_default_vehicle_changes_nothing():
    p = load_vehicle("cf20")
    for thrust_map in ("foerster", "linear"):
        over = trial_overrides(p, 54000.0, thrust_map)
        assert over == {"airframe": DEFAULTS["airframe"], "motor_tau_up_s": DEFAULTS["motor_tau_up_s"],
                        "motor_tau_down_s": DEFAULTS["motor_tau_down_s"], "sensor": "mpu9250", "thrust_scale": 1.0}
    assert imu_params(p) == ImuParams()
    assert DEFAULTS["vehicle"] == "cf20"


def test_that_cf21_flies_its_bmi088_ranges_and_noise():
    ip = imu_params(load_vehicle("cf21"))
    assert ip.acc_clip_g == 24.0 and ip.acc_hw_hz == 145.0 and ip.gyro_hw_hz == 116.0
    assert ip.acc_noise_density_g == 175e-6 and ip.gyro_noise_density_dps == 0.014


@pytest.mark.parametrize("cmd", [30000.0, 54000.0])
def test_that_the_raw_scale_makes_the_sims_map_agree_with_the_profiles_at_the_approach_command(cmd):
    p = load_vehicle("cf21")
    s = raw_thrust_scale(p, cmd)
    assert s * foerster_thrust_N(cmd) == pytest.approx(motor_thrust_N(p.motors, cmd, "raw", 3.7), rel=1e-12)


def test_that_a_trial_records_the_vehicle_it_flew():
    from sim_harness.trial.run import run_trial  # deferred: compiles the core

    res = run_trial(TrialConfig(vehicle="cf21", duration_s=1.2, **trial_overrides(load_vehicle("cf21"), 54000.0, "foerster")))
    meta = res.log.meta["vehicle"]
    assert meta["name"] == "cf21" and meta["imu"]["model"]["value"] == "bmi088"
    assert res.config.vehicle == "cf21"


def test_that_sim_flies_a_users_profile_file_with_its_measured_motor_lag(tmp_path, capsys):
    f = tmp_path / "mine.toml"
    f.write_text('[vehicle]\nname = "mine"\nbase = "cf21"\n[motors]\n'
                 'tau_up_s = { value = 0.07, source = "calibrate: data_1901.csv t=2-30 s" }\n')
    assert main(["sim", "--vehicle", str(f), "--strategy", "flip-and-flap", "--duration", "1.2", "--json"]) == 0
    import json

    trial = json.loads(capsys.readouterr().out)["trials"][0]
    assert trial["config"]["vehicle"] == str(f) and trial["config"]["motor_tau_up_s"] == 0.07


def test_that_sim_with_a_missing_profile_is_one_line(capsys):
    assert main(["sim", "--vehicle", "nope.toml"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--vehicle nope.toml" in err[0]


def test_that_the_docs_spread_of_the_scaled_raw_map_holds():
    # docs/vehicles.md, "In the simulation": cf21 at 3.7 V against Foerster's map scaled at the
    # default approach command.
    from sim_harness.core.binding import CoreParams, lib  # deferred: compiles the core

    p = load_vehicle("cf21")
    s = raw_thrust_scale(p, float(lib.ffAdapterThrustCommandFromN(CoreParams().approachThrust_N)))
    dev = {c: motor_thrust_N(p.motors, c, "raw", 3.7) / (s * foerster_thrust_N(c)) - 1.0 for c in (30000.0, 65535.0)}
    assert round(100 * dev[30000.0]) == -17 and round(100 * dev[65535.0]) == 22


def test_that_a_sweep_flies_the_vehicle_it_is_given():
    from sim_harness.studies.grid import SweepPoint
    from sim_harness.studies.scatter import Nominal, Scatter
    from sim_harness.studies.specs import make_spec, trial_config

    point = SweepPoint(index=0, model="multilink", strategy="flip-and-flap", wall_alpha_deg=0.0, v_nominal_mps=2.0,
                       kp=0.1, kd=1.5, leg_stiffness_scale=1.0, impact_acc_g=None, seed_key=(0,))
    for name in ("cf20", "cf21"):
        cfg = trial_config(make_spec(point, 0, 0, Scatter.none(), Nominal.from_trial_defaults(name)))
        assert cfg.vehicle == name
        assert cfg.thrust_scale == pytest.approx(trial_overrides(load_vehicle(name), 52000.0, "foerster")["thrust_scale"],
                                                 rel=1e-3)
    n = Nominal.from_trial_defaults("cf20")
    assert (n.motor_tau_up_s, n.motor_tau_down_s) == (DEFAULTS["motor_tau_up_s"], DEFAULTS["motor_tau_down_s"])


def test_that_sim_flies_the_papers_approach_at_the_speed_the_planner_predicts(capsys):
    from sim_harness.plants.approach import paper_approach, predict

    assert main(["sim", "--approach", "paper", "--wall", "-30", "--strategy", "flip-and-flap", "--duration", "1.2",
                 "--json"]) == 0
    trial = json.loads(capsys.readouterr().out)["trials"][0]
    planned = predict(load_vehicle("cf20"), paper_approach(-30.0), drag="rotor")
    assert trial["config"]["impact_pitch_deg"] == 25.0
    assert trial["config"]["v0_mps"] == pytest.approx(planned.normal_speed_mps)
    assert trial["config"]["core"]["approachThrust_N"] == pytest.approx(4 * foerster_thrust_N(50000.0))
    assert trial["metrics"]["impact_normal_speed_mps"] == pytest.approx(planned.normal_speed_mps, rel=0.02)


@pytest.mark.parametrize("argv, words", [
    (["--approach", "paper", "--wall", "10"], "the paper flew only the 0 and -30 deg walls"),
    (["--approach", "paper", "--v0", "2"], "leave --pitch and --v0 out"),
    (["--distance", "2"], "--distance belongs to --approach paper"),
])
def test_that_a_bad_approach_is_one_line(capsys, argv, words):
    assert main(["sim", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0]


def test_that_sweep_and_tune_carry_the_vehicle_in_their_nominal_and_cf20_keeps_the_old_plan():
    import argparse

    from host_tools.cli.sweep import scatter_and_nominal

    def args(vehicle, duration=None):
        return argparse.Namespace(no_scatter=True, hold="", duration=duration, vehicle=vehicle)

    assert scatter_and_nominal(args("cf20"))[1] is None  # the TrialConfig defaults, as before
    nominal = scatter_and_nominal(args("cf21", 2.5))[1]
    assert nominal.vehicle == "cf21" and nominal.duration_s == 2.5
    assert nominal.motor_tau_up_s == load_vehicle("cf21").motors.tau_up_s
