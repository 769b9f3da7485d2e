"""The paper's four legs as an airframe: the front pair lands, one chain carrying both legs and both magnets."""

from __future__ import annotations

import pytest

from core_support import require_core

require_core()

from sim_harness.plants.airframe import LEG_PARTS_KG, airframe_by_name  # noqa: E402
from sim_harness.trial.run import TrialConfig, run_trial  # noqa: E402


def test_that_the_four_legged_vehicle_weighs_the_papers_42_grams_with_the_pair_in_the_chain():
    one, four = airframe_by_name("crazyflie42"), airframe_by_name("crazyflie42-four-legs")
    assert four.total_mass_kg == pytest.approx(0.042) and one.total_mass_kg == pytest.approx(0.042)
    assert sum(link.mass_kg for link in four.legs) == pytest.approx(2.0 * sum(LEG_PARTS_KG.values()))
    for j1, j4 in zip(one.joints, four.joints):  # two legs bend side by side: in parallel
        assert j4.k_Nm_per_rad == pytest.approx(2.0 * j1.k_Nm_per_rad)
    assert four.contact.kn_N_per_m == pytest.approx(2.0 * one.contact.kn_N_per_m)
    assert (one.landing_legs, four.landing_legs) == (1, 2)


def test_that_the_trial_gives_each_landing_magnet_its_own_capacity():
    from sim_harness.trial.loop import _cfg_airframe

    for name, n in (("crazyflie42", 1), ("crazyflie42-four-legs", 2)):
        assert _cfg_airframe(TrialConfig(airframe=name, adhesion_N=0.9)).contact.adhesion_N == pytest.approx(0.9 * n)


def test_that_the_front_pairs_untrimmed_moment_tips_the_approach_nose_down():
    # Why it is not the default: with the rear pair at the body's centre the chain's doubled mass
    # moment is beyond the attitude loop's trim, and the vehicle meets the wall about 5 deg steeper.
    one = run_trial(TrialConfig(v0_mps=1.0, duration_s=1.0), record=False).metrics["impact_pitch_deg"]
    four = run_trial(TrialConfig(v0_mps=1.0, duration_s=1.0, airframe="crazyflie42-four-legs"),
                     record=False).metrics["impact_pitch_deg"]
    assert abs(one - 30.0) < 1.0 and four - one > 3.0


def test_that_the_pairs_flip_and_flap_perches_where_one_leg_does():
    res = run_trial(TrialConfig(v0_mps=2.0, airframe="crazyflie42-four-legs"), record=False)
    assert res.outcome == "perched", res.reason
