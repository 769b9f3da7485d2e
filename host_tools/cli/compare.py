"""`flipflap compare FLIGHT [SIM] [--json] [-o FIG]`: a flight against the model, trial by trial.

FLIGHT is any log a user has (a cfclient session's CSV folder, a uSD log, a recording). SIM is a
simulated trial (`flipflap sim -o DIR` writes DIR/<strategy>/); without it the flight's measured
conditions are rerun: its impact speed (the estimator's velocity or position when logged, else the
accelerometer's integral, flagged as estimated), its pitch at the impact, the strategy its rear motors
show (or --strategy) and the wall given by --wall. Both are aligned at their impacts and scored: the
phases' times from each impact, pitch (and theta, when both log it) RMS over the first second, the
peak pitch rates and the outcomes. -o writes the figure of both (flight solid, simulation dashed).
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import replace
from pathlib import Path

from host_tools.analysis.compare import WINDOW_S, Comparison, Conditions, compare, conditions
from host_tools.cli.flags import SIM_FLAGS, flag_error
from host_tools.cli.log import flight_label, load_logs, trial_paths
from host_tools.cli.outdir import FORCE_HELP, new_file
from host_tools.errors import UsageError, about
from host_tools.logs.flightlog import FlightLog, jsonable
from host_tools.names import STRATEGIES
from host_tools.plots.flight import FORMATS, save_figure, trial_figure
from sim_harness.trial.config import ALPHA_RANGE_DEG


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("flight", metavar="FLIGHT", help="the flight's log (a cfclient session folder, uSD log, recording)")
    parser.add_argument("sim", metavar="SIM", nargs="?", default=None,
                        help="a simulated trial's recording (default: rerun the flight's conditions)")
    parser.add_argument("--wall", type=float, default=0.0, help="rerun: wall inclination [deg] (default 0, vertical)")
    parser.add_argument("--strategy", default=None, choices=STRATEGIES,
                        help="rerun: the strategy (default: what the flight's rear motors show)")
    parser.add_argument("--v0", type=float, default=None,
                        help="rerun: the impact speed [m/s] (default: the flight's, from its estimator or acc)")
    parser.add_argument("--model", default="multilink", help="rerun: multilink | simplified (default multilink)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("-o", "--out", default=None, metavar="FIG", help=f"write the figure ({' or '.join(FORMATS)})")
    parser.add_argument("--force", action="store_true", help=FORCE_HELP)
    parser.add_argument("--ignore-crc", action="store_true", help="read a uSD log whose CRC does not match")


def _one(path: str, ignore_crc: bool) -> tuple[str, FlightLog]:
    flights = trial_paths([path])
    if len(flights) != 1:
        raise UsageError(f"{path}: holds {len(flights)} trials; give one of them")
    (log,) = load_logs(flights, ignore_crc, "flipflap compare")
    return flight_label(flights[0]), log


def rerun(cond: Conditions, args: argparse.Namespace) -> tuple[FlightLog, str]:
    """The simulated trial of the flight's conditions, and how it was set up, in words."""
    from sim_harness.trial.config import TrialConfig  # deferred: the run compiles the core
    from sim_harness.trial.run import run_trial

    if args.v0 is not None:
        cond = replace(cond, v0_mps=args.v0, v0_method="--v0", v0_estimated=False)
    if cond.v0_mps is None or not math.isfinite(cond.v0_mps):
        raise UsageError(f"the flight's impact speed is unknown ({cond.v0_method}): give --v0 or a SIM to compare with")
    strategy = args.strategy or cond.strategy or "flip-and-flap"
    how = "--strategy" if args.strategy else cond.strategy_source if cond.strategy else "assumed: no motors logged"
    kw = {}
    pitch_txt = "the core's approach pitch (the flight's is not logged)"
    if cond.pitch_at_impact_deg is not None:
        kw["impact_pitch_deg"] = -cond.pitch_at_impact_deg  # the sim's is nose-down positive
        pitch_txt = f"{cond.pitch_at_impact_deg:.1f} deg ({cond.pitch_source})"
    try:
        # core left to the wall's (the paper's approach thrust there, trial.config.wall_core)
        cfg = TrialConfig(model=args.model, strategy=strategy, v0_mps=cond.v0_mps, wall_alpha_deg=args.wall, **kw)
        cfg.validate()
    except UsageError as exc:
        why = f" (its impact speed is {cond.v0_method}; give --v0)" if cond.v0_estimated else ""
        raise UsageError(f"the flight's conditions cannot be simulated: {flag_error(exc, SIM_FLAGS)}{why}") from None
    res = run_trial(cfg, record=True)
    flag = " (estimated)" if cond.v0_estimated else ""
    words = (f"rerun: {args.model}, {strategy} ({how}), v0 {cond.v0_mps:.2f} m/s{flag} ({cond.v0_method}), "
             f"pitch at impact {pitch_txt}, wall {args.wall:g} deg")
    return res.log, words


def _fmt(x: float | None, unit: str, digits: int = 3) -> str:
    return "n/a" if x is None else f"{x:+.{digits}f} {unit}" if unit == "s" else f"{x:.{digits}f} {unit}"


def print_text(flight: str, sim_words: str, c: Comparison) -> None:
    print(f"flight: {flight}: {c.flight_outcome}")
    seen = "" if c.sim_outcome_as_logged == c.sim_outcome else f" (a log shows: {c.sim_outcome_as_logged})"
    print(f"sim:    {sim_words}: {c.sim_outcome}{seen}")
    print("phase start from each impact  flight       sim          flight - sim")
    for phase, v in c.phase_from_impact_s.items():
        print(f"  {phase:<28} {_fmt(v['flight'], 's'):<12} {_fmt(v['sim'], 's'):<12} {_fmt(v['error'], 's')}")
    print(f"pitch RMS over {c.window_s:g} s after the impacts  {_fmt(c.pitch_rms_deg, 'deg', 1)}")
    print(f"theta RMS over {c.window_s:g} s after the impacts  {_fmt(c.theta_rms_deg, 'deg', 1)}  ({c.theta_note})")
    r = c.peak_pitch_rate_dps
    print(f"peak |gyro.y| in that window    flight {_fmt(r['flight'], 'deg/s', 0)}, sim {_fmt(r['sim'], 'deg/s', 0)}")
    print(f"outcome                         {'the same' if c.same_outcome else 'different'}")
    for n in c.notes:
        print(f"  ({n})")


def run(args: argparse.Namespace) -> int:
    if args.out is not None:
        if not any(args.out.lower().endswith(ext) for ext in FORMATS):
            raise UsageError(f"-o {args.out}: the figure must end in {' or '.join(FORMATS)}")
        new_file(args.out, "-o", args.force)
    if args.sim is not None and (args.strategy is not None or args.wall != 0.0 or args.model != "multilink"
                                 or args.v0 is not None):
        raise UsageError("--v0, --strategy, --wall and --model set up a rerun: they go without SIM")
    lo, hi = ALPHA_RANGE_DEG
    if not (math.isfinite(args.wall) and lo <= args.wall <= hi):
        raise UsageError(f"--wall {args.wall:g}: outside {lo:g}..{hi:g} deg")
    flight_name, flight = _one(args.flight, args.ignore_crc)
    with about(flight_name):
        cond = conditions(flight)
    if args.sim is not None:
        words, sim = _one(args.sim, args.ignore_crc)
    else:
        sim, words = rerun(cond, args)
    c = compare(flight, sim, WINDOW_S)
    if args.json:
        print(json.dumps(jsonable({"flight": flight_name, "sim": words, "conditions": cond, **c.to_json()}), indent=1))
    else:
        print_text(flight_name, words, c)
    if args.out is not None:
        fig = trial_figure([flight], sim, labels=[f"flight {Path(args.flight).name}"],
                           sim_label=Path(args.sim).name if args.sim else "rerun")
        print(f"wrote {save_figure(fig, args.out)}")
    return 0
