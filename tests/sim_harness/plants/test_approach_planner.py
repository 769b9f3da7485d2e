"""The approach model: exact without drag, slowed by each drag it adds, the wall's normal taken as the
plant's, its inverses returning the settings that fly the wanted speed, and the paper's settings."""

from __future__ import annotations

import math

import pytest

from host_tools.errors import UsageError
from sim_harness.plants import approach as ap
from sim_harness.plants.airframe import G_MPS2
from sim_harness.plants.multilink import Wall
from sim_harness.vehicles.profile import load_vehicle
from sim_harness.vehicles.thrust import motor_thrust_N

CF20 = load_vehicle("cf20")


def test_that_without_drag_the_approach_is_constant_acceleration():
    s = ap.ApproachSettings(30.0, 52000.0, 2.4, 0.0)
    pr = ap.predict(CF20, s, drag="none")
    thrust = 4 * motor_thrust_N(CF20.motors, 52000.0, "raw", 3.7)
    m, th = CF20.airframe.mass_kg, math.radians(30.0)
    ax, az = thrust * math.sin(th) / m, thrust * math.cos(th) / m - G_MPS2
    t = math.sqrt(2 * 2.4 / ax)
    assert pr.reached
    assert pr.time_to_contact_s == pytest.approx(t, rel=1e-4)
    assert pr.normal_speed_mps == pytest.approx(ax * t, rel=1e-4)
    assert pr.height_change_m == pytest.approx(0.5 * az * t * t, rel=1e-3)


def test_that_each_drag_slows_the_approach():
    s = ap.paper_approach(0.0)
    v = [ap.predict(CF20, s, drag=d).normal_speed_mps for d in ap.DRAG_MODELS]
    assert v[0] > v[1] > v[2]


def test_that_on_the_overhang_a_climb_adds_to_the_normal_speed():
    # Enough thrust to climb at 25 deg: the normal is the plant's, so -v.n carries + 0.5 v_z.
    s = ap.ApproachSettings(25.0, 60000.0, 1.8, -30.0)
    pr = ap.predict(CF20, s, drag="none")
    n = Wall(math.radians(-30.0)).n
    vx = pr.speed_mps * math.cos(math.radians(pr.climb_deg))
    vz = pr.speed_mps * math.sin(math.radians(pr.climb_deg))
    assert vz > 0.0
    assert pr.normal_speed_mps == pytest.approx(-(vx * n[0] + vz * n[1]), rel=1e-9)
    assert pr.normal_speed_mps > vx * math.cos(math.radians(30.0))


def test_that_a_thrust_short_of_the_weight_at_a_steep_pitch_may_never_reach_the_wall():
    pr = ap.predict(CF20, ap.ApproachSettings(5.0, 20000.0, 5.0, 0.0))
    assert not pr.reached and math.isnan(pr.normal_speed_mps)


@pytest.mark.parametrize("wall", [0.0, -30.0])
def test_that_the_solved_thrust_flies_the_wanted_speed(wall):
    s = ap.paper_approach(wall)
    u = ap.solve_thrust(CF20, s, 2.0)
    pr = ap.predict(CF20, ap.ApproachSettings(s.pitch_deg, u, s.distance_m, wall))
    assert pr.normal_speed_mps == pytest.approx(2.0, abs=0.01)


def test_that_the_solved_distance_flies_the_wanted_speed_and_an_unreachable_one_is_nan():
    s = ap.paper_approach(0.0)
    d = ap.solve_distance(CF20, s, 3.0)
    assert ap.predict(CF20, ap.ApproachSettings(30.0, 52000.0, d, 0.0)).normal_speed_mps == pytest.approx(3.0, abs=0.01)
    assert math.isnan(ap.solve_thrust(CF20, s, 9.5))


def test_that_the_papers_overhang_settings_predict_its_highest_perch_speed_within_ten_percent():
    s = ap.paper_approach(-30.0)
    for drag in ap.DRAGS:
        v = ap.predict(CF20, s, drag=drag).normal_speed_mps
        assert v == pytest.approx(ap.PAPER_MAX_PERCH_SPEED_MPS[-30.0], rel=0.10)


def test_that_the_papers_vertical_wall_settings_predict_more_than_its_highest_perch_speed():
    # A stated miss (docs/vehicles.md): from hover over 2.4 m the model reaches 4.4-4.7 m/s, above
    # the 3.4 m/s the paper perched at most; the paper's trials did not all fly the full distance.
    s = ap.paper_approach(0.0)
    for drag in ap.DRAGS:
        assert ap.predict(CF20, s, drag=drag).normal_speed_mps > ap.PAPER_MAX_PERCH_SPEED_MPS[0.0] * 1.2


@pytest.mark.parametrize("kw, word", [({"pitch_deg": 70.0}, "pitch"), ({"thrust_cmd": 70000.0}, "thrust"),
                                      ({"distance_m": 0.0}, "distance"), ({"thrust_mode": "x"}, "thrust mode")])
def test_that_bad_settings_are_refused_by_name(kw, word):
    base = dict(pitch_deg=30.0, thrust_cmd=52000.0, distance_m=2.4)
    with pytest.raises(UsageError, match=word):
        ap.predict(CF20, ap.ApproachSettings(**{**base, **kw}))


@pytest.mark.parametrize("pitch_deg", [25.0, 30.0, 35.0])
def test_that_the_sims_v0_is_the_normal_speed_at_contact_on_the_overhang_whatever_the_climb(pitch_deg):
    # issue 21: at 25 deg the approach climbs, and the touch came faster than v0 before.
    from sim_harness.trial.config import TrialConfig
    from sim_harness.trial.run import run_trial  # deferred: compiles the core

    res = run_trial(TrialConfig(wall_alpha_deg=-30.0, impact_pitch_deg=pitch_deg, v0_mps=2.0, duration_s=1.0),
                    record=False)
    assert res.metrics["impact_normal_speed_mps"] == pytest.approx(2.0, rel=0.01)
    assert res.metrics["impact_detect_t_s"] == pytest.approx(0.8, abs=0.011)  # the touch at approach_s
