"""A trial's outcome, its reason and its metrics, from the plant's truth (not from the core's belief).

Order of judgement: diverged (non-finite, runaway or energy gained from nowhere; never a perch) >
the core never left its approach phase (not_triggered: it never saw the impact, so on the real
vehicle the motors would still fly the approach; never a perch) > the foot never reached the wall (timed_out) > over_rotated (a body corner touched the wall on the
flipped-up side, above the foot) > the foot is off the wall at the end: bounced (the magnet let go
before the flip's apex, the first minimum of theta) or detached (later; `detach_t_s`) > slid (held,
but the foot slid along the wall in the last SETTLED_HOLD_S: friction cannot hold the hang) > perched
(held, and |d theta/dt| and |d pitch/dt| under SETTLED_RATE_DPS for the last SETTLED_HOLD_S, and
the core in its perched phase: both the truth and the firmware's belief) > timed_out (held but still
moving at the end, or hanging still while the core is in another phase).
"""

from __future__ import annotations

import math

import numpy as np

from host_tools.names import PHASE_ID, PHASES
from sim_harness.core.binding import CoreParams

SETTLED_RATE_DPS = CoreParams.perchRate_dps  # the core's default perchRate (ffAdapterParamsDefault)
SETTLED_HOLD_S = CoreParams.perchHold_s  # the core's default perchHold
DIVERGED_REASONS = {1: "the state became non-finite", 2: "the state ran away (speed > 1e4)",
                    3: "mechanical energy less the input work rose above its lowest value so far"}


def classify(t_s: np.ndarray, theta_rad: np.ndarray, pitch_rate_radps: np.ndarray, held: np.ndarray,
             upper_touch: np.ndarray, diverged: int, diverge_t_s: float, first_catch_t_s: float,
             first_release_t_s: float, core_phase: np.ndarray,
             slide_m: np.ndarray | None = None) -> tuple[str, str, dict]:
    """(outcome, reason, timing metrics) from 1 kHz truth signals and the core's phase (host_tools.names.PHASES
    indices, one per tick); slide_m is the held foot's total slide along the wall (None: it never slides)."""
    timing: dict = {"detach_t_s": None, "time_to_perch_s": None, "apex_t_s": None}
    if diverged:
        return "diverged", f"{DIVERGED_REASONS.get(diverged, 'diverged')} at t = {diverge_t_s:.4f} s", timing
    if core_phase.size == 0 or int(np.max(core_phase)) <= PHASE_ID["approach"]:
        return "not_triggered", "the core never left its approach phase (it did not detect the impact)", timing
    if first_catch_t_s < 0.0:
        return "timed_out", "the foot never reached the wall", timing
    after = t_s >= first_catch_t_s
    th = theta_rad[after]
    ta = t_s[after]
    apex_i = _first_minimum(th)
    apex_t = float(ta[apex_i]) if apex_i is not None else math.inf
    timing["apex_t_s"] = apex_t if math.isfinite(apex_t) else None
    timing["min_theta_deg"] = float(np.degrees(th.min()))
    if np.any(upper_touch[after] > 0.5):
        t_hit = float(t_s[after][np.argmax(upper_touch[after] > 0.5)])
        return "over_rotated", f"the body hit the wall above the foot at t = {t_hit:.3f} s", timing
    if held[-1] < 0.5:
        timing["detach_t_s"] = float(first_release_t_s)
        last_release = float(t_s[np.nonzero(held > 0.5)[0][-1]]) if np.any(held > 0.5) else first_release_t_s
        if first_release_t_s < apex_t and last_release <= apex_t:
            return "bounced", (f"the magnet let go at t = {first_release_t_s:.3f} s, before the flip's apex"), timing
        th_deg = _theta_deg_at(first_release_t_s, t_s, theta_rad)
        again = (f"; caught again, lost again at t = {last_release:.3f} s" if last_release > first_release_t_s + 1e-9
                 else "")
        return "detached", (f"the magnet let go at t = {first_release_t_s:.3f} s (theta = {th_deg:.0f} deg){again}, "
                            "and the foot did not land again"), timing
    if slide_m is not None and sliding_at_end(t_s, slide_m):
        slid_mm = 1e3 * float(slide_m[-1] - slide_m[np.searchsorted(t_s, t_s[-1] - SETTLED_HOLD_S)])
        return "slid", (f"held, but the foot slid {slid_mm:.1f} mm along the wall in the last {SETTLED_HOLD_S:g} s "
                        f"({1e3 * float(slide_m[-1]):.0f} mm in all): friction does not hold the hang"), timing
    rate_dps = np.degrees(np.abs(np.gradient(theta_rad, t_s)))
    prate_dps = np.degrees(np.abs(pitch_rate_radps))
    ok = (rate_dps < SETTLED_RATE_DPS) & (prate_dps < SETTLED_RATE_DPS) & (held > 0.5)
    bad = np.nonzero(~ok)[0]
    settled_from = float(t_s[bad[-1] + 1]) if bad.size and bad[-1] + 1 < t_s.size else (None if bad.size else float(t_s[0]))
    final_phase = PHASES[int(core_phase[-1])]
    if settled_from is not None and t_s[-1] - settled_from >= SETTLED_HOLD_S - 1e-9 and final_phase != "perched":
        return "timed_out", (f"hanging still at theta = {math.degrees(float(theta_rad[-1])):.0f} deg, but the core "
                             f"ended in its {final_phase} phase, not perched"), timing
    if settled_from is not None and t_s[-1] - settled_from >= SETTLED_HOLD_S - 1e-9:
        timing["time_to_perch_s"] = settled_from - first_catch_t_s
        again = ""
        if first_release_t_s >= 0.0:
            # A perch on a re-catch is not one held from the first touch: say so.
            timing["detach_t_s"] = float(first_release_t_s)
            again = f", after the magnet let go at t = {first_release_t_s:.3f} s and caught it again"
        return "perched", (f"held and settled at theta = {math.degrees(float(theta_rad[-1])) % 360.0:.0f} deg from "
                           f"t = {settled_from:.3f} s{again}"), timing
    lost = ""
    if first_release_t_s >= 0.0:
        # Held at the end only because the falling vehicle's foot met the wall again: say so.
        timing["detach_t_s"] = float(first_release_t_s)
        th_rel = _theta_deg_at(first_release_t_s, t_s, theta_rad)
        lost = f"; the magnet let go at t = {first_release_t_s:.3f} s (theta = {th_rel:.0f} deg) and caught it again"
    return "timed_out", (f"still moving at the end (|d theta/dt| = {rate_dps[-1]:.0f} deg/s, theta = "
                         f"{math.degrees(float(theta_rad[-1])) % 360.0:.0f} deg){lost}"), timing


def _theta_deg_at(t: float, t_s: np.ndarray, theta_rad: np.ndarray) -> float:
    """theta at time t in [0, 360) deg (the record is unwrapped: a tumbling body counts on)."""
    return math.degrees(float(np.interp(t, t_s, theta_rad))) % 360.0


def sliding_at_end(t_s: np.ndarray, slide_m: np.ndarray) -> bool:
    """The held foot slid during the last SETTLED_HOLD_S (the perch check's window). The threshold is
    zero: a sticking foot's anchor does not move at all (multilink.py, the slipping anchor)."""
    if slide_m.size == 0:
        return False
    start = int(np.searchsorted(t_s, t_s[-1] - SETTLED_HOLD_S))
    return bool(slide_m[-1] > slide_m[min(start, slide_m.size - 1)])


def _first_minimum(x: np.ndarray) -> int | None:
    """Index of the first local minimum (the flip's apex), ignoring jitter under 0.05 deg."""
    if x.size < 3:
        return None
    lo = x[0]
    lo_i = 0
    for i in range(1, x.size):
        if x[i] < lo:
            lo, lo_i = x[i], i
        elif x[i] > lo + math.radians(0.5):
            return lo_i
    return None
