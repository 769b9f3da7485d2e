"""`flipflap replay LOG... [--impact-acc G] [--json]` through host_tools.cli.commands.main."""

from __future__ import annotations

import json

import numpy as np

from host_tools.cli.commands import main
from host_tools.logs.logio import write_recording
from logs_fixtures import fixture


def _imu_recording(tmp_path, name: str, hit_at_s: float | None, with_gyro: bool = True) -> str:
    """A 1 kHz IMU at rest (noise on every channel) with an optional wall hit along -x."""
    n = 3000
    t = np.arange(n) / 1000.0
    rng = np.random.default_rng(1)
    cols = {"t_s": t}
    for k, axis in enumerate("xyz"):
        cols[f"acc.{axis}"] = rng.normal(0.0, 2e-3, n) + (1.0 if axis == "z" else 0.0)
    if hit_at_s is not None:
        i = int(hit_at_s * 1000)
        cols["acc.x"][i:i + 30] -= 3.0
    imu = {"acc": cols}
    if with_gyro:
        imu["gyro"] = {"t_s": t, **{f"gyro.{a}": rng.normal(0.0, 0.1, n) for a in "xyz"}}
    return str(write_recording(tmp_path / name, imu, {}, (), source="flight"))


def test_that_replay_reports_a_wall_hit_with_its_time_and_json_shape(tmp_path, capsys):
    path = _imu_recording(tmp_path, "hit", hit_at_s=2.0)
    assert main(["replay", path, "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert set(doc) >= {"detections", "peak_statistic_g", "threshold_g", "armed_s"}
    assert [round(d["t_s"], 2) for d in doc["detections"]] == [2.01]
    assert doc["peak_statistic_g"] > 2.5 and doc["threshold_g"] == 0.6
    assert doc["armed_s"] > 2.9


def test_that_a_flight_without_a_hit_has_no_detection_and_a_margin(tmp_path, capsys):
    path = _imu_recording(tmp_path, "calm", hit_at_s=None)
    assert main(["replay", path, "--impact-acc", "0.5"]) == 0
    out = capsys.readouterr().out
    assert "no detection" in out and "against 0.500 g" in out and "margin" in out


def test_that_several_logs_give_a_json_list(tmp_path, capsys):
    a = _imu_recording(tmp_path, "a", hit_at_s=1.0)
    b = _imu_recording(tmp_path, "b", hit_at_s=None)
    assert main(["replay", a, b, "--json"]) == 0
    docs = json.loads(capsys.readouterr().out)
    assert [len(d["detections"]) for d in docs] == [1, 0]


def test_that_a_log_without_imu_signals_is_one_line_and_exit_2(tmp_path, capsys):
    path = _imu_recording(tmp_path, "nogyro", hit_at_s=None, with_gyro=False)
    assert main(["replay", path]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no IMU signals" in err[0] and "gyro.y" in err[0]


def _acc_gyro_y_at_100_hz(tmp_path, name: str, hit_at_s: float | None) -> str:
    """What a cfclient user logs in one block: acc.x/y/z + gyro.y, 100 Hz."""
    t = np.arange(300) / 100.0
    rng = np.random.default_rng(2)
    cols = {"t_s": t, **{f"acc.{a}": rng.normal(0.0, 2e-3, t.size) + (a == "z") for a in "xyz"},
            "gyro.y": rng.normal(0.0, 0.1, t.size)}
    if hit_at_s is not None:
        i = int(hit_at_s * 100)
        cols["acc.x"][i:i + 3] -= 3.0
    return str(write_recording(tmp_path / name, {"imu": cols}, {}, (), source="cfclient"))


def test_that_an_acc_and_gyro_y_log_replays_with_the_stuck_check_off_for_the_unlogged_channels(tmp_path, capsys):
    path = _acc_gyro_y_at_100_hz(tmp_path, "hit", hit_at_s=2.0)
    assert main(["replay", path]) == 0
    out = capsys.readouterr().out
    assert "gyro.x, gyro.z not logged: the core's stuck-sensor check is off for them" in out
    assert "1 detection(s)" in out and "detection at t = 2.0" in out and "sensor_stuck" not in out
    assert main(["replay", path, "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["stuck_check_off_for"] == ["gyro.x", "gyro.z"] and doc["ticks"] == 300  # every 100 Hz sample a tick


def test_that_one_bad_log_is_reported_and_the_others_still_replay(tmp_path, capsys):
    good = _acc_gyro_y_at_100_hz(tmp_path, "good", hit_at_s=1.0)
    bad = _imu_recording(tmp_path, "nogyro", hit_at_s=None, with_gyro=False)
    assert main(["replay", bad, good]) == 2
    got = capsys.readouterr()
    assert "good: 1 detection(s)" in got.out
    err = got.err.strip().splitlines()
    assert len(err) == 1 and "nogyro" in err[0] and "no IMU signals" in err[0]


def test_that_an_impact_threshold_out_of_range_is_refused(tmp_path, capsys):
    path = _imu_recording(tmp_path, "x", hit_at_s=None)
    assert main(["replay", path, "--impact-acc", "40"]) == 2
    assert "--impact-acc 40 out of range: allowed 0.5 .. 16 g" in capsys.readouterr().err


def test_that_the_real_log00_flight_keeps_a_4x_margin(capsys):
    assert main(["replay", str(fixture("log00")), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["detections"] == [] and doc["threshold_g"] / doc["peak_statistic_g"] > 4.0


def test_that_until_stops_the_replay_before_a_later_hit(tmp_path, capsys):
    path = _imu_recording(tmp_path, "landing", hit_at_s=2.0)
    assert main(["replay", path, "--until", "1.9", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["detections"] == [] and doc["until_s"] == 1.9
    assert 1.8 < doc["armed_s"] <= 1.91 and doc["peak_statistic_g"] < 0.1
    assert main(["replay", path, "--until", "1.9"]) == 0
    assert "(the first 1.9 s)" in capsys.readouterr().out


def test_that_an_until_out_of_range_is_refused(tmp_path, capsys):
    path = _imu_recording(tmp_path, "x", hit_at_s=None)
    assert main(["replay", path, "--until", "0"]) == 2
    assert "--until 0 out of range: allowed (0, 86400] s" in capsys.readouterr().err


def test_that_log30_up_to_its_landing_keeps_the_margin_docs_detector_md_quotes(capsys):
    # its landing at 66.99 s (a vertical hit on the floor) is not a flight the detector arms over
    assert main(["replay", str(fixture("log30")), "--until", "66.9", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["detections"] == []
    assert round(doc["peak_statistic_g"], 3) == 0.032 and round(doc["threshold_g"] / doc["peak_statistic_g"], 1) == 18.6
