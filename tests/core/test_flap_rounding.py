"""The rear pair's flap command, to the last bit: an exact integer reference of the core's PD thrust.

The float reference (test_core_ref.py) bounds the command within about one LSB, which a command
truncated instead of rounded also meets. Here the core's own PD terms (pTermQ16, dTermQ16 in its
output) go through an integer model of ff_core.c's last steps, written from the contract in its
comments rather than its code: the sum saturated to int32, times floor(2^32 / pdFullScaleQ16)
rounded half away from zero at 16 bits and saturated, clamped to [0, 1] in Q16.16, then scaled by
flapThrustMax (UQ0.16) and rounded to the nearest UQ0.16 step. Every flap command must equal it.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from sim_harness.core.binding import CoreParams, config_from_params, ffi, lib

INT32_MIN, INT32_MAX = -(2**31), 2**31 - 1
Q16_ONE = 65536


def mul_q16_round_sat(a: int, b: int) -> int:
    """a * b / 2^16 rounded to nearest (halves away from zero), saturated to int32."""
    p = a * b
    m = (abs(p) + (1 << 15)) >> 16
    r = -m if p < 0 else m
    return min(max(r, INT32_MIN), INT32_MAX)


def flap_command(p_q16: int, d_q16: int, full_scale_q16: int, max_uq16: int, *, rounded: bool = True) -> int:
    """The flap thrust (UQ0.16) for PD terms p and d (Q16.16 N); rounded=False is the truncating variant."""
    u_q16 = min(max(p_q16 + d_q16, INT32_MIN), INT32_MAX)
    inv_q16 = (1 << 32) // full_scale_q16  # Q16.16 1/N
    frac_q16 = min(max(mul_q16_round_sat(u_q16, inv_q16), 0), Q16_ONE)
    return (frac_q16 * max_uq16 + (1 << 15 if rounded else 0)) >> 16


def flap_step(cfg, theta_deg: float, rate_dps: float) -> tuple[int, int, int]:
    """One flap-phase step of the C core at (theta, rate): (flapThrust, pTermQ16, dTermQ16)."""
    core = ffi.new("ffCore_t *")
    assert lib.ffCoreInit(core, cfg) == lib.FF_OK
    core.state.phase = lib.FF_PHASE_FLAP
    core.state.impact = True
    core.state.pitchQ16 = round((theta_deg - 90.0) * Q16_ONE)  # leg angle 0: theta = pitch + 90 deg
    inp = ffi.new("ffInput_t *")
    inp.valid = True
    inp.accQ16 = [1, 2, Q16_ONE]
    inp.gyroQ16 = [0, round(-rate_dps * Q16_ONE), 0]  # theta rises as the body pitches down (gyro.y < 0)
    inp.tick = 1
    out = ffi.new("ffOutput_t *")
    lib.ffCoreStep(core, inp, out)
    assert out.phase == lib.FF_PHASE_FLAP
    assert out.motorRatio[1] == out.motorRatio[2] == out.flapThrust  # the rear pair carries the command
    return int(out.flapThrust), int(out.pTermQ16), int(out.dTermQ16)


def make_config(kp: float, kd: float, full_scale_q16: int, max_uq16: int):
    cfg = config_from_params(CoreParams(strategy="flip-and-flap", kp=kp, kd=kd, legAngle_deg=0.0))
    cfg.pdFullScaleQ16 = full_scale_q16
    cfg.flapThrustMax = max_uq16
    return cfg


def test_that_the_reference_rounds_where_truncation_would_not():
    # the reference itself: half an LSB of output rounds up, less does not
    assert flap_command(0, 32768, Q16_ONE, 65535) == 32768  # 0.5 * 65535 = 32767.5 -> 32768
    assert flap_command(0, 32768, Q16_ONE, 65535, rounded=False) == 32767
    assert flap_command(0, 1, Q16_ONE, 65535) == 1  # 65535 / 65536 of an LSB rounds to one
    assert flap_command(0, 1, Q16_ONE, 32767) == 0  # 0.49999 of an LSB does not
    assert flap_command(INT32_MAX, INT32_MAX, Q16_ONE, 65535) == 65535  # saturates at full
    assert flap_command(INT32_MIN, -1, Q16_ONE, 65535) == 0


def test_that_every_flap_command_on_a_grid_of_states_is_the_rounded_integer_result():
    cfg = make_config(kp=0.1, kd=0.15, full_scale_q16=2 * Q16_ONE, max_uq16=65535)
    got, rounded, truncated = [], [], []
    for theta_deg in np.linspace(60.0, 240.0, 25):
        for rate_dps in np.linspace(-200.0, 900.0, 45):
            thrust, p, d = flap_step(cfg, float(theta_deg), float(rate_dps))
            got.append(thrust)
            rounded.append(flap_command(p, d, cfg.pdFullScaleQ16, cfg.flapThrustMax))
            truncated.append(flap_command(p, d, cfg.pdFullScaleQ16, cfg.flapThrustMax, rounded=False))
    got_a, rounded_a, truncated_a = np.array(got), np.array(rounded), np.array(truncated)
    np.testing.assert_array_equal(got_a, rounded_a)
    # the grid tells the two apart: inside the unsaturated band, about half the states round up
    partial = (rounded_a > 0) & (rounded_a < 65535)
    assert partial.sum() >= 200
    assert (rounded_a[partial] != truncated_a[partial]).mean() > 0.3


@settings(max_examples=300, deadline=None)
@given(
    theta_deg=st.floats(0.0, 270.0), rate_dps=st.floats(-1900.0, 1900.0),
    kp=st.floats(0.0, 5.0), kd=st.floats(0.0, 5.0),
    full_scale_q16=st.integers(655, 100 * Q16_ONE), max_uq16=st.integers(0, 65535),
)
def test_that_the_flap_command_is_the_exact_integer_result_for_any_gains_scale_and_maximum(
        theta_deg, rate_dps, kp, kd, full_scale_q16, max_uq16):
    cfg = make_config(kp, kd, full_scale_q16, max_uq16)
    thrust, p, d = flap_step(cfg, theta_deg, rate_dps)
    assert thrust == flap_command(p, d, full_scale_q16, max_uq16)


def test_that_the_core_derives_one_over_full_scale_as_floor_of_two_to_the_32_over_it():
    # the reference's inv_q16, checked against the core's own coefficient at the range's ends and
    # at divisors of 2^32 (where the core's 32-bit division needs its +1)
    for fs in (655, 656, 1 << 16, 1 << 17, 3 * Q16_ONE + 1, 100 * Q16_ONE):
        cfg = make_config(0.1, 0.15, fs, 65535)
        core = ffi.new("ffCore_t *")
        assert lib.ffCoreInit(core, cfg) == lib.FF_OK
        assert core.coeffs.invFullScaleQ16 == (1 << 32) // fs, fs
