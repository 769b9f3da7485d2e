"""cfclient log CSVs: one block per file, several files of one flight merged on their timestamps."""

from __future__ import annotations

import numpy as np
import pytest

from host_tools.logs.cfcsv import TICK_WRAP_MS, block_name_for, read_csv_files, unwrap_ticks_ms
from host_tools.errors import LogFormatError
from host_tools.logs.logio import read_log


def _write(path, text):
    path.write_text(text)
    return path


def test_that_timestamps_in_ms_become_seconds_since_power_on(tmp_path):
    p = _write(tmp_path / "imu.csv", "Timestamp,acc.x,acc.z\n1000,0.1,1.0\n1010,0.2,0.9\n")
    log = read_log(p)
    t, ax = log.signal("acc.x")
    assert np.allclose(t, [1.0, 1.01]) and np.allclose(ax, [0.1, 0.2])
    assert log.source == "cfclient"


def test_that_two_block_files_of_one_flight_keep_their_own_time_bases(tmp_path):
    a = _write(tmp_path / "imu-20260101T10-00-00.csv", "Timestamp,acc.x\n1000,1\n1010,2\n1020,3\n")
    b = _write(tmp_path / "est-20260101T10-00-00.csv", "Timestamp,stateEstimate.pitch\n1005,10\n1015,20\n")
    log = read_log([a, b])
    assert log.names == ["acc.x", "stateEstimate.pitch"]
    assert log.signal("stateEstimate.pitch")[0].tolist() == [1.005, 1.015]
    assert sorted(b.name for b in log.blocks) == ["est", "imu"]


def test_that_a_folder_holding_two_starts_is_not_read_as_one_flight(tmp_path):
    # Each start is its own flight (docs/logs.md); the commands split the folder (trial_paths).
    _write(tmp_path / "imu-20260101T10-00-05.csv", "Timestamp,acc.x\n3000,3\n3010,4\n")
    _write(tmp_path / "imu-20260101T10-00-00.csv", "Timestamp,acc.x\n1000,1\n1010,2\n")
    with pytest.raises(LogFormatError, match="2 starts \\(20260101T10-00-00, 20260101T10-00-05\\)"):
        read_log(tmp_path)  # a cfclient logdata folder


def test_that_a_signal_in_two_differently_shaped_blocks_is_an_error(tmp_path):
    a = _write(tmp_path / "a.csv", "Timestamp,acc.x\n1,1\n")
    b = _write(tmp_path / "b.csv", "Timestamp,acc.x,acc.y\n1,1,2\n")
    with pytest.raises(LogFormatError, match="'acc.x' is also in a.csv"):
        read_csv_files([a, b])


def test_that_a_cut_off_last_line_is_dropped_with_a_warning(tmp_path):
    p = _write(tmp_path / "imu.csv", "Timestamp,acc.x,acc.y\n1000,1,2\n1010,3")
    with pytest.warns(UserWarning, match="line 3 is cut off"):
        log = read_log(p)
    assert log.signal("acc.x")[1].tolist() == [1.0]
    assert "line 3 is cut off" in log.warnings[0]


def test_that_a_bad_number_names_its_line(tmp_path):
    p = _write(tmp_path / "imu.csv", "Timestamp,acc.x\n1000,1\n1010,abc\n")
    with pytest.raises(LogFormatError, match="line 3"):
        read_log(p)


def test_that_a_header_without_timestamp_is_rejected_naming_the_column_it_wants(tmp_path):
    p = _write(tmp_path / "x.csv", "Time,acc.x\n1,2\n")
    with pytest.raises(LogFormatError, match="a CSV whose header starts with 'Time': a cfclient log CSV's first "
                                             "column is 'Timestamp'"):
        read_log(p)


def test_that_the_24_bit_tick_wrap_is_undone():
    ts = np.array([TICK_WRAP_MS - 20, TICK_WRAP_MS - 10, 0, 10], dtype=float)
    assert np.all(np.diff(unwrap_ticks_ms(ts)) == 10)


def test_that_cfclient_file_names_give_the_block_name(tmp_path):
    assert block_name_for(tmp_path / "flipflap-20260813T10-22-01.csv") == "flipflap"
    assert block_name_for(tmp_path / "imu.csv") == "imu"


def test_that_a_header_only_file_is_refused_as_holding_no_samples(tmp_path):
    with pytest.raises(LogFormatError, match="imu.csv: no samples: the file has its header line and no data"):
        read_log(_write(tmp_path / "imu.csv", "Timestamp,acc.x\n"))


def test_that_a_header_only_block_beside_others_is_an_empty_block(tmp_path):
    log = read_log([_write(tmp_path / "imu.csv", "Timestamp,acc.x\n"), _write(tmp_path / "m.csv", "Timestamp,motor.m1\n10,1\n")])
    assert log.block_of("acc.x").n == 0 and log.block_of("motor.m1").n == 1


def test_that_nan_samples_are_read_with_a_warning_naming_the_column_and_line(tmp_path):
    log = read_log(_write(tmp_path / "imu.csv", "Timestamp,acc.x,acc.y\n10,1,2\n20,nan,2\n30,nan,2\n"))
    assert np.isnan(log.signal("acc.x")[1][1])
    assert log.warnings == [f"{tmp_path / 'imu.csv'}: acc.x has 2 non-finite samples (first nan at line 3)"]


def test_that_timestamps_going_backwards_are_reordered_with_a_warning(tmp_path):
    log = read_log(_write(tmp_path / "imu.csv", "Timestamp,acc.x\n10,1\n30,3\n20,2\n"))
    assert list(log.signal("acc.x")[1]) == [1, 2, 3]
    assert log.warnings == [f"{tmp_path / 'imu.csv'}: 1 timestamps go backwards (first at line 4: 20 ms after 30 ms); "
                            "the samples are read in time order"]


def test_that_a_nan_timestamp_is_refused_naming_its_line(tmp_path):
    with pytest.raises(LogFormatError, match="line 3: Timestamp is nan"):
        read_log(_write(tmp_path / "imu.csv", "Timestamp,acc.x\n10,1\nnan,2\n"))


@pytest.mark.parametrize(("body", "line", "fields"), [("10,1.0\n20,1,2\n", 2, 2), ("10,1,2\n20,1,2,3\n", 3, 4)])
def test_that_a_row_with_a_missing_or_extra_column_names_its_line_and_field_count(tmp_path, body, line, fields):
    p = _write(tmp_path / "imu.csv", "Timestamp,acc.x,acc.y\n" + body)
    with pytest.raises(LogFormatError, match=rf"line {line} has {fields} fields, the header has 3$"):
        read_log(p)


def test_that_files_of_two_starts_do_not_merge_into_one_flight(tmp_path):
    a = tmp_path / "imu-20261224T04-30-05.csv"
    b = tmp_path / "imu-20261224T04-30-15.csv"
    a.write_text("Timestamp,acc.x\n0,1\n10,1\n20,1\n")
    b.write_text("Timestamp,acc.x\n10000,1\n10010,1\n10020,1\n")
    with pytest.raises(LogFormatError, match="2 starts .*04-30-05, 20261224T04-30-15"):
        read_csv_files([a, b])


def test_that_duplicate_timestamps_and_gaps_are_warned_of(tmp_path):
    f = tmp_path / "imu.csv"
    f.write_text("Timestamp,acc.x\n0,1\n10,1\n10,1\n20,1\n30,1\n530,1\n540,1\n")
    log = read_csv_files([f])
    assert any("1 duplicate timestamps (first 10 ms)" in w for w in log.warnings)
    assert any("1 gaps of more than 3 sample periods (10 ms); the largest 500 ms after 30 ms" in w
               for w in log.warnings)


def test_that_evenly_spaced_samples_warn_of_nothing(tmp_path):
    f = tmp_path / "imu.csv"
    f.write_text("Timestamp,acc.x\n0,1\n10,1\n21,1\n30,1\n40,1\n")
    assert read_csv_files([f]).warnings == []
