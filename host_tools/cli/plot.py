"""`flipflap plot FILE... [--sim SIMFILE] -o OUT`: PNG or SVG, by OUT's extension.

--kind trial (default): Fig. 9-style pitch of each flight aligned at impact
(the simulated trial over the first one with --sim), IMU and motor panels.
--kind success: success rate against impact speed, with 95 % Wilson intervals, one curve per
strategy and wall (never a flip pooled with a flip-and-flap). A FILE is a log (one trial; one that
holds no trial is left out, saying so) or a sweep's trials.csv (or its --out folder): each of its rows
a trial; two sweeps (default and tuned gains, say) are two sets of curves named by their folders.
A folder of recordings (`flipflap sim -o DIR`) stands for the trials inside it.
OUT's folder is created when missing.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from host_tools.cli.outdir import FORCE_HELP, new_file
from host_tools.cli.log import flight_label, load_logs, trial_paths
from host_tools.analysis.groups import Group, group_of_log
from host_tools.errors import UsageError
from host_tools.analysis.metrics import find_meta, trial_metrics
from host_tools.analysis.segment import segment
from host_tools.plots.flight import FORMATS, plot_success_vs_speed, save_figure, trial_figure


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("files", nargs="+", metavar="FILE", help="logs to plot")
    parser.add_argument("--sim", metavar="SIM", help="a simulated trial to draw over the first flight, in every "
                        "panel (a `sim -o` folder: each trial inside)")
    parser.add_argument("-o", "--out", required=True, metavar="OUT", help=f"output file ({' or '.join(FORMATS)})")
    parser.add_argument("--force", action="store_true", help=FORCE_HELP)
    parser.add_argument("--kind", choices=("trial", "success"), default="trial", help="what to plot")
    parser.add_argument("--full", action="store_true", help="--kind trial: the whole log, not the maneuver")
    parser.add_argument("--bins", type=int, default=6, help="speed bins for --kind success")
    parser.add_argument("--ignore-crc", action="store_true", help="read uSD logs whose CRC does not match")


def run(args: argparse.Namespace) -> int:
    if not any(args.out.lower().endswith(ext) for ext in FORMATS):
        raise UsageError(f"{args.out}: output must end in {' or '.join(FORMATS)}")
    if args.bins < 1:
        raise UsageError(f"--bins must be >= 1, got {args.bins}")
    new_file(args.out, "-o", args.force)
    if args.kind == "success":
        if args.sim:
            raise UsageError("--sim goes with --kind trial")
        fig = _success_figure(args)
    else:
        files = trial_paths(args.files)
        logs = load_logs(files, args.ignore_crc, "flipflap plot")
        sim_files = trial_paths([args.sim]) if args.sim else []
        sims = load_logs(sim_files, args.ignore_crc, "flipflap plot")
        fig = trial_figure(logs, sims, full=args.full, labels=trace_names(files, logs),
                           sim_label=trace_names(sim_files, sims))
    out = save_figure(fig, args.out)
    print(f"wrote {out}")
    return 0


def trace_names(flights: list, logs: list) -> list[str]:
    """Each trace's name: its file's, with its folder when two share a name (sim -o DIR/<strategy>),
    and its v0 when the log's metadata has one."""
    paths = [Path(flight_label(f)) for f in flights]
    names = [p.name or str(p) for p in paths]
    names = [f"{p.parent.name}/{n}" if names.count(n) > 1 and p.parent.name else n for p, n in zip(paths, names)]
    out = []
    for n, log in zip(names, logs):
        v0 = find_meta(log.meta, "v0_mps")
        out.append(f"{n} (v0 {float(v0):g} m/s)" if isinstance(v0, (int, float)) else n)
    return out


#: The sweep's table (sim_harness.studies.sweep.TRIALS_CSV, named here: importing the sweep loads the
#: simulation, and `plot` of flight logs needs no compiler).
TRIALS_CSV = "trials.csv"


def _sweep_table(path: str) -> Path | None:
    p = Path(path)
    table = p / TRIALS_CSV if p.is_dir() else p
    return table if table.name == TRIALS_CSV and table.is_file() else None


def _success_figure(args: argparse.Namespace):
    """One curve per (source, strategy, wall): a sweep's rows or the logs' trials."""
    curves: dict[tuple[str, Group], tuple[list[float], list[bool]]] = {}
    logs_given = []
    for path in args.files:
        table = _sweep_table(path)
        if table is None:
            logs_given.append(path)
            continue
        from sim_harness.studies.table import read_trials  # deferred: loads the simulation (compiles the core)

        for row in read_trials(table):
            g = Group(str(row["strategy"]), math.nan, float(row["wall_alpha_deg"]))
            v, ok = curves.setdefault((table.parent.name or str(table.parent), g), ([], []))
            # The requested speed: the scattered v0 around it would split one nominal speed over two bins.
            nominal = row.get("v_nominal_mps")
            v.append(float(nominal) if nominal not in (None, "") else float(row["v0_mps"]))
            ok.append(row["outcome"] == "perched")
    files = trial_paths(logs_given)
    off_axis = 0
    for flight, log in zip(files, load_logs(files, args.ignore_crc, "flipflap plot")):
        path = flight_label(flight)
        seg = segment(log)
        m = trial_metrics(log, seg)
        if not m.trial:
            print(f"flipflap plot: {path}: left out, no trial ({m.note})", file=sys.stderr)
            continue
        if m.impact_speed_mps is None or not math.isfinite(m.impact_speed_mps):
            # A speed axis takes only speeds the log shows; one it cannot show stays off the axis.
            got = "unknown" if m.impact_speed_mps is None else f"not finite ({m.impact_speed_mps})"
            print(f"flipflap plot: {path}: left off the speed axis, its impact speed is {got} "
                  f"({m.impact_speed_method})", file=sys.stderr)
            off_axis += 1
            continue
        v, ok = curves.setdefault(("logs", group_of_log(log, seg, with_speed=False)), ([], []))
        v.append(m.impact_speed_mps)
        ok.append(m.perched)
    if not curves:
        why = f" ({off_axis} trial{'s' if off_axis > 1 else ''} without one)" if off_axis else ""
        raise UsageError(f"none of the {len(args.files)} logs holds a trial with a known impact speed{why}: "
                         "nothing to plot")
    every = [x for v, _ in curves.values() for x in v]
    lo, hi = min(every), max(every)
    # One set of bins for every curve, so their points line up speed for speed.
    speeds = np.unique(np.round(every, 6))
    if 1 < speeds.size <= args.bins:  # a few distinct speeds (nominal ones): one bin each, never split
        mid = (speeds[1:] + speeds[:-1]) / 2
        edges = np.concatenate(([speeds[0] - (mid[0] - speeds[0])], mid, [speeds[-1] + (speeds[-1] - mid[-1])]))
    else:
        edges = np.linspace(lo, hi, args.bins + 1) if hi > lo else np.array([lo - 0.05, hi + 0.05])
    fig, ax = plt.subplots(figsize=(8, 5.5), constrained_layout=True)
    sources = {src for src, _ in curves}
    for (src, g), (v, ok) in sorted(curves.items(), key=lambda kv: (kv[0][0], kv[0][1].strategy, kv[0][1].wall_deg)):
        name = g.label(with_speed=False)
        label = f"{src}: {name}" if len(sources) > 1 else name
        plot_success_vs_speed(ax, v, ok, label=f"{label}, {len(v)} trials", bins=edges)
    return fig
