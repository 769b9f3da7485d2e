"""The rotors after contact: their work on the chain is in every trial's metrics, and grows with the spin-down."""

from __future__ import annotations

import numpy as np
import pytest

from core_support import require_core

require_core()

from sim_harness.trial.run import TrialConfig, run_trial  # noqa: E402


def test_that_every_trial_reports_the_rotors_work_after_contact():
    for model in ("multilink", "simplified"):
        m = run_trial(TrialConfig(model=model, strategy="flip", v0_mps=2.0, duration_s=1.5), record=False).metrics
        assert isinstance(m["rotor_work_after_contact_J"], float), model


def test_that_the_rotors_work_after_contact_is_the_input_work_recorded_after_the_catch():
    from sim_harness.core.binding import lib
    from sim_harness.trial.loop import run_multilink_raw

    raw = run_multilink_raw(TrialConfig(strategy="flip", v0_mps=2.0, duration_s=1.5))
    t, work = raw.rec[:, lib.FFSIM_R_T], raw.rec[:, lib.FFSIM_R_EXTWORK]
    after = t >= raw.first_catch_t_s
    # The 1 kHz record brackets the catch within a millisecond of approach thrust (~0.2 mJ).
    recorded = float(work[-1] - work[after][0])
    assert raw.rotor_work_after_contact_J == pytest.approx(recorded, abs=5e-4)


def test_that_a_slower_spin_down_puts_more_work_into_the_flip():
    # The approach thrust lingers from the contact to the 100 Hz cut, then decays with the spin-down:
    # the slower it falls, the more it pushes the flip (issue 21: +0.029 J at 2 m/s with 50 ms).
    work = [run_trial(TrialConfig(strategy="flip", v0_mps=2.0, duration_s=1.5, motor_tau_down_s=tau),
                      record=False).metrics["rotor_work_after_contact_J"] for tau in (0.025, 0.05, 0.18)]
    assert work[0] > 0.0 and np.all(np.diff(work) > 0.0)
