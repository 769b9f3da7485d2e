"""A trial's result: outcome, reason, metrics and log, and the JSON form of the config that made it."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import TYPE_CHECKING, Any

from sim_harness.trial.config import TrialConfig

if TYPE_CHECKING:  # pragma: no cover
    from host_tools.logs.flightlog import FlightLog


@dataclass(frozen=True)
class TrialResult:
    """Outcome (one of sim_harness.trial.run.OUTCOMES) with a human reason, metrics (SI, names with units) and the log."""

    outcome: str
    reason: str
    metrics: dict
    log: "FlightLog | None"
    config: TrialConfig

    def summary(self) -> dict[str, Any]:
        """JSON-able summary (what `flipflap sim --json` prints)."""
        return {
            "outcome": self.outcome,
            "reason": self.reason,
            "metrics": {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in self.metrics.items()},
            "config": config_json(self.config),
        }


def config_json(cfg: TrialConfig) -> dict[str, Any]:
    """The config as JSON-able values (the core's params as the dict the trial flew, the impact pitch
    the one it flew; foot_mu inf, no limit, as None, which reads back as the airframe's: no limit for
    every airframe)."""
    out: dict[str, Any] = {}
    for f in fields(cfg):
        v = getattr(cfg, f.name)
        out[f.name] = None if isinstance(v, float) and not math.isfinite(v) else v
    out["core"] = asdict(cfg.approach_core())
    out["impact_pitch_deg"] = cfg.approach_pitch_deg()
    return out
