"""`flipflap log info|convert`, `analyze`, `plot` through host_tools.cli.commands.main, and once as a process."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from host_tools.cli.commands import main
from host_tools.logs.logio import read_log, write_recording
from logs_fixtures import ALL_TYPES, PROJECT_ROOT, all_type_records, fixture, synthetic_trial
from host_tools.logs.usdlog import encode_usd


def _recording(tmp_path, name="trial", **kw):
    log = synthetic_trial(**kw)
    blocks = {b.name: {"t_s": b.t_s, **b.values} for b in log.blocks}
    return str(write_recording(tmp_path / name, blocks, log.meta, log.events, source="sim"))


def test_that_log_info_lists_event_types_rates_and_crc(capsys):
    assert main(["log", "info", str(fixture("log05"))]) == 0
    out = capsys.readouterr().out
    assert "CRC: valid" in out and "format v2, 27093 records" in out
    line = [x for x in out.splitlines() if "estAcceleration" in x][0]
    assert "11457 samples" in line and "acc.x, acc.y, acc.z" in line and "1007." in line


def test_that_log_info_json_is_one_object(capsys):
    assert main(["log", "info", str(fixture("log00")), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    ff = [b for b in doc["blocks"] if b["name"] == "fixedFrequency"][0]
    assert doc["crc"] == "valid" and ff["samples"] == 2500 and "stateEstimate.pitch" in ff["variables"]


def test_that_a_crc_mismatch_exits_2_with_one_line_unless_ignored(tmp_path, capsys):
    data = bytearray(encode_usd(ALL_TYPES, all_type_records()))
    data[-20] ^= 0xFF
    p = tmp_path / "bad.bin"
    p.write_bytes(bytes(data))
    assert main(["log", "info", str(p)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "CRC mismatch" in err[0] and f"offset {len(data) - 4}" in err[0]
    assert main(["log", "info", str(p), "--ignore-crc"]) == 0
    cap = capsys.readouterr()
    assert "mismatch (ignored)" in cap.out and "warning:" in cap.err


def test_that_a_cut_file_is_read_with_a_warning_on_stderr(tmp_path, capsys):
    p = tmp_path / "cut.bin"
    p.write_bytes(encode_usd(ALL_TYPES, all_type_records(), trailer=False)[:-3])
    assert main(["log", "info", str(p)]) == 0
    cap = capsys.readouterr()
    assert "file cut off" in cap.err and cap.err.count("\n") == 1


@pytest.mark.parametrize("to,name", [("npz", "out.npz"), ("csv", "out")])
def test_that_convert_writes_a_log_that_reads_back_equal(tmp_path, capsys, to, name):
    src = fixture("log05")
    out = tmp_path / name
    assert main(["log", "convert", str(src), "--to", to, "-o", str(out)]) == 0
    a, b = read_log(src), read_log(out)
    assert a.names == b.names
    for n in a.names:
        assert np.array_equal(a.signal(n)[1], b.signal(n)[1])
    assert "wrote" in capsys.readouterr().out


def test_that_convert_never_overwrites_without_force(tmp_path, capsys):
    out = tmp_path / "x.npz"
    out.write_bytes(b"keep me")
    assert main(["log", "convert", str(fixture("log05")), "--to", "npz", "-o", str(out)]) == 2
    assert out.read_bytes() == b"keep me" and "exists" in capsys.readouterr().err


def test_that_analyze_prints_phases_and_metrics(tmp_path, capsys):
    rec = _recording(tmp_path)
    assert main(["analyze", rec]) == 0
    out = capsys.readouterr().out
    assert "perched" in out and "impact speed     2.25 m/s" in out and "[phases from logged phase]" in out


def test_that_analyze_json_summarises_many_trials_with_a_wilson_interval(tmp_path, capsys):
    files = [_recording(tmp_path, "a"), _recording(tmp_path, "b", outcome="detached", with_app=False)]
    assert main(["analyze", *files, "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["perched"] == 1 and doc["n"] == 2 and 0 < doc["perch_rate_ci95"][0] < 0.5
    assert [t["metrics"]["outcome"] for t in doc["trials"]] == ["perched", "detached"]


def test_that_plot_writes_a_png_with_a_sim_over_the_flight(tmp_path, capsys):
    out = tmp_path / "p.png"
    rec = _recording(tmp_path)
    sim = _recording(tmp_path, "sim", with_app=False, rate_hz=500)
    assert main(["plot", rec, "--sim", sim, "-o", str(out)]) == 0
    assert out.read_bytes()[:4] == b"\x89PNG"


def test_that_plot_success_over_trials_writes_an_svg(tmp_path):
    files = [_recording(tmp_path, f"t{i}", outcome="perched" if i % 2 else "detached") for i in range(4)]
    out = tmp_path / "s.svg"
    assert main(["plot", *files, "--kind", "success", "-o", str(out)]) == 0
    assert b"<svg" in out.read_bytes()[:500]


def test_that_plot_refuses_an_unknown_extension(tmp_path, capsys):
    assert main(["plot", _recording(tmp_path), "-o", str(tmp_path / "p.jpg")]) == 2
    assert ".png or .svg" in capsys.readouterr().err


def test_that_a_missing_file_is_one_line_and_exit_2(tmp_path, capsys):
    assert main(["analyze", str(tmp_path / "nope")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no such file" in err


def test_that_the_installed_command_runs_log_info_as_a_process(tmp_path):
    p = tmp_path / "bad.bin"
    p.write_bytes(b"\xbc\x07\x00")
    r = subprocess.run([sys.executable, "-m", "host_tools.cli.commands", "log", "info", str(p)], cwd=PROJECT_ROOT,
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.strip() == f"flipflap log: error: {p}: offset 1: unknown format version 7 (this reader knows 1 and 2)"


def test_that_log_info_names_the_phase_of_each_phase_marker(tmp_path, capsys):
    from host_tools.logs.flightlog import Event
    from host_tools.names import USD_PHASE_EVENT

    log = synthetic_trial()
    blocks = {b.name: {"t_s": b.t_s, **b.values} for b in log.blocks}
    events = (Event(0.5, USD_PHASE_EVENT, {"phase": 4, "tick": 50}), Event(0.6, "other", {"phase": 4}))
    rec = write_recording(tmp_path / "rec", blocks, log.meta, events, source="sim")
    assert main(["log", "info", str(rec)]) == 0
    out = capsys.readouterr().out
    assert f"{USD_PHASE_EVENT}  phase=4 (flap) tick=50" in out
    assert "other  phase=4\n" in out  # only phase markers get a name


def test_that_a_success_plot_of_a_log_with_nan_imu_names_the_file_in_one_line(tmp_path, capsys):
    cols = ["acc.x", "acc.y", "acc.z", "gyro.y", "stateEstimate.pitch", "flipflap.phase"]
    rows = [f"{10 * i},nan,0,1,nan,nan,{1 if i < 50 else 3}" for i in range(100)]
    p = tmp_path / "nan.csv"
    p.write_text("Timestamp," + ",".join(cols) + "\n" + "\n".join(rows) + "\n")
    assert main(["plot", "--kind", "success", str(p), "-o", str(tmp_path / "s.png")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    errors = [line for line in err if ": error: " in line]
    assert errors == ["flipflap plot: error: none of the 1 logs holds a trial with a known impact speed "
                      "(1 trial without one): nothing to plot"]
    off = [line for line in err if f"{p}: left off the speed axis, its impact speed is not finite (nan)" in line]
    assert len(off) == 1
    assert all("non-finite samples" in line for line in err if line not in errors + off)  # the NaNs were warned of
    assert not (tmp_path / "s.png").exists()


def test_that_analyze_says_a_log_without_a_maneuver_holds_no_trial(capsys):
    assert main(["analyze", str(fixture("log05")), str(fixture("log30"))]) == 0
    out = capsys.readouterr().out
    assert "log05: no trial: no deceleration along body x above 1.5 g" in out
    assert "log30: no trial: no deceleration along body x above 1.5 g (the largest: 0.37 g)" in out
    assert "impact speed" not in out and "no trial in any of the 2 logs" in out


def test_that_success_plots_leave_out_logs_that_hold_no_trial(tmp_path, capsys):
    files = [_recording(tmp_path, "a"), str(fixture("log30"))]
    assert main(["plot", "--kind", "success", *files, "-o", str(tmp_path / "s.png")]) == 0
    assert "log30: left out, no trial" in capsys.readouterr().err
    assert main(["plot", "--kind", "success", str(fixture("log30")), "-o", str(tmp_path / "t.png")]) == 2
    assert "none of the 1 logs holds a trial" in capsys.readouterr().err


def test_that_analyze_reads_a_cfclient_log_of_acc_and_gyro_y_and_says_what_it_could_not_compute(tmp_path, capsys):
    log = synthetic_trial(with_app=False)
    t = log.signal("acc.x")[0]
    cols = ("acc.x", "acc.y", "acc.z", "gyro.y")
    rows = [f"{int(round(1000 * t[i]))}," + ",".join(f"{log.signal(c)[1][i]:.6g}" for c in cols) for i in range(t.size)]
    p = tmp_path / "cf.csv"
    p.write_text("Timestamp," + ",".join(cols) + "\n" + "\n".join(rows) + "\n")
    assert main(["analyze", str(p)]) == 0
    out = capsys.readouterr().out
    assert f"{p}: perched  [phases from imu]" in out
    assert ("not computed     impact speed (needs stateEstimate.pitch or flipflap.pitch: the pitch projects "
            "the accelerometer onto the horizontal, and gyro.y gives only its change); flip apex theta "
            "(needs flipflap.theta); thrust on (needs flipflap.flapThrust") in out
    # level was once assumed instead: 3.75 m/s for this 2.0 m/s trial
    assert "impact speed     n/a" in out and "0 deg assumed" not in out


def test_that_analyze_of_a_sim_output_folder_finds_the_trials_inside(tmp_path, capsys):
    _recording(tmp_path / "run", "flip-and-flap")
    _recording(tmp_path / "run", "flip", outcome="detached", with_app=False)
    (tmp_path / "run" / "flip.png").write_bytes(b"\x89PNG")
    assert main(["analyze", str(tmp_path / "run"), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert [t["file"].rsplit("/", 1)[1] for t in doc["trials"]] == ["flip", "flip-and-flap"]
    assert doc["n"] == 2 and doc["perched"] == 1


def test_that_a_simulated_trial_has_one_outcome_name_in_analyze(tmp_path, capsys):
    log = synthetic_trial("detached")
    blocks = {b.name: {"t_s": b.t_s, **b.values} for b in log.blocks}
    rec = write_recording(tmp_path / "flip", blocks, {"outcome": "detached", "reason": "the magnet let go"},
                          log.events, source="sim")
    assert main(["analyze", str(rec)]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert first.startswith(f"{rec}: detached (the app aborted: flap_timeout)")
    assert " abort " not in first


def _read_only(monkeypatch, module, name):
    import errno

    def refuse(*args, **kwargs):
        raise OSError(errno.EROFS, "Read-only file system", str(args[1] if len(args) > 1 else args[0]))

    monkeypatch.setattr(module, name, refuse)


def test_that_convert_to_a_read_only_folder_is_one_line_and_exit_2(tmp_path, capsys, monkeypatch):
    import host_tools.cli.log as cli_log

    _read_only(monkeypatch, cli_log, "write_npz")
    assert main(["log", "convert", str(_recording(tmp_path)), "--to", "npz", "-o", str(tmp_path / "x.npz")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Read-only file system" in err and "x.npz" in err


def test_that_plot_to_a_read_only_folder_is_one_line_and_exit_2(tmp_path, capsys, monkeypatch):
    from matplotlib.figure import Figure

    _read_only(monkeypatch, Figure, "savefig")
    assert main(["plot", _recording(tmp_path), "-o", str(tmp_path / "p.png")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "p.png: cannot write (Read-only file system)" in err


def test_that_plot_creates_a_missing_output_folder(tmp_path, capsys):
    out = tmp_path / "new" / "dir" / "p.png"
    assert main(["plot", _recording(tmp_path), "-o", str(out)]) == 0
    assert out.read_bytes()[:4] == b"\x89PNG"


def test_that_plot_under_a_file_is_one_line_and_exit_2(tmp_path, capsys):
    (tmp_path / "f").write_text("x")
    assert main(["plot", _recording(tmp_path), "-o", str(tmp_path / "f" / "p.png")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "cannot write" in err


def test_that_flipflap_prints_its_version(capsys):
    from importlib.metadata import version

    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0 and capsys.readouterr().out == f"flipflap {version('flipflap')}\n"


def test_that_plot_sim_takes_a_sim_output_folder_and_overlays_each_trial_inside(tmp_path, capsys):
    import matplotlib.figure

    _recording(tmp_path / "run", "flip-and-flap")
    _recording(tmp_path / "run", "flip", outcome="detached")
    seen = {}
    real = matplotlib.figure.Figure.savefig

    def keep(fig, *a, **k):
        seen["title"] = fig._suptitle.get_text()
        return real(fig, *a, **k)

    matplotlib.figure.Figure.savefig = keep
    try:
        assert main(["plot", _recording(tmp_path), "--sim", str(tmp_path / "run"), "-o", str(tmp_path / "p.png")]) == 0
    finally:
        matplotlib.figure.Figure.savefig = real
    assert "simulation flip: detached" in seen["title"] and "simulation flip-and-flap: perched" in seen["title"]


def test_that_plot_under_a_file_names_the_file_as_not_a_folder(tmp_path, capsys):
    blocker = tmp_path / "afile"
    blocker.write_text("x")
    assert main(["plot", _recording(tmp_path), "-o", str(blocker / "x.png")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "is not a folder" in err[0] and "File exists" not in err[0], err


def test_that_the_plots_table_name_is_the_sweeps():
    from host_tools.cli import plot
    from sim_harness.studies import sweep

    assert plot.TRIALS_CSV == sweep.TRIALS_CSV


def _legend_texts(fig):
    return [t.get_text() for ax in fig.axes for leg in [ax.get_legend()] if leg for t in leg.get_texts()]


def test_that_success_plots_draw_one_curve_per_strategy_and_overlay_two_sweeps(tmp_path, capsys, monkeypatch):
    import matplotlib.pyplot as plt

    from host_tools.cli import plot

    for name, extra in (("default", []), ("tuned", ["--kd", "0.5"])):
        assert main(["sweep", "--speeds", "1,2", "--walls", "0", "--trials", "2", "--jobs", "1", "--plots", "none",
                     "--no-progress", "--out", str(tmp_path / name), *extra]) == 0
    figs = []
    monkeypatch.setattr(plot, "save_figure", lambda fig, out: figs.append(fig) or out)
    assert main(["plot", "--kind", "success", str(tmp_path / "default"), str(tmp_path / "tuned" / "trials.csv"),
                 "-o", str(tmp_path / "s.png")]) == 0
    assert _legend_texts(figs[0]) == [
        "default: flip, wall 0 deg, 4 trials (95 % Wilson)", "default: flip-and-flap, wall 0 deg, 4 trials (95 % Wilson)",
        "tuned: flip, wall 0 deg, 4 trials (95 % Wilson)", "tuned: flip-and-flap, wall 0 deg, 4 trials (95 % Wilson)"]
    # Binned by the nominal speeds, one bin each: the scattered v0 around 1 and 2 m/s never splits one.
    counts = sorted({t.get_text() for t in figs[0].axes[0].texts if "/" in t.get_text()})
    assert counts and all(t.endswith("/2") for t in counts), counts
    plt.close("all")


def test_that_analyze_groups_a_folder_of_both_strategies_instead_of_pooling_them(tmp_path, capsys):
    out = tmp_path / "sim"
    assert main(["sim", "--strategy", "both", "--v0", "2", "-o", str(out)]) == 0
    capsys.readouterr()
    assert main(["analyze", str(out)]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[-2].startswith("flip, 2 m/s, wall 0 deg: perched 0/1")
    assert lines[-1].startswith("flip-and-flap, 2 m/s, wall 0 deg: perched 1/1")
    assert main(["analyze", str(out), "--json"]) == 0
    groups = json.loads(capsys.readouterr().out)["groups"]
    assert [(g["strategy"], g["v0_mps"], g["wall_deg"], g["perched"], g["n"]) for g in groups] == [
        ("flip", 2.0, 0.0, 0, 1), ("flip-and-flap", 2.0, 0.0, 1, 1)]


def test_that_multi_log_plots_name_each_trace_by_folder_and_v0_and_draw_sims_dashed(tmp_path, capsys, monkeypatch):
    import matplotlib.pyplot as plt

    from host_tools.cli import plot

    for v0 in ("1", "2"):
        assert main(["sim", "--strategy", "flip-and-flap", "--v0", v0, "-o", str(tmp_path / f"v{v0}")]) == 0
    figs = []
    monkeypatch.setattr(plot, "save_figure", lambda fig, out: figs.append(fig) or out)
    assert main(["plot", str(tmp_path / "v1" / "flip-and-flap"), str(tmp_path / "v2" / "flip-and-flap"),
                 "--sim", str(tmp_path / "v2" / "flip-and-flap"), "-o", str(tmp_path / "p.png")]) == 0
    fig = figs[0]
    labels = [line.get_label() for line in fig.axes[0].get_lines() if not line.get_label().startswith("_")]
    assert any(lab.startswith("v1/flip-and-flap (v0 1 m/s): ") for lab in labels)
    assert any(lab.startswith("v2/flip-and-flap (v0 2 m/s)") for lab in labels)
    assert not any("-0.000 s" in lab for lab in labels)
    sims = [line for line in fig.axes[0].get_lines() if line.get_label().startswith("simulation ")]
    flights = [line for line in fig.axes[0].get_lines() if line.get_label().startswith("v")]
    assert sims and all(line.get_linestyle() == "--" for line in sims)
    assert all(line.get_linestyle() != "--" for line in flights)
    plt.close("all")
