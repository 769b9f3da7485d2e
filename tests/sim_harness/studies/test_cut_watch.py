"""The cut-watch comparison (docs/detector.md): its trials last long enough to settle."""

from __future__ import annotations

from sim_harness.studies import cut_watch
from sim_harness.trial.run import run_trial


def test_that_a_fast_flip_and_flap_of_the_comparison_settles_before_its_trial_ends():
    # 2.25 m/s on the vertical wall is still swinging onto its legs after 3 s with the 100 Hz cut
    for watch in (False, True):
        r = run_trial(cut_watch.trial_config(2.25, 0.0, seed=1, cut_watch=watch), record=False)
        assert r.outcome == "perched", (watch, r.outcome)


def test_that_the_comparison_counts_the_trials_that_ran_out_of_time_apart():
    e = cut_watch.envelope(0.0, True, speeds=(2.0, 4.0), seeds=(1,))
    assert e.timed_out == 0
    assert e.perched_mps == (2.0,)
