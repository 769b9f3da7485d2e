"""The phase machine of the C core: every transition in both strategies, timeouts, stop, terminal phases."""

from __future__ import annotations

import pytest

from core_drive import APPROACH, HIT, HOVER, Drive

FLIP_UP = (0.0, 300.0, 0.0)  # gyro: nose-down = theta falling = flipping up
SWING_DOWN = (0.0, -200.0, 0.0)
STILL = (0.0, 0.0, 0.0)
# theta = 90 + pitch - legAngle: with the leg at -90 deg the impact theta is 150 deg, so a still
# vehicle right after the impact counts as settled at thetaRef 150.
SETTLE_AT_IMPACT = dict(legAngle_deg=-90.0, thetaRef_deg=150.0)


def test_that_the_core_idles_with_motors_off_until_start():
    d = Drive()
    for cmd in ("none", "stop", "none"):
        out = d.step(cmd=cmd)
        assert (out.phase, out.mode, out.motor, out.setpoint_thrust) == ("idle", "off", (0.0,) * 4, 0)


def test_that_start_enters_the_approach_flying_the_commanded_pitch_and_thrust():
    out = Drive().start()
    assert out.phase == "approach" and out.mode == "attitude"
    assert out.setpoint_pitch_deg == pytest.approx(-30.0, abs=1e-4)
    assert out.setpoint_thrust == 54171  # 0.476 N by Foerster's map (level at 30 deg, 42 g)
    assert out.motor == (0.0,) * 4 and out.flap_thrust == 0.0


@pytest.mark.parametrize("strategy", ["flip", "flip-and-flap"])
def test_that_a_hit_inside_the_arm_delay_is_the_impact_with_motors_off_then_flip(strategy):
    # the case: a 6 g hit 0.3 s after START left the motors at approach thrust for 3.66 s
    d = Drive(strategy=strategy)
    d.approach(n=d.ticks(0.3) - 1)
    assert d.tick - 1 < d.ticks(d.params.armDelay_s)
    out = d.step(HIT, pitch=-30.0)
    assert (out.phase, out.mode, out.impact_tick) == ("impact", "off", d.tick)
    assert d.step(HIT, gyro=(0.0, 300.0, 0.0), pitch=-30.0).phase == "flip"


def test_that_a_clip_inside_the_arm_delay_is_the_impact_too():
    d = Drive(impactAcc_g=16.0)  # only the clip can say it
    d.approach(n=1)
    out = d.step((0.0, 0.0, 15.9995), pitch=-30.0)  # the MPU-9250 saturated
    assert (out.phase, out.mode) == ("impact", "off")


def test_that_the_hit_on_the_first_approach_tick_is_the_impact():
    d = Drive()
    d.start()
    assert d.step(HIT, pitch=-30.0).phase == "impact"


def test_that_the_approach_times_out_to_abort_with_motors_off():
    d = Drive(approachDuration_s=1.0, armDelay_s=0.2)
    d.start()
    for _ in range(99):
        assert d.step(APPROACH, pitch=-30.0).phase == "approach"
    out = d.step(APPROACH, pitch=-30.0)
    assert (out.phase, out.abort_reason, out.mode) == ("abort", "approach_timeout", "off")


@pytest.mark.parametrize("strategy", ["flip", "flip-and-flap"])
def test_that_impact_lasts_exactly_one_tick_with_motors_off_then_flip(strategy):
    d = Drive(strategy=strategy)
    out = d.impact()
    assert (out.phase, out.mode, out.motor) == ("impact", "off", (0.0,) * 4)
    out = d.step(HIT, gyro=FLIP_UP, pitch=-30.0)
    assert (out.phase, out.mode, out.motor) == ("flip", "off", (0.0,) * 4)
    assert out.impact_tick == d.tick - 1


def test_that_the_flip_strategy_never_restarts_the_motors():
    d = Drive(strategy="flip")
    d.impact()
    for gyro in [FLIP_UP] * 10 + [SWING_DOWN] * 30 + [FLIP_UP] * 5:
        out = d.step(HOVER, gyro=gyro)
        assert out.mode == "off" and out.motor == (0.0,) * 4 and out.flap_thrust == 0.0
        assert out.phase == "flip"


def test_that_the_flip_strategy_perches_when_settled_for_the_hold_time():
    d = Drive(strategy="flip", **SETTLE_AT_IMPACT)
    d.impact()
    hold = d.ticks(d.params.perchHold_s)
    outs = [d.step(HOVER, gyro=STILL) for _ in range(hold)]
    assert [o.phase for o in outs[:-1]] == ["flip"] * (hold - 1)
    assert outs[-1].phase == "perched" and outs[-1].mode == "off"


@pytest.mark.parametrize("strategy", ["flip", "flip-and-flap"])
def test_that_a_vehicle_falling_off_the_wall_is_never_perched(strategy):
    """Slow and near the reference but in free fall (about 0 g): not held, so not perched."""
    d = Drive(strategy=strategy, flipTimeout_s=1.0, flapTimeout_s=1.0, **SETTLE_AT_IMPACT)
    d.impact()
    if strategy == "flip-and-flap":
        d.step(HOVER, gyro=FLIP_UP)
        assert d.step(HOVER, gyro=(0.0, -5.0, 0.0)).phase == "flap"
    phases = {d.step((0.02, 0.0, 0.1), gyro=STILL).phase for _ in range(120)}
    assert "perched" not in phases and d.outputs[-1].abort_reason.endswith("timeout")


@pytest.mark.parametrize(("acc_z_g", "held"), [(0.49, False), (0.51, True), (1.49, True), (1.51, False)])
def test_that_held_means_acc_within_half_a_g_of_1_g(acc_z_g, held):
    """The held test compares squares ((0.5 g)^2 < |acc|^2 < (1.5 g)^2); its edges are the float reference's."""
    d = Drive(strategy="flip", flipTimeout_s=1.0, **SETTLE_AT_IMPACT)
    d.impact()
    phases = [d.step((0.0, 0.0, acc_z_g), gyro=STILL).phase for _ in range(d.ticks(d.params.perchHold_s))]
    assert (phases[-1] == "perched") is held and phases[:-1] == ["flip"] * (len(phases) - 1)


def test_that_a_settle_interrupted_restarts_the_hold_count():
    d = Drive(strategy="flip", **SETTLE_AT_IMPACT)
    d.impact()
    hold = d.ticks(d.params.perchHold_s)
    for _ in range(hold - 1):
        d.step(HOVER, gyro=STILL)
    assert d.step(HOVER, gyro=(0.0, 100.0, 0.0)).phase == "flip"  # 100 deg/s: not settled
    for _ in range(hold - 1):
        assert d.step(HOVER, gyro=STILL).phase == "flip"
    assert d.step(HOVER, gyro=STILL).phase == "perched"


@pytest.mark.parametrize("strategy", ["flip", "flip-and-flap"])
def test_that_the_flip_times_out_to_abort(strategy):
    d = Drive(strategy=strategy, flipTimeout_s=0.5)
    d.impact()
    d.step(HOVER, gyro=FLIP_UP)  # enters flip
    for _ in range(49):
        assert d.step(HOVER, gyro=FLIP_UP).phase == "flip"
    out = d.step(HOVER, gyro=FLIP_UP)
    assert (out.phase, out.abort_reason, out.mode) == ("abort", "flip_timeout", "off")


def test_that_flap_starts_on_the_rate_sign_change_from_flipping_up_to_swinging_down():
    d = Drive(strategy="flip-and-flap")
    d.impact()
    for _ in range(5):
        assert d.step(HOVER, gyro=FLIP_UP).phase == "flip"
    out = d.step(HOVER, gyro=(0.0, 1.0, 0.0))  # still flipping up, slowly
    assert out.phase == "flip"
    out = d.step(HOVER, gyro=(0.0, -1.0, 0.0))  # d(theta)/dt > 0
    assert out.phase == "flap" and out.mode == "motors" and out.theta_rate_radps > 0


def test_that_a_positive_rate_without_a_flip_up_first_does_not_start_the_flap():
    d = Drive(strategy="flip-and-flap")
    d.impact()
    d.step(HOVER, gyro=STILL)
    for _ in range(20):
        assert d.step(HOVER, gyro=SWING_DOWN).phase == "flip"  # never flipped up faster than perchRate


def test_that_the_flap_drives_only_the_rear_pair_with_the_pd_thrust():
    from sim_harness.core.reference import pd_thrust_fraction

    d = Drive(strategy="flip-and-flap")
    d.impact()
    d.step(HOVER, gyro=FLIP_UP)
    out = d.step(HOVER, gyro=SWING_DOWN)
    assert out.phase == "flap"
    m1, m2, m3, m4 = out.motor
    assert m1 == m4 == 0.0 and m2 == m3 == out.flap_thrust > 0.0
    expect = pd_thrust_fraction(out.theta_rad, out.theta_rate_radps, d.params)
    assert out.flap_thrust == pytest.approx(expect, abs=2e-4)


def test_that_the_flap_perches_when_settled_near_the_reference():
    d = Drive(strategy="flip-and-flap", **SETTLE_AT_IMPACT)
    d.impact()
    d.step(HOVER, gyro=FLIP_UP)
    assert d.step(HOVER, gyro=(0.0, -5.0, 0.0)).phase == "flap"
    hold = d.ticks(d.params.perchHold_s)
    outs = [d.step(HOVER, gyro=STILL) for _ in range(hold)]
    assert outs[-2].phase == "flap" and outs[-1].phase == "perched"
    assert outs[-1].mode == "off" and outs[-1].motor == (0.0,) * 4


def test_that_the_flap_times_out_to_abort_with_motors_off():
    d = Drive(strategy="flip-and-flap", flapTimeout_s=0.3)
    d.impact()
    d.step(HOVER, gyro=FLIP_UP)
    assert d.step(HOVER, gyro=SWING_DOWN).phase == "flap"
    for _ in range(29):
        assert d.step(HOVER, gyro=SWING_DOWN).phase == "flap"
    out = d.step(HOVER, gyro=SWING_DOWN)
    assert (out.phase, out.abort_reason, out.mode, out.motor) == ("abort", "flap_timeout", "off", (0.0,) * 4)


def _to_phase(d: Drive, phase: str) -> None:
    if phase == "approach":
        d.approach()
    elif phase == "impact":
        d.impact()
    elif phase == "flip":
        d.impact()
        d.step(HOVER, gyro=FLIP_UP)
    elif phase == "flap":
        d.impact()
        d.step(HOVER, gyro=FLIP_UP)
        d.step(HOVER, gyro=SWING_DOWN)
    assert d.outputs[-1].phase == phase


@pytest.mark.parametrize("phase", ["approach", "impact", "flip", "flap"])
def test_that_stop_from_any_active_phase_aborts_with_motors_off(phase):
    d = Drive(strategy="flip-and-flap")
    _to_phase(d, phase)
    out = d.step(HOVER, gyro=SWING_DOWN, cmd="stop")
    assert (out.phase, out.abort_reason, out.mode, out.motor) == ("abort", "stop", "off", (0.0,) * 4)


def test_that_perched_and_abort_are_terminal_until_reset_then_start_works_again():
    d = Drive(strategy="flip", **SETTLE_AT_IMPACT)
    d.impact()
    for _ in range(d.ticks(d.params.perchHold_s)):
        d.step(HOVER, gyro=STILL)
    assert d.outputs[-1].phase == "perched"
    for cmd in ("start", "stop", "none"):
        assert d.step(HIT, gyro=FLIP_UP, cmd=cmd).phase == "perched"
    d.step(cmd="stop")
    d2 = Drive(strategy="flip")
    d2.start()
    d2.step(cmd="stop")
    assert d2.step(cmd="start").phase == "abort"
    for drv in (d, d2):
        drv.core.reset()
        assert drv.step(cmd="none").phase == "idle"
        assert drv.step(cmd="start").phase == "approach"


def test_that_pitch_is_tracked_past_90_degrees_from_the_pre_impact_estimate():
    d = Drive(strategy="flip")
    d.impact()  # pre-impact estimate -30 deg; impact tick adds -300 deg/s * 10 ms
    assert d.outputs[-1].pitch_deg == pytest.approx(-33.0, abs=1e-3)
    for _ in range(100):  # 1 s nose-up at 150 deg/s: +150 deg, while the estimator says 90 (folded)
        out = d.step(HOVER, gyro=(0.0, -150.0, 0.0), pitch=90.0)
    assert out.pitch_deg == pytest.approx(117.0, abs=0.01)
    assert out.theta_rad == pytest.approx((117.0 + 90.0) * 3.141592653589793 / 180.0, abs=1e-3)


def test_that_every_output_field_is_written_every_tick(ff):
    """Poison the output before each step: two poisons must give identical outputs."""
    ffi, lib = ff
    from sim_harness.core.binding import Core

    results = []
    for poison in (0xAA, 0x55):
        core = Core()
        inp = ffi.new("ffInput_t *")
        out = ffi.new("ffOutput_t *")
        rows = []
        for tick in range(1, 200):
            a = [0.0, 0.0, 1.0 + 1e-3 * (tick % 3)]
            if tick == 120:
                a[0] = -8.0
            lib.ffAdapterSampleFromSi(a, [0.0, 40.0 if tick > 120 else 0.0, 0.0], 0.0, -30.0, tick,
                                      1 if tick == 5 else 0, inp)
            ffi.memmove(out, bytes([poison]) * ffi.sizeof("ffOutput_t"), ffi.sizeof("ffOutput_t"))
            lib.ffCoreStep(core.c, inp, out)
            rows.append(tuple(getattr(out, f) if f != "motorRatio" else tuple(out.motorRatio)
                              for f, _ in ffi.typeof("ffOutput_t").fields))
        results.append(rows)
    assert results[0] == results[1]


def test_that_the_tracked_pitch_saturates_instead_of_wrapping():
    d = Drive(strategy="flip", flipTimeout_s=60.0)
    d.impact()
    for _ in range(1800):  # 1900 deg/s nose-up (below the clip level) for 18 s: beyond Q16.16's 32768 deg
        out = d.step(HOVER, gyro=(0.0, -1900.0, 0.0))
    assert out.phase == "flip"
    assert out.pitch_deg == pytest.approx(32768.0, abs=1e-3)
    assert out.theta_rad > 500.0  # theta follows, saturated too, never negative
