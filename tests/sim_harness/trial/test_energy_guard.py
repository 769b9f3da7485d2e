"""The energy guard: tighter than the energies that decide an outcome, against the lowest balance so far."""

from __future__ import annotations

import numpy as np

from core_support import require_core

require_core()

from sim_harness.trial import loop  # noqa: E402
from sim_harness.trial.run import TrialConfig, run_trial  # noqa: E402


def test_that_the_guard_is_tighter_than_the_rotors_tail_it_must_tell_apart():
    # The thrust after contact decides flip-and-flap limits (docs/model.md); the guard, at the
    # fastest impact's kinetic energy, must stay under it, under the 100 Hz cut and under the 1 kHz
    # cut watch (which shortens the tail). With the paper's approach (0.447 N at 0 deg) and the 25 ms
    # spin-down the tail at 2 m/s is about 10 mJ and the 5.4 mJ guard about half of it; tightening the
    # guard would eat into its margin over the 2.1 mJ numerical rise.
    ke_fastest = 0.5 * 0.042 * 4.5**2
    for cut_watch in (False, True):
        tail = run_trial(TrialConfig(strategy="flip", v0_mps=2.0, duration_s=1.5, cut_watch=cut_watch),
                         record=False).metrics["rotor_work_after_contact_J"]
        assert loop.ENERGY_TOL_J + loop.ENERGY_TOL_REL * ke_fastest < tail, (cut_watch, tail)


def test_that_the_default_trials_stay_inside_the_guard():
    for wall, v in ((0.0, 0.5), (0.0, 2.0), (-30.0, 1.0), (-30.0, 4.0)):
        for strategy in ("flip", "flip-and-flap"):
            res = run_trial(TrialConfig(v0_mps=v, wall_alpha_deg=wall, strategy=strategy, duration_s=3.0), record=False)
            assert res.outcome != "diverged", (wall, v, strategy, res.reason)


def test_that_the_catch_loses_more_than_a_deciding_energy_so_the_guard_tracks_the_lowest_balance():
    # A guard against the start energy let any later gain smaller than the catch's loss pass (the
    # 2 m/s flip-only catch and dampers take out tens of mJ): the guard compares with the lowest
    # balance so far, and the trial's own rise above it stays under the tolerance.
    from sim_harness.core.binding import lib

    raw = loop.run_multilink_raw(TrialConfig(strategy="flip", v0_mps=2.0, duration_s=1.5))
    e = raw.rec[:, lib.FFSIM_R_ENERGY] - raw.rec[:, lib.FFSIM_R_EXTWORK]
    assert e[0] - e.min() > 0.02
    assert float(np.max(e - np.minimum.accumulate(e))) < loop.ENERGY_TOL_J
