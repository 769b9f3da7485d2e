"""The study's four limits by bisection, and how each moves across the bracket of every quantity
nobody measured (the sensitivity table of docs/model.md; the study's run in docs/envelope.md).

Without scatter a trial at a given speed is deterministic (its IMU noise is seeded), so a limit is
found by bisection, not by sweeping many trials: scan the speeds on a coarse ladder, take the
longest run of consecutive perched rungs (the faster one on a tie: the paper's series at rising
speed, where perching stops), and bisect between its last rung and the next to `tol_mps`.
Slower rungs that fail and lone perches above the limit are reported beside it (the envelope need
not be one interval).

    .venv/bin/python -m sim_harness.trial.limits --out out/limits

The defaults fly the paper's approach at each wall (Fig. 8: 30 deg and 52,000 at 0 deg, 25 deg and
50,000 at -30 deg; trial.config.wall_core), the force through the thrust map firmware_app/app-config
builds (raw PWM and Foerster's fit while battery compensation is off).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass, replace
from pathlib import Path

from host_tools.folders import ensure_folder
from sim_harness.sensors.motors import resolve_thrust_map
from sim_harness.trial.config import TABLE_IV_THIGHS
from sim_harness.trial.run import TrialConfig, run_trial

CONTACT_SHIFTS_S: tuple[float, ...] = (0.0025, 0.005, 0.0075)
CASES: tuple[tuple[float, str], ...] = ((0.0, "flip"), (0.0, "flip-and-flap"), (-30.0, "flip"), (-30.0, "flip-and-flap"))
LADDER_MPS = tuple(0.25 * k for k in range(1, 19))  # 0.25 .. 4.5 m/s


@dataclass(frozen=True)
class Limit:
    v_max_mps: float | None  # None: nothing on the ladder perched
    fails_below: tuple[float, ...]  # ladder speeds under the limit that did not perch
    failure: str  # the outcome just above the limit
    perches_above: tuple[float, ...]  # ladder speeds above the limit that perched anyway
    trials: int


def _perches(cfg: TrialConfig, v: float) -> tuple[bool, str]:
    res = run_trial(replace(cfg, v0_mps=v), record=False)
    return res.outcome == "perched", res.outcome


def max_perch_speed(cfg: TrialConfig, tol_mps: float = 0.02) -> Limit:
    """The fastest perching speed of cfg's case (wall, strategy, constants), by ladder and bisection."""
    rungs = [(v, *_perches(cfg, v)) for v in LADDER_MPS]
    n = len(rungs)
    ok = [i for i, (_, p, _) in enumerate(rungs) if p]
    if not ok:
        return Limit(None, (), rungs[0][2], (), n)
    runs: list[tuple[int, int]] = []  # (length, last index) of each run of perched rungs
    for i in ok:
        if runs and runs[-1][1] == i - 1:
            runs[-1] = (runs[-1][0] + 1, i)
        else:
            runs.append((1, i))
    top = max(runs)[1]
    fails_below = tuple(v for v, p, _ in rungs[:top] if not p)
    above = tuple(v for v, p, _ in rungs[top + 1:] if p)
    if top == len(rungs) - 1:
        return Limit(rungs[top][0], fails_below, "perched at the fastest rung", (), n)
    lo, hi, failure = rungs[top][0], rungs[top + 1][0], rungs[top + 1][2]
    while hi - lo > tol_mps:
        mid = 0.5 * (lo + hi)
        p, out = _perches(cfg, mid)
        n += 1
        if p:
            lo = mid
        else:
            hi, failure = mid, out
    return Limit(round(0.5 * (lo + hi), 3), fails_below, failure, above, n)


def four_limits(base: TrialConfig, core_changes: dict | None = None) -> dict[str, Limit]:
    """The four cases' limits; core_changes on each case's own core (the approach is the wall's)."""
    out = {}
    for wall, strategy in CASES:
        cfg = replace(base, wall_alpha_deg=wall, strategy=strategy)
        if core_changes:
            cfg = replace(cfg, core=replace(cfg.approach_core(), **core_changes))
        out[f"{wall:g} deg {strategy}"] = max_perch_speed(cfg)
    return out


#: Every quantity without a measurement, bracketed from its sources: label -> (the two ends, each a
#: setting label and the TrialConfig fields it changes). The nominal row is the default trial.
BRACKETS: dict[str, tuple[tuple[str, dict], ...]] = {
    # Paper Sec. V: "about 1 N" per magnet, one significant figure.
    "magnet capacity per magnet (about 1 N)": (("0.95 N", {"adhesion_N": 0.95}), ("1.05 N", {"adhesion_N": 1.05})),
    # Derived (airframe.Contact): a rigid disc tipping about its edge, thickness / radius = 0.6; a
    # shear carried at the contact face without tipping is 0.
    "magnet peel per newton of shear (0.6)": (("0", {"magnet_peel": 0.0}), ("0.6", {"magnet_peel": 0.6})),
    # A disc magnet's pull decays over a length of the order of its 1.5 mm thickness: half to twice.
    "magnet gap falloff length (1.5 mm)": (("0.75 mm", {"magnet_falloff_m": 0.75e-3}),
                                           ("3 mm", {"magnet_falloff_m": 3.0e-3})),
    # CrazyS's 25 ms (airframe.Rotors) to the largest published Crazyflie figure, 180 ms.
    "rotor spin-down time constant (25 ms)": (("25 ms", {"motor_tau_down_s": 0.025}),
                                              ("180 ms", {"motor_tau_down_s": 0.18})),
    # A magnet vendor's shear hold, 15 % of the pull, to the paper's hypothesis d (no limit).
    "foot friction mu (no limit)": (("0.15", {"foot_mu": 0.15}), ("no limit", {"foot_mu": math.inf})),
    # The paper's locked hinge (nominal) against the strap's own bending, flat and edgewise
    # (airframe.CableTie: 0.017 and 0.10 N m/rad): the orientation is not in the paper.
    "tie (Sec. IV.C's locked hinge)": (("cable tie, flat", {"tie": "cable-tie"}),
                                       ("cable tie, edgewise", {"tie": "cable-tie-edgewise"})),
    # The paper's Kn is a numerical stiffness: half and twice (with its dampers).
    "wall contact stiffness Kn (2e4 N/m)": (("x0.5", {"contact_scale": 0.5}), ("x2", {"contact_scale": 2.0})),
    # The bottom of the swing: the corners meet the wall (nominal) or not at all (the paper's model).
    "body's wall contact (corners)": (("none", {"body_contact": "none"}),),
    # One landing leg (nominal) or the paper's four, the front pair landing (airframe.py).
    "landing legs (one)": (("four, front pair", {"airframe": "crazyflie42-four-legs"}),),
}


def sensitivity(base: TrialConfig, factors: tuple[float, ...] = (0.5, 2.0)) -> dict[str, dict[str, dict[str, Limit]]]:
    """{quantity: {setting: limits}}: every bracket of BRACKETS at its ends, the cable tie halved and
    doubled, the leg joints halved and doubled, the thigh as Table IV's leg springs, the flap's PD
    full scale, where contact falls in the tick, and the other thrust map at the same command."""
    out: dict[str, dict[str, dict[str, Limit]]] = {}
    for label, ends in BRACKETS.items():
        out[label] = {setting: four_limits(replace(base, **changes)) for setting, changes in ends}
    # The tie's own bending, halved and doubled (its E I is uncertain by about that: PA66's modulus
    # is 2.3x higher dry than conditioned).
    out["tie bending"] = {f"cable tie{'' if f == 1 else f' x{f:g}'}": four_limits(replace(base, tie="cable-tie", tie_stiffness_scale=f))
                          for f in (1.0, *factors)}
    out["leg joint impedance (k and b of every joint)"] = {
        f"x{f:g}": four_limits(replace(base, leg_stiffness_scale=f)) for f in factors}
    # The thigh as the simplified model's leg spring instead of rigid: Table IV's three groups.
    out["thigh axial spring (k_k, b_k)"] = {f"Table IV ({k:g} N/m, {b:g} N s/m)": four_limits(
        replace(base, thigh_k_N_per_m=k, thigh_b_Ns_per_m=b)) for k, b in TABLE_IV_THIGHS}
    # The PD output's normalisation, a design choice the paper leaves open (the core's default 2 N).
    full_scale_N = base.approach_core().pdFullScale_N
    out["flap PD full scale (2 N)"] = {f"x{f:g}": four_limits(base, {"pdFullScale_N": full_scale_N * f})
                                       for f in factors}
    # Where contact falls in the 100 Hz tick sets the detection delay (nominal: 0.6 ms before a tick,
    # seen 10.6 ms later); a later contact is seen sooner.
    out["contact time within the tick"] = {f"+{1e3 * d:g} ms": four_limits(replace(base, approach_s=base.approach_s + d))
                                           for d in CONTACT_SHIFTS_S}
    other = "linear" if resolve_thrust_map(base.thrust_map) == "foerster" else "foerster"
    out["thrust map"] = {other: four_limits(replace(base, thrust_map=other))}
    return out


def _fmt(lim: Limit) -> str:
    if lim.v_max_mps is None:
        return f"none ({lim.failure})"
    s = f"{lim.v_max_mps:.2f}"
    if lim.fails_below:
        s += " (fails at " + ", ".join(f"{v:g}" for v in lim.fails_below) + ")"
    if lim.perches_above:
        s += " (perches again at " + ", ".join(f"{v:g}" for v in lim.perches_above) + ")"
    return s


def main(argv: list[str] | None = None) -> int:
    from sim_harness.core.binding import CoreParams, config_from_params

    ap = argparse.ArgumentParser(prog="python -m sim_harness.trial.limits", description=__doc__.splitlines()[0])
    ap.add_argument("--thrust-map", default="app-config", help="app-config | linear | foerster")
    ap.add_argument("--thrust", type=float, default=None,
                    help="approach thrust, all four rotors [N], on both walls (default: each wall's, Fig. 8)")
    ap.add_argument("--no-sensitivity", action="store_true", help="the four limits only")
    ap.add_argument("--out", type=Path, default=None, help="folder for limits.json")
    args = ap.parse_args(argv)
    core = None if args.thrust is None else CoreParams(approachThrust_N=args.thrust)
    base = TrialConfig(thrust_map=args.thrust_map, core=core)
    base.validate()
    config_from_params(base.approach_core())  # a bad --thrust is one line before any trial runs
    if args.out is not None:
        ensure_folder(args.out, f"--out {args.out}")  # before minutes of trials, not after
    thrusts = {f"{w:g} deg": replace(base, wall_alpha_deg=w).approach_core().approachThrust_N for w in (0.0, -30.0)}
    result: dict = {"config": {"thrust_map": base.thrust_map, "approachThrust_N": thrusts}}
    limits = four_limits(base)
    result["limits"] = {k: vars(v) for k, v in limits.items()}
    print("| case | max perch speed [m/s] | failure above | trials |")
    print("|---|---|---|---|")
    for k, v in limits.items():
        print(f"| {k} | {_fmt(v)} | {v.failure} | {v.trials} |", flush=True)
    if not args.no_sensitivity:
        sens = sensitivity(base)
        result["sensitivity"] = {c: {s: {k: vars(v) for k, v in lims.items()} for s, lims in d.items()} for c, d in sens.items()}
        print("\n| constant | setting | " + " | ".join(limits) + " |")
        print("|---|---|" + "---|" * len(limits))
        print("| (nominal) | | " + " | ".join(_fmt(v) for v in limits.values()) + " |")
        for c, d in sens.items():
            for s, lims in d.items():
                print(f"| {c} | {s} | " + " | ".join(_fmt(v) for v in lims.values()) + " |", flush=True)
    if args.out is not None:
        (args.out / "limits.json").write_text(json.dumps(result, indent=1))
    return 0


def _main_one_line(argv: list[str] | None = None) -> int:
    """main, with bad input as one line and exit status 2 (what the `flipflap` commands do)."""
    from host_tools.errors import UsageError

    try:
        return main(argv)
    except UsageError as exc:
        print(f"python -m sim_harness.trial.limits: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(_main_one_line())
