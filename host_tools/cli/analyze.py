"""`flipflap analyze FILE... [--json]`: phases and per-trial metrics of each log.

Each FILE is one trial (a folder of cfclient CSVs counts as one, and so do the CSV block files of
one cfclient logging session given as files: see trial_paths); a folder of
recordings (`flipflap sim -o DIR`) stands for the trials inside it. A log in which
the IMU shows no maneuver says so and counts as no trial. With more than one
trial, the last lines give the perch rate with its 95 % Wilson interval per group
of strategy, speed and wall (host_tools.analysis.groups): never a flip pooled with a
flip-and-flap.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from host_tools.cli.log import flight_label, load_logs, trial_paths
from host_tools.errors import UsageError, about
from host_tools.logs.flightlog import FlightLog, jsonable
from host_tools.analysis.metrics import trial_metrics
from host_tools.analysis.segment import segment
from host_tools.analysis.groups import group_of_log, perch_rates
from host_tools.analysis.stats import wilson_interval


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("files", nargs="+", metavar="FILE",
                        help="logs, one trial each (a folder of recordings: each inside)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--ignore-crc", action="store_true", help="read uSD logs whose CRC does not match")


def analyze(path: str, log: FlightLog) -> dict[str, Any]:
    seg = segment(log)
    return {"file": path, "source": log.source, "segmentation": seg.to_json(),
            "metrics": trial_metrics(log, seg).to_json()}


def _fmt(v: Any, unit: str = "", digits: int = 3) -> str:
    if v is None:
        return "n/a"
    if isinstance(v, float):
        return f"{v:.{digits}f}{unit}"
    return f"{v}{unit}"


#: (metric, its source field, the words printed) of what a log may not let us compute
_MAY_BE_MISSING = (
    ("impact_speed_mps", "impact_speed_method", "impact speed"),
    ("peak_flip_angle_deg", "peak_flip_angle_source", "flip apex pitch"),
    ("min_theta_deg", None, "flip apex theta"),
    ("thrust_on_s", "thrust_on_source", "thrust on"),
)


def _outcome_text(m: dict[str, Any]) -> str:
    text = m["outcome"]
    if m["abort_reason"]:
        text += f" (the app aborted: {m['abort_reason']})"
    return text


def _not_computed(m: dict[str, Any]) -> list[str]:
    out = []
    for key, why_key, words in _MAY_BE_MISSING:
        if m[key] is None:
            why = m[why_key] if why_key else "needs flipflap.theta"
            out.append(f"{words} ({why})")
    return out


def run(args: argparse.Namespace) -> int:
    flights = trial_paths(args.files)
    files, logs, results, failed = [], [], [], 0
    for flight in flights:
        path = flight_label(flight)
        try:
            with about(path):
                (log,) = load_logs([flight], args.ignore_crc, "flipflap analyze")
                result = analyze(path, log)
        except UsageError as exc:
            if len(flights) == 1:
                raise
            failed += 1  # one bad log is reported; the others are still analysed, and the exit status says so
            print(f"flipflap analyze: error: {exc}", file=sys.stderr)
            continue
        files.append(flight)
        logs.append(log)
        results.append(result)
    if not results:
        raise UsageError(f"none of the {failed} logs could be analysed (each said why above)")
    groups = perch_rates((group_of_log(log), r["metrics"]["perched"])
                         for r, log in zip(results, logs) if r["metrics"]["trial"])
    trials = [r for r in results if r["metrics"]["trial"]]
    k = sum(1 for r in trials if r["metrics"]["perched"])
    n = len(trials)
    lo, hi = wilson_interval(k, n) if n else (0.0, 1.0)
    if args.json:
        print(json.dumps(jsonable({"trials": results, "perched": k, "n": n, "no_trial": len(results) - n,
                                   "perch_rate_ci95": [lo, hi],
                                   "groups": [{**g.group.to_json(), "perched": g.perched, "n": g.n,
                                               "perch_rate_ci95": list(g.ci95)} for g in groups]}), indent=1))
        return 2 if failed else 0
    for r in results:
        seg, m = r["segmentation"], r["metrics"]
        if not m["trial"]:
            print(f"{r['file']}: {m['outcome']}: {m['note']}  [phases from {seg['method']}]")
            continue
        print(f"{r['file']}: {_outcome_text(m)}  [phases from {seg['method']}]")
        if m["note"]:
            print(f"  why              {m['note']}")
        for s in seg["segments"]:
            print(f"  {s['phase']:<9} {s['t_start_s']:10.3f} .. {s['t_end_s']:10.3f} s"
                  f"  ({s['t_end_s'] - s['t_start_s']:.3f} s)")
        print(f"  impact at        {_fmt(m['impact_t_s'], ' s')}  peak {_fmt(m['peak_acc_g'], ' g', 2)}")
        print(f"  impact speed     {_fmt(m['impact_speed_mps'], ' m/s', 2)}  ({m['impact_speed_method']})")
        print(f"  flip apex theta  {_fmt(m['min_theta_deg'], ' deg', 1)}  (the paper's angle: its smallest, theta_min)")
        print(f"  flip apex pitch  {_fmt(m['peak_flip_angle_deg'], ' deg', 1)}  ({m['peak_flip_angle_source']})")
        print(f"  flap duration    {_fmt(m['flap_duration_s'], ' s')}")
        print(f"  thrust on        {_fmt(m['thrust_on_s'], ' s')}  ({m['thrust_on_source']})")
        print(f"  perched          {'yes' if m['perched'] else 'no'}")
        missing = _not_computed(m)
        if missing:
            print(f"  not computed     {'; '.join(missing)}")
    if len(results) > 1:
        none = len(results) - n
        tail = f"; {none} of {len(results)} logs hold no trial" if none else ""
        if n:
            for g in groups:
                glo, ghi = g.ci95
                lead = f"{g.group.label()}: " if len(groups) > 1 else ""
                print(f"{lead}perched {g.perched}/{g.n} = {g.perched / g.n:.0%} "
                      f"(95 % Wilson interval {glo:.0%} .. {ghi:.0%})" + ("" if len(groups) > 1 else tail))
            if len(groups) > 1 and tail:
                print(tail[2:])
        else:
            print(f"no trial in any of the {len(results)} logs")
    return 2 if failed else 0
