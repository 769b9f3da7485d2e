"""`flipflap plot FILE... [--sim SIMFILE] -o OUT`: PNG or SVG, by OUT's extension.

--kind trial (default): Fig. 9-style pitch of each flight aligned at impact
(the simulated trial over the first one with --sim), IMU and motor panels.
--kind success: success rate against impact speed over all FILEs (one trial
each; a log that holds no trial is left out, saying so), with 95 % Wilson intervals.
A folder of recordings (`flipflap sim -o DIR`) stands for the trials inside it.
OUT's folder is created when missing.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import matplotlib.pyplot as plt

from host_tools.cli.outdir import FORCE_HELP, new_file
from host_tools.cli.log import flight_label, load_logs, trial_paths
from host_tools.errors import UsageError
from host_tools.analysis.metrics import trial_metrics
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
    files = trial_paths(args.files)
    logs = load_logs(files, args.ignore_crc, "flipflap plot")
    if args.kind == "success":
        if args.sim:
            raise UsageError("--sim goes with --kind trial")
        speeds, ok = [], []
        for flight, log in zip(files, logs):
            path = flight_label(flight)
            m = trial_metrics(log)
            if not m.trial:
                print(f"flipflap plot: {path}: left out, no trial ({m.note})", file=sys.stderr)
                continue
            if m.impact_speed_mps is None or not math.isfinite(m.impact_speed_mps):
                got = "no" if m.impact_speed_mps is None else f"a non-finite ({m.impact_speed_mps})"
                raise UsageError(f"{path}: {got} impact speed ({m.impact_speed_method})")
            speeds.append(m.impact_speed_mps)
            ok.append(m.perched)
        if not speeds:
            raise UsageError(f"none of the {len(files)} logs holds a trial: nothing to plot")
        fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
        plot_success_vs_speed(ax, speeds, ok, label=f"{len(speeds)} trials", bins=args.bins)
    else:
        sim_files = trial_paths([args.sim]) if args.sim else []
        sims = load_logs(sim_files, args.ignore_crc, "flipflap plot")
        labels = [Path(flight_label(f)).name or flight_label(f) for f in files]
        fig = trial_figure(logs, sims, full=args.full, labels=labels, sim_label=[Path(flight_label(f)).name for f in sim_files])
    out = save_figure(fig, args.out)
    print(f"wrote {out}")
    return 0
