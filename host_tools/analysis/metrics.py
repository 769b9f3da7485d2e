"""Per-trial metrics from a segmented log; every estimate says how it was made.

- impact time: the segmentation's impact instant.
- impact speed: the simulation's v0 when the log's metadata holds it, else the
  estimator's horizontal velocity (stateEstimate.vx, .vy) just before the impact,
  else its position's change over the last POSITION_SPAN_S, else (an estimate, said
  so) the horizontal specific force (acc in the pitch plane, rotated by the pitch)
  integrated from the start of the approach to the impact, assuming the vehicle
  was still at that start.
- flip apex pitch: the pitch at the flip's first turning point after the impact, the apex
  (signed: which way it flips depends on the airframe), from the app's tracked
  pitch (not folded at 90 deg), else the pitch at impact plus integrated
  gyro.y, else the estimator's pitch (folds at 90 deg); and the paper's
  theta at the flip's apex (its smallest theta) when the log has it.
- flap duration, thrust-on time (rear-pair command above 1 %), perched or not.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, Mapping

import numpy as np

from host_tools.logs.flightlog import FlightLog
from host_tools.analysis.segment import APPROACH, DETACHED, FLAP, PERCHED, Segmentation, Sig, segment

G0_MPS2 = 9.80665
MOTOR_FULL = 65535.0
THRUST_ON_FRACTION = 0.01
#: longest stretch integrated for the impact speed when the approach start is unknown
APPROACH_MAX_S = 3.0
#: the flip's peak is looked for up to this long after the flap's start (the turn is sampled)
FLIP_END_MARGIN_S = 0.05
_META_CONTAINERS = ("config", "trial", "cfg", "params")
#: The position's change over this span before the impact gives the speed: 5 samples at 100 Hz.
POSITION_SPAN_S = 0.05
#: ... ending this long before the impact's spike: the contact comes up to one 100 Hz tick before
#: the tick that sees it, and the firmware's 30 Hz acc filter delays the spike a few ms more (the
#: model at 2 m/s: contact at 0.799 s, spike at 0.810 s, the speed already down to 0.84 m/s at 0.800 s).
CONTACT_GUARD_S = 0.02
#: Within this of level [deg] the vehicle is taken to be on its stand or hovering, where the speed
#: integral starts: a hover holds its attitude within a few degrees, and the approach pitches 20-30 deg
#: (the paper's 30, the first flight's 20; README).
LEVEL_DEG = 5.0
#: Every impact speed not measured says so by starting with this word.
ESTIMATED = "estimated:"


@dataclass(frozen=True)
class TrialMetrics:
    outcome: str  # names.OUTCOMES, ABORTED, or NO_TRIAL
    trial: bool  # False: the log shows no maneuver (NO_TRIAL); nothing below was measured
    perched: bool
    segmentation: str
    impact_t_s: float | None
    impact_speed_mps: float | None
    impact_speed_method: str
    peak_acc_g: float | None
    peak_flip_angle_deg: float | None
    peak_flip_angle_source: str
    min_theta_deg: float | None  # paper theta; flipping up makes it smaller
    flap_duration_s: float | None
    thrust_on_s: float | None
    thrust_on_source: str
    abort_reason: str | None  # the app's abort reason, beside the outcome
    note: str  # why the outcome is what it is, when the log alone cannot show it

    def to_json(self) -> dict[str, Any]:
        return asdict(self)


def find_meta(meta: Mapping[str, Any], key: str) -> Any:
    """meta[key], or the same key one level down (meta["config"][key] ...)."""
    if key in meta:
        return meta[key]
    for c in _META_CONTAINERS:
        sub = meta.get(c)
        if isinstance(sub, Mapping) and key in sub:
            return sub[key]
    return None


def _window(t: np.ndarray, t0: float, t1: float) -> slice:
    a, b = np.searchsorted(t, [t0, t1], side="left")
    return slice(int(a), int(b) + 1)


#: Around a found impact the gyro is integrated over this window [s before, s after]: over a whole
#: log its bias drifts into whole turns (log30: ~210 deg in 67 s), over a maneuver a few degrees.
GYRO_WINDOW_S = (2.0, 3.0)


#: Where the paper's angle is logged, best first: the simulation's truth, else the app's tracked theta.
THETA_SIGNALS = ("sim.theta", Sig.THETA)


def theta_deg(log: FlightLog) -> tuple[np.ndarray, np.ndarray, str] | None:
    """(t_s, theta [deg], its signal) or None when the log has no paper angle."""
    for n in THETA_SIGNALS:
        if log.has(n):
            t, y = log.signal(n)
            return t, y, n
    return None


def pitch_deg(log: FlightLog, t_imp: float | None) -> tuple[np.ndarray, np.ndarray, str] | None:
    """(t_s, pitch [deg], where it came from, said in words).

    The app's tracked pitch when logged. Else, around a found impact (`t_imp`), -gyro.y integrated
    over GYRO_WINDOW_S from the estimator's pitch at the impact (or, without it, as the change since
    the impact, said so). Else the estimator's pitch, else the accelerometer's tilt (true at rest
    only), else None. The gyro is never integrated without a maneuver: its bias drifts.
    """
    if log.has(Sig.APP_PITCH):
        t, p = log.signal(Sig.APP_PITCH)
        return t, p, Sig.APP_PITCH
    if t_imp is not None and log.has(Sig.GYRO[1]):
        t, gy = log.signal(Sig.GYRO[1])
        w = (t >= t_imp - GYRO_WINDOW_S[0]) & (t <= t_imp + GYRO_WINDOW_S[1])
        t, gy = t[w], gy[w]
        if t.size >= 2:
            start, src = 0.0, f"the change since the impact: no {Sig.PITCH} gives the pitch there"
            if log.has(Sig.PITCH):
                tp, pp = log.signal(Sig.PITCH)
                if tp.size:
                    start, src = float(np.interp(t_imp, tp, pp)), f"from {Sig.PITCH} at the impact"
            # d(pitch)/dt = -gyro.y (nose-down positive gyro), trapezoid from the impact
            rate = -gy
            cum = np.concatenate(([0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(t))))
            k = min(max(int(np.searchsorted(t, t_imp)), 0), t.size - 1)
            return t, start + cum - cum[k], f"integrated -{Sig.GYRO[1]} around the impact, {src}"
    if log.has(Sig.PITCH):
        t, p = log.signal(Sig.PITCH)
        return t, p, f"{Sig.PITCH} (folds at 90 deg)"
    if all(log.has(a) for a in Sig.ACC):
        t, ax = log.signal(Sig.ACC[0])
        az = np.interp(t, *log.signal(Sig.ACC[2]))
        # at rest the specific force is 1 g up: acc.x = sin(pitch), acc.z = cos(pitch) (nose up positive)
        return t, np.degrees(np.arctan2(ax, az)), "accelerometer tilt atan2(acc.x, acc.z), true at rest only"
    return None


#: the flip has turned back once the pitch comes back this far from its running extreme
FLIP_TURN_BACK_DEG = 2.0


def flip_extreme(t: np.ndarray, pitch: np.ndarray, t_imp: float, t_end: float) -> tuple[float, float] | None:
    """(t_s, angle_deg) of the flip's apex in [t_imp, t_end], whichever way the airframe flips.

    The apex is the first turning point, not the largest excursion: after a detachment the
    vehicle may tumble through whole turns, which say nothing about the flip. On the paper's
    angle theta it is the flip's smallest theta (theta_min, Eq. 5); in pitch it is the same
    instant, a minimum or a maximum depending on where the leg sits.
    """
    w = _window(t, t_imp, t_end)
    tw, pw = t[w], pitch[w]
    if pw.size == 0:
        return None
    d = pw - pw[0]
    moved = np.flatnonzero(np.abs(d) > FLIP_TURN_BACK_DEG)
    if moved.size == 0:
        k = int(np.argmax(np.abs(d)))
        return float(tw[k]), float(pw[k])
    away = d * np.sign(d[moved[0]])
    back = np.flatnonzero(np.maximum.accumulate(away) - away > FLIP_TURN_BACK_DEG)
    stop = back[0] if back.size else away.size
    k = int(np.argmax(away[:stop]))
    return float(tw[k]), float(pw[k])


def flip_window_end(seg: Segmentation) -> float | None:
    """Where the flip's apex is looked for up to: the flap's start (plus its sampling margin), else
    the detachment, else the end of the trial."""
    t_flap = seg.first(FLAP)
    if t_flap is not None:
        return t_flap + FLIP_END_MARGIN_S
    t_det = seg.instants.get(f"{DETACHED}_start")
    if t_det is not None:
        return t_det
    return seg.segments[-1].t_end_s if seg.segments else None


def _impact_speed(log: FlightLog, seg: Segmentation) -> tuple[float | None, str]:
    v0 = find_meta(log.meta, "v0_mps")
    if v0 is not None:
        return float(v0), "logged v0 (meta v0_mps, simulation)"
    t_imp = seg.impact_t_s
    if t_imp is None:
        return None, "no impact found"
    measured = _estimator_speed(log, t_imp)
    if measured is not None:
        return measured
    if not (log.has(Sig.ACC[0]) and log.has(Sig.ACC[2])):
        return None, f"needs {Sig.ACC[0]} and {Sig.ACC[2]}"
    t, ax = log.signal(Sig.ACC[0])
    az = log.signal(Sig.ACC[2])[1]
    pitch_name = next((n for n in (Sig.PITCH, Sig.APP_PITCH) if log.has(n)), None)
    if pitch_name is None:
        # Assuming level would project the approach's tilted thrust as speed (an IMU-only log of a
        # 2.0 m/s trial gave 3.75 m/s): without the pitch there is no honest number.
        return None, (f"needs {Sig.PITCH} or {Sig.APP_PITCH}: the pitch projects the accelerometer onto the "
                      f"horizontal, and {Sig.GYRO[1]} gives only its change")
    tp, pp = log.signal(pitch_name)
    approach = [s for s in seg.segments if s.phase == APPROACH]
    if approach and not seg.method.startswith("imu"):
        t0, why = approach[0].t_start_s, "from the logged approach start"
    else:
        t0 = max(float(t[0]) if t.size else t_imp, t_imp - APPROACH_MAX_S)
        # The integral gives only the change of speed: it starts where the vehicle was last level
        # (on its stand or hovering), else the log began mid-approach at a speed no IMU can tell.
        before = (tp >= t0) & (tp < t_imp)
        level = np.flatnonzero(before & (np.abs(pp) <= LEVEL_DEG))
        if not level.size:
            first = float(pp[np.flatnonzero(before)[0]]) if before.any() else float("nan")
            return None, (f"unknown: the log starts during the approach (pitch {first:.0f} deg at t = {t0:.3f} s, "
                          f"never within {LEVEL_DEG:g} deg of level before the impact): the accelerometer gives only "
                          "the change of speed, not the speed it started with")
        t0 = float(tp[level[-1]])
        why = f"from the last level pitch at t = {t0:.3f} s, {t_imp - t0:.2f} s before the impact"
    w = (t >= t0) & (t < t_imp)  # the impact sample itself is the spike, not the approach
    tw, axw, azw = t[w], ax[w], az[w]
    if tw.size < 2:
        return None, "too few samples before the impact"
    th, src = np.radians(np.interp(tw, tp, pp)), pitch_name
    # body x = (cos, sin), body z = (-sin, cos) in (forward, up) with pitch nose-up positive
    a_fwd = G0_MPS2 * (axw * np.cos(th) - azw * np.sin(th))
    v = float(np.sum(0.5 * (a_fwd[1:] + a_fwd[:-1]) * np.diff(tw)))
    return abs(v), f"{ESTIMATED} integrated horizontal specific force {why}, assumed still there; pitch from {src}"


def _estimator_speed(log: FlightLog, t_imp: float) -> tuple[float, str] | None:
    """The horizontal speed the estimator had just before the impact, from its velocity, else its position."""
    vx, vy = Sig.VELOCITY
    if log.has(vx):
        t, v = log.signal(vx)
        k = int(np.searchsorted(t, t_imp - CONTACT_GUARD_S + 1e-9, side="right")) - 1
        if k >= 0:
            w = float(np.interp(t[k], *log.signal(vy))) if log.has(vy) else 0.0
            used = f"{vx}, {vy}" if log.has(vy) else vx
            return float(np.hypot(v[k], w)), f"{used} at t = {t[k]:.3f} s, {t_imp - t[k]:.3f} s before the impact"
    px, py = Sig.POSITION
    if log.has(px):
        t, x = log.signal(px)
        k = int(np.searchsorted(t, t_imp - CONTACT_GUARD_S + 1e-9, side="right")) - 1
        k0 = int(np.searchsorted(t, t_imp - CONTACT_GUARD_S - POSITION_SPAN_S, side="left"))
        if k >= 0 and k0 < k and t[k] > t[k0]:
            dy = 0.0
            if log.has(py):
                ty, y = log.signal(py)
                dy = float(np.interp(t[k], ty, y) - np.interp(t[k0], ty, y))
            used = f"{px}, {py}" if log.has(py) else px
            speed = float(np.hypot(x[k] - x[k0], dy) / (t[k] - t[k0]))
            return speed, f"{used} change over {t[k] - t[k0]:.3f} s before the impact"
    return None


def _thrust_on(log: FlightLog, t_imp: float | None) -> tuple[float | None, str]:
    if t_imp is None:
        return None, "no impact found"
    if log.has(Sig.FLAP_THRUST):
        t, u = log.signal(Sig.FLAP_THRUST)
        on, src = u > THRUST_ON_FRACTION, Sig.FLAP_THRUST
    elif all(log.has(m) for m in Sig.REAR_MOTORS):
        t, m2 = log.signal(Sig.REAR_MOTORS[0])
        m3 = np.interp(t, *log.signal(Sig.REAR_MOTORS[1]))
        on, src = np.maximum(m2, m3) > THRUST_ON_FRACTION * MOTOR_FULL, "+".join(Sig.REAR_MOTORS)
    else:
        return None, f"needs {Sig.FLAP_THRUST} or {' and '.join(Sig.REAR_MOTORS)}"
    if t.size < 2:
        return 0.0, src
    dt = np.diff(t)
    after = t[:-1] >= t_imp
    return float(np.sum(dt[on[:-1] & after])), f"{src} above {THRUST_ON_FRACTION:.0%} after the impact"


def trial_metrics(log: FlightLog, seg: Segmentation | None = None) -> TrialMetrics:
    seg = seg or segment(log)
    t_imp = seg.impact_t_s
    speed, speed_how = _impact_speed(log, seg)

    peak_acc = None
    if t_imp is not None and all(log.has(a) for a in Sig.ACC):
        t, ax = log.signal(Sig.ACC[0])
        norm = np.sqrt(ax**2 + log.signal(Sig.ACC[1])[1] ** 2 + log.signal(Sig.ACC[2])[1] ** 2)
        w = _window(t, t_imp, t_imp + 0.1)
        if norm[w].size:
            peak_acc = float(norm[w].max())

    flap = [s for s in seg.segments if s.phase == FLAP]
    t_end = seg.segments[-1].t_end_s if seg.segments else None
    peak, peak_src = None, "no impact found"
    min_theta = None
    if t_imp is not None and t_end is not None:
        p = pitch_deg(log, t_imp)
        if p is None:
            peak_src = f"needs {Sig.APP_PITCH}, {Sig.GYRO[1]} or {Sig.PITCH}"
        else:
            ext = flip_extreme(p[0], p[1], t_imp, flip_window_end(seg) or t_end)
            if ext is not None:
                peak, peak_src = ext[1], p[2]
        if log.has(Sig.THETA):
            tt, th = log.signal(Sig.THETA)
            w = _window(tt, t_imp, flip_window_end(seg) or t_end)  # the flip's apex, the paper's theta_min
            if th[w].size:
                min_theta = float(np.min(th[w]))

    thrust, thrust_src = _thrust_on(log, t_imp)
    return TrialMetrics(
        outcome=seg.outcome,
        trial=seg.is_trial,
        perched=seg.outcome == PERCHED,
        segmentation=seg.method,
        impact_t_s=t_imp,
        impact_speed_mps=speed,
        impact_speed_method=speed_how,
        peak_acc_g=peak_acc,
        peak_flip_angle_deg=peak,
        peak_flip_angle_source=peak_src,
        min_theta_deg=min_theta,
        flap_duration_s=seg.total_s(FLAP) if flap else None,
        thrust_on_s=thrust,
        thrust_on_source=thrust_src,
        abort_reason=seg.abort_reason,
        note=seg.note,
    )
