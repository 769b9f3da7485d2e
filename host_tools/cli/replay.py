"""`flipflap replay LOG... [--impact-acc G] [--until S] [--json]`: would this flight have triggered the detector?

Runs each log's IMU through the C core as the firmware would (sim_harness.core.replay: every 10th
logged filtered sample, the real time between them, the approach armed over the whole log and
restarted after each ending) and reports every detection and the margin: the threshold over the
largest detector signal (deceleration along body x) while armed; then the same for the cut watch
on every logged sample (the 1 kHz false-cut margin). --until S stops S seconds after the log's first
IMU sample: a flight's landing is a hit on the floor the app never arms over, so the margin of the
flight itself is the margin up to it.
"""

from __future__ import annotations

import argparse
import json
import math

import sys

from host_tools.cli.flags import add_vehicle_argument
from host_tools.cli.log import flight_label, load_logs, trial_paths
from host_tools.errors import UsageError
from host_tools.logs.flightlog import jsonable
from sim_harness.vehicles.evidence import evidence_line, imu_evidence
from sim_harness.vehicles.profile import load_vehicle


MAX_UNTIL_S = 86400.0  # a day: longer than any log a Crazyflie records


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("files", nargs="+", metavar="LOG", help="flight logs with acc.* and gyro.* (uSD, CSV, recording)")
    parser.add_argument("--impact-acc", type=float, default=None, metavar="G",
                        help="detector threshold [g] (default: the core's)")
    parser.add_argument("--until", type=float, default=None, metavar="S",
                        help="replay only the first S seconds after each log's first IMU sample (e.g. up to its landing)")
    parser.add_argument("--json", action="store_true",
                        help="print one JSON object (a list of them for several logs)")
    parser.add_argument("--ignore-crc", action="store_true", help="read uSD logs whose CRC does not match")
    add_vehicle_argument(parser)


def run(args: argparse.Namespace) -> int:
    from sim_harness.core.binding import param_ranges
    from sim_harness.core.replay import replay_log

    if args.impact_acc is not None:
        lo, hi, unit = param_ranges()["impactAcc_g"]
        if not (math.isfinite(args.impact_acc) and lo <= args.impact_acc <= hi):
            raise UsageError(f"--impact-acc {args.impact_acc:g} out of range: allowed {lo:g} .. {hi:g} {unit}")
    if args.until is not None and not (math.isfinite(args.until) and 0.0 < args.until <= MAX_UNTIL_S):
        raise UsageError(f"--until {args.until:g} out of range: allowed (0, {MAX_UNTIL_S:g}] s after the log's first IMU sample")
    vehicle = load_vehicle(args.vehicle)
    flights = trial_paths(args.files)
    results, failed = [], 0
    for flight in flights:
        path = flight_label(flight)
        try:
            (log,) = load_logs([flight], args.ignore_crc, "flipflap replay")
            results.append((path, replay_log(log, impact_acc_g=args.impact_acc, until_s=args.until, source=path,
                                             sensor=vehicle.imu.model),
                            imu_evidence(log, path)))
        except UsageError as exc:
            if len(flights) == 1:
                raise
            failed += 1  # one bad log is reported; the others still run, and the exit status says so
            print(f"flipflap replay: error: {exc}", file=sys.stderr)
    if not results:
        raise UsageError(f"none of the {failed} logs could be replayed (each said why above)")
    _print(args, results, vehicle)
    return 2 if failed else 0


def _print(args: argparse.Namespace, results: list, vehicle) -> None:
    if args.json:
        docs = [{"log": path, **r.to_json(), "until_s": args.until, "vehicle": vehicle.name, "imu_evidence": ev}
                for path, r, ev in results]
        print(json.dumps(jsonable(docs[0] if len(docs) == 1 else docs), indent=1))
        return
    for path, r, ev in results:
        if ev is not None:
            print(f"{path}: {evidence_line(ev)}")
            if ev["most_likely"] not in (None, vehicle.imu.model):
                print(f"{path}: warning: --vehicle {vehicle.name} has a {vehicle.imu.model}; the log looks like a "
                      f"{ev['most_likely']}")
        verdict = f"{len(r.detections_s)} detection(s)" if r.detections_s else "no detection"
        print(f"{path}: {verdict}; peak {r.peak_statistic_g:.3f} g at t = {r.peak_t_s:.3f} s against "
              f"{r.threshold_g:.3f} g: margin {r.margin:.2f}x over {r.armed_s:.1f} s armed"
              + ("" if args.until is None else f" (the first {args.until:g} s)"))
        if r.unlogged:
            print(f"  {', '.join(r.unlogged)} not logged: the core's stuck-sensor check is off for them")
        for t in r.detections_s:
            print(f"  detection at t = {t:.3f} s")
        w = f"{len(r.watch_detections_s)} cut(s)" if r.watch_detections_s else "no cut"
        print(f"  cut watch (every sample): {w}; peak {r.watch_peak_statistic_g:.3f} g at t = "
              f"{r.watch_peak_t_s:.3f} s: margin {r.watch_margin:.2f}x")
        for t, reason in r.aborts:
            if reason != "approach_timeout":
                print(f"  ended at t = {t:.3f} s: {reason} (restarted)")
