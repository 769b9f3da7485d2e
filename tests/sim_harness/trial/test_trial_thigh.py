"""The thigh's slide in the closed loop: rigid by default (the chain without it), Table IV's springs on request."""

from __future__ import annotations

import pytest

from core_support import require_core

require_core()

from host_tools.errors import UsageError  # noqa: E402
from sim_harness.plants.airframe import RIGID_THIGH_K_N_PER_M  # noqa: E402
from sim_harness.trial.config import TABLE_IV_THIGHS  # noqa: E402
from sim_harness.trial.run import TrialConfig, run_trial  # noqa: E402

#: Reference measurements of the chain before the slide (NQ = 7, commit 8e1d845, the default
#: 2 m/s flip-and-flap trial): perched, no release, final theta 176.497 deg, min theta 14.827 deg.
#: Not expectations of the new model: the rigid thigh must land on them, within these tolerances
#: (the 1e6 N/m spring still gives ~2 um; measured: 176.497 and 14.829 deg).
NQ7_FINAL_THETA_DEG, NQ7_MIN_THETA_DEG = 176.497, 14.827
THETA_TOL_DEG = 0.5
#: ... flown with the single 50 ms motor lag and the approach of that time (30 deg and the core's
#: level-flight 0.476 N, before the paper's Fig. 8 approach became the default), as these trials are.
REFERENCE_MOTORS = dict(motor_tau_up_s=0.05, motor_tau_down_s=0.05, impact_pitch_deg=30.0)


def _reference_core():
    from sim_harness.core.binding import CoreParams

    return CoreParams()


@pytest.mark.parametrize("k_N_per_m", [None, 0.1 * RIGID_THIGH_K_N_PER_M])
def test_that_a_rigid_thigh_flies_the_2_mps_trial_as_the_chain_without_the_slide(k_N_per_m):
    # The default, and a tenth of its stiffness: "rigid" is a stand-in whose value does not matter.
    # The reference flew the 100 Hz cut (the cut watch came later): compare like with like.
    res = run_trial(TrialConfig(thigh_k_N_per_m=k_N_per_m, core=_reference_core(), cut_watch=False, **REFERENCE_MOTORS), record=False)
    m = res.metrics
    assert res.outcome == "perched", res.reason
    assert m["releases"] == 0 and m["catches"] == 1
    assert m["final_theta_deg"] == pytest.approx(NQ7_FINAL_THETA_DEG, abs=THETA_TOL_DEG)
    assert m["min_theta_deg"] == pytest.approx(NQ7_MIN_THETA_DEG, abs=THETA_TOL_DEG)
    assert m["peak_thigh_compression_m"] < 1e-3 and m["peak_thigh_extension_m"] < 1e-3


def test_that_the_papers_leg_spring_gives_by_centimetres_at_the_catch_and_over_rotates():
    # Table IV's (20 N/m, 0): the body runs on into the spring after the foot stops (the catch
    # keeps 95 % of its kinetic energy, plants/test_multilink_thigh.py): at 1.73 m/s along the thigh,
    # 0.5 m v^2 = 0.5 k e^2 puts the compression near 7-8 cm; the spring gives that energy back to
    # the flip, which carries the body past theta = 0 onto the wall above the foot.
    k, b = TABLE_IV_THIGHS[0]
    res = run_trial(TrialConfig(thigh_k_N_per_m=k, thigh_b_Ns_per_m=b, core=_reference_core(), **REFERENCE_MOTORS), record=False)
    assert 0.05 < res.metrics["peak_thigh_compression_m"] < 0.1
    assert res.outcome == "over_rotated", res.reason


@pytest.mark.parametrize("v0_mps", [0.25, 0.5])
def test_that_a_slow_flip_on_the_papers_leg_spring_swings_without_gaining_energy(v0_mps):
    # The swing's pull reaches the magnet's capacity on the thigh's light distal chain; the C step
    # once kept the last step's saturation and drove the foot through the wall (energy gain).
    # Two seconds: past the magnet's pull-off (1.3 s at 0.5 m/s) the free fall on Table IV's
    # undamped spring rings by +-15 cm and the coarse step gains energy (the tight guard of
    # trial/loop.py ENERGY_TOL_J reports it; left open, docs/model.md "Outcomes").
    k, b = TABLE_IV_THIGHS[0]
    res = run_trial(TrialConfig(v0_mps=v0_mps, strategy="flip", thrust_map="foerster", thigh_k_N_per_m=k,
                                thigh_b_Ns_per_m=b, duration_s=2.0), record=False)
    assert res.outcome != "diverged", res.reason


@pytest.mark.parametrize("field,value,match", [
    ("thigh_k_N_per_m", 0.0, r"^thigh_k_N_per_m must be in \[0.001, 10000000.0\] N/m"),
    ("thigh_k_N_per_m", float("nan"), r"^thigh_k_N_per_m must be in"),
    ("thigh_b_Ns_per_m", -0.1, r"^thigh_b_Ns_per_m must be in \[0.0, 10000.0\] N s/m"),
])
def test_that_a_thigh_out_of_range_is_one_line_naming_it(field, value, match):
    kw = {"thigh_k_N_per_m": 20.0, field: value}  # a damper comes with its spring
    with pytest.raises(UsageError, match=match):
        TrialConfig(**kw).validate()


def test_that_sim_names_its_flag_for_a_bad_thigh(capsys):
    from host_tools.cli.commands import main

    assert main(["sim", "--strategy", "flip", "--thigh-k", "0", "--duration", "0.1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--thigh-k must be in" in err[0]


def test_that_a_thigh_spring_given_alone_has_no_damper_and_a_damper_needs_its_spring():
    # The rigid stand-in's 400 N s/m belongs to it: --thigh-k 20 alone is Table IV's (20, 0).
    from sim_harness.trial.loop import _cfg_airframe

    af = _cfg_airframe(TrialConfig(thigh_k_N_per_m=20.0))
    assert (af.thigh_k_N_per_m, af.thigh_b_Ns_per_m) == (20.0, 0.0)
    assert _cfg_airframe(TrialConfig(thigh_k_N_per_m=20.0, thigh_b_Ns_per_m=0.4)).thigh_b_Ns_per_m == 0.4
    with pytest.raises(UsageError, match="thigh_b_Ns_per_m needs thigh_k_N_per_m"):
        TrialConfig(thigh_b_Ns_per_m=0.4).validate()


def test_that_the_tie_is_refused_for_the_simplified_model():
    with pytest.raises(UsageError, match="tie: the tie's hinge belongs to the multilink chain"):
        TrialConfig(model="simplified", tie="cable-tie").validate()
