"""Trials grouped by what they tried: strategy, speed and wall, so a flip is never pooled with a
flip-and-flap. A simulated trial says all three in its metadata; a flight says none of them, but its
motors show the strategy (the rear pair ramps up after the impact only in a flap)."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, Iterable, Mapping

from host_tools.analysis.metrics import find_meta
from host_tools.analysis.segment import FLAP, Segmentation, Sig, segment
from host_tools.analysis.stats import wilson_interval
from host_tools.logs.flightlog import FlightLog


@dataclass(frozen=True, order=True)
class Group:
    strategy: str  # "" when the log does not say
    v0_mps: float  # nan when the log does not say
    wall_deg: float  # nan when the log does not say
    strategy_from_motors: bool = False  # the strategy is inferred_strategy's, not the log's metadata

    def label(self, with_speed: bool = True) -> str:
        if not self.strategy and math.isnan(self.v0_mps):
            return "flights (strategy, speed and wall not logged)"
        parts = [(f"{self.strategy} (from the motors)" if self.strategy_from_motors else self.strategy)
                 or "strategy not logged"]
        if with_speed:
            parts.append("speed not logged" if math.isnan(self.v0_mps) else f"{self.v0_mps:g} m/s")
        parts.append("wall not logged" if math.isnan(self.wall_deg) else f"wall {self.wall_deg:g} deg")
        return ", ".join(parts)

    def to_json(self) -> dict[str, Any]:
        return {"strategy": self.strategy or None, "v0_mps": None if math.isnan(self.v0_mps) else self.v0_mps,
                "wall_deg": None if math.isnan(self.wall_deg) else self.wall_deg}


def _num(x: Any) -> float:
    try:
        return float(x)
    except (TypeError, ValueError):
        return math.nan


def group_of(meta: Mapping[str, Any], with_speed: bool = True) -> Group:
    strategy = find_meta(meta, "strategy")
    return Group(strategy if isinstance(strategy, str) else "",
                 _num(find_meta(meta, "v0_mps")) if with_speed else math.nan, _num(find_meta(meta, "wall_alpha_deg")))


def inferred_strategy(log: FlightLog, seg: Segmentation) -> tuple[str | None, str]:
    """(strategy, how it was seen) from the motors: flip-and-flap when the rear pair came back on after
    the impact (the segmentation's flap), flip when it stayed off; None when they were not logged."""
    if not all(log.has(m) for m in Sig.REAR_MOTORS):
        return None, f"needs {' and '.join(Sig.REAR_MOTORS)}"
    if seg.first(FLAP) is not None:
        return "flip-and-flap", "the rear pair ramped up after the impact"
    return "flip", "the rear pair stayed off"


def group_of_log(log: FlightLog, seg: Segmentation | None = None, with_speed: bool = True) -> Group:
    """group_of the log's metadata; a flight's strategy, which it does not state, from its motors."""
    g = group_of(log.meta, with_speed)
    if g.strategy:
        return g
    strategy, _ = inferred_strategy(log, seg if seg is not None else segment(log))
    return replace(g, strategy=strategy, strategy_from_motors=True) if strategy else g


@dataclass(frozen=True)
class GroupRate:
    group: Group
    perched: int
    n: int

    @property
    def ci95(self) -> tuple[float, float]:
        return wilson_interval(self.perched, self.n)


def perch_rates(items: Iterable[tuple[Group, bool]]) -> list[GroupRate]:
    """(group, perched) pairs -> one rate per group, in group order (NaN speeds last)."""
    counts: dict[Group, list[int]] = {}
    for g, ok in items:
        c = counts.setdefault(g, [0, 0])
        c[0] += int(ok)
        c[1] += 1
    key = lambda g: (g.strategy, math.isnan(g.v0_mps), g.v0_mps, math.isnan(g.wall_deg), g.wall_deg)  # noqa: E731
    return [GroupRate(g, *counts[g]) for g in sorted(counts, key=key)]
