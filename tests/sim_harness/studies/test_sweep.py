"""The sweep runner against the deterministic double: seeds, resume, interrupts, bad input."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from host_tools.errors import UsageError
from sim_harness.studies import sweep
from sim_harness.studies.sweep import run_sweep
from sim_harness.studies.grid import SweepGrid, grid_points
from sim_harness.studies.runner import Progress
from sim_harness.studies.scatter import Scatter
from sim_harness.studies.specs import ERROR_OUTCOME, OUTCOMES, TrialSpec, make_spec
from sim_harness.studies.table import COLUMNS, _fmt, read_trials

import test_sweep_double as double
from test_sweep_double import NOMINAL, fake_trial, small_plan


def _key(row: dict) -> tuple:
    return (row["point_index"], row["trial_index"])


def _by_key(rows: list[dict]) -> dict:
    return {_key(r): r for r in rows}


def _same(a: dict, b: dict) -> bool:
    # NaN != NaN: compare the text the table stores.
    return all(_fmt(a[c]) == _fmt(b[c]) for c in COLUMNS)


def test_that_the_grid_is_the_product_of_its_axes_with_flip_only_taking_one_gain_pair() -> None:
    grid = SweepGrid(speeds_mps=(1.0, 2.0), wall_angles_deg=(0.0, -30.0), kp=(0.1, 0.2), kd=(1.0, 1.5, 2.0))
    points = grid_points(grid, "multilink")
    flap = [p for p in points if p.strategy == "flip-and-flap"]
    flip = [p for p in points if p.strategy == "flip"]
    assert len(flap) == 2 * 2 * 2 * 3
    assert len(flip) == 2 * 2
    assert [p.index for p in points] == list(range(len(points)))
    assert len({(p.case(), p.v_nominal_mps) for p in points}) == len(points)


def test_that_trial_draws_follow_the_stated_distributions() -> None:
    point = grid_points(small_plan().grid, "multilink")[0]
    specs = [make_spec(point, t, 3, Scatter(), NOMINAL) for t in range(2000)]
    dv = np.array([s.v0_mps - point.v_nominal_mps for s in specs])
    adhesion = np.array([s.adhesion_N for s in specs])
    thrust = np.array([s.thrust_scale for s in specs])
    assert abs(dv.mean()) < 0.01 and 0.09 < dv.std() < 0.11
    assert 0.5 <= adhesion.min() and adhesion.max() <= 1.5 and abs(adhesion.mean() - 1.0) < 0.02
    assert 0.85 <= thrust.min() and thrust.max() <= 1.0
    assert len({s.seed for s in specs}) == len(specs)


def test_that_no_scatter_puts_every_trial_at_the_nominal_conditions() -> None:
    point = grid_points(small_plan().grid, "multilink")[1]
    spec = make_spec(point, 5, 3, Scatter.none(), NOMINAL)
    assert spec.v0_mps == point.v_nominal_mps
    assert (spec.impact_pitch_deg, spec.adhesion_N, spec.motor_tau_up_s, spec.motor_tau_down_s) == (30.0, 1.0, 0.0125, 0.025)


def test_that_results_do_not_depend_on_the_job_count() -> None:
    plan = small_plan(trials=5)
    one = run_sweep(plan, None, jobs=1, trial_fn=fake_trial, progress=False)
    two = run_sweep(plan, None, jobs=2, trial_fn=fake_trial, progress=False)
    a, b = _by_key(one.rows), _by_key(two.rows)
    assert a.keys() == b.keys() and len(a) == len(grid_points(plan.grid, plan.model)) * 5
    assert all(_same(a[k], b[k]) for k in a)
    assert {r["outcome"] for r in one.rows} >= {"perched", "detached"}


def test_that_a_different_seed_gives_different_draws() -> None:
    a = run_sweep(small_plan(seed=1), None, jobs=1, trial_fn=fake_trial, progress=False)
    b = run_sweep(small_plan(seed=2), None, jobs=1, trial_fn=fake_trial, progress=False)
    assert [r["v0_mps"] for r in a.rows] != [r["v0_mps"] for r in b.rows]


def test_that_a_rerun_skips_finished_trials_and_more_trials_extend_every_point(tmp_path: Path) -> None:
    n_points = len(grid_points(small_plan().grid, "multilink"))
    first = run_sweep(small_plan(trials=3), tmp_path, jobs=1, trial_fn=fake_trial, progress=False)
    assert first.new_trials == 3 * n_points
    double.CALLS.clear()
    again = run_sweep(small_plan(trials=3), tmp_path, jobs=1, trial_fn=fake_trial, progress=False)
    assert again.new_trials == 0 and double.CALLS == []
    more = run_sweep(small_plan(trials=5), tmp_path, jobs=1, trial_fn=fake_trial, progress=False)
    assert more.new_trials == 2 * n_points
    assert sorted(double.CALLS) == sorted((p, t) for p in range(n_points) for t in (3, 4))
    fresh = run_sweep(small_plan(trials=5), None, jobs=1, trial_fn=fake_trial, progress=False)
    stored = _by_key(read_trials(tmp_path / sweep.TRIALS_CSV))
    assert stored.keys() == _by_key(fresh.rows).keys()
    assert all(_same(stored[k], r) for k, r in _by_key(fresh.rows).items())


def test_that_the_summary_states_the_distributions_and_counts(tmp_path: Path) -> None:
    run_sweep(small_plan(trials=4), tmp_path, jobs=1, trial_fn=fake_trial, progress=False)
    summary = json.loads((tmp_path / sweep.SUMMARY_JSON).read_text())
    assert summary["complete"] is True
    assert summary["scatter"]["adhesion_factor"] == {
        "dist": "normal", "mean": 1.0, "std": 0.15, "lo": 0.5, "hi": 1.5, "applies": "adhesion_N = nominal * x"}
    assert summary["trials_done"] == summary["trials_planned"] == 4 * len(summary["points"])
    assert sum(sum(p["outcomes"].values()) for p in summary["points"]) == summary["trials_done"]
    assert {c["strategy"] for c in summary["envelope"]} == {"flip", "flip-and-flap"}


def test_that_a_rerun_with_a_different_grid_is_refused_before_any_trial(tmp_path: Path) -> None:
    run_sweep(small_plan(trials=2), tmp_path, jobs=1, trial_fn=fake_trial, progress=False)
    double.CALLS.clear()
    with pytest.raises(UsageError, match="different sweep"):
        run_sweep(small_plan(trials=2, speeds_mps=(1.0, 2.5)), tmp_path, jobs=1, trial_fn=fake_trial,
                  progress=False)
    assert double.CALLS == []


def test_that_ctrl_c_keeps_every_finished_trial_and_a_rerun_completes(tmp_path: Path, ctrl_c: None) -> None:
    plan = small_plan(trials=3)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(plan, tmp_path, jobs=1, trial_fn=double.interrupting_trial, progress=False)
    kept = read_trials(tmp_path / sweep.TRIALS_CSV)
    # Points 0, 1 and trial 0 of point 2 finished before the interrupt, in order.
    assert sorted(_key(r) for r in kept) == [(p, t) for p in (0, 1) for t in range(3)] + [(2, 0)]
    assert json.loads((tmp_path / sweep.SUMMARY_JSON).read_text())["complete"] is False
    done = run_sweep(plan, tmp_path, jobs=1, trial_fn=fake_trial, progress=False)
    assert done.complete and done.resumed_trials == len(kept)
    ref = _by_key(run_sweep(plan, None, jobs=1, trial_fn=fake_trial, progress=False).rows)
    assert _by_key(done.rows).keys() == ref.keys()
    assert all(_same(r, ref[_key(r)]) for r in done.rows)


def test_that_ctrl_c_in_a_parallel_sweep_keeps_the_finished_trials(tmp_path: Path, ctrl_c: None) -> None:
    plan = small_plan(trials=3)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(plan, tmp_path, jobs=2, trial_fn=double.interrupting_trial, progress=False)
    kept = read_trials(tmp_path / sweep.TRIALS_CSV)
    ref = _by_key(run_sweep(plan, None, jobs=1, trial_fn=fake_trial, progress=False).rows)
    assert len(kept) < len(ref)
    assert all(_same(r, ref[_key(r)]) for r in kept)


def test_that_a_killed_worker_keeps_finished_trials_and_reports_it(tmp_path: Path) -> None:
    plan = small_plan(trials=3)
    res = run_sweep(plan, tmp_path, jobs=2, trial_fn=double.killing_trial, progress=False)
    assert not res.complete and "worker process died" in res.error
    kept = read_trials(tmp_path / sweep.TRIALS_CSV)
    ref = _by_key(run_sweep(plan, None, jobs=1, trial_fn=fake_trial, progress=False).rows)
    assert all(_same(r, ref[_key(r)]) for r in kept)
    done = run_sweep(plan, tmp_path, jobs=2, trial_fn=fake_trial, progress=False)
    assert done.complete and _by_key(done.rows).keys() == ref.keys()


def test_that_a_torn_last_line_is_cut_and_its_trial_rerun(tmp_path: Path) -> None:
    plan = small_plan(trials=2)
    run_sweep(plan, tmp_path, jobs=1, trial_fn=fake_trial, progress=False)
    path = tmp_path / sweep.TRIALS_CSV
    lines = path.read_bytes().splitlines(keepends=True)
    path.write_bytes(b"".join(lines[:-1]) + lines[-1][:10])
    done = run_sweep(plan, tmp_path, jobs=1, trial_fn=fake_trial, progress=False)
    assert done.new_trials == 1 and len(read_trials(path)) == len(lines) - 1


def test_that_a_raising_trial_is_recorded_as_an_error_outcome_not_a_dead_sweep() -> None:
    res = run_sweep(small_plan(trials=2), None, jobs=1, trial_fn=double.failing_trial, progress=False)
    errors = [r for r in res.rows if r["outcome"] == "error"]
    assert res.complete and len(errors) == 2 and "integrator blew up" in errors[0]["reason"]


@pytest.mark.parametrize(
    "plan, message",
    [
        (small_plan(speeds_mps=()), "speeds_mps is empty"),
        (small_plan(strategies=()), "strategies is empty"),
        (small_plan(wall_angles_deg=(0.0, -95.0)), r"wall angle: -95.0 deg out of range \[-90, 90\]"),
        (small_plan(trials=0), "must be a positive integer"),
        (small_plan(trials=-3), "must be a positive integer"),
        (small_plan(speeds_mps=(-1.0,)), "out of range"),
    ],
)
def test_that_bad_plans_are_refused_before_any_trial(tmp_path: Path, plan: sweep.SweepPlan, message: str) -> None:
    double.CALLS.clear()
    with pytest.raises(UsageError, match=message):
        run_sweep(plan, tmp_path / "out", jobs=1, trial_fn=fake_trial, progress=False)
    assert double.CALLS == [] and not (tmp_path / "out").exists()


def test_that_an_unwritable_output_folder_is_refused_before_any_trial(tmp_path: Path) -> None:
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    double.CALLS.clear()
    with pytest.raises(UsageError, match="not writable"):
        run_sweep(small_plan(), blocker / "out", jobs=1, trial_fn=fake_trial, progress=False)
    assert double.CALLS == []


def test_that_a_foreign_csv_is_refused_naming_the_file(tmp_path: Path) -> None:
    run_sweep(small_plan(trials=1), tmp_path, jobs=1, trial_fn=fake_trial, progress=False)
    (tmp_path / sweep.TRIALS_CSV).write_text("a,b\n1,2\n")
    with pytest.raises(UsageError, match="trials.csv: line 1"):
        run_sweep(small_plan(trials=1), tmp_path, jobs=1, trial_fn=fake_trial, progress=False)


def test_that_the_table_is_valid_csv_with_the_documented_columns(tmp_path: Path) -> None:
    run_sweep(small_plan(trials=2), tmp_path, jobs=2, trial_fn=fake_trial, progress=False)
    with open(tmp_path / sweep.TRIALS_CSV, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert tuple(rows[0].keys()) == COLUMNS
    assert {r["outcome"] for r in rows} <= set(OUTCOMES) | {ERROR_OUTCOME}


def test_that_the_progress_bar_reports_to_a_stream() -> None:
    import io

    buf = io.StringIO()
    bar = Progress(20, stream=buf)
    for _ in range(20):
        bar.update(1)
    bar.close()
    assert "20/20" in buf.getvalue() and buf.getvalue().count("\n") == 11


def test_that_the_first_progress_line_shows_no_infinite_eta() -> None:
    import io

    buf = io.StringIO()
    bar = Progress(20, stream=buf, label="tune")
    bar.update(0)  # tune's first stage: nothing reused, nothing run yet ("eta inf s")
    bar.close()
    assert "tune" in buf.getvalue() and "inf" not in buf.getvalue() and "eta    ? s" in buf.getvalue()


def test_that_the_summary_is_identical_whatever_the_job_count(tmp_path: Path) -> None:
    plan = small_plan(trials=6)
    run_sweep(plan, tmp_path / "one", jobs=1, trial_fn=fake_trial, progress=False)
    run_sweep(plan, tmp_path / "two", jobs=2, trial_fn=fake_trial, progress=False)
    a = json.loads((tmp_path / "one" / sweep.SUMMARY_JSON).read_text())
    b = json.loads((tmp_path / "two" / sweep.SUMMARY_JSON).read_text())
    for timing in ("jobs", "elapsed_s", "trials_per_s"):
        a.pop(timing), b.pop(timing)
    assert a == b


def test_that_the_table_is_also_written_as_parquet_when_pyarrow_is_installed(tmp_path: Path) -> None:
    pq = pytest.importorskip("pyarrow.parquet", reason="pyarrow is not installed (Parquet is optional)")
    run_sweep(small_plan(trials=2), tmp_path, jobs=1, trial_fn=fake_trial, progress=False)
    table = pq.read_table(tmp_path / sweep.TRIALS_PARQUET)
    assert table.num_rows == len(read_trials(tmp_path / sweep.TRIALS_CSV))
    assert tuple(table.column_names) == COLUMNS


def test_that_held_scatter_sources_stay_nominal_and_the_others_still_vary() -> None:
    point = grid_points(small_plan().grid, "multilink")[0]
    held = Scatter().without(["thrust_scale", "adhesion_factor"])
    specs = [make_spec(point, t, 3, held, NOMINAL) for t in range(50)]
    assert {s.thrust_scale for s in specs} == {1.0} and {s.adhesion_N for s in specs} == {1.0}
    assert len({s.v0_mps for s in specs}) == 50
    with pytest.raises(UsageError, match="scatter: unknown source 'battery'"):
        Scatter().without(["battery"])


def test_that_a_rerun_with_fewer_trials_summarises_the_first_n_and_keeps_the_rest(tmp_path: Path) -> None:
    n_points = len(grid_points(small_plan().grid, "multilink"))
    run_sweep(small_plan(trials=5), tmp_path, jobs=1, trial_fn=fake_trial, progress=False)
    smaller = run_sweep(small_plan(trials=3), tmp_path, jobs=1, trial_fn=fake_trial, progress=False)
    assert len(smaller.rows) == 3 * n_points and {r["trial_index"] for r in smaller.rows} == {0, 1, 2}
    summary = json.loads((tmp_path / sweep.SUMMARY_JSON).read_text())
    assert summary["trials_done"] == summary["trials_planned"] == 3 * n_points
    assert "holds up to 5 trials per point; this summary uses the first 3" in summary["notes"][0]
    ref = run_sweep(small_plan(trials=3), None, jobs=1, trial_fn=fake_trial, progress=False)
    assert [_key(r) for r in smaller.rows] == [_key(r) for r in ref.rows]
    assert len(read_trials(tmp_path / sweep.TRIALS_CSV)) == 5 * n_points  # nothing finished is lost


@pytest.mark.parametrize("trials, speeds", [(100_000_000, (1.0, 2.0, 3.0)), (40_000, tuple(range(1, 16)))])
def test_that_a_plan_too_large_to_hold_is_refused_before_anything_is_expanded(
        tmp_path: Path, trials: int, speeds: tuple, monkeypatch: pytest.MonkeyPatch) -> None:
    double.CALLS.clear()
    specs_made: list[object] = []  # counted, not timed: a refusal after expanding would still be quick here

    def counting_make_spec(*args: object, **kwargs: object) -> TrialSpec:
        specs_made.append(args)
        return make_spec(*args, **kwargs)

    monkeypatch.setattr(sweep, "make_spec", counting_make_spec)
    with pytest.raises(UsageError, match=r"more than the 1,000,000 one sweep holds"):
        run_sweep(small_plan(trials=trials, speeds_mps=tuple(map(float, speeds))), tmp_path / "o", jobs=1,
                  trial_fn=fake_trial, progress=False)
    assert specs_made == [] and double.CALLS == [] and not (tmp_path / "o").exists()


def test_that_a_negative_seed_is_refused_naming_the_flag() -> None:
    with pytest.raises(UsageError, match=r"^seed: -1, must be an integer >= 0$"):
        run_sweep(small_plan(seed=-1), None, jobs=1, trial_fn=fake_trial, progress=False)


def test_that_the_local_pool_keeps_a_bounded_window_of_work_in_flight() -> None:
    # A lazily drawn stream of specs: the pool may only ever have drawn a window ahead of what finished.
    from sim_harness.studies.runner import LocalPool

    point = grid_points(small_plan().grid, "multilink")[0]
    drawn, finished = [0], [0]

    def specs():  # type: ignore[no-untyped-def]
        for t in range(400):
            drawn[0] += 1
            assert drawn[0] - finished[0] <= 2 * 4 * 25, "the pool drew more than its window"
            yield make_spec(point, t, 1, Scatter(), NOMINAL)

    def on_done(spec, out):  # type: ignore[no-untyped-def]
        finished[0] += 1

    pool = LocalPool(2)
    try:
        pool.execute(specs(), 400, fake_trial, on_done, Progress(400, enabled=False))
    finally:
        pool.close()
    assert finished[0] == 400


def test_that_a_plan_that_is_not_a_json_object_is_refused_naming_the_file(tmp_path: Path) -> None:
    plan = small_plan(trials=1)
    run_sweep(plan, tmp_path, jobs=1, trial_fn=fake_trial, progress=False)
    (tmp_path / sweep.PLAN_JSON).write_text("[1]")
    with pytest.raises(UsageError, match="plan is not a JSON object"):
        run_sweep(plan, tmp_path, jobs=1, trial_fn=fake_trial, progress=False)
