"""The IMU model: the firmware's biquad, the MPU's clip and quantization, noise, signs, estimator."""

from __future__ import annotations

import math

import numpy as np
import pytest

from core_support import require_core

require_core()

from sim_harness.sensors import imu  # noqa: E402


def _c():
    from sim_harness.core._ffcore import ffi, lib

    return ffi, lib


def _imu(noise_scale=0.0, acc_bias=(0, 0, 0), gyro_bias=(0, 0, 0), pitch_rad=0.0, seed=1, params=imu.MPU9250):
    ffi, lib = _c()
    cfg = ffi.new("ffsimImuConfig_t *")
    imu.fill_c_config(cfg, params, np.array(acc_bias, float), np.array(gyro_bias, float), noise_scale)
    state = ffi.new("ffsimImu_t *")
    lib.ffsimImuInit(state, cfg, seed, pitch_rad)
    return cfg, state


def _feed(cfg, state, acc, gyro, n_ms=1, sub=10):
    _, lib = _c()
    out = []
    for _ in range(n_ms):
        for _ in range(sub):
            lib.ffsimImuHw(state, cfg, list(acc), list(gyro), 1e-3 / sub)
        lib.ffsimImuSample(state, cfg)
        out.append((list(state.acc_g), list(state.gyro_dps), list(state.accRaw_g), state.estPitchOut_deg))
    return out


def test_that_the_c_biquad_equals_the_numpy_lpf2p_reference():
    ffi, lib = _c()
    x = np.random.default_rng(0).normal(0, 1, 500)
    f = ffi.new("ffsimBiquad_t *")
    lib.ffsimBiquadInit(f, 1000.0, 30.0)
    y_c = np.array([lib.ffsimBiquadApply(f, float(v)) for v in x])
    np.testing.assert_allclose(y_c, imu.lpf2p_reference(x, 1000.0, 30.0), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("fc", [30.0, 80.0])
def test_that_the_biquad_passes_dc_and_is_3db_down_at_its_cutoff(fc):
    b0, b1, b2, a1, a2 = imu.lpf2p_coefficients(1000.0, fc)
    z = np.exp(-1j * 2 * np.pi * np.array([0.0, fc]) / 1000.0)
    h = (b0 + b1 * z + b2 * z**2) / (1 + a1 * z + a2 * z**2)
    assert abs(h[0]) == pytest.approx(1.0, abs=1e-12)
    assert abs(h[1]) == pytest.approx(1 / math.sqrt(2), rel=1e-3)


def test_that_the_accelerometer_clips_at_16_g_and_rounds_to_its_16_bit_register():
    cfg, st = _imu()
    rows = _feed(cfg, st, (40.0, 0.3333, -40.0), (0, 0, 0), n_ms=200)
    raw = rows[-1][2]
    lsb = 16.0 / 32768.0
    assert raw[0] == pytest.approx(16.0 - lsb)  # int16 max 32767 counts
    assert raw[2] == pytest.approx(-16.0)
    assert raw[1] / lsb == pytest.approx(round(0.3333 / lsb))
    # The filtered value the firmware uses can never exceed the register's range.
    assert max(abs(r[0][0]) for r in rows) <= 16.0


def test_that_a_short_impact_spike_arrives_smoothed_late_and_below_its_peak():
    cfg, st = _imu()
    _feed(cfg, st, (0.0, 0.0, 1.0), (0, 0, 0), n_ms=50)
    spike = _feed(cfg, st, (-100.0, 0.0, 1.0), (0, 0, 0), n_ms=3)  # a 3 ms, 100 g hit
    after = _feed(cfg, st, (0.0, 0.0, 1.0), (0, 0, 0), n_ms=40)
    seen = [r[0][0] for r in spike + after]
    k = int(np.argmin(seen))
    assert -16.0 < min(seen) < -2.0  # smoothed far below the clip
    assert k >= 3  # the peak comes after the hit is over


def test_that_noise_per_sample_matches_the_datasheet_density_behind_the_dlpf():
    cfg, st = _imu(noise_scale=1.0, seed=7)
    rows = _feed(cfg, st, (0.0, 0.0, 1.0), (0.0, 0.0, 0.0), n_ms=4000, sub=1)
    raw_x = np.array([r[2][0] for r in rows])
    acc_sigma, _ = imu.ImuParams().noise_sigma()
    assert np.std(raw_x) == pytest.approx(acc_sigma, rel=0.1)
    assert abs(np.mean(raw_x)) < 3 * acc_sigma / math.sqrt(4000) + 16 / 32768


def test_that_the_one_adapter_gives_the_firmware_signs():
    g = 9.80665
    # Level at rest: acc.z = +1 g.
    acc, gyro = imu.plant_to_firmware(np.array([0.0, g]), 0.0, 0.0, g)
    np.testing.assert_allclose(acc, [0, 0, 1], atol=1e-12)
    # Nose up 30 deg at rest: gravity's reaction has a +x part.
    acc, _ = imu.plant_to_firmware(np.array([0.0, g]), math.radians(30), 0.0, g)
    assert acc[0] == pytest.approx(0.5) and acc[2] == pytest.approx(math.cos(math.radians(30)))
    # Pitching nose up: gyro.y < 0 (d(pitch)/dt = -gyro.y).
    _, gyro = imu.plant_to_firmware(np.array([0.0, g]), 0.0, 1.0, g)
    assert gyro[1] == pytest.approx(-math.degrees(1.0))


def test_that_the_c_adapter_equals_the_python_adapter():
    ffi, lib = _c()
    rng = np.random.default_rng(5)
    for _ in range(20):
        a = rng.normal(0, 50, 2)
        pitch, rate = rng.uniform(-3, 3), rng.normal(0, 10)
        acc, gyro = ffi.new("double[3]"), ffi.new("double[3]")
        lib.ffsimPlantToFirmware(a.tolist(), pitch, rate, 9.80665, acc, gyro)
        acc_py, gyro_py = imu.plant_to_firmware(a + np.array([0.0, 9.80665]), pitch, rate, 9.80665)
        np.testing.assert_allclose(list(acc), acc_py, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(list(gyro), gyro_py, rtol=1e-12, atol=1e-12)


def test_that_the_estimator_holds_a_steady_pitch_and_follows_the_gyro():
    pitch = math.radians(-30)
    cfg, st = _imu(pitch_rad=pitch)
    acc, _ = imu.plant_to_firmware(np.array([0.0, 9.80665]), pitch, 0.0, 9.80665)
    rows = _feed(cfg, st, acc, (0, 0, 0), n_ms=500)
    assert rows[-1][3] == pytest.approx(-30.0, abs=0.1)
    # A pure rotation nose up at 50 deg/s for 0.4 s (gyro.y = -50) with a stale accelerometer:
    # the estimate moves by nearly 20 deg (the accelerometer pulls it back a little).
    rows = _feed(cfg, st, acc, (0, -50.0, 0), n_ms=400)
    assert 15.0 < rows[-1][3] - (-30.0) < 20.5


def test_that_the_estimated_pitch_folds_at_90_degrees_like_the_firmwares_euler_pitch():
    pitch = math.radians(100)
    cfg, st = _imu(pitch_rad=pitch)
    acc, _ = imu.plant_to_firmware(np.array([0.0, 9.80665]), pitch, 0.0, 9.80665)
    rows = _feed(cfg, st, acc, (0, 0, 0), n_ms=100)
    assert rows[-1][3] == pytest.approx(80.0, abs=0.2)


def test_that_the_bmi088_clips_at_24_g_so_16_to_24_g_pass():
    cfg, st = _imu(params=imu.BMI088)
    rows = _feed(cfg, st, (20.0, 0.0, -40.0), (0, 0, 0), n_ms=200)
    lsb = 24.0 / 32768.0
    assert rows[-1][2][0] == pytest.approx(20.0, abs=lsb) and rows[-1][2][2] == pytest.approx(-24.0)


@pytest.mark.parametrize("params", [imu.MPU9250, imu.BMI088], ids=lambda p: p.name)
def test_that_the_c_imu_equals_the_numpy_chain_on_a_wall_contact(params):
    # the numpy chain (imu.firmware_samples) is what the detector's evidence runs on; the C one flies the trials
    from sim_harness.sensors.contact import wall_contact

    acc_true, _ = wall_contact(1.0, 0.005, 3.3, 30.0, n_ms=1100)
    fw, _ = imu.firmware_samples(acc_true, np.zeros_like(acc_true), 10_000.0, params, None)
    cfg, st = _imu(params=params)
    _, lib = _c()
    c = []
    for k in range(1100):
        for i in range(10):
            lib.ffsimImuHw(st, cfg, list(acc_true[10 * k + i]), [0.0, 0.0, 0.0], 1e-4)
        lib.ffsimImuSample(st, cfg)
        c.append(st.acc_g[0])
    # the C model latches the 1.6 kHz output on the plant step that crosses it (here 0.1 ms): within
    # one LSB of its register away from the contact, a few mg on its steepest slope
    assert np.abs(np.array(c) - fw[:, 0]).max() < (0.02 if params.acc_odr_hz > 1000 else 1e-9)


def test_that_the_bmi088_passes_a_short_hit_stronger_than_the_mpu9250():
    from sim_harness.sensors.contact import wall_contact

    # the softest contact, 10.5 ms after its start (the detector's deadline, docs/detector.md)
    acc_true, first = wall_contact(0.5, 0.02, 9.5, 45.0, n_ms=1100)
    peaks = [-(imu.firmware_samples(acc_true, np.zeros_like(acc_true), 10_000.0, p, None)[0][first:first + 11, 0]
               + 0.05).min() for p in (imu.MPU9250, imu.BMI088)]
    assert peaks[1] > 1.3 * peaks[0]  # 145 Hz against 41 Hz hardware filtering


@pytest.mark.parametrize("channel, cutoff_hz", [("acc", 41.0), ("gyro", 98.0)])
def test_that_the_hardware_low_pass_is_first_order_at_its_datasheet_cutoff(channel, cutoff_hz):
    # The MPU's DLPF ahead of the register (41 Hz acc, 98 Hz gyro: imu.ImuParams and its source):
    # after a unit step the filtered value is 1 - exp(-2 pi fc t), however the time is cut into steps.
    _, lib = _c()
    cfg, st = _imu()
    assert (cfg.accHwHz if channel == "acc" else cfg.gyroHwHz) == cutoff_hz
    lib.ffsimImuHw(st, cfg, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], 1e-3)  # primes the filter at zero
    t_s, seen = 0.0, []
    for dt in [1e-4] * 10 + [1e-3] * 9 + [2.5e-4] * 4:  # 1 ms, 10 ms, 11 ms
        step = [1.0, 0.0, 0.0]
        lib.ffsimImuHw(st, cfg, step if channel == "acc" else [0.0] * 3, step if channel == "gyro" else [0.0] * 3, dt)
        t_s += dt
        seen.append((t_s, (st.accHw_g if channel == "acc" else st.gyroHw_dps)[0]))
    for t, y in seen:
        assert y == pytest.approx(1.0 - math.exp(-2.0 * math.pi * cutoff_hz * t), rel=1e-9), t
