"""A flight logged the cfclient way (two 100 Hz CSV blocks, no flipflap.* signals) is segmented like
the simulation that produced it, across the envelope; the real logs, which hold no maneuver, give no trial."""

from __future__ import annotations

import pytest

from cfclient_way import POWER_ON_MS, write_cfclient_session
from host_tools import names
from host_tools.analysis.segment import segment, segment_imu
from host_tools.logs.logio import read_log
from logs_fixtures import fixture
from sim_harness.trial.config import TrialConfig
from sim_harness.trial.run import run_trial

ENVELOPE = [(s, v0, wall) for s in names.STRATEGIES for v0 in (0.5, 1.0, 1.5, 2.0, 2.5) for wall in (-30.0, 0.0, 30.0)]
#: The issue's bound: the flight's phases within 30 ms of the simulation's.
TOLERANCE_S = 0.030
#: What the IMU and motors show; the app's own verdict (abort) and the end states are not compared.
MANEUVER = ("approach", "impact", "flip", "flap")


def _sim_and_cfclient(strategy: str, v0: float, wall: float, folder):
    res = run_trial(TrialConfig(strategy=strategy, v0_mps=v0, wall_alpha_deg=wall), record=True)
    imu, state = write_cfclient_session(res.log, folder)
    return segment(res.log), segment(read_log([imu, state])), res.outcome


def _starts(seg, shift_s: float = 0.0) -> dict[str, float]:
    return {p: seg.first(p) - shift_s for p in MANEUVER if seg.first(p) is not None}


@pytest.mark.parametrize("strategy, v0, wall", ENVELOPE)
def test_that_a_trial_logged_the_cfclient_way_has_the_simulations_impact_within_30_ms(strategy, v0, wall, tmp_path):
    sim, flight, _ = _sim_and_cfclient(strategy, v0, wall, tmp_path)
    assert flight.is_trial and flight.method == "imu", flight.note
    assert abs(flight.impact_t_s - POWER_ON_MS / 1000 - sim.impact_t_s) <= TOLERANCE_S


@pytest.mark.parametrize("strategy, v0, wall", ENVELOPE)
def test_that_a_trial_logged_the_cfclient_way_has_the_simulations_phases_until_the_app_aborts(strategy, v0, wall, tmp_path):
    sim, flight, outcome = _sim_and_cfclient(strategy, v0, wall, tmp_path)
    want = _starts(sim)
    got = _starts(flight, POWER_ON_MS / 1000)
    if "abort" in [s.phase for s in sim.segments]:
        # The app gave up (a timeout); what the motors do next is not a flap the log can tell apart.
        want = {p: t for p, t in want.items() if p != "flap"}
        got = {p: t for p, t in got.items() if p != "flap"}
    assert list(got) == list(want)
    for p in want:
        # both on the 10 ms sample grid, summed in floats: 3 samples apart is within 30 ms
        assert round(abs(got[p] - want[p]), 6) <= TOLERANCE_S, p
    if outcome == "perched":
        assert flight.outcome == "perched"


def test_that_the_models_2_mps_flip_and_flap_is_a_trial_from_imu_alone(tmp_path):
    res = run_trial(TrialConfig(strategy="flip-and-flap", v0_mps=2.0), record=True)
    imu, _ = write_cfclient_session(res.log, tmp_path)
    seg = segment(read_log(imu))  # no pitch estimate, no motors: the flap from the rate's reversal
    assert seg.outcome == "perched" and [s.phase for s in seg.segments][:3] == ["approach", "impact", "flip"]


@pytest.mark.parametrize("name", ["log00", "log05", "log30"])
def test_that_no_real_log_holds_a_false_trial(name):
    seg = segment_imu(read_log(fixture(name)))
    assert seg.outcome == names.NO_TRIAL, seg.segments


def test_that_the_flap_is_found_above_an_idle_floor_of_motors_that_never_stop(tmp_path):
    # A Crazyflie 2.1 Brushless idles its motors "off" (capMinThrust): every command sits above 0.
    from host_tools.logs.flightlog import FlightLog

    res = run_trial(TrialConfig(strategy="flip-and-flap", v0_mps=1.0), record=True)
    imu, state = write_cfclient_session(res.log, tmp_path)
    log = read_log([imu, state])
    blocks = {b.name: {"t_s": b.t_s, **b.values} for b in log.blocks}
    for m in ("motor.m1", "motor.m2", "motor.m3", "motor.m4"):
        blocks["state"][m] = blocks["state"][m] + 3000.0
    idle = segment(FlightLog.from_blocks(blocks, source="cfclient"))
    assert abs(idle.first("flap") - segment(log).first("flap")) <= 0.010


#: The log's perch starts where the rear pair's command reaches its floor; the app declares perched
#: a few ticks later, when its settled check (rate, band, 1 g) has held perchHold (0.3 s by default).
PERCH_EARLY_S = 0.050


#: On the 30 deg overhang the model's trials end in the app's timeout or abort, which the log cannot
#: show (the phases test covers them up to there); on the others every trial ends perched or detached.
ENDED = [(s, v0, wall) for s, v0, wall in ENVELOPE if wall != 30.0]


@pytest.mark.parametrize("strategy, v0, wall", ENDED)
def test_that_the_end_phase_starts_where_the_simulations_does(strategy, v0, wall, tmp_path):
    sim, flight, _ = _sim_and_cfclient(strategy, v0, wall, tmp_path)
    end_f, end_s = flight.segments[-1], sim.segments[-1]
    assert end_f.phase == end_s.phase and end_s.phase in ("perched", "detached")
    error = end_f.t_start_s - POWER_ON_MS / 1000 - end_s.t_start_s
    early = PERCH_EARLY_S if end_s.phase == "perched" else TOLERANCE_S
    assert -early - 1e-9 <= error <= TOLERANCE_S, error


def test_that_the_2_mps_flip_from_imu_alone_reaches_the_apex_docs_logs_quotes(tmp_path):
    # The figure docs/logs.md quotes: analyze's "flip apex pitch" of the acc + gyro.y log.
    from host_tools.analysis.metrics import trial_metrics

    res = run_trial(TrialConfig(strategy="flip-and-flap", v0_mps=2.0), record=True)
    imu, _ = write_cfclient_session(res.log, tmp_path)
    m = trial_metrics(read_log(imu))
    assert round(m.peak_flip_angle_deg, 1) == -9.3 and "the change since the impact" in m.peak_flip_angle_source
