"""The perching envelope with the 100 Hz cut and with the 1 kHz cut watch, side by side (issue 20, item 6).

The same trials (multilink, flip-and-flap, the defaults) twice: TrialConfig.cut_watch off (the
motors stop at the core's impact tick, up to 10 ms after the detection and more after the touch)
and on (they stop on the 1 kHz sample the watch detects the hit on). Each seed also moves the
touch 2.5 ms further into the 100 Hz tick, so the 100 Hz cut's delay spans the tick as in flight.
For each wall: the speeds that perched with every seed, the fastest of them, the fastest where
any perched, and the mean time from the foot's first touch to the cut.

    python -m sim_harness.studies.cut_watch   # the table of docs/detector.md
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass

import numpy as np

from sim_harness.trial.config import TrialConfig
from sim_harness.trial.run import run_trial

SPEEDS_MPS: tuple[float, ...] = tuple(float(v) for v in np.arange(0.5, 4.01, 0.25))
WALLS_DEG: tuple[float, ...] = (0.0, -30.0)
SEEDS: tuple[int, ...] = (1, 2, 3, 4)
TICK_PHASE_S = 0.0025  # seed k touches k x 2.5 ms later in the tick: the 100 Hz cut's delay varies as in flight
# A fast flip-and-flap is still swinging onto its legs 3 s after the start (theta 176 deg at 2.25 m/s):
# 5 s lets every trial of the grid settle, so a "timed_out" is a vehicle that never settled, not a cut-short trial.
TRIAL_DURATION_S = 5.0


@dataclass(frozen=True)
class Envelope:
    wall_alpha_deg: float
    cut_watch: bool
    perched_mps: tuple[float, ...]  # speeds where every seed perched
    fastest_mps: float | None  # the fastest of them
    fastest_any_mps: float | None  # the fastest speed where any seed perched
    cut_delay_ms: float  # mean first touch -> motors cut
    timed_out: int  # trials that ended still moving (counted apart from the other failures)


def trial_config(v0_mps: float, wall_alpha_deg: float, seed: int, cut_watch: bool) -> TrialConfig:
    """One trial of the comparison: the touch moves TICK_PHASE_S further into the tick with each seed."""
    return TrialConfig(v0_mps=v0_mps, wall_alpha_deg=wall_alpha_deg, seed=seed, cut_watch=cut_watch,
                       approach_s=0.8 + (seed % 4) * TICK_PHASE_S, duration_s=TRIAL_DURATION_S)


def envelope(wall_alpha_deg: float, cut_watch: bool, speeds=SPEEDS_MPS, seeds=SEEDS) -> Envelope:
    perched, some, delays = [], [], []
    timed_out = 0
    for v0 in speeds:
        n = 0
        for seed in seeds:
            r = run_trial(trial_config(v0, wall_alpha_deg, seed, cut_watch), record=False)
            n += r.outcome == "perched"
            timed_out += r.outcome == "timed_out"
            if r.metrics.get("motor_cut_delay_s") is not None:
                delays.append(r.metrics["motor_cut_delay_s"])
        if n == len(seeds):
            perched.append(v0)
        if n:
            some.append(v0)
    return Envelope(wall_alpha_deg, cut_watch, tuple(perched), max(perched) if perched else None,
                    max(some) if some else None, 1e3 * float(np.mean(delays)) if delays else float("nan"),
                    timed_out)


def report(walls=WALLS_DEG, speeds=SPEEDS_MPS, seeds=SEEDS) -> str:
    lines = [f"flip-and-flap, multilink, defaults; speeds {speeds[0]:g}-{speeds[-1]:g} m/s, seeds {list(seeds)}, "
             f"{TRIAL_DURATION_S:g} s trials",
             f"{'wall':>6} {'cut':>7} {'touch->cut':>11} {'all perched to':>15} {'any to':>7} {'timed out':>9}"
             "   every seed perched at [m/s]"]
    for wall in walls:
        for watch in (False, True):
            e = envelope(wall, watch, speeds, seeds)
            fast = f"{e.fastest_mps:.2f}" if e.fastest_mps is not None else "none"
            some = f"{e.fastest_any_mps:.2f}" if e.fastest_any_mps is not None else "none"
            name = "1 kHz" if watch else "100 Hz"
            lines.append(f"{wall:5.0f}d {name:>7} {e.cut_delay_ms:8.1f} ms {fast:>11} m/s {some:>7} {e.timed_out:>9}   "
                         f"{' '.join(f'{v:g}' for v in e.perched_mps)}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="the vertical wall, two seeds, every half m/s")
    args = parser.parse_args(argv)
    if args.quick:
        print(report((0.0,), tuple(float(v) for v in np.arange(0.5, 4.01, 0.5)), (1, 3)))
    else:
        print(report())
    return 0


if __name__ == "__main__":
    sys.exit(main())
