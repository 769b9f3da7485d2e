"""The bottom of the swing bracketed: the body's corners meet the wall (the default), or pass through it as in the paper's model."""

from __future__ import annotations

import pytest

from core_support import require_core

require_core()

from host_tools.errors import UsageError  # noqa: E402
from sim_harness.trial.run import TrialConfig, run_trial  # noqa: E402


def test_that_without_body_contact_the_wall_pushes_only_on_the_foot():
    with_corners = run_trial(TrialConfig(v0_mps=2.0), record=False).metrics
    through = run_trial(TrialConfig(v0_mps=2.0, body_contact="none"), record=False).metrics
    assert with_corners["peak_body_force_N"] > 0.1  # the perched body rests on the wall
    assert through["peak_body_force_N"] == 0.0


def test_that_the_body_contact_is_checked_naming_the_field():
    with pytest.raises(UsageError, match="body_contact must be one of corners, none"):
        run_trial(TrialConfig(body_contact="edges"), record=False)
    with pytest.raises(UsageError, match="body_contact"):
        run_trial(TrialConfig(model="simplified", body_contact="none"), record=False)


@pytest.mark.parametrize("kw,field", [(dict(magnet_peel=-0.1), "magnet_peel"), (dict(magnet_falloff_m=0.0), "magnet_falloff_m")])
def test_that_a_bad_magnet_bracket_is_refused_naming_the_field(kw, field):
    with pytest.raises(UsageError, match=f"^{field} must be in"):
        run_trial(TrialConfig(**kw), record=False)


def test_that_without_peel_the_flip_only_swing_reaches_the_bottom_and_the_corners_lever_the_foot_off():
    # The swing's shear no longer peels the magnet mid-swing: the foot holds to theta ~177 deg, where
    # the body's front-bottom corner meets the wall inside the chain's centre of percussion; without
    # the body's contact the same swing passes the bottom held.
    crowbar = run_trial(TrialConfig(strategy="flip", v0_mps=1.0, magnet_peel=0.0), record=False)
    through = run_trial(TrialConfig(strategy="flip", v0_mps=1.0, magnet_peel=0.0, body_contact="none"), record=False)
    assert crowbar.outcome == "detached" and "theta = 177 deg" in crowbar.reason
    assert through.metrics["releases"] == 0
