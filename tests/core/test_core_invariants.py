"""Invariants of the C core over random sample streams (hypothesis), whatever the input.

Three kinds of stream: "flight" (finite values in flight ranges, ticks advancing by one),
"garbage" (one value in 20 an edge, NaN or infinity, ticks repeating or jumping, unknown
commands) and "maneuver" (random approach, hit, flip, swing and hold, each drawn within the bounds
that make the core take it, then a random flight tail). Random flight streams seldom reach the
flap and never the perch, so the maneuver streams are built to: every one of them must reach
flip, flap (in flip-and-flap) and perched, and the rules then also hold there and after.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim_harness.core.binding import Core, CoreParams, SAMPLE_DTYPE, to_si

SPECIAL = st.sampled_from([0.0, 16.0, -16.0, 2000.0, -2000.0, math.nan, math.inf, 1e30, -3000.0])


def _sample(garbage: bool):
    acc = st.floats(-10.0, 10.0, width=32)
    gyro = st.floats(-600.0, 600.0, width=32)
    att = st.floats(-90.0, 90.0, width=32)
    dtick = st.just(1)
    cmd = st.sampled_from([0] * 30 + [2])
    if garbage:
        acc, gyro = st.one_of(*([acc] * 19), SPECIAL), st.one_of(*([gyro] * 19), SPECIAL)
        att = st.one_of(*([att] * 19), st.floats(-400.0, 400.0, width=32), SPECIAL)
        dtick = st.sampled_from([1] * 30 + [0, 2])
        cmd = st.sampled_from([0] * 12 + [1, 1, 2, 7])
    return st.tuples(st.lists(acc, min_size=3, max_size=3), st.lists(gyro, min_size=3, max_size=3), att, att,
                     dtick, cmd)


def _stream(garbage: bool):
    return st.lists(_sample(garbage), min_size=20, max_size=300)


def _check(rows, strategy: str) -> np.ndarray:
    s = np.zeros(len(rows), dtype=SAMPLE_DTYPE)
    tick = 0
    for i, (acc, gyro, roll, pitch, dt, cmd) in enumerate(rows):
        tick = (tick + dt) % 2**32
        s[i] = (acc, gyro, roll, pitch, tick, 1 if i == 0 else cmd)  # start at once
    params = CoreParams(strategy=strategy, armDelay_s=0.0, impactAcc_g=0.5, perchBand_deg=90.0,
                        perchRate_dps=200.0, perchHold_s=0.02)
    raw = Core(params).run(s)
    out = to_si(raw)
    phase, mode, motor = out["phase"], out["mode"], raw["motorRatio"]
    off = (phase != 1) & (phase != 4)
    assert (mode[off] == 0).all() and (motor[off] == 0).all() and (raw["setpointThrust"][off] == 0).all()
    assert (mode[phase == 1] == 1).all() and (motor[phase == 1] == 0).all()
    flap = phase == 4
    assert (mode[flap] == 2).all()
    assert (motor[flap][:, 0] == 0).all() and (motor[flap][:, 3] == 0).all()
    for m in (1, 2):
        assert (motor[flap][:, m] == raw["flapThrust"][flap]).all()
    assert (raw["flapThrust"][~flap] == 0).all()
    assert ((out["abort_reason"] != 0) == (phase == 6)).all()
    assert not ((phase[1:] == 2) & (phase[:-1] == 2)).any(), "impact lasts one tick"
    after_impact = np.flatnonzero(phase == 2)
    if len(after_impact) and after_impact[0] + 1 < len(phase):
        assert phase[after_impact[0] + 1] in (3, 4, 5, 6)
    for terminal in (5, 6):
        hit = np.flatnonzero(phase == terminal)
        if len(hit):
            assert (phase[hit[0]:] == terminal).all(), "terminal until reset"
    if strategy == "flip":
        assert not flap.any(), "the flip strategy never restarts the motors"
    return phase


@pytest.mark.parametrize("strategy", ["flip", "flip-and-flap"])
@settings(max_examples=40, deadline=None)
@given(rows=_stream(garbage=False))
def test_that_flight_streams_keep_the_motor_rules_in_every_phase(strategy, rows):
    _check(rows, strategy)


@pytest.mark.parametrize("strategy", ["flip", "flip-and-flap"])
@settings(max_examples=40, deadline=None)
@given(rows=_stream(garbage=True))
def test_that_garbage_streams_keep_the_motor_rules_in_every_phase(strategy, rows):
    _check(rows, strategy)


def _jitter(i: int) -> float:
    # a few LSBs that change every tick, so no channel reads as stuck whatever hypothesis draws
    return 1e-3 * ((i * 7) % 5)


@st.composite
def _maneuver(draw, strategy: str):
    """(rows, phases it must reach): approach, a hit, (flip up,) swing down to a drawn final pitch, hold."""
    rows = []
    small = st.floats(-0.25, 0.25, width=32)  # approach acc.x: half of it, well inside the 0.5 g threshold
    p0 = draw(st.floats(-40.0, -10.0))  # the estimator's pitch on the approach [deg]
    for i in range(draw(st.integers(3, 30))):
        rows.append(([draw(small) * 0.5, draw(small), 1.2 + draw(small)], [draw(small) * 10, draw(small) * 10, 0.0],
                     0.0, p0, 1, 0))
    for _ in range(draw(st.integers(1, 3))):  # the hit: several g of deceleration along body x
        rows.append(([draw(st.floats(-15.0, -3.0)), 0.0, 1.0], [0.0, 0.0, 0.0], 0.0, p0, 1, 0))
    pitch = float(p0)
    if strategy == "flip-and-flap":  # theta falls (gyro.y > 0, nose down) faster than the arm rate
        g1 = draw(st.floats(60.0, 400.0))
        for _ in range(draw(st.integers(2, 10))):
            rows.append(([0.0, 0.0, 1.0], [0.0, g1, 0.0], 0.0, 0.0, 1, 0))
            pitch -= g1 / 100.0
    # then the swing: theta rises (gyro.y < 0) to a final pitch whose theta is within the band
    target = draw(st.floats(20.0, 160.0))
    n_swing = draw(st.integers(15, 40))
    g2 = -(target - pitch) * 100.0 / n_swing
    for _ in range(n_swing):
        rows.append(([0.0, 0.0, 1.0], [0.0, g2, 0.0], 0.0, 0.0, 1, 0))
    for _ in range(draw(st.integers(4, 20))):  # hanging still on the foot: about 1 g, slow
        rows.append(([draw(small) * 0.1, 0.0, 1.0 + draw(small) * 0.1], [0.0, draw(small) * 20, 0.0], 0.0, 0.0, 1, 0))
    rows += draw(st.lists(_sample(garbage=False), max_size=60))
    rows = [(list(np.add(a, _jitter(i))), list(np.add(g, _jitter(i))), r, p, d, c)
            for i, (a, g, r, p, d, c) in enumerate(rows)]
    want = {1, 2, 3, 5} | ({4} if strategy == "flip-and-flap" else set())
    return rows, want


@pytest.mark.parametrize("strategy", ["flip", "flip-and-flap"])
@settings(max_examples=40, deadline=None)
@given(data=st.data())
def test_that_maneuver_streams_reach_flip_flap_and_perched_and_keep_the_rules_there(strategy, data):
    rows, want = data.draw(_maneuver(strategy))
    phase = _check(rows, strategy)
    assert want <= set(phase.tolist()), sorted(set(phase.tolist()))
    assert phase[-1] == 5, "perched stays terminal through the random tail"
