"""Estimators of the perching envelope from a sweep's trial rows.

- Success rate per point with a Wilson score interval (host_tools.analysis.stats).
- The maximum perch speed of a case (a curve: everything but the speed) at a
  target success probability p: the speed where a logistic fit of
  P(perched | v0) falls to p. The multilink plant perches inside a window (it
  fails at low speed too), so the fit sees only the falling side: the trials
  at and above the tested speed with the highest rate (the "peak"); the slow
  edge of the window is reported apart (`low_mps`). The fit is Firth's
  penalised maximum likelihood, which stays finite when the data separate
  (all perched below some speed, all failed above), the usual case with small
  N. The interval is a parametric bootstrap (outcomes redrawn from the fitted
  probabilities), never narrower than the bracket between the last
  all-perched and the first none-perched speed. The data decide before the
  fit does: every trial perched -> "above" the fastest tested speed; none
  perched -> "below" the slowest; the peak under the target -> "below" when
  it is the slowest speed, else "never" (no tested speed reaches it); no fall
  beyond the peak -> "nolimit"; a single tested speed with mixed outcomes ->
  no fit ("nofit"), only the point rate. Censored results carry no interval.
  Both targets share the peak and the fit, so v90 is never above v50.
- Failure modes: outcome counts per point, for stacked plots.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import asdict, dataclass, field
from typing import Any, Iterable, Mapping, Sequence

import numpy as np
from scipy.stats import beta

from host_tools.analysis.stats import wilson_interval

CONFIDENCE = 0.95
CASE_FIELDS: tuple[str, ...] = (
    "model", "strategy", "wall_alpha_deg", "kp", "kd", "leg_stiffness_scale", "impact_acc_g",
)


@dataclass(frozen=True)
class PointStats:
    point_index: int
    case: tuple
    v_nominal_mps: float
    n: int
    perched: int
    rate: float
    ci_lo: float
    ci_hi: float
    outcomes: Mapping[str, int] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        d = {k: v for k, v in zip(CASE_FIELDS, self.case)}
        d.update(point_index=self.point_index, v_nominal_mps=self.v_nominal_mps, n=self.n,
                 perched=self.perched, rate=self.rate, ci95=[self.ci_lo, self.ci_hi],
                 outcomes=dict(self.outcomes))
        return d


def case_of(row: Mapping[str, Any]) -> tuple:
    return tuple(row[k] for k in CASE_FIELDS)


def point_stats(rows: Iterable[Mapping[str, Any]], confidence: float = CONFIDENCE) -> list[PointStats]:
    """One PointStats per grid point present in rows, in point order."""
    groups: dict[int, list[Mapping[str, Any]]] = {}
    for r in rows:
        groups.setdefault(int(r["point_index"]), []).append(r)
    out = []
    for idx in sorted(groups):
        g = groups[idx]
        n = len(g)
        k = sum(1 for r in g if r["outcome"] == "perched")
        lo, hi = wilson_interval(k, n, confidence)
        out.append(PointStats(idx, case_of(g[0]), float(g[0]["v_nominal_mps"]), n, k, k / n,
                              float(lo), float(hi), dict(Counter(r["outcome"] for r in g))))
    return out


# ---------------------------------------------------------------- logistic fit


def _sigmoid(z: np.ndarray) -> np.ndarray:
    return 0.5 * (1.0 + np.tanh(0.5 * z))


def firth_logistic(x: np.ndarray, y: np.ndarray, m: np.ndarray | None = None,
                   max_iter: int = 200) -> tuple[np.ndarray, np.ndarray]:
    """(a, b) of P(y=1|x) = sigmoid(a + b x) by Firth-penalised likelihood (finite under separation).

    x, y: (N,) or (B, N) for B independent fits at once (the bootstrap). y counts successes out
    of m trials at each x (m: (N,) or (B, N), default one trial each; m = 0 leaves an entry out),
    so trials at one speed can be pooled: Firth's modified score for binomial counts is
    sum (y - m p + h (1/2 - p)) x with h the pooled row's hat value (Heinze & Schemper 2002).
    The 2x2 information matrix is inverted in closed form.
    """
    x = np.atleast_2d(np.asarray(x, dtype=np.float64))
    y = np.atleast_2d(np.asarray(y, dtype=np.float64))
    mm = np.ones_like(y) if m is None else np.broadcast_to(np.asarray(m, dtype=np.float64), y.shape)
    x = np.broadcast_to(x, y.shape)
    a = np.zeros(y.shape[0])
    b = np.zeros(y.shape[0])

    def info(a: np.ndarray, b: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, ...]:
        p = _sigmoid(a[:, None] + b[:, None] * x[r])
        w = mm[r] * np.maximum(p * (1.0 - p), 1e-12)
        # A small ridge keeps one-speed data (no slope information) well posed.
        s0, s1, s2 = w.sum(1) + 1e-6, (w * x[r]).sum(1), (w * x[r] * x[r]).sum(1) + 1e-6
        return p, w, s0, s1, s2, s0 * s2 - s1 * s1

    def penalised(a: np.ndarray, b: np.ndarray, r: np.ndarray) -> np.ndarray:
        p, _, _, _, _, det = info(a, b, r)
        eps = 1e-300
        return (y[r] * np.log(p + eps) + (mm[r] - y[r]) * np.log(1 - p + eps)).sum(1) + 0.5 * np.log(det)

    active = np.arange(y.shape[0])  # fits still moving: converged ones drop out (the bootstrap's cost)
    current = penalised(a, b, active)
    for _ in range(max_iter):
        xa = x[active]
        p, w, s0, s1, s2, det = info(a[active], b[active], active)
        i00, i01, i11 = s2 / det, -s1 / det, s0 / det
        h = w * (i00[:, None] + 2.0 * i01[:, None] * xa + i11[:, None] * xa * xa)
        r = y[active] - mm[active] * p + h * (0.5 - p)
        u0, u1 = r.sum(1), (r * xa).sum(1)
        da, db = i00 * u0 + i01 * u1, i01 * u0 + i11 * u1
        big = np.maximum(np.abs(da), np.abs(db))
        step = np.where(big > 5.0, 5.0 / np.maximum(big, 1e-300), 1.0)  # a full step can overshoot
        # Halve the step until the penalised likelihood does not fall: plain Newton oscillates
        # on saturated designs (one trial per speed) and once ended at a rising fit of 1/1, 0/1.
        trial = penalised(a[active] + step * da, b[active] + step * db, active)
        worse = trial < current[active] - 1e-12
        for _ in range(30):
            if not worse.any():
                break
            sub = np.flatnonzero(worse)
            step[sub] *= 0.5
            trial[sub] = penalised(a[active[sub]] + step[sub] * da[sub], b[active[sub]] + step[sub] * db[sub],
                                   active[sub])
            worse[sub] = trial[sub] < current[active[sub]] - 1e-12
        a[active] += step * da
        b[active] += step * db
        current[active] = np.maximum(trial, current[active])
        moving = step * big >= 1e-9
        if not moving.any():
            break
        active = active[moving]
    return a, b


@dataclass(frozen=True)
class MaxSpeed:
    """The speed at which the fitted success probability falls to `target`, on the falling side."""

    target: float
    estimate_mps: float
    ci_lo_mps: float
    ci_hi_mps: float
    # "": inside the tested speeds; "above": >= the fastest tested; "below": under target already at
    # the slowest tested, which is the best point (slower may do better); "never": no tested speed
    # reaches the target and the best point is not the slowest (the window's top is under target);
    # "nolimit": the rate does not fall beyond the best point (fitted slope >= 0); "nofit": one speed.
    censored: str
    empirical_mps: float | None  # from the best point: fastest tested with every point up to it >= target
    n_trials: int
    n_boot: int
    method: str = ("firth-logistic on v0 at and above the best point's speed, parametric bootstrap "
                   "re-choosing the best point, widened to the separation bracket and gap")
    peak_mps: float | None = None  # the tested speed with the highest perch rate (the fastest if tied)
    low_mps: float | None = None  # rising side: fitted speed below the peak where the rate reaches target
    # One-sided 95 % lower bound of the best point's rate: under the target, no tested speed
    # shows the target by itself (9/10 cannot show 90 %), whatever the fit says.
    peak_lower_bound: float | None = None

    def as_dict(self) -> dict[str, Any]:
        # NaN (no fit, no bootstrap) is not JSON: null.
        return {k: (None if isinstance(x, float) and math.isnan(x) else x) for k, x in asdict(self).items()}


# Censoring codes of the batch rules, one per data set (or bootstrap replicate) and target.
INSIDE, ABOVE, BELOW, NEVER, NOLIMIT = 0, 1, 2, 3, 4
_CODE_NAMES = {INSIDE: "", ABOVE: "above", BELOW: "below", NEVER: "never", NOLIMIT: "nolimit"}


@dataclass(frozen=True)
class _Falling:
    """The falling-side fit of B data sets on one design: the arrays _limits reads."""

    speeds: np.ndarray  # (S,) the tested speeds, ascending
    peak_mps: np.ndarray  # (B,) the fastest tested speed with the highest rate
    peak_rate: np.ndarray  # (B,)
    a: np.ndarray  # (B,) logit intercept and slope on the standardised speed
    b: np.ndarray
    mean: np.ndarray  # (B,) the standardisation of the falling-side speeds
    scale: np.ndarray
    all_perched: np.ndarray  # (B,) every trial of the data set perched
    none_perched: np.ndarray
    fall_all_perched: np.ndarray  # (B,) every trial at and above the peak perched


def _falling_fit(x: np.ndarray, k: np.ndarray, m: np.ndarray, tested: np.ndarray) -> _Falling:
    """Peak and falling-side Firth fit of B data sets at once.

    x: (N,) or (B, N) speeds [m/s] of N design entries; k: (B, N) perched counts out of m (N,)
    trials; tested: (N,) the tested (grid) speed of each entry. The peak is chosen per data set,
    so a bootstrap replicate picks its own best speed as the estimate did."""
    k = np.atleast_2d(k).astype(np.float64)
    speeds, gi = np.unique(tested, return_inverse=True)
    onehot = np.zeros((tested.size, speeds.size))
    onehot[np.arange(tested.size), gi] = 1.0
    n_s = m @ onehot
    rates = (k @ onehot) / n_s
    last = speeds.size - 1 - np.argmax(rates[:, ::-1], axis=1)  # the fastest of tied best points
    peak = speeds[last]
    peak_rate = rates[np.arange(rates.shape[0]), last]
    fall = tested[None, :] >= peak[:, None]
    mf = m[None, :] * fall
    xb = np.broadcast_to(np.atleast_2d(np.asarray(x, dtype=np.float64)), k.shape)
    tot = mf.sum(1)
    mean = (mf * xb).sum(1) / tot
    scale = np.sqrt((mf * (xb - mean[:, None]) ** 2).sum(1) / tot)
    scale = np.where(scale > 0.0, scale, 1.0)
    a, b = firth_logistic((xb - mean[:, None]) / scale[:, None], k * fall, mf)
    return _Falling(speeds, peak, peak_rate, a, b, mean, scale,
                    k.sum(1) == m.sum(), k.sum(1) == 0.0, (k * fall).sum(1) == tot)


def _limits(f: _Falling, target: float) -> tuple[np.ndarray, np.ndarray]:
    """(speed (B,), code (B,)) at `target` by the data-first rules, with no clamp: a limit beyond
    the tested speeds is +inf (ABOVE) or -inf (BELOW, NEVER), never the end speed itself, so a
    bootstrap of censored replicates cannot shrink to a zero-width interval.

    Every trial perched: ABOVE. None: BELOW. The best point the fastest tested: ABOVE when it
    holds the target, else NEVER. All perched on the falling side, or a slope >= 0: ABOVE or
    NOLIMIT. The fitted crossing past the fastest: ABOVE; before the peak with the peak under
    target, or before the slowest speed: BELOW (the peak is the slowest) or NEVER (a window's
    top: going slower leaves it)."""
    vmin, vmax = float(f.speeds[0]), float(f.speeds[-1])
    logit_t = math.log(target / (1.0 - target))
    with np.errstate(divide="ignore", invalid="ignore"):
        cross = f.mean + f.scale * (logit_t - f.a) / f.b
    code = np.full(f.a.shape, INSIDE)
    code[cross < f.peak_mps] = np.where(f.peak_mps == vmin, BELOW, NEVER)[cross < f.peak_mps]
    keep = (cross < f.peak_mps) & (f.peak_rate >= target)  # the fit crosses just before a best
    code[keep & (cross >= vmin)] = INSIDE                   # point that holds the target
    code[keep & (cross < vmin)] = np.where(f.peak_mps == vmin, BELOW, NEVER)[keep & (cross < vmin)]
    code[cross >= vmax] = ABOVE
    code[f.b >= 0.0] = NOLIMIT
    code[f.fall_all_perched] = ABOVE
    at_top = f.peak_mps == vmax
    code[at_top] = np.where(f.peak_rate >= target, ABOVE, NEVER)[at_top]
    code[f.all_perched] = ABOVE
    code[f.none_perched] = BELOW
    speed = np.where(code == INSIDE, cross, np.where((code == ABOVE) | (code == NOLIMIT), np.inf, -np.inf))
    return speed, code


def _widen(f: _Falling, x: np.ndarray, k: np.ndarray, m: np.ndarray, tested: np.ndarray,
           lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """lo, hi (B,) widened to what the data alone place the limit in, whatever the bootstrap says:

    - the separation bracket: the falling side goes from all perched at one tested speed to none
      at the next (a mixed point between them locates the limit itself);
    - the actual-speed gap: the falling side's trials separate in actual speed (fastest perched
      below slowest failed): with the sweep's speed scatter a sharp edge mixes outcomes at one
      grid speed, never in actual speed, and the data place a step anywhere in the gap.
    The estimate needs no widening: the union of the percentile and basic intervals holds it
    (an estimate under the lower percentile puts the basic interval's low end under it, and
    symmetrically)."""
    speeds = f.speeds
    onehot = (tested[:, None] == speeds[None, :]).astype(np.float64)
    rates = (k @ onehot) / (m @ onehot)  # (B, S)
    fall_s = speeds[None, :] >= f.peak_mps[:, None]
    full = (rates == 1.0) & fall_s
    empty = (rates == 0.0) & fall_s
    # The first empty point past the peak, and whether the point before it is full.
    first_empty = np.where(empty.any(1), np.argmax(empty, axis=1), -1)
    rows = np.arange(rates.shape[0])
    has = (first_empty > 0) & full[rows, np.maximum(first_empty - 1, 0)]
    lo = np.where(has, np.minimum(lo, speeds[np.maximum(first_empty - 1, 0)]), lo)
    hi = np.where(has, np.maximum(hi, speeds[np.maximum(first_empty, 0)]), hi)
    xb = np.broadcast_to(x, k.shape)
    fall = tested[None, :] >= f.peak_mps[:, None]
    hi_ok = np.where(fall & (k > 0), xb, -np.inf).max(1)
    lo_bad = np.where(fall & (m - k > 0), xb, np.inf).min(1)
    gap = np.isfinite(hi_ok) & np.isfinite(lo_bad) & (hi_ok < lo_bad)
    lo = np.where(gap, np.minimum(lo, hi_ok), lo)
    hi = np.where(gap, np.maximum(hi, lo_bad), hi)
    return lo, hi


def _pool(v: np.ndarray, y: np.ndarray, tested: np.ndarray) -> tuple[np.ndarray, ...]:
    """Trials at one (actual, tested) speed pooled into counts: the fit's cost follows the design."""
    keys, inv = np.unique(np.stack([v, tested]), axis=1, return_inverse=True)
    inv = inv.ravel()
    m = np.bincount(inv, minlength=keys.shape[1]).astype(np.float64)
    k = np.bincount(inv, weights=y, minlength=keys.shape[1])
    return keys[0], k, m, keys[1]


@dataclass(frozen=True)
class Limits:
    """Limits of B data sets at each target: estimate, interval and censoring code, (B,) each."""

    estimate_mps: dict[float, np.ndarray]
    ci_lo_mps: dict[float, np.ndarray]
    ci_hi_mps: dict[float, np.ndarray]
    code: dict[float, np.ndarray]
    fit: _Falling


def batch_limits(x: np.ndarray, k: np.ndarray, m: np.ndarray, tested: np.ndarray,
                 targets: Sequence[float], n_boot: int, seed: int,
                 confidence: float = CONFIDENCE) -> Limits:
    """The limits of B data sets on one design at once (max_perch_speed is B = 1; the coverage
    bench passes a thousand): x (N,) or (B, N) speeds, k (B, N) perched of m (N,) trials, tested
    (N,) grid speeds.

    The interval is a parametric bootstrap: outcomes redrawn at the falling side from the fitted
    probabilities (all-or-nothing points still vary) and below the best point from each point's
    own rate; every replicate picks its own best point and is refitted; a replicate limit beyond
    the tested speeds is +-inf, never clamped to the end speed; percentile ends beyond the tested
    speeds read as those speeds; then _widen."""
    k = np.atleast_2d(np.asarray(k, dtype=np.float64))
    f = _falling_fit(x, k, m, tested)
    vmin, vmax = float(f.speeds[0]), float(f.speeds[-1])
    est, code, lo, hi = {}, {}, {}, {}
    for t in targets:
        est[t], code[t] = _limits(f, t)
        lo[t] = np.full(k.shape[0], math.nan)
        hi[t] = np.full(k.shape[0], math.nan)
    need = np.flatnonzero(np.any([code[t] == INSIDE for t in targets], axis=0)) if n_boot else []
    rng = np.random.default_rng(seed)
    xb = np.broadcast_to(np.atleast_2d(np.asarray(x, dtype=np.float64)), k.shape)
    alpha = 1.0 - confidence
    chunk = max(1, 2_000_000 // max(1, n_boot * k.shape[1]))  # bounds the replicate arrays' memory
    for start in range(0, len(need), chunk):
        rows = need[start:start + chunk]
        z = (xb[rows] - f.mean[rows, None]) / f.scale[rows, None]
        p = _sigmoid(f.a[rows, None] + f.b[rows, None] * z)
        rate = (k[rows] @ (tested[:, None] == f.speeds[None, :])) / (m @ (tested[:, None] == f.speeds[None, :]))
        gi = np.searchsorted(f.speeds, tested)
        p = np.where(tested[None, :] >= f.peak_mps[rows, None], p, rate[:, gi])
        draws = rng.binomial(np.broadcast_to(m.astype(np.int64), p.shape)[:, None, :],
                             p[:, None, :], size=(rows.size, n_boot, m.size))
        xr = np.repeat(xb[rows], n_boot, axis=0)
        fb = _falling_fit(xr, draws.reshape(-1, m.size).astype(np.float64), m, tested)
        for t in targets:
            boots = _limits(fb, t)[0].reshape(rows.size, n_boot)
            q = np.quantile(boots, [alpha / 2, 1 - alpha / 2], axis=1, method="inverted_cdf")
            # The union of the percentile and the basic (2 est - q) intervals: the percentile one
            # runs short where Firth's penalty biases a steep fall (v90 0.44 at 20 trials), the
            # basic one where the replicates are skewed (a shallow fall, 0.91).
            with np.errstate(invalid="ignore"):
                e = est[t][rows]
                q_lo, q_hi = np.fmin(q[0], 2 * e - q[1]), np.fmax(q[1], 2 * e - q[0])
            lo[t][rows], hi[t][rows] = np.clip(q_lo, vmin, vmax), np.clip(q_hi, vmin, vmax)
    for t in targets:
        inside = code[t] == INSIDE
        wl, wh = _widen(f, xb, k, m, tested, lo[t], hi[t])
        lo[t] = np.where(inside & (n_boot > 0), wl, math.nan)
        hi[t] = np.where(inside & (n_boot > 0), wh, math.nan)
    return Limits(est, lo, hi, code, f)


def _rising_limit(v: np.ndarray, k: np.ndarray, m: np.ndarray, tested: np.ndarray, target: float,
                  peak: float) -> float | None:
    """Where the rate climbs to target below the peak (the slow edge of a window), or None when
    the slowest tested speed already holds it or nothing below the peak was tested."""
    keep = tested <= peak
    if np.unique(tested[keep]).size < 2:
        return None
    f = _falling_fit(-v[keep], k[None, keep], m[keep], -tested[keep])  # mirrored, the rising side falls
    speed, code = _limits(f, target)
    return None if int(code[0]) != INSIDE else float(-speed[0])


def max_perch_speed(v0_mps: Sequence[float], perched: Sequence[bool], strata: Sequence[int],
                    target: float = 0.9, n_boot: int = 200, seed: int = 0,
                    confidence: float = CONFIDENCE,
                    point_rates: Sequence[tuple[float, float]] = (),
                    v_nominal_mps: Sequence[float] | None = None) -> MaxSpeed:
    """Maximum perch speed at success probability `target` with a bootstrap interval.

    The multilink plant perches inside a window (it fails slow too), so the maximum speed is
    fitted on the falling side only: the trials at and above the tested speed with the highest
    rate. The interval is a parametric bootstrap in which every replicate re-chooses its best
    point, widened to at least the bracket between the last all-perched and the first
    none-perched tested speed, and to the gap between the fastest perched and the slowest failed
    actual speed when the trials separate there. v0_mps, perched, strata: per trial (strata:
    grid point index, kept for the callers). point_rates: (nominal speed, rate) per point, for
    the empirical cross-check. v_nominal_mps: per trial, the tested (grid) speed; censored limits
    are stated against these, and one distinct value means no fit. Without it the trials' own
    speeds stand in.
    """
    if not 0.0 < target < 1.0:
        raise ValueError(f"target {target} must be in (0, 1)")
    v = np.asarray(v0_mps, dtype=np.float64)
    y = np.asarray(perched, dtype=bool)
    if v.size == 0:
        raise ValueError("no trials")
    if np.asarray(strata).shape != v.shape:
        raise ValueError("strata: one grid point per trial")
    tested = np.asarray(v_nominal_mps if v_nominal_mps is not None else v, dtype=np.float64)
    if tested.shape != v.shape:
        raise ValueError("v_nominal_mps: one tested speed per trial")
    x, k, m, t = _pool(v, y.astype(np.float64), tested)
    f = _falling_fit(x, k[None, :], m, t)
    peak = float(f.peak_mps[0])
    vmin, vmax = float(f.speeds[0]), float(f.speeds[-1])
    empirical = None
    for speed, rate in sorted(point_rates):
        if speed < peak:
            continue
        if rate >= target:
            empirical = float(speed)
        else:
            break
    nan = math.nan
    low = _rising_limit(x, k, m, t, target, peak)
    common = dict(empirical_mps=empirical, n_trials=int(v.size), peak_mps=peak, low_mps=low,
                  peak_lower_bound=lower_bound(int(y[tested == peak].sum()), int((tested == peak).sum())))
    if vmin == vmax and not y.all() and y.any():
        # One speed: the rate there is all the data say; a slope fitted to the scatter would be invented.
        return MaxSpeed(target, nan, nan, nan, "nofit", n_boot=0,
                        method="no fit: a single tested speed (see the point rate)", **common)
    lim = batch_limits(x, k[None, :], m, t, (target,), n_boot, seed, confidence)
    speed, code = float(lim.estimate_mps[target][0]), int(lim.code[target][0])
    code_name = _CODE_NAMES[code]
    if code_name == "above":
        return MaxSpeed(target, vmax, nan, nan, "above", n_boot=0, **common)
    if code_name == "below":
        return MaxSpeed(target, vmin, nan, nan, "below", n_boot=0, **common)
    if code_name:
        return MaxSpeed(target, nan, nan, nan, code_name, n_boot=0, **common)
    return MaxSpeed(target, speed, float(lim.ci_lo_mps[target][0]), float(lim.ci_hi_mps[target][0]), "",
                    n_boot=n_boot, **common)


def lower_bound(k: int, n: int, confidence: float = CONFIDENCE) -> float:
    """One-sided Clopper-Pearson lower confidence bound of a success probability from k of n:
    the rate the data show at `confidence` (29/29 is the least that shows 90 % at 95 %)."""
    if n == 0 or k == 0:
        return 0.0
    return float(beta.ppf(1.0 - confidence, k, n - k + 1))


# ---------------------------------------------------------------- per case


@dataclass(frozen=True)
class CaseEnvelope:
    case: tuple
    points: tuple[PointStats, ...]
    max_speed: Mapping[float, MaxSpeed]

    def as_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {k: v for k, v in zip(CASE_FIELDS, self.case)}
        d["speeds_mps"] = [p.v_nominal_mps for p in self.points]
        d["rates"] = [p.rate for p in self.points]
        d["max_perch_speed"] = {f"p{int(round(100 * t))}": m.as_dict() for t, m in self.max_speed.items()}
        return d


def case_envelopes(rows: Sequence[Mapping[str, Any]], targets: Sequence[float] = (0.9, 0.5),
                   n_boot: int = 200, seed: int = 0) -> list[CaseEnvelope]:
    """The envelope of every case in rows (error trials count as failures)."""
    stats = point_stats(rows)
    by_case: dict[tuple, list[Mapping[str, Any]]] = {}
    for r in rows:
        by_case.setdefault(case_of(r), []).append(r)
    out = []
    for case, crow in by_case.items():
        pts = tuple(sorted((p for p in stats if p.case == case), key=lambda p: p.v_nominal_mps))
        v = [float(r["v0_mps"]) for r in crow]
        y = [r["outcome"] == "perched" for r in crow]
        strata = [int(r["point_index"]) for r in crow]
        nominal = [float(r["v_nominal_mps"]) for r in crow]
        rates = [(p.v_nominal_mps, p.rate) for p in pts]
        ms = {t: max_perch_speed(v, y, strata, target=t, n_boot=n_boot, seed=seed, point_rates=rates,
                                 v_nominal_mps=nominal)
              for t in targets}
        out.append(CaseEnvelope(case, pts, ms))
    return out


def failure_modes(points: Sequence[PointStats]) -> tuple[list[float], dict[str, list[float]]]:
    """(nominal speeds, {outcome: fraction at each speed}) of one case's points."""
    pts = sorted(points, key=lambda p: p.v_nominal_mps)
    names = sorted({o for p in pts for o in p.outcomes})
    return ([p.v_nominal_mps for p in pts],
            {o: [p.outcomes.get(o, 0) / p.n for p in pts] for o in names})


def sweep_summary(run: Any, targets: Sequence[float] = (0.9, 0.5), n_boot: int = 200) -> dict[str, Any]:
    """The JSON summary of a sweep.SweepRun."""
    plan = run.plan
    rows = run.rows
    errors = sum(1 for r in rows if r["outcome"] == "error")
    return {
        "schema": "flipflap.sweep-summary/1",
        "complete": run.complete,
        "error": run.error,
        "notes": list(run.notes),
        "model": plan.model,
        "seed": plan.seed,
        "trials_per_point": plan.trials,
        "grid": plan.grid.describe(),
        "scatter": plan.scatter.describe(),
        "nominal": asdict(run.nominal),
        "points_planned": len(run.points),
        "trials_planned": len(run.points) * plan.trials,
        "trials_done": len(rows),
        "trials_new": run.new_trials,
        "trials_resumed": run.resumed_trials,
        "trials_raised": errors,
        "jobs": run.jobs,
        "elapsed_s": run.elapsed_s,
        "trials_per_s": run.trials_per_s if run.new_trials else None,
        "confidence": CONFIDENCE,
        "points": [p.as_dict() for p in point_stats(rows)],
        "envelope": [c.as_dict() for c in case_envelopes(rows, targets, n_boot, seed=plan.seed)]
        if rows else [],
    }
