"""A small sweep and a small tune on the real simulation (sim_harness.trial.run.run_trial)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from host_tools.cbuild import CompilerMissingError
from sim_harness.studies import sweep
from sim_harness.studies.sweep import SweepPlan, run_sweep
from sim_harness.studies.grid import SweepGrid
from sim_harness.studies.specs import ERROR_OUTCOME, OUTCOMES
from sim_harness.studies.table import read_trials



def _run_trial_works() -> str:
    # Only a machine without a C compiler skips: a broken build or loop fails these tests.
    try:
        from sim_harness.core import _ffcore  # noqa: F401
    except CompilerMissingError as exc:
        return str(exc)
    return ""


_WHY = _run_trial_works()
needs_run_trial = pytest.mark.skipif(bool(_WHY), reason=f"sim_harness.trial.run.run_trial does not run yet ({_WHY})")


def _plan() -> SweepPlan:
    grid = SweepGrid(speeds_mps=(1.0, 3.0), wall_angles_deg=(0.0, -30.0))
    return SweepPlan(grid, trials=2, seed=11, model="multilink")


@needs_run_trial
def test_that_a_real_sweep_runs_every_trial_the_same_on_one_and_two_jobs(tmp_path: Path) -> None:
    one = run_sweep(_plan(), tmp_path / "one", jobs=1, progress=False)
    two = run_sweep(_plan(), tmp_path / "two", jobs=2, progress=False)
    assert one.complete and two.complete and len(one.rows) == 2 * 2 * 2 * 2
    assert [r for r in one.rows if r["outcome"] == ERROR_OUTCOME] == []
    assert {r["outcome"] for r in one.rows} <= set(OUTCOMES)
    key = lambda r: (r["point_index"], r["trial_index"], r["outcome"], r["reason"])  # noqa: E731
    assert sorted(map(key, one.rows)) == sorted(map(key, two.rows))
    summary = json.loads((tmp_path / "one" / sweep.SUMMARY_JSON).read_text())
    assert summary["nominal"]["adhesion_N"] > 0 and len(summary["envelope"]) == 4


def test_that_a_bad_gain_is_refused_before_the_first_real_trial(tmp_path: Path) -> None:
    from host_tools.errors import UsageError

    plan = SweepPlan(SweepGrid(speeds_mps=(1.0,), strategies=("flip-and-flap",), kd=(1e9,)), trials=1)
    with pytest.raises(UsageError, match="kd"):
        run_sweep(plan, tmp_path, jobs=1, progress=False)
    assert not (tmp_path / sweep.TRIALS_CSV).exists()


@needs_run_trial
def test_that_ctrl_c_on_the_command_keeps_finished_trials_and_a_rerun_resumes(tmp_path: Path) -> None:
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "sweep"
    argv = [sys.executable, "-m", "host_tools.cli.commands", "sweep", "--speeds", "1,2", "--walls", "0",
            "--trials", "10", "--jobs", "2", "--out", str(out), "--plots", "none", "--no-progress"]
    from ctrl_c import child_hears_ctrl_c

    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=child_hears_ctrl_c)
    csv_path = out / sweep.TRIALS_CSV
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None:
        if csv_path.exists() and len(csv_path.read_text().splitlines()) >= 4:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    kept = read_trials(csv_path)
    if proc.returncode == 0:
        pytest.skip("the sweep finished before the interrupt arrived")
    assert proc.returncode == 130 and "interrupted" in err
    assert 3 <= len(kept) < 40
    done = subprocess.run(argv, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert f"{40 - len(kept)} new, {len(kept)} resumed" in done.stdout
    assert len(read_trials(csv_path)) == 40


@needs_run_trial
def test_that_a_small_real_tune_reports_its_optimum_within_budget(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from host_tools.cli.commands import main

    argv = ["tune", "--wall", "-30", "--speeds", "1,2", "--trials", "2", "--points-per-axis", "2",
            "--budget", "30", "--confirm", "4", "--jobs", "2", "--no-progress", "--json", "--out", str(tmp_path)]
    assert main(argv) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["trials_used"] <= 30
    # A confirmation needs a speed that met the target; otherwise tune says so.
    if summary["met_target"]:
        assert summary["confirmation"]["n"] == 4
    else:
        assert summary["confirmation"]["n"] == 0 and "nothing met the target" in summary["notes"][0]
    assert 0.0 <= summary["best"]["kp"] <= 0.4 and 0.3 <= summary["best"]["kd"] <= 6.0
    assert json.loads((tmp_path / "tune.json").read_text()) == summary
    assert len(read_trials(tmp_path / "tune_trials.csv")) == summary["trials_used"]
