"""ff_adapter.c: SI samples into the core's fixed point, saturated at the widest IMU range, NaN refused;
the clip levels per sensor."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st


def _sample(ff, acc, gyro, roll=0.0, pitch=0.0, tick=7, cmd=0):
    ffi, lib = ff
    inp = ffi.new("ffInput_t *")
    ok = lib.ffAdapterSampleFromSi(list(acc), list(gyro), roll, pitch, tick, cmd, inp)
    return ok, inp


def test_that_samples_saturate_at_the_widest_sensor_range_so_a_bmi088_reading_of_20_g_passes(ff):
    for acc, expect in [(16.0, 16.0), (20.0, 20.0), (24.5, 24.0), (1e30, 24.0), (-25.0, -24.0), (-16.0, -16.0)]:
        ok, inp = _sample(ff, (acc, 0.0, 0.0), (0.0, 0.0, 0.0))
        assert ok and inp.valid and inp.accQ16[0] == int(expect * 65536)
    for gyro, expect in [(2000.0, 2000.0), (2500.0, 2000.0), (-3e38, -2000.0)]:
        ok, inp = _sample(ff, (0.0, 0.0, 1.0), (0.0, gyro, 0.0))
        assert ok and inp.gyroQ16[1] == int(expect * 65536)


@pytest.mark.parametrize("where", range(8))
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_that_a_non_finite_value_anywhere_makes_an_invalid_zeroed_sample(ff, where, bad):
    vals = [0.5, -0.25, 1.0, 10.0, -20.0, 30.0, 5.0, -5.0]
    vals[where] = bad
    ok, inp = _sample(ff, vals[0:3], vals[3:6], vals[6], vals[7], tick=42, cmd=2)
    assert not ok and not inp.valid
    assert list(inp.accQ16) == [0, 0, 0] and list(inp.gyroQ16) == [0, 0, 0]
    assert (inp.tick, inp.cmd) == (42, 2)


def test_that_attitude_beyond_180_degrees_is_refused(ff):
    assert not _sample(ff, (0, 0, 1), (0, 0, 0), roll=180.01)[0]
    assert not _sample(ff, (0, 0, 1), (0, 0, 0), pitch=-181.0)[0]
    assert _sample(ff, (0, 0, 1), (0, 0, 0), roll=180.0, pitch=-180.0)[0]


@settings(max_examples=300, deadline=None)
@given(st.floats(-20.0, 20.0, width=32), st.floats(-2500.0, 2500.0, width=32))
def test_that_conversion_rounds_to_the_nearest_q16(ff, a, g):
    import numpy as np

    ok, inp = _sample(ff, (a, 0.0, 0.0), (0.0, 0.0, g))
    a32 = float(np.float32(min(max(a, -24.0), 24.0)))
    g32 = float(np.float32(min(max(g, -2000.0), 2000.0)))
    assert abs(inp.accQ16[0] - a32 * 65536) <= 0.5
    # float32 keeps 24 bits: 2000 deg/s in Q16 (1.3e8) rounds to 8 LSB before the conversion
    assert abs(inp.gyroQ16[2] - g32 * 65536) <= 8


def test_that_a_motor_ratio_maps_to_a_unit_force(ff):
    _, lib = ff
    assert lib.ffAdapterRatioToUnit(0) == 0.0
    assert lib.ffAdapterRatioToUnit(65535) == 1.0
    assert lib.ffAdapterRatioToUnit(32768) == pytest.approx(0.5, abs=1e-4)


@pytest.mark.parametrize("sensor, acc_range_g", [(0, 16.0), (1, 24.0)])
def test_that_the_clip_levels_sit_at_97_percent_of_each_sensors_full_scale(ff, sensor, acc_range_g):
    ffi, lib = ff
    p = ffi.new("ffParams_t *")
    lib.ffAdapterParamsDefault(p)
    lib.ffAdapterParamsSetSensor(p, sensor)
    c = ffi.new("ffConfig_t *")
    assert lib.ffAdapterConfigFromParams(p, c) == lib.FF_OK
    assert c.accRangeQ16 == int(acc_range_g * 65536) and c.gyroRangeQ16 == 2000 * 65536
    assert c.accClipQ16 == int(acc_range_g * 65536 * 97) // 100  # floor, exact
    assert c.gyroClipQ16 == 2000 * 65536 * 97 // 100


def test_that_an_unknown_sensor_is_refused_by_name(ff):
    ffi, lib = ff
    p = ffi.new("ffParams_t *")
    lib.ffAdapterParamsDefault(p)
    p.sensor = 2
    assert ffi.string(lib.ffErrorName(lib.ffAdapterConfigFromParams(p, ffi.new("ffConfig_t *")))) == b"sensor"
