"""Params and config: every field refused below and above its range, as NaN and as infinity, by its own code."""

from __future__ import annotations

import dataclasses
import math

import pytest

from host_tools.errors import UsageError
from sim_harness.core.binding import Core, CoreParams, param_ranges

# field: (just below the range, just above it, lowest accepted, highest accepted)
EDGES: dict[str, tuple[float, float, float, float]] = {
    "approachPitch_deg": (-0.001, 60.001, 0.0, 60.0),
    "approachThrust_N": (-0.001, 0.6388, 0.0, 0.6387),
    "approachDuration_s": (0.004, 60.006, 0.01, 60.0),
    "impactAcc_g": (0.499, 16.001, 0.5, 16.0),
    "armDelay_s": (-0.001, 1.5, 0.0, 1.49),  # below approachDuration_s (1.5 s)
    "kp": (-1e-6, 100.001, 0.0, 100.0),
    "kd": (-0.001, 100.5, 0.0, 100.0),
    "pdFullScale_N": (0.0099, 100.001, 0.01, 100.0),
    "flapThrustMax": (-0.001, 1.001, 0.0, 1.0),
    "thetaRef_deg": (89.999, 270.001, 90.0, 270.0),
    "legAngle_deg": (-90.001, 90.001, -90.0, 90.0),
    # 4.3e-4 deg/s and deg rounded to 0 rad once and were accepted: below 1 deg/s, 0.5 deg never perches
    "perchRate_dps": (0.999, 200.001, 1.0, 200.0),
    "perchBand_deg": (0.499, 90.001, 0.5, 90.0),
    "perchHold_s": (0.0, 60.01, 0.01, 60.0),
    "flipTimeout_s": (-1.0, 61.0, 0.01, 60.0),
    "flapTimeout_s": (0.004, 1e9, 0.01, 60.0),
    "stuckTime_s": (0.0, 60.006, 0.01, 60.0),
    "clipTime_s": (-0.01, 1e30, 0.01, 60.0),
    "flapArmRate_dps": (4.999, 500.001, 5.0, 500.0),
}
NUMERIC = [f.name for f in dataclasses.fields(CoreParams) if f.name not in ("strategy", "sensor")]


def _error_of(ff, params: CoreParams) -> str:
    ffi, lib = ff
    from sim_harness.core.binding import _c_params

    cfg = ffi.new("ffConfig_t *")
    return ffi.string(lib.ffErrorName(lib.ffAdapterConfigFromParams(_c_params(params), cfg))).decode()


def test_that_every_numeric_param_has_edges_under_test():
    assert sorted(EDGES) == sorted(NUMERIC) == sorted(param_ranges())


def test_that_the_defaults_are_the_papers_and_valid():
    p = CoreParams()
    assert (p.kp, p.kd, p.approachPitch_deg) == (0.1, 1.5, 30.0)
    # level at 30 deg on the 42 g Crazyflie 2.0: m g / cos 30 deg
    assert p.approachThrust_N == pytest.approx(0.042 * 9.81 / math.cos(math.radians(30.0)), abs=5e-4)
    assert (p.pdFullScale_N, p.flapThrustMax, p.thetaRef_deg, p.legAngle_deg) == (2.0, 1.0, 180.0, 0.0)
    assert p.strategy == "flip-and-flap"
    Core(p)


@pytest.mark.parametrize("name", NUMERIC)
@pytest.mark.parametrize("side", ["below", "above"])
def test_that_a_param_out_of_range_is_refused_by_its_own_error_naming_the_range(ff, name, side):
    below, above, _, _ = EDGES[name]
    params = dataclasses.replace(CoreParams(), **{name: below if side == "below" else above})
    assert _error_of(ff, params) == name
    with pytest.raises(UsageError, match=rf"core param {name} = .* out of range: allowed "):
        Core(params)


@pytest.mark.parametrize("name", NUMERIC)
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_that_a_non_finite_param_is_refused_by_its_own_error(ff, name, value):
    params = dataclasses.replace(CoreParams(), **{name: value})
    assert _error_of(ff, params) == name
    with pytest.raises(UsageError, match=rf"core param {name} = .* not a finite number"):
        Core(params)


@pytest.mark.parametrize("name", NUMERIC)
def test_that_the_range_ends_are_accepted(ff, name):
    _, _, lo, hi = EDGES[name]
    base = CoreParams(armDelay_s=0.0) if name == "approachDuration_s" else CoreParams()
    for v in (lo, hi):
        assert _error_of(ff, dataclasses.replace(base, **{name: v})) == "ok", (name, v)


def test_that_an_unknown_strategy_is_refused(ff):
    ffi, lib = ff
    with pytest.raises(UsageError, match="strategy = 'flap' unknown: allowed flip, flip-and-flap"):
        Core(CoreParams(strategy="flap"))
    p = ffi.new("ffParams_t *")
    lib.ffAdapterParamsDefault(p)
    p.strategy = 2
    assert lib.ffAdapterConfigFromParams(p, ffi.new("ffConfig_t *")) == lib.FF_ERR_STRATEGY


def test_that_a_refused_params_block_leaves_the_config_untouched(ff):
    ffi, lib = ff
    p = ffi.new("ffParams_t *")
    lib.ffAdapterParamsDefault(p)
    p.kd = -1.0
    cfg = ffi.new("ffConfig_t *")
    cfg.kpQ16 = 12345
    assert lib.ffAdapterConfigFromParams(p, cfg) == lib.FF_ERR_KD
    assert cfg.kpQ16 == 12345
    assert lib.ffAdapterConfigFromParams(ffi.NULL, cfg) == lib.FF_ERR_NULL
    assert lib.ffAdapterConfigFromParams(p, ffi.NULL) == lib.FF_ERR_NULL


# The core checks its fixed-point config itself too (a caller may bypass the adapter).
Q16 = 65536
CONFIG_EDGES = {  # field: (error, a value below, a value above)
    "approachPitchQ16": ("approachPitch_deg", -1, 60 * Q16 + 1),
    "approachTicks": ("approachDuration_s", 0, 6001),
    "impactAccQ16": ("impactAcc_g", Q16 // 2 - 1, 16 * Q16 + 1),
    "armTicks": ("armDelay_s", None, 400),
    "kpQ16": ("kp", -1, 100 * Q16 + 1),
    "kdQ16": ("kd", -(2**31), 2**31 - 1),
    "pdFullScaleQ16": ("pdFullScale_N", 654, 100 * Q16 + 1),
    "thetaRefQ16": ("thetaRef_deg", 90 * Q16 - 1, 270 * Q16 + 1),
    "legAngleQ16": ("legAngle_deg", -90 * Q16 - 1, 90 * Q16 + 1),
    "perchRateQ16": ("perchRate_dps", Q16 - 1, 200 * Q16 + 1),
    "perchBandQ16": ("perchBand_deg", Q16 // 2 - 1, 90 * Q16 + 1),
    "flapArmRateQ16": ("flapArmRate_dps", 5 * Q16 - 1, 500 * Q16 + 1),
    "perchHoldTicks": ("perchHold_s", 0, 6001),
    "flipTimeoutTicks": ("flipTimeout_s", 0, 2**32 - 1),
    "flapTimeoutTicks": ("flapTimeout_s", 0, 6001),
    "stuckTicks": ("stuckTime_s", 0, 6001),
    "clipTicks": ("clipTime_s", 0, 6001),
    "accRangeQ16": ("sensor", 2 * Q16 - 1, 24 * Q16 + 1),
    "gyroRangeQ16": ("sensor", 125 * Q16 - 1, 2000 * Q16 + 1),
    # the clip level lies in [range / 2, range] (the MPU-9250's 16 g and 2000 deg/s here)
    "accClipQ16": ("sensor", 8 * Q16 - 1, 16 * Q16 + 1),
    "gyroClipQ16": ("sensor", 1000 * Q16 - 1, 2000 * Q16 + 1),
}


@pytest.mark.parametrize("field", sorted(CONFIG_EDGES))
def test_that_the_core_refuses_each_config_field_out_of_range(ff, field):
    ffi, lib = ff
    from sim_harness.core.binding import config_from_params

    error, below, above = CONFIG_EDGES[field]
    for value in (below, above):
        if value is None:
            continue
        cfg = config_from_params(CoreParams())
        setattr(cfg, field, value)
        assert ffi.string(lib.ffErrorName(lib.ffCoreConfigCheck(cfg))).decode() == error, (field, value)
        core = ffi.new("ffCore_t *")
        assert ffi.string(lib.ffErrorName(lib.ffCoreInit(core, cfg))).decode() == error


def test_that_the_config_check_covers_every_error_code(ff):
    _, lib = ff
    named = {e for e, _, _ in CONFIG_EDGES.values()} | {"strategy", "approachThrust_N", "flapThrustMax"}
    assert len(named) == lib.FF_ERR_COUNT - 2  # all but ok and null


def test_that_the_smallest_accepted_settled_bounds_still_convert_to_a_nonzero_bound_in_radians(ff):
    from sim_harness.core.binding import config_from_params, ffi, lib

    core = ffi.new("ffCore_t *")
    params = CoreParams(perchRate_dps=1.0, perchBand_deg=0.5, flapArmRate_dps=5.0)
    assert lib.ffCoreInit(core, config_from_params(params)) == 0
    assert core.coeffs.perchRateQ16 == round(math.radians(1.0) * Q16)
    assert core.coeffs.perchBandQ16 == round(math.radians(0.5) * Q16)


@pytest.mark.parametrize("total_n, raw", [(0.0, 0), (0.002, 0), (0.447, 51970), (0.476, 54171), (0.6387, 65525)])
def test_that_the_approach_thrust_in_newtons_becomes_the_raw_command_of_foersters_map(total_n, raw):
    from sim_harness.core.binding import lib

    assert lib.ffAdapterThrustCommandFromN(total_n) == raw
    if raw:  # and back through the quadratic: within one count's force
        u = raw
        per_motor = 2.130295e-11 * u * u + 1.032633e-6 * u + 5.484560e-4
        assert 4 * per_motor == pytest.approx(total_n, abs=4 * (2 * 2.130295e-11 * u + 1.032633e-6))


def test_that_an_unknown_sensor_name_is_refused_with_the_allowed_ones():
    with pytest.raises(UsageError, match="sensor = 'lsm6' unknown: allowed mpu9250, bmi088"):
        Core(CoreParams(sensor="lsm6"))


@pytest.mark.parametrize("sensor", ["mpu9250", "bmi088"])
def test_that_each_sensors_defaults_are_valid_and_name_it(sensor):
    p = CoreParams.for_sensor(sensor)
    assert p.sensor == sensor
    Core(p)


@pytest.mark.parametrize("fraction", [0.0, 0.1, 0.25, 0.5, 0.7, 0.9, 0.9999, 1.0])
def test_that_flap_thrust_max_rounds_to_the_nearest_uq016_step(fraction):
    # 0.5 -> 32767.5 steps: rounded is 32768, truncated 32767. The adapter works in float32: the
    # product is rounded to float32 before the half is added (0.7 -> 45874.4995 -> 45874.5 -> 45875).
    import numpy as np

    from sim_harness.core.binding import config_from_params

    cfg = config_from_params(CoreParams(flapThrustMax=fraction))
    product = np.float32(fraction) * np.float32(65535.0)
    assert cfg.flapThrustMax == math.floor(np.float32(product + np.float32(0.5)))
    assert abs(cfg.flapThrustMax - float(np.float32(fraction)) * 65535.0) <= 0.5 + 65535 * 2.0**-24  # + the product's float32 rounding
