"""`flipflap vehicle`: a rehearsal Crazyflie with the flipflap app on udp://127.0.0.1:PORT.

Serves stock cflib (so `flipflap fly --uri udp://127.0.0.1:PORT` and cfclient connect) on
loopback only, with the link faults a user chooses, until Ctrl-C or --lifetime-s. The app
behind it is a scripted phase machine (sim_harness/vehicle/crtp.py: approach, impact, flip,
flap, perched over about a second), not yet the firmware layer flying the plant.

Exit status: 0 after Ctrl-C or the lifetime, 2 bad input (a port taken, a fault out of range).
"""

from __future__ import annotations

import argparse
import math
import re
import time

from host_tools import names
from host_tools.errors import UsageError

PHASES = ("approach", "impact", "flip", "flap")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--uri", default="udp://127.0.0.1:19850", help="udp://127.0.0.1:PORT to serve (loopback only; "
                   "default: cflib's udp port, %(default)s)")
    p.add_argument("--log-loss", type=float, default=0.0, metavar="F", help="fraction of log packets lost, 0..0.9")
    p.add_argument("--latency-s", type=float, default=0.0, metavar="S", help="every packet to the host this late [s], 0..2")
    p.add_argument("--jitter-ms", type=int, default=0, metavar="MS",
                   help="each log packet's vehicle stamp up to MS late (the log task's delay), 0..8")
    p.add_argument("--from-connect", action="store_true",
                   help="impair the link from the first packet (default: from the host's first param write)")
    p.add_argument("--outage-on-phase", choices=PHASES, default=None,
                   help="a radio outage (nothing either way) from entering this phase; the app flies on")
    p.add_argument("--outage-s", type=float, default=0.6, metavar="S", help="the outage's length [s], 0..10 (default: %(default)s)")
    p.add_argument("--reboot-on-phase", choices=PHASES, default=None, help="the vehicle reboots on entering this phase")
    p.add_argument("--refuse", action="append", default=[], metavar="PARAM",
                   help="the app refuses any value of this param but its power-on one (repeatable)")
    p.add_argument("--lifetime-s", type=float, default=3600.0, metavar="S", help="serve this long at most [s]")


def _port(uri: str) -> int:
    m = re.fullmatch(r"udp://(127\.0\.0\.1|localhost):(\d{1,5})", uri)
    if not m or not 0 < int(m.group(2)) < 65536:
        raise UsageError(f"--uri {uri!r}: must be udp://127.0.0.1:PORT (loopback only), PORT 1..65535")
    return int(m.group(2))


def _bounded(value: float, lo: float, hi: float, flag: str) -> float:
    if not (math.isfinite(value) and lo <= value <= hi):
        raise UsageError(f"{flag} {value:g}: outside {lo:g}..{hi:g}")
    return value


def run(args: argparse.Namespace) -> int:
    from sim_harness.vehicle.crtp import APP_PARAM_DEFAULTS, RehearsalVehicle, VehicleOptions  # the sim: deferred

    port = _port(args.uri)
    app_params = {p.name for p in names.APP_PARAMS}
    for name in args.refuse:
        if name not in app_params or name == "flipflap.go":
            raise UsageError(f"--refuse {name}: not an app param (one of {', '.join(sorted(app_params - {'flipflap.go'}))})")
    opt = VehicleOptions(
        port=port, lifetime_s=_bounded(args.lifetime_s, 1.0, 86400.0, "--lifetime-s"),
        log_loss=_bounded(args.log_loss, 0.0, 0.9, "--log-loss"),
        latency_s=_bounded(args.latency_s, 0.0, 2.0, "--latency-s"),
        impair_after_first_write=not args.from_connect,
        tick_jitter_ms=int(_bounded(args.jitter_ms, 0, 8, "--jitter-ms")),
        outage_on_phase=(args.outage_on_phase, _bounded(args.outage_s, 0.0, 10.0, "--outage-s"))
        if args.outage_on_phase else None,
        reboot_on_phase=args.reboot_on_phase,
        refuse={n: (APP_PARAM_DEFAULTS[n], APP_PARAM_DEFAULTS[n]) for n in args.refuse},
        end_hold_s=2.5,  # FLIPFLAP_APP_END_HOLD_MS, as the app holds it
    )
    try:
        vehicle = RehearsalVehicle(opt)
    except OSError as exc:
        raise UsageError(f"--uri {args.uri}: cannot serve there ({exc.strerror})") from None
    print(f"flipflap vehicle: serving {vehicle.uri} (Ctrl-C to stop)", flush=True)
    try:
        while vehicle.serving():
            time.sleep(0.2)
    except KeyboardInterrupt:
        pass
    finally:
        vehicle.close()
    return 0
