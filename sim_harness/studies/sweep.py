"""Monte Carlo sweeps of the perching envelope: the plan, its checks, resume and the run.

A sweep is a grid of points (model, strategy, wall angle, nominal impact
speed, gains, leg stiffness scale, detector threshold) with N trials per
point. Each trial draws its own impact conditions from a `Scatter` of stated
distributions. Trials run in parallel; every finished trial is appended to
`trials.csv` at once, so an interrupted sweep keeps what it finished and a
rerun skips it. Reproducibility: see sim_harness.studies.specs.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator

from host_tools.errors import UsageError
from host_tools.folders import ensure_folder
from host_tools.names import STRATEGIES
from sim_harness.studies.envelope import sweep_summary
from sim_harness.studies.grid import SweepGrid, SweepPoint, grid_points
from sim_harness.studies.runner import Progress, Runner, WorkersLost, open_runner, say_interrupted
from sim_harness.studies.scatter import Nominal, Scatter
from sim_harness.studies.specs import MODELS, TrialFn, TrialOutcome, TrialSpec, make_spec, run_spec, validate_spec
from sim_harness.studies.table import SCHEMA, TrialTable, read_trials, resumable, trial_row, write_parquet

TRIALS_CSV = "trials.csv"
PLAN_JSON = "plan.json"
SUMMARY_JSON = "summary.json"
TRIALS_PARQUET = "trials.parquet"
# One sweep holds its rows in memory for the summary (about 1.5 KB each, measured): above this the
# plan is refused before anything is expanded. Split a larger study into several sweeps.
MAX_TRIALS = 1_000_000


@dataclass(frozen=True)
class SweepPlan:
    grid: SweepGrid
    trials: int
    seed: int = 0
    model: str = "multilink"
    scatter: Scatter = field(default_factory=Scatter)
    nominal: Nominal | None = None  # None: TrialConfig's defaults

    def fingerprint(self, nominal: Nominal) -> dict[str, Any]:
        """What must match for a rerun to resume (the trial count may grow)."""
        return {
            "schema": SCHEMA,
            "model": self.model,
            "seed": self.seed,
            "grid": self.grid.describe(),
            "scatter": self.scatter.describe(),
            "nominal": dataclasses.asdict(nominal),
        }


def validate_plan(plan: SweepPlan) -> None:
    """Every check that can fail before a trial runs; raises UsageError naming the field."""
    g = plan.grid
    if plan.model not in MODELS:
        raise UsageError(f"model: unknown {plan.model!r} (one of {', '.join(MODELS)})")
    if not isinstance(plan.trials, int) or plan.trials <= 0:
        raise UsageError(f"trials: {plan.trials} trials per point, must be a positive integer")
    validate_seed(plan.seed)
    for name in ("speeds_mps", "wall_angles_deg", "strategies", "kp", "kd",
                 "leg_stiffness_scale", "impact_acc_g"):
        if len(getattr(g, name)) == 0:
            raise UsageError(f"grid: {name} is empty, the sweep has no points")
    for v in g.speeds_mps:
        if not (math.isfinite(v) and 0.0 < v <= 20.0):
            raise UsageError(f"speeds: {v} m/s out of range (0, 20]")
    for a in g.wall_angles_deg:
        if not (math.isfinite(a) and -90.0 <= a <= 90.0):
            raise UsageError(f"wall angle: {a} deg out of range [-90, 90]")
    for s in g.strategies:
        if s not in STRATEGIES:
            raise UsageError(f"strategy: unknown {s!r} (one of {', '.join(STRATEGIES)})")
    for name in ("kp", "kd"):
        for v in getattr(g, name):
            if not (math.isfinite(v) and v >= 0.0):
                raise UsageError(f"{name}: {v} must be a finite gain >= 0")
    for v in g.leg_stiffness_scale:
        if not (math.isfinite(v) and v > 0.0):
            raise UsageError(f"leg stiffness scale: {v} must be > 0")
    for v in g.impact_acc_g:
        if v is not None and not (math.isfinite(v) and v > 0.0):
            raise UsageError(f"impact threshold: {v} g must be > 0")
    # An upper bound (flip-only points take one gain pair), counted without expanding the grid.
    points = math.prod(len(getattr(g, name)) for name in ("speeds_mps", "wall_angles_deg", "strategies", "kp",
                                                          "kd", "leg_stiffness_scale", "impact_acc_g"))
    if points * plan.trials > MAX_TRIALS:
        raise UsageError(f"trials: {plan.trials:,} per point x up to {points:,} points = {points * plan.trials:,} "
                         f"trials, more than the {MAX_TRIALS:,} one sweep holds; split the study into "
                         f"several sweeps")


def validate_seed(seed: Any) -> None:
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise UsageError(f"seed: {seed}, must be an integer >= 0")


@dataclass
class SweepRun:
    """What a sweep did: every row (resumed and new), counts and timing."""

    plan: SweepPlan
    points: list[SweepPoint]
    nominal: Nominal
    rows: list[dict[str, Any]]
    new_trials: int
    resumed_trials: int
    elapsed_s: float
    jobs: int  # worker processes, local or on the cluster
    complete: bool
    error: str = ""
    notes: list[str] = field(default_factory=list)

    @property
    def trials_per_s(self) -> float:
        return self.new_trials / self.elapsed_s if self.elapsed_s > 0 else math.nan


@dataclass(frozen=True)
class _Todo:
    """The trials still to run, drawn lazily in point order (a huge plan is never a list)."""

    plan: SweepPlan
    points: list[SweepPoint]
    nominal: Nominal
    done_keys: frozenset[tuple[int, int]]
    count: int

    def __iter__(self) -> Iterator[TrialSpec]:
        for p in self.points:
            for t in range(self.plan.trials):
                if (p.index, t) not in self.done_keys:
                    yield make_spec(p, t, self.plan.seed, self.plan.scatter, self.nominal)


def _prepare(plan: SweepPlan, out_dir: Path | None, preflight: Callable[[TrialSpec], None] | None,
             notes: list[str]) -> tuple[list[SweepPoint], Nominal, list[dict[str, Any]], _Todo, dict[str, Any]]:
    """Points, nominal, resumed rows, trials still to run and the fingerprint; UsageError on bad input."""
    nominal = plan.nominal if plan.nominal is not None else Nominal.from_trial_defaults()
    points = grid_points(plan.grid, plan.model)
    fingerprint = plan.fingerprint(nominal)

    existing: list[dict[str, Any]] = []
    if out_dir is not None:
        plan_path = out_dir / PLAN_JSON
        csv_path = out_dir / TRIALS_CSV
        if resumable(csv_path, plan_path, fingerprint, "sweep"):
            existing = read_trials(csv_path)
            extra = [r for r in existing if r["trial_index"] >= plan.trials]
            if extra:
                # A smaller --trials asks for a smaller study: the summary uses the first N per
                # point; the rows beyond stay in the table for a later, larger rerun.
                existing = [r for r in existing if r["trial_index"] < plan.trials]
                notes.append(f"{csv_path} holds up to {max(r['trial_index'] for r in extra) + 1} trials per "
                             f"point; this summary uses the first {plan.trials} ({len(extra)} rows beyond "
                             f"them stay in the table)")

    done_keys = frozenset((r["point_index"], r["trial_index"]) for r in existing)
    wanted = sum(1 for k in done_keys if k[1] < plan.trials and k[0] < len(points))
    todo = _Todo(plan, points, nominal, done_keys, len(points) * plan.trials - wanted)
    if preflight is not None:
        for spec in todo:
            preflight(spec)
    return points, nominal, existing, todo, fingerprint


def check_foreign(out_dir: Path, force: bool) -> None:
    """UsageError when out_dir holds files and no sweep's plan, unless force: a sweep's table there
    would sit beside what another command wrote (and resuming reads only its own folder)."""
    if force or not out_dir.is_dir() or (out_dir / PLAN_JSON).exists():
        return
    other = sorted(p.name for p in out_dir.iterdir())
    if other:
        raise UsageError(f"{out_dir}: holds {len(other)} entries ({', '.join(other[:3])}{' ...' if len(other) > 3 else ''}) "
                         "and no sweep; choose another --out or add --force (the sweep is written beside them)")


def run_sweep(plan: SweepPlan, out_dir: Path | None, jobs: int | None = None,
              trial_fn: TrialFn = run_spec, progress: bool = True,
              preflight: Callable[[TrialSpec], None] | None = None,
              scheduler: str | None = None, force: bool = False) -> SweepRun:
    """Validate, resume, run the missing trials, and write the summary.

    All validation (plan, folder, resume fingerprint, every trial's config
    through `preflight`, by default validate_spec for the real simulation)
    happens before the first trial. With out_dir None the sweep runs in
    memory only. `scheduler`: run on a Dask cluster instead of `jobs` local
    processes (runner.open_runner); the rows are the same. An out_dir that holds
    files but no sweep (a `sim -o` folder's recordings) is refused unless `force`.
    """
    if preflight is None and trial_fn is run_spec:
        preflight = validate_spec
    validate_plan(plan)
    jobs = jobs if jobs is not None else (os.cpu_count() or 1)
    if jobs <= 0:
        raise UsageError(f"jobs: {jobs}, must be >= 1")
    created = out_dir is not None and not out_dir.exists()
    if out_dir is not None:
        check_foreign(out_dir, force)
        ensure_folder(out_dir, str(out_dir))
    try:
        notes: list[str] = []
        points, nominal, existing, todo, fingerprint = _prepare(plan, out_dir, preflight, notes)
        runner = open_runner(jobs, scheduler, needs_core=trial_fn is run_spec)
    except UsageError:
        if created and out_dir is not None and not any(out_dir.iterdir()):
            out_dir.rmdir()  # refused input leaves no trace
        raise
    try:
        run = _run(plan, out_dir, runner, trial_fn, progress, points, nominal, existing, todo, fingerprint, notes)
    finally:
        runner.close()
    return run


def _run(plan: SweepPlan, out_dir: Path | None, runner: Runner, trial_fn: TrialFn, progress: bool,
         points: list[SweepPoint], nominal: Nominal, existing: list[dict[str, Any]], todo: _Todo,
         fingerprint: dict[str, Any], notes: list[str]) -> SweepRun:
    table: TrialTable | None = None
    if out_dir is not None:
        (out_dir / PLAN_JSON).write_text(json.dumps(fingerprint, indent=1, sort_keys=True) + "\n")
        table = TrialTable(out_dir / TRIALS_CSV)
    new_rows: list[dict[str, Any]] = []

    def on_done(spec: TrialSpec, out: TrialOutcome) -> None:
        row = trial_row(spec, out)
        if table is not None:
            table.append(row)
        new_rows.append(row)

    bar = Progress(todo.count, enabled=progress, where=runner.where)
    t0 = time.perf_counter()
    run = SweepRun(plan, points, nominal, existing, 0, len(existing), 0.0, runner.workers, False, notes=notes)
    try:
        runner.execute(todo, todo.count, trial_fn, on_done, bar)
        run.complete = True
    except WorkersLost as exc:
        run.error = f"{exc}; finished trials are kept, rerun to resume"
    except KeyboardInterrupt:
        if out_dir is not None:
            say_interrupted("sweep", len(new_rows), out_dir / TRIALS_CSV)
        raise
    finally:
        bar.close()
        if table is not None:
            table.close()
        run.elapsed_s = time.perf_counter() - t0
        run.new_trials = len(new_rows)
        # Estimates resample rows by position: put them in point order, not completion order.
        run.rows = sorted(existing + new_rows, key=lambda r: (r["point_index"], r["trial_index"]))
        if out_dir is not None:
            summary = sweep_summary(run)
            (out_dir / SUMMARY_JSON).write_text(json.dumps(summary, indent=1) + "\n")
    if out_dir is not None and run.complete:
        write_parquet(run.rows, out_dir / TRIALS_PARQUET)
    return run
