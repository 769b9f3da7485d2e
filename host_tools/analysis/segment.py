"""Phase segmentation of one trial: approach, impact, flip, flap, then perched or the failure.

Three sources, best first:
1. the app's logged phase signal (`flipflap.phase`, sampled with the other logs),
2. phase events (uSD `flipflapPhase` events, or a recording's "phase" events),
3. the flight's own signals, for a flight without the app's logs: a maneuver is found only where
   its signature is: the pitch held still into a deceleration along body x (the impact), then a pitch
   rotation of at least ImuSegmentationThresholds.flip_min_deg (the flip), measured from the
   integrated gyro.y and, when logged, from stateEstimate.pitch (the larger counts). The flap starts
   where the rear pair (motor.m2 + motor.m3) ramps up again after the impact when the motors are
   logged, else where the rotation reverses; a still vehicle at a steady attitude is perched, free
   fall after the impact is a detachment. A log without that signature (standing still, an
   ordinary flight, a landing) is no trial. It needs acc.x, acc.y, acc.z and gyro.y; gyro.x and
   gyro.z, when logged, also judge the stillness. The blocks may have different time bases (cfclient
   logs IMU and motors in separate blocks): each signal is put on the IMU's.

The outcome is one of host_tools.names.OUTCOMES (or ABORTED, or NO_TRIAL): a simulated trial's
is the simulation's own judgement of the plant (its metadata); a flight's is read from the log.
The app's own phase verdict (an abort and its reason) is reported beside it, in `abort_reason`.
"""

from __future__ import annotations

import math

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from host_tools import names
from host_tools.errors import UsageError
from host_tools.logs.flightlog import USD_PHASE_EVENT, FlightLog

_VARS = {v.name for v in names.APP_LOGS + names.FIRMWARE_LOGS}


def _known(name: str) -> str:
    if name not in _VARS:  # a typo here must not pass silently
        raise ImportError(f"{name!r} is not a log variable in host_tools/names.py")
    return name


class Sig:
    """The log variables the analysis reads (checked against names.py at import)."""

    PHASE = _known(f"{names.APP_GROUP}.phase")
    ABORT = _known(f"{names.APP_GROUP}.abort")
    THETA = _known(f"{names.APP_GROUP}.theta")
    THETA_RATE = _known(f"{names.APP_GROUP}.thetaRate")
    APP_PITCH = _known(f"{names.APP_GROUP}.pitch")
    FLAP_THRUST = _known(f"{names.APP_GROUP}.flapThrust")
    DETECT = _known(f"{names.APP_GROUP}.detect")
    ACC = tuple(_known(f"acc.{a}") for a in "xyz")
    GYRO = tuple(_known(f"gyro.{a}") for a in "xyz")
    PITCH = _known("stateEstimate.pitch")
    POSITION = (_known("stateEstimate.x"), _known("stateEstimate.y"))
    VELOCITY = (_known("stateEstimate.vx"), _known("stateEstimate.vy"))
    MOTORS = tuple(_known(f"motor.m{i}") for i in range(1, 5))
    REAR_MOTORS = (MOTORS[1], MOTORS[2])  # M2 + M3, the pair the flap drives


def _phase(name: str) -> str:
    if name not in names.PHASES:
        raise ImportError(f"{name!r} is not a phase in host_tools/names.py")
    return name


def _outcome(name: str) -> str:
    if name not in names.OUTCOMES:
        raise ImportError(f"{name!r} is not an outcome in host_tools/names.py")
    return name


IDLE, APPROACH, IMPACT, FLIP, FLAP, PERCHED, ABORT = (
    _phase(p) for p in ("idle", "approach", "impact", "flip", "flap", "perched", "abort")
)
#: The IMU-only segmentation's failure phase: the vehicle fell off the wall.
DETACHED = _outcome("detached")
TIMED_OUT = _outcome("timed_out")
NOT_TRIGGERED = _outcome("not_triggered")
ABORTED = names.ABORTED
NO_TRIAL = names.NO_TRIAL
#: The app's abort reasons that say what happened physically; the rest (a fault, a stop) do not.
_ABORT_OUTCOME = {"approach_timeout": NOT_TRIGGERED, "flip_timeout": TIMED_OUT, "flap_timeout": TIMED_OUT}
#: Names of recording events that carry a phase (the fly command writes "phase").
PHASE_EVENT_NAMES = ("phase", USD_PHASE_EVENT)


@dataclass(frozen=True)
class ImuSegmentationThresholds:
    """Thresholds of the IMU-only segmentation."""

    # The impact: the deceleration along body x (-acc.x, as the app's detector reads it) above this.
    # The model's slowest impact in the envelope (0.5 m/s) decelerates 3.5 g as a 100 Hz log samples
    # it; the real logs' largest along x, landings included, is 0.37 g (log30; their landings hit
    # along z, 3 g and more in the norm). 1.5 g is 4x above the one and 2.3x below the other.
    impact_g: float = 1.5
    # The approach holds its pitch into the wall (Fig. 8: 30 deg nose down, held): the smoothed
    # pitch rate stays under hold_rate_dps over the last hold_s before the spike. An ordinary
    # flight or a landing is rotating there (log30's landing: up to 110 deg/s).
    hold_s: float = 0.15
    hold_rate_dps: float = 40.0
    # The least turn after the impact that is a flip. The paper's Eq. 5 flip turns theta
    # 60 -> 33 deg (27 deg); the model's own flip-and-flap at 2 m/s on a vertical wall turns the
    # body 39 deg within the window as a 100 Hz log integrates it (43 deg at 1 kHz). A landing's
    # tilt after its spike is a few degrees (the real log30: under 3 deg). 15 deg sits below the
    # paper's smallest flip by about half and five times above the landing; the tests show the
    # verdicts on both sides (every sim across the envelope a trial, no real log one).
    flip_min_deg: float = 15.0
    flip_window_s: float = 1.0
    smooth_s: float = 0.02  # rate smoothing window for the flip/flap turn
    flip_rate_dps: float = 30.0  # pitch rate (either sign) that counts as flipping
    quiet_rate_dps: float = 25.0  # perched: every gyro axis below this
    quiet_acc_g: float = 0.2  # perched: acc norm within this of 1 g
    quiet_hold_s: float = 0.3  # ... for this long
    freefall_g: float = 0.25  # detached: acc norm below this
    freefall_hold_s: float = 0.1  # ... for this long (a swing can dip below briefly)
    # The impact cuts the motors (to 0, or to the idle of a vehicle that idles them); the flap's ramp
    # starts where the rear pair's command rises this far above that floor: 1 % of the 16-bit
    # command range (655 of 65535), above the rounding of a logged 0 and below the ramp's first
    # 10 ms step (the model's: 2273 at 2 m/s).
    motor_on_cmd: float = 655.0


@dataclass(frozen=True)
class Segment:
    phase: str
    t_start_s: float
    t_end_s: float

    @property
    def duration_s(self) -> float:
        return self.t_end_s - self.t_start_s


@dataclass(frozen=True)
class Segmentation:
    segments: tuple[Segment, ...]
    method: str  # how it was found: "logged phase", "phase events", "imu"
    outcome: str  # one of names.OUTCOMES, ABORTED, or NO_TRIAL
    abort_reason: str | None = None  # the app's abort reason, when it aborted
    instants: dict[str, float] = field(default_factory=dict)  # key instants [s]
    note: str = ""  # why the outcome is what it is, when the log alone cannot show it

    @property
    def is_trial(self) -> bool:
        return self.outcome != NO_TRIAL

    @property
    def impact_t_s(self) -> float | None:
        """Start of the impact phase, else of the flip (a sampled phase log can skip the
        impact phase, which lasts one 100 Hz tick or so)."""
        t = self.first(IMPACT)
        return t if t is not None else self.first(FLIP)

    def first(self, phase: str) -> float | None:
        for s in self.segments:
            if s.phase == phase:
                return s.t_start_s
        return None

    def total_s(self, phase: str) -> float:
        return float(sum(s.duration_s for s in self.segments if s.phase == phase))

    def to_json(self) -> dict[str, Any]:
        return {
            "method": self.method,
            "outcome": self.outcome,
            "abort_reason": self.abort_reason,
            "note": self.note,
            "segments": [{"phase": s.phase, "t_start_s": s.t_start_s, "t_end_s": s.t_end_s} for s in self.segments],
            "instants": dict(self.instants),
        }


def segment(log: FlightLog, imu: ImuSegmentationThresholds = ImuSegmentationThresholds()) -> Segmentation:
    if log.has(Sig.PHASE):
        return _judged_by_sim(log, _detached_by_imu(log, _from_phase_signal(log), imu))
    events = [e for e in log.events if e.name in PHASE_EVENT_NAMES and "phase" in e.fields]
    if events:
        return _judged_by_sim(log, _detached_by_imu(log, _from_phase_events(log, events), imu))
    return _judged_by_sim(log, segment_imu(log, imu))


def _judged_by_sim(log: FlightLog, seg: Segmentation) -> Segmentation:
    """A simulated trial's outcome is the simulation's judgement of the plant, which sees what the log cannot."""
    got = log.meta.get("outcome")
    if log.source != "sim" or not isinstance(got, str) or got not in names.OUTCOMES or not seg.is_trial:
        return seg
    instants = dict(seg.instants)
    metrics = log.meta.get("metrics")
    detach = metrics.get("detach_t_s") if isinstance(metrics, dict) else None
    if got in (DETACHED, "bounced") and isinstance(detach, (int, float)) and math.isfinite(detach):
        instants[f"{DETACHED}_start"] = float(detach)
    return Segmentation(seg.segments, f"{seg.method}; outcome from the simulation", got, seg.abort_reason,
                        instants, str(log.meta.get("reason") or ""))


def _acc_norm(log: FlightLog) -> tuple[np.ndarray, np.ndarray]:
    t, ax = log.signal(Sig.ACC[0])
    return t, np.sqrt(ax**2 + log.signal(Sig.ACC[1])[1] ** 2 + log.signal(Sig.ACC[2])[1] ** 2)


def _detached_by_imu(log: FlightLog, seg: Segmentation, p: ImuSegmentationThresholds) -> Segmentation:
    """The app's phase can stay in flap after the vehicle fell off: free fall in the IMU says so."""
    t_imp = seg.impact_t_s
    if seg.outcome in (PERCHED, DETACHED, NOT_TRIGGERED, NO_TRIAL) or t_imp is None \
            or not all(log.has(a) for a in Sig.ACC):
        return seg
    t, acc = _acc_norm(log)
    start = int(np.searchsorted(t, t_imp))
    i = _first_held(t, acc < p.freefall_g, p.freefall_hold_s, start)
    if i is None:
        return seg
    t_fall = float(t[i])
    segs = [s for s in seg.segments if s.t_start_s < t_fall]
    last = segs[-1]
    segs[-1] = Segment(last.phase, last.t_start_s, t_fall)
    segs.append(Segment(DETACHED, t_fall, max(seg.segments[-1].t_end_s, float(t[-1]))))
    instants = dict(seg.instants)
    instants[f"{DETACHED}_start"] = t_fall
    return Segmentation(tuple(segs), f"{seg.method} + imu free fall", DETACHED, seg.abort_reason, instants)


# -- from the app's own phase ---------------------------------------------------------
def _phase_name(value: Any, where: str) -> str:
    if isinstance(value, str):
        if value not in names.PHASES:
            raise UsageError(f"{where}: unknown phase {value!r} (known: {', '.join(names.PHASES)})")
        return value
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise UsageError(f"{where}: phase {value!r} is neither a name nor a number") from None
    if not (math.isfinite(x) and 0 <= round(x) < len(names.PHASES)):
        raise UsageError(f"{where}: phase {value!r} out of range 0..{len(names.PHASES) - 1}")
    k = int(round(x))
    return names.PHASES[k]


def _abort_name(value: Any) -> str:
    if isinstance(value, str):
        return value
    x = float(value)
    if not math.isfinite(x):
        return f"reason {x}"  # a damaged log: name it rather than fail on round(nan)
    k = int(round(x))
    return names.ABORT_REASONS[k] if 0 <= k < len(names.ABORT_REASONS) else f"reason {k}"


def _finish(segs: list[Segment], method: str, abort_reason: str | None) -> Segmentation:
    last = segs[-1].phase if segs else IDLE
    started = any(s.phase in (APPROACH, IMPACT, FLIP) for s in segs)
    note = ""
    if last == PERCHED:
        outcome = PERCHED
    elif last == ABORT:
        outcome = _ABORT_OUTCOME.get(abort_reason or "", ABORTED)
        if outcome == ABORTED:
            note = f"the app aborted ({abort_reason or 'no reason logged'}); the log does not say where the vehicle ended"
    elif not started:
        outcome, note = NO_TRIAL, "the app never left idle"
    elif not any(s.phase in (IMPACT, FLIP) for s in segs):
        outcome, note = NOT_TRIGGERED, "the app's approach never detected an impact"
    else:
        outcome, note = TIMED_OUT, "the log ends before the app perched or aborted"
    instants: dict[str, float] = {}
    for s in segs:
        instants.setdefault(f"{s.phase}_start", s.t_start_s)
    t_imp = instants.get(f"{IMPACT}_start", instants.get(f"{FLIP}_start"))
    if t_imp is not None:
        instants[IMPACT] = t_imp
    return Segmentation(tuple(segs), method, outcome, abort_reason if last == ABORT else None, instants, note)


def _from_phase_signal(log: FlightLog) -> Segmentation:
    t, ph = log.signal(Sig.PHASE)
    if t.size == 0:
        raise UsageError(f"{Sig.PHASE} has no samples")
    # Judged on the floats: casting NaN or inf to int is undefined and numpy warns on stderr.
    bad = ~(np.isfinite(ph) & (ph > -0.5) & (ph < len(names.PHASES) - 0.5))
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise UsageError(f"{Sig.PHASE} = {ph[k]} at t = {t[k]:.3f} s: out of range 0..{len(names.PHASES) - 1}")
    idx = np.rint(ph).astype(np.int64)
    change = np.flatnonzero(np.diff(idx)) + 1
    starts = np.concatenate(([0], change))
    ends = np.concatenate((change, [idx.size - 1]))
    segs = [Segment(names.PHASES[idx[a]], float(t[a]), float(t[b])) for a, b in zip(starts, ends)]
    reason = None
    if log.has(Sig.ABORT):
        ta, ab = log.signal(Sig.ABORT)
        if ab.size and ab[-1] != 0:
            reason = _abort_name(ab[-1])
    return _finish(segs, "logged phase", reason)


def _from_phase_events(log: FlightLog, events: list) -> Segmentation:
    t_end = max(log.time_span_s()[1], events[-1].t_s)
    segs = []
    reason = None
    for e, nxt in zip(events, events[1:] + [None]):
        ph = _phase_name(e.fields["phase"], f"event at t = {e.t_s:.3f} s")
        segs.append(Segment(ph, e.t_s, nxt.t_s if nxt is not None else t_end))
        if ph == ABORT and "abort" in e.fields:
            reason = _abort_name(e.fields["abort"])
    return _finish(segs, "phase events", reason)


# -- from the IMU alone ---------------------------------------------------------------
def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """[start, end) index pairs of the True runs."""
    d = np.diff(np.concatenate(([0], mask.astype(np.int8), [0])))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1)))


def _first_held(t: np.ndarray, mask: np.ndarray, hold_s: float, after: int) -> int | None:
    for a, b in _runs(mask[after:]):
        if t[after + b - 1] - t[after + a] >= hold_s:
            return after + a
    return None


def _smooth(t: np.ndarray, x: np.ndarray, window_s: float) -> np.ndarray:
    if t.size < 3:
        return x
    dt = float(np.median(np.diff(t)))
    n = max(1, int(round(window_s / dt))) if dt > 0 else 1
    if n <= 1:
        return x
    k = np.ones(n) / n
    return np.convolve(x, k, mode="same")


#: What the IMU-only segmentation reads: the acc norm finds the impact, gyro.y the flip.
IMU_NEEDS: tuple[str, ...] = (*Sig.ACC, Sig.GYRO[1])


def _on(t: np.ndarray, tx: np.ndarray, x: np.ndarray) -> np.ndarray:
    """x on the time base t (the same block on uSD and in the sim; else interpolated)."""
    return x if tx.shape == t.shape and np.array_equal(tx, t) else np.interp(t, tx, x)


def _maneuver(t: np.ndarray, decel_x: np.ndarray, pitch_rate: np.ndarray, p: ImuSegmentationThresholds,
              pitch_est: np.ndarray | None = None) -> tuple[int, int, int] | str:
    """(approach start, impact, spike end) indices of the first spike with the maneuver's signature, else why none.

    pitch_est: stateEstimate.pitch on t [deg], when logged; the turn is the larger of its change and
    the integrated rate's (a 100 Hz log integrates a fast flip short)."""
    runs = _runs(decel_x > p.impact_g)
    if not runs:
        finite = decel_x[np.isfinite(decel_x)]
        top = float(np.max(finite)) if finite.size else 0.0
        return f"no deceleration along body x above {p.impact_g:g} g (the largest: {top:.2f} g)"
    dt = np.diff(t, prepend=t[0])
    pitch = np.cumsum(pitch_rate * dt)  # [deg], rectangle rule: the flip is tens of degrees, not fractions
    guard = p.smooth_s  # the smoothing spreads the spike's own rotation this far back
    best_flip, held_any = 0.0, False
    for a, b in runs:
        t_imp = t[a]
        hold = (t >= t_imp - guard - p.hold_s) & (t < t_imp - guard)
        covered = hold.any() and t[np.flatnonzero(hold)[0]] - (t_imp - guard - p.hold_s) <= 2 * float(np.median(dt))
        if not covered or np.max(np.abs(pitch_rate[hold])) >= p.hold_rate_dps:
            continue
        held_any = True
        end = b if b < t.size else t.size - 1
        w = (t >= t[end]) & (t <= t[end] + p.flip_window_s)
        turn = float(np.max(np.abs(pitch[w] - pitch[end]))) if w.any() else 0.0
        if pitch_est is not None and w.any():
            turn = max(turn, float(np.max(np.abs(pitch_est[w] - pitch_est[end]))))
        best_flip = max(best_flip, turn)
        if turn >= p.flip_min_deg:
            moving = np.flatnonzero((np.abs(pitch_rate) >= p.hold_rate_dps) & (t < t_imp - guard))
            start = int(moving[-1]) + 1 if moving.size else 0
            return start, int(a), int(end)
    n = (f"{len(runs)} deceleration{'s' if len(runs) > 1 else ''} along body x above {p.impact_g:g} g "
         f"(first at t = {t[runs[0][0]]:.3f} s)")
    if not held_any:
        return f"{n}, none after a held approach pitch (pitch rate under {p.hold_rate_dps:g} deg/s for {p.hold_s:g} s)"
    return (f"{n}, none followed by a flip: the largest rotation within {p.flip_window_s:g} s is "
            f"{best_flip:.1f} deg, a flip turns at least {p.flip_min_deg:g} deg")


def segment_imu(log: FlightLog, p: ImuSegmentationThresholds = ImuSegmentationThresholds()) -> Segmentation:
    missing = [n for n in IMU_NEEDS if not log.has(n)]
    if missing:
        raise UsageError(f"log ({log.source}) has no signal {missing[0]!r} and no logged phases: finding the "
                         f"phases from the IMU needs {', '.join(IMU_NEEDS)}")
    t, acc = _acc_norm(log)
    gy = _on(t, *log.signal(Sig.GYRO[1]))
    # gyro.x and gyro.z only sharpen the stillness test; a log without them (the 26-byte block
    # limit makes acc.x/y/z + gyro.y a common choice) is judged on gyro.y alone.
    rates = [gy] + [_on(t, *log.signal(n)) for n in (Sig.GYRO[0], Sig.GYRO[2]) if log.has(n)]
    if t.size == 0:
        return Segmentation((), "imu", NO_TRIAL, note="the log has no IMU samples")
    t_last = float(t[-1])
    pitch_rate = -_smooth(t, gy, p.smooth_s)  # d(pitch)/dt [deg/s], nose-up positive
    pitch_est = _on(t, *log.signal(Sig.PITCH)) if log.has(Sig.PITCH) else None
    found = _maneuver(t, -log.signal(Sig.ACC[0])[1], pitch_rate, p, pitch_est)
    if isinstance(found, str):
        return Segmentation((), "imu", NO_TRIAL, note=found)
    i_start, i_imp, i_flip = found
    segs = [Segment(APPROACH, float(t[i_start]), float(t[i_imp])), Segment(IMPACT, float(t[i_imp]), float(t[i_flip]))]
    instants = {
        f"{APPROACH}_start": float(t[i_start]),
        IMPACT: float(t[i_imp]),
        f"{IMPACT}_start": float(t[i_imp]),
        f"{FLIP}_start": float(t[i_flip]),
        "peak_acc": float(t[i_imp + int(np.argmax(acc[i_imp:i_flip + 1]))]),
    }

    quiet = np.logical_and.reduce([np.abs(r) < p.quiet_rate_dps for r in rates])
    quiet &= np.abs(acc - 1.0) < p.quiet_acc_g
    i_quiet = _first_held(t, quiet, p.quiet_hold_s, i_flip)
    i_fall = _first_held(t, acc < p.freefall_g, p.freefall_hold_s, i_flip)

    # With the motors logged the flap is where the rear pair comes back on after the impact cut
    # them (a flip-only trial never does). Without them: the flip is the first fast pitch rotation
    # after the impact, whichever its sign (it depends on where the leg sits), and the flap starts
    # where that rotation reverses.
    i_flap = None
    i_motors_off = None  # where the rear pair stops after the flap: the app's perched (the PD hands over)
    fast = np.flatnonzero(np.abs(pitch_rate[i_flip:]) > p.flip_rate_dps)
    if all(log.has(m) for m in Sig.REAR_MOTORS):
        rear = np.minimum(*(_on(t, *log.signal(m)) for m in Sig.REAR_MOTORS))
        # "Off" is the least command after the impact, not 0: a Crazyflie 2.1 Brushless idles its
        # motors when they are off (src/modules/src/power_distribution_quadrotor.c:186 at the pinned
        # firmware: every command is capped below at the idle thrust).
        after = rear[i_imp:]
        floor = float(np.min(after[(t[i_imp:] - t[i_imp]) <= p.flip_window_s]))
        off = np.flatnonzero(after < floor + p.motor_on_cmd)
        on_again = np.flatnonzero(after[int(off[0]):] >= floor + p.motor_on_cmd) if off.size else np.zeros(0, int)
        i_flap = i_imp + int(off[0]) + int(on_again[0]) if on_again.size else t.size - 1
        i_flap = max(i_flap, i_flip)
        stop = np.flatnonzero(rear[i_flap:] < floor + p.motor_on_cmd) if on_again.size else np.zeros(0, int)
        i_motors_off = i_flap + int(stop[0]) if stop.size else None
    elif fast.size:
        r0 = i_flip + int(fast[0])
        direction = np.sign(pitch_rate[r0])
        turn = np.flatnonzero(direction * pitch_rate[r0:] <= 0)
        # never reversed (a flip-only perch): the flip lasts until it is still or falls
        i_flap = r0 + int(turn[0]) if turn.size else t.size - 1
    if i_flap is None:  # no rotation at all: no flip
        i_flap = i_flip

    # Still while the rear pair is still braking (15-60 % in the model's last 0.4 s) is the flap's
    # tail, not yet a perch: with the motors logged the perch starts where they stop.
    if i_quiet is not None and i_motors_off is not None and i_motors_off > i_quiet:
        i_quiet = i_motors_off
    # The first stop ends the trial; before the flap turn was found it ends the flip itself.
    stops = sorted((i, kind) for i, kind in ((i_quiet, PERCHED), (i_fall, DETACHED)) if i is not None)
    in_flip = bool(stops) and stops[0][0] < i_flap
    last_phase, i_start = (FLIP, i_flip) if in_flip else (FLAP, i_flap)
    if not in_flip:
        segs.append(Segment(FLIP, float(t[i_flip]), float(t[i_flap])))
        instants[f"{FLAP}_start"] = float(t[i_flap])
    if stops:
        i_end, kind = stops[0]
        segs.append(Segment(last_phase, float(t[i_start]), float(t[i_end])))
        segs.append(Segment(kind, float(t[i_end]), t_last))
        instants[f"{kind}_start"] = float(t[i_end])
        return Segmentation(tuple(segs), "imu", kind, None, instants)
    segs.append(Segment(FLAP, float(t[i_flap]), t_last))
    return Segmentation(tuple(segs), "imu", TIMED_OUT, None, instants, "the log ends before the vehicle was still")
