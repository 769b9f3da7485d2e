"""`flipflap animate RECORDING -o OUT.gif|OUT.mp4 [--sim SIMDIR] [--slow N]`: watch the maneuver.

A simulated recording (`flipflap sim -o DIR` writes DIR/<strategy>/) is drawn as the chain the plant
computed; a flight log, which holds a pitch but no positions, as a rigid body turning about its foot
(phases from the log). `--sim` puts a simulated trial beside it, both aligned at their contact.
OUT.png or OUT.svg writes the pose strip of the key moments instead.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from host_tools.cli.flags import add_vehicle_argument
from host_tools.cli.log import load_logs
from host_tools.cli.outdir import FORCE_HELP, new_file
from host_tools.errors import UsageError
from host_tools.plots import animation
from host_tools.plots.flight import FORMATS as STILL_FORMATS
from sim_harness.vehicles.profile import load_vehicle
from sim_harness.trial.config import ALPHA_RANGE_DEG


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("recording", metavar="RECORDING", help="a simulated recording or a flight log")
    parser.add_argument("-o", "--out", required=True, metavar="OUT",
                        help=f"animation ({' or '.join(animation.FORMATS)}) "
                             f"or pose strip ({' or '.join(STILL_FORMATS)})")
    parser.add_argument("--sim", metavar="SIMDIR", help="a simulated recording to show beside it, aligned at contact")
    parser.add_argument("--slow", type=float, default=1.0, help="play N times slower than real time (default 1)")
    parser.add_argument("--wall", type=float, default=None,
                        help="wall inclination for a flight log [deg] (default: the --sim trial's, else 0)")
    parser.add_argument("--force", action="store_true", help=FORCE_HELP)
    parser.add_argument("--ignore-crc", action="store_true", help="read uSD logs whose CRC does not match")
    add_vehicle_argument(parser)


def run(args: argparse.Namespace) -> int:
    from host_tools.plots.track import track_from_log

    ext = Path(args.out).suffix.lower()
    still = ext in STILL_FORMATS
    if not still:
        animation.check_output(args.out)  # before any work: extension, folder, ffmpeg for MP4
    animation.check_slow(args.slow)
    new_file(args.out, "-o", args.force)
    lo, hi = ALPHA_RANGE_DEG
    if args.wall is not None and not (math.isfinite(args.wall) and lo <= args.wall <= hi):
        raise UsageError(f"--wall {args.wall:g}: outside {lo:g}..{hi:g} deg (0 vertical, -90 a ceiling, 90 a floor)")
    if still and args.sim:
        raise UsageError("--sim goes with an animation (.gif or .mp4), not a pose strip")
    (log,) = load_logs([args.recording], args.ignore_crc, "flipflap animate")
    sim_track = None
    if args.sim:
        (sim_log,) = load_logs([args.sim], args.ignore_crc, "flipflap animate")
        sim_track = track_from_log(sim_log, label=f"{_name(args.sim)} (simulated)")
        if sim_track.kind != "chain":
            raise UsageError(f"{args.sim}: not a simulated recording (no sim.leg* positions; "
                             "`flipflap sim -o DIR` writes DIR/<strategy>/)")
    wall = args.wall
    if wall is None and sim_track is not None:
        wall = math.degrees(sim_track.wall_alpha_rad)
    geometry = _rigid_geometry(sim_track) if sim_track is not None else _vehicle_geometry(args.vehicle)
    track = track_from_log(log, label=_name(args.recording), geometry=geometry, wall_deg=wall)
    if still:
        from host_tools.plots.flight import save_figure
        from host_tools.plots.poses import pose_strip

        fig, moments = pose_strip(track)
        out = save_figure(fig, args.out)
        print(f"wrote {out}: {', '.join(m for m, _ in moments)}")
        return 0
    tracks = [track] if sim_track is None else [track, sim_track]
    if len(tracks) > 1 and any(t.contact_t_s is None for t in tracks):
        missing = next(t.label for t in tracks if t.contact_t_s is None)
        raise UsageError(f"{missing}: no contact found, so the two cannot be aligned")
    out, n = animation.write_animation(tracks, args.out, slow=args.slow, align=len(tracks) > 1)
    print(f"wrote {out}: {n} frames at {animation.FPS} fps" + (f", {args.slow:g}x slower" if args.slow != 1 else ""))
    return 0


def _name(path: str) -> str:
    p = Path(path)
    return p.name or str(p)


def _vehicle_geometry(vehicle: str):
    """A flight log's drawing with the vehicle's arms (motors on the diagonals, so arm / sqrt 2 along x)."""
    from dataclasses import replace

    from host_tools.plots.track import FLIGHT_GEOMETRY  # deferred as in run(): the plots load matplotlib

    p = load_vehicle(vehicle)
    x = p.airframe.arm_m / math.sqrt(2.0)
    (_, z0), (_, z1) = FLIGHT_GEOMETRY.body_corners_m[:2]
    return replace(FLIGHT_GEOMETRY, body_corners_m=((x, z0), (x, z1), (-x, z1), (-x, z0)), rotor_x_m=(x, -x),
                   source=f"{p.name}'s arms, paper L0 = 0.15 m")


def _rigid_geometry(sim_track):
    """The simulated airframe for the flight's rigid drawing: its body, rotors and the foot where
    the chain put it at the contact (in the body frame)."""
    from dataclasses import replace

    k = sim_track.index(sim_track.contact_t_s) if sim_track.contact_t_s is not None else 0
    d = sim_track.legs_m[k, -1] - sim_track.com_m[k]
    phi = float(sim_track.pitch_rad[k])
    c, s = math.cos(phi), math.sin(phi)
    foot = (c * d[0] + s * d[1], -s * d[0] + c * d[1])
    return replace(sim_track.geometry, foot_m=(float(foot[0]), float(foot[1])),
                   source="the --sim airframe, rigid at its contact pose")
