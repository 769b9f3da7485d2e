"""The cut watch in the closed loop: the motors stop within 2 ms of the foot's first touch instead of at
the next 100 Hz tick, and the flag selects it."""

from __future__ import annotations

from dataclasses import replace

import pytest

from core_support import require_core

require_core()

from host_tools.errors import UsageError  # noqa: E402
from sim_harness.trial.run import TrialConfig, run_trial  # noqa: E402


@pytest.mark.parametrize("v0_mps", [0.5, 2.0, 4.0])
def test_that_the_watch_cuts_the_motors_within_a_few_milliseconds_of_the_touch_where_the_tick_waits(v0_mps):
    # contact a few ms after a tick: the 100 Hz core sees it one tick later
    cfg = TrialConfig(v0_mps=v0_mps, seed=3, duration_s=1.2, approach_s=0.803)
    on = run_trial(cfg, record=False).metrics
    off = run_trial(replace(cfg, cut_watch=False), record=False).metrics
    # the filtered deceleration crosses the threshold a millisecond or three after the touch
    assert 0.0 <= on["motor_cut_delay_s"] <= 0.004, on["motor_cut_delay_s"]
    # without the watch the cut waits for the tick that sees it
    assert off["motor_cut_delay_s"] == off["impact_detect_delay_s"] >= on["motor_cut_delay_s"] + 0.004
    # the core confirms the watch's cut at that same tick
    assert on["impact_detect_t_s"] == off["impact_detect_t_s"]


@pytest.mark.parametrize("v0_mps", [0.5, 2.0])
def test_that_the_simplified_loop_flies_the_watch_too_and_never_cuts_later(v0_mps):
    # its leg spring (Table IV, 20 N/m) spreads the stop over tens of ms: the detection comes late
    # either way, the watch still at or before the tick
    on = run_trial(TrialConfig(model="simplified", v0_mps=v0_mps, seed=3, duration_s=1.2), record=False).metrics
    off = run_trial(TrialConfig(model="simplified", v0_mps=v0_mps, seed=3, duration_s=1.2, cut_watch=False),
                    record=False).metrics
    assert on["motor_cut_delay_s"] is not None
    assert off["motor_cut_delay_s"] - 0.01 < on["motor_cut_delay_s"] < off["motor_cut_delay_s"]


def test_that_the_flag_must_be_a_boolean():
    with pytest.raises(UsageError, match="cut_watch must be true or false"):
        TrialConfig(cut_watch=1).validate()
