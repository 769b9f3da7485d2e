"""`flipflap plan`: the approach a setting flies (normal speed at contact, time, height change, pitch),
or the setting that flies a wanted speed (`--speed V`).

    flipflap plan --pitch 30 --thrust 52000 --distance 2.4
    flipflap plan --wall -30 --speed 2.0 --vehicle cf21 --json

Settings left out take the paper's Fig. 8 values for the wall (0: 30 deg, 52,000, 2.4 m; -30: 25 deg,
50,000, 1.8 m), and the paper's result with them is printed beside the prediction as a check.
The prediction is given at both ends of the drag bracket (sim_harness/plants/approach.py) and, for a
map that depends on the battery (raw commands through a motor-voltage fit), at both ends of the
profile's battery bracket. `--speed` solves the thrust unless --thrust is given, then the distance.
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import asdict

from host_tools.cli.flags import add_vehicle_argument, flag_error
from host_tools.errors import UsageError
from host_tools.logs.flightlog import jsonable
from sim_harness.plants import approach as ap
from sim_harness.plants.airframe import G_MPS2
from sim_harness.vehicles.profile import VehicleProfile, load_vehicle
from sim_harness.vehicles.thrust import THRUST_MODES


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--pitch", type=float, default=None, help="nose-down approach pitch [deg] (default: Fig. 8's for the wall)")
    parser.add_argument("--thrust", type=float, default=None, help="thrust command 0..65535 (default: Fig. 8's for the wall)")
    parser.add_argument("--distance", type=float, default=None, help="start distance to the wall [m] (default: Fig. 8's)")
    parser.add_argument("--wall", type=float, default=0.0, help="wall inclination [deg], 0 vertical, -30 overhang (default 0)")
    parser.add_argument("--speed", type=float, default=None, metavar="V",
                        help="wanted normal speed at contact [m/s]: solve the thrust (or, with --thrust, the distance)")
    parser.add_argument("--thrust-mode", default="raw", choices=THRUST_MODES, dest="thrust_mode",
                        help="raw: battery compensation off, as the app is built (default) | compensated")
    add_vehicle_argument(parser)
    parser.add_argument("--json", action="store_true", help="print the predictions as JSON")


def _settings(args: argparse.Namespace) -> ap.ApproachSettings:
    paper = ap.paper_approach(args.wall)
    missing = [flag for flag, v in (("--pitch", args.pitch), ("--thrust", args.thrust), ("--distance", args.distance))
               if v is None]
    if paper is None and missing and not (args.speed is not None and missing == ["--thrust"]):
        raise UsageError(f"--wall {args.wall:g}: the paper flew only 0 and -30; give {', '.join(missing)}")
    pick = lambda v, d: d if v is None else v  # noqa: E731
    return ap.ApproachSettings(
        pitch_deg=pick(args.pitch, paper.pitch_deg if paper else None),
        thrust_cmd=pick(args.thrust, paper.thrust_cmd if paper else 0.0),
        distance_m=pick(args.distance, paper.distance_m if paper else None),
        wall_alpha_deg=args.wall, thrust_mode=args.thrust_mode)


def _batteries(profile: VehicleProfile, mode: str) -> list[float]:
    b = profile.battery
    if mode == "raw" and profile.motors.thrust_map == "vmotor-cubic":
        return [b.voltage_bracket_V[0], b.voltage_loaded_V, b.voltage_bracket_V[1]]
    return [b.voltage_loaded_V]


def plan(args: argparse.Namespace) -> dict:
    """Everything `plan` prints, as one JSON-able dict."""
    if args.speed is not None and not (0.05 <= args.speed <= 10.0):
        raise UsageError(f"--speed must be in [0.05, 10] m/s, got {args.speed:g}")
    if args.speed is not None and args.thrust is not None and args.distance is not None:
        raise UsageError("--speed solves the thrust or the distance: leave one of --thrust, --distance out")
    profile = load_vehicle(args.vehicle)
    s = _settings(args)
    solve = None if args.speed is None else ("distance" if args.thrust is not None else "thrust")
    rows = []
    for drag in ap.DRAGS:
        for v_bat in _batteries(profile, s.thrust_mode):
            flown = s
            solved = None
            if solve == "thrust":
                solved = ap.solve_thrust(profile, s, args.speed, drag, v_bat)
                flown = ap.ApproachSettings(s.pitch_deg, solved, s.distance_m, s.wall_alpha_deg, s.thrust_mode)
            elif solve == "distance":
                solved = ap.solve_distance(profile, s, args.speed, drag, v_bat)
                flown = ap.ApproachSettings(s.pitch_deg, s.thrust_cmd, solved, s.wall_alpha_deg, s.thrust_mode)
            pr = None if solved is not None and math.isnan(solved) else ap.predict(profile, flown, drag, v_bat)
            rows.append({"drag": drag, "battery_V": v_bat, "solved": solve, "solved_value": solved,
                         "settings": asdict(flown), "prediction": None if pr is None else asdict(pr),
                         "weight": None if pr is None else _weight(profile, flown, pr, v_bat)})
    paper = ap.paper_approach(args.wall)
    check = None
    if paper is not None:
        check = {"settings": asdict(paper), "max_perch_speed_mps": ap.PAPER_MAX_PERCH_SPEED_MPS[args.wall],
                 "source": "paper Fig. 8 and Sec. IV.D: flip-and-flap perched up to about this normal speed"}
    return {"vehicle": profile.name, "thrust_mode": s.thrust_mode, "speed_wanted_mps": args.speed,
            "rows": rows, "paper": check}


def _weight(profile: VehicleProfile, s: ap.ApproachSettings, pr: ap.ApproachPrediction, v_bat: float) -> dict:
    """Whether the thrust's vertical part holds the weight at the pitch, and the command that would:
    below it the vehicle sinks the whole approach (a fall, at a low command), whatever its speed at the wall."""
    weight_N = profile.airframe.mass_kg * G_MPS2
    cos_pitch = math.cos(math.radians(s.pitch_deg))
    return {"weight_N": weight_N, "vertical_thrust_N": pr.thrust_total_N * cos_pitch,
            "holds_weight": pr.thrust_total_N * cos_pitch >= weight_N,
            "level_thrust_cmd": ap.command_for_total_thrust(profile, weight_N / cos_pitch, s.thrust_mode, v_bat)}


#: ApproachSettings' field labels -> the flags that set them.
PLAN_FLAGS = {"pitch": "--pitch", "thrust": "--thrust", "distance": "--distance", "wall": "--wall"}


def run(args: argparse.Namespace) -> int:
    try:
        out = plan(args)
    except UsageError as exc:
        raise flag_error(exc, PLAN_FLAGS) from None
    if args.json:
        print(json.dumps(jsonable(out), indent=2))
        return 0
    for r in out["rows"]:
        s, p = r["settings"], r["prediction"]
        where = f"drag {r['drag']}, battery {r['battery_V']:.2f} V"
        if p is None:
            print(f"{where}: no {r['solved']} gives {out['speed_wanted_mps']:g} m/s "
                  f"(even the extreme falls short)")
            continue
        setting = f"pitch {s['pitch_deg']:g} deg, thrust {s['thrust_cmd']:.0f}, distance {s['distance_m']:.2f} m"
        if not p["reached"]:
            print(f"{where}: {setting}: does not reach the wall within {ap.T_MAX_S:g} s "
                  f"(it sinks or stalls: speed {p['speed_mps']:.2f} m/s, climb {p['climb_deg']:.0f} deg)")
            continue
        print(f"{where}: {setting}: normal speed {p['normal_speed_mps']:.2f} m/s at contact after "
              f"{p['time_to_contact_s']:.2f} s, height change {p['height_change_m']:+.2f} m, pitch {p['pitch_deg']:g} deg "
              f"(thrust {p['thrust_total_N']:.3f} N)")
        w = r["weight"]
        if not w["holds_weight"]:
            need = "no command (beyond full scale)" if math.isnan(w["level_thrust_cmd"]) else \
                f"a thrust of {w['level_thrust_cmd']:.0f}"
            print(f"  warning: thrust {s['thrust_cmd']:.0f} cannot hold the weight at {s['pitch_deg']:g} deg: its vertical "
                  f"part is {w['vertical_thrust_N']:.3f} N against {w['weight_N']:.3f} N "
                  f"({100 * w['vertical_thrust_N'] / w['weight_N']:.0f} %), so the vehicle sinks all the way to the "
                  f"wall; holding height needs {need}")
    if out["paper"] is not None:
        ps = out["paper"]["settings"]
        print(f"paper (Fig. 8, wall {ps['wall_alpha_deg']:g} deg): pitch {ps['pitch_deg']:g} deg, thrust "
              f"{ps['thrust_cmd']:.0f} (raw PWM), distance {ps['distance_m']:g} m; flip-and-flap perched up to "
              f"about {out['paper']['max_perch_speed_mps']:g} m/s")
    return 0
