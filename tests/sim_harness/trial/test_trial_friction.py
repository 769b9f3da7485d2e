"""The foot's friction in a trial: its default changes nothing, a weak one makes a hang slide (`slid`)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from core_support import require_core

require_core()

from host_tools.errors import UsageError  # noqa: E402
from host_tools.names import OUTCOMES  # noqa: E402
from sim_harness.trial.run import TrialConfig, run_trial  # noqa: E402

def test_that_the_default_friction_is_no_limit_at_all():
    # inf (the paper's hypothesis d) and a finite limit no shear reaches fly the same trial bit for
    # bit, and the foot never slips: the default adds nothing to the stick spring.
    res = run_trial(TrialConfig(v0_mps=2.0), record=False)
    assert res.outcome == "perched", res.reason
    assert res.metrics["foot_slide_m"] == 0.0 and res.metrics["foot_sliding_at_end"] is False
    for mu in (math.inf, 10.0):
        assert run_trial(TrialConfig(v0_mps=2.0, foot_mu=mu), record=False).metrics == res.metrics


@pytest.mark.parametrize(
    "kw", [dict(foot_mu=-0.1), dict(foot_mu=float("nan")), dict(foot_mu=11.0), dict(foot_mu="0.5"),
           dict(foot_mu=0.5, model="simplified"), dict(foot_mu=0.5, contact_law="printed")],
)
def test_that_a_bad_foot_friction_is_refused_naming_the_field(kw):
    with pytest.raises(UsageError, match="foot_mu"):
        run_trial(TrialConfig(**kw), record=False)


def test_that_the_airframe_refuses_a_negative_friction_naming_the_field():
    from dataclasses import replace

    from sim_harness.plants.airframe import crazyflie42_airframe

    af = crazyflie42_airframe()
    with pytest.raises(UsageError, match=r"contact\.foot_mu must be in \[0, 10\] or inf"):
        replace(af, contact=replace(af.contact, foot_mu=-1.0)).validate()
    assert af.contact.foot_mu == math.inf  # the paper's hypothesis d, explicitly


def test_that_a_foot_sliding_at_the_end_is_not_a_perch():
    from host_tools.names import PHASE_ID
    from sim_harness.trial.outcome import SETTLED_HOLD_S, classify

    assert "slid" in OUTCOMES
    t = np.linspace(0, 2, 2001)
    theta = np.full_like(t, math.pi)
    phases = np.array([1, 2, 3, 4, PHASE_ID["perched"]])
    args = (t, theta, np.zeros_like(t), np.ones_like(t), np.zeros_like(t), 0, -1, 0.0, -1, phases)
    # Hanging still by every rate, the core perched: the foot creeping down the wall decides.
    creep = 1e-4 * np.clip(t - (t[-1] - 0.5 * SETTLED_HOLD_S), 0.0, None)
    out, reason, _ = classify(*args, slide_m=creep)
    assert out == "slid" and "slid" in reason
    # A slide that stopped before the last perch hold: it settled after sliding.
    early = np.where(t < 1.0, 0.01 * t, 0.01)
    assert classify(*args, slide_m=early)[0] == "perched"
    assert classify(*args)[0] == "perched"


def test_that_a_weak_friction_lets_the_perched_vehicle_slide_down_the_wall():
    res = run_trial(TrialConfig(v0_mps=1.0, foot_mu=0.3), record=False)
    assert res.outcome == "slid", res.reason
    assert res.metrics["foot_sliding_at_end"] is True and res.metrics["foot_slide_m"] > 0.01
    assert res.config.foot_mu == 0.3


#: Issue 21's friction figures were taken with the old single 50 ms motor lag and the old approach
#: and the 100 Hz cut (before the 1 kHz cut watch) (30 deg and the level-flight 0.476 N, the core's defaults, on both walls): the same here.
ISSUE_MOTORS = dict(motor_tau_up_s=0.05, motor_tau_down_s=0.05, impact_pitch_deg=30.0,
                    cut_watch=False)


def _issue_core():
    from sim_harness.core.binding import CoreParams

    return CoreParams()


def test_that_the_catch_skids_below_the_friction_it_needs_and_the_flip_changes():
    # The -30 deg wall's catch needs mu >= 1.67 to stop the foot along the wall: at 0.5 it skids
    # about 8 mm (issue 21); with no limit the foot stays. The apex moved 4.6 deg in issue 21's
    # start state; with the approach solved for the normal speed at contact (and so the tangential
    # speed it leaves) it moves 1.8 deg: still a skid that changes the flip.
    stuck = run_trial(TrialConfig(v0_mps=1.0, wall_alpha_deg=-30.0, core=_issue_core(), **ISSUE_MOTORS), record=False).metrics
    skid = run_trial(TrialConfig(v0_mps=1.0, wall_alpha_deg=-30.0, foot_mu=0.5, core=_issue_core(), **ISSUE_MOTORS), record=False).metrics
    assert stuck["foot_slide_m"] == 0.0
    assert skid["foot_slide_m"] == pytest.approx(8e-3, abs=2e-3)
    assert stuck["min_theta_deg"] - skid["min_theta_deg"] == pytest.approx(1.8, abs=0.5)


def test_that_a_skidding_catch_turns_a_perch_into_a_slide_on_the_vertical_wall():
    assert run_trial(TrialConfig(v0_mps=2.0, core=_issue_core(), **ISSUE_MOTORS), record=False).outcome == "perched"
    assert run_trial(TrialConfig(v0_mps=2.0, foot_mu=0.5, core=_issue_core(), **ISSUE_MOTORS), record=False).outcome == "slid"
