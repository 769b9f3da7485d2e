"""The detector's evidence (sim_harness.studies.detector_evidence, docs/detector.md): each sensor's default
threshold catches the softest contact within one tick, no nominal aggressive flight reaches it, and
the flight scenarios carry the physics they claim."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim_harness.core.binding import CoreParams
from sim_harness.sensors import aggressive as ag
from sim_harness.studies.detector_evidence import contact_floor, nominal_peaks


@pytest.mark.parametrize("sensor", ["mpu9250", "bmi088"])
def test_that_each_sensors_default_threshold_sits_just_under_its_softest_contact_by_the_deadline(sensor):
    thr = CoreParams.for_sensor(sensor).impactAcc_g
    floor = contact_floor(sensor, speeds=(0.5,), durations=(0.02,), pitches=(45.0,))
    assert thr < floor.floor_g < thr + 0.06, floor  # caught in time, and no more than 0.05 g of rounding left


def test_that_the_bmi088_catches_every_contact_speed_and_duration_in_time_at_its_higher_threshold():
    floor = contact_floor("bmi088", pitches=(15.0, 45.0), offsets=(0.0, 4.5, 9.5))
    assert floor.floor_g > CoreParams.for_sensor("bmi088").impactAcc_g, floor


@pytest.mark.parametrize("sensor", ["mpu9250", "bmi088"])
def test_that_no_nominal_aggressive_flight_reaches_the_threshold(sensor):
    thr = CoreParams.for_sensor(sensor).impactAcc_g
    peaks = nominal_peaks(sensor)
    assert max(peaks.values()) < thr / 1.15, peaks
    # the quiet ones by far: a roll snap or a 3 g thrust burst hardly moves acc.x
    assert peaks["roll_snap"] < 0.05 and peaks["thrust_burst"] < 0.1


def test_that_a_pitch_snap_reads_its_angular_acceleration_times_the_imu_height_as_a_deceleration():
    v = ag.Vehicle(imu_offset_m=(0.0, 0.0, 0.01), rotor_drag_per_s=0.0, cda_m2=0.0)
    acc, gyro = ag.flight("pitch_snap", v, speed_mps=0.0)
    alpha = 2.0 * v.motor_max_N * v.lever_m / v.inertia_kgm2  # rad/s^2, full differential thrust
    step_s = math.radians(1000.0) / alpha  # the doublet's first step, to the peak rate
    reached = 1.0 - math.exp(-step_s / v.motor_tau_s)  # the motors' lag
    assert -acc[:, 0].min() * ag.G_MPS2 == pytest.approx(alpha * reached * 0.01, rel=0.01)
    # the rate the doublet commands (1000 deg/s), less what the motors' lag costs it
    assert 700.0 < np.abs(gyro[:, 1]).max() < 1000.0


def test_that_a_propeller_strike_delivers_the_blades_angular_momentum_over_its_tip_as_impulse():
    v = ag.Vehicle(imu_offset_m=(0.0, 0.0, 0.0), rotor_drag_per_s=0.0, cda_m2=0.0)
    acc, _ = ag.flight("prop_strike", v, speed_mps=0.0)
    dv_mps = -acc[:, 0].sum() * ag.G_MPS2 / ag.FINE_HZ
    assert dv_mps == pytest.approx(v.prop_momentum_Nms / v.prop_radius_m / v.mass_kg, rel=1e-6)


def test_that_a_gust_reads_as_the_drag_of_the_extra_airspeed():
    v = ag.Vehicle(imu_offset_m=(0.0, 0.0, 0.0))
    acc, _ = ag.flight("gust", v, speed_mps=3.0, gust_mps=4.0)
    drag = lambda u: v.rotor_drag_per_s * u + 0.5 * ag.RHO_KGPM3 * v.cda_m2 * u * u / v.mass_kg  # noqa: E731
    assert -acc[:, 0].min() * ag.G_MPS2 == pytest.approx(drag(7.0), rel=1e-3)
    assert -acc[0, 0] * ag.G_MPS2 == pytest.approx(drag(3.0), rel=1e-3)


def test_that_an_unknown_scenario_is_refused():
    with pytest.raises(ValueError, match="kind must be one of"):
        ag.flight("loop")
    assert math.isclose(ag.FINE_HZ, 10_000.0)


def test_that_a_threshold_with_2_5x_over_the_held_back_flight_still_cuts_the_softest_contact_within_15_ms():
    from sim_harness.studies.detector_evidence import HELD_BACK_FLIGHT_G, threshold_trade

    low, high = threshold_trade("mpu9250", thresholds=(0.6, 2.5 * HELD_BACK_FLIGHT_G + 0.025))
    assert low.ticks_late == 1 and low.cut_ms <= 11.0  # the default: confirmed within one tick
    assert high.ticks_late == 2 and low.cut_ms < high.cut_ms <= 15.0  # one tick later, 3-4 ms of watch
