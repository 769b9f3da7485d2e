"""`flipflap demo`: the C core over a scripted impact, in both strategies; prints its phase changes.

The script (sim_harness.sensors.scenario): hover, start, approach at 30 deg nose-down,
a wall contact filtered as the firmware filters the IMU, the flip up on the
leg, the downswing (braked by the core's rear-pair thrust in flip-and-flap)
and the settling. Like every simulation command, this one reaches into sim_harness (the core
binding lives there), and only inside run().
"""

from __future__ import annotations

import argparse
import math

from host_tools.errors import UsageError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--v0", type=float, default=2.0, help="speed into the wall [m/s] (default 2.0)")
    parser.add_argument("--strategy", choices=("both", "flip", "flip-and-flap"), default="both",
                        help="strategy to run (default: both)")
    parser.add_argument("--seed", type=int, default=0, help="IMU noise seed (default 0)")


def run(args: argparse.Namespace) -> int:
    if not (0.05 <= args.v0 <= 10.0) or not math.isfinite(args.v0):
        raise UsageError(f"--v0 {args.v0} out of range: allowed 0.05 .. 10 m/s")
    if args.seed < 0:  # numpy's generator refuses it with a traceback
        raise UsageError(f"--seed must be a non-negative integer, got {args.seed}")
    # Deferred: the binding compiles the core at first import (`demo -h` needs no compiler); no
    # compiler or missing sources are one-line errors (host_tools.cbuild).
    from sim_harness.core.binding import Core, CoreParams
    from sim_harness.sensors.scenario import Scenario, run_scripted

    strategies = ("flip", "flip-and-flap") if args.strategy == "both" else (args.strategy,)
    sc = Scenario(v0_mps=args.v0, seed=args.seed)
    print(f"scripted impact at {sc.v0_mps:g} m/s, 30 deg nose-down, contact at tick "
          f"{1 + int(round((sc.hover_s + sc.approach_s) * 100))}")
    for strategy in strategies:
        core = Core(CoreParams(strategy=strategy))
        result = run_scripted(core.step, sc, watch=core.watch)
        print(f"\n[{strategy}]")
        print(f"  {'tick':>5} {'t [s]':>6}  {'phase':<9} {'theta [deg]':>11} {'rate [deg/s]':>12}  note")
        prev = None
        for i, out in enumerate(result.outputs):
            if out.phase == prev:
                continue
            note = ""
            if out.phase == "impact":
                note = f"detector {out.detect_g:.1f} g"
            elif out.phase == "abort":
                note = f"reason {out.abort_reason}"
            elif out.phase == "flap":
                note = f"rear thrust {out.flap_thrust:.2f}"
            print(f"  {i + 1:>5} {result.t_s[i]:>6.2f}  {out.phase:<9} {math.degrees(out.theta_rad):>11.1f} "
                  f"{math.degrees(out.theta_rate_radps):>12.1f}  {note}")
            prev = out.phase
    return 0
