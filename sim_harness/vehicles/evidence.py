"""Which vehicle flew this log: everything a log holds about its IMU, measured once for `log info`,
`replay` and `calibrate` (docs/vehicles.md, "Which vehicle flew this log")."""

from __future__ import annotations

import numpy as np

from host_tools.analysis.calibrate import imu_at_rest, sample_rate
from host_tools.logs.flightlog import FlightLog
from sim_harness.vehicles.estimate import identify_imu
from sim_harness.vehicles.profile import BUILTINS, load_vehicle


def imu_evidence(log: FlightLog, name: str) -> dict | None:
    """The rest stretch's noise, the largest reading, the IMU's rate, and the candidate most
    likely to have made them (identify_imu over the built-in profiles); None without acc.*."""
    if not all(log.has(f"acc.{a}") for a in "xyz"):
        return None
    rest = {e.name: e for e in imu_at_rest(log, name)}
    acc_noise = rest.get("acc_noise_g")
    gyro_noise = rest.get("gyro_noise_dps")
    max_abs = float(max(np.max(np.abs(log.signal(f"acc.{a}")[1])) for a in "xyz"))
    rate = sample_rate(log, "acc.x", name)
    ident = identify_imu(acc_noise.value if acc_noise else None, gyro_noise.value if gyro_noise else None,
                         max_abs, [load_vehicle(b) for b in BUILTINS])
    return {**ident, "rest_s": list(acc_noise.stretch_s) if acc_noise else None,
            "acc_noise_g": list(acc_noise.value) if acc_noise else None,
            "gyro_noise_dps": list(gyro_noise.value) if gyro_noise else None,
            "imu_rate_hz": rate.value if rate else None}


def evidence_line(ev: dict) -> str:
    """One line a person reads: the verdict and the numbers behind it."""
    bits = []
    if ev["acc_noise_g"] is not None:
        acc = "/".join(f"{1e3 * v:.2f}" for v in ev["acc_noise_g"])
        gyro = "/".join(f"{v:.3f}" for v in ev["gyro_noise_dps"])
        preds = ", ".join(f"{c['imu']} {1e3 * c['acc_noise_pred_g']:.2f} mg / {c['gyro_noise_pred_dps']:.3f} deg/s "
                          f"(score {c['score']:.2f})" for c in ev["candidates"])
        bits.append(f"noise at rest (t = {ev['rest_s'][0]:.1f}-{ev['rest_s'][1]:.1f} s) acc {acc} mg, gyro {gyro} deg/s "
                    f"x/y/z against the datasheets after the filters: {preds}")
    else:
        bits.append("no stretch at rest to measure the noise")
    ruled = [c["imu"] for c in ev["candidates"] if c["ruled_out_by_range"]]
    bits.append(f"largest |acc| {ev['max_abs_acc_g']:.2f} g" + (f" rules out {', '.join(ruled)}" if ruled else ""))
    if ev["imu_rate_hz"] is not None:
        bits.append(f"IMU samples at {ev['imu_rate_hz']:.1f} Hz")
    verdict = ev["most_likely"] or "undecided"
    return f"IMU most likely {verdict}: " + "; ".join(bits)
