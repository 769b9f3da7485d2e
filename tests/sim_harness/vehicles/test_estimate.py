"""The calibration estimators recover the known truth of simulated logs within 10 %: the IMU's noise
and bias, its rate, the hover command, the motors' time constant, the spin-down of the cut probe,
and which IMU made the log."""

from __future__ import annotations

import math

import numpy as np
import pytest

from host_tools.analysis import calibrate as cal
from sim_harness.sensors.imu import lpf2p_coefficients
from sim_harness.vehicles import estimate as est
from sim_harness.vehicles import synthetic as syn
from sim_harness.vehicles.profile import BUILTINS, load_vehicle

PROFILES = {n: load_vehicle(n) for n in BUILTINS}


@pytest.mark.parametrize("name", BUILTINS)
def test_that_the_noise_at_rest_is_the_datasheets_after_the_filters_within_ten_percent(name):
    p = PROFILES[name]
    got = {e.name: e for e in cal.imu_at_rest(syn.rest_log(p, 10.0, seed=1), "syn")}
    acc_pred, gyro_pred = est.noise_after_filters(p.imu)
    assert got["acc_noise_g"].value == pytest.approx([acc_pred] * 3, rel=0.10)
    assert got["gyro_noise_dps"].value == pytest.approx([gyro_pred] * 3, rel=0.10)
    assert got["gyro_bias_dps"].value == pytest.approx([0.2, -0.1, 0.05], rel=0.10)
    for e in got.values():
        assert e.stretch_s[1] - e.stretch_s[0] > 8.0


def test_that_the_noise_uncertainty_covers_the_spread_between_seeds():
    p = PROFILES["cf21"]
    ests = [{e.name: e for e in cal.imu_at_rest(syn.rest_log(p, 5.0, seed=s), "syn")}["gyro_noise_dps"] for s in range(6)]
    vals = np.array([e.value[0] for e in ests])
    sigma = float(np.mean([e.sigma[0] for e in ests]))
    assert 0.4 * sigma < float(np.std(vals, ddof=1)) < 2.5 * sigma


def test_that_the_imu_rate_is_the_read_rate():
    e = cal.sample_rate(syn.rest_log(PROFILES["cf20"], 3.0), "acc.x", "syn")
    assert e.value == pytest.approx(1000.0, rel=1e-3) and e.name == "loop_hz"


@pytest.mark.parametrize("name", BUILTINS)
def test_that_the_log_names_the_imu_that_made_it(name):
    p = PROFILES[name]
    rest = {e.name: e for e in cal.imu_at_rest(syn.rest_log(p, 8.0, seed=4), "syn")}
    ev = est.identify_imu(rest["acc_noise_g"].value, rest["gyro_noise_dps"].value, 1.0, list(PROFILES.values()))
    assert ev["most_likely"] == p.imu.model


def test_that_a_reading_beyond_16_g_rules_out_the_mpu9250_whatever_its_noise():
    p = PROFILES["cf20"]
    acc_pred, gyro_pred = est.noise_after_filters(p.imu)
    ev = est.identify_imu([acc_pred] * 3, [gyro_pred] * 3, 20.0, list(PROFILES.values()))
    assert ev["most_likely"] == "bmi088"
    assert [c["ruled_out_by_range"] for c in ev["candidates"]] == [True, False]


@pytest.mark.parametrize("tau_s", [0.02, 0.06, 0.15])
def test_that_the_motor_time_constant_is_recovered_within_ten_percent(tau_s):
    p = PROFILES["cf20"]
    log = syn.hover_steps_log(p, tau_s, duration_s=12.0, seed=2)
    e = est.fit_motor_tau(*log.signal("controller.cmd_thrust"), *log.signal("controller.accelz"), p.imu, "syn")
    assert e.value == pytest.approx(tau_s, rel=0.10)
    assert 0.0 < e.sigma < 0.5 * tau_s


def test_that_the_hover_command_is_the_one_holding_the_weight():
    p = PROFILES["cf21"]
    log = syn.hover_steps_log(p, 0.05, duration_s=12.0, seed=3)
    h = cal.hover(log, "controller.cmd_thrust", "controller.accelz", "syn")
    assert h.value == pytest.approx(syn.hover_command(p), rel=0.10)


@pytest.mark.parametrize("tau_down_s", [0.015, 0.05, 0.15])
def test_that_the_cut_probe_gives_the_spin_down_within_ten_percent(tau_down_s):
    p = PROFILES["cf20"]
    log = syn.probe_log(p, tau_down_s, tau_up_s=0.05, seed=5)
    t, cmd = cal.collective_command(log, "motor.m1")
    cut = cal.find_cut_probe(t, cmd)
    assert cut == pytest.approx((2.0, 2.04), abs=2e-3)
    e = est.fit_spin_down(*log.signal("acc.z"), cut[0], cut[1], p.imu, "syn")
    assert e.value == pytest.approx(tau_down_s, rel=0.10)


def test_that_the_noise_bandwidth_of_a_wide_sensor_is_the_firmware_filters_own():
    # With the hardware filter far above, the chain's bandwidth is the lpf2p's: sum h^2 fs/2.
    b0, b1, b2, a1, a2 = lpf2p_coefficients(1000.0, 30.0)
    x = np.zeros(4000); x[0] = 1.0
    h = np.zeros_like(x); d1 = d2 = 0.0
    for i, v in enumerate(x):
        d0 = v - d1 * a1 - d2 * a2
        h[i] = d0 * b0 + d1 * b1 + d2 * b2
        d2, d1 = d1, d0
    assert est.noise_bandwidth_hz(1e6, 30.0, 1000.0) == pytest.approx(float(h @ h) * 500.0, rel=1e-3)
    assert est.noise_bandwidth_hz(41.0, 30.0, 1000.0) < est.noise_bandwidth_hz(145.0, 30.0, 1000.0)


def test_that_replaying_the_true_lag_leaves_only_the_sensor_noise_and_a_wrong_one_more():
    p = PROFILES["cf20"]
    log = syn.hover_steps_log(p, 0.06, duration_s=8.0, seed=6)
    args = (*log.signal("controller.cmd_thrust"), *log.signal("controller.accelz"), p.imu)
    right = est.replay_residual(*args, 0.06, "syn").value
    wrong = est.replay_residual(*args, 0.24, "syn").value
    assert right == pytest.approx(est.noise_after_filters(p.imu)[0], rel=0.25)
    assert wrong > 3.0 * right
