"""A flight against a simulated trial, aligned at their impacts: phase timing, pitch and theta RMS,
peak pitch rates and outcomes; and the conditions at a flight's impact that a simulation reruns.

Both logs take the same path (segment -> metrics): the flight's phases come from its own signals,
the simulation's from its logged phase. Times are from each log's own impact, so the clocks (power-on
for a flight, the start command for a simulation) never need to agree.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from host_tools.analysis.groups import inferred_strategy
from host_tools.analysis.metrics import CONTACT_GUARD_S, ESTIMATED, THETA_SIGNALS, pitch_deg, theta_deg, trial_metrics
from host_tools.analysis.segment import DETACHED, FLAP, FLIP, Segmentation, Sig, segment
from host_tools.errors import UsageError
from host_tools.logs.flightlog import FlightLog

#: The maneuver's phases compared, each from its log's impact [s].
TIMED_PHASES = (FLIP, FLAP)
#: Pitch and rates are compared over this long after the impact [s]: the flip and the flap's start
#: (the model's take 0.15-0.4 s, the paper's Fig. 9 about 0.3 s), not the minutes a flight runs on.
WINDOW_S = 1.0
#: Samples of the common time base per second (the 100 Hz of a cfclient block).
GRID_HZ = 100.0


@dataclass(frozen=True)
class Conditions:
    """What a flight shows at its impact, for a simulation to rerun."""

    v0_mps: float | None
    v0_method: str
    v0_estimated: bool
    pitch_at_impact_deg: float | None  # nose up positive (the estimator's convention)
    pitch_source: str
    strategy: str | None  # flip-and-flap when the rear pair ramped after the impact, None: not logged
    strategy_source: str


#: The simulation's outcomes a flight log cannot tell from another, and what the log shows instead:
#: the body's hit above the foot (over_rotated) and the foot letting go before the apex (bounced)
#: are seen by the plant, not by a log, which shows the fall that follows.
AS_LOGGED = {"over_rotated": DETACHED, "bounced": DETACHED}


def as_logged(sim_outcome: str) -> str:
    """The sim's outcome in the vocabulary of a flight log."""
    return AS_LOGGED.get(sim_outcome, sim_outcome)


@dataclass(frozen=True)
class Comparison:
    flight_outcome: str
    sim_outcome: str
    sim_outcome_as_logged: str  # what a flight log would show of sim_outcome (as_logged)
    phase_from_impact_s: dict[str, dict[str, float | None]]  # phase -> {"flight", "sim", "error"}
    pitch_rms_deg: float | None
    theta_rms_deg: float | None
    theta_note: str
    peak_pitch_rate_dps: dict[str, float | None]  # "flight", "sim": largest |gyro.y| in the window
    window_s: float
    notes: tuple[str, ...] = field(default_factory=tuple)

    @property
    def same_outcome(self) -> bool:
        """In the log's vocabulary: a flight cannot be told to have over-rotated."""
        return self.flight_outcome == self.sim_outcome_as_logged

    def to_json(self) -> dict[str, Any]:
        out = asdict(self)
        out["same_outcome"] = self.same_outcome
        out["notes"] = list(self.notes)
        return out


def conditions(log: FlightLog, seg: Segmentation | None = None) -> Conditions:
    seg = seg or segment(log)
    if not seg.is_trial or seg.impact_t_s is None:
        raise UsageError(f"log ({log.source}) holds no trial to rerun: {seg.note}")
    m = trial_metrics(log, seg)
    t_imp = seg.impact_t_s
    got = pitch_deg(log, t_imp)
    # Read before the contact, as the speed is: the first tick of the spike is already turning.
    t_pre = t_imp - CONTACT_GUARD_S
    if log.has(Sig.PITCH):  # before the impact the estimator's pitch holds (the impact disturbs it after)
        pitch, psrc = float(np.interp(t_pre, *log.signal(Sig.PITCH))), f"{Sig.PITCH} {CONTACT_GUARD_S:g} s before the impact"
    elif got is not None:
        pitch, psrc = float(np.interp(t_pre, got[0], got[1])), got[2]
    else:
        pitch, psrc = None, "no pitch logged"
    strategy, ssrc = inferred_strategy(log, seg)
    est = m.impact_speed_mps is None or m.impact_speed_method.startswith(ESTIMATED)
    return Conditions(m.impact_speed_mps, m.impact_speed_method, est, pitch, psrc, strategy, ssrc)


def _rms_after(a: tuple[np.ndarray, np.ndarray], ta: float, b: tuple[np.ndarray, np.ndarray], tb: float,
               window_s: float) -> float | None:
    """RMS of a - b on a common grid from each impact over the window both cover."""
    end = min(window_s, float(a[0][-1]) - ta, float(b[0][-1]) - tb)
    if end <= 0:
        return None
    grid = np.arange(0.0, end, 1.0 / GRID_HZ)
    d = np.interp(grid + ta, *a) - np.interp(grid + tb, *b)
    return float(np.sqrt(np.mean(d**2))) if d.size else None


def _peak_rate(log: FlightLog, t_imp: float, window_s: float) -> float | None:
    if not log.has(Sig.GYRO[1]):
        return None
    t, g = log.signal(Sig.GYRO[1])
    w = (t >= t_imp) & (t <= t_imp + window_s)
    return float(np.max(np.abs(g[w]))) if w.any() else None


def compare(flight: FlightLog, sim: FlightLog, window_s: float = WINDOW_S) -> Comparison:
    fseg, sseg = segment(flight), segment(sim)
    for what, seg in (("flight", fseg), ("simulation", sseg)):
        if not seg.is_trial or seg.impact_t_s is None:
            raise UsageError(f"the {what} holds no trial to compare: {seg.note}")
    tf, ts = fseg.impact_t_s, sseg.impact_t_s
    phases: dict[str, dict[str, float | None]] = {}
    for p in TIMED_PHASES:
        a, b = fseg.first(p), sseg.first(p)
        fa = None if a is None else a - tf
        sb = None if b is None else b - ts
        phases[p] = {"flight": fa, "sim": sb, "error": None if fa is None or sb is None else fa - sb}
    end = {"flight": fseg.segments[-1].t_start_s - tf, "sim": sseg.segments[-1].t_start_s - ts}
    phases[f"end ({fseg.segments[-1].phase} / {sseg.segments[-1].phase})"] = {**end, "error": end["flight"] - end["sim"]}
    notes = []
    sim_seen = as_logged(sseg.outcome)
    if sim_seen != sseg.outcome:
        notes.append(f"the sim's {sseg.outcome} is compared as {sim_seen}: a log does not see what the plant "
                     "does (the body's hit, the foot letting go), only the fall after it")
    pf, ps = pitch_deg(flight, tf), pitch_deg(sim, ts)
    pitch_rms = None
    if pf is not None and ps is not None:
        pitch_rms = _rms_after(pf[:2], tf, ps[:2], ts, window_s)
        notes.append(f"flight pitch: {pf[2]}; sim pitch: {ps[2]}")
    th_f, th_s = theta_deg(flight), theta_deg(sim)
    theta_rms, theta_note = None, ""
    if th_f is not None and th_s is not None:
        theta_rms = _rms_after(th_f[:2], tf, th_s[:2], ts, window_s)
        theta_note = f"flight {th_f[2]}, sim {th_s[2]}"
    else:
        theta_note = f"needs {' or '.join(THETA_SIGNALS)} in both logs"
    rates = {"flight": _peak_rate(flight, tf, window_s), "sim": _peak_rate(sim, ts, window_s)}
    return Comparison(fseg.outcome, sseg.outcome, sim_seen, phases, pitch_rms, theta_rms, theta_note, rates, window_s,
                      tuple(notes))

