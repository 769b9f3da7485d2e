"""Shared helpers for the host_tools tests: the real uSD fixtures and small synthetic logs."""

from __future__ import annotations

import math
import os
from pathlib import Path

import pytest

PROJECT_ROOT = Path(__file__).resolve().parents[2]
#: The real uSD logs (not part of the repository): the folder named by FLIPFLAP_FIXTURES, else the
#: first that exists of ../shared/usdlog-fixtures beside the project root and fixtures/usdlog inside
#: it (where `make fixtures` downloads them, tests/support/fetch_fixtures.py; git ignores it).
FIXTURES_ENV = "FLIPFLAP_FIXTURES"
DOWNLOAD_DIR = PROJECT_ROOT / "fixtures" / "usdlog"
_SHARED = PROJECT_ROOT / ".." / "shared" / "usdlog-fixtures"
FIXTURES = Path(os.environ.get(FIXTURES_ENV) or (_SHARED if _SHARED.is_dir() else DOWNLOAD_DIR))
#: One line for a test that needs a real log and does not find it.
HOW_TO_GET = f"run `make fixtures` to download the real logs, or set {FIXTURES_ENV} to their folder"
#: The real 500 Hz flight (Bitcraze's tools/param_est/data_1901.csv, not part of the repository): the
#: file named by FLIPFLAP_FLIGHT_CSV, else ../shared/flight-csv/data_1901.csv beside the project root
#: when it exists, else data_1901.csv in the fixtures folder (where `make fixtures` puts it).
FLIGHT_CSV_ENV = "FLIPFLAP_FLIGHT_CSV"
_SHARED_CSV = PROJECT_ROOT / ".." / "shared" / "flight-csv" / "data_1901.csv"
FLIGHT_CSV = Path(os.environ.get(FLIGHT_CSV_ENV) or (_SHARED_CSV if _SHARED_CSV.is_file() else FIXTURES / "data_1901.csv"))

# Every descriptor type, an id > 255 and fixedFrequency (0xFFFF).
ALL_TYPES = (
    (0xFFFF, "fixedFrequency", (("stateEstimate.pitch", "f"), ("motor.m2", "H"), ("pm.vbat", "e"))),
    (3, "estAcceleration", (("acc.x", "f"), ("acc.y", "f"), ("acc.z", "f"))),
    (300, "mixed", (("u8", "B"), ("i8", "b"), ("u16", "H"), ("i16", "h"), ("u32", "I"), ("i32", "i"),
                    ("f32", "f"), ("f16", "e"))),
    (7, "flipflapPhase", (("phase", "B"),)),
    (9, "empty", ()),
)


def all_type_records(version: int = 2, n: int = 40) -> list[tuple[int, int, tuple]]:
    """Interleaved records of every ALL_TYPES type; timestamps in the version's unit."""
    unit = 1000 if version == 2 else 1  # 1 ms
    recs: list[tuple[int, int, tuple]] = []
    for i in range(n):
        t = (1000 + i) * unit
        recs.append((0xFFFF, t, (0.5 * i, 1000 + i, 3.75)))
        recs.append((3, t + 1, (0.0, -0.25 * i, 1.0)))
        if i % 4 == 0:
            recs.append((300, t + 2, (255, -128, 65535, -32768, 2**32 - 1, -(2**31), 1.5, -2.0)))
        if i % 10 == 0:
            recs.append((7, t + 3, (i // 10 + 1,)))
        if i % 13 == 0:
            recs.append((9, t + 4, ()))
    return recs


def flight_csv() -> Path:
    if not FLIGHT_CSV.is_file():
        pytest.skip(f"real flight CSV {FLIGHT_CSV} not found: run `make fixtures`, or set {FLIGHT_CSV_ENV} to the file")
    return FLIGHT_CSV


def fixture(name: str) -> Path:
    path = FIXTURES / name
    if not path.is_file():
        pytest.skip(f"real uSD log {path} not found: {HOW_TO_GET}")
    return path


# -- a synthetic perching trial ---------------------------------------------------
_A = math.radians(30.0)
SYNTHETIC_V0_MPS = 9.80665 * (0.35 * math.tan(_A) + 0.1 / _A * -math.log(math.cos(_A)))

def synthetic_trial(outcome: str = "perched", with_app: bool = True, rate_hz: float = 1000.0,
                    v0_in_meta: bool = False, flip_sign: float = 1.0):
    """A kinematically consistent trial: hover, approach at -30 deg, 8 g impact, flip to 130 deg,
    flap down to 90 deg, then hanging still ("perched") or in free fall ("detached").
    flip_sign = -1 mirrors everything after the impact about -30 deg (a nose-down flip).

    Approach (from t = 0.4 s): a 0.1 s tilt ramp to -30 deg, then 0.35 s at -30 deg, thrust
    along body z holding the height (acc.z = 1/cos pitch), so the horizontal acceleration is
    g tan(-pitch): v0 = SYNTHETIC_V0_MPS at the impact (t = 0.85 s).
    """
    import numpy as np

    from host_tools import names
    from host_tools.logs.flightlog import FlightLog

    dt = 1.0 / rate_hz
    t = np.arange(0.0, 2.6, dt)
    t_tilt, t_imp, t_flip, t_flap, t_rest = 0.5, 0.85, 0.87, 1.12, 1.72
    pitch = np.zeros_like(t)
    pitch[t >= t_tilt] = -30.0
    ramp = (t >= t_tilt - 0.1) & (t < t_tilt)
    pitch[ramp] = -30.0 * (t[ramp] - (t_tilt - 0.1)) / 0.1
    f = (t >= t_flip) & (t < t_flap)
    pitch[f] = -30.0 + 160.0 * 0.5 * (1 - np.cos(np.pi * (t[f] - t_flip) / (t_flap - t_flip)))
    g = (t >= t_flap) & (t < t_rest)
    pitch[g] = 130.0 - 40.0 * 0.5 * (1 - np.cos(np.pi * (t[g] - t_flap) / (t_rest - t_flap)))
    pitch[t >= t_rest] = 90.0
    pitch = np.where(t >= t_flip, -30.0 + flip_sign * (pitch + 30.0), pitch)
    acc = np.zeros((3, t.size))
    acc[2] = 1.0
    app = (t >= t_tilt - 0.1) & (t < t_imp)
    acc[2, app] = 1.0 / np.cos(np.radians(pitch[app]))  # thrust holds the height: a_fwd = g tan(-pitch)
    hit = (t >= t_imp) & (t < t_flip)
    acc[0, hit] = -8.0
    acc[2, hit] = 1.0
    after = t >= t_flip
    acc[0, after] = np.sin(np.radians(pitch[after]))
    acc[2, after] = np.cos(np.radians(pitch[after]))
    gyro = np.zeros((3, t.size))
    gyro[1] = -np.gradient(pitch, t)
    gyro[1, hit] = 0.0
    flap_thrust = np.where((t >= t_flap) & (t < t_rest), 0.4, 0.0)
    if outcome == "detached":
        fall = t >= 1.4
        acc[:, fall] = 0.02
        gyro[:, fall] = 5.0
        flap_thrust[fall] = 0.0
    blocks = {
        "imu": {"t_s": t, **{f"acc.{a}": acc[i] for i, a in enumerate("xyz")},
                **{f"gyro.{a}": gyro[i] for i, a in enumerate("xyz")},
                "stateEstimate.pitch": np.clip(pitch, -90, 90)},
    }
    if with_app:
        ta = t[::10]
        pa = np.interp(ta, t, pitch)
        ph = np.full(ta.size, names.PHASE_ID["idle"])
        ph[ta >= t_tilt - 0.1] = names.PHASE_ID["approach"]
        ph[ta >= t_imp] = names.PHASE_ID["impact"]
        ph[ta >= t_flip] = names.PHASE_ID["flip"]
        ph[ta >= t_flap] = names.PHASE_ID["flap"]
        if outcome == "perched":
            ph[ta >= t_rest + 0.3] = names.PHASE_ID["perched"]
            abort = np.zeros(ta.size)
        else:
            ph[ta >= 1.45] = names.PHASE_ID["abort"]
            abort = np.where(ta >= 1.45, names.ABORT_REASONS.index("flap_timeout"), 0)
        blocks["app"] = {"t_s": ta, "flipflap.phase": ph, "flipflap.abort": abort, "flipflap.pitch": pa,
                         "flipflap.flapThrust": flap_thrust[::10], "flipflap.theta": 180.0 - pa}
    meta = {"v0_mps": 2.0} if v0_in_meta else {}
    return FlightLog.from_blocks(blocks, meta, source="sim")
