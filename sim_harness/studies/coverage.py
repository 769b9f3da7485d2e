"""Coverage of the maximum-perch-speed interval on binomial data whose truth is known.

A shape is a true P(perched | actual speed) on the sweep's default ladder (1-4 m/s in 0.5 m/s
steps); a data set draws `n` trials at each speed; an interval "covers" when it holds the true
limit, and a censored result covers only when its bound is on the truth's side (">=4.00" with
the truth above 4). `make bench` prints the table (tests/bench/bench_envelope_coverage.py);
tests assert it against a one-sided binomial bound (tests/sim_harness/studies/test_coverage.py).
The shapes are test designs, not measurements: slopes bracket the sweep's fitted ones (logit
units per m/s: 4 is 90 % to 50 % over 0.55 m/s; 12 and 1.5 are three times steeper and
shallower), the sharp edge is a step carried by the sweep's speed scatter (scatter.py: v0 offset
Normal(0, 0.1 m/s) truncated to +-0.3 m/s), so outcomes mix at a grid speed yet never in actual
speed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sim_harness.studies.envelope import ABOVE, BELOW, CONFIDENCE, INSIDE, batch_limits

LADDER_MPS = np.arange(1.0, 4.01, 0.5)
SCATTER_SD_MPS, SCATTER_CLIP_MPS = 0.1, 0.3  # the sweep's default v0 offset (scatter.py)
N_BOOT = 200  # as the sweep's summary


@dataclass(frozen=True)
class Shape:
    name: str
    v90_mps: float  # the true 90 % speed
    slope_per_mps: float | None  # logit units per m/s; None: a step at v90 (every limit there)
    scatter: bool = False  # actual speeds scattered around the grid as a sweep's are

    def truth_mps(self, target: float) -> float:
        if self.slope_per_mps is None:
            return self.v90_mps
        return self.v90_mps + (math.log(9.0) - math.log(target / (1.0 - target))) / self.slope_per_mps

    def p(self, v_mps: np.ndarray) -> np.ndarray:
        if self.slope_per_mps is None:
            return (v_mps < self.v90_mps).astype(np.float64)
        return 1.0 / (1.0 + np.exp(-(math.log(9.0) - self.slope_per_mps * (v_mps - self.v90_mps))))


SHAPES: tuple[Shape, ...] = (
    Shape("grid-speed truth", 2.5, 4.0),
    Shape("off-grid truth", 2.7, 4.0),
    Shape("steep curve", 2.7, 12.0),
    Shape("shallow curve", 2.0, 1.5),
    Shape("sharp edge, speed scatter", 2.6, None, scatter=True),
)


@dataclass(frozen=True)
class Coverage:
    shape: str
    n: int  # trials per speed
    target: float
    data_sets: int
    covered: int
    censored: int
    median_width_mps: float

    @property
    def rate(self) -> float:
        return self.covered / self.data_sets


def coverage(shape: Shape, n: int, targets: tuple[float, ...] = (0.9, 0.5), data_sets: int = 1000,
             seed: int = 20261224, n_boot: int = N_BOOT, confidence: float = CONFIDENCE
             ) -> dict[float, Coverage]:
    """Coverage of the interval at each target over `data_sets` draws (one seed, reproducible)."""
    rng = np.random.default_rng([seed, n, int(round(shape.v90_mps * 1000))])
    tested = np.repeat(LADDER_MPS, n)
    if shape.scatter:
        off = rng.normal(0.0, SCATTER_SD_MPS, (data_sets, tested.size))
        off = np.clip(off, -SCATTER_CLIP_MPS, SCATTER_CLIP_MPS)
        x = tested[None, :] + off
        k = (rng.random(x.shape) < shape.p(x)).astype(np.float64)
        m = np.ones(tested.size)
    else:  # pooled per speed: the same fit, a seventh of the work at 20 trials
        x = LADDER_MPS
        tested = LADDER_MPS
        m = np.full(LADDER_MPS.size, float(n))
        k = rng.binomial(n, shape.p(LADDER_MPS), (data_sets, LADDER_MPS.size)).astype(np.float64)
    lim = batch_limits(x, k, m, tested, targets, n_boot, seed, confidence)
    out = {}
    for t in targets:
        truth = shape.truth_mps(t)
        code = lim.code[t]
        lo, hi = lim.ci_lo_mps[t], lim.ci_hi_mps[t]
        vmax, vmin = float(LADDER_MPS[-1]), float(LADDER_MPS[0])
        hit = np.where(code == INSIDE, (lo <= truth) & (truth <= hi),
                       np.where(code == ABOVE, truth >= vmax, (code == BELOW) & (truth < vmin)))
        widths = (hi - lo)[code == INSIDE]
        out[t] = Coverage(shape.name, n, t, data_sets, int(hit.sum()), int((code != INSIDE).sum()),
                          float(np.median(widths)) if widths.size else math.nan)
    return out


def table_line(c90: Coverage, c50: Coverage) -> str:
    """One row of the coverage table as docs/statistics.md quotes it."""
    def cell(c: Coverage) -> str:
        return f"{c.rate:.3f} ({c.median_width_mps:.2f})"
    return f"| {c90.shape} | {c90.n} | {cell(c90)} | {cell(c50)} |"


def lowest_passing(data_sets: int, floor: float, alpha: float = 0.01) -> int:
    """The fewest covered data sets that reject "coverage <= floor" in a one-sided exact binomial
    test at level alpha: P(X >= k | floor) <= alpha."""
    from scipy.stats import binom

    return int(binom.isf(alpha, data_sets, floor)) + 1
