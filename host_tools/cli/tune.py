"""`flipflap tune`: search the flap gains for the highest speed perched reliably on one wall."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from host_tools.cli.flags import TUNE_FLAGS, flag_error
from host_tools.errors import UsageError
from host_tools.cli.sweep import add_common_arguments, parse_floats, scatter_and_nominal


def _range(text: str | None, what: str) -> tuple[float, float] | None:
    if text is None:
        return None
    vals = parse_floats(text.replace(":", ","), what)
    if len(vals) != 2:
        raise UsageError(f"{what}: {text!r} must be LO,HI")
    return (vals[0], vals[1])


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--wall", type=float, default=0.0, help="wall angle alpha [deg] in [-90, 90], 0 vertical (default: %(default)s)")
    p.add_argument("--kp", default="0,0.4", help="kp search range LO,HI [N/rad], linear (default: %(default)s)")
    p.add_argument("--kd", default="0.3,6", help="kd search range LO,HI [N s/rad], logarithmic (default: %(default)s)")
    p.add_argument("--leg-stiffness", default=None, help="also search the leg stiffness scale in LO,HI")
    p.add_argument("--impact-acc", default=None, help="also search the detector threshold in LO,HI [g]")
    p.add_argument("--speeds", default="1:5:0.5", help="speed ladder [m/s]: list or start:stop:step, extended when the optimum lies beyond it (default: %(default)s)")
    p.add_argument("--target", type=float, default=0.9, help="success probability to hold (default: %(default)s)")
    p.add_argument("--budget", type=int, default=2000, help="trials in all, confirmation included (default: %(default)s)")
    p.add_argument("--points-per-axis", type=int, default=3, help="coarse grid points per searched axis (default: %(default)s)")
    p.add_argument("--confirm", type=int, default=61, help="fresh trials at the low end of the optimum's interval; they decide whether the target is met (default: %(default)s)")
    p.add_argument("--out", type=Path, default=None,
                   help="folder for tune.json and tune_trials.csv (trials kept as they finish; "
                        "a rerun resumes)")
    add_common_arguments(p)
    p.set_defaults(trials=10)


def run(args: argparse.Namespace) -> int:
    try:
        return _run(args)
    except UsageError as exc:
        raise flag_error(exc, TUNE_FLAGS) from None  # the flags typed, not the studies' field names


def _run(args: argparse.Namespace) -> int:
    from sim_harness.studies import tune  # deferred: it compiles the core; `tune -h` needs none

    space = tune.TuneSpace(
        kp=_range(args.kp, "kp"), kd=_range(args.kd, "kd"),
        leg_stiffness_scale=_range(args.leg_stiffness, "leg-stiffness"),
        impact_acc_g=_range(args.impact_acc, "impact-acc"),
    )
    if not (isinstance(args.target, float) and math.isfinite(args.target)):
        raise UsageError(f"target: {args.target}")
    scatter, nominal = scatter_and_nominal(args)
    plan = tune.TunePlan(
        wall_alpha_deg=args.wall, space=space, speeds_mps=parse_floats(args.speeds, "speeds"),
        trials=args.trials, budget=args.budget, target=args.target,
        points_per_axis=args.points_per_axis, confirm_trials=args.confirm, seed=args.seed,
        model=args.model, scatter=scatter, nominal=nominal,
    )
    res = tune.tune(plan, jobs=args.jobs, progress=not args.no_progress, scheduler=args.scheduler,
                    out_dir=args.out)
    summary = res.as_dict()
    if args.json:
        print(json.dumps(summary, indent=1))
    else:
        print("\n".join(tune.summary_lines(res)))
    from sim_harness.studies.specs import ERROR_OUTCOME

    raised = sum(r["outcome"] == ERROR_OUTCOME for r in res.rows)
    if raised:
        print(f"flipflap tune: warning: {raised} trials raised in the simulation", file=sys.stderr)
    return 0
