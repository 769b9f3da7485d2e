"""Calibration estimators that need the sensor model: the motors' time constants fitted through the
IMU's filter chain, and which IMU a log's noise and range point to (docs/vehicles.md, "Calibrate").

The accelerometer a log holds is the body's specific force through the sensor's own low-pass (first
order at the profile's hardware cut-off) and the firmware's 2-pole low-pass (sensors/imu.py's
lpf2p) at the read rate. Every model below passes through the same chain, so the filters' lag is not
mistaken for the motors'.
"""

from __future__ import annotations

import math
from typing import Callable, Sequence

import numpy as np

from host_tools.analysis.calibrate import Estimate, tau_int
from sim_harness.sensors.imu import lpf2p_coefficients, lpf2p_reference
from sim_harness.vehicles.profile import ImuSpec, VehicleProfile

#: The time-constant search: 2 ms .. 1 s (past both ends of the published 12.5-180 ms), 17 % steps
#: (the minimum is then placed by a parabola through its neighbours).
TAU_GRID_S = np.geomspace(0.002, 1.0, 40)


def first_order(x: np.ndarray, dt_s: float, cutoff_hz: float) -> np.ndarray:
    """Exact first-order low-pass of a signal held over each step, primed at its first value."""
    k = 1.0 - math.exp(-2.0 * math.pi * cutoff_hz * dt_s)
    return _lag(x, k)


def motor_lag(x: np.ndarray, dt_s: float, tau_s: float) -> np.ndarray:
    """First-order lag dF/dt = (x - F) / tau, exact for x held over each step (sensors/motors.py lag_step)."""
    return _lag(x, 1.0 - math.exp(-dt_s / tau_s))


def _lag(x: np.ndarray, k: float) -> np.ndarray:
    y = np.empty_like(x, dtype=float)
    acc = float(x[0])
    for i, v in enumerate(x):
        acc += k * (float(v) - acc)
        y[i] = acc
    return y


def acc_chain(imu: ImuSpec) -> Callable[[np.ndarray], np.ndarray]:
    """The accelerometer's filters at the read rate: x sampled at imu.read_hz -> what the log holds."""
    dt = 1.0 / imu.read_hz
    return lambda x: lpf2p_reference(first_order(x, dt, imu.acc_hw_lpf_hz), imu.read_hz, imu.acc_fw_lpf_hz)


def noise_after_filters(imu: ImuSpec) -> tuple[float, float]:
    """Standard deviations (acc [g], gyro [deg/s]) the datasheet noise densities give after the
    sensor's first-order low-pass and the firmware's lpf2p: sigma^2 = d^2 int_0^{fs/2} |H_hw|^2
    |H_fw|^2 df (one-sided densities; the aliasing of the hardware filter's tail left out)."""
    out = []
    for d, hw, fw in ((imu.acc_noise_density_g_per_rthz, imu.acc_hw_lpf_hz, imu.acc_fw_lpf_hz),
                      (imu.gyro_noise_density_dps_per_rthz, imu.gyro_hw_lpf_hz, imu.gyro_fw_lpf_hz)):
        out.append(d * math.sqrt(noise_bandwidth_hz(hw, fw, imu.read_hz)))
    return out[0], out[1]


def noise_bandwidth_hz(hw_hz: float, fw_hz: float, read_hz: float) -> float:
    """Equivalent noise bandwidth [Hz] of the hardware first-order and firmware 2-pole filters in series."""
    f = np.linspace(0.0, read_hz / 2.0, 20001)
    b0, b1, b2, a1, a2 = lpf2p_coefficients(read_hz, fw_hz)
    z = np.exp(-1j * 2.0 * np.pi * f / read_hz)
    h_fw = (b0 + b1 * z + b2 * z * z) / (1.0 + a1 * z + a2 * z * z)
    h2 = np.abs(h_fw) ** 2 / (1.0 + (f / hw_hz) ** 2)
    return float(np.sum((h2[1:] + h2[:-1]) * 0.5 * np.diff(f)))


# -- the motors' time constant from commands and the specific force -------------------------------------


def _on_grid(t: np.ndarray, x: np.ndarray, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """x held from each sample to the next (a command is), on a uniform grid of dt_s."""
    g = np.arange(t[0], t[-1], dt_s)
    i = np.clip(np.searchsorted(t, g, side="right") - 1, 0, t.size - 1)
    return g, x[i]


def _fit(tau: float, g: np.ndarray, filtered: Sequence[np.ndarray], t_acc: np.ndarray, acc: np.ndarray, dt: float):
    """Least squares of acc on [1, chain(lag(u)), chain(lag(u^2))] at the log's samples: the
    quadratic covers any static map of the command near its range (Foerster's is quadratic). The
    chain and the lag are linear and time-invariant, so they commute: `filtered` holds chain(u) and
    chain(u^2), computed once."""
    cols = [np.interp(t_acc, g, motor_lag(x, dt, tau)) for x in filtered]
    a = np.column_stack([np.ones_like(t_acc), *cols])
    coef, *_ = np.linalg.lstsq(a, acc, rcond=None)
    r = acc - a @ coef
    return float(r @ r), r


def _profile_fit(taus: np.ndarray, rss: np.ndarray, n_eff: float) -> tuple[float, float]:
    """Best tau (parabola through the grid's minimum in log tau) and its 1-sigma from the profile
    likelihood: where n_eff (RSS / RSS_min - 1) = 1."""
    i = int(np.argmin(rss))
    lt = np.log(taus)
    if 0 < i < taus.size - 1:
        x, y = lt[i - 1:i + 2], rss[i - 1:i + 2]
        c2, c1, _ = np.polyfit(x, y, 2)
        best = float(np.exp(-c1 / (2 * c2))) if c2 > 0 else float(taus[i])
    else:
        best = float(taus[i])
    level = rss[i] * (1.0 + 1.0 / n_eff)
    inside = taus[rss <= level]
    lo, hi = float(inside.min()), float(inside.max())
    return best, max(best - lo, hi - best, best * (taus[1] / taus[0] - 1.0) / 2.0)


def replay_residual(t_cmd: np.ndarray, cmd: np.ndarray, t_acc: np.ndarray, acc_z_g: np.ndarray, imu: ImuSpec,
                    tau_s: float, name: str) -> Estimate:
    """The profile replayed on the log: its motor lag and IMU chain driven by the logged command,
    the static map fitted (a quadratic), and what remains of the logged specific force [g rms]."""
    dt = 1.0 / imu.read_hz
    g, u = _on_grid(t_cmd, cmd / 65535.0, dt)
    keep = (t_acc >= g[0]) & (t_acc <= g[-1])
    chain = acc_chain(imu)
    rss, r = _fit(tau_s, g, (chain(u), chain(u * u)), t_acc[keep], acc_z_g[keep], dt)
    return Estimate("profile_residual_g", float(np.sqrt(rss / r.size)), None, "g rms",
                    (float(t_acc[keep][0]), float(t_acc[keep][-1])), name,
                    f"the profile's motor lag ({tau_s:g} s) and IMU chain replayed on the logged command: "
                    "the specific force it leaves unexplained")


def fit_motor_tau(t_cmd: np.ndarray, cmd: np.ndarray, t_acc: np.ndarray, acc_z_g: np.ndarray, imu: ImuSpec,
                  name: str, key: str = "motor_tau_s", taus: Sequence[float] = TAU_GRID_S) -> Estimate:
    """The motors' first-order time constant from the collective command and body-z specific force."""
    dt = 1.0 / imu.read_hz
    g, u = _on_grid(t_cmd, cmd / 65535.0, dt)
    keep = (t_acc >= g[0]) & (t_acc <= g[-1])
    ta, az = t_acc[keep], acc_z_g[keep]
    chain = acc_chain(imu)
    filtered = (chain(u), chain(u * u))
    taus = np.asarray(taus, dtype=float)
    fits = [_fit(tau, g, filtered, ta, az, dt) for tau in taus]
    rss = np.array([f[0] for f in fits])
    best_r = fits[int(np.argmin(rss))][1]
    n_eff = best_r.size / tau_int(best_r)
    tau, sigma = _profile_fit(taus, rss, n_eff)
    return Estimate(key, tau, sigma, "s", (float(ta[0]), float(ta[-1])), name,
                    "first-order lag of the collective command fitted to the body-z specific force through "
                    "the IMU's filter chain (profile likelihood)",
                    residual_rms=float(np.sqrt(np.mean(best_r * best_r))))


def fit_spin_down(t_acc: np.ndarray, acc_z_g: np.ndarray, t_cut_s: float, t_restore_s: float, imu: ImuSpec,
                  name: str, taus: Sequence[float] = TAU_GRID_S) -> Estimate:
    """The spin-down time constant from a motor-cut probe: the specific force decays as
    a_h exp(-(t - t_cut) / tau_down) from the hover's a_h (measured over the 0.2 s before the cut),
    seen through the IMU's filter chain, fitted from the cut to the restore."""
    dt = 1.0 / imu.read_hz
    pre = (t_acc >= t_cut_s - 0.2) & (t_acc < t_cut_s)
    a_h = float(np.mean(acc_z_g[pre]))
    g = np.arange(t_cut_s - 0.2, t_restore_s, dt)
    win = (t_acc >= t_cut_s) & (t_acc <= t_restore_s)
    ta, az = t_acc[win], acc_z_g[win]
    chain = acc_chain(imu)
    rss, res = [], []
    for tau in np.asarray(taus, dtype=float):
        model = np.where(g < t_cut_s, a_h, a_h * np.exp(-np.clip(g - t_cut_s, 0.0, None) / tau))
        r = az - np.interp(ta, g, chain(model))
        rss.append(float(r @ r))
        res.append(r)
    rss_a = np.array(rss)
    best_r = res[int(np.argmin(rss_a))]
    # The residual is the IMU's noise over a few tens of samples: n_eff from the noise's correlation.
    n_eff = best_r.size / tau_int(best_r)
    tau, sigma = _profile_fit(np.asarray(taus, dtype=float), rss_a, n_eff)
    return Estimate("motor_tau_down_s", tau, sigma, "s", (t_cut_s, t_restore_s), name,
                    "exponential decay of the specific force after the probe's cut, through the IMU's filter "
                    "chain (profile likelihood)", residual_rms=float(np.sqrt(np.mean(best_r * best_r))))


# -- which IMU flew this log ------------------------------------------------------------------------


def identify_imu(acc_noise_g: Sequence[float] | None, gyro_noise_dps: Sequence[float] | None,
                 max_abs_acc_g: float | None, candidates: Sequence[VehicleProfile]) -> dict:
    """Which candidate's IMU the log most likely came from, with the evidence: the measured noise
    per axis against each IMU's datasheet noise after the filters (score: the mean |ln(measured /
    predicted)| over the axes, 0 a perfect match), and the range (a reading beyond an IMU's full
    scale rules it out)."""
    rows = []
    for p in candidates:
        acc_pred, gyro_pred = noise_after_filters(p.imu)
        ratios = [*(a / acc_pred for a in (acc_noise_g or ())), *(g / gyro_pred for g in (gyro_noise_dps or ()))]
        score = float(np.mean(np.abs(np.log(ratios)))) if ratios else math.nan
        ruled_out = max_abs_acc_g is not None and max_abs_acc_g > p.imu.acc_range_g * 1.001
        rows.append({"vehicle": p.name, "imu": p.imu.model, "acc_noise_pred_g": acc_pred,
                     "gyro_noise_pred_dps": gyro_pred, "acc_range_g": p.imu.acc_range_g,
                     "noise_ratios": ratios, "score": score, "ruled_out_by_range": ruled_out})
    live = [r for r in rows if not r["ruled_out_by_range"] and math.isfinite(r["score"])]
    best = min(live, key=lambda r: r["score"]) if live else None
    return {"most_likely": None if best is None else best["imu"], "candidates": rows,
            "max_abs_acc_g": max_abs_acc_g}
