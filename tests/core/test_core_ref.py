"""The fixed-point core against its float reference (sim_harness.core.reference).

Continuous values (theta, rate, PD terms, thrust, detector) are bounded over random inputs with
gains already on the Q16.16 grid, so the bound is the arithmetic's own (rounding of products and of
deg -> rad, and the float32 of the adapter); the param quantization itself is at most 0.5 LSB
(7.6e-6 of the unit) and tested with the adapter. Decisions (phase sequences) must agree on the
scripted impacts of sim_harness.sensors.scenario in both strategies.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim_harness.sensors import scenario as scn
from sim_harness.core.binding import Core, CoreParams
from sim_harness.core.reference import CoreRef, pd_terms, pd_thrust_fraction


def q16(x: float) -> float:
    return round(x * 65536) / 65536


finite = dict(allow_nan=False, allow_infinity=False)


@settings(max_examples=300, deadline=None)
@given(
    acc=st.lists(st.floats(-20.0, 20.0, **finite), min_size=3, max_size=3),
    gyro=st.lists(st.floats(-2500.0, 2500.0, **finite), min_size=3, max_size=3),
    pitch=st.floats(-180.0, 180.0, **finite),
    kp=st.floats(0.0, 5.0), kd=st.floats(0.0, 5.0), fs=st.floats(0.05, 50.0),
    flap_max=st.floats(0.0, 1.0), theta_ref=st.floats(90.0, 270.0), leg=st.floats(-90.0, 90.0),
)
def test_that_fixed_point_theta_rate_pd_and_thrust_stay_within_bounds_of_the_float_reference(
        acc, gyro, pitch, kp, kd, fs, flap_max, theta_ref, leg):
    params = CoreParams(kp=q16(kp), kd=q16(kd), pdFullScale_N=max(q16(fs), 0.05),
                        flapThrustMax=round(flap_max * 65535) / 65535, thetaRef_deg=q16(theta_ref),
                        legAngle_deg=q16(leg))
    pitch32 = float(np.float32(pitch))
    out = Core(params).step(acc, gyro, 0.0, pitch32, 1)
    ref = CoreRef(params).step(acc, gyro, 0.0, pitch32, 1)
    assert out.phase == ref.phase == "idle"
    assert out.theta_rad == pytest.approx(ref.theta_rad, abs=3e-5)
    assert out.theta_rate_radps == pytest.approx(ref.theta_rate_radps, abs=3e-5)
    assert out.pitch_deg == pytest.approx(ref.pitch_deg, abs=1e-5)
    # |p| <= kp * |theta - ref|: a 3e-5 rad theta error times kp, plus the product's 0.5 LSB
    assert out.p_term_N == pytest.approx(ref.p_term_N, abs=3e-5 * params.kp + 2e-5)
    assert out.d_term_N == pytest.approx(ref.d_term_N, abs=3e-5 * params.kd + 2e-5)
    # the flap thrust is commanded only in the flap phase: one flap-phase step at this state
    frac_c, theta_c, rate_c = _c_flap(params, out.theta_rad, out.theta_rate_radps)
    frac_ref = pd_thrust_fraction(theta_c, rate_c, params)
    # 1/fullScale in Q16.16 is floor(2^32 / fsQ16): relative error < 1 / inv; plus the product's
    # rounding (0.5 LSB of Q16.16) and the UQ0.16 output (0.5 / 65535 after the flapThrustMax scale)
    inv_q16 = (2**32) // round(params.pdFullScale_N * 65536)
    u_n = abs(out.p_term_N + out.d_term_N)
    # and thetaRef's own rounding to Q16.16 rad (<= 1 LSB), amplified by kp / fullScale, and the p and
    # d products' rounding (0.5 LSB of Q16.16 N each) divided by fullScale: at a small full scale
    # (0.125 N) that is 1.2e-4 of full thrust, which the reference, taking the exact sum, does not have
    bound = (u_n / params.pdFullScale_N / inv_q16 + 2e-5 + params.kp * 1.6e-5 / params.pdFullScale_N
             + (1.0 / 65536) / params.pdFullScale_N) * params.flapThrustMax + 1.0 / 65535
    assert frac_c == pytest.approx(frac_ref, abs=bound + 2e-5)
    assert out.detect_g == pytest.approx(ref.detect_g, abs=2e-3)  # Q10 g inside the norm


def _c_flap(params: CoreParams, theta_rad: float, rate_radps: float) -> tuple[float, float, float]:
    """One flap-phase step of the C core near (theta, rate): (thrust 0..1, its theta, its rate)."""
    from sim_harness.core.binding import config_from_params, ffi, lib

    core = ffi.new("ffCore_t *")
    assert lib.ffCoreInit(core, config_from_params(params)) == 0
    core.state.phase = lib.FF_PHASE_FLAP
    core.state.impact = True
    core.state.pitchQ16 = round((math.degrees(theta_rad) - 90.0 + params.legAngle_deg) * 65536)
    inp = ffi.new("ffInput_t *")
    inp.valid = True
    inp.accQ16 = [1, 2, 65536]
    # just inside the clip limit: a gyro.y at it after the impact aborts (tests/core/test_core_faults.py)
    gyro_clip_q16 = 2000 * 65536 * 97 // 100 - 1  # the clip level: 97 % of full scale
    inp.gyroQ16 = [0, min(max(round(-math.degrees(rate_radps) * 65536), -gyro_clip_q16), gyro_clip_q16), 0]
    inp.tick = 1
    out = ffi.new("ffOutput_t *")
    lib.ffCoreStep(core, inp, out)
    assert out.phase == lib.FF_PHASE_FLAP
    return out.flapThrust / 65535, out.thetaQ16 / 65536, out.thetaRateQ16 / 65536


def test_that_pd_terms_follow_the_contract_signs():
    p = CoreParams(pdFullScale_N=10.0)  # wide enough that 2 rad/s stays below saturation
    pt, dt = pd_terms(math.pi / 2, 2.0, p)
    assert pt == pytest.approx(-0.1 * math.pi / 2) and dt == pytest.approx(3.0)
    assert pd_thrust_fraction(math.pi / 2, 2.0, p) == pytest.approx((3.0 - 0.1 * math.pi / 2) / p.pdFullScale_N)
    assert pd_thrust_fraction(math.pi, -5.0, p) == 0.0  # flipping up: no thrust
    assert pd_thrust_fraction(math.pi / 2, 100.0, p) == 1.0  # saturates at flapThrustMax


def test_that_the_pd_thrust_saturates_at_zero_and_at_the_maximum_in_c():
    params = CoreParams(flapThrustMax=0.5)
    assert _c_flap(params, math.pi / 2, -3.0)[0] == 0.0
    assert _c_flap(params, math.pi / 2, 30.0)[0] == pytest.approx(0.5, abs=1e-4)
    assert _c_flap(CoreParams(), math.pi / 2, 30.0)[0] == 1.0  # 65535: full


@pytest.mark.parametrize("watched", [False, True], ids=["100Hz", "watched"])
@pytest.mark.parametrize("strategy", ["flip", "flip-and-flap"])
@pytest.mark.parametrize("v0_mps", [1.0, 2.0, 3.0])
def test_that_the_c_core_and_the_reference_go_through_the_same_phases(strategy, v0_mps, watched):
    params = CoreParams(strategy=strategy)
    sc = scn.Scenario(v0_mps=v0_mps, seed=3)
    core, ref = Core(params), CoreRef(params)
    c = scn.run_scripted(core.step, sc, watch=core.watch if watched else None)
    r = scn.run_scripted(ref.step, sc, watch=ref.watch if watched else None)
    assert c.phase == r.phase
    th_c = np.array([o.theta_rad for o in c.outputs])
    th_r = np.array([o.theta_rad for o in r.outputs])
    assert np.abs(th_c - th_r).max() < 1e-3  # gyro integration over seconds: 0.5 LSB per tick
    ft_c = np.array([o.flap_thrust for o in c.outputs])
    ft_r = np.array([o.flap_thrust for o in r.outputs])
    assert np.abs(ft_c - ft_r).max() < 2e-3


@pytest.mark.parametrize("acc_g", [15.999995, 15.99999, 16.0, 15.9999])
def test_that_the_reference_and_the_c_core_agree_at_the_clip_limit(acc_g):
    params = CoreParams(impactAcc_g=16.0, approachDuration_s=4.0, armDelay_s=3.0, clipTime_s=0.05)
    c, r = Core(params), CoreRef(params)
    for i in range(8):
        acc = (0.001 * (i % 2), 0.001 * (i % 2), acc_g)
        gyro = (0.01 * (i % 2),) * 3
        oc = c.step(acc, gyro, 0.0, 0.0, i + 1, "start" if i == 0 else "none")
        orf = r.step(acc, gyro, 0.0, 0.0, i + 1, "start" if i == 0 else "none")
        assert (oc.phase, oc.abort_reason) == (orf.phase, orf.abort_reason), (i, acc_g)
