"""Sensor faults and bad samples: each ends an active maneuver in abort with motors off."""

from __future__ import annotations

import math

import pytest

from core_drive import APPROACH, HOVER, Drive


def _approaching(**params) -> Drive:
    d = Drive(**params)
    d.start()
    return d


def test_that_a_stuck_imu_aborts_after_the_stuck_time():
    d = _approaching()
    n = d.ticks(d.params.stuckTime_s)
    d.step(APPROACH, pitch=-30.0, jitter=False)
    for _ in range(n - 1):
        assert d.step(APPROACH, pitch=-30.0, jitter=False).phase == "approach"
    out = d.step(APPROACH, pitch=-30.0, jitter=False)
    assert (out.phase, out.abort_reason, out.mode) == ("abort", "sensor_stuck", "off")


@pytest.mark.parametrize("channel", range(6))
def test_that_one_frozen_channel_aborts_after_the_stuck_time_while_the_others_live(channel):
    d = _approaching()
    n = d.ticks(d.params.stuckTime_s)
    outs = []
    for i in range(n + 1):
        acc = [APPROACH[k] + 1e-3 * (i % 2) * (k != channel) for k in range(3)]
        gyro = [0.5 * (i % 2) * (k + 3 != channel) for k in range(3)]
        outs.append(d.step(acc, gyro=gyro, pitch=-30.0, jitter=False))
    # the frozen value repeats from the second sample on: n repeats on sample n + 1
    assert [o.phase for o in outs[:-1]] == ["approach"] * n
    assert (outs[-1].phase, outs[-1].abort_reason, outs[-1].mode) == ("abort", "sensor_stuck", "off")


def test_that_a_frozen_gyro_y_in_the_flap_stops_the_rear_motors_within_the_stuck_time():
    d = Drive()
    d.impact()
    d.step(HOVER, gyro=(0.0, 300.0, 0.0))  # flipping up arms the flap
    outs = [d.step(HOVER, gyro=(0.0, -100.0, 0.0), jitter=True)]  # swinging down: flap
    assert outs[0].phase == "flap"
    for i in range(d.ticks(d.params.stuckTime_s) + 1):
        outs.append(d.step((1e-3 * (i % 2), 0.0, 1.0), gyro=(1e-2 * (i % 2), -100.0, 0.0), jitter=False))
    assert (outs[-1].phase, outs[-1].abort_reason, outs[-1].motor) == ("abort", "sensor_stuck", (0.0,) * 4)
    assert sum(o.phase == "flap" for o in outs) <= d.ticks(d.params.stuckTime_s) + 1


def test_that_gyro_saturation_after_the_impact_aborts_at_once_so_a_wrong_pitch_never_drives_the_flap():
    d = Drive()
    d.impact()
    out = d.step(HOVER, gyro=(0.0, 2600.0, 0.0))  # flipping up faster than the gyro measures
    assert (out.phase, out.abort_reason, out.mode) == ("abort", "sensor_clipped", "off")


def test_that_gyro_saturation_before_the_impact_is_only_a_clip_fault_after_the_clip_time():
    d = _approaching()
    assert d.step(APPROACH, gyro=(0.0, 2000.0, 0.0), pitch=-30.0).phase == "approach"


# What a saturated sensor reads after the firmware's scaling (ff_adapter.h, FF_ADAPTER_CLIP_PERCENT):
# the MPU-9250's acc 15.9995 g / accScale, its gyro (32767 - bias) x 4000 / 65536 deg/s.
SATURATED_ACC_G = 15.9995 / 1.02  # accScale 1.02: 15.686 g
SATURATED_GYRO_DPS = (32767 - 30) * 4000 / 65536  # a bias of 30 LSB: 1998.1 deg/s


@pytest.mark.parametrize("gyro", [(0.0, 2000.0, 0.0), (-1e6, 0.0, 0.0), (0.0, 0.0, SATURATED_GYRO_DPS)])
def test_that_a_gyro_pinned_at_its_clip_level_in_the_approach_aborts_after_the_clip_time(gyro):
    d = _approaching(impactAcc_g=16.0)  # keep the deceleration test out of the way
    n = d.ticks(d.params.clipTime_s)
    for _ in range(n - 1):
        assert d.step(APPROACH, gyro=gyro, pitch=-30.0).phase == "approach"
    out = d.step(APPROACH, gyro=gyro, pitch=-30.0)
    assert (out.phase, out.abort_reason, out.mode) == ("abort", "sensor_clipped", "off")


@pytest.mark.parametrize("acc", [(0.0, 0.0, SATURATED_ACC_G), (0.0, 0.0, -40.0), (0.0, 16.0, 1.0)])
def test_that_a_saturated_accelerometer_reading_below_16_g_is_an_impact_in_the_approach(acc):
    # the defect: only exactly 16 g counted, and a saturated MPU-9250 reads 15.9995 g / accScale
    d = _approaching(impactAcc_g=16.0)
    assert d.step(APPROACH, pitch=-30.0).phase == "approach"
    assert d.step(acc, pitch=-30.0).phase == "impact"


def test_that_a_saturated_gyro_y_after_the_impact_aborts_at_once_though_it_reads_below_2000_dps():
    # the case: 1999.94 deg/s after the impact gave no abort
    for rate in (1999.94, SATURATED_GYRO_DPS):
        d = Drive()
        d.impact()
        out = d.step(HOVER, gyro=(0.0, rate, 0.0))
        assert (out.phase, out.abort_reason, out.mode) == ("abort", "sensor_clipped", "off")


def test_that_an_accelerometer_pinned_after_the_impact_aborts_after_the_clip_time():
    d = Drive()
    d.impact()
    n = d.ticks(d.params.clipTime_s)
    outs = [d.step((0.0, 0.0, SATURATED_ACC_G), gyro=(0.0, 100.0, 0.0)) for _ in range(n)]
    assert [o.phase for o in outs[:-1]] == ["flip"] * (n - 1)
    assert (outs[-1].phase, outs[-1].abort_reason, outs[-1].mode) == ("abort", "sensor_clipped", "off")


def test_that_a_short_clip_after_the_impact_like_its_peak_is_no_fault():
    d = Drive()
    d.impact()
    for _ in range(3):
        for _ in range(d.ticks(d.params.clipTime_s) - 1):
            d.step((0.0, 0.0, 16.0), gyro=(0.0, 100.0, 0.0))
        assert d.step(HOVER, gyro=(0.0, 100.0, 0.0)).phase == "flip"


def test_that_just_below_the_clip_level_is_no_fault():
    d = _approaching(impactAcc_g=16.0)
    for _ in range(3 * d.ticks(d.params.clipTime_s)):
        assert d.step((0.0, 0.0, 15.5), gyro=(0.0, 1939.0, 0.0), pitch=-30.0).phase == "approach"


def test_that_a_bmi088_reading_of_20_g_is_no_clip_where_it_would_be_on_the_mpu9250():
    d = _approaching(impactAcc_g=16.0, sensor="bmi088")
    for _ in range(3 * d.ticks(d.params.clipTime_s)):
        assert d.step((0.0, 0.0, 20.0), pitch=-30.0).phase == "approach"
    assert d.step((0.0, 0.0, 23.5), pitch=-30.0).phase == "impact"  # 97 % of 24 g: 23.28 g
    d = _approaching(impactAcc_g=16.0)
    assert d.step((0.0, 0.0, 20.0), pitch=-30.0).phase == "impact"


@pytest.mark.parametrize("jump", [0, 2, -1, 1000])
def test_that_a_repeated_or_jumping_tick_aborts(jump):
    d = _approaching()
    d.step(APPROACH, pitch=-30.0)
    out = d.step(APPROACH, pitch=-30.0, tick=d.tick + jump)
    assert (out.phase, out.abort_reason, out.mode) == ("abort", "tick", "off")


def test_that_the_tick_may_wrap_around_32_bits():
    d = Drive()
    d.step(tick=2**32 - 2)
    d.step(cmd="start", tick=2**32 - 1)
    assert d.step(APPROACH, pitch=-30.0, tick=0).phase == "approach"
    assert d.step(APPROACH, pitch=-30.0, tick=1).phase == "approach"


@pytest.mark.parametrize("bad", [
    dict(acc=(math.nan, 0.0, 1.0)), dict(acc=(0.0, math.inf, 1.0)), dict(gyro=(0.0, -math.inf, 0.0)),
    dict(gyro=(math.nan, 0.0, 0.0)), dict(pitch=math.nan), dict(roll=math.inf),
    dict(pitch=180.5), dict(roll=-200.0),
])
def test_that_an_invalid_sample_aborts_with_motors_off(bad):
    d = _approaching()
    kw = dict(acc=APPROACH, pitch=-30.0)
    kw.update(bad)
    out = d.step(**kw)
    assert (out.phase, out.abort_reason, out.mode, out.motor) == ("abort", "input", "off", (0.0,) * 4)


def test_that_faults_in_idle_keep_the_core_idle_and_start_needs_a_valid_sample():
    d = Drive()
    for _ in range(50):
        d.step((16.0, 0.0, 1.0), jitter=False)  # clipped and stuck
    d.step(HOVER, tick=d.tick + 5)  # jump
    out = d.step(HOVER, pitch=math.nan, cmd="start")
    assert out.phase == "idle"
    assert d.step(HOVER, cmd="start").phase == "approach"


def test_that_a_core_without_a_valid_config_keeps_motors_off(ff):
    ffi, lib = ff
    core = ffi.new("ffCore_t *")
    cfg = ffi.new("ffConfig_t *")  # all zero: approachTicks 0 is out of range
    assert lib.ffCoreInit(core, cfg) == lib.FF_ERR_APPROACH_DURATION
    inp = ffi.new("ffInput_t *")
    lib.ffAdapterSampleFromSi([0.0, 0.0, 1.0], [0.0, 0.0, 0.0], 0.0, 0.0, 1, lib.FF_CMD_START, inp)
    out = ffi.new("ffOutput_t *")
    lib.ffCoreStep(core, inp, out)
    assert (out.phase, out.abortReason, out.mode) == (lib.FF_PHASE_ABORT, lib.FF_ABORT_INPUT, lib.FF_MODE_OFF)
    assert list(out.motorRatio) == [0, 0, 0, 0]
    lib.ffCoreStep(ffi.NULL, inp, out)
    assert out.phase == lib.FF_PHASE_ABORT
    lib.ffCoreStep(core, ffi.NULL, out)
    assert out.abortReason == lib.FF_ABORT_INPUT
    lib.ffCoreStep(core, inp, ffi.NULL)  # nothing to write: must not crash
    assert lib.ffCoreInit(ffi.NULL, cfg) == lib.FF_ERR_NULL
    assert lib.ffCoreInit(core, ffi.NULL) == lib.FF_ERR_NULL


def test_that_the_core_clamps_raw_samples_that_bypass_the_adapter(ff):
    ffi, lib = ff
    from sim_harness.core.binding import Core

    core = Core()
    inp = ffi.new("ffInput_t *")
    inp.valid = True
    inp.accQ16 = [2**31 - 1, -(2**31), 0]
    inp.gyroQ16 = [0, -(2**31), 0]
    inp.tick = 1
    out = core.step_fixed(inp)
    assert out.theta_rate_radps == pytest.approx(2000.0 * math.pi / 180.0, abs=1e-3)
    assert out.phase == "idle"
