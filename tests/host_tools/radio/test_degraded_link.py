"""Trials against the fake with the firmware's rules on and the link degraded: what a real radio does.

Each test shares one link across several trials where it can (cflib spends
about a second on every disconnect).
"""

from __future__ import annotations

import json
import os

import pytest
from conftest import TEST_TIMEOUTS, csv_rows, originals_back, request
from sim_harness.vehicle.crtp import END_HOLD_S

from host_tools import names
from host_tools.cli.commands import main
from host_tools.errors import UsageError
from host_tools.logs.logio import read_log
from host_tools.radio.link import ParamAccess, RadioLink
from host_tools.radio.trial import Trial, run_trial

ARM, DUR = "flipflap.armDelay", "flipflap.duration"


def host_writes(fake, name: str) -> list[float]:
    return [a[2] for a in fake.actions_copy() if a[0] == "param_write" and a[1] == name]


def count(fake, action: str) -> int:
    return sum(1 for a in fake.actions_copy() if a[0] == action)


def test_that_back_to_back_trials_take_valid_sets_whatever_the_timing_and_restore_them(make_fake, tmp_path) -> None:
    # From (duration 4.0, armDelay 0.5): shorten both, then lengthen both; 3 ms per request; the
    # app's 2.5 s end hold makes the second trial's first go come too early.
    fake = make_fake(initial={DUR: 4.0, ARM: 0.5}, request_delay_s=0.003, end_hold_s=END_HOLD_S,
                     lifetime_s=40.0)
    link = RadioLink.connect(fake.uri, TEST_TIMEOUTS.connect_s)
    try:
        # The firmware the fake plays: protocol 12, the tumble check persistent (asked on the misc channel).
        assert link.cf.platform.get_protocol_version() == 12
        assert link.cf.param.toc.get_element_by_complete_name(names.TUMBLE_CHECK_PARAM).is_persistent()
        # Its whole-set rule is live: duration first would pass through (0.4, 0.5) and be put back.
        params = ParamAccess(link, TEST_TIMEOUTS.reply_s)
        with pytest.raises(UsageError, match=r"flipflap\.duration: wrote 0\.4, the vehicle holds 4"):
            params.write_verified(DUR, 0.4, settle_s=0.05)

        first = Trial(link, request(fake, **{DUR: 0.4, ARM: 0.2}), tmp_path / "short").run()
        second = Trial(link, request(fake, **{DUR: 6.0, ARM: 5.0}), tmp_path / "long").run()
    finally:
        link.close()
    assert (first.result, second.result) == ("perched", "perched")
    assert first.not_restored == second.not_restored == ()
    assert host_writes(fake, ARM) == pytest.approx([0.2, 0.5, 5.0, 0.5])
    assert host_writes(fake, DUR) == pytest.approx([0.4, 0.4, 4.0, 6.0, 4.0])  # the first: the probe above
    retries = [e for e in read_log(tmp_path / "long").events if e.name == "go_retry"]
    assert retries and "still ending" in retries[0].fields["why"]
    assert not [e for e in read_log(tmp_path / "short").events if e.name == "go_retry"]
    originals_back(fake, wait_s=END_HOLD_S + 0.5)


def test_that_a_slow_disk_or_late_rows_neither_lose_rows_nor_stop_the_maneuver(make_fake, tmp_path, monkeypatch) -> None:
    import host_tools.logs.recording as recording

    real_fsync = os.fsync
    fake = make_fake(latency_spike=(0.3, 0.2, 0.3))  # 0.2 s of rows each 0.3 s late

    def slow_fsync(fd: int) -> None:
        if fake.phase in ("approach", "impact", "flip", "flap"):
            import time

            time.sleep(0.6)  # longer than the 0.4 s the trial waits for rows
        real_fsync(fd)

    monkeypatch.setattr(recording.os, "fsync", slow_fsync)
    out = run_trial(request(fake), tmp_path / "rec")
    assert out.result == "perched" and out.stalls == 0
    assert out.rows == fake.log_packets_sent == csv_rows(tmp_path / "rec")
    blocks = len(list((tmp_path / "rec").glob("*.csv")))
    assert 0.5 * 20 * blocks <= out.late <= 1.2 * 20 * blocks
    assert count(fake, "stop_setpoint") == 0
    assert host_writes(fake, "flipflap.go") == [1]


@pytest.mark.usefixtures("patient_cli_replies")
def test_that_a_degraded_link_completes_the_trial_counts_its_losses_and_restores_everything(
        make_fake, tmp_path, capsys) -> None:
    """The acceptance run: 30 % of log packets lost, 200 ms latency, notifications lost, console cut."""
    fake = make_fake(log_loss=0.3, latency_s=0.2, notify_loss=0.3, console_cut=12, request_delay_s=0.003,
                     lifetime_s=40.0)
    out_dir = tmp_path / "rec"
    args = ["fly", "--uri", fake.uri, "--strategy", "flip-and-flap", "--pitch", "30", "--thrust", "0.447",
            "--duration", "1.5", "--kd", "1.2", "--arm-delay", "0.2", "--timeout", "5",
            "--connect-timeout", "5", "-o", str(out_dir)]
    assert main(args) == 0  # README: 0 perched, losses or not
    line = capsys.readouterr().out.strip()
    assert line.startswith("perched: ") and " dropped, " in line and "link latency up to" in line
    meta = json.loads((out_dir / "flipflap.json").read_text())["meta"]
    got = meta["outcome"]
    assert got["rows"] == csv_rows(out_dir)
    assert got["rows"] <= fake.log_packets_sent
    assert got["dropped"] <= fake.log_packets_dropped + fake.log_packets_skipped
    assert 0.2 < got["dropped"] / (got["rows"] + got["dropped"]) < 0.4  # 30 % lost, counted from the ticks
    assert got["latency_ms"] >= 150
    assert got["not_restored"] == [] and set(got["restored"]) >= {DUR, ARM, "flipflap.kd"}
    blocks = meta["block_delivery"]
    assert len(blocks) == len(list(out_dir.glob("*.csv")))
    for name, b in blocks.items():  # each block its own time base, rows and losses
        lines = (out_dir / f"{name}.csv").read_text().splitlines()[1:]
        assert b["rows"] == len(lines)
        assert (b["first_ms"], b["last_ms"]) == (float(lines[0].split(",")[0]), max(float(x.split(",")[0]) for x in lines))
    assert sum(b["dropped"] for b in blocks.values()) == got["dropped"]
    originals_back(fake)
    log = read_log(out_dir)
    layout = json.loads((out_dir / "flipflap.json").read_text())["blocks"]
    aligned = [b for b, vs in layout.items() if {"flipflap.phase", "gyro.y", "acc.x", "acc.z"} <= set(vs)]
    assert len(aligned) == 1
    assert [e.fields["phase"] for e in log.events if e.name == "phase"][-1] == "perched"


def test_that_rows_stopping_while_the_vehicle_answers_is_a_stall_not_a_lost_link(make_fake, tmp_path) -> None:
    fake = make_fake(log_gap=(0.2, 0.6))  # no log packet for 0.6 s; cflib's pings still answered
    out = run_trial(request(fake), tmp_path / "rec")
    assert out.result == "perched" and out.stalls == 1
    assert out.vehicle_drops >= 1  # the vehicle's own console warning, counted
    assert out.dropped >= 0.5 * 60 * len(list((tmp_path / "rec").glob("*.csv")))
    assert count(fake, "stop_setpoint") == 0
    assert [e.name for e in read_log(tmp_path / "rec").events].count("log_stall") == 1


def test_that_a_slow_answer_after_the_end_still_restores_every_param(make_fake, tmp_path) -> None:
    # Param replies 0.7 s late just after the end: slower than the 0.5 s once taken for a lost link.
    fake = make_fake(slow_after_end=(0.6, 0.7))
    out = run_trial(request(fake), tmp_path / "rec")
    assert out.result == "perched"
    assert out.not_restored == () and len(out.restored) == len(request(fake).params)
    assert count(fake, "stop_setpoint") == 0
    originals_back(fake)


def test_that_the_stop_is_repeated_until_the_apps_phase_ends(make_fake, tmp_path) -> None:
    # The raw go = 0 is lost, so only the stop setpoints can end the maneuver, and the app's feed
    # overwrites the first two: the third ends it, whatever the timing.
    fake = make_fake(never_finish=True, stops_overwritten=2, go_zero_lost=True, latency_s=0.05)
    out = run_trial(request(fake, timeout_s=1.2), tmp_path / "rec")
    assert out.result == "timeout"
    assert (out.phase, out.abort_reason) == ("abort", "stop")
    stops = [a[0] for a in fake.actions_copy() if a[0] in ("stop_setpoint", "stopped_by_setpoint")]
    assert stops[:4] == ["stop_setpoint"] * 3 + ["stopped_by_setpoint"]
    assert (fake.phase, fake.abort_reason) == ("abort", "stop")


def test_that_refusals_are_seen_when_notifications_are_lost_and_nothing_is_stopped(make_fake, tmp_path) -> None:
    fake = make_fake(notify_loss=1.0, refuse={"flipflap.thrust": (0, 0.40)}, console_cut=22)
    link = RadioLink.connect(fake.uri, TEST_TIMEOUTS.connect_s)
    try:
        # The app puts the refused thrust back without a notification: the read-back still sees it.
        with pytest.raises(UsageError, match=r"flipflap\.thrust: wrote 0.43, the vehicle holds 0.447"):
            Trial(link, request(fake), tmp_path / "refused").run()
        # go is reset without a notification, and the reason arrives cut (no newline).
        fake.opt.refuse = {}
        fake.opt.refuse_start = "the supervisor does not allow flight"
        with pytest.raises(UsageError, match=r"the app refused to start: the sup$"):
            Trial(link, request(fake), tmp_path / "start").run()
    finally:
        link.close()
    assert count(fake, "stop_setpoint") == 0  # nothing of this command's was flying
    assert host_writes(fake, "flipflap.go")[:1] == [1]
    originals_back(fake)


def test_that_takeoff_hovers_with_the_high_level_commander_stops_it_after_a_perch_and_lands_if_the_start_is_refused(
        make_fake, tmp_path) -> None:
    fake = make_fake(decks=("bcFlow2",))
    link = RadioLink.connect(fake.uri, TEST_TIMEOUTS.connect_s)
    try:
        out = Trial(link, request(fake, takeoff_m=0.5), tmp_path / "hover").run()
        assert out.result == "perched"
        fake.opt.refuse_start = "no valid params"
        fake.mark("second")
        with pytest.raises(UsageError, match="refused to start: no valid params"):
            Trial(link, request(fake, takeoff_m=0.5), tmp_path / "refused").run()
    finally:
        link.close()
    actions = [a for a in fake.actions_copy() if a[0] in ("hl_takeoff", "hl_land", "hl_stop", "stop_setpoint", "mark")
               or a[:2] == ("param_write", "flipflap.go")]
    first = actions[:actions.index(("mark", "second"))]
    assert first[0] == ("hl_takeoff", 0.5, 1.25) and first[1] == ("param_write", "flipflap.go", 1)
    assert ("hl_land", 0.0, 1.25) not in first
    # The perch ended with the planner stopped (motors off), not hovering to fly back off the wall.
    assert ("hl_stop",) in first
    second = actions[actions.index(("mark", "second")) + 1:]
    assert second[0] == ("hl_takeoff", 0.5, 1.25)
    assert ("hl_land", 0.0, 1.25) in second and ("stop_setpoint",) not in second
    assert not fake.hovering
    originals_back(fake)


@pytest.mark.usefixtures("patient_cli_replies")
def test_that_takeoff_without_a_positioning_deck_is_one_line_and_changes_nothing(make_fake, tmp_path, capsys) -> None:
    fake = make_fake()
    args = ["fly", "--uri", fake.uri, "--strategy", "flip", "--pitch", "30", "--thrust", "0.447",
            "--duration", "1.5", "--kd", "1.2", "--takeoff", "0.5", "--connect-timeout", "5",
            "-o", str(tmp_path / "rec")]
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--takeoff 0.5: no positioning deck" in err[0] and "deck.bcFlow2" in err[0]
    assert not [a for a in fake.actions_copy() if a[0] in ("param_write", "hl_takeoff", "stop_setpoint")]
