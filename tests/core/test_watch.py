"""The cut watch (ffCoreWatch): the detector on every 1 kHz sample between the 100 Hz steps, cutting
the motors on the sample that crosses the threshold; the step confirms it and reports the max-held
statistic."""

from __future__ import annotations

import numpy as np
import pytest

from core_drive import APPROACH, HIT, HOVER, Drive
from imu_contacts import contact, firmware_gyro_still
from sim_harness.core.binding import Core, CoreParams, ffi, lib, make_samples, to_si
from sim_harness.core.reference import CoreRef


def _approaching(core=None, **params) -> Drive:
    d = Drive(core, **params)
    d.approach(n=5)
    return d


def _mean_g(d: Drive) -> float:
    """The detector's reference: the running mean of acc.x [g]."""
    return d.core.c.state.accMeanXQ16 / 65536


def test_that_the_watch_cuts_on_the_very_sample_that_crosses_the_threshold_and_the_step_confirms_it():
    d = _approaching()
    mean = _mean_g(d)
    assert not d.core.watch(APPROACH, (0.0, 0.0, 0.0), 0.0, -30.0)
    assert d.core.watch(HIT, (0.0, 0.0, 0.0), 0.0, -30.0)  # cut within the millisecond
    assert d.core.watch(APPROACH, (0.0, 0.0, 0.0), 0.0, -30.0)  # stays cut until the step
    out = d.step(APPROACH, pitch=-30.0)  # the step's own sample shows nothing: the watch's peak counts
    assert (out.phase, out.mode, out.impact_tick) == ("impact", "off", d.tick)
    assert out.detect_g == pytest.approx(mean + 6.0, abs=1e-4)
    assert not d.core.watch(HIT, (0.0, 0.0, 0.0), 0.0, -30.0)  # after the approach the step's output governs


def test_that_a_watched_clip_is_the_impact_even_when_the_step_misses_it():
    d = _approaching(impactAcc_g=16.0)
    assert d.core.watch((0.0, 0.0, 15.9995), (0.0, 0.0, 0.0), 0.0, -30.0)  # a saturated MPU-9250
    assert d.step(APPROACH, pitch=-30.0).phase == "impact"


def test_that_the_step_reports_the_largest_watched_statistic_and_forgets_it_at_the_next_tick():
    d = _approaching()
    mean = _mean_g(d)
    for ax in (-0.25, -0.45, -0.3):
        assert not d.core.watch((ax, 0.0, 1.2), (0.0, 0.0, 0.0), 0.0, -30.0)
    out = d.step(APPROACH, pitch=-30.0)
    assert out.phase == "approach" and out.detect_g == pytest.approx(mean + 0.45, abs=1e-4)
    assert d.step(APPROACH, pitch=-30.0).detect_g < 0.05  # the step's own sample again


def test_that_the_watch_does_nothing_in_idle_and_skips_invalid_samples():
    core = Core()
    assert not core.watch(HIT, (0.0, 0.0, 0.0))
    d = _approaching()
    assert not d.core.watch((float("nan"), 0.0, 1.0), (0.0, 0.0, 0.0), 0.0, -30.0)
    assert d.step(APPROACH, pitch=-30.0).phase == "approach"


def test_that_an_unusable_or_missing_core_answers_cut():
    core = ffi.new("ffCore_t *")  # never initialised
    inp = ffi.new("ffInput_t *")
    assert lib.ffCoreWatch(core, inp) and lib.ffCoreWatch(ffi.NULL, inp)
    assert lib.ffCoreWatch(Core().c, ffi.NULL)


def test_that_the_float_reference_watches_alike():
    rng = np.random.default_rng(3)
    c, r = Drive(), Drive(CoreRef(CoreParams()))
    for d in (c, r):
        d.approach(n=5)
    for k in range(300):
        for _ in range(9):
            a = (-0.05 - abs(rng.normal(0.0, 0.25)), 0.0, 1.2)
            assert c.core.watch(a, (0.0, 0.0, 0.0), 0.0, -30.0) == r.core.watch(a, (0.0, 0.0, 0.0), 0.0, -30.0)
        oc, orf = c.step(APPROACH, pitch=-30.0), r.step(APPROACH, pitch=-30.0)
        assert oc.phase == orf.phase and oc.detect_g == pytest.approx(orf.detect_g, abs=2e-4)
        if oc.phase != "approach":
            break
    assert oc.phase == "impact", "the noise must reach the threshold once"


def _watched(acc_1khz: np.ndarray, pitch_deg: float = 30.0, params: CoreParams | None = None):
    n = len(acc_1khz) - len(acc_1khz) % 10
    acc = acc_1khz[:n]
    cmd = np.zeros(n, dtype=np.uint8)
    cmd[9] = 1  # START on the first step
    tick = np.repeat(np.arange(1, n // 10 + 1, dtype=np.uint32), 10)
    s = make_samples(acc, firmware_gyro_still(n, decim=1), np.zeros(n), np.full(n, -pitch_deg), tick=tick, cmd=cmd)
    out, cut = Core(params or CoreParams(approachDuration_s=20.0)).run_watched(s)
    return to_si(out), cut


@pytest.mark.parametrize("v0_mps", [0.5, 2.0, 4.0])
@pytest.mark.parametrize("contact_s", [0.003, 0.02])
def test_that_with_the_watch_the_cut_comes_on_the_first_sample_above_the_threshold(v0_mps, contact_s):
    for k, offset_ms in enumerate(np.arange(0.0, 10.0, 2.5)):
        acc, first = contact(v0_mps, contact_s, float(offset_ms), seed=k, decim=1)
        out, cut = _watched(acc)
        c = np.flatnonzero(cut)
        assert len(c) and c[0] >= first, "no cut before the contact"
        mean_x = acc[first - 400:first, 0].mean()  # the running mean's level before the contact
        above = np.flatnonzero(mean_x - acc[first:, 0] > CoreParams().impactAcc_g + 0.01) + first
        assert c[0] <= above[0], "cut no later than the first sample clearly above the threshold"
        step = np.flatnonzero(out["phase"] == 2)
        assert len(step) == 1 and step[0] == c[0] // 10, "the next step confirms it"
