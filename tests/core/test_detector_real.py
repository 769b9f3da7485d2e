"""The detector on the real uSD flight logs (FLIPFLAP_FIXTURES, default ../shared/usdlog-fixtures):
armed over the whole log, restarted after each ending, as `flipflap replay` runs it. A flight
that never hits a wall must keep the threshold at least 3x above its largest deceleration.

Measured with the default 0.6 g: log00 (Lighthouse flight) 0.146 g, 4.1x; log05 (standing)
0.004 g, 153x; log30 (67.5 s flight, up to its landing) 0.032 g, 18.6x. The cut watch on every
1 kHz sample: 0.146 g (4.1x), 0.0044 g (137x), 0.044 g (13.7x).
"""

from __future__ import annotations

import pytest

from host_tools.logs.logio import read_log
from logs_fixtures import fixture
from sim_harness.core.replay import replay_log

LOG30_LANDING_S = 66.9  # PROVENANCE.md: the ~9 g landing spike at about 66.99 s, a vertical hit on the floor


def _log(name: str):
    return read_log(fixture(name))


@pytest.mark.parametrize("name, until_s", [("log00", None), ("log05", None), ("log30", LOG30_LANDING_S)])
def test_that_no_real_flight_triggers_and_each_keeps_a_3x_margin(name, until_s):
    r = replay_log(_log(name), until_s=until_s, source=name)
    assert r.detections_s == ()
    assert r.margin >= 3.0, (r.peak_statistic_g, r.peak_t_s)
    assert all(reason == "approach_timeout" for _, reason in r.aborts), r.aborts  # no sensor fault
    assert r.armed_s > 0.95 * (r.ticks / 101.0)


@pytest.mark.parametrize("name, until_s", [("log00", None), ("log05", None), ("log30", LOG30_LANDING_S)])
def test_that_the_cut_watch_on_every_sample_never_cuts_a_real_flight_and_keeps_a_3x_margin(name, until_s):
    r = replay_log(_log(name), until_s=until_s, source=name)
    assert r.watch_detections_s == ()
    assert r.watch_margin >= 3.0, (r.watch_peak_statistic_g, r.watch_peak_t_s)
    # every 1 kHz sample is at least what the 100 Hz core saw on its own samples
    assert r.watch_peak_statistic_g >= r.peak_statistic_g - 1e-6


def test_that_log30s_largest_deceleration_is_its_landing_on_the_floor():
    log = _log("log30")
    whole = replay_log(log, source="log30")
    t0 = log.signal("acc.x")[0][0]
    # the vertical landing is the only part of log30 closer to the threshold than 3x
    assert whole.peak_t_s - t0 > LOG30_LANDING_S
    assert whole.peak_statistic_g > 3 * replay_log(log, until_s=LOG30_LANDING_S).peak_statistic_g


def test_that_a_bmi088_replay_judges_with_its_own_threshold_and_clip_levels():
    r = replay_log(_log("log05"), source="log05", sensor="bmi088")
    assert r.threshold_g == 0.9 and r.detections_s == () and r.watch_detections_s == ()
    assert r.watch_margin >= 3.0
