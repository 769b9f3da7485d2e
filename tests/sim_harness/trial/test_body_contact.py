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
