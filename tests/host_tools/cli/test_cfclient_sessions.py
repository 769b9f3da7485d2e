"""A cfclient logging session (one CSV per block) is one flight, given as files or as its folder."""

from __future__ import annotations

import json
import shutil

from cfclient_way import SESSION, write_cfclient_session
from host_tools.cli.commands import main
from sim_harness.trial.config import TrialConfig
from sim_harness.trial.run import run_trial


def _session(tmp_path):
    res = run_trial(TrialConfig(strategy="flip-and-flap", v0_mps=2.0), record=True)
    return write_cfclient_session(res.log, tmp_path)


def test_that_the_block_files_of_one_session_given_as_files_are_one_trial(tmp_path, capsys):
    imu, state = _session(tmp_path)
    assert main(["analyze", str(imu), str(state), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["n"] == 1 and doc["perched"] == 1 and doc["no_trial"] == 0
    assert doc["trials"][0]["file"] == f"{imu} + {state.name}"  # both names reported


def test_that_the_session_folder_is_the_same_one_trial(tmp_path, capsys):
    imu, _ = _session(tmp_path)
    assert main(["analyze", str(imu.parent), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["n"] == 1 and doc["perched"] == 1


def test_that_the_motors_block_alone_is_merged_not_an_error(tmp_path, capsys):
    imu, state = _session(tmp_path)
    assert main(["analyze", str(state), str(imu)]) == 0
    assert "perched" in capsys.readouterr().out


def test_that_files_outside_a_session_folder_merge_by_their_start_time_suffix(tmp_path, capsys):
    imu, state = _session(tmp_path / "a")
    other = tmp_path / "b"
    other.mkdir()
    for p in (imu, state):
        shutil.copy(p, other / p.name)
    shutil.copy(imu, other / f"imu-20261224T11-30-00.csv")  # a later start: another flight
    files = sorted(str(p) for p in other.iterdir())
    assert main(["analyze", *files, "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert len(doc["trials"]) == 2 and SESSION in doc["trials"][0]["file"]


def _two_starts(tmp_path):
    """One session folder, logging stopped and started again 10 s later: the audit's case."""
    res = run_trial(TrialConfig(strategy="flip-and-flap", v0_mps=2.0), record=True)
    first = write_cfclient_session(res.log, tmp_path)
    second = write_cfclient_session(res.log, tmp_path, start="20261224T10-00-10", later_ms=10_000)
    return first, second


def test_that_a_session_folder_with_two_starts_is_two_flights(tmp_path, capsys):
    first, second = _two_starts(tmp_path)
    assert main(["analyze", str(first[0].parent), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["n"] == 2 and doc["perched"] == 2
    assert ["20261224T10-00-10" in t["file"] for t in doc["trials"]] == [False, True]


def test_that_the_two_starts_given_as_files_are_two_flights(tmp_path, capsys):
    first, second = _two_starts(tmp_path)
    assert main(["analyze", *map(str, first + second), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["n"] == 2


def test_that_compare_on_a_folder_of_two_starts_asks_for_one(tmp_path, capsys):
    first, _ = _two_starts(tmp_path)
    assert main(["compare", str(first[0].parent)]) == 2
    err = capsys.readouterr().err
    assert "holds 2 trials" in err and "Traceback" not in err


def test_that_an_error_names_the_file_not_log(tmp_path, capsys):
    p = tmp_path / "data_1901.csv"
    p.write_text("Timestamp,motor.m1\n0,0\n10,0\n20,0\n")
    assert main(["analyze", str(p)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"{p} (cfclient) has no signal 'acc.x'" in err[0] and "log (" not in err[0]


def test_that_one_bad_log_in_analyze_is_reported_and_the_others_still_run(tmp_path, capsys):
    imu, state = _session(tmp_path / "good")
    bad = tmp_path / "bad.csv"
    bad.write_text("Timestamp,motor.m1\n0,0\n10,0\n20,0\n")
    assert main(["analyze", str(bad), str(imu.parent)]) == 2
    got = capsys.readouterr()
    assert "perched" in got.out
    errors = [ln for ln in got.err.splitlines() if ": error: " in ln]
    assert len(errors) == 1 and str(bad) in errors[0] and "Traceback" not in got.err


def test_that_cfclients_logdata_folder_stands_for_the_sessions_inside_it(tmp_path, capsys):
    res = run_trial(TrialConfig(strategy="flip-and-flap", v0_mps=2.0), record=True)
    write_cfclient_session(res.log, tmp_path / "logdata")
    write_cfclient_session(res.log, tmp_path / "logdata", start="20261224T10-00-10", later_ms=10_000)
    assert main(["analyze", str(tmp_path / "logdata"), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["n"] == 2 and doc["perched"] == 2
