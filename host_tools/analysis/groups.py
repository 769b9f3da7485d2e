"""Trials grouped by what they tried: strategy, speed and wall, so a flip is never pooled with a
flip-and-flap. A simulated trial says all three in its metadata; a flight says none of them."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Iterable, Mapping

from host_tools.analysis.metrics import find_meta
from host_tools.analysis.stats import wilson_interval


@dataclass(frozen=True, order=True)
class Group:
    strategy: str  # "" when the log does not say
    v0_mps: float  # nan when the log does not say
    wall_deg: float  # nan when the log does not say

    def label(self, with_speed: bool = True) -> str:
        if not self.strategy and math.isnan(self.v0_mps):
            return "flights (strategy, speed and wall not logged)"
        parts = [self.strategy or "strategy not logged"]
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
