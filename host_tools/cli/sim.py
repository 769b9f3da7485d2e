"""`flipflap sim`: simulate one perching trial (or one per strategy) with the C core in the loop.

    flipflap sim --strategy both --v0 2.0 --wall 0 -o out/sim
    flipflap sim --model simplified --strategy flip --v0 1.5 --json

Writes, per strategy, a recording folder DIR/<strategy>/ (cfclient-style CSV + flipflap.json, read
back by `flipflap log`/`plot`/`analyze`), DIR/<strategy>.png (Fig. 9 style: pitch, IMU, motors) and
DIR/<strategy>-poses.png (the chain at the key moments); with `both`, also DIR/comparison.png.
`--animate OUT.gif|OUT.mp4 [--slow N]` writes the maneuver as an animation (both: side by side).
Prints one line per trial; --json prints the summaries instead.

DIR is created when missing. A DIR that already holds files is refused unless --force, which
first removes what sim writes there (the <strategy>/ recordings and every <strategy>*.* and
comparison*.* file at its top level), so no file of an earlier run is left beside the new one;
anything else in DIR is kept. A summary is printed even when DIR cannot be written.
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
from dataclasses import MISSING, fields, replace
from pathlib import Path
from types import SimpleNamespace

import matplotlib.pyplot as plt

from host_tools.cli.flags import SIM_FLAGS, add_vehicle_argument, flag_error
from host_tools.cli.outdir import writable_dir
from host_tools.errors import UsageError
from host_tools.logs import logio
from host_tools.names import STRATEGIES
from host_tools.plots import animation
from host_tools.plots import flight as plots
from host_tools.plots.poses import pose_strip
from host_tools.plots.track import track_from_log
from sim_harness.plants.approach import paper_approach, predict, thrust_total_N
from sim_harness.sensors.motors import resolve_thrust_map
from sim_harness.trial.config import TrialConfig
from sim_harness.vehicles.apply import trial_overrides
from sim_harness.vehicles.profile import load_vehicle


def _trial_defaults() -> SimpleNamespace:
    # The defaults live in TrialConfig alone; the options only show them. Read from the fields, not
    # TrialConfig(): that builds CoreParams, which compiles the core, and `sim -h` needs no compiler.
    return SimpleNamespace(**{f.name: f.default for f in fields(TrialConfig) if f.default is not MISSING})


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--model", default="multilink", help="multilink | simplified (default multilink)")
    parser.add_argument("--strategy", default="both", help="flip | flip-and-flap | both (default both)")
    parser.add_argument("--v0", type=float, default=None,
                        help="speed towards the wall at contact [m/s] (default 2, or --approach paper's)")
    parser.add_argument("--approach", default="steady", choices=("steady", "paper"),
                        help="steady: a steady dash at --v0 (default) | paper: Fig. 8's pitch and thrust for the "
                             "wall, v0 from the start distance (flipflap plan's prediction)")
    parser.add_argument("--distance", type=float, default=None, metavar="M",
                        help="--approach paper: start distance to the wall [m] (default Fig. 8's)")
    parser.add_argument("--wall", type=float, default=0.0, help="wall inclination [deg], 0 vertical, -30 overhang")
    parser.add_argument("--pitch", type=float, default=None, help="nose-down pitch at impact [deg] (default: the core's approach pitch)")
    parser.add_argument("--kp", type=float, default=None, help="flap PD kp [N/rad] (default: the core's)")
    parser.add_argument("--kd", type=float, default=None, help="flap PD kd [N s/rad] (default: the core's)")
    parser.add_argument("--pd-full-scale", type=float, default=None, dest="pd_full_scale",
                        help="PD output for full flap thrust [N] (default: the core's)")
    d = _trial_defaults()
    parser.add_argument("--adhesion", type=float, default=d.adhesion_N,
                        help=f"magnet pull-off capacity [N] (default {d.adhesion_N:g})")
    parser.add_argument("--foot-mu", type=float, default=None, dest="foot_mu", metavar="MU",
                        help="Coulomb friction coefficient of the magnet foot on the wall (dimensionless, 0-10, "
                             "or inf: no limit, the paper's hypothesis; default: the airframe's, inf)")
    parser.add_argument("--airframe", default=None,
                        help=f"parameter set: crazyflie42 (one landing leg) | crazyflie42-four-legs (the paper's four, "
                             f"the front pair landing) | paper (default: the vehicle's, {d.airframe} for cf20)")
    parser.add_argument("--contact-law", default=d.contact_law, dest="contact_law",
                        help=f"held | printed (default {d.contact_law})")
    parser.add_argument("--tie", default=d.tie,
                        help=f"the tie's root hinge: paper (Sec. IV.C's stiff k3, b3) | cable-tie (the tie's own "
                             f"bending, flat, about 0.017 N m/rad) | cable-tie-edgewise (bent across its width) "
                             f"(default {d.tie})")
    parser.add_argument("--body-contact", default=d.body_contact, dest="body_contact",
                        help=f"corners (the body's corners meet the wall) | none (they pass through, as in the "
                             f"paper's model) (default {d.body_contact})")
    parser.add_argument("--magnet-peel", type=float, default=None, dest="magnet_peel",
                        help="capacity lost per newton of shear on the foot (default: the disc's 0.6, derived)")
    parser.add_argument("--magnet-falloff", type=float, default=None, dest="magnet_falloff",
                        help="the magnet's gap falloff length [m] (default 1.5e-3, its thickness)")
    parser.add_argument("--thrust-map", default=d.thrust_map, dest="thrust_map",
                        help=f"app-config | linear | foerster (default {d.thrust_map})")
    parser.add_argument("--motor-tau-up", type=float, default=None, dest="motor_tau_up",
                        help=f"motor lag while a rotor's thrust rises [s] (default: the vehicle's, "
                             f"{d.motor_tau_up_s:g} for cf20)")
    parser.add_argument("--motor-tau-down", type=float, default=None, dest="motor_tau_down",
                        help=f"motor lag while it falls, the spin-down after the cut [s] (default: the vehicle's, "
                             f"{d.motor_tau_down_s:g} for cf20)")
    parser.add_argument("--motor-tau", type=float, default=None, dest="motor_tau",
                        help="one motor lag for both directions [s] (the old single time constant; overrides "
                             "--motor-tau-up and --motor-tau-down)")
    add_vehicle_argument(parser)
    parser.add_argument("--thigh-k", type=float, default=None, dest="thigh_k",
                        help="the thigh's axial spring [N/m] (default: rigid, as the paper's multilink chain; "
                             "paper Table IV's leg springs: 20, 15, 10)")
    parser.add_argument("--thigh-b", type=float, default=None, dest="thigh_b",
                        help="the thigh's axial damper [N s/m], with --thigh-k (default 0; Table IV: 0, 0.4, 0.8)")
    parser.add_argument("--duration", type=float, default=d.duration_s,
                        help=f"simulated time [s] (default {d.duration_s:g})")
    parser.add_argument("--no-cut-watch", dest="cut_watch", action="store_false",
                        help="cut the motors at the 100 Hz core's tick only, not on the 1 kHz sample the cut "
                             "watch detects the hit on (default: the watch, as the firmware)")
    parser.add_argument("--seed", type=int, default=0, help="RNG seed (IMU noise and bias)")
    parser.add_argument("-o", "--out", default=None,
                        help="output folder (recordings and plots), created when missing; none: nothing written")
    parser.add_argument("--force", action="store_true",
                        help="write into a non-empty -o folder, first removing what an earlier sim wrote there")
    parser.add_argument("--json", action="store_true", help="print the summaries as JSON")
    _add_view_arguments(parser)


def _strategies(arg: str) -> tuple[str, ...]:
    if arg == "both":
        return STRATEGIES
    if arg not in STRATEGIES:
        raise UsageError(f"--strategy must be one of {', '.join(STRATEGIES)} or both, got {arg!r}")
    return (arg,)


def build_configs(args: argparse.Namespace):
    """TrialConfig per strategy from the arguments (UsageError on a bad value, naming its flag)."""
    try:
        return _build_configs(args)
    except UsageError as exc:
        raise flag_error(exc, SIM_FLAGS) from None


def _build_configs(args: argparse.Namespace):
    # Deferred: the binding compiles the core at first import; `sim -h` needs no compiler.
    from sim_harness.core.binding import config_from_params
    from sim_harness.trial.config import wall_core

    core_kw = {}
    for name, field in (("kp", "kp"), ("kd", "kd"), ("pd_full_scale", "pdFullScale_N")):
        v = getattr(args, name)
        if v is not None:
            core_kw[field] = v
    if args.pitch is not None:
        core_kw["approachPitch_deg"] = args.pitch
    v0 = 2.0 if args.v0 is None else args.v0
    if args.approach == "paper":
        planned = paper_approach_settings(args)
        core_kw.update(approachPitch_deg=planned.pitch_deg, approachThrust_N=planned.thrust_total_N)
        v0 = planned.normal_speed_mps
    elif args.distance is not None:
        raise UsageError("--distance belongs to --approach paper")
    core = replace(wall_core(args.wall, load_vehicle(args.vehicle).imu.model), **core_kw)
    config_from_params(core)  # one line naming a bad gain, before anything runs
    vehicle = vehicle_overrides(args.vehicle, core.approachThrust_N, args.thrust_map)
    configs = []
    for s in _strategies(args.strategy):
        cfg = TrialConfig(
            model=args.model, strategy=s, v0_mps=v0, wall_alpha_deg=args.wall, core=replace(core, strategy=s),
            seed=args.seed, impact_pitch_deg=core.approachPitch_deg,
            adhesion_N=args.adhesion, foot_mu=args.foot_mu, duration_s=args.duration,
            contact_law=args.contact_law, thrust_map=args.thrust_map, tie=args.tie,
            body_contact=args.body_contact, magnet_peel=args.magnet_peel, magnet_falloff_m=args.magnet_falloff,
            thigh_k_N_per_m=args.thigh_k, thigh_b_Ns_per_m=args.thigh_b, cut_watch=args.cut_watch,
            **{**vehicle, **_explicit(args)},
        )
        cfg.validate()
        configs.append(cfg)
    return configs


def paper_approach_settings(args: argparse.Namespace) -> SimpleNamespace:
    """--approach paper: Fig. 8's pitch and thrust command for the wall, the thrust as the force the
    app asks for (its adapter inverts Foerster's map), and v0 = the normal speed at contact that
    `flipflap plan` predicts from the start distance (rotor drag, the vehicle's map)."""
    s = paper_approach(args.wall)
    if s is None:
        raise UsageError(f"--approach paper: the paper flew only the 0 and -30 deg walls, not --wall {args.wall:g}")
    if args.pitch is not None or args.v0 is not None:
        raise UsageError("--approach paper sets the pitch and v0 itself; leave --pitch and --v0 out")
    if args.distance is not None:
        s = replace(s, distance_m=args.distance)
    pr = predict(load_vehicle(args.vehicle), s, drag="rotor")
    if not pr.reached:
        raise UsageError(f"--approach paper: from {s.distance_m:g} m the vehicle does not reach the wall "
                         "(see flipflap plan)")
    out = SimpleNamespace(pitch_deg=s.pitch_deg, thrust_total_N=thrust_total_N(s.thrust_cmd),
                          normal_speed_mps=pr.normal_speed_mps)
    if not args.json:
        print(f"approach (paper, Fig. 8): pitch {s.pitch_deg:g} deg, thrust {s.thrust_cmd:.0f}, distance "
              f"{s.distance_m:g} m -> v0 {pr.normal_speed_mps:.2f} m/s at contact (flipflap plan, rotor drag)", flush=True)
    return out


def _explicit(args: argparse.Namespace) -> dict:
    """The TrialConfig fields a flag sets over the vehicle's: --airframe, --motor-tau-up/-down,
    and --motor-tau for both directions."""
    out: dict = {}
    if args.airframe is not None:
        out["airframe"] = args.airframe
    up = args.motor_tau if args.motor_tau is not None else args.motor_tau_up
    down = args.motor_tau if args.motor_tau is not None else args.motor_tau_down
    if up is not None:
        out["motor_tau_up_s"] = up
    if down is not None:
        out["motor_tau_down_s"] = down
    return out


def vehicle_overrides(vehicle: str, approach_thrust_N: float, thrust_map: str) -> dict:
    """The TrialConfig fields --vehicle sets (sim_harness.vehicles.apply.trial_overrides), its name
    included; the flags a user gives beat them."""
    from sim_harness.core.binding import lib  # deferred with the binding (see build_configs)

    cmd = float(lib.ffAdapterThrustCommandFromN(approach_thrust_N))
    return {"vehicle": vehicle, **trial_overrides(load_vehicle(vehicle), cmd, resolve_thrust_map(thrust_map))}


def _owned(out: Path) -> list[Path]:
    """What sim writes in `out` (see the module's doc): the only files --force removes."""
    stems = (*STRATEGIES, "comparison")
    return sorted(p for p in out.iterdir()
                  if (p.is_dir() and p.name in STRATEGIES)
                  or (p.is_file() and any(p.name.startswith(f"{s}.") or p.name.startswith(f"{s}-") for s in stems)))


def prepare_out(text: str, force: bool) -> Path:
    """The -o folder, created and checked writable before anything runs (UsageError otherwise)."""
    out = writable_dir(text, "-o")
    if any(out.iterdir()):
        if not force:
            raise UsageError(f"-o {text}: the folder is not empty; choose another or add --force "
                             "(which removes what an earlier sim wrote there)")
        try:
            for p in _owned(out):
                shutil.rmtree(p) if p.is_dir() else p.unlink()
        except OSError as exc:
            raise UsageError(f"-o {text}: cannot remove the earlier run's {exc.filename} ({exc.strerror})") from None
    return out


def run(args: argparse.Namespace) -> int:
    from sim_harness.trial.run import run_trial  # deferred: compiles the core (see build_configs)

    configs = build_configs(args)
    _check_view_arguments(args)
    out = prepare_out(args.out, args.force) if args.out else None
    results = []
    write_error: str | None = None
    for cfg in configs:
        res = run_trial(cfg, record=out is not None or args.animate is not None)
        results.append(res)
        if not args.json:
            m = res.metrics
            print(f"{cfg.strategy}: {res.outcome} ({res.reason}); peak magnet demand "
                  f"{m['peak_magnet_demand_N']:.2f} N, peak pitch rate {m['peak_pitch_rate_dps']:.0f} deg/s, "
                  f"after the impact: rear thrust on {m['thrust_on_s']:.2f} s, motors' electrical energy "
                  f"{m['electrical_energy_J']:.1f} J", flush=True)
        if out is not None and write_error is None:
            try:
                _write(out, res)
            except (OSError, UsageError) as exc:  # the disk filled, the folder went read-only: the summary counts
                write_error = _why(exc)
    if out is not None and len(results) > 1 and write_error is None:
        try:
            _comparison(out, results)
        except (OSError, UsageError) as exc:
            write_error = _why(exc)
    if write_error is None:
        try:
            _views(args, out, results)
        except (OSError, UsageError) as exc:
            write_error = _why(exc)
    if args.json:
        print(json.dumps({"trials": [r.summary() for r in results]}, indent=2, default=_json_default))
    if write_error is not None:
        where = f"-o {args.out}" if args.out else f"--animate {args.animate}"
        raise UsageError(f"{where}: {write_error}; the trials ran and their summaries are printed above")
    return 0


def _add_view_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--animate", metavar="OUT", default=None,
                        help="also write an animation (OUT.gif, or OUT.mp4 with ffmpeg); --strategy both: side by side")
    parser.add_argument("--slow", type=float, default=1.0, help="--animate: N times slower than real time (default 1)")


def _check_view_arguments(args: argparse.Namespace) -> None:
    """Refuse a bad --animate/--slow, and a flag that would do nothing, before anything runs."""
    animation.check_slow(args.slow)
    if args.slow != 1.0 and args.animate is None:
        raise UsageError("--slow goes with --animate (it sets the animation's speed)")
    if args.force and args.out is None:
        raise UsageError("--force goes with -o (it lets sim write into a non-empty folder)")
    if args.animate is not None:
        animation.check_output(args.animate)


def _views(args: argparse.Namespace, out: Path | None, results) -> None:
    """DIR/<strategy>-poses.png for each trial (with -o) and the --animate file."""
    tracks = [track_from_log(r.log, label=r.config.strategy) for r in results if r.log is not None]
    if out is not None:
        for tr in tracks:
            plots.save_figure(pose_strip(tr)[0], out / f"{tr.label}-poses.png")
    if args.animate is not None and tracks:
        path, n = animation.write_animation(tracks, args.animate, slow=args.slow, align=len(tracks) > 1)
        if not args.json:
            print(f"animation: {path} ({n} frames)", flush=True)


def _why(exc: Exception) -> str:
    if isinstance(exc, OSError):
        return f"cannot write {exc.filename or 'the output'} ({exc.strerror or exc})"
    return str(exc)


def _json_default(o):
    if isinstance(o, float) and not math.isfinite(o):
        return None
    if hasattr(o, "item"):
        return o.item()
    raise TypeError(f"not JSON-able: {type(o).__name__}")


def _write(out: Path, res) -> None:
    log = res.log
    folder = out / res.config.strategy
    blocks = {b.name: {"t_s": b.t_s, **b.values} for b in log.blocks}
    meta = json.loads(json.dumps(log.meta, default=_json_default))
    logio.write_recording(folder, blocks, meta, log.events, source="sim")
    _figure(log, out / f"{res.config.strategy}.png")


def _figure(log, path: Path) -> None:
    fig = plots.trial_figure([log], full=True, labels=[path.stem])
    plots.save_figure(fig, path)


def _comparison(out: Path, results) -> None:
    """theta (the paper's angle), pitch and the magnet demand of each strategy on the log's clock."""
    fig, axes = plt.subplots(3, 1, figsize=(9, 9), sharex=True, layout="constrained")
    for res in results:
        label = f"{res.config.strategy}: {res.outcome}"
        for ax, name in zip(axes[:2], ("sim.theta", "sim.pitch")):
            ax.plot(*res.log.signal(name), label=label)
        demand, = axes[2].plot(*res.log.signal("sim.magnetDemand"), label=label)
        # What the magnet held at each instant (it falls with the gap and the peel), beside its demand.
        axes[2].plot(*res.log.signal("sim.magnetCapacity"), color=demand.get_color(), ls=":", lw=1,
                     label=f"{res.config.strategy}: what the magnet holds")
    contact = results[0].metrics.get("contact_t_s")
    if contact is not None:
        for ax in axes:
            ax.axvline(contact, color="0.4", ls="--", lw=0.8,
                       label=f"the foot touches the wall (t = {contact:.3f} s)" if ax is axes[0] else None)
    for ax in axes[:2]:
        plots.clip_angle_axis(ax)
    axes[0].set_ylabel(f"{plots.THETA_LABEL} [deg]")
    axes[1].set_ylabel(f"{plots.PITCH_LABEL} [deg]")
    axes[2].set_ylabel("magnet demand [N]")
    axes[2].set_xlabel("time [s] from the start command (the log's clock, as sim and analyze print it)")
    cfg = results[0].config
    axes[0].set_title(f"{cfg.model} model, v0 = {cfg.v0_mps:g} m/s, wall {cfg.wall_alpha_deg:g} deg")
    for a in axes:
        a.grid(True, alpha=0.3)
        a.legend(fontsize=8, loc="best")
    plots.save_figure(fig, out / "comparison.png")
