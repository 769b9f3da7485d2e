"""The trial table: trials.csv appended and flushed row by row, read back for resume, and Parquet."""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path
from typing import Any, Iterable, Mapping

from host_tools.errors import UsageError
from sim_harness.studies.specs import TrialOutcome, TrialSpec

METRIC_COLUMNS: tuple[str, ...] = (
    "peak_magnet_demand_N",
    "peak_pitch_rate_dps",
    "time_to_perch_s",
    "thrust_on_s",
    "electrical_energy_J",
    "detach_t_s",
)
SCHEMA = "flipflap.sweep/1"

POINT_COLUMNS: tuple[str, ...] = (
    "point_index", "trial_index", "model", "strategy", "wall_alpha_deg", "v_nominal_mps",
    "kp", "kd", "leg_stiffness_scale", "impact_acc_g",
)
SPEC_COLUMNS: tuple[str, ...] = (
    "seed", "v0_mps", "impact_pitch_deg", "adhesion_N", "motor_tau_up_s", "motor_tau_down_s", "thrust_scale",
    "imu_noise_scale", "imu_bias_scale",
)
COLUMNS: tuple[str, ...] = POINT_COLUMNS + SPEC_COLUMNS + ("outcome", "reason") + METRIC_COLUMNS
_INT_COLUMNS = {"point_index", "trial_index", "seed"}
_STR_COLUMNS = {"model", "strategy", "outcome", "reason"}


def _fmt(x: Any) -> str:
    if x is None:
        return ""
    if isinstance(x, float):
        return "" if math.isnan(x) else repr(x)
    return str(x)


def trial_row(spec: TrialSpec, out: TrialOutcome) -> dict[str, Any]:
    p = spec.point
    row: dict[str, Any] = {
        "point_index": p.index, "trial_index": spec.trial_index, "model": p.model,
        "strategy": p.strategy, "wall_alpha_deg": p.wall_alpha_deg,
        "v_nominal_mps": p.v_nominal_mps, "kp": p.kp, "kd": p.kd,
        "leg_stiffness_scale": p.leg_stiffness_scale, "impact_acc_g": p.impact_acc_g,
        "seed": spec.seed, "v0_mps": spec.v0_mps, "impact_pitch_deg": spec.impact_pitch_deg,
        "adhesion_N": spec.adhesion_N, "motor_tau_up_s": spec.motor_tau_up_s,
        "motor_tau_down_s": spec.motor_tau_down_s,
        "thrust_scale": spec.thrust_scale, "imu_noise_scale": spec.imu_noise_scale,
        "imu_bias_scale": spec.imu_bias_scale, "outcome": out.outcome,
        "reason": out.reason.replace("\n", " "),
    }
    for m in METRIC_COLUMNS:
        v = out.metrics.get(m)
        row[m] = float(v) if v is not None else math.nan
    return row


def _parse(name: str, text: str) -> Any:
    if name in _STR_COLUMNS:
        return text
    if text == "":
        return None if name == "impact_acc_g" else math.nan
    return int(text) if name in _INT_COLUMNS else float(text)


def read_trials(path: Path) -> list[dict[str, Any]]:
    """Rows of a trials.csv. A torn last line (a killed writer) is cut off the file."""
    if not path.exists():
        return []
    raw = path.read_bytes()
    good_end = raw.rfind(b"\n") + 1
    if good_end < len(raw):
        with open(path, "r+b") as fh:
            fh.truncate(good_end)
        raw = raw[:good_end]
    reader = csv.reader(io.StringIO(raw.decode("utf-8")))
    header = next(reader, None)
    if header is None:
        return []
    if tuple(header) != COLUMNS:
        raise UsageError(f"{path}: line 1: not a flipflap sweep table (columns differ from {SCHEMA})")
    rows = []
    for lineno, rec in enumerate(reader, start=2):
        if len(rec) != len(COLUMNS):
            raise UsageError(f"{path}: line {lineno}: {len(rec)} fields, expected {len(COLUMNS)}")
        try:
            rows.append({k: _parse(k, v) for k, v in zip(COLUMNS, rec)})
        except ValueError as exc:
            raise UsageError(f"{path}: line {lineno}: {exc}") from exc
    return rows


class TrialTable:
    """Append-only trials.csv: every row is written and flushed when its trial finishes."""

    def __init__(self, path: Path) -> None:
        self.path = path
        new = not path.exists() or path.stat().st_size == 0
        self._fh = open(path, "a", newline="", encoding="utf-8")
        self._w = csv.writer(self._fh)
        if new:
            self._w.writerow(COLUMNS)
            self._fh.flush()

    def append(self, row: Mapping[str, Any]) -> None:
        self._w.writerow([_fmt(row[c]) for c in COLUMNS])
        self._fh.flush()

    def close(self) -> None:
        self._fh.close()


def resumable(csv_path: Path, plan_path: Path, fingerprint: Mapping[str, Any], what: str) -> bool:
    """Whether csv_path holds trials to resume; UsageError (one line) when they belong to another
    study: the plan saved beside them missing, unreadable, or differing from `fingerprint` in a key.
    `what` names the study ("sweep", "tune") in the message."""
    if not (csv_path.exists() and csv_path.stat().st_size > 0):
        return False
    try:
        old = json.loads(plan_path.read_text())
    except (OSError, ValueError) as exc:
        raise UsageError(f"{plan_path}: the {what}'s plan beside {csv_path.name} is missing or unreadable "
                         f"({exc}); use another --out") from None
    if not isinstance(old, dict):
        raise UsageError(f"{plan_path}: the {what}'s plan is not a JSON object; use another --out")
    for key in fingerprint:
        if old.get(key) != fingerprint[key]:
            raise UsageError(f"{csv_path.parent}: holds a different {what} ({key} differs); "
                             f"use another --out to start a new one")
    return True


def write_parquet(rows: Iterable[Mapping[str, Any]], path: Path) -> bool:
    """trials.parquet beside the CSV when pyarrow is importable; False when not."""
    try:  # pyarrow is optional: without it the CSV is the table
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return False
    rows = sorted(rows, key=lambda r: (r["point_index"], r["trial_index"]))
    table = pa.table({c: [r[c] for r in rows] for c in COLUMNS})
    pq.write_table(table, path)
    return True
