"""run_trial: outcomes with their reasons, metrics, the log's names, bad input, divergence."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from core_support import require_core

require_core()

from host_tools.errors import UsageError  # noqa: E402
from sim_harness.core.binding import CoreParams
from sim_harness.trial.run import OUTCOMES, TrialConfig, run_trial  # noqa: E402

from sim_harness.core.binding import CoreParams  # noqa: E402

#: The app's approach after issue 12: raw PWM (battery compensation off in firmware_app/app-config)
#: and the command that flies level at 30 deg on the 42 g vehicle (0.476 N by Foerster's fit).
LEVEL = dict(thrust_map="foerster", core=CoreParams())
#: The Fig. 7 demonstration: the 42 g vehicle, the paper's gains, the core's 2 N full scale, 4 s
#: (long enough to see the landing hold, not just reach it).
#: The thigh at its rigid limit: with Table IV's (20 N/m, 0) the 2 m/s trial over-rotates
#: (test_trial_thigh.py records it); these tests are about the sequence the rigid-thigh chain flies.
FIG7 = dict(v0_mps=2.0, duration_s=4.0, **LEVEL)


@pytest.fixture(scope="module")
def fig7():
    return run_trial(TrialConfig(strategy="flip-and-flap", **FIG7))


@pytest.mark.parametrize(
    "kw, field",
    [
        (dict(v0_mps=-1.0), "v0_mps"),
        (dict(v0_mps=float("nan")), "v0_mps"),
        (dict(wall_alpha_deg=95.0), "wall_alpha_deg"),
        (dict(model="rigid"), "model"),
        (dict(strategy="flap"), "strategy"),
        (dict(impact_pitch_deg=80.0), "impact_pitch_deg"),
        (dict(motor_tau_up_s=0.0), "motor_tau_up_s"),
        (dict(motor_tau_down_s=2.0), "motor_tau_down_s"),
        (dict(duration_s=0.0), "duration_s"),
        (dict(airframe="hummingbird"), "airframe"),
        (dict(contact_law="glue"), "contact_law"),
        (dict(seed=-3), "seed"),
        (dict(model="simplified", wall_alpha_deg=-30.0), "wall_alpha_deg"),
    ],
)
def test_that_a_bad_config_is_refused_naming_its_field(kw, field):
    with pytest.raises(UsageError, match=field):
        run_trial(TrialConfig(**kw), record=False)


@pytest.mark.parametrize("what", ["mass", "length"])
def test_that_an_unphysical_airframe_is_refused_naming_the_link(what):
    from sim_harness.plants.airframe import paper_airframe

    af = paper_airframe()
    link = replace(af.legs[2], mass_kg=-0.01) if what == "mass" else replace(af.legs[2], length_m=0.0)
    bad = replace(af, legs=(af.legs[0], af.legs[1], link, af.legs[3]))
    with pytest.raises(UsageError, match=f"foreleg: {what}"):
        bad.validate()


def test_that_a_trial_logs_the_firmware_names_and_the_sim_truth(fig7):
    from host_tools import names

    log = fig7.log
    for name in ("acc.x", "acc.z", "gyro.y", "stateEstimate.pitch", "motor.m2", "flipflap.theta",
                 "flipflap.phase", "flipflap.flapThrust", "sim.theta", "sim.normalForce", "sim.magnetDemand"):
        assert log.has(name), name
    # Every app log and every sim.* signal is under the one list's name, and nothing else is invented.
    listed = {v.name for v in names.APP_LOGS + names.FIRMWARE_LOGS + names.SIM_LOGS}
    assert {v.name for v in names.APP_LOGS + names.SIM_LOGS} <= set(log.names)
    assert set(log.names) <= listed, set(log.names) - listed
    assert log.source == "sim"
    t, acc = log.signal("acc.x")
    assert np.all(np.diff(t) > 0) and np.all(np.abs(acc) <= 16.0)
    assert fig7.outcome in OUTCOMES and fig7.reason
    for key in ("peak_magnet_demand_N", "peak_pitch_rate_dps", "time_to_perch_s", "thrust_on_s",
                "electrical_energy_J", "detach_t_s"):
        assert key in fig7.metrics


def test_that_the_model_goes_through_fig7s_sequence_at_2_mps(fig7):
    """Impact, flip, pull away, drag back, controlled downswing, stable landing (paper Fig. 7)."""
    log, m = fig7.log, fig7.metrics
    t, theta = log.signal("sim.theta")
    _, x = log.signal("sim.x")
    tc, phase = log.signal("flipflap.phase")
    t_contact = m["contact_t_s"]
    # (2) impact: detected by the core within three ticks of the contact.
    assert 0.0 <= m["impact_detect_delay_s"] <= 0.03
    # (2)-(3) flip: theta falls from 60 deg to its apex.
    apex = m["apex_t_s"]
    assert m["min_theta_deg"] < 45.0 and apex > t_contact
    # (5)-(8) controlled downswing: the flap phase starts at the apex (within a tick or two)...
    t_flap = float(tc[np.argmax(phase == 4)])
    assert abs(t_flap - apex) < 0.05
    # ... the rear pair brakes it, and (3)-(5) the CoM swings away from the wall and back.
    dist = -x  # the vertical wall is the plane X = 0, the vehicle on X < 0
    after = t >= apex
    k_far = int(np.argmax(np.where(after, dist, -np.inf)))
    assert dist[k_far] > dist[np.argmax(after)] + 0.05  # pulled away
    assert dist[-1] < dist[k_far] - 0.1  # dragged back
    assert m["thrust_on_s"] > 0.3
    # (8) stable landing, hanging on the foot from the catch to the end, as the paper's run does.
    assert fig7.outcome == "perched", fig7.reason
    assert 160.0 < m["final_theta_deg"] < 185.0
    assert m["releases"] == 0 and m["catches"] == 1


def test_that_flip_only_fails_where_flip_and_flap_perches(fig7):
    flip = run_trial(TrialConfig(strategy="flip", **FIG7), record=False)
    assert fig7.outcome == "perched"
    # Unbraked, the swing peels the magnet; the falling vehicle's foot may meet the wall again and be
    # caught (timed_out, still tumbling), but it never hangs.
    assert flip.outcome in ("detached", "over_rotated", "bounced", "timed_out"), flip.reason
    assert flip.metrics["releases"] >= 1 and flip.metrics["detach_t_s"] is not None
    assert flip.metrics["thrust_on_s"] == 0.0


def test_that_the_printed_contact_law_bounces_the_foot_off():
    # The rigid thigh: Table IV's spring takes the foot's bounce into its own compression.
    printed = run_trial(TrialConfig(contact_law="printed", duration_s=1.2),
                        record=False)
    assert printed.outcome == "bounced", printed.reason
    assert printed.metrics["detach_t_s"] < printed.metrics["contact_t_s"] + 0.05


def test_that_a_diverging_integration_is_reported_as_diverged_never_as_a_perch(monkeypatch):
    # The integrator is stable at the paper's constants at any step (test_multilink.py); to make it
    # blow up, take the foot joint's damper away (explicit 50 N/rad spring on a 2 g, 5 mm foot).
    from sim_harness.trial import loop
    from sim_harness.plants.airframe import Joint

    real = loop.trial_airframe

    def undamped(*args):
        af = real(*args)
        return replace(af, joints=af.joints[:3] + (Joint(50.0, 1e-7),))

    monkeypatch.setattr(loop, "trial_airframe", undamped)
    res = run_trial(TrialConfig(**{**FIG7, "duration_s": 1.2}), record=False)
    assert res.outcome == "diverged", res.reason
    assert res.metrics["diverge_t_s"] > 0


def test_that_the_seed_fixes_the_noise_and_changes_with_it():
    a = run_trial(TrialConfig(duration_s=0.3, seed=3))
    b = run_trial(TrialConfig(duration_s=0.3, seed=3))
    c = run_trial(TrialConfig(duration_s=0.3, seed=4))
    ax, bx, cx = (r.log.signal("acc.x")[1] for r in (a, b, c))
    np.testing.assert_array_equal(ax, bx)
    assert not np.array_equal(ax, cx)
    # a noiseless, unbiased acc.y repeats 0 g exactly: the core's per-channel stuck check would end
    # the run after stuckTime_s, so give it longer than the trial
    quiet = run_trial(TrialConfig(duration_s=0.3, imu_noise_scale=0.0, imu_bias_scale=0.0,
                                  core=CoreParams(stuckTime_s=1.0)))
    _, qx = quiet.log.signal("acc.x")
    # What a 31-sample moving average leaves: the noise, not the approach's slow attitude transient.
    def wiggle(x):
        x = x[100:]
        return np.std((x - np.convolve(x, np.ones(31) / 31, "same"))[20:-20])

    assert wiggle(qx) < 0.2 * wiggle(ax) + 1e-4


def test_that_the_approach_is_steady_flight_at_the_impact_pitch():
    # Noise on (a noiseless IMU repeats its samples and the core rightly aborts: sensor_stuck).
    # The firmware's attitude PID trims the leg's weight moment within a few degrees; the drag of
    # the steady dash balances the thrust along the flight, so the IMU reads about 1 g, vertical.
    res = run_trial(TrialConfig(duration_s=0.7, imu_bias_scale=0.0, **LEVEL))
    t, acc_x = res.log.signal("acc.x")
    _, acc_z = res.log.signal("acc.z")
    _, est = res.log.signal("stateEstimate.pitch")
    k = np.searchsorted(t, 0.6)
    assert est[k] == pytest.approx(-30.0, abs=3.0)
    assert math.hypot(acc_x[k], acc_z[k]) == pytest.approx(1.0, abs=0.05)
    assert math.degrees(math.atan2(acc_x[k], acc_z[k])) == pytest.approx(est[k], abs=1.5)
    _, phase = res.log.signal("flipflap.phase")
    assert phase[-1] == 1  # still approaching: the foot touches at approach_s = 0.8 s


def test_that_an_overhanging_wall_is_met_at_theta_30_degrees():
    res = run_trial(TrialConfig(wall_alpha_deg=-30.0, duration_s=0.9, **LEVEL))
    t, theta = res.log.signal("sim.theta")
    k = np.searchsorted(t, res.metrics["contact_t_s"]) - 1
    # 60 deg - 30 deg wall, give or take the approach's pitch error (impact_pitch_deg).
    assert theta[k] == pytest.approx(30.0 - (res.metrics["impact_pitch_deg"] - 30.0), abs=0.5)


def test_that_the_simplified_model_runs_in_the_same_loop():
    res = run_trial(TrialConfig(model="simplified", v0_mps=1.0, strategy="flip"))
    assert res.outcome == "perched", res.reason
    assert res.log.has("flipflap.phase") and res.log.has("sim.magnetDemand")
    fast = run_trial(TrialConfig(model="simplified", v0_mps=3.0, strategy="flip"), record=False)
    assert fast.outcome in ("over_rotated", "detached")


FLAP = np.array([1, 2, 3, 4])  # core phases (host_tools.names.PHASES): it saw the impact


def test_that_the_classifier_tells_a_bounce_from_a_detachment():
    from sim_harness.trial.outcome import classify

    t = np.linspace(0, 1, 1001)
    theta = np.radians(60 - 40 * np.sin(np.pi * t))  # apex at t = 0.5
    held = np.ones_like(t)
    held[t > 0.2] = 0
    out, _, _ = classify(t, theta, np.zeros_like(t), held, np.zeros_like(t), 0, -1, 0.0, 0.2, FLAP)
    assert out == "bounced"
    held = np.ones_like(t)
    held[t > 0.8] = 0
    out, reason, timing = classify(t, theta, np.zeros_like(t), held, np.zeros_like(t), 0, -1, 0.0, 0.8, FLAP)
    assert out == "detached" and timing["detach_t_s"] == pytest.approx(0.8)
    out, reason, _ = classify(t, theta, np.zeros_like(t), np.ones_like(t), np.zeros_like(t), 3, 0.4, 0.0, -1, FLAP)
    assert out == "diverged" and "energy" in reason


def test_that_a_plant_hanging_still_is_not_a_perch_unless_the_core_says_so():
    from host_tools.names import PHASE_ID
    from sim_harness.trial.outcome import classify

    t = np.linspace(0, 1, 1001)
    theta = np.full_like(t, math.pi)
    held = np.ones_like(t)
    args = (t, theta, np.zeros_like(t), held, np.zeros_like(t), 0, -1, 0.0, -1)
    assert classify(*args, np.array([1, 1, 1]))[0] == "not_triggered"
    assert classify(*args, np.array([1, 2, 3, PHASE_ID["abort"]]))[0] == "timed_out"
    assert classify(*args, np.array([1, 2, 3, 4, PHASE_ID["perched"]]))[0] == "perched"


def test_that_an_impact_the_core_never_detects_is_not_called_a_perch():
    # Defect 1 of issue 11: a gentle impact whose filtered peak stays under the detector's threshold
    # (here the threshold at its maximum) leaves the core approaching: never a perch. The approach
    # outlasts the trial, so the core is still approaching at its end.
    from sim_harness.core._ffcore import lib

    core = CoreParams(impactAcc_g=lib.FF_CFG_IMPACT_ACC_MAX_Q16 / 65536.0, approachDuration_s=4.0)
    res = run_trial(TrialConfig(strategy="flip", v0_mps=0.3, duration_s=3.0, thrust_map="foerster", core=core),
                    record=False)
    assert res.metrics["impact_detect_t_s"] is None
    assert res.outcome == "not_triggered", res.reason


def test_that_the_tie_setting_replaces_only_the_ties_root_hinge():
    from sim_harness.plants.airframe import cable_tie_hinge, crazyflie42_airframe
    from sim_harness.trial.loop import _cfg_airframe

    base = crazyflie42_airframe()
    soft = _cfg_airframe(TrialConfig(tie="cable-tie", tie_stiffness_scale=2.0))
    ref = cable_tie_hinge(base)
    assert soft.joints[2].k_Nm_per_rad == pytest.approx(2.0 * ref.k_Nm_per_rad)
    assert soft.joints[2].b_Nms_per_rad == pytest.approx(2.0 * ref.b_Nms_per_rad)
    assert soft.joints[:2] == base.joints[:2] and soft.joints[3] == base.joints[3]
    assert _cfg_airframe(TrialConfig()).joints == base.joints
    with pytest.raises(UsageError, match="tie must be one of"):
        TrialConfig(tie="rope").validate()


def test_that_the_recording_carries_what_the_magnet_holds_beside_its_demand():
    # sim.magnetCapacity is the held law's capacity at the recorded gap and shear, 0 when free; the
    # flip's release comes where the demand meets it.
    from sim_harness.plants import multilink as ml

    res = run_trial(TrialConfig(strategy="flip", v0_mps=2.0), record=True)
    t, cap = res.log.signal("sim.magnetCapacity")
    _, held = res.log.signal("sim.held")
    _, h = res.log.signal("sim.footHeight")
    _, ft = res.log.signal("sim.shearForce")
    _, demand = res.log.signal("sim.magnetDemand")
    from sim_harness.trial.loop import _cfg_airframe

    pv = ml.P(ml.pack_params(_cfg_airframe(res.config), 0.0))
    on = held > 0.5
    ref = np.array([ml.magnet_capacity_N(pv, hh, ff) for hh, ff in zip(h[on], ft[on])])
    assert np.allclose(cap[on], ref, rtol=1e-9, atol=1e-12)
    assert np.all(cap[~on] == 0.0)
    # Before the release the pull sits at the capacity (saturated) while the gap opens past 1 mm.
    before = on & (t > res.metrics["detach_t_s"] - 0.02) & (t < res.metrics["detach_t_s"])
    assert np.max(demand[before] / cap[before]) > 0.97
    assert np.max(cap[before]) > 0.5
