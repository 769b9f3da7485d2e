"""`flipflap sitl SCENARIO.json [--json]`: the app's firmware C on the host at 1 kHz, against models of the firmware.

The scenario (docs/safety.md) sets the vehicle's state at t = 0 (supervisor, controller, a streaming
client, motorPowerSet, the IMU), params, and timed events (param writes, IMU readings, high-level
commands, client setpoints). The output says whether go was refused and why, the core's phases,
the motor commands every 10 ms and when and why the maneuver ended.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", type=Path, help="scenario file (JSON; see docs/safety.md)")
    parser.add_argument("--json", action="store_true", help="print the whole outcome as JSON")


def _summary(path: Path, outcome: dict[str, Any]) -> str:
    lines = [f"{path}: refused: {outcome['refused'] or 'no'}"]
    # A param write the app refused (out of range: the old value kept) changes what flew: never hidden.
    lines += [f"  console: {line}" for line in outcome["console"] if "refused" in line]
    lines += [f"  {p['t_s']:7.3f} s  {p['phase']}" for p in outcome["phases"]]
    end = outcome["end"]
    if end is None:
        lines.append("  the maneuver did not end")
    else:
        abort = f" ({outcome['abort']})" if outcome["abort"] else ""
        lines.append(f"  ended at {end['t_s']:.3f} s in {end['phase']}: {end['reason']}{abort}")
    rows = outcome["motors"]
    if end is not None:
        after = [row for row in rows if row[0] > end["t_s"]]
        off = next((row[0] for row in after if not any(row[1:])), None)
        powered = [min(row[1:]) for row in after if off is None or row[0] < off]
        lines.append(f"  after the end: motors off from {off:.2f} s" if off is not None else
                     "  after the end: motors on to the end of the run")
        if powered:
            lines.append(f"  after the end, before that: each motor at {min(powered)} or more")
    lines += [f"  every motor off {a:.3f}-{b:.3f} s ({round((b - a) * 1000) + 1} samples)"
              for a, b in outcome["motors_off"]]
    peak = max((max(row[1:]) for row in rows), default=0)
    lines.append(f"  motors: peak {peak}, at {rows[-1][0]:.2f} s {rows[-1][1:]}" if rows else "  motors: none")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    # Deferred: loading the runner compiles the firmware layer at first use (`sitl -h` needs no compiler).
    from host_tools.sitl import run as sitl_run
    from host_tools.sitl import scenario

    outcome = sitl_run.run(scenario.load(args.scenario))
    print(json.dumps(outcome) if args.json else _summary(args.scenario, outcome))
    return 0
