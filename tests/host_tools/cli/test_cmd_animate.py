"""`flipflap animate` and `flipflap sim -o/--animate`: the pose strip's moments, the animation's frames
and size, MP4 only with ffmpeg, a flight log drawn from its pitch, one line for what cannot be drawn."""

from __future__ import annotations

import os
import stat
import sys

import numpy as np
import pytest

from core_support import require_core

require_core()

from host_tools.cli.commands import main  # noqa: E402
from host_tools.logs.logio import read_log, write_recording  # noqa: E402
from host_tools.plots.track import key_moments, track_from_log  # noqa: E402
from logs_fixtures import synthetic_trial  # noqa: E402

SHORT = ["--duration", "1.2"]  # contact at 0.8 s, the flip's apex at 1.02 s


@pytest.fixture(scope="module")
def simdir(tmp_path_factory):
    out = tmp_path_factory.mktemp("sim")
    # A perching and a detaching trial: the thigh at its rigid limit (with Table IV's thigh the 2 m/s
    # flip-and-flap trial over-rotates; tests/sim_harness/trial/test_trial_thigh.py).
    assert main(["sim", "--strategy", "both", "--v0", "2.0", "-o", str(out)]) == 0
    return out


def _moments(folder):
    tr = track_from_log(read_log(folder))
    return tr, key_moments(tr)


def test_that_the_perching_trials_pose_strip_shows_every_moment_of_the_story(simdir):
    assert (simdir / "flip-and-flap-poses.png").stat().st_size > 10_000
    tr, moments = _moments(simdir / "flip-and-flap")
    names = [m for m, _ in moments]
    t = dict(moments)
    assert names == ["approach", "contact", "catch", "apex", "flap start", "bottom of swing", "perched"]
    assert all(np.diff([tt for _, tt in moments]) >= 0)
    assert not tr.held[tr.index(t["approach"])] and tr.held[tr.index(t["contact"])] and tr.held[tr.index(t["perched"])]
    # The apex is the flip's highest pose (theta smallest), the bottom of the swing its lowest: theta
    # within 1 deg of its largest value between the flap's start and the perch, for the first time.
    # (At the paper's approach the 2 m/s flip rises from 60 deg at contact to about 48 deg.)
    rise = tr.theta_deg[tr.index(t["catch"]):tr.index(t["flap start"]) + 1]
    assert tr.theta_deg[tr.index(t["apex"])] == pytest.approx(np.min(rise), abs=1.0)
    # the paper's approach (0.447 N) and the 1 kHz cut: the 2 m/s flip rises about 10 deg
    assert tr.theta_deg[tr.index(t["apex"])] < tr.theta_deg[tr.index(t["contact"])] - 5.0
    swing = tr.theta_deg[tr.index(t["flap start"]):tr.index(t["perched"])]
    k = tr.index(t["bottom of swing"])
    assert 150.0 < tr.theta_deg[k] and tr.theta_deg[k] >= np.max(swing) - 1.0
    assert np.all(tr.theta_deg[tr.index(t["flap start"]):k] < np.max(swing) - 1.0)


def test_that_the_detaching_trials_pose_strip_ends_on_the_foot_letting_go(simdir):
    assert (simdir / "flip-poses.png").is_file()
    tr, moments = _moments(simdir / "flip")
    assert [m for m, _ in moments] == ["approach", "contact", "catch", "apex", "detached"]
    t_off = dict(moments)["detached"]
    assert t_off == pytest.approx(read_log(simdir / "flip").meta["metrics"]["detach_t_s"], abs=2e-3)
    assert not tr.held[tr.index(t_off)] and tr.held[tr.index(t_off - 0.002)]


def _gif(path):
    from PIL import Image

    with Image.open(path) as im:
        durations = []
        for k in range(im.n_frames):
            im.seek(k)
            durations.append(im.info["duration"])
        return im.n_frames, im.size, sum(durations) / 1000.0


def test_that_an_animation_has_a_frame_per_30th_of_a_second_at_real_speed_and_slowed(tmp_path, capsys):
    one = tmp_path / "one.gif"
    assert main(["sim", "--strategy", "flip-and-flap", *SHORT, "--animate", str(one)]) == 0
    n, size, played = _gif(one)
    assert n == 36 and size == (480, 560)  # 1.2 s at 30 fps, one 4.8 x 5.6 in panel at 100 dpi
    assert played == pytest.approx(1.2, abs=0.011)  # real time on the GIF's 10 ms clock
    both = tmp_path / "both.gif"
    assert main(["sim", "--strategy", "both", *SHORT, "--animate", str(both), "--slow", "2"]) == 0
    n, size, played = _gif(both)
    assert n == 72 and size == (960, 560) and played == pytest.approx(2.4, abs=0.011)
    assert "animation: " in capsys.readouterr().out


def test_that_mp4_without_ffmpeg_is_one_line_and_exit_2_before_anything_runs(tmp_path, capsys, monkeypatch, simdir):
    monkeypatch.setenv("PATH", str(tmp_path))  # no ffmpeg there
    for argv in (["sim", "--strategy", "flip", "-o", str(tmp_path / "o"), "--animate", str(tmp_path / "a.mp4")],
                 ["animate", str(simdir / "flip"), "-o", str(tmp_path / "a.mp4")]):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "ffmpeg" in err[0]
    assert not (tmp_path / "o").exists() and not (tmp_path / "a.mp4").exists()


def test_that_mp4_frames_are_piped_to_ffmpeg_at_the_figures_size(tmp_path, monkeypatch, simdir):
    # A stand-in ffmpeg that records how many bytes of raw RGBA frames it was sent.
    fake = tmp_path / "ffmpeg"
    fake.write_text(f"#!{sys.executable}\nimport sys\nn = len(sys.stdin.buffer.read())\n"
                    "open(sys.argv[-1], 'w').write(str(n) + ' ' + ' '.join(sys.argv[1:]))\n")
    fake.chmod(fake.stat().st_mode | stat.S_IXUSR)
    monkeypatch.setenv("PATH", f"{tmp_path}{os.pathsep}{os.environ['PATH']}")
    out = tmp_path / "a.mp4"
    assert main(["animate", str(simdir / "flip-and-flap"), "-o", str(out), "--slow", "1"]) == 0
    nbytes, *args = out.read_text().split()
    assert int(nbytes) == 120 * 480 * 560 * 4 and "480x560" in args and "30" in args


def _flight(tmp_path, drop=()):
    log = synthetic_trial()
    blocks = {b.name: {"t_s": b.t_s, **{k: v for k, v in b.values.items() if k not in drop}} for b in log.blocks}
    folder = tmp_path / "flight"
    write_recording(folder, {k: v for k, v in blocks.items() if len(v) > 1}, {}, log.events, source="fly")
    return folder


def test_that_a_flight_log_is_animated_beside_its_simulation_aligned_at_contact(tmp_path, simdir, capsys):
    out = tmp_path / "side.gif"
    assert main(["animate", str(_flight(tmp_path)), "--sim", str(simdir / "flip-and-flap"), "-o", str(out)]) == 0
    n, size, _ = _gif(out)
    # Aligned at contact: the flight (0..2.6 s, impact 0.85 s) and the simulation (0..4 s, contact 0.8 s)
    # span -0.85 s .. +3.2 s.
    assert size == (960, 560) and n == pytest.approx(round((0.85 + 3.2) * 30), abs=1)
    assert "wrote" in capsys.readouterr().out


def test_that_a_flight_log_without_pitch_says_so_in_one_line(tmp_path, capsys):
    folder = _flight(tmp_path, drop=("flipflap.pitch", "gyro.y", "stateEstimate.pitch", "flipflap.theta"))
    assert main(["animate", str(folder), "-o", str(tmp_path / "x.gif")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no pitch" in err[0]
    assert not (tmp_path / "x.gif").exists()


@pytest.mark.parametrize("argv, needle", [
    (["-o", "x.avi"], ".gif or .mp4"),
    (["-o", "x.gif", "--slow", "0.5"], "--slow"),
    (["-o", "x.png", "--sim", "SIM"], "--sim"),
])
def test_that_bad_animate_options_get_one_line_and_exit_2(argv, needle, simdir, tmp_path, capsys):
    argv = [a if a != "SIM" else str(simdir / "flip") for a in argv]
    argv = [str(tmp_path / a) if a.startswith("x.") else a for a in argv]
    assert main(["animate", str(simdir / "flip"), *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0]


def test_that_a_real_flight_log_without_a_maneuver_is_refused_in_one_line(tmp_path, capsys):
    from logs_fixtures import fixture

    # log30 is an ordinary flight ending in a landing: no wall, no foot, nothing to turn about.
    log = fixture("log30")
    out = tmp_path / "log30.gif"
    assert main(["animate", str(log), "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no maneuver" in err[0]
    assert not out.exists()


@pytest.mark.parametrize("where", ["/etc/passwd/x.gif", "/proc/x.gif"])
def test_that_an_unwritable_animation_is_one_line_and_exit_2(where, simdir, capsys):
    if os.path.isdir(where.rsplit("/", 2)[0] + "/") is False:
        pytest.skip(f"{where}: its top folder is absent on this system")
    assert main(["animate", str(simdir / "flip"), "-o", where, "--slow", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and where in err[0], err


def test_that_animate_and_sim_create_a_missing_output_folder_as_plot_does(simdir, tmp_path, capsys):
    out = tmp_path / "new" / "deeper" / "x.gif"
    assert main(["animate", str(simdir / "flip"), "-o", str(out)]) == 0
    assert out.stat().st_size > 1000
    out2 = tmp_path / "other" / "y.gif"
    assert main(["sim", "--strategy", "flip", *SHORT, "--animate", str(out2)]) == 0
    assert out2.stat().st_size > 1000
