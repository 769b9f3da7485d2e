"""The rough edges a new user hit (issue 22): each is one clear line and exit 2, or a warning, now."""

from __future__ import annotations

from host_tools.cli.commands import main


def _csv(path, text):
    path.write_text(text)
    return str(path)


def test_that_nan_samples_are_warned_about_on_stderr_by_log_info(tmp_path, capsys):
    p = _csv(tmp_path / "imu.csv", "Timestamp,acc.x\n10,1\n20,nan\n")
    assert main(["log", "info", p]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"flipflap log info: warning: {p}: acc.x has 1 non-finite samples (first nan at line 3)"]


def test_that_reordered_timestamps_are_warned_about_on_stderr_by_analyze(tmp_path, capsys):
    p = _csv(tmp_path / "imu.csv", "Timestamp,acc.x,acc.y,acc.z,gyro.y\n10,0,0,1,0\n30,0,0,1,0\n20,0,0,1,0\n")
    assert main(["analyze", p]) == 0
    assert "timestamps go backwards" in capsys.readouterr().err


def test_that_a_header_only_csv_is_one_line_and_exit_2(tmp_path, capsys):
    p = _csv(tmp_path / "imu.csv", "Timestamp,acc.x\n")
    assert main(["log", "info", p]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no samples" in err[0]


def test_that_a_csv_without_timestamp_says_which_column_it_wants(tmp_path, capsys):
    p = _csv(tmp_path / "imu.csv", "time,acc.x\n1,2\n")
    assert main(["log", "info", p]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "header starts with 'time'" in err[0] and "'Timestamp'" in err[0]
