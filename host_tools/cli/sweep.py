"""`flipflap sweep`: a Monte Carlo sweep of the perching envelope into a folder.

The folder holds trials.csv (one row per trial, appended as trials finish),
plan.json (what a rerun must match to resume), summary.json, trials.parquet
when pyarrow is importable, and the plots. A rerun into the same folder skips
finished trials; a larger --trials adds trials to every point.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import re
import sys
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, Sequence

from host_tools.cli.flags import SWEEP_FLAGS, add_vehicle_argument, flag_error
from host_tools.errors import UsageError
from host_tools.names import STRATEGIES
from host_tools.plots.flight import AT_LEAST, BELOW
from sim_harness.studies.envelope_plots import write_sweep_plots
from sim_harness.studies.grid import SweepGrid
from sim_harness.studies.scatter import Nominal, Scatter
from sim_harness.trial.config import MODELS
from sim_harness.vehicles.profile import DEFAULT_VEHICLE

if TYPE_CHECKING:  # pragma: no cover
    from sim_harness.studies import sweep


# A list flag expands to at most this many values (a grid axis, a tune ladder): checked before expanding.
MAX_VALUES = 10_000
# Arguments such as `--kp -1,1` or `--speeds -1:2:1` are values, not options (argparse's own test knows
# only plain negative numbers, so `--kp -1,1` read as a missing argument).
_NEGATIVE_VALUES = re.compile(r"^-\.?\d[\d.,:eE+-]*$")


def parse_floats(text: str, what: str) -> tuple[float, ...]:
    """'1,1.5,2' or 'start:stop:step' (stop included) or a mix: '0.5:2:0.5,3'."""
    values: list[float] = []
    for part in (p.strip() for p in text.split(",")):
        if not part:
            continue
        try:
            if ":" in part:
                fields = [float(x) for x in part.split(":")]
                if len(fields) != 3 or not all(map(math.isfinite, fields)) or fields[2] <= 0 \
                        or fields[1] < fields[0]:
                    raise ValueError
                start, stop, step = fields
                n = math.floor((stop - start) / step + 1e-9) + 1
                if len(values) + n > MAX_VALUES:
                    raise UsageError(f"{what}: {part!r} expands to {n:,} values, more than the {MAX_VALUES:,} "
                                     f"a list may hold; use a coarser step")
                values.extend(round(start + i * step, 10) for i in range(n))
            else:
                values.append(float(part))
        except ValueError:
            raise UsageError(f"{what}: {part!r} is not a number or start:stop:step "
                             f"(finite, stop >= start, step > 0)") from None
        if len(values) > MAX_VALUES:
            raise UsageError(f"{what}: more than the {MAX_VALUES:,} values a list may hold")
    return tuple(values)


def parse_names(text: str, what: str, allowed: Sequence[str]) -> tuple[str, ...]:
    names = tuple(p.strip() for p in text.split(",") if p.strip())
    for n in names:
        if n not in allowed:
            raise UsageError(f"{what}: unknown {n!r} (one of {', '.join(allowed)})")
    return names


def core_default(field: str) -> float:
    """A CoreParams default (the one source of the paper's gains)."""
    # Deferred: the binding compiles the core at first import; `sweep -h` needs no compiler.
    from sim_harness.core.binding import CoreParams
    return float(getattr(CoreParams(), field))


def add_common_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments shared by sweep and tune."""
    p._negative_number_matcher = _NEGATIVE_VALUES  # argparse has no public hook for this
    p.add_argument("--model", choices=MODELS, default="multilink", help="plant model (default: %(default)s)")
    p.add_argument("--trials", type=int, default=20, help="Monte Carlo trials per grid point (tune: per candidate and ladder speed); "
                   "the v90 and v50 intervals (nominal 95 %%) held the truth in at least 0.94 of 1000 "
                   "synthetic data sets of each of five shapes at 20 and 40 trials per speed, 0.937 "
                   "at 10 (docs/statistics.md) (default: %(default)s)")
    p.add_argument("--seed", type=int, default=0, help="seed of every random draw, an integer >= 0 (default: %(default)s)")
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1,
                   help="worker processes (default: all cores, %(default)s)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run the trials on a Dask cluster: a scheduler address (tcp://host:8786) or "
                        "local:N for a LocalCluster of N processes on this machine; needs flipflap[dask] "
                        "(--jobs is then ignored)")
    p.add_argument("--no-scatter", action="store_true",
                   help="every trial at the nominal conditions (sensor noise stays seeded)")
    p.add_argument("--hold", default="", metavar="NAMES",
                   help="scatter sources held at nominal, e.g. thrust_scale,adhesion_factor "
                        "(names as in summary.json's scatter)")
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="simulated time per trial [s] (default: the trial model's)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    add_vehicle_argument(p)
    p.add_argument("--json", action="store_true", help="print the JSON summary on stdout")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--speeds", default="1:4:0.5", help="nominal impact speeds [m/s]: list or start:stop:step (default: %(default)s)")
    p.add_argument("--walls", default="0,-30", help="wall angles alpha [deg] in [-90, 90], 0 vertical (default: %(default)s)")
    p.add_argument("--strategies", default=",".join(STRATEGIES), help="flip, flip-and-flap (default: %(default)s)")
    p.add_argument("--kp", default=None, help="PD kp values [N/rad] (default: the core's)")
    p.add_argument("--kd", default=None, help="PD kd values [N s/rad] (default: the core's)")
    p.add_argument("--leg-stiffness", default="1", help="leg stiffness scale factors (default: %(default)s)")
    p.add_argument("--impact-acc", default=None, help="detector thresholds [g] (default: the core's)")
    add_common_arguments(p)
    p.add_argument("--out", type=Path, default=Path("out/sweep"), help="output folder, resumable (default: %(default)s)")
    p.add_argument("--force", action="store_true", help="write into an --out folder that holds other files and no sweep")
    p.add_argument("--plots", default="png", help="plot formats: png,svg,pdf or 'none' (default: %(default)s)")


def scatter_and_nominal(args: argparse.Namespace) -> tuple[Scatter, Nominal | None]:
    scatter = Scatter.none() if args.no_scatter else Scatter()
    held = [n.strip() for n in args.hold.split(",") if n.strip()]
    if held:
        scatter = scatter.without(held)
    if args.duration is None and args.vehicle == DEFAULT_VEHICLE:
        return scatter, None
    if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
        raise UsageError(f"duration: {args.duration} s must be > 0")
    base = Nominal.from_trial_defaults(args.vehicle)
    return scatter, replace(base, duration_s=base.duration_s if args.duration is None else args.duration)


def plot_formats(text: str) -> tuple[str, ...]:
    if text.strip().lower() == "none":
        return ()
    return parse_names(text.lower(), "plots", ("png", "svg", "pdf"))


def build_plan(args: argparse.Namespace) -> "sweep.SweepPlan":
    # Deferred: importing the sweep compiles the core at first use; `sweep -h` needs no compiler.
    from sim_harness.studies import sweep

    kp = parse_floats(args.kp, "kp") if args.kp is not None else (core_default("kp"),)
    kd = parse_floats(args.kd, "kd") if args.kd is not None else (core_default("kd"),)
    thr: tuple[float | None, ...] = (
        parse_floats(args.impact_acc, "impact-acc") if args.impact_acc is not None else (None,))
    grid = SweepGrid(
        speeds_mps=parse_floats(args.speeds, "speeds"),
        wall_angles_deg=parse_floats(args.walls, "walls"),
        strategies=parse_names(args.strategies, "strategies", STRATEGIES),
        kp=kp, kd=kd,
        leg_stiffness_scale=parse_floats(args.leg_stiffness, "leg-stiffness"),
        impact_acc_g=thr,
    )
    scatter, nominal = scatter_and_nominal(args)
    return sweep.SweepPlan(grid, args.trials, args.seed, args.model, scatter, nominal)


def speed_cell(m: dict[str, Any]) -> str:
    """'2.41 (2.29-2.53)'; censored limits carry no interval ('>=2.00', '<1.00'): their bound is
    all the data say; 'not reached', 'no fall', 'no fit (1 speed)' where there is no limit."""
    words = {"nofit": "no fit (1 speed)", "never": "not reached", "nolimit": "no fall"}
    if m["censored"] in words:
        return words[m["censored"]]
    mark = {"above": ">=", "below": "<"}.get(m["censored"], "")
    text = f"{mark}{m['estimate_mps']:.2f}"
    lo, hi = m["ci_lo_mps"], m["ci_hi_mps"]
    if not mark and lo is not None and hi is not None:
        text += f" ({lo:.2f}-{hi:.2f})"
    return text


TABLE_LEGEND = ("limits on the falling side of the perch rate (at and above the best tested speed); "
                f">=: {AT_LEAST}, <: {BELOW}, "
                "not reached: no tested speed reaches the target, no fall: the rate does not fall "
                "past the best speed; censored limits carry no interval")


def print_table(summary: dict[str, Any], stream: Any = sys.stdout) -> None:
    print(f"{'strategy':<14} {'wall':>6} {'kp':>8} {'kd':>8} {'leg':>5} {'thr[g]':>7}  "
          f"{'v90 [m/s] (95% CI)':<24}{'v50 [m/s] (95% CI)':<24}", file=stream)
    for c in summary["envelope"]:
        cells = [speed_cell(c["max_perch_speed"][key]) for key in ("p90", "p50")]
        thr = "default" if c["impact_acc_g"] is None else f"{c['impact_acc_g']:g}"
        print(f"{c['strategy']:<14} {c['wall_alpha_deg']:>6g} {c['kp']:>8.4g} {c['kd']:>8.4g} "
              f"{c['leg_stiffness_scale']:>5g} {thr:>7}  {cells[0]:<24}{cells[1]:<24}", file=stream)
    marks = [speed_cell(m) for c in summary["envelope"] for m in c["max_perch_speed"].values()]
    if any(not cell[:1].isdigit() for cell in marks):
        print(TABLE_LEGEND, file=stream)
    unshown = [c for c in summary["envelope"] if (c["max_perch_speed"]["p90"].get("peak_lower_bound") or 0.0) < 0.9]
    if unshown:
        worst = max(c["max_perch_speed"]["p90"].get("peak_lower_bound") or 0.0 for c in unshown)
        print(f"v90: in {len(unshown)} of {len(summary['envelope'])} cases no tested speed shows 90 % by "
              f"itself (one-sided 95 % lower bound of the best point's rate at most {worst:.2f}; "
              f"29/29 is the least that shows it): those v90s rest on the logistic fit's shape "
              f"(docs/statistics.md)", file=stream)


def run(args: argparse.Namespace) -> int:
    try:
        return _run(args)
    except UsageError as exc:
        raise flag_error(exc, SWEEP_FLAGS) from None  # the flags typed, not the studies' field names


def _run(args: argparse.Namespace) -> int:
    from sim_harness.studies import sweep

    plan = build_plan(args)
    formats = plot_formats(args.plots)
    res = sweep.run_sweep(plan, args.out, jobs=args.jobs, progress=not args.no_progress,
                          scheduler=args.scheduler, force=args.force)
    summary = json.loads((args.out / sweep.SUMMARY_JSON).read_text())
    for note in res.notes:
        print(f"flipflap sweep: note: {note}", file=sys.stderr)
    if formats and res.rows:
        write_sweep_plots(res.rows, args.out, formats, seed=plan.seed)
    if args.json:
        print(json.dumps(summary, indent=1))
    else:
        print(f"{summary['trials_done']} trials ({summary['trials_new']} new, "
              f"{summary['trials_resumed']} resumed) in {res.elapsed_s:.1f} s -> {args.out}")
        print_table(summary)
    if summary["trials_raised"]:
        print(f"flipflap sweep: warning: {summary['trials_raised']} trials raised in the simulation "
              f"(outcome 'error' in {sweep.TRIALS_CSV})", file=sys.stderr)
    if not res.complete:
        print(f"flipflap sweep: error: {res.error}", file=sys.stderr)
        return 1
    return 0
