"""host_tools/names.py speaks the C core's enums: phases, abort reasons, strategies, error names."""

from __future__ import annotations

import dataclasses

from host_tools import names


def _name(ffi, fn, i) -> str:
    return ffi.string(fn(i)).decode()


def test_that_phases_match_the_c_enum_and_names(ff):
    ffi, lib = ff
    assert len(names.PHASES) == lib.FF_PHASE_COUNT
    assert tuple(_name(ffi, lib.ffPhaseName, i) for i in range(lib.FF_PHASE_COUNT)) == names.PHASES
    for i, n in enumerate(names.PHASES):
        assert getattr(lib, f"FF_PHASE_{n.upper()}") == i


def test_that_abort_reasons_match_the_c_enum_and_names(ff):
    ffi, lib = ff
    assert len(names.ABORT_REASONS) == lib.FF_ABORT_COUNT
    assert tuple(_name(ffi, lib.ffAbortName, i) for i in range(lib.FF_ABORT_COUNT)) == names.ABORT_REASONS
    assert lib.FF_ABORT_SENSOR_CLIPPED == names.ABORT_REASONS.index("sensor_clipped")


def test_that_strategies_match_the_c_enum(ff):
    _, lib = ff
    assert names.STRATEGIES.index("flip") == lib.FF_STRATEGY_FLIP
    assert names.STRATEGIES.index("flip-and-flap") == lib.FF_STRATEGY_FLIP_AND_FLAP


def test_that_error_names_are_the_params_fields_they_refuse(ff):
    ffi, lib = ff
    from sim_harness.core.binding import CoreParams

    errs = [_name(ffi, lib.ffErrorName, i) for i in range(2, lib.FF_ERR_COUNT)]
    assert errs == [f.name for f in dataclasses.fields(CoreParams)]
    assert [f for f, _ in ffi.typeof("ffParams_t").fields] == errs
    # every field is a flipflap param but the sensor, which the app reads from the firmware's sensor type
    assert {p.field for p in names.APP_PARAMS if p.field} == set(errs) - {"sensor"}


def test_that_sensors_match_the_c_enum(ff):
    _, lib = ff
    assert names.SENSORS.index("mpu9250") == lib.FF_SENSOR_MPU9250 == 0
    assert names.SENSORS.index("bmi088") == lib.FF_SENSOR_BMI088
    assert len(names.SENSORS) == lib.FF_SENSOR_COUNT


def test_that_out_of_range_enums_have_a_placeholder_name(ff):
    ffi, lib = ff
    for fn, n in ((lib.ffPhaseName, lib.FF_PHASE_COUNT), (lib.ffAbortName, lib.FF_ABORT_COUNT),
                  (lib.ffErrorName, lib.FF_ERR_COUNT)):
        assert _name(ffi, fn, n) == _name(ffi, fn, -1) == "?"
