"""What a vehicle's own logs say about it, from the log alone: each estimate with its uncertainty
and the stretch of log it came from (docs/vehicles.md, "Calibrate").

- A stretch at rest, found automatically: every axis of the gyro and the accelerometer quiet.
- The IMU's noise and bias per axis over that stretch (after the firmware's filters, as logged).
- The sample and loop rate of the IMU's block.
- A hover stretch: the collective command that holds the weight.
- A motor-cut probe (the app's param-gated cut of at most 40 ms in hover): where it is.

Uncertainties: a filtered signal's samples are correlated, so a mean or a standard deviation over n
samples is as uncertain as over n_eff = n / tau_int independent ones, tau_int = 1 + 2 sum rho_k
(Priestley 1981, the integrated autocorrelation time; rho_k^2 for a variance), summed until rho
first falls below zero. 1-sigma throughout.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from host_tools.logs.flightlog import FlightLog

#: Rest: a window whose gyro std is under 1 deg/s and accelerometer std under 0.01 g on every axis,
#: its |acc| within 0.05 g of 1 g. Ten times the datasheet noise after the firmware's filters
#: (about 0.1 deg/s and 1 mg, docs/vehicles.md), and far below a hover's rotor vibration (tens of mg).
REST_GYRO_STD_DPS = 1.0
REST_ACC_STD_G = 0.01
REST_ACC_NORM_TOL_G = 0.05
REST_WINDOW_S = 0.5
#: A stretch shorter than this is too short to quote a noise figure from (about 1000 samples).
REST_MIN_S = 1.0
#: Hover: a window with the command on, |acc.z - 1| under 0.05 g on average and its std under 0.15 g
#: (a vehicle holding its height), 0.5 s long.
HOVER_WINDOW_S = 0.5
HOVER_ACC_TOL_G = 0.05
HOVER_ACC_STD_G = 0.15
#: The probe's cut: every motor command to 0 for at most 40 ms from an airborne command.
PROBE_MAX_S = 0.040


@dataclass(frozen=True)
class Estimate:
    """One measured quantity: value (a number or one per axis), its 1-sigma uncertainty, the unit,
    the stretch [t0, t1] of the log's clock it came from, the log and the method."""

    name: str
    value: Any
    sigma: Any
    unit: str
    stretch_s: tuple[float, float]
    log: str
    method: str
    #: A fit's residual (its RMS, in the fitted signal's unit): what the model leaves unexplained.
    residual_rms: float | None = None

    def to_json(self) -> dict[str, Any]:
        return {"value": _plain(self.value), "sigma": _plain(self.sigma), "unit": self.unit,
                "stretch_s": [round(self.stretch_s[0], 4), round(self.stretch_s[1], 4)], "log": self.log,
                "method": self.method, "residual_rms": _plain(self.residual_rms)}


def _plain(v: Any) -> Any:
    if isinstance(v, (tuple, list, np.ndarray)):
        return [float(x) for x in v]
    return None if v is None else float(v)


def tau_int(x: np.ndarray, squared: bool = False, max_lag: int = 2000) -> float:
    """Integrated autocorrelation time [samples] of x (module docstring); rho^2 for a variance."""
    x = np.asarray(x, dtype=float) - np.mean(x)
    n = x.size
    if n < 4 or not np.any(x):
        return 1.0
    f = np.fft.rfft(x, 2 * n)
    acf = np.fft.irfft(f * np.conj(f))[: min(n, max_lag)]
    rho = acf / acf[0]
    neg = np.nonzero(rho[1:] < 0.0)[0]
    stop = int(neg[0]) + 1 if neg.size else rho.size
    r = rho[1:stop]
    return float(1.0 + 2.0 * np.sum(r * r if squared else r))


def _windows(t: np.ndarray, window_s: float) -> list[tuple[int, int]]:
    edges = np.arange(t[0], t[-1], window_s)
    idx = np.searchsorted(t, edges)
    return [(int(a), int(b)) for a, b in zip(idx[:-1], idx[1:]) if b - a > 3]


def _longest_run(flags: Sequence[bool]) -> tuple[int, int] | None:
    best, start = None, None
    for i, f in enumerate([*flags, False]):
        if f and start is None:
            start = i
        elif not f and start is not None:
            if best is None or i - start > best[1] - best[0]:
                best = (start, i)
            start = None
    return best


def imu_signals(log: FlightLog) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """(t_s, acc [n, 3] g, gyro [n, 3] deg/s) on the accelerometer's clock (the gyro interpolated
    onto it when logged apart, as the uSD deck's estAcceleration / estGyroscope are), or None."""
    need = [f"{s}.{a}" for s in ("acc", "gyro") for a in "xyz"]
    if not all(log.has(n) for n in need):
        return None
    t = log.signal("acc.x")[0]
    acc = np.column_stack([log.signal(f"acc.{a}")[1] for a in "xyz"])
    gyro = np.column_stack([np.interp(t, *log.signal(f"gyro.{a}")) for a in "xyz"])
    return t, acc, gyro


def find_rest(t: np.ndarray, acc: np.ndarray, gyro: np.ndarray) -> tuple[float, float] | None:
    """The longest stretch at rest (module constants) trimmed by one window at each end (where a
    touch or the motors' start may begin), or None when none lasts REST_MIN_S."""
    wins = _windows(t, REST_WINDOW_S)
    quiet = []
    for a, b in wins:
        ac, gy = acc[a:b], gyro[a:b]
        norm = float(np.mean(np.linalg.norm(ac, axis=1)))
        quiet.append(bool(np.all(gy.std(axis=0) < REST_GYRO_STD_DPS) and np.all(ac.std(axis=0) < REST_ACC_STD_G)
                          and abs(norm - 1.0) < REST_ACC_NORM_TOL_G))
    run = _longest_run(quiet)
    if run is None:
        return None
    lo, hi = run[0] + 1, run[1] - 1  # trimmed
    if hi <= lo:
        return None
    t0, t1 = float(t[wins[lo][0]]), float(t[wins[hi - 1][1] - 1])
    return (t0, t1) if t1 - t0 >= REST_MIN_S else None


def _std_with_sigma(x: np.ndarray) -> tuple[float, float]:
    """Standard deviation of a detrended stretch and its 1-sigma uncertainty (n_eff from rho^2)."""
    k = np.arange(x.size, dtype=float)
    r = x - np.polyval(np.polyfit(k, x, 1), k)  # a slow drift (temperature) is not noise
    s = float(np.std(r, ddof=2))
    n_eff = x.size / tau_int(r, squared=True)
    return s, s / math.sqrt(2.0 * max(n_eff, 1.0))


def _mean_with_sigma(x: np.ndarray) -> tuple[float, float]:
    n_eff = x.size / tau_int(x)
    return float(np.mean(x)), float(np.std(x, ddof=1) / math.sqrt(max(n_eff, 1.0)))


def imu_at_rest(log: FlightLog, name: str) -> list[Estimate]:
    """Noise and bias per axis over the stretch at rest: acc_noise_g, gyro_noise_dps (standard
    deviations after the firmware's filters), gyro_bias_dps (the mean rate: zero at rest),
    acc_norm_g (|mean acc|: 1 g for a true scale). Empty when the log has no stretch at rest."""
    sig = imu_signals(log)
    if sig is None:
        return []
    t, acc, gyro = sig
    rest = find_rest(t, acc, gyro)
    if rest is None:
        return []
    m = (t >= rest[0]) & (t <= rest[1])

    def own(sensor: str) -> list[np.ndarray]:
        # each axis on its own samples inside the stretch: an interpolated copy would be smoothed
        out = []
        for a in "xyz":
            ts, v = log.signal(f"{sensor}.{a}")
            out.append(v[(ts >= rest[0]) & (ts <= rest[1])])
        return out

    out = []
    gyro_own = own("gyro")
    for key, axes, unit in (("acc_noise_g", own("acc"), "g"), ("gyro_noise_dps", gyro_own, "deg/s")):
        pairs = [_std_with_sigma(x) for x in axes]
        out.append(Estimate(key, tuple(p[0] for p in pairs), tuple(p[1] for p in pairs), unit, rest, name,
                            "standard deviation per axis at rest, linear drift removed"))
    pairs = [_mean_with_sigma(x) for x in gyro_own]
    out.append(Estimate("gyro_bias_dps", tuple(p[0] for p in pairs), tuple(p[1] for p in pairs), "deg/s", rest, name,
                        "mean rate per axis at rest (after the firmware's own bias removal)"))
    norm = np.linalg.norm(acc[m], axis=1)
    v, s = _mean_with_sigma(norm)
    out.append(Estimate("acc_norm_g", v, s, "g", rest, name, "mean |acc| at rest: 1 g for a true accelerometer scale"))
    return out


def sample_rate(log: FlightLog, signal: str, name: str, key: str = "loop_hz") -> Estimate | None:
    """The rate of the block holding signal: (n - 1) / span, its uncertainty from the spread of the
    sample intervals (sigma_dt / sqrt(n) on the mean interval)."""
    if not log.has(signal):
        return None
    t = log.signal(signal)[0]
    if t.size < 3:
        return None
    dt = np.diff(t)
    mean_dt = float((t[-1] - t[0]) / (t.size - 1))
    sigma_dt = float(np.std(dt)) / math.sqrt(dt.size)
    hz = 1.0 / mean_dt
    why = " (the stabilizer runs on each IMU sample)" if key == "loop_hz" else " (the log's rate, not the loop's)"
    return Estimate(key, hz, hz * sigma_dt / mean_dt, "Hz", (float(t[0]), float(t[-1])), name,
                    f"sample rate of {signal}'s block{why}")


def first_signal(log: FlightLog, names: Sequence[str]) -> str | None:
    return next((n for n in names if log.has(n)), None)


def collective_command(log: FlightLog, signal: str) -> tuple[np.ndarray, np.ndarray]:
    """(t_s, the four motors' mean command) for motor.m1..m4, else the one collective signal."""
    if signal == "motor.m1" and all(log.has(f"motor.m{i}") for i in range(1, 5)):
        t = log.signal("motor.m1")[0]
        return t, np.mean([np.interp(t, *log.signal(f"motor.m{i}")) for i in range(1, 5)], axis=0)
    return log.signal(signal)


def hover(log: FlightLog, cmd_signal: str, acc_signal: str, name: str) -> Estimate | None:
    """The collective command holding the weight: its mean over every hover window (module
    constants), weighted by each window's |acc.z| so a small climb or sink does not bias it
    (command_hover = mean(cmd) / mean(acc.z): thrust proportional to the command near hover),
    with the spread between windows as its uncertainty."""
    t, cmd = collective_command(log, cmd_signal)
    az = np.interp(t, *log.signal(acc_signal))
    vals, spans = [], []
    for a, b in _windows(t, HOVER_WINDOW_S):
        c, z = cmd[a:b], az[a:b]
        if np.all(c > 0.0) and abs(float(np.mean(z)) - 1.0) < HOVER_ACC_TOL_G and float(np.std(z)) < HOVER_ACC_STD_G:
            vals.append(float(np.mean(c)) / float(np.mean(z)))
            spans.append((float(t[a]), float(t[b - 1])))
    if len(vals) < 2:
        return None
    v = np.array(vals)
    return Estimate("hover_command", float(v.mean()), float(v.std(ddof=1) / math.sqrt(v.size)), "command 0..65535",
                    (spans[0][0], spans[-1][1]), name,
                    f"mean collective command per 1 g of {acc_signal} over {v.size} hover windows of {HOVER_WINDOW_S:g} s")


def find_cut_probe(t: np.ndarray, cmd: np.ndarray) -> tuple[float, float] | None:
    """(t_cut, t_restore) of the first cut of every motor to 0 from an airborne command that lasts
    at most PROBE_MAX_S (plus one sample), or None."""
    on = cmd > 0.0
    falls = np.nonzero(on[:-1] & ~on[1:])[0] + 1
    for i in falls:
        back = np.nonzero(on[i:])[0]
        if back.size == 0:
            continue
        j = i + int(back[0])
        dt = float(np.median(np.diff(t))) if t.size > 1 else 0.0
        if float(t[j] - t[i]) <= PROBE_MAX_S + dt:
            return float(t[i]), float(t[j])
    return None
