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


def _one_error(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


def test_that_sim_slow_without_animate_is_refused(capsys):
    assert main(["sim", "--strategy", "flip", "--slow", "4"]) == 2
    assert "--slow goes with --animate" in _one_error(capsys)


def test_that_sim_force_without_an_output_folder_is_refused(capsys):
    assert main(["sim", "--strategy", "flip", "--force"]) == 2
    assert "--force goes with -o" in _one_error(capsys)


def test_that_animate_refuses_a_wall_outside_the_simulations_range(tmp_path, capsys):
    p = _csv(tmp_path / "imu.csv", "Timestamp,acc.x\n10,1\n")
    assert main(["animate", p, "-o", str(tmp_path / "a.gif"), "--wall", "200"]) == 2
    assert "--wall 200: outside -90..90 deg" in _one_error(capsys)


def test_that_log_convert_to_npz_refuses_a_name_of_another_format(tmp_path, capsys):
    p = _csv(tmp_path / "imu.csv", "Timestamp,acc.x\n10,1\n")
    assert main(["log", "convert", p, "--to", "npz", "-o", str(tmp_path / "x.csv")]) == 2
    assert "must end in .npz" in _one_error(capsys)
    assert not (tmp_path / "x.csv").exists()


def test_that_plot_refuses_to_overwrite_an_existing_file_unless_forced(tmp_path, capsys):
    from logs_fixtures import synthetic_trial
    from host_tools.logs.logio import write_recording

    log = synthetic_trial()
    rec = str(write_recording(tmp_path / "t", {b.name: {"t_s": b.t_s, **b.values} for b in log.blocks}, log.meta,
                              log.events, source="sim"))
    out = tmp_path / "p.png"
    out.write_bytes(b"earlier")
    assert main(["plot", rec, "-o", str(out)]) == 2
    assert "exists; choose another or add --force" in _one_error(capsys) and out.read_bytes() == b"earlier"
    assert main(["plot", rec, "-o", str(out), "--force"]) == 0 and out.read_bytes() != b"earlier"


def test_that_animate_refuses_to_overwrite_an_existing_file_unless_forced(tmp_path, capsys):
    out = tmp_path / "a.gif"
    out.write_bytes(b"earlier")
    p = _csv(tmp_path / "imu.csv", "Timestamp,acc.x\n10,1\n")
    assert main(["animate", p, "-o", str(out)]) == 2
    assert "exists; choose another or add --force" in _one_error(capsys)


def test_that_fly_refuses_an_arm_delay_not_below_the_duration_before_the_radio(tmp_path, capsys):
    argv = ["fly", "--uri", "radio://0/80/2M/E7E7E7E7E7", "--strategy", "flip-and-flap", "--pitch", "30",
            "--thrust", "0.447", "--duration", "1.5", "--kd", "1.2", "--arm-delay", "1.5", "-o", str(tmp_path / "r")]
    assert main(argv) == 2
    assert "--arm-delay 1.5 s: must be below --duration 1.5 s" in _one_error(capsys)
    assert not (tmp_path / "r").exists()


def test_that_fly_without_a_radio_exits_2_not_1_which_means_did_not_perch(tmp_path, capsys, monkeypatch):
    from host_tools.cli import fly
    from host_tools.radio.link import LinkError

    def no_dongle(req, out):
        raise LinkError(f"{req.uri}: Couldn't load link driver: Cannot find a Crazyradio Dongle")

    monkeypatch.setattr(fly, "run_trial", no_dongle)  # as cflib reports a machine without one
    argv = ["fly", "--uri", "radio://0/80/2M/E7E7E7E7E7", "--strategy", "flip-and-flap", "--pitch", "20",
            "--thrust", "0.45", "--duration", "1.0", "--kd", "1.5", "-o", str(tmp_path / "r")]
    assert main(argv) == 2
    assert "Cannot find a Crazyradio Dongle" in _one_error(capsys)


def test_that_sweep_refuses_an_out_folder_of_sim_recordings_unless_forced(tmp_path, capsys):
    out = tmp_path / "sim"
    assert main(["sim", "--strategy", "flip", "-o", str(out)]) == 0
    capsys.readouterr()
    sweep = ["sweep", "--speeds", "1", "--walls", "0", "--strategies", "flip", "--trials", "1", "--jobs", "1",
             "--plots", "none", "--no-progress", "--out", str(out)]
    assert main(sweep) == 2
    err = _one_error(capsys)
    assert "holds 3 entries (flip, flip-poses.png, flip.png) and no sweep" in err and "--force" in err
    assert not (out / "trials.csv").exists()
    assert main([*sweep, "--force"]) == 0
    capsys.readouterr()
    # the sweep's trials.csv beside the recordings is not taken for a cfclient log
    assert main(["analyze", str(out), "--json"]) == 0
    assert '"n": 1' in capsys.readouterr().out


def test_that_sims_summary_says_its_thrust_time_and_energy_count_from_the_impact(capsys):
    assert main(["sim", "--strategy", "flip-and-flap", "--v0", "1"]) == 0
    line = capsys.readouterr().out.strip()
    assert "after the impact: rear thrust on " in line and " s, motors' electrical energy " in line and line.endswith(" J")


def test_that_nan_samples_in_a_usd_log_are_warned_about_by_analyze(tmp_path, capsys):
    from host_tools.logs.usdlog import encode_usd

    types = ((3, "estAcceleration", (("acc.x", "f"), ("acc.y", "f"), ("acc.z", "f"))), (4, "g", (("gyro.y", "f"),)))
    recs = []
    for i in range(200):
        recs.append((3, 1000 * i, (float("nan") if i in (50, 51) else 0.0, 0.0, 1.0)))
        recs.append((4, 1000 * i + 1, (0.0,)))
    p = tmp_path / "nan.bin"
    p.write_bytes(encode_usd(types, recs))
    assert main(["analyze", str(p)]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"flipflap analyze: warning: {p}: acc.x has 2 non-finite samples (first nan at t = 0.050 s)",
                   f"flipflap analyze: warning: {p}: the non-finite samples of acc.x are read as the line between "
                   "their neighbours (one NaN would make every integral and maximum NaN)"]
    assert main(["log", "info", str(p)]) == 0  # reads nothing it does not show: no decoding, no warning
    assert capsys.readouterr().err == ""


def test_that_plot_names_the_file_whose_log_cannot_be_segmented(tmp_path, capsys):
    p = tmp_path / "motors-only.csv"
    p.write_text("Timestamp,motor.m1,motor.m2\n" + "".join(f"{10 * i},{1000 * i},{1000 * i}\n" for i in range(50)))
    assert main(["plot", str(p), "-o", str(tmp_path / "p.png")]) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err.startswith("flipflap plot: error: motors-only.csv (cfclient) has no signal 'acc.x'"), err
