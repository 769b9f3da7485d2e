"""`flipflap sweep` and `flipflap tune` refuse bad input with one line and exit 2, before any work."""

from __future__ import annotations

from pathlib import Path

import pytest

from host_tools.cli.commands import main
from host_tools.cli.sweep import parse_floats, print_table, speed_cell


def _refused(capsys: pytest.CaptureFixture[str], argv: list[str], message: str) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--speeds", ""], "--speeds is empty"),
        (["--speeds", "1,fast"], "speeds: 'fast' is not a number"),
        (["--speeds", "3:1:0.5"], "start:stop:step"),
        (["--walls", "0,-95"], "--walls: -95.0 deg out of range [-90, 90]"),
        (["--walls", ""], "--walls is empty"),
        (["--strategies", "flop"], "strategies: unknown 'flop'"),
        (["--trials", "0"], "trials: 0 trials per point, must be a positive integer"),
        (["--trials", "-2"], "must be a positive integer"),
        (["--jobs", "0"], "--jobs: 0, must be >= 1"),
        (["--plots", "gif"], "plots: unknown 'gif'"),
        (["--kp", "-1"], "kp: -1.0 must be a finite gain >= 0"),
        (["--impact-acc", "500"], "error: --impact-acc = 500.0 out of range"),
    ],
)
def test_that_bad_sweep_input_exits_2_with_one_line_and_writes_nothing(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str], message: str) -> None:
    out = tmp_path / "out"
    _refused(capsys, ["sweep", "--out", str(out), "--no-progress", *extra], message)
    assert not out.exists()


def test_that_an_unwritable_sweep_folder_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("")
    _refused(capsys, ["sweep", "--out", str(blocker / "out"), "--no-progress"], "output folder not writable")


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--wall", "100"], "--wall: 100.0 deg out of range [-90, 90]"),
        (["--budget", "10"], "budget: 10 trials"),
        (["--kd", "1"], "kd: '1' must be LO,HI"),
        (["--trials", "0"], "must be a positive integer"),
        (["--target", "1.5"], "target: 1.5"),
        (["--kd", "0.5,1e6"], "error: --kd = 1000000.0 out of range"),
    ],
)
def test_that_bad_tune_input_exits_2_with_one_line(
        capsys: pytest.CaptureFixture[str], extra: list[str], message: str) -> None:
    _refused(capsys, ["tune", "--no-progress", *extra], message)


def test_that_speed_lists_accept_ranges_and_lists() -> None:
    assert parse_floats("0.5:2:0.5,3", "speeds") == (0.5, 1.0, 1.5, 2.0, 3.0)
    assert parse_floats("1, 1.25", "speeds") == (1.0, 1.25)


def test_that_an_unknown_held_scatter_source_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _refused(capsys, ["sweep", "--out", str(tmp_path / "o"), "--hold", "battery"], "--hold: unknown source 'battery'")


@pytest.mark.parametrize("command", [["sweep", "--speeds", "1.5", "--walls", "0", "--trials", "1"],
                                     ["tune", "--budget", "300", "--trials", "1"]])
def test_that_an_unreachable_scheduler_exits_2_with_one_line_before_dask_connects(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], command: list[str], monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("distributed", reason="Dask is not installed (pip install 'flipflap[dask]')")
    from sim_harness.studies import dask_runner

    connects: list[object] = []  # Dask's own connect waits its whole timeout: it must not be reached
    monkeypatch.setattr(dask_runner, "Client", lambda address, *a, **k: connects.append(address))
    _refused(capsys, [*command, "--no-progress", "--out", str(tmp_path / "o"), "--scheduler", "tcp://127.0.0.1:9"],
             "scheduler tcp://127.0.0.1:9: connection refused")
    assert connects == [] and not (tmp_path / "o").exists()


def test_that_the_table_prints_censored_limits_without_a_fake_interval_and_no_fit_plainly() -> None:
    base = {"target": 0.9, "empirical_mps": None, "n_trials": 6, "n_boot": 50, "method": ""}
    assert speed_cell({**base, "censored": "above", "estimate_mps": 2.0, "ci_lo_mps": 2.0, "ci_hi_mps": 2.0}) == ">=2.00"
    # "<1.00 (1.00-1.19)" once read as a measured interval.
    assert speed_cell({**base, "censored": "below", "estimate_mps": 1.0, "ci_lo_mps": 1.0, "ci_hi_mps": 1.5}) \
        == "<1.00"
    assert speed_cell({**base, "censored": "never", "estimate_mps": None, "ci_lo_mps": None,
                       "ci_hi_mps": None}) == "not reached"
    assert speed_cell({**base, "censored": "nolimit", "estimate_mps": None, "ci_lo_mps": None,
                       "ci_hi_mps": None}) == "no fall"
    assert speed_cell({**base, "censored": "nofit", "estimate_mps": None, "ci_lo_mps": None,
                       "ci_hi_mps": None}) == "no fit (1 speed)"
    assert speed_cell({**base, "censored": "", "estimate_mps": 2.41, "ci_lo_mps": 2.29, "ci_hi_mps": 2.53}) \
        == "2.41 (2.29-2.53)"


def test_that_the_table_explains_its_censoring_marks_when_it_prints_one() -> None:
    import io

    from sim_harness.studies import envelope

    rows = [dict(point_index=i, trial_index=t, model="multilink", strategy="flip-and-flap", wall_alpha_deg=0.0,
                 kp=0.1, kd=1.5, leg_stiffness_scale=1.0, impact_acc_g=None, v_nominal_mps=v, v0_mps=v,
                 outcome="perched" if ok else "bounced")
            for i, (v, ok) in enumerate([(1.0, False), (2.0, True)]) for t in range(3)]
    summary = {"envelope": [c.as_dict() for c in envelope.case_envelopes(rows, n_boot=20)]}
    buf = io.StringIO()
    print_table(summary, buf)
    assert ">=2.00" in buf.getvalue() and "censored limits carry no interval" in buf.getvalue()


@pytest.mark.parametrize(
    "argv, message",
    [
        (["sweep", "--seed", "-1"], "--seed: -1, must be an integer >= 0"),
        (["tune", "--seed", "-1"], "--seed: -1, must be an integer >= 0"),
        (["tune", "--kp", "-1,1"], "--kp: [-1.0, 1.0] must satisfy 0 <= lo <= hi"),
        (["sweep", "--kp", "-1,1"], "kp: -1.0 must be a finite gain >= 0"),
        (["sweep", "--speeds", "1:1e9:1e-9"], "speeds: '1:1e9:1e-9' expands to 999,999,999,000,000,001 values, "
                                              "more than the 10,000 a list may hold"),
        (["sweep", "--speeds", "1:inf:1"], "speeds: '1:inf:1' is not a number or start:stop:step"),
        (["sweep", "--trials", "100000000"], "more than the 1,000,000 one sweep holds"),
        (["tune", "--budget", "100000000"], "budget: 100,000,000 trials, more than the 1,000,000 one tune holds"),
        (["tune", "--speeds", "2"], "speeds: 2 m/s alone; the ladder needs at least 2 speeds"),
    ],
)
def test_that_edge_input_to_sweep_and_tune_exits_2_in_one_line(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str], message: str,
        monkeypatch: pytest.MonkeyPatch) -> None:
    from sim_harness.studies import specs, sweep, tune

    made: list[object] = []  # counted, not timed: refused before the plan is expanded into trials

    def counting(*args: object, **kwargs: object) -> object:
        made.append(args)
        return specs.make_spec(*args, **kwargs)

    monkeypatch.setattr(sweep, "make_spec", counting)
    monkeypatch.setattr(tune, "make_spec", counting)
    _refused(capsys, [*argv, "--no-progress", "--out", str(tmp_path / "o")], message)
    assert len(made) <= 100 and not (tmp_path / "o").exists()  # at most one preflight spec per point


@pytest.mark.parametrize("command, defaults", [
    ("sweep", ["(default: 1:4:0.5)", "(default: 0,-30)", "(default: 20)", "(default: 0)", "(default: out/sweep)",
               "(default: png)", "(default: multilink)"]),
    ("tune", ["(default: 0,0.4)", "(default: 0.3,6)", "(default: 1:5:0.5)", "(default: 2000)", "(default: 10)",
              "(default: 0.9)", "(default: 61)"]),
])
def test_that_help_shows_the_defaults(capsys: pytest.CaptureFixture[str], command: str, defaults: list[str]) -> None:
    with pytest.raises(SystemExit) as done:
        main([command, "-h"])
    assert done.value.code == 0
    text = " ".join(capsys.readouterr().out.split())  # argparse wraps lines
    for d in defaults:
        assert d in text, d


@pytest.mark.parametrize("argv, message, internal", [
    (["sweep", "--impact-acc", "100"], "--impact-acc = 100.0 out of range", ("impactAcc_g", "point 0")),
    (["sweep", "--kd", "1e9"], "--kd = 1000000000.0 out of range", ("core param", "trial 0")),
    (["sweep", "--speeds", ","], "--speeds is empty", ("speeds_mps", "grid:")),
    (["tune", "--jobs", "0"], "--jobs: 0", ("error: jobs",)),
    (["tune", "--confirm", "-1"], "--confirm: -1", ("confirmation trials",)),
])
def test_that_sweep_and_tune_errors_name_the_flag_typed_not_an_internal_field(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str], message: str,
        internal: tuple[str, ...]) -> None:
    assert main([*argv, "--no-progress", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err
    assert not any(word in err[0] for word in internal), err
