"""`flipflap fly`: one perching trial over the radio, recorded to a folder.

Every app param of names.APP_PARAMS (except `go`) is an option named after
it (`flipflap.impactAcc` -> `--impact-acc`); options left out keep the
vehicle's value. The ranges below catch typos before connecting; the firmware
app is the authority (it also refuses combinations, e.g. armDelay not below
duration), and a value it does not take shows in the read-back (exit 2).

`--takeoff H` first climbs to H metres and holds it with the firmware's
high-level commander (a positioning deck is required, else one line, exit 2).

Exit status: 0 perched with every param restored (also over a lossy or slow
link: dropped and late rows are counted in the summary line and the
recording), 1 not perched (abort, timeout), link lost, the vehicle rebooted
(its boot banner or a restarted log tick; the rows after it go to the
recording's after_reboot/ folder), a log block the vehicle refused, or any
param left changed (each named with the value it holds), 2 bad
input or the app refusing the params or the start, 130 Ctrl-C (the outcome is
written to the recording even after a second Ctrl-C).
"""

from __future__ import annotations

import argparse
import math
import re
import sys
from pathlib import Path

from host_tools import names
from host_tools.errors import UsageError
from host_tools.radio.link import DEFAULT_URI, LinkError
from host_tools.radio.trial import Timeouts, TrialRequest, run_trial

# Bounds [lo, hi] in the param's unit (names.APP_PARAMS): the core's limits (FF_CFG_* in
# firmware_app/src/core/ff_core_types.h, seconds = ticks / 100) widened to round numbers, so no
# value the vehicle takes is refused here; tests/radio/test_cmd_fly.py keeps them a superset.
# host_tools cannot import the compiled core (sim_harness), hence the copy.
SANITY_RANGES: dict[str, tuple[float, float]] = {
    "flipflap.pitch": (0.0, 60.0),
    "flipflap.thrust": (0.0, 0.64),  # N, four rotors (Foerster's map at full command: 0.6387 N)
    "flipflap.duration": (0.01, 60.0),
    "flipflap.impactAcc": (0.5, 16.0),
    "flipflap.armDelay": (0.0, 60.0),
    "flipflap.kp": (0.0, 100.0),
    "flipflap.kd": (0.0, 100.0),
    "flipflap.pdFullScale": (0.0099, 100.0),
    "flipflap.flapMax": (0.0, 1.0),
    "flipflap.thetaRef": (90.0, 270.0),
    "flipflap.legAngle": (-90.0, 90.0),
    "flipflap.perchRate": (0.0, 1000.0),
    "flipflap.perchBand": (0.0, 90.0),
    "flipflap.perchHold": (0.0, 60.0),
    "flipflap.flipTimeout": (0.01, 60.0),
    "flipflap.flapTimeout": (0.01, 60.0),
    "flipflap.stuckTime": (0.01, 60.0),
    "flipflap.clipTime": (0.01, 60.0),
    "flipflap.flapArmRate": (5.0, 500.0),
}
TAKEOFF_RANGE_M = (0.2, 2.5)  # above ground effect, below a lab ceiling
REQUIRED = ("flipflap.pitch", "flipflap.thrust", "flipflap.duration", "flipflap.kd")
_INT_CTYPES = ("UINT8", "UINT16", "UINT32")


def option_name(param: str) -> str:
    """`flipflap.impactAcc` -> `impact-acc`."""
    short = param.split(".", 1)[1]
    return re.sub(r"(?<!^)([A-Z])", r"-\1", short).lower()


def _tunables() -> list[names.Param]:
    return [p for p in names.APP_PARAMS if p.name not in ("flipflap.go", "flipflap.strategy")]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--uri", default=DEFAULT_URI, help=f"cflib link URI (default {DEFAULT_URI})")
    parser.add_argument("--strategy", required=True, choices=names.STRATEGIES)
    for p in _tunables():
        lo, hi = SANITY_RANGES.get(p.name, (-math.inf, math.inf))
        unit = f" [{p.unit}]" if p.unit else ""
        parser.add_argument(
            f"--{option_name(p.name)}", dest=p.name, type=float, default=None,
            required=p.name in REQUIRED, metavar="X",
            help=f"{p.brief}{unit}" + ("" if f"{lo:g}..{hi:g}" in p.brief else f", {lo:g}..{hi:g}")
            + ("" if p.name in REQUIRED else " (default: the vehicle's)"))
    parser.add_argument("--timeout", type=float, default=None, metavar="S",
                        help="host-side limit from go to the end [s] (default: the app's duration, flip, flap and perch-hold"
                             " times + 2)")
    parser.add_argument("--takeoff", type=float, default=None, metavar="H",
                        help=f"take off and hover at H m with the high-level commander first "
                             f"({TAKEOFF_RANGE_M[0]:g}..{TAKEOFF_RANGE_M[1]:g}; needs a positioning deck)")
    parser.add_argument("--connect-timeout", type=float, default=15.0, metavar="S",
                        help="longest wait without any answer while connecting [s]; each answer restarts it "
                             "(a slow link's TOCs take long), 20 times it in all")
    parser.add_argument("--toc-cache", default=None, metavar="DIR", help="cflib TOC cache folder (faster connects)")
    parser.add_argument("-o", "--out", required=True, metavar="DIR", help="recording folder to create")


def requested_params(args: argparse.Namespace) -> dict[str, float]:
    """The params to set, checked against the sanity ranges and their firmware types."""
    out: dict[str, float] = {"flipflap.strategy": float(names.STRATEGIES.index(args.strategy))}
    for p in _tunables():
        value = getattr(args, p.name)
        if value is None:
            continue
        lo, hi = SANITY_RANGES.get(p.name, (-math.inf, math.inf))
        opt = f"--{option_name(p.name)}"
        if not math.isfinite(value) or not lo <= value <= hi:
            raise UsageError(f"{opt} {value:g}: outside {lo:g}..{hi:g} {p.unit}".rstrip())
        if p.ctype in _INT_CTYPES and not float(value).is_integer():
            raise UsageError(f"{opt} {value:g}: must be a whole number ({p.ctype})")
        out[p.name] = value
    arm, dur = out.get("flipflap.armDelay"), out.get("flipflap.duration")
    if arm is not None and dur is not None and arm >= dur:
        # the app refuses it too, but only after the params went out over the radio
        raise UsageError(f"--{option_name('flipflap.armDelay')} {arm:g} s: must be below "
                         f"--{option_name('flipflap.duration')} {dur:g} s (the detector would never arm)")
    return out


def host_timeout_s(args: argparse.Namespace) -> float | None:
    if args.timeout is None:
        return None  # radio.Trial derives it from the vehicle's params
    if not (math.isfinite(args.timeout) and 0 < args.timeout <= 600):
        raise UsageError(f"--timeout {args.timeout:g}: outside 0..600 s")
    return float(args.timeout)


def takeoff_m(args: argparse.Namespace) -> float | None:
    if args.takeoff is None:
        return None
    lo, hi = TAKEOFF_RANGE_M
    if not (math.isfinite(args.takeoff) and lo <= args.takeoff <= hi):
        raise UsageError(f"--takeoff {args.takeoff:g}: outside {lo:g}..{hi:g} m")
    return float(args.takeoff)


def run(args: argparse.Namespace) -> int:
    if not (math.isfinite(args.connect_timeout) and 0 < args.connect_timeout <= 600):
        raise UsageError(f"--connect-timeout {args.connect_timeout:g}: outside 0..600 s")
    params = requested_params(args)
    out = Path(args.out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise UsageError(f"{out}: exists and is not an empty folder (a recording is never overwritten)")
    req = TrialRequest(
        uri=args.uri, params=params, timeout_s=host_timeout_s(args),
        timeouts=Timeouts(connect_s=args.connect_timeout),
        toc_cache=args.toc_cache, takeoff_m=takeoff_m(args),
    )

    try:
        outcome = run_trial(req, out)
    except LinkError as exc:
        got = getattr(exc, "trial_outcome", None)
        tail = f"; {got.summary()}; recording {out}" if got is not None else ""
        print(f"flipflap fly: error: {exc}{tail}", file=sys.stderr)
        # Never connected (no Crazyradio, no answer) is bad input, 2; a link lost mid-trial keeps its
        # recording and, like every trial that did not perch, exits 1.
        return 1 if got is not None else 2
    except UsageError as exc:
        got = getattr(exc, "trial_outcome", None)
        if got is not None and got.not_restored:
            raise UsageError(f"{exc}; NOT restored: {', '.join(got.not_restored)}") from None
        raise
    except KeyboardInterrupt as exc:
        got = getattr(exc, "trial_outcome", None)
        if got is not None:
            print(f"flipflap fly: {got.summary()}; recording {out}", file=sys.stderr)
        raise
    print(f"{outcome.summary()}; recording {out}")
    if outcome.result == "refused":
        raise UsageError("the app refused the params (abort reason 'input'): check them against its ranges")
    if outcome.left_changed:
        print("flipflap fly: error: params left changed on the vehicle: "
              + ", ".join(f"{n} = {v} (was {w})" for n, v, w in outcome.left_changed), file=sys.stderr)
        return 1
    return 0 if outcome.result == "perched" else 1
