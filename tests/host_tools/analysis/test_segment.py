"""Phase segmentation: from the logged phase, from phase events, and from the IMU alone."""

from __future__ import annotations

import numpy as np
import pytest

from host_tools import names
from host_tools.errors import UsageError
from host_tools.logs.flightlog import USD_PHASE_EVENT, Event, FlightLog
from host_tools.logs.logio import read_log
from host_tools.analysis.segment import Sig, segment, segment_imu
from logs_fixtures import fixture, synthetic_trial


def _phases(seg):
    return [s.phase for s in seg.segments]


def test_that_the_logged_phase_is_used_when_present():
    seg = segment(synthetic_trial())
    assert seg.method == "logged phase" and seg.outcome == "perched"
    assert _phases(seg) == ["idle", "approach", "impact", "flip", "flap", "perched"]
    assert seg.impact_t_s == pytest.approx(0.85)


def test_that_segments_are_contiguous_in_time():
    seg = segment(synthetic_trial())
    for a, b in zip(seg.segments, seg.segments[1:]):
        assert a.t_end_s == b.t_start_s


def test_that_a_logged_abort_gives_its_reason_beside_the_outcome_the_imu_shows():
    seg = segment(synthetic_trial("detached"))
    assert seg.outcome == "detached" and seg.abort_reason == "flap_timeout"


def test_that_every_outcome_a_log_gets_is_in_the_one_vocabulary():
    ev = lambda *ph: FlightLog((), {}, tuple(Event(0.1 * i, "phase", {"phase": p, **extra})  # noqa: E731
                                            for i, (p, extra) in enumerate(ph)), "fly")
    got = {
        segment(ev(("approach", {}), ("abort", {"abort": "approach_timeout"}))).outcome,
        segment(ev(("approach", {}), ("impact", {}), ("abort", {"abort": "flip_timeout"}))).outcome,
        segment(ev(("approach", {}), ("impact", {}), ("flip", {}))).outcome,
        segment(ev(("approach", {}), ("impact", {}), ("abort", {"abort": "sensor_stuck"}))).outcome,
        segment(synthetic_trial()).outcome, segment(synthetic_trial("detached", with_app=False)).outcome,
    }
    assert got == {"not_triggered", "timed_out", "aborted", "perched", "detached"}
    assert got - {names.ABORTED} <= set(names.OUTCOMES)


def test_that_a_simulated_trial_takes_the_simulations_outcome_and_keeps_the_apps_abort():
    log = synthetic_trial("detached")
    blocks = {b.name: {"t_s": b.t_s, **b.values} for b in log.blocks}
    sim = FlightLog.from_blocks(blocks, {"outcome": "over_rotated", "reason": "the body hit the wall"}, source="sim")
    seg = segment(sim)
    assert seg.outcome == "over_rotated" and seg.abort_reason == "flap_timeout"
    assert seg.note == "the body hit the wall"


def test_that_usd_phase_events_segment_a_log_without_the_phase_signal():
    t = np.arange(0, 2, 0.001)
    ev = [Event(0.2, USD_PHASE_EVENT, {"phase": names.PHASE_ID[p], "tick": 0})
          for p in ("approach",)] + [
        Event(0.5, USD_PHASE_EVENT, {"phase": names.PHASE_ID["impact"]}),
        Event(0.52, USD_PHASE_EVENT, {"phase": names.PHASE_ID["flip"]}),
        Event(0.8, USD_PHASE_EVENT, {"phase": names.PHASE_ID["flap"]}),
        Event(1.5, USD_PHASE_EVENT, {"phase": names.PHASE_ID["perched"]}),
    ]
    log = FlightLog.from_blocks({"imu": {"t_s": t, "acc.x": 0 * t}}, events=ev, source="usd")
    seg = segment(log)
    assert seg.method == "phase events" and seg.outcome == "perched"
    assert _phases(seg) == ["approach", "impact", "flip", "flap", "perched"]
    assert seg.segments[-1].t_end_s == pytest.approx(t[-1])


def test_that_recording_phase_events_by_name_work_too():
    ev = [Event(0.1, "phase", {"phase": "approach"}), Event(0.3, "phase", {"phase": "impact"}),
          Event(0.4, "phase", {"phase": "abort", "abort": "flip_timeout"})]
    seg = segment(FlightLog((), {}, tuple(ev), "fly"))
    assert seg.outcome == "timed_out" and seg.abort_reason == "flip_timeout"


def test_that_an_unknown_phase_in_an_event_is_a_usage_error():
    with pytest.raises(UsageError, match="unknown phase 'hover'"):
        segment(FlightLog((), {}, (Event(0.1, "phase", {"phase": "hover"}),), "fly"))


def test_that_an_out_of_range_logged_phase_is_a_usage_error():
    log = FlightLog.from_blocks({"app": {"t_s": [0.0, 0.01], Sig.PHASE: [1, 42]}})
    with pytest.raises(UsageError, match="out of range"):
        segment(log)


def test_that_the_imu_alone_finds_impact_flip_flap_and_perch():
    seg = segment(synthetic_trial(with_app=False))
    assert seg.method == "imu" and seg.outcome == "perched"
    assert _phases(seg) == ["approach", "impact", "flip", "flap", "perched"]
    assert abs(seg.impact_t_s - 0.85) <= 0.001  # within one sample at 1 kHz
    assert abs(seg.first("flap") - 1.12) < 0.03  # the pitch-rate turn at the peak


def test_that_the_impact_is_detected_within_one_tick_at_100_hz():
    seg = segment(synthetic_trial(with_app=False, rate_hz=100.0))
    assert abs(seg.impact_t_s - 0.85) <= 0.01


def test_that_free_fall_after_the_impact_is_a_detachment():
    seg = segment(synthetic_trial("detached", with_app=False))
    assert seg.outcome == "detached" and seg.segments[-1].phase == "detached"
    assert seg.segments[-1].t_start_s == pytest.approx(1.4, abs=0.002)


def test_that_a_crazyflie_standing_still_is_no_trial():
    seg = segment(read_log(fixture("log05")))
    assert seg.outcome == names.NO_TRIAL and not seg.is_trial and _phases(seg) == []
    assert "no deceleration along body x above 1.5 g" in seg.note


def test_that_an_ordinary_flight_ending_in_a_landing_is_no_trial():
    log = read_log(fixture("log30"))
    seg = segment_imu(log)
    assert seg.outcome == names.NO_TRIAL and _phases(seg) == [] and seg.impact_t_s is None
    # The landing hits along body z (a spike above 3 g in the norm at 66.99 s), not along x as a wall does.
    t, ax = log.signal("acc.x")
    norm = np.sqrt(ax**2 + log.signal("acc.y")[1] ** 2 + log.signal("acc.z")[1] ** 2)
    assert t[int(np.argmax(norm))] - log.time_span_s()[0] == pytest.approx(66.99, abs=0.01) and norm.max() > 3.0
    largest = float(seg.note.split("the largest: ")[1].split(" g")[0])
    assert "no deceleration along body x above 1.5 g" in seg.note and largest < 0.5


def test_that_a_spike_without_a_held_approach_is_no_trial():
    log = synthetic_trial(with_app=False)
    blocks = {b.name: {"t_s": b.t_s, **b.values} for b in log.blocks}
    t = blocks["imu"]["t_s"]
    blocks["imu"]["gyro.y"] = np.where((t > 0.6) & (t < 0.84), 150.0, blocks["imu"]["gyro.y"])  # still rotating
    seg = segment(FlightLog.from_blocks(blocks))
    assert seg.outcome == names.NO_TRIAL and "held approach pitch" in seg.note


def test_that_the_imu_alone_segments_a_cfclient_log_of_acc_and_gyro_y_only():
    full = synthetic_trial(with_app=False)
    t = full.signal("acc.x")[0]
    log = FlightLog.from_blocks({"b": {"t_s": t, **{n: full.signal(n)[1] for n in ("acc.x", "acc.y", "acc.z", "gyro.y")}}},
                                source="cfclient")
    seg = segment(log)
    assert seg.outcome == "perched" and _phases(seg) == ["approach", "impact", "flip", "flap", "perched"]


def test_that_imu_segmentation_names_a_missing_signal():
    with pytest.raises(UsageError, match="no signal 'acc.x'"):
        segment(FlightLog.from_blocks({"b": {"t_s": [0.0], "pm.vbat": [4.0]}}))
    with pytest.raises(UsageError, match="no signal 'gyro.y'.*needs acc.x, acc.y, acc.z, gyro.y"):
        segment(FlightLog.from_blocks({"b": {"t_s": [0.0], "acc.x": [0.0], "acc.y": [0.0], "acc.z": [1.0]}}))


def test_that_a_phase_log_that_skipped_the_short_impact_phase_still_has_an_impact():
    log = synthetic_trial(rate_hz=100.0)  # app phase at 10 Hz here: the 20 ms impact is never sampled
    seg = segment(log)
    assert "impact" not in _phases(seg)
    assert seg.impact_t_s == seg.first("flip") and seg.outcome == "perched"


def test_that_a_usd_log_with_the_firmware_phase_event_segments_end_to_end():
    from host_tools.logs.usdlog import decode_usd, encode_usd

    # EVENTTRIGGER(flipflapPhase, uint8, phase, uint32, tick) as the firmware app declares it
    types = ((2, "estAcceleration", (("acc.x", "f"), ("acc.y", "f"), ("acc.z", "f"))),
             (5, USD_PHASE_EVENT, (("phase", "B"), ("tick", "I"))))
    recs = [(2, 1000 * i, (0.0, 0.0, 1.0)) for i in range(3000)]
    for t_ms, ph in ((200, "approach"), (1000, "impact"), (1010, "flip"), (1300, "flap"), (2100, "perched")):
        recs.append((5, 1000 * t_ms + 1, (names.PHASE_ID[ph], t_ms // 10)))
    recs.sort(key=lambda r: r[1])
    log = decode_usd(encode_usd(types, recs), "flight.bin")
    seg = segment(log)
    assert seg.method == "phase events" and seg.outcome == "perched"
    assert seg.impact_t_s == pytest.approx(1.000001)
    assert log.events[1].fields == {"phase": names.PHASE_ID["impact"], "tick": 100}


def test_that_free_fall_after_a_logged_flap_that_never_ends_is_a_detachment():
    log = synthetic_trial("detached")
    t, ph = log.signal(Sig.PHASE)
    ph = np.where(ph == names.PHASE_ID["abort"], names.PHASE_ID["flap"], ph)  # the app never noticed
    blocks = {b.name: {"t_s": b.t_s, **b.values} for b in log.blocks}
    blocks["app"][Sig.PHASE] = ph
    seg = segment(FlightLog.from_blocks(blocks))
    assert seg.outcome == "detached" and seg.method == "logged phase + imu free fall"
    assert seg.segments[-1].phase == "detached" and seg.segments[-1].t_start_s == pytest.approx(1.4, abs=0.002)
    assert seg.segments[-2].phase == "flap" and seg.segments[-2].t_end_s == seg.segments[-1].t_start_s


def test_that_a_nose_down_flip_is_segmented_like_a_nose_up_one():
    seg = segment(synthetic_trial(with_app=False, flip_sign=-1.0))
    assert _phases(seg) == ["approach", "impact", "flip", "flap", "perched"]
    assert abs(seg.first("flap") - 1.12) < 0.03


def test_that_a_flip_that_never_reverses_lasts_until_the_vehicle_is_still():
    t = np.arange(0.0, 2.0, 0.001)
    pitch = np.where(t < 0.5, -30.0, np.minimum(-30.0 + (t - 0.5) * 400.0, 90.0))  # 400 deg/s up to 90 deg
    acc_x = np.zeros_like(t)
    acc_x[(t >= 0.49) & (t < 0.5)] = -8.0  # the wall stops the vehicle along body x
    log = FlightLog.from_blocks({"imu": {"t_s": t, "acc.x": acc_x, "acc.y": 0 * t, "acc.z": 1.0 + 0 * t,
                                         "gyro.x": 0 * t, "gyro.y": -np.gradient(pitch, t), "gyro.z": 0 * t}})
    seg = segment(log)
    assert _phases(seg) == ["approach", "impact", "flip", "perched"]
    assert seg.segments[2].t_end_s == pytest.approx(0.8, abs=0.02)  # 90 deg reached at 0.8 s


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -1.0])
def test_that_a_non_finite_or_negative_logged_phase_is_one_usage_error_without_numpy_warnings(bad, recwarn):
    log = FlightLog.from_blocks({"app": {"t_s": [0.0, 0.01, 0.02], Sig.PHASE: [1, bad, 3]}})
    with pytest.raises(UsageError, match=r"flipflap.phase = .* at t = 0.010 s: out of range 0..6"):
        segment(log)
    assert not [w for w in recwarn if issubclass(w.category, RuntimeWarning)]


@pytest.mark.parametrize("bad", [float("nan"), [1], None])
def test_that_a_phase_event_holding_no_phase_number_is_a_usage_error(bad):
    with pytest.raises(UsageError, match="event at t = 0.100 s: phase"):
        segment(FlightLog((), {}, (Event(0.1, "phase", {"phase": bad}),), "fly"))


def test_that_a_nan_abort_reason_is_named_not_a_crash():
    log = FlightLog.from_blocks({"app": {"t_s": [0.0, 0.01], Sig.PHASE: [1, 6], Sig.ABORT: [0, float("nan")]}})
    assert segment(log).abort_reason == "reason nan"
