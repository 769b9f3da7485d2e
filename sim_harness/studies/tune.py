"""Gain search: the highest impact speed perched with at least `target` success on one wall.

A candidate (kp, kd [, leg stiffness scale, detector threshold]) is scored by
its maximum perch speed at the target probability (sim_harness.studies.envelope),
measured on a fixed speed ladder with `trials` trials per speed. The search is
successive halving: a coarse grid over the bounds (kp linear, the others
logarithmic), then stages that keep the candidates indistinguishable from the
best (at most half) and add refinements halving the spacing around it, each
stage on fresh draws, so a lucky sample picks a winner but never confirms it.
Inside a stage every candidate sees the same scatter draws at the same ladder
speed (common random numbers), so candidates are compared paired: a one-sided
exact McNemar test of the best against each other candidate on their shared
draws at and above the best's peak speed, Holm's step-down across candidates
(family-wise 5 %); those it cannot separate are reported. The claim is the
confirmation's: fresh draws at the lower end of the winner's interval, and
`met_target` only when their one-sided 95 % lower bound (Clopper-Pearson) is at
or above the target, a single test on data that did not choose the winner, so
the false-"met" rate is at most 5 % however many candidates were searched.
An optimum on a search bound is flagged.
"""

from __future__ import annotations

import itertools
import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
from scipy.stats import binom

from host_tools.analysis.stats import wilson_interval
from host_tools.errors import UsageError
from host_tools.folders import ensure_folder
from sim_harness.studies.envelope import lower_bound, max_perch_speed
from sim_harness.studies.grid import SweepPoint
from sim_harness.studies.runner import Progress, Runner, open_runner, say_interrupted
from sim_harness.studies.scatter import Nominal, Scatter
from sim_harness.studies.specs import MODELS, TrialFn, TrialOutcome, TrialSpec, make_spec, run_spec, validate_spec
from sim_harness.studies.sweep import MAX_TRIALS, validate_seed
from sim_harness.studies.table import TrialTable, read_trials, resumable, trial_row


DIMENSIONS: tuple[str, ...] = ("kp", "kd", "leg_stiffness_scale", "impact_acc_g")
# Confirmation draws live on their own seed stream, apart from every ladder speed (whose seed key is
# (its speed in mm/s, at most 20,000; the stage)).
CONFIRM_SEED_KEY = 1_000_000
FAMILY_ALPHA = 0.05  # Holm's family-wise level for "distinguishable from the best"
# The ladder is extended down to this speed at most, and up to the sweep's limit (validate_plan).
LADDER_FLOOR_MPS = 0.05
LADDER_CEILING_MPS = 20.0
TUNE_PLAN_JSON = "tune_plan.json"
TUNE_TRIALS_CSV = "tune_trials.csv"
TUNE_JSON = "tune.json"


@dataclass(frozen=True)
class TuneSpace:
    """Bounds of the search. A None range keeps that setting at its default (not searched)."""

    kp: tuple[float, float] = (0.0, 0.4)  # N/rad, searched on a linear scale (0 allowed)
    kd: tuple[float, float] = (0.3, 6.0)  # N s/rad, log scale
    leg_stiffness_scale: tuple[float, float] | None = None  # log scale
    impact_acc_g: tuple[float, float] | None = None  # g, log scale

    def searched(self) -> list[str]:
        return [d for d in DIMENSIONS if getattr(self, d) is not None]


@dataclass(frozen=True)
class TunePlan:
    wall_alpha_deg: float = 0.0
    space: TuneSpace = field(default_factory=TuneSpace)
    speeds_mps: tuple[float, ...] = (1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5, 5.0)
    trials: int = 10  # per candidate and ladder speed
    budget: int = 2000  # trials in all, confirmation included
    target: float = 0.9
    points_per_axis: int = 3
    confirm_trials: int = 61  # the fewest trials with which 2 failures still show 90 % at 95 % (59/61)
    seed: int = 0
    model: str = "multilink"
    strategy: str = "flip-and-flap"
    scatter: Scatter = field(default_factory=Scatter)
    nominal: Nominal | None = None  # None: the trial model's defaults
    # (kp, kd) where kp or kd is not searched; None: the core's defaults.
    base_gains: tuple[float, float] | None = None


@dataclass(frozen=True)
class Candidate:
    kp: float
    kd: float
    leg_stiffness_scale: float
    impact_acc_g: float | None
    stage: int
    v_target_mps: float
    censored: str
    perched: int
    n: int
    peak_mps: float | None = None  # its tested speed with the highest perch rate
    peak_rate: float = 0.0

    def met(self) -> bool:
        """A falling-side limit at the target, inside the ladder or above it."""
        return self.censored in ("", "above")

    def gains(self) -> tuple:
        return (self.kp, self.kd, self.leg_stiffness_scale, self.impact_acc_g)


@dataclass
class TuneResult:
    plan: TunePlan
    best: Candidate
    runner_up: Candidate | None
    v_target_ci_mps: tuple[float, float]
    margin_mps: float | None  # best minus runner-up maximum speed
    confirm_speed_mps: float
    confirm_perched: int
    confirm_n: int
    confirm_ci: tuple[float, float]
    candidates: list[Candidate]
    trials_used: int
    rows: list[dict[str, Any]]
    ladder_mps: tuple[float, ...] = ()  # the ladder as searched (extended to bracket the optimum)
    met_target: bool = True  # the confirmation's one-sided 95 % lower bound is at or above the target
    notes: tuple[str, ...] = ()
    resumed_trials: int = 0
    confirm_lower_bound: float = math.nan  # one-sided 95 % (Clopper-Pearson)
    indistinguishable: tuple[Candidate, ...] = ()  # last stage: not separated from the best (Holm 5 %)
    on_bound: tuple[str, ...] = ()  # "kp at its upper bound 0.4", ...
    search_met: bool = False  # the winner's own stage data put a limit at the target

    def fingerprint(self) -> dict[str, Any]:
        return tune_fingerprint(self.plan, self.plan.nominal)

    def as_dict(self) -> dict[str, Any]:
        return _no_nan(self._as_dict())

    def _as_dict(self) -> dict[str, Any]:
        plan = self.plan
        return {
            "schema": "flipflap.tune/1",
            "model": plan.model,
            "strategy": plan.strategy,
            "wall_alpha_deg": plan.wall_alpha_deg,
            "target": plan.target,
            "seed": plan.seed,
            "space": asdict(plan.space),
            "speeds_mps": list(plan.speeds_mps),
            "ladder_mps": list(self.ladder_mps),
            "met_target": self.met_target,
            "notes": list(self.notes),
            "trials_per_speed": plan.trials,
            "budget": plan.budget,
            "trials_used": self.trials_used,
            "scatter": plan.scatter.describe(),
            "best": asdict(self.best),
            "best_v_target_ci95_mps": list(self.v_target_ci_mps),
            "runner_up": asdict(self.runner_up) if self.runner_up else None,
            "margin_mps": self.margin_mps,
            "confirmation": {
                "speed_mps": self.confirm_speed_mps,
                "perched": self.confirm_perched,
                "n": self.confirm_n,
                "rate": self.confirm_perched / self.confirm_n if self.confirm_n else None,
                "ci95": list(self.confirm_ci),
                "lower_bound95": self.confirm_lower_bound,
            },
            "search_met": self.search_met,
            "indistinguishable": [asdict(c) for c in self.indistinguishable],
            "on_bound": list(self.on_bound),
            "candidates": [asdict(c) for c in self.candidates],
        }


def _no_nan(x: Any) -> Any:
    """NaN (no limit, no confirmation speed) is not JSON: null."""
    if isinstance(x, float) and math.isnan(x):
        return None
    if isinstance(x, dict):
        return {k: _no_nan(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_no_nan(v) for v in x]
    return x


def _axis(lo: float, hi: float, n: int, log: bool) -> list[float]:
    if n == 1 or lo == hi:
        return [lo if not log else math.sqrt(lo * hi)]
    vals = np.geomspace(lo, hi, n) if log else np.linspace(lo, hi, n)
    return [round(float(v), 6) for v in vals]


def validate_tune(plan: TunePlan) -> None:
    if plan.model not in MODELS:
        raise UsageError(f"model: unknown {plan.model!r} (one of {', '.join(MODELS)})")
    if not (math.isfinite(plan.wall_alpha_deg) and -90.0 <= plan.wall_alpha_deg <= 90.0):
        raise UsageError(f"wall angle: {plan.wall_alpha_deg} deg out of range [-90, 90]")
    if plan.trials <= 0:
        raise UsageError(f"trials: {plan.trials} trials per speed, must be a positive integer")
    validate_seed(plan.seed)
    if plan.budget > MAX_TRIALS:
        raise UsageError(f"budget: {plan.budget:,} trials, more than the {MAX_TRIALS:,} one tune holds")
    if not plan.speeds_mps:
        raise UsageError("speeds: the speed ladder is empty")
    if len(set(plan.speeds_mps)) < 2:
        raise UsageError(f"speeds: {plan.speeds_mps[0]:g} m/s alone; the ladder needs at least 2 speeds "
                         f"(a limit is fitted between them)")
    if len(set(plan.speeds_mps)) != len(plan.speeds_mps):
        raise UsageError("speeds: a speed appears twice in the ladder")
    for v in plan.speeds_mps:
        if not (math.isfinite(v) and 0.0 < v <= 20.0):
            raise UsageError(f"speeds: {v} m/s out of range (0, 20]")
    if not 0.0 < plan.target < 1.0:
        raise UsageError(f"target: {plan.target} must be a success probability in (0, 1)")
    if plan.points_per_axis < 1:
        raise UsageError(f"points per axis: {plan.points_per_axis}, must be >= 1")
    if plan.confirm_trials < 0:
        raise UsageError(f"confirmation trials: {plan.confirm_trials}, must be >= 0")
    for d in plan.space.searched():
        lo, hi = getattr(plan.space, d)
        smallest = 0.0 if d == "kp" else 1e-9
        if not (math.isfinite(lo) and math.isfinite(hi) and smallest <= lo <= hi):
            raise UsageError(f"{d} range: [{lo}, {hi}] must satisfy {'0 <=' if d == 'kp' else '0 <'} lo <= hi")
    coarse = plan.points_per_axis ** len(plan.space.searched()) * len(plan.speeds_mps) * plan.trials
    need = coarse + plan.confirm_trials
    if plan.budget < need:
        raise UsageError(f"budget: {plan.budget:,} trials, the coarse grid and confirmation need {need:,} "
                         f"({plan.points_per_axis}^{len(plan.space.searched())} candidates x "
                         f"{len(plan.speeds_mps)} speeds x {plan.trials} trials + {plan.confirm_trials})")


def _score(rows: list[dict[str, Any]], target: float) -> tuple[float, str, float | None, float]:
    """(falling-side limit, censoring, best tested speed, its perch rate) of one candidate's rows."""
    ms = max_perch_speed([r["v0_mps"] for r in rows], [r["outcome"] == "perched" for r in rows],
                         [r["point_index"] for r in rows], target=target, n_boot=0,
                         v_nominal_mps=[r["v_nominal_mps"] for r in rows])
    at_peak = [r["outcome"] == "perched" for r in rows if r["v_nominal_mps"] == ms.peak_mps]
    return ms.estimate_mps, ms.censored, ms.peak_mps, sum(at_peak) / max(len(at_peak), 1)


def tune_fingerprint(plan: TunePlan, nominal: Nominal | None) -> dict[str, Any]:
    """What a trial's result depends on besides its gains, speed and index: must match to resume.

    The budget, bounds, ladder and trial counts may change between runs: the search reuses every
    trial it asks for again."""
    return {
        "schema": "flipflap.tune-trials/1",
        "model": plan.model,
        "strategy": plan.strategy,
        "wall_alpha_deg": plan.wall_alpha_deg,
        "seed": plan.seed,
        "scatter": plan.scatter.describe(),
        "nominal": asdict(nominal) if nominal is not None else None,
    }


def _row_key(r: Mapping[str, Any]) -> tuple:
    return (r["kp"], r["kd"], r["leg_stiffness_scale"], r["impact_acc_g"], r["v_nominal_mps"],
            r["trial_index"], r["seed"])


def _open_store(plan: TunePlan, nominal: Nominal, out_dir: Path | None
                ) -> tuple[TrialTable | None, dict[tuple, dict[str, Any]]]:
    """The folder's trial table (appended as trials finish) and the rows it already holds."""
    if out_dir is None:
        return None, {}
    ensure_folder(out_dir, str(out_dir))
    fingerprint = tune_fingerprint(plan, nominal)
    plan_path, csv_path = out_dir / TUNE_PLAN_JSON, out_dir / TUNE_TRIALS_CSV
    cached: dict[tuple, dict[str, Any]] = {}
    if resumable(csv_path, plan_path, fingerprint, "tune"):
        cached = {_row_key(r): r for r in read_trials(csv_path)}
    plan_path.write_text(json.dumps(fingerprint, indent=1, sort_keys=True) + "\n")
    return TrialTable(csv_path), cached


def tune(plan: TunePlan, jobs: int = 1, trial_fn: TrialFn = run_spec,
         progress: bool = True, scheduler: str | None = None, out_dir: Path | None = None) -> TuneResult:
    """Run the search; every check that can fail on input happens before the first trial.

    scheduler: run the trials on a Dask cluster (runner.open_runner) instead of `jobs` processes.
    out_dir: keep every trial in tune_trials.csv as it finishes, and reuse those a rerun asks
    for again (after Ctrl-C the same command resumes); tune.json is written at the end.
    """
    validate_tune(plan)
    if jobs <= 0:
        raise UsageError(f"jobs: {jobs}, must be >= 1")
    if trial_fn is run_spec:
        _preflight(plan)
    nominal = plan.nominal if plan.nominal is not None else Nominal.from_trial_defaults()
    # The runner first: an unreachable scheduler leaves no folder behind.
    runner = open_runner(jobs, scheduler, needs_core=trial_fn is run_spec)
    try:
        table, cached = _open_store(plan, nominal, out_dir)
    except BaseException:
        runner.close()
        raise
    bar = Progress(plan.budget, enabled=progress, label="tune", where=runner.where)
    trials = _Trials(runner, trial_fn, table, cached, bar)
    try:
        res = _search(plan, nominal, trials)
    except KeyboardInterrupt:
        if out_dir is not None:
            say_interrupted("tune", trials.new, out_dir / TUNE_TRIALS_CSV)
        raise
    finally:
        bar.close()
        if table is not None:
            table.close()
        runner.close()
    if out_dir is not None:
        (out_dir / TUNE_JSON).write_text(json.dumps(res.as_dict(), indent=1) + "\n")
    return res


class _Trials:
    """Runs a stage's specs: rows the folder already holds are reused, the rest run and are appended."""

    def __init__(self, runner: Runner, trial_fn: TrialFn, table: TrialTable | None,
                 cached: dict[tuple, dict[str, Any]], bar: Progress) -> None:
        self.runner, self.trial_fn, self.table, self.cached, self.bar = runner, trial_fn, table, cached, bar
        self.new = self.reused = 0

    def run(self, specs: list[TrialSpec]) -> list[dict[str, Any]]:
        out: list[dict[str, Any]] = []
        todo: list[TrialSpec] = []
        for spec in specs:
            p = spec.point
            hit = self.cached.get((p.kp, p.kd, p.leg_stiffness_scale, p.impact_acc_g, p.v_nominal_mps,
                                   spec.trial_index, spec.seed))
            if hit is None:
                todo.append(spec)
            else:
                out.append({**hit, "point_index": p.index})  # this search's numbering of the point
        self.reused += len(out)
        self.bar.update(len(out))

        def on_done(spec: TrialSpec, o: TrialOutcome) -> None:
            row = trial_row(spec, o)
            if self.table is not None:
                self.table.append(row)
            self.new += 1
            out.append(row)

        self.runner.execute(todo, len(todo), self.trial_fn, on_done, self.bar)
        out.sort(key=lambda r: (r["point_index"], r["trial_index"]))  # completion order is the pool's
        return out


def _preflight(plan: TunePlan) -> None:
    """Refinements stay inside the bounds: checking the corners' configs checks every candidate."""
    nominal = plan.nominal if plan.nominal is not None else Nominal.from_trial_defaults()
    base = _base_gains(plan)
    defaults = {"kp": base[0], "kd": base[1], "leg_stiffness_scale": 1.0, "impact_acc_g": None}
    dims = plan.space.searched()
    for corner in itertools.product(*(getattr(plan.space, d) for d in dims)):
        full = {**defaults, **dict(zip(dims, corner))}
        g = tuple(full[d] for d in DIMENSIONS)
        for v in (LADDER_FLOOR_MPS, plan.speeds_mps[0], plan.speeds_mps[-1]):
            point = SweepPoint(0, plan.model, plan.strategy, plan.wall_alpha_deg, v, *g, (0,))
            validate_spec(make_spec(point, 0, plan.seed, plan.scatter, nominal))


def _base_gains(plan: TunePlan) -> tuple[float, float]:
    if plan.base_gains is not None:
        return plan.base_gains
    from sim_harness.core.binding import CoreParams  # compiles the core at first import

    core = CoreParams()
    return (float(core.kp), float(core.kd))


def _ladder_extension(ladder: list[float], censored: str) -> list[float]:
    """Speeds to add so the best candidate's limit falls inside the ladder: one or two steps of the
    ladder's spacing beyond its end (down: at most half the slowest speed per step).

    Down only for "below": the best candidate does best at the ladder's slowest speed and is
    under target there. Once a slower rung does worse, its best point is inside the ladder
    ("never"): the perching window's top is under target and going slower only leaves it."""
    step = min(b - a for a, b in zip(ladder, ladder[1:]))
    if censored == "below":
        down = min(step, ladder[0] / 2)
        new = [round(ladder[0] - k * down, 3) for k in (1, 2)]
        return [v for v in new if v >= LADDER_FLOOR_MPS][:1] or []
    new = [round(ladder[-1] + k * step, 3) for k in (1, 2)]
    return [v for v in new if v <= LADDER_CEILING_MPS]


def _search(plan: TunePlan, nominal: Nominal, trials: _Trials) -> TuneResult:
    dims = plan.space.searched()
    base = _base_gains(plan)
    defaults = {"kp": base[0], "kd": base[1], "leg_stiffness_scale": 1.0, "impact_acc_g": None}
    log_scale = {d: d != "kp" for d in DIMENSIONS}
    bar = trials.bar

    rows: list[dict[str, Any]] = []
    evaluated: dict[tuple, Candidate] = {}  # the current stage's candidates, scored on its draws
    history: list[Candidate] = []
    point_counter = itertools.count()
    ladder = sorted(plan.speeds_mps)
    notes: list[str] = []
    used = 0
    stage = 0

    def stage_rows(g: tuple, st: int) -> list[dict[str, Any]]:
        return [r for r in rows if _gains_of(r) == g and r["stage"] == st]

    def run_points(gain_sets: list[tuple], speeds: list[float]) -> None:
        nonlocal used
        # The stage is in the seed key: each stage draws afresh, its candidates share the draws.
        points = [SweepPoint(next(point_counter), plan.model, plan.strategy, plan.wall_alpha_deg, v,
                             g[0], g[1], g[2], g[3], (int(round(v * 1000)), stage))
                  for g in gain_sets for v in speeds]
        specs = [make_spec(p, t, plan.seed, plan.scatter, nominal) for p in points for t in range(plan.trials)]
        rows.extend({**r, "stage": stage} for r in trials.run(specs))
        used += len(specs)

    def score(gain_sets: list[tuple]) -> None:
        for g in gain_sets:
            mine = stage_rows(g, stage)
            v, cens, peak, peak_rate = _score(mine, plan.target)
            evaluated[g] = Candidate(g[0], g[1], g[2], g[3], stage, v, cens,
                                     sum(r["outcome"] == "perched" for r in mine), len(mine),
                                     peak, peak_rate)

    def bracket() -> None:
        """Extend the ladder until the best candidate's limit lies inside it (or the budget ends)."""
        start = (ladder[0], ladder[-1])
        while True:
            best = _ranked(evaluated)[0]
            if best.censored not in ("below", "above"):
                break
            new = _ladder_extension(ladder, best.censored)
            cost = len(evaluated) * len(new) * plan.trials
            if not new:
                break
            if used + cost + plan.confirm_trials > plan.budget:
                notes.append(f"the budget ran out before the ladder could be extended "
                             f"{'down' if best.censored == 'below' else 'up'} to {new[0]:g} m/s")
                break
            ladder.extend(new)
            ladder.sort()
            run_points(list(evaluated), new)
            score(list(evaluated))
        if (ladder[0], ladder[-1]) != start:
            notes.append(f"ladder extended from {start[0]:g}-{start[1]:g} to {ladder[0]:g}-{ladder[-1]:g} m/s "
                         f"to bracket the optimum")

    def gain_set(values: dict[str, float]) -> tuple:
        full = {**defaults, **values}
        return tuple(full[d] for d in DIMENSIONS)

    def refinements(best: Candidate) -> list[tuple]:
        out = []
        for combo in itertools.product(*([-1, 0, 1] for _ in dims)):
            values = {}
            for d, k in zip(dims, combo):
                centre = getattr(best, d)
                lo, hi = getattr(plan.space, d)
                step = steps[d]
                if step is None:
                    values[d] = centre
                    continue
                if log_scale[d]:
                    x = centre * (step ** (0.5 ** stage)) ** k
                else:
                    x = centre + k * step * 0.5 ** stage
                values[d] = round(float(min(max(x, lo), hi)), 6)
            out.append(gain_set(values))
        return out

    axes = {d: _axis(*getattr(plan.space, d), plan.points_per_axis, log_scale[d]) for d in dims}
    steps = {d: (axes[d][1] / axes[d][0] if log_scale[d] else axes[d][1] - axes[d][0])
             if len(axes[d]) > 1 else None for d in dims}
    current = [gain_set(dict(zip(dims, combo))) for combo in itertools.product(*(axes[d] for d in dims))]
    while True:
        evaluated = {}
        run_points(current, ladder)
        score(current)
        bracket()
        ranked = _ranked(evaluated)
        history.extend(ranked)
        same = _indistinguishable(ranked, {g: stage_rows(g, stage) for g in evaluated})
        if stage >= 6:
            break
        # Successive halving: the best and those the paired test cannot separate from it, at most
        # half the stage, go on to fresh draws beside the refinements around the best.
        keep = [c.gains() for c in same[: max(1, len(ranked) // 2)]]
        stage += 1
        nxt = keep + [g for g in refinements(ranked[0]) if g not in keep]
        nxt = list(dict.fromkeys(nxt))
        room = (plan.budget - plan.confirm_trials - used) // (len(ladder) * plan.trials)
        if len(nxt) <= len(keep) and len(keep) == 1 or room <= 1:
            stage -= 1
            break
        current = nxt[:room]

    best = ranked[0]
    runner_up = ranked[1] if len(ranked) > 1 else None
    search_met = best.met()
    if not search_met:
        at_peak = [r["outcome"] == "perched" for r in stage_rows(best.gains(), stage)
                   if r["v_nominal_mps"] == best.peak_mps]
        shown = (f"{sum(at_peak)}/{len(at_peak)} at {best.peak_mps:g} m/s (one-sided 95 % lower bound "
                 f"{lower_bound(sum(at_peak), len(at_peak)):.2f})")
        where = (f"even at {ladder[0]:g} m/s, the slowest speed tried" if best.censored == "below" else
                 f"at any speed tried ({ladder[0]:g}-{ladder[-1]:g} m/s); the best point, {shown}, "
                 f"is inside the ladder")
        notes.insert(0, f"nothing met the target: no candidate's falling side reaches {plan.target:.0%} {where}")
    mine = stage_rows(best.gains(), stage)
    ms = max_perch_speed([r["v0_mps"] for r in mine], [r["outcome"] == "perched" for r in mine],
                         [r["point_index"] for r in mine], target=plan.target, n_boot=400, seed=plan.seed,
                         v_nominal_mps=[r["v_nominal_mps"] for r in mine])

    # Fresh draws at the low end of the winner's interval (its estimate is the target rate
    # itself, which a lower bound cannot show), rounded down to 0.05 m/s.
    if best.censored == "":
        v_claim = ms.ci_lo_mps
    elif best.censored == "above":
        v_claim = best.v_target_mps
    else:
        v_claim = math.nan  # no limit, no speed to confirm
    confirm_v = max(0.05, math.floor(v_claim / 0.05 + 1e-9) * 0.05) if math.isfinite(v_claim) else math.nan
    k = n = 0
    confirm = plan.confirm_trials if math.isfinite(confirm_v) else 0
    bar.total = used + confirm  # the search is done: what is left is known
    if confirm:
        point = SweepPoint(next(point_counter), plan.model, plan.strategy, plan.wall_alpha_deg,
                           round(confirm_v, 6), *best.gains(), (CONFIRM_SEED_KEY,))
        new = trials.run([make_spec(point, t, plan.seed, plan.scatter, nominal) for t in range(confirm)])
        used += len(new)
        rows.extend({**r, "stage": -1} for r in new)
        n = len(new)
        k = sum(r["outcome"] == "perched" for r in new)
    elif plan.confirm_trials:
        notes.append("no confirmation run: there is no speed to confirm")
    ci = tuple(float(x) for x in wilson_interval(k, n)) if n else (math.nan, math.nan)
    lb = lower_bound(k, n) if n else math.nan
    met = bool(n) and lb >= plan.target
    if search_met and n and not met:
        notes.insert(0, f"the confirmation does not uphold the search: {k}/{n} perched at {confirm_v:.2f} m/s, "
                        f"one-sided 95 % lower bound {lb:.2f} < {plan.target:g}")
    on_bound = _on_bound(best, plan.space)
    notes.extend(f"optimum on a search bound: {b}; widen the range" for b in on_bound)
    margin = (best.v_target_mps - runner_up.v_target_mps
              if runner_up and search_met and runner_up.met() else None)
    for r in rows:
        r.pop("stage", None)
    return TuneResult(plan, best, runner_up, (ms.ci_lo_mps, ms.ci_hi_mps), margin,
                      round(confirm_v, 6) if math.isfinite(confirm_v) else confirm_v,
                      k, n, ci, history, used, rows, tuple(ladder), met, tuple(notes),
                      trials.reused, lb, tuple(same), on_bound, search_met)  # type: ignore[arg-type]


def _indistinguishable(ranked: list[Candidate], rows: Mapping[tuple, list[dict[str, Any]]]) -> list[Candidate]:
    """The best and every candidate of its stage that Holm's step-down (family-wise FAMILY_ALPHA)
    does not separate from it by a one-sided exact McNemar test on their shared draws at and above
    the best's peak speed (the falling side decides the limit). Shared draws pair up by ladder
    speed and trial index: the stage's common random numbers."""
    best = ranked[0]
    floor = best.peak_mps if best.peak_mps is not None else -math.inf

    def outcomes(g: tuple) -> dict[tuple, bool]:
        return {(r["v_nominal_mps"], r["trial_index"]): r["outcome"] == "perched"
                for r in rows[g] if r["v_nominal_mps"] >= floor}

    mine = outcomes(best.gains())
    pvals = []
    for c in ranked[1:]:
        other = outcomes(c.gains())
        shared = mine.keys() & other.keys()
        b = sum(mine[s] and not other[s] for s in shared)
        d = sum(other[s] and not mine[s] for s in shared)
        pvals.append(float(binom.sf(b - 1, b + d, 0.5)) if b + d else 1.0)
    order = np.argsort(pvals, kind="stable")
    separated = set()
    for rank, i in enumerate(order):
        if pvals[i] > FAMILY_ALPHA / (len(pvals) - rank):
            break
        separated.add(int(i))
    return [best] + [c for i, c in enumerate(ranked[1:]) if i not in separated]


def _on_bound(best: Candidate, space: TuneSpace) -> tuple[str, ...]:
    out = []
    for d in space.searched():
        lo, hi = getattr(space, d)
        x = getattr(best, d)
        if lo == hi:
            continue
        if x == lo or x == hi:
            out.append(f"{d} at its {'lower' if x == lo else 'upper'} bound {x:g}")
    return tuple(out)


def _gains_of(r: Mapping[str, Any]) -> tuple:
    return (r["kp"], r["kd"], r["leg_stiffness_scale"], r["impact_acc_g"])


def _ranked(evaluated: dict[tuple, Candidate]) -> list[Candidate]:
    """Best first: those with a falling-side limit at the target by that speed, then the rest by the
    rate at their best speed; ties (censored at the ladder's top) by perch count."""
    def key(c: Candidate) -> tuple:
        return (not c.met(), -(c.v_target_mps if c.met() else c.peak_rate), -c.perched, c.gains()[:2])

    return sorted(evaluated.values(), key=key)


def _speed_text(c: Candidate, ci: tuple[float, float]) -> str:
    """The limit with its interval; a censored bound alone, saying which way ("(95% CI 0.06-0.06)"
    once stood beside a bound)."""
    if c.censored == "above":
        return f">={c.v_target_mps:.2f} m/s (perched at the fastest speed tried; no interval)"
    if c.censored == "below":
        return f"<{c.v_target_mps:.2f} m/s (under target already at the slowest speed tried; no interval)"
    if c.censored == "never":
        return f"not reached (best {c.peak_rate:.0%} at {c.peak_mps:g} m/s)"
    if c.censored == "nolimit":
        return f"no falling limit (the rate does not fall past {c.peak_mps:g} m/s)"
    return f"{c.v_target_mps:.2f} m/s (95% CI {ci[0]:.2f}-{ci[1]:.2f})"


def summary_lines(res: TuneResult) -> Sequence[str]:
    b = res.best
    label = "best" if res.met_target else ("best, unconfirmed" if res.search_met else "least bad")
    lines = [
        f"wall {res.plan.wall_alpha_deg:g} deg, {res.plan.strategy}, target {res.plan.target:.0%} perched, "
        f"{res.trials_used} trials of {res.plan.budget}"
        + (f" ({res.resumed_trials} reused from an earlier run)" if res.resumed_trials else ""),
        *(f"note: {n}" for n in res.notes),
        f"{label}: kp {b.kp:g} N/rad, kd {b.kd:g} N s/rad, leg x{b.leg_stiffness_scale:g}, "
        f"threshold {'default' if b.impact_acc_g is None else f'{b.impact_acc_g:g} g'}",
        f"  search estimate of the max perch speed at {res.plan.target:.0%}: {_speed_text(b, res.v_target_ci_mps)}"
        f" (stage {b.stage} draws, which chose it)",
    ]
    if res.margin_mps is not None and res.runner_up is not None:
        r = res.runner_up
        # Two estimates within the printed precision are a tie, not a "+0.00" win.
        margin = "tie" if abs(res.margin_mps) < 0.005 else f"{res.margin_mps:+.2f} m/s"
        lines.append(f"  margin over the runner-up (kp {r.kp:g}, kd {r.kd:g}): {margin}")
    others = res.indistinguishable[1:]
    if others:
        shown = "; ".join(f"kp {c.kp:g}, kd {c.kd:g}" for c in others[:4]) + ("; ..." if len(others) > 4 else "")
        lines.append(f"  not separated from the best (paired on shared draws, Holm 5 %): {len(others)} "
                     f"candidate{'s' if len(others) > 1 else ''} ({shown})")
    if res.confirm_n:
        verdict = ("the target is met" if res.met_target else
                   f"does not show {res.plan.target:.0%} (the claim stands unconfirmed)")
        lines.append(f"  confirmation on fresh draws at {res.confirm_speed_mps:.2f} m/s: {res.confirm_perched}/"
                     f"{res.confirm_n} perched, one-sided 95% lower bound {res.confirm_lower_bound:.2f}: {verdict}")
    return lines
