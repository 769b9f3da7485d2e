"""The radio client tells what happened: params left changed, a late Ctrl-C, refused log blocks,
reordered rows and the restore's order, each against the fake Crazyflie."""

from __future__ import annotations

import re

import errno
import json
import os
import signal

import numpy as np
import pytest
from conftest import TRIAL_PARAMS, ctrl_c_raises, originals_back, request

from host_tools.cli.commands import main
from host_tools.errors import UsageError
from host_tools.logs.logio import read_log
from host_tools.radio.logblocks import TICK_MODULUS_MS
from host_tools.radio.link import LinkError
from host_tools.radio.trial import LogBlockError, Trial, _BlockCount, run_trial
from test_cmd_fly import fly_args


def test_that_a_restore_write_the_vehicle_puts_back_is_exit_1_naming_the_param_and_its_value(
        make_fake, tmp_path, capsys) -> None:
    fake = make_fake(refuse_after_end=("flipflap.kd",))
    assert main(fly_args(fake.uri, tmp_path / "rec")) == 1
    captured = capsys.readouterr()
    assert captured.out.startswith("perched:")
    assert "params left changed on the vehicle: flipflap.kd = 1.2 (was 1.5)" in captured.err
    meta = json.loads((tmp_path / "rec" / "flipflap.json").read_text())["meta"]["outcome"]
    assert meta["not_restored"] == ["flipflap.kd"] and meta["left_changed"]["flipflap.kd"]["holds"] == "1.2"
    assert fake.params["flipflap.kd"] == pytest.approx(1.2)  # what the client says is what the vehicle holds


def test_that_a_restore_keeps_every_intermediate_set_valid_when_each_write_is_judged_alone(
        make_fake, tmp_path) -> None:
    # From (armDelay 1.5, duration 2.0) to (0.4, 0.5) and back: written in the requested order, the
    # restore's first write (armDelay 1.5 beside duration 0.5) is a set the app refuses.
    fake = make_fake(check_every_write=True, initial={"flipflap.armDelay": 1.5, "flipflap.duration": 2.0})
    params = {"flipflap.strategy": 1.0, "flipflap.armDelay": 0.4, "flipflap.duration": 0.5,
              "flipflap.pitch": 25.0, "flipflap.thrust": 0.43, "flipflap.kd": 1.2}
    req = request(fake)
    req = type(req)(**{**req.__dict__, "params": params})
    out = run_trial(req, tmp_path / "rec")
    assert out.result == "perched" and out.not_restored == ()
    writes = [a for a in fake.actions_copy() if a[0] == "param_write" and a[1] != "flipflap.go"]
    state = dict(fake.initial_params)
    for _, name, value in writes:
        state[name] = value
        assert state["flipflap.armDelay"] < state["flipflap.duration"], writes
    assert not [a for a in fake.actions_copy() if a[0] == "console" and "refused" in a[1]]
    originals_back(fake)


def test_that_a_second_ctrl_c_during_the_cleanup_still_writes_the_outcome(make_fake, tmp_path, monkeypatch) -> None:
    def interrupt(phase: str) -> None:
        if phase == "flip":
            os.kill(os.getpid(), signal.SIGINT)

    restore = Trial.restore

    def restore_interrupted(self):  # type: ignore[no-untyped-def]
        os.kill(os.getpid(), signal.SIGINT)  # the user presses Ctrl-C again while params go back
        return restore(self)

    monkeypatch.setattr(Trial, "restore", restore_interrupted)
    with ctrl_c_raises(), pytest.raises(KeyboardInterrupt) as err:
        fake = make_fake(on_phase=interrupt, never_finish=True)
        run_trial(request(fake), tmp_path / "rec")
    assert err.value.trial_outcome.result == "interrupted"
    meta = json.loads((tmp_path / "rec" / "flipflap.json").read_text())["meta"]
    assert meta["outcome"]["result"] == "interrupted" and meta["interrupted_during_cleanup"] is True
    originals_back(fake)


def test_that_a_ctrl_c_during_the_cleanup_of_a_perch_keeps_the_perch_and_exits_130(
        make_fake, tmp_path, monkeypatch, capsys) -> None:
    restore = Trial.restore

    def restore_interrupted(self):  # type: ignore[no-untyped-def]
        os.kill(os.getpid(), signal.SIGINT)
        return restore(self)

    monkeypatch.setattr(Trial, "restore", restore_interrupted)
    with ctrl_c_raises():
        fake = make_fake()
        assert main(fly_args(fake.uri, tmp_path / "rec")) == 130
    assert "perched" in capsys.readouterr().err
    meta = json.loads((tmp_path / "rec" / "flipflap.json").read_text())["meta"]
    assert meta["outcome"]["result"] == "perched" and meta["outcome"]["not_restored"] == []


def test_that_a_refused_log_block_is_reported_as_such_not_as_a_lost_link(make_fake, tmp_path, capsys) -> None:
    fake = make_fake(log_create_error=errno.ENOMEM)
    with pytest.raises(LogBlockError, match=r"the vehicle refused log block log0: .*memory") as err:
        run_trial(request(fake), tmp_path / "rec")
    assert err.value.trial_outcome.result == "log_error"
    assert set(err.value.trial_outcome.restored) == set(TRIAL_PARAMS)
    assert main(fly_args(make_fake(log_create_error=errno.ENOMEM).uri, tmp_path / "rec2")) == 1
    assert "the vehicle refused log block" in capsys.readouterr().err


def test_that_a_reordered_row_is_late_not_dropped() -> None:
    count = _BlockCount()
    for t_ms, arrival_ms in ((0, 0), (10, 10), (30, 30), (20, 140), (40, 140)):
        count.add(t_ms, arrival_ms)
    stats = count.stats()
    assert (stats.rows, stats.dropped, stats.late) == (5, 0, 1)
    lost = _BlockCount()
    for t_ms in (0, 10, 30, 40):
        lost.add(t_ms, t_ms)
    assert lost.stats().dropped == 1


def test_that_an_outage_in_the_flap_is_waited_out_and_never_answered_by_a_stop(make_fake, tmp_path) -> None:
    # The audit's case: an outage in the flap once read "link lost" and sent a stop when the link
    # came back, cutting a maneuver that perched (fly against the vehicle: test_cmd_vehicle.py).
    # 0.9 s: well past the 0.4 s silence bound of these tests (so it always reads as an outage),
    # short of the 1 s after which the firmware drops the log blocks.
    fake = make_fake(outage_on_phase=("flap", 0.9))
    out = run_trial(request(fake), tmp_path / "rec")
    actions = fake.actions_copy()
    assert ("outage", "flap") in actions and any(a[0] == "outage_end" for a in actions)
    assert out.result == "perched" and out.outages == 1
    assert not [a for a in actions if a[0] == "stop_setpoint" or a == ("param_write", "flipflap.go", 0)]
    assert "1 link outage waited out" in out.summary()
    originals_back(fake)


def test_that_an_outage_before_impact_is_still_a_lost_link(make_fake, tmp_path) -> None:
    fake = make_fake(outage_on_phase=("approach", 2.0))
    with pytest.raises(LinkError) as err:
        run_trial(request(fake), tmp_path / "rec")
    assert err.value.trial_outcome.result == "link_lost" and err.value.trial_outcome.outages == 0


def test_that_a_reboot_in_the_flip_fails_the_trial_naming_it_and_keeps_its_rows_apart(
        make_fake, tmp_path, capsys) -> None:
    fake = make_fake(reboot_on_phase="flip")
    assert main(fly_args(fake.uri, tmp_path / "rec")) == 1
    err = capsys.readouterr().err
    assert "the vehicle rebooted during the maneuver (" in err, err
    assert "is up and running!" in err or "log tick" in err
    assert "the last phase it reported: impact" in err or "the last phase it reported: flip" in err
    rec = json.loads((tmp_path / "rec" / "flipflap.json").read_text())["meta"]
    assert rec["outcome"]["result"] == "rebooted" and rec["reboot"]["after_reboot"] == "after_reboot"
    log = read_log(tmp_path / "rec")
    t, _ = log.signal("gyro.y")
    assert np.all(np.diff(t) > 0)  # one time base: nothing from after the reboot mixed in
    assert (tmp_path / "rec" / "after_reboot" / "flipflap.json").exists()
    assert fake.params["flipflap.kd"] == pytest.approx(1.5)  # the restore still ran


def test_that_a_log_tick_stepping_back_past_a_second_is_a_reboot() -> None:
    from host_tools.radio.trial import _Stream

    class Sink:
        def append(self, *a: object) -> None:
            self.rows = getattr(self, "rows", 0) + 1

        def append_rx(self, *a: object) -> None:
            pass

    stream = _Stream(Sink())
    for tick in (500_000, 500_010, 500_020, 120, 130):
        stream.on_data("log0", ["flipflap.phase"], tick, {"flipflap.phase": 3})
    assert stream.error is None and stream.reboot == "log tick of log0 restarted (500020 ms, then 120 ms)"
    assert stream.writer.rows == 3 and [r[1] for r in stream.after_reboot] == [120.0, 130.0]
    wrap = _Stream(Sink())
    for tick in (TICK_MODULUS_MS - 20, TICK_MODULUS_MS - 10, 0, 10):
        wrap.on_data("log0", ["flipflap.phase"], tick, {"flipflap.phase": 3})
    assert wrap.reboot is None and wrap.writer.rows == 4


def test_that_a_refused_param_is_named_by_the_apps_reason_and_the_rolled_back_ones_apart(make_fake, tmp_path) -> None:
    # The app rolls the whole set back: kd, thrust and duration come back too, valid by themselves.
    fake = make_fake(refuse={"flipflap.pitch": (0, 20)})
    with pytest.raises(UsageError) as err:
        run_trial(request(fake), tmp_path / "rec")
    text = str(err.value)
    # The app's console line quotes the value its check saw: the written 25, or (when its 10 ms tick
    # has already put the set back under load) the restored 30; either way the reason and range.
    assert re.match(r"the app refused the params: flipflap\.pitch = (25|30)\.000 refused \(range 0\.\.20", text), text
    assert "param flipflap.pitch: wrote 25, the vehicle holds 30" in text
    assert "put back with it (the app rolls the whole set back): " in text
    rolled = text.split("put back with it (the app rolls the whole set back): ")[1].split(", ")
    assert "flipflap.kd" in rolled and "flipflap.pitch" not in rolled
    originals_back(fake)


def test_that_the_go_event_is_stamped_by_the_vehicles_first_row_of_the_maneuver(make_fake, tmp_path) -> None:
    fake = make_fake(latency_s=0.15)
    assert run_trial(request(fake), tmp_path / "rec").result == "perched"
    events = read_log(tmp_path / "rec").events
    sent = next(e for e in events if e.name == "go_sent")
    go = next(e for e in events if e.name == "go")
    approach = next(e for e in events if e.name == "phase" and e.fields["phase"] == "approach")
    assert go.t_s == approach.t_s and go.fields["acknowledged_by"] == "phase approach"
    # What the host had heard when it sent go lags the vehicle by the link's latency.
    assert go.t_s - sent.t_s > 0.1


def test_that_a_log_block_the_vehicle_half_fills_is_a_log_error_naming_the_block(make_fake, tmp_path) -> None:
    # The ops pool runs out inside the second block: the firmware keeps it half-filled.
    fake = make_fake(log_ops_pool=9)
    with pytest.raises(LogBlockError, match=r"the vehicle refused log block log\d: No more memory") as err:
        run_trial(request(fake), tmp_path / "rec")
    assert err.value.trial_outcome.result == "log_error"
    originals_back(fake)


def test_that_every_row_keeps_its_host_receive_time_beside_its_vehicle_time(make_fake, tmp_path) -> None:
    fake = make_fake(latency_s=0.1)
    out = run_trial(request(fake), tmp_path / "rec")
    lines = (tmp_path / "rec" / "host_rx.tsv").read_text().splitlines()
    assert lines[0] == "block\tvehicle_ms\thost_s" and len(lines) - 1 == out.rows
    rows = [line.split("\t") for line in lines[1:]]
    by_block: dict[str, list[tuple[float, float]]] = {}
    for block, vehicle_ms, host_s in rows:
        by_block.setdefault(block, []).append((float(vehicle_ms), float(host_s)))
    for pairs in by_block.values():
        host = [h for _, h in pairs]
        assert host == sorted(host)  # arrival order
        span_vehicle = (pairs[-1][0] - pairs[0][0]) / 1000.0
        assert abs((host[-1] - host[0]) - span_vehicle) < 0.5  # one clock each, running alike
    meta = json.loads((tmp_path / "rec" / "flipflap.json").read_text())["meta"]
    assert meta["host_rx"]["file"] == "host_rx.tsv"


@pytest.mark.parametrize("jitter_ms", [0, 4, 8])
def test_that_jittered_vehicle_stamps_are_neither_dropped_nor_reordered_rows(make_fake, tmp_path, jitter_ms: int) -> None:
    # Up to 8 ms of a 10 ms period: a gap of 2 to 18 ms is one period, never a lost row (each
    # block's span may round one period either way).
    fake = make_fake(tick_jitter_ms=jitter_ms)
    out = run_trial(request(fake), tmp_path / "rec")
    assert out.result == "perched" and fake.log_packets_dropped == 0
    # The vehicle's own skipped periods (a loaded test machine) are the only rows missing.
    assert out.dropped <= fake.log_packets_skipped + len(read_log(tmp_path / "rec").blocks)
