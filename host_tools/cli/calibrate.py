"""`flipflap calibrate LOG... [-o PROFILE.toml] [--vehicle BASE] [--json]`: what a vehicle's own logs
say about it, each estimate with its uncertainty and the stretch of log it came from, and a profile
holding what was measured (the rest from BASE).

    flipflap calibrate flight.csv usdlog05 -o mine.toml
    flipflap sim --vehicle mine.toml

Per log, whatever it holds: the IMU's noise and bias per axis at rest (found automatically), its
rate (the stabilizer's loop), which IMU most likely made them; with the motors' or the controller's
thrust command and the body-z specific force logged: the hover command (the thrust map's scale
against the weight) and the motors' time constant; with the app's motor-cut probe: the spin-down.
Several logs: each quantity is the inverse-variance mean of the logs that measured it.
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from host_tools.analysis import calibrate as cal
from host_tools.analysis.calibrate import Estimate
from host_tools.cli.flags import add_vehicle_argument
from host_tools.cli.log import load_logs
from host_tools.errors import UsageError
from host_tools.logs.flightlog import FlightLog, jsonable
from host_tools.names import ACC_Z_SIGNALS, COMMAND_SIGNALS
from sim_harness.plants.airframe import G_MPS2
from sim_harness.vehicles import estimate as est
from sim_harness.vehicles.apply import chain_mass_problem
from sim_harness.vehicles.evidence import evidence_line, imu_evidence
from sim_harness.vehicles.profile import VehicleProfile, load_vehicle, to_toml
from sim_harness.vehicles.thrust import motor_thrust_N

#: The motor fit leaves out the first and last second of the airborne stretch (take-off and
#: touchdown: the ground pushes back) and needs at least this much flight in between.
AIRBORNE_TRIM_S = 1.0
AIRBORNE_MIN_S = 3.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("logs", nargs="+", metavar="LOG", help="flight logs (uSD binary, cfclient or tick CSV, recording)")
    parser.add_argument("-o", "--out", default=None, metavar="PROFILE.toml",
                        help="write a profile: what the logs measured, the rest from --vehicle")
    add_vehicle_argument(parser)
    parser.add_argument("--mass", type=float, default=None, metavar="KG", dest="mass_kg",
                        help="the vehicle's weighed mass [kg], for the thrust map's scale (default: --vehicle's)")
    parser.add_argument("--name", default=None, help="the written profile's name (default: the file's stem)")
    parser.add_argument("--ignore-crc", action="store_true", help="read uSD logs whose CRC does not match")
    parser.add_argument("--json", action="store_true", help="print the estimates as JSON")


def estimates_of(log: FlightLog, name: str, base: VehicleProfile, mass_kg: float) -> list[Estimate]:
    """Every estimate the log supports (module docstring)."""
    out = list(cal.imu_at_rest(log, name))
    if log.has("acc.x"):
        rate = cal.sample_rate(log, "acc.x", name)
        if rate is not None:
            out.append(rate)
    cmd_sig, acc_sig = cal.first_signal(log, COMMAND_SIGNALS), cal.first_signal(log, ACC_Z_SIGNALS)
    if cmd_sig is None or acc_sig is None:
        return out
    t_cmd, cmd = cal.collective_command(log, cmd_sig)
    t_acc, az = log.signal(acc_sig)
    if not log.has("acc.x"):
        rate = cal.sample_rate(log, acc_sig, name, key="log_hz")
        if rate is not None:
            out.append(rate)
    h = cal.hover(log, cmd_sig, acc_sig, name)
    if h is not None:
        out.append(h)
        out.extend(_map_scale(h, base, mass_kg))
    probe = cal.find_cut_probe(t_cmd, cmd)
    if probe is not None:
        out.append(est.fit_spin_down(t_acc, az, probe[0], probe[1], base.imu, name))
    on = np.nonzero(cmd > 0.0)[0]
    if on.size:
        a, b = t_cmd[on[0]] + AIRBORNE_TRIM_S, t_cmd[on[-1]] - AIRBORNE_TRIM_S
        if b - a >= AIRBORNE_MIN_S:
            mc, ma = (t_cmd >= a) & (t_cmd <= b), (t_acc >= a) & (t_acc <= b)
            out.append(est.fit_motor_tau(t_cmd[mc], cmd[mc], t_acc[ma], az[ma], base.imu, name))
            out.append(est.replay_residual(t_cmd[mc], cmd[mc], t_acc[ma], az[ma], base.imu, base.motors.tau_up_s, name))
    return out


def _map_scale(h: Estimate, base: VehicleProfile, mass_kg: float) -> list[Estimate]:
    """The base map's scale that makes the hover command hold the weight, m g / (4 F(u_hover)), and
    the other reading of the same hover: the mass the base map holds there, 4 F(u_hover) / g."""
    v_bat = base.battery.voltage_loaded_V
    f = motor_thrust_N(base.motors, h.value, "raw", v_bat)
    scale = mass_kg * G_MPS2 / (4.0 * f)
    df = (motor_thrust_N(base.motors, h.value + 1.0, "raw", v_bat) - f)  # per unit of command
    rel = df * h.sigma / f
    where = f"{base.name}'s raw map at the hover command ({v_bat:g} V)"
    return [Estimate("thrust_map_scale", scale, scale * rel, "", h.stretch_s, h.log,
                     f"weight ({mass_kg * 1e3:g} g) over 4 x {where}"),
            Estimate("hover_mass_kg", 4.0 * f / G_MPS2, 4.0 * f / G_MPS2 * rel, "kg", h.stretch_s, h.log,
                     f"the mass 4 x {where} holds: the vehicle's, if that map is its own")]


def combine(ests: list[Estimate]) -> Estimate:
    """Inverse-variance mean of one quantity's estimates from several logs (per axis for a tuple)."""
    if len(ests) == 1:
        return ests[0]
    vals = np.array([np.atleast_1d(e.value) for e in ests], dtype=float)
    sig = np.array([np.atleast_1d(e.sigma) for e in ests], dtype=float)
    w = 1.0 / np.maximum(sig, 1e-300) ** 2
    v = (w * vals).sum(axis=0) / w.sum(axis=0)
    s = 1.0 / np.sqrt(w.sum(axis=0))
    scalar = not isinstance(ests[0].value, tuple)
    return replace(ests[0], value=float(v[0]) if scalar else tuple(map(float, v)),
                   sigma=float(s[0]) if scalar else tuple(map(float, s)),
                   log=", ".join(e.log for e in ests), method=ests[0].method + f" (mean of {len(ests)} logs)")


def calibrated_profile(base: VehicleProfile, ests: dict[str, Estimate], name: str,
                       mass_kg: float | None) -> tuple[VehicleProfile, set[str]]:
    """base with what the logs measured, each value's source naming its log and stretch (and the
    weighed mass, when given)."""
    values, sources, changed = {}, dict(base.sources), set()
    if mass_kg is not None:
        values["airframe.mass_kg"] = mass_kg
        sources["airframe.mass_kg"] = "calibrate --mass: weighed by the user"
        changed.add("airframe.mass_kg")

    def put(key: str, value, e: Estimate, what: str) -> None:
        values[key] = value
        sources[key] = (f"calibrate: {e.log} t = {e.stretch_s[0]:.2f}-{e.stretch_s[1]:.2f} s: {what} "
                        f"({e.method})")
        changed.add(key)

    imu = base.imu
    for key, est_key, hw, fw in (("acc_noise_density_g_per_rthz", "acc_noise_g", imu.acc_hw_lpf_hz, imu.acc_fw_lpf_hz),
                                 ("gyro_noise_density_dps_per_rthz", "gyro_noise_dps", imu.gyro_hw_lpf_hz,
                                  imu.gyro_fw_lpf_hz)):
        e = ests.get(est_key)
        if e is not None:
            bw = est.noise_bandwidth_hz(hw, fw, imu.read_hz)
            d = float(np.mean(e.value)) / math.sqrt(bw)
            put(f"imu.{key}", d, e, f"noise {_fmt(e.value)} {e.unit} after the filters / sqrt({bw:.1f} Hz)")
    e = ests.get("loop_hz")
    if e is not None:
        put("stabilizer.loop_hz", float(e.value), e, f"{e.value:.1f} +- {e.sigma:.1f} Hz")
    e = ests.get("motor_tau_s")
    if e is not None and math.isfinite(e.value):
        put("motors.tau_up_s", float(e.value), e, f"{e.value:.4f} +- {e.sigma:.4f} s")
    e = ests.get("motor_tau_down_s")
    if e is not None and math.isfinite(e.value):
        put("motors.tau_down_s", float(e.value), e, f"{e.value:.4f} +- {e.sigma:.4f} s")
    e = ests.get("thrust_map_scale")
    if e is not None:
        coef = tuple(c * e.value for c in base.motors.thrust_coefficients)
        put("motors.thrust_coefficients", coef, e, f"{base.name}'s map x {e.value:.3f} +- {e.sigma:.3f}")
    sections = {s: {f: getattr(getattr(base, s), f) for f in getattr(base, s).__dataclass_fields__}
                for s in ("airframe", "imu", "motors", "stabilizer", "battery")}
    for key, v in values.items():
        s, f = key.split(".")
        sections[s][f] = v
    logs = sorted({n for e in ests.values() for n in e.log.split(", ")})
    p = replace(base, name=name, description=f"calibrated from {', '.join(logs)} over {base.name}",
                airframe=replace(base.airframe, **sections["airframe"]), imu=replace(base.imu, **sections["imu"]),
                motors=replace(base.motors, **sections["motors"]),
                stabilizer=replace(base.stabilizer, **sections["stabilizer"]), sources=sources, origin="calibrate")
    return p, changed


def _fmt(v) -> str:
    if isinstance(v, tuple):
        return "[" + ", ".join(f"{x:.4g}" for x in v) + "]"
    return f"{v:.5g}"


def run(args: argparse.Namespace) -> int:
    base = load_vehicle(args.vehicle)
    mass = base.airframe.mass_kg if args.mass_kg is None else args.mass_kg
    if not 0.01 <= mass <= 0.5:
        raise UsageError(f"--mass must be in [0.01, 0.5] kg, got {mass:g}")
    out_path = Path(args.out) if args.out else None
    if out_path is not None and out_path.suffix != ".toml":
        raise UsageError(f"-o {args.out}: a profile is a .toml file")
    logs = load_logs(args.logs, args.ignore_crc, "flipflap calibrate")
    per_log, by_key = [], {}
    for path, log in zip(args.logs, logs):
        name = Path(path).name
        ests = estimates_of(log, name, base, mass)
        ev = imu_evidence(log, name)
        per_log.append({"log": path, "estimates": {e.name: e.to_json() for e in ests}, "imu_evidence": ev})
        for e in ests:
            by_key.setdefault(e.name, []).append(e)
        if not args.json:
            for e in ests:
                res = f", residual {e.residual_rms:.4g} g rms" if e.residual_rms is not None else ""
                pm = "" if e.sigma is None else f" +- {_fmt(e.sigma)}"
                print(f"{name}: {e.name} = {_fmt(e.value)}{pm} {e.unit} "
                      f"(t = {e.stretch_s[0]:.2f}-{e.stretch_s[1]:.2f} s: {e.method}{res})")
            if ev is not None:
                print(f"{name}: {evidence_line(ev)}")
            if not ests:
                print(f"{name}: nothing to measure (no stretch at rest, no thrust command with a specific force)")
    combined = {k: combine(v) for k, v in by_key.items()}
    written, sim_refuses = None, None
    if out_path is not None:
        if not combined:
            raise UsageError(f"-o {args.out}: the logs measured nothing; no profile written")
        prof, changed = calibrated_profile(base, combined, args.name or out_path.stem, args.mass_kg)
        try:
            out_path.write_text(to_toml(prof, base=base.origin if base.origin in ("cf20", "cf21") else None,
                                        only=changed if base.origin in ("cf20", "cf21") else None))
        except OSError as exc:
            raise UsageError(f"-o {args.out}: cannot write ({exc.strerror}); the estimates are printed above") from None
        load_vehicle(str(out_path))  # what was written reads back
        written = str(out_path)
        # Written all the same: plan flies any mass, and the weighed mass is the user's measurement.
        sim_refuses = chain_mass_problem(prof)
        if not args.json:
            print(f"profile: {out_path} ({len(changed)} measured values over {base.name}'s)")
            if sim_refuses is not None:
                print(f"profile: {out_path}: warning: `flipflap sim` refuses it ({sim_refuses}); `plan` takes it")
    if args.json:
        print(json.dumps(jsonable({"base": base.name, "logs": per_log,
                                   "combined": {k: e.to_json() for k, e in combined.items()}, "profile": written,
                                   "sim_refuses": sim_refuses}),
                         indent=2))
    return 0
