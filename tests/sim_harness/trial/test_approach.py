"""The approach as the firmware flies it: the commanded thrust through the map, the attitude PID,
no force that holds the weight, and the cut's spin-down the only thrust after the impact."""

from __future__ import annotations

import math

import numpy as np
import pytest

from core_support import require_core

require_core()

from sim_harness.core.binding import CoreParams  # noqa: E402
from sim_harness.trial.run import TrialConfig, run_trial  # noqa: E402

#: The post-merge app: raw PWM (battery compensation off), level flight at 30 deg on 42 g.
LEVEL = dict(thrust_map="foerster", core=CoreParams())


def test_that_a_command_short_of_the_weight_sinks_in_the_approach():
    # Issue 11 defect 4: 52000 under the compensated map is 0.38 N, 0.33 N vertical at 30 deg,
    # against the 0.41 N weight: about 0.2 g down, ~0.5 m over the 0.8 s approach.
    # 0.4474 N is what the app converts to 52000 (Foerster); the compensated map flies that command as 0.38 N.
    res = run_trial(TrialConfig(v0_mps=2.0, thrust_map="linear", core=CoreParams(approachThrust_N=0.4474)), record=False)
    assert res.metrics["approach_vertical_drift_m"] < -0.3
    assert res.metrics["impact_vertical_speed_mps"] < -0.8


def test_that_the_level_command_holds_height_and_the_attitude_loop_holds_the_pitch():
    res = run_trial(TrialConfig(v0_mps=2.0, **LEVEL), record=False)
    assert abs(res.metrics["approach_vertical_drift_m"]) < 0.15
    assert res.metrics["impact_pitch_deg"] == pytest.approx(30.0, abs=3.0)
    assert res.metrics["impact_normal_speed_mps"] == pytest.approx(2.0, rel=0.1)


def test_that_the_approach_starts_trimmed_and_keeps_its_pitch_and_height():
    # The leg puts the composite CoM ahead of the rotors' centre. Started with four equal rotors
    # and empty integrators, the vehicle pitched down to 37 deg in 0.16 s and met the wall sinking
    # at 0.27 m/s, which at 0.5 m/s cancelled most of the flip (16.8 deg/s, below the flap's 20 deg/s
    # arming rate). The flight before the approach has trimmed the attitude loop.
    from sim_harness.core._ffcore import lib
    from sim_harness.trial.loop import run_multilink_raw

    raw = run_multilink_raw(TrialConfig(v0_mps=0.5, strategy="flip", duration_s=0.75, **LEVEL))
    R = lambda n: raw.rec[:, getattr(lib, "FFSIM_R_" + n)]  # noqa: E731
    assert np.max(np.abs(np.degrees(R("PHI")) + 30.0)) < 1.0
    assert np.max(np.abs(R("VZ"))) < 0.1
    assert R("F1")[0] > 1.3 * R("F2")[0]  # the front rotors carry the leg's moment from the start


def test_that_after_the_catch_only_the_rotors_do_work():
    # Issue 11 defect 3: a weight-cancelling hold fading with the motor lag did positive work in the
    # flip. Now the input work from the catch on is exactly the rotor thrusts' work at the rotors.
    from sim_harness.core._ffcore import lib
    from sim_harness.plants import multilink as ml
    from sim_harness.trial.loop import run_multilink_raw

    raw = run_multilink_raw(TrialConfig(v0_mps=2.0, strategy="flip", duration_s=1.5, **LEVEL))
    R = lambda n: raw.rec[:, getattr(lib, "FFSIM_R_" + n)]  # noqa: E731
    t = R("T")
    after = t > raw.first_catch_t_s
    pv = ml.P(raw.params)
    phi, w = R("PHI"), R("PHID")
    zb = np.stack([-np.sin(phi), np.cos(phi)], axis=1)
    v = np.stack([R("VX"), R("VZ")], axis=1)
    power = np.zeros_like(t)
    for x_b, f in ((pv.rotorX, R("F1") + R("F4")), (-pv.rotorX, R("F2") + R("F3"))):
        # Velocity of the rotor at body x = x_b: v + w x r, r = x_b (cos phi, sin phi).
        vr = v + (w * x_b)[:, None] * np.stack([-np.sin(phi), np.cos(phi)], axis=1)
        power += f * np.einsum("ij,ij->i", zb, vr)
    rotor_work = float(np.sum(power[after]) * 1e-3)
    input_work = float(R("EXTWORK")[after][-1] - R("EXTWORK")[after][0])
    assert rotor_work > 0.0
    assert input_work == pytest.approx(rotor_work, rel=0.05, abs=5e-4)


@pytest.mark.parametrize("v0_mps", [0.5, 1.5, 2.0])
def test_that_a_flap_perch_keeps_its_foot_from_catch_to_perch(v0_mps):
    # Issue 11 defect 5: the rigid lever pried the foot off when the body met the wall at the bottom
    # of every swing, and the perch hung on a re-catch. A millisecond's spike now opens the magnet's
    # gap a fraction of a millimetre; only a sustained overload opens it past 1 mm and lets go.
    # The trial's default 4 s: at 2 m/s the flap settles 2.5 s after contact.
    res = run_trial(TrialConfig(v0_mps=v0_mps, **LEVEL), record=False)
    assert res.outcome == "perched", res.reason
    assert res.metrics["releases"] == 0 and res.metrics["catches"] == 1
    assert res.metrics["swing_magnet_margin_N"] > 0.5


def test_that_the_magnets_capacity_falls_with_the_gap():
    from sim_harness.plants import multilink as ml
    from sim_harness.plants.airframe import crazyflie42_airframe

    pv = ml.P(ml.pack_params(crazyflie42_airframe(), 0.0))
    caps = [ml.magnet_capacity_N(pv, h) for h in (-1e-4, 0.0, 2e-4, 1e-3)]
    assert caps[0] == caps[1] == pytest.approx(1.0)
    assert caps[1] > caps[2] > caps[3] > 0.3


def test_that_a_release_counts_the_pull_that_opened_the_magnet():
    # Issue 11 defect 2's second half: the step that trips a release is in the peak. A release needs
    # the pull at the magnet's capacity (1 N while touching, whatever the contact stiffness).
    res = run_trial(TrialConfig(v0_mps=2.0, strategy="flip", **LEVEL), record=False)
    assert res.metrics["releases"] >= 1
    assert res.metrics["peak_magnet_demand_N"] > 0.9 * res.config.adhesion_N
