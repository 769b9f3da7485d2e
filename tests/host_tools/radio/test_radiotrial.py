"""host_tools.radio.trial: whole trials against the fake Crazyflie, through stock cflib."""

from __future__ import annotations

import os
import signal

import numpy as np
import pytest
from conftest import TEST_TIMEOUTS, TRIAL_PARAMS, csv_rows, ctrl_c_raises, originals_back, request

from host_tools import names
from host_tools.errors import UsageError
from host_tools.radio.logblocks import TICK_MODULUS_MS
from host_tools.logs.logio import read_log
from host_tools.radio.link import LinkError, RadioLink
from host_tools.radio.trial import Trial, TrialRequest, run_trial


def test_that_a_param_the_app_puts_back_is_an_error_and_everything_is_restored(make_fake, tmp_path) -> None:
    fake = make_fake(refuse={"flipflap.pitch": (0, 20)})
    with pytest.raises(UsageError, match=r"flipflap\.pitch: wrote 25, the vehicle holds 30"):
        run_trial(request(fake), tmp_path / "rec")
    assert ("param_write", "flipflap.go", 1) not in fake.actions_copy()
    originals_back(fake)


def test_that_a_missing_app_is_one_usage_error_naming_the_group(make_fake, tmp_path) -> None:
    fake = make_fake(app=False)
    with pytest.raises(UsageError, match="no 'flipflap' param group"):
        run_trial(request(fake), tmp_path / "rec")
    assert not [a for a in fake.actions_copy() if a[0] == "param_write"]


def test_that_a_trial_streams_every_packet_into_a_recording_read_log_reads(make_fake, tmp_path) -> None:
    fake = make_fake()
    out = run_trial(request(fake), tmp_path / "rec")
    assert out.result == "perched"
    assert out.phases == ("approach", "impact", "flip", "flap", "perched")
    assert out.impact_t_s == pytest.approx(0.30, abs=0.05)
    assert out.duration_s == pytest.approx(1.0, abs=0.1)
    assert out.rows == fake.log_packets_sent == csv_rows(tmp_path / "rec")

    log = read_log(tmp_path / "rec")
    assert log.source == "fly"
    expected = {v.name for v in names.APP_LOGS} | {"acc.x", "gyro.y", "stateEstimate.pitch", "motor.m4"}
    assert expected <= set(log.names)
    t, phase = log.signal("flipflap.phase")
    assert np.all(np.diff(t) > 0)
    assert 0.008 < np.median(np.diff(t)) < 0.012  # 100 Hz
    assert phase[-1] == names.PHASE_ID["perched"]
    assert [e.fields["phase"] for e in log.events if e.name == "phase"] == list(out.phases)
    assert log.meta["outcome"]["result"] == "perched"
    assert float(log.meta["params"]["flipflap.kd"]) == pytest.approx(1.2, rel=1e-6)
    assert log.meta["original"]["flipflap.kd"] == "1.5"


def test_that_every_changed_param_is_restored_after_the_trial(make_fake, tmp_path) -> None:
    fake = make_fake()
    out = run_trial(request(fake, **{"flipflap.impactAcc": 4.5}), tmp_path / "rec")
    writes = [a for a in fake.actions_copy() if a[0] == "param_write"]
    assert ("param_write", "flipflap.impactAcc", 4.5) in writes
    assert set(out.restored) == set(TRIAL_PARAMS) | {"flipflap.impactAcc"}
    assert out.not_restored == ()
    originals_back(fake)


def test_that_an_abort_ends_the_trial_with_its_reason(make_fake, tmp_path) -> None:
    fake = make_fake(abort_in="flip", abort_reason="flip_timeout")
    out = run_trial(request(fake), tmp_path / "rec")
    assert (out.result, out.phase, out.abort_reason) == ("abort", "abort", "flip_timeout")
    assert "flap" not in out.phases
    originals_back(fake)


def test_that_the_app_refusing_its_params_is_reported_as_refused(make_fake, tmp_path) -> None:
    fake = make_fake(abort_in="approach", abort_reason="input")
    out = run_trial(request(fake), tmp_path / "rec")
    assert out.result == "refused"


def test_that_the_host_timeout_stops_the_maneuver(make_fake, tmp_path) -> None:
    fake = make_fake(never_finish=True)
    out = run_trial(request(fake, timeout_s=1.5), tmp_path / "rec")
    assert out.result == "timeout"
    assert (out.phase, out.abort_reason) == ("abort", "stop")  # the stop is repeated until the end shows
    assert "flap" in out.phases
    writes = [a for a in fake.actions_copy() if a[0] == "param_write" and a[1] == "flipflap.go"]
    assert writes == [("param_write", "flipflap.go", 1), ("param_write", "flipflap.go", 0)]
    assert (fake.phase, fake.abort_reason) == ("abort", "stop")
    originals_back(fake)


def test_that_a_perch_left_from_an_earlier_trial_is_not_taken_for_this_one(make_fake, tmp_path) -> None:
    fake = make_fake(start_phase="perched", ignore_go=True)
    out = run_trial(request(fake, timeout_s=0.5), tmp_path / "rec")
    assert out.result == "timeout"
    assert out.phases == ()


def test_that_the_default_host_timeout_comes_from_the_vehicles_params(make_fake, tmp_path) -> None:
    fake = make_fake()
    link = RadioLink.connect(fake.uri, TEST_TIMEOUTS.connect_s)
    try:
        req = TrialRequest(uri=fake.uri, params=TRIAL_PARAMS, timeout_s=None, timeouts=TEST_TIMEOUTS)
        # the fake's duration 1.0 + flipTimeout 0.5 + flapTimeout 1.5 + perchHold 0.2, plus 2 s
        assert Trial(link, req, tmp_path / "rec").host_timeout_s() == pytest.approx(5.2)
    finally:
        link.close()


def test_that_the_tumble_check_is_left_to_the_app(make_fake, tmp_path) -> None:
    fake = make_fake()
    run_trial(request(fake), tmp_path / "rec")
    assert not [a for a in fake.actions_copy() if a[0] == "param_write" and a[1] == names.TUMBLE_CHECK_PARAM]
    assert read_log(tmp_path / "rec").meta["params"][names.TUMBLE_CHECK_PARAM] == "1"


def test_that_a_refused_start_is_one_usage_error_with_the_apps_reason(make_fake, tmp_path) -> None:
    fake = make_fake(refuse_start="the supervisor does not allow flight")
    with pytest.raises(UsageError, match="the app refused to start: the supervisor does not allow flight"):
        run_trial(request(fake), tmp_path / "rec")
    events = read_log(tmp_path / "rec").events
    assert any(e.name == "console" and "start refused" in e.fields["text"] for e in events)
    originals_back(fake)


def test_that_a_lost_link_keeps_every_received_row_and_says_what_was_not_restored(make_fake, tmp_path) -> None:
    fake = make_fake(silent_after_go_s=0.45)
    with pytest.raises(LinkError, match="link lost") as err:
        run_trial(request(fake), tmp_path / "rec")
    got = err.value.trial_outcome
    assert got.result == "link_lost"
    assert got.rows == fake.log_packets_sent == csv_rows(tmp_path / "rec")
    assert set(got.not_restored) == set(TRIAL_PARAMS)
    log = read_log(tmp_path / "rec")
    t, _ = log.signal("acc.x")
    assert t[-1] - t[0] > 0.4
    assert log.meta["outcome"]["result"] == "link_lost"


def test_that_ctrl_c_sends_go_0_and_a_stop_setpoint_before_anything_else(make_fake, tmp_path) -> None:
    def interrupt(phase: str) -> None:
        if phase == "flip":
            fake.mark("sigint")
            os.kill(os.getpid(), signal.SIGINT)

    with ctrl_c_raises(), pytest.raises(KeyboardInterrupt) as err:
        fake = make_fake(on_phase=interrupt, never_finish=True)
        run_trial(request(fake), tmp_path / "rec")
    actions = [a for a in fake.actions_copy() if a[0] != "setpoint"]
    after = actions[actions.index(("mark", "sigint")) + 1:]
    assert after[:2] == [("param_write", "flipflap.go", 0), ("stop_setpoint",)]
    assert err.value.trial_outcome.result == "interrupted"
    assert err.value.trial_outcome.phase in ("impact", "flip", "abort")  # the flip row may still be in flight
    originals_back(fake)


def test_that_uint32_motors_and_the_tick_wrap_still_give_monotonic_complete_rows(make_fake, tmp_path) -> None:
    # Firmware releases differ in motor.m* types; the split follows the vehicle's TOC.
    fake = make_fake(boot_ms=TICK_MODULUS_MS - 700, motor_ctype="UINT32")
    out = run_trial(request(fake), tmp_path / "rec")
    assert out.result == "perched"
    assert len(list((tmp_path / "rec").glob("*.csv"))) == 4
    log = read_log(tmp_path / "rec")
    t, _ = log.signal("gyro.y")
    assert np.all(np.diff(t) > 0)
    assert t[0] < TICK_MODULUS_MS / 1000.0 < t[-1]
    assert out.duration_s == pytest.approx(1.0, abs=0.1)
