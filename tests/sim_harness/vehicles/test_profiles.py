"""The vehicle profiles: the built-ins agree with the constants the plant and the IMU model fly, every
value carries a source, and a bad file is one line naming the file, the field and its range."""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path

import pytest

from host_tools.errors import UsageError
from host_tools.thrust import foerster_thrust_N
from sim_harness.plants.airframe import AIRFRAMES, Rotors, crazyflie42_airframe
from sim_harness.sensors.imu import ImuParams
from sim_harness.vehicles.profile import BUILTINS, SCHEMA, load_vehicle, to_toml
from sim_harness.vehicles.thrust import command_for_thrust, motor_thrust_N


@pytest.mark.parametrize("name", BUILTINS)
def test_that_every_builtin_value_has_a_source(name):
    p = load_vehicle(name)
    keys = {f"{s}.{f}" for s, spec in SCHEMA.items() for f in spec}
    assert set(p.sources) == keys
    assert all(len(p.sources[k]) > 10 for k in keys)


@pytest.mark.parametrize("name", BUILTINS)
def test_that_the_builtin_airframe_is_the_plants_own(name):
    p = load_vehicle(name)
    af = AIRFRAMES[p.airframe.chain]()
    assert p.airframe.mass_kg == pytest.approx(af.total_mass_kg, rel=1e-12)
    assert p.airframe.pitch_inertia_kgm2 == af.body.inertia_kgm2
    assert p.airframe.arm_m == Rotors().arm_m


def test_that_cf20_is_the_sims_default_vehicle():
    p = load_vehicle("cf20")
    assert p.airframe.chain == "crazyflie42" and crazyflie42_airframe().name == "crazyflie42"
    ip = ImuParams()
    assert (p.imu.acc_hw_lpf_hz, p.imu.gyro_hw_lpf_hz, p.imu.acc_fw_lpf_hz, p.imu.gyro_fw_lpf_hz) == \
        (ip.acc_hw_hz, ip.gyro_hw_hz, ip.acc_fw_hz, ip.gyro_fw_hz)
    assert (p.imu.acc_range_g, p.imu.gyro_range_dps) == (ip.acc_clip_g, ip.gyro_clip_dps)
    assert p.imu.acc_noise_density_g_per_rthz == ip.acc_noise_density_g
    assert p.imu.gyro_noise_density_dps_per_rthz == ip.gyro_noise_density_dps
    assert (p.imu.acc_bias_sigma_g, p.imu.gyro_bias_sigma_dps) == (ip.acc_bias_sigma_g, ip.gyro_bias_sigma_dps)
    assert p.motors.thrust_max_compensated_N == Rotors().thrust_max_N


@pytest.mark.parametrize("u", [0.0, 1000.0, 30000.0, 52000.0, 65535.0])
def test_that_the_cf20_raw_map_is_foersters(u):
    m = load_vehicle("cf20").motors
    expected = 0.0 if u == 0.0 else foerster_thrust_N(u)
    assert motor_thrust_N(m, u, "raw", 3.7) == pytest.approx(expected, rel=1e-12)


def test_that_the_cf21_raw_map_rises_with_the_battery_and_the_compensated_one_does_not():
    m = load_vehicle("cf21").motors
    assert motor_thrust_N(m, 52000, "raw", 4.2) > motor_thrust_N(m, 52000, "raw", 3.4) * 1.5
    assert motor_thrust_N(m, 52000, "compensated", 4.2) == motor_thrust_N(m, 52000, "compensated", 3.4) \
        == pytest.approx(52000 / 65535 * 0.12)
    assert motor_thrust_N(m, 5000, "compensated", 3.7) == 0.0  # under THRUST_MIN: motors off


def test_that_command_for_thrust_inverts_the_map():
    m = load_vehicle("cf21").motors
    u = command_for_thrust(m, 0.1, "raw", 3.7)
    assert motor_thrust_N(m, u, "raw", 3.7) == pytest.approx(0.1, rel=1e-6)
    assert command_for_thrust(m, 1.0, "raw", 3.7) != command_for_thrust(m, 1.0, "raw", 3.7)  # nan: out of reach


def test_that_a_profile_written_out_reads_back_equal(tmp_path):
    p = load_vehicle("cf21")
    f = tmp_path / "mine.toml"
    f.write_text(to_toml(p))
    q = load_vehicle(str(f))
    for section in SCHEMA:
        assert getattr(q, section) == getattr(p, section)
    assert dict(q.sources) == dict(p.sources)


def test_that_a_user_file_overrides_its_base_and_keeps_the_rest(tmp_path):
    f = tmp_path / "mine.toml"
    f.write_text('[vehicle]\nname = "mine"\nbase = "cf21"\n[motors]\n'
                 'tau_down_s = { value = 0.09, source = "calibrate: probe log t=3.0-3.04 s" }\n')
    p = load_vehicle(str(f))
    assert p.motors.tau_down_s == 0.09 and p.sources["motors.tau_down_s"].startswith("calibrate")
    assert p.imu == load_vehicle("cf21").imu


@pytest.mark.parametrize("body, words", [
    ('[vehicle]\nname = "x"\nbase = "cf20"\n[imu]\nacc_range_g = { value = 50.0, source = "s" }\n',
     ["imu.acc_range_g", "[2, 32] g", "50"]),
    ('[vehicle]\nname = "x"\nbase = "cf20"\n[imu]\nacc_range_g = 16.0\n', ["imu.acc_range_g", "source"]),
    ('[vehicle]\nname = "x"\nbase = "cf20"\n[imu]\nmodel = { value = "icm42688", source = "s" }\n',
     ["imu.model", "mpu9250, bmi088"]),
    ('[vehicle]\nname = "x"\nbase = "cf20"\n[imu]\nwarp = { value = 1.0, source = "s" }\n', ["imu.warp", "unknown"]),
    ('[vehicle]\nname = "x"\n', ["airframe.chain", "missing"]),
    ('[vehicle]\nname = "x"\nbase = "cf99"\n', ["base", "cf20, cf21"]),
    ('[vehicle\nname = "x"\n', ["not a TOML file"]),
    ('[vehicle]\nname = "x"\nbase = "cf20"\n[motors]\nthrust_coefficients = { value = [0.1, 0.2], source = "s" }\n',
     ["pwm-quadratic needs 3"]),
])
def test_that_a_bad_profile_is_one_line_naming_the_file_and_field(tmp_path, body, words):
    f = tmp_path / "bad.toml"
    f.write_text(body)
    with pytest.raises(UsageError) as exc:
        load_vehicle(str(f))
    msg = str(exc.value)
    assert "\n" not in msg and str(f) in msg
    for w in words:
        assert w in msg


def test_that_an_unknown_vehicle_names_the_builtins():
    with pytest.raises(UsageError, match="cf20, cf21"):
        load_vehicle("nope")
