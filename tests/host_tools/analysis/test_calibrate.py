"""The log-only calibration pieces: the stretch at rest, the correlation time behind every
uncertainty, the sample rate, the hover stretch and the cut probe."""

from __future__ import annotations

import numpy as np
import pytest

from host_tools.analysis import calibrate as cal
from host_tools.logs.flightlog import FlightLog


def _imu(t, acc, gyro):
    return FlightLog.from_blocks({"imu": {"t_s": t, **{f"acc.{a}": acc[:, i] for i, a in enumerate("xyz")},
                                          **{f"gyro.{a}": gyro[:, i] for i, a in enumerate("xyz")}}})


def test_that_the_rest_stretch_is_the_quiet_part_trimmed_by_a_window():
    rng = np.random.default_rng(0)
    t = np.arange(0.0, 12.0, 1e-3)
    acc = np.tile([0.0, 0.0, 1.0], (t.size, 1)) + rng.normal(0, 0.001, (t.size, 3))
    gyro = rng.normal(0, 0.1, (t.size, 3))
    moving = (t < 3.0) | (t > 9.0)
    gyro[moving] += 30.0 * np.sin(2 * np.pi * 2.0 * t[moving])[:, None]
    t0, t1 = cal.find_rest(t, acc, gyro)
    assert 3.0 < t0 <= 4.0 and 8.0 <= t1 < 9.0


def test_that_a_vehicle_never_still_has_no_rest_stretch():
    t = np.arange(0.0, 5.0, 1e-3)
    acc = np.tile([0.0, 0.0, 1.0], (t.size, 1))
    gyro = np.column_stack([20.0 * np.sin(2 * np.pi * t)] * 3)
    assert cal.find_rest(t, acc, gyro) is None
    assert cal.imu_at_rest(_imu(t, acc, gyro), "moving") == []


def test_that_white_noise_has_a_correlation_time_of_one_sample_and_a_filtered_one_more():
    x = np.random.default_rng(1).normal(size=20000)
    assert cal.tau_int(x) == pytest.approx(1.0, abs=0.1)
    smooth = np.convolve(x, np.ones(20) / 20, mode="valid")
    assert cal.tau_int(smooth) == pytest.approx(20.0, rel=0.25)  # a 20-sample box: tau_int = 20


def test_that_the_sample_rate_and_its_uncertainty_come_from_the_time_base():
    t = np.arange(0.0, 2.0, 2e-3) + np.random.default_rng(2).normal(0, 1e-5, 1000)
    log = FlightLog.from_blocks({"b": {"t_s": np.sort(t), "controller.accelz": np.ones(1000)}})
    e = cal.sample_rate(log, "controller.accelz", "x", key="log_hz")
    assert e.value == pytest.approx(500.0, rel=1e-3) and 0 < e.sigma < 1.0


def test_that_a_short_cut_of_every_motor_is_the_probe_and_a_landing_is_not():
    t = np.arange(0.0, 4.0, 1e-3)
    cmd = np.full(t.size, 40000.0)
    cmd[(t >= 3.5)] = 0.0  # the landing: motors off for good
    assert cal.find_cut_probe(t, cmd) is None
    cmd[(t >= 1.0) & (t < 1.2)] = 0.0  # 200 ms: longer than the probe may be
    assert cal.find_cut_probe(t, cmd) is None
    cmd[(t >= 2.0) & (t < 2.03)] = 0.0
    assert cal.find_cut_probe(t, cmd) == pytest.approx((2.0, 2.03), abs=1.5e-3)


def test_that_a_log_without_a_hover_has_no_hover_command():
    t = np.arange(0.0, 5.0, 2e-3)
    log = FlightLog.from_blocks({"b": {"t_s": t, "controller.cmd_thrust": np.zeros_like(t),
                                       "controller.accelz": np.ones_like(t)}})
    assert cal.hover(log, "controller.cmd_thrust", "controller.accelz", "ground") is None
