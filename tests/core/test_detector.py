"""The impact detector on wall contacts through the IMU model (tests/core/imu_contacts.py) and on
scripted ordinary flight (sim_harness.sensors.scenario).

Contacts: 0.5-4 m/s, 3-20 ms, starting at every half millisecond of a 10 ms tick, through the
41 Hz hardware filter, the 16 g clip and the firmware's 30 Hz filter, with datasheet noise. The
detection must come on the first 100 Hz sample whose window holds the contact, or the next.
The margin against real flights is tests/core/test_detector_real.py.
"""

from __future__ import annotations

import numpy as np
import pytest

from imu_contacts import contact, firmware_gyro_still
from sim_harness.core.binding import Core, CoreParams, make_samples, to_si
from sim_harness.sensors import scenario as scn

OFFSETS_MS = np.arange(0.0, 10.0, 0.5)


def _run(acc: np.ndarray, params: CoreParams | None = None, pitch_deg: float = 30.0) -> dict[str, np.ndarray]:
    cmd = np.zeros(len(acc), dtype=np.uint8)
    cmd[0] = 1  # start
    gyro = firmware_gyro_still(len(acc))
    core = Core(params if params is not None else CoreParams(approachDuration_s=20.0))
    pitch = np.full(len(acc), -pitch_deg)
    return to_si(core.run(make_samples(acc, gyro, np.zeros(len(acc)), pitch, cmd=cmd)))


@pytest.mark.parametrize("v0_mps", [0.5, 1.0, 2.0, 3.0, 4.0])
@pytest.mark.parametrize("contact_s", [0.003, 0.005, 0.008, 0.012, 0.02])
def test_that_a_wall_hit_is_detected_within_one_tick_of_the_first_tick_containing_it(v0_mps, contact_s):
    late = []
    for k, offset_ms in enumerate(OFFSETS_MS):
        acc, first = contact(v0_mps, contact_s, float(offset_ms), seed=k)
        out = _run(acc)
        impact = np.flatnonzero(out["phase"] == 2)
        assert len(impact) == 1, "impact must last exactly one tick"
        assert (out["phase"][:first] == 1).all(), "no detection before the contact"
        if impact[0] - first not in (0, 1):
            late.append((float(offset_ms), int(impact[0] - first)))
    assert late == []


@pytest.mark.parametrize("pitch_deg", [15.0, 20.0, 25.0, 30.0, 35.0, 40.0, 45.0])
def test_that_the_softest_contact_is_detected_within_one_tick_at_approach_pitches_of_15_to_45_deg(pitch_deg):
    # 0.5 m/s over 20 ms: the leg line takes v0 cos(pitch), so steeper approaches show less
    late = []
    for k, offset_ms in enumerate(OFFSETS_MS):
        acc, first = contact(0.5, 0.02, float(offset_ms), seed=k, pitch_deg=pitch_deg)
        out = _run(acc, pitch_deg=pitch_deg)
        impact = np.flatnonzero(out["phase"] == 2)
        assert (out["phase"][:first] == 1).all(), "no detection before the contact"
        if len(impact) != 1 or impact[0] - first not in (0, 1):
            late.append((float(offset_ms), impact.tolist()))
    assert late == []


def test_that_a_hard_short_hit_clipped_at_16_g_is_detected_on_the_tick_after_it_starts():
    # the case: 4 m/s, 3 ms, 7 ms into a tick, the 16 g clip throws most of the pulse away
    acc, first = contact(4.0, 0.003, 7.0, seed=1)
    assert np.abs(acc).max() < 16.0  # the filtered sample never shows the clip itself
    out = _run(acc)
    assert np.flatnonzero(out["phase"] == 2)[0] - first in (0, 1)


def test_that_a_clipped_sample_is_an_impact_on_its_own():
    acc = np.tile([-0.05, 0.0, 1.155], (200, 1)) + np.random.default_rng(0).normal(0.0, 1e-3, (200, 3))
    acc[120] = (0.0, 0.0, 16.0)  # straight up, no deceleration: only the clip says it
    out = _run(acc)
    assert np.flatnonzero(out["phase"] == 2).tolist() == [120]


def test_that_thrust_along_body_z_does_not_count_however_hard():
    acc = np.tile([-0.05, 0.0, 1.155], (200, 1)) + np.random.default_rng(0).normal(0.0, 1e-3, (200, 3))
    acc[100:110, 2] = 8.0  # a thrust burst straight up
    acc[130:140, 2] = -4.0
    out = _run(acc)
    assert (out["phase"] == 1).all()
    assert np.abs(out["detect_g"]).max() < 0.01  # the 1 mg noise only


def test_that_speeding_up_does_not_count_and_slowing_down_does():
    acc = np.tile([-0.05, 0.0, 1.155], (200, 1)) + np.random.default_rng(0).normal(0.0, 1e-3, (200, 3))
    acc[100:103, 0] = 3.0  # +x: speeding up
    out = _run(acc)
    assert (out["phase"] == 1).all()
    acc[150, 0] = -3.0
    assert np.flatnonzero(_run(acc)["phase"] == 2).tolist() == [150]


@pytest.mark.parametrize("kind", ["hover", "takeoff", "approach", "maneuver"])
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_that_ordinary_flight_stays_3x_below_the_threshold(kind, seed):
    acc, gyro, pitch = scn.ordinary_flight_raw(4.0, kind)
    a, g = scn.filter_imu(acc, gyro, seed=seed, noise_scale=1.0)
    p = pitch[scn.DECIM - 1::scn.DECIM]
    cmd = np.zeros(len(a), dtype=np.uint8)
    cmd[0] = 1
    core = Core(CoreParams(approachDuration_s=10.0))
    out = to_si(core.run(make_samples(a, g, np.zeros(len(a)), p, cmd=cmd)))
    armed = np.arange(len(a)) >= int(core.params.armDelay_s * 100)
    assert (out["phase"] == 1).all(), "stays in the approach"
    assert out["detect_g"][armed].max() < core.params.impactAcc_g / 3


def test_that_imu_noise_alone_is_a_few_mg_on_the_detector():
    acc, gyro, _ = scn.ordinary_flight_raw(3.0, "hover")
    a, g = scn.filter_imu(acc, gyro, seed=5, noise_scale=1.0)
    cmd = np.zeros(len(a), dtype=np.uint8)
    out = to_si(Core().run(make_samples(a, g, np.zeros(len(a)), np.zeros(len(a)), cmd=cmd)))
    assert np.abs(out["detect_g"][50:]).max() < 0.01


def _shift_right_round(x: int, n: int) -> int:
    """x / 2^n rounded to nearest, halves away from zero (ffQ16ShiftRightRound's contract)."""
    m = (abs(x) + (1 << (n - 1))) >> n
    return -m if x < 0 else m


def _detect_q16(acc_x_q16: list[int]) -> list[int]:
    """detectQ16 of the C core, idle, for one acc.x sample (Q16.16 g) per tick."""
    from sim_harness.core.binding import config_from_params, ffi, lib

    core = ffi.new("ffCore_t *")
    assert lib.ffCoreInit(core, config_from_params(CoreParams())) == lib.FF_OK
    inp = ffi.new("ffInput_t *")
    out = ffi.new("ffOutput_t *")
    got = []
    for tick, ax in enumerate(acc_x_q16, start=1):
        inp.valid = True
        inp.accQ16 = [ax, 0, 65536]
        inp.tick = tick
        lib.ffCoreStep(core, inp, out)
        assert out.phase == lib.FF_PHASE_IDLE
        got.append(int(out.detectQ16))
    return got


def test_that_the_detector_subtracts_a_running_mean_of_acc_x_with_a_32_tick_time_constant():
    # An exact integer reference: the mean starts at the first sample and moves by
    # round((acc.x - mean) / 2^5) each tick; the detector reads -(acc.x - mean before the move).
    rng = np.random.default_rng(5)
    acc = [65536] * 5 + [32768] * 100 + [int(v) for v in rng.integers(-3 * 65536, 3 * 65536, 200)]
    mean, want = acc[0], []
    for ax in acc:
        want.append(-(ax - mean))
        mean += _shift_right_round(ax - mean, 5)
    assert _detect_q16(acc) == want
    # what the reference states: after a 0.5 g step the deviation decays as (31/32)^n, so about
    # e^-1 of it is left after 32 ticks (one time constant) and nothing of it after 500
    step = _detect_q16([65536] * 5 + [32768] * 500)
    assert step[5] == 32768
    assert step[5 + 32] / 32768 == pytest.approx((31 / 32) ** 32, abs=2e-3)
    assert abs(step[-1]) <= 16  # the rounding's dead band: |dev| < 2^4 moves the mean no more
