"""Golden vectors for `make target-test`: core inputs, run through the cffi build, packed for the target.

A vector is one configuration (SI params through the adapter, or a raw fixed-point ffConfig_t for
the core's own checks) and a sequence of 100 Hz samples (SI floats through the adapter, or raw
ffInput_t words). `expected_words` runs it through the host build of the very same C sources and
records every output field; the bare-metal image (firmware_app/target/) replays the inputs on the
emulated STM32F405 and compares bit for bit. The file layout is firmware_app/target/ff_target_golden.h.

    python -m sim_harness.target.golden build/target/golden.bin
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Callable, Iterable

import numpy as np

from host_tools.names import SENSORS
from sim_harness.core import _ffcore
from sim_harness.sensors.imu import lpf2p_reference

MAGIC = 0x56474646  # "FFGV"
VERSION = 2
VECTOR_MAGIC = 0x54434556  # "VECT"
NAME_LEN = 48
FIELD_NAME_LEN = 32
CONFIG_FROM_PARAMS = 0
CONFIG_RAW = 1
TICK_SI = 0x1
TICK_RESET = 0x2
TICK_WATCH = 0x4  # a 1 kHz sample for ffCoreWatch: its answer in output word 0, the rest zero
SI_WORDS = 8
INPUT_WORDS = 12
OUTPUT_WORDS = 17
TICK_WORDS = 1 + SI_WORDS + 3 + INPUT_WORDS + OUTPUT_WORDS

# ffParams_t members in declaration order (the target unpacks them in this order).
PARAM_FIELDS: tuple[str, ...] = (
    "strategy",
    "approachPitch_deg",
    "approachThrust_N",
    "approachDuration_s",
    "impactAcc_g",
    "armDelay_s",
    "kp",
    "kd",
    "pdFullScale_N",
    "flapThrustMax",
    "thetaRef_deg",
    "legAngle_deg",
    "perchRate_dps",
    "perchBand_deg",
    "perchHold_s",
    "flipTimeout_s",
    "flapTimeout_s",
    "stuckTime_s",
    "clipTime_s",
    "flapArmRate_dps",
    "sensor",
)
PARAM_WORDS = len(PARAM_FIELDS)
INT_PARAMS: frozenset[str] = frozenset({"strategy", "sensor"})  # uint8 fields: packed as integers
INPUT_FIELDS: tuple[str, ...] = (
    "accQ16[0]", "accQ16[1]", "accQ16[2]", "gyroQ16[0]", "gyroQ16[1]", "gyroQ16[2]",
    "rollQ16", "pitchQ16", "tick", "cmd", "valid", "dtUs",
)
OUTPUT_FIELDS: tuple[str, ...] = (
    "phase", "mode", "abortReason", "setpointPitchQ16", "setpointThrust",
    "motorRatio[0]", "motorRatio[1]", "motorRatio[2]", "motorRatio[3]", "flapThrust",
    "impactTick", "detectQ16", "thetaQ16", "thetaRateQ16", "pitchQ16", "pTermQ16", "dTermQ16",
)

Q16 = _ffcore.lib.FF_Q16_ONE
INT32_MIN = -(2**31)
INT32_MAX = 2**31 - 1
CMD_NONE, CMD_START, CMD_STOP = _ffcore.lib.FF_CMD_NONE, _ffcore.lib.FF_CMD_START, _ffcore.lib.FF_CMD_STOP
TICK_HZ = _ffcore.lib.FF_TICK_HZ


@dataclass(frozen=True)
class Vector:
    """One golden vector: a configuration and its samples (arrays of equal length n).

    flags: uint32 (TICK_SI, TICK_RESET); si: float32 (n, 8) acc xyz [g], gyro xyz [deg/s],
    roll, pitch [deg]; tick, cmd: uint32; raw: uint32 (n, 11) ffInput_t words for non-SI ticks.
    """

    name: str
    flags: np.ndarray
    si: np.ndarray
    tick: np.ndarray
    cmd: np.ndarray
    raw: np.ndarray
    params: tuple[float, ...] | None = None  # PARAM_FIELDS values: CONFIG_FROM_PARAMS
    config: dict[str, int] | None = None  # ffConfig_t fields: CONFIG_RAW

    @property
    def ticks(self) -> int:
        return len(self.tick)


def _lib() -> tuple[Any, Any]:
    return _ffcore.ffi, _ffcore.lib


def default_params(strategy: int = 1) -> tuple[float, ...]:
    """ffAdapterParamsDefault from the C source, with the strategy replaced."""
    ffi, lib = _lib()
    p = ffi.new("ffParams_t *")
    lib.ffAdapterParamsDefault(p)
    values = [float(getattr(p, name)) for name in PARAM_FIELDS]
    values[0] = float(strategy)
    return tuple(values)


def _with_param(params: tuple[float, ...], name: str, value: float) -> tuple[float, ...]:
    out = list(params)
    out[PARAM_FIELDS.index(name)] = value
    return tuple(out)


def _param(params: tuple[float, ...], name: str) -> float:
    return params[PARAM_FIELDS.index(name)]


def _f32_bits(x: float) -> int:
    return int(np.array([x], dtype=np.float32).view(np.uint32)[0])


# --------------------------------------------------------------------------------------------
# building sample sequences


def si_samples(
    name: str,
    acc_g: np.ndarray,
    gyro_dps: np.ndarray,
    roll_deg: np.ndarray,
    pitch_deg: np.ndarray,
    cmd: np.ndarray,
    tick: np.ndarray | None = None,
    params: tuple[float, ...] | None = None,
    reset: np.ndarray | None = None,
) -> Vector:
    """A vector of SI samples (converted on each side by ffAdapterSampleFromSi)."""
    n = len(cmd)
    si = np.empty((n, SI_WORDS), dtype=np.float32)
    si[:, 0:3] = acc_g
    si[:, 3:6] = gyro_dps
    si[:, 6] = roll_deg
    si[:, 7] = pitch_deg
    flags = np.full(n, TICK_SI, dtype=np.uint32)
    if reset is not None:
        flags[np.asarray(reset, dtype=bool)] |= TICK_RESET
    ticks = np.arange(1, n + 1, dtype=np.uint64) if tick is None else np.asarray(tick, dtype=np.uint64)
    return Vector(
        name=name,
        flags=flags,
        si=si,
        tick=(ticks & 0xFFFFFFFF).astype(np.uint32),
        cmd=np.asarray(cmd, dtype=np.uint32),
        raw=np.zeros((n, INPUT_WORDS), dtype=np.uint32),
        params=params if params is not None else default_params(),
    )


def raw_samples(
    name: str,
    raw: np.ndarray,
    tick: np.ndarray,
    cmd: np.ndarray,
    params: tuple[float, ...] | None = None,
    reset: np.ndarray | None = None,
    dt_us: np.ndarray | None = None,
) -> Vector:
    """A vector of raw ffInput_t samples: raw is int64 (n, 9) acc, gyro, roll, pitch [Q16], valid;
    dt_us the elapsed time of each step (None: 0, the nominal tick)."""
    n = len(tick)
    words = np.zeros((n, INPUT_WORDS), dtype=np.uint32)
    words[:, 0:8] = (np.asarray(raw[:, 0:8], dtype=np.int64) & 0xFFFFFFFF).astype(np.uint32)
    words[:, 8] = (np.asarray(tick, dtype=np.uint64) & 0xFFFFFFFF).astype(np.uint32)
    words[:, 9] = np.asarray(cmd, dtype=np.uint32) & 0xFF
    words[:, 10] = np.asarray(raw[:, 8] != 0, dtype=np.uint32)
    if dt_us is not None:
        words[:, 11] = (np.asarray(dt_us, dtype=np.uint64) & 0xFFFFFFFF).astype(np.uint32)
    flags = np.zeros(n, dtype=np.uint32)
    if reset is not None:
        flags[np.asarray(reset, dtype=bool)] |= TICK_RESET
    return Vector(
        name=name,
        flags=flags,
        si=np.zeros((n, SI_WORDS), dtype=np.float32),
        tick=words[:, 8].copy(),
        cmd=words[:, 9].copy(),
        raw=words,
        params=params if params is not None else default_params(),
    )


@dataclass(frozen=True)
class Maneuver:
    """A scripted perching run in the core's conventions (see ff_core.h)."""

    strategy: int = 1
    hover_s: float = 0.3
    approach_s: float = 0.8
    impact_g: float = 6.0  # peak deceleration along body -x before the 30 Hz low-pass [g]
    flip_deg: float = 35.0  # theta decrease during the flip-up
    flip_s: float = 0.15
    settle_tau_s: float = 0.12
    after_s: float = 1.5
    oscillate: bool = False  # never settles: the downswing rings (flap timeout)
    no_downswing: bool = False  # rate never turns positive (flip timeout)
    noise_g: float = 0.004
    noise_dps: float = 0.3
    seed: int = 0


def scripted(m: Maneuver, params: tuple[float, ...], name: str) -> Vector:
    """Hover, start, approach, filtered impact pulse, flip, downswing to thetaRef, settle."""
    rng = np.random.default_rng(m.seed)
    leg_deg = params[PARAM_FIELDS.index("legAngle_deg")]
    theta_ref_deg = params[PARAM_FIELDS.index("thetaRef_deg")]
    approach_pitch_deg = -params[PARAM_FIELDS.index("approachPitch_deg")]
    n_hover = int(m.hover_s * TICK_HZ)
    n_app = int(m.approach_s * TICK_HZ)
    n_after = int(m.after_s * TICK_HZ)
    n = n_hover + n_app + n_after
    t_s = np.arange(n) / TICK_HZ

    # Pitch (legacy frame, nose up > 0): level, then a smooth tilt to the approach pitch.
    pitch = np.zeros(n)
    ramp = np.clip((t_s - m.hover_s) / 0.25, 0.0, 1.0)
    pitch[: n_hover + n_app] = (approach_pitch_deg * (0.5 - 0.5 * np.cos(np.pi * ramp)))[: n_hover + n_app]
    # After the impact: theta = 90 + pitch - leg, theta falls by flip_deg (flip-up) then swings to
    # thetaRef (downswing: d(theta)/dt > 0) and settles.
    i0 = n_hover + n_app
    theta0 = 90.0 + pitch[i0 - 1] - leg_deg
    ta = t_s[i0:] - t_s[i0]
    flip = np.clip(ta / m.flip_s, 0.0, 1.0)
    theta_min = theta0 - m.flip_deg
    theta = theta0 - m.flip_deg * (0.5 - 0.5 * np.cos(np.pi * flip))
    down = np.maximum(ta - m.flip_s, 0.0)
    if m.no_downswing:
        theta = np.where(ta > m.flip_s, theta_min - 5.0 * down, theta)
    elif m.oscillate:
        theta = np.where(ta > m.flip_s, theta_ref_deg + (theta_min - theta_ref_deg) * np.cos(9.0 * down), theta)
    else:
        tau = m.settle_tau_s
        settle = theta_ref_deg + (theta_min - theta_ref_deg) * (1.0 + down / tau) * np.exp(-down / tau)
        theta = np.where(ta > m.flip_s, settle, theta)
    pitch_true = pitch.copy()
    pitch_true[i0:] = theta + leg_deg - 90.0
    # d(pitch)/dt = -gyro.y (gyro.y > 0 is nose-down)
    gyro_y = -np.gradient(pitch_true, 1.0 / TICK_HZ)
    # The estimator's Euler pitch folds at +-90 deg.
    folded = np.where(pitch_true > 90.0, 180.0 - pitch_true, pitch_true)
    folded = np.where(folded < -90.0, -180.0 - folded, folded)

    # Specific force: 1 g along body z in hover, forward acceleration in the approach, the impact
    # pulse along -x through the 30 Hz low-pass (at 1 kHz, sampled every 10th), rotation after.
    acc = np.zeros((n, 3))
    acc[:, 2] = 1.0
    acc[n_hover:i0, 0] = 0.3
    fine = np.zeros(n * 10)
    k0 = i0 * 10 - 4
    fine[k0 : k0 + 8] = -m.impact_g
    acc[:, 0] += lpf2p_reference(fine, 1000.0, 30.0)[::10]
    acc[i0 + 2 :, 0] += 0.5 * np.sin(np.radians(pitch_true[i0 + 2 :]))
    acc += rng.normal(0.0, m.noise_g, acc.shape)
    gyro = np.zeros((n, 3))
    gyro[:, 1] = gyro_y
    gyro += rng.normal(0.0, m.noise_dps, gyro.shape)
    roll = rng.normal(0.0, 0.2, n)
    cmd = np.zeros(n, dtype=np.uint32)
    cmd[n_hover] = CMD_START
    return si_samples(name, acc, gyro, roll, folded, cmd, params=_with_param(params, "strategy", m.strategy))


def scripted_vectors() -> list[Vector]:
    """Both strategies through every ending the script can reach, plus fault injections."""
    out: list[Vector] = []
    for strategy, sname in ((1, "ff"), (0, "flip")):
        p = default_params(strategy)
        out.append(scripted(Maneuver(strategy=strategy, seed=1), p, f"script-{sname}-perch"))
        out.append(scripted(Maneuver(strategy=strategy, seed=2, impact_g=4.0, flip_deg=60.0), p, f"script-{sname}-big-flip"))
        # the timeouts come from the params, so the runs outlast them by 0.3 s
        flip_after_s = _param(p, "flipTimeout_s") + 0.3
        out.append(scripted(Maneuver(strategy=strategy, seed=3, no_downswing=True, after_s=flip_after_s), p, f"script-{sname}-flip-timeout"))
        approach_s = _param(p, "approachDuration_s") + 0.3
        out.append(scripted(Maneuver(strategy=strategy, seed=4, impact_g=0.5, approach_s=approach_s, after_s=0.1), p, f"script-{sname}-approach-timeout"))
    p = default_params(1)
    flap_after_s = Maneuver().flip_s + _param(p, "flapTimeout_s") + 0.3
    out.append(scripted(Maneuver(seed=5, oscillate=True, after_s=flap_after_s), p, "script-ff-flap-timeout"))
    # Fault injections on a perching run.
    base = scripted(Maneuver(seed=6), p, "script-ff-base")
    mid = 0.3 + 0.8 + 0.3
    i = int(mid * TICK_HZ)
    out.append(_modify(base, "script-ff-stop", lambda v: v.cmd.__setitem__(i, CMD_STOP)))
    out.append(_modify(base, "script-ff-stuck", lambda v: v.si.__setitem__(slice(i, i + 30), v.si[i])))
    out.append(_modify(base, "script-ff-clipped", lambda v: v.si.__setitem__((slice(i, i + 30), 0), 16.0)))
    out.append(_modify(base, "script-ff-gyro-beyond-clip", lambda v: v.si.__setitem__((slice(i, i + 30), 4), 3000.0)))
    out.append(_modify(base, "script-ff-tick-jump", lambda v: v.tick.__setitem__(slice(i, None), v.tick[i:] + 1)))
    out.append(_modify(base, "script-ff-tick-repeat", lambda v: v.tick.__setitem__(slice(i, None), v.tick[i:] - 1)))
    out.append(_modify(base, "script-ff-nan", lambda v: v.si.__setitem__((i, 3), np.nan)))
    out.append(_modify(base, "script-ff-inf-pitch", lambda v: v.si.__setitem__((i, 7), np.inf)))
    wrap = np.arange(len(base.tick), dtype=np.uint64) + np.uint64(2**32 - 150)
    out.append(replace(base, name="script-ff-tick-wrap", tick=(wrap & 0xFFFFFFFF).astype(np.uint32)))
    restart = np.zeros(len(base.tick), dtype=bool)
    restart[i + 50] = True
    cmd = base.cmd.copy()
    cmd[i + 60] = CMD_START
    flags = base.flags.copy()
    flags[restart] |= TICK_RESET
    out.append(replace(base, name="script-ff-reset-restart", flags=flags, cmd=cmd))
    return out


def _modify(base: Vector, name: str, edit: Callable[[Vector], Any]) -> Vector:
    v = replace(base, name=name, si=base.si.copy(), tick=base.tick.copy(), cmd=base.cmd.copy())
    edit(v)
    return v


# --------------------------------------------------------------------------------------------
# random inputs


def _edge_q16(limit_units: int) -> list[int]:
    lim = limit_units * Q16
    return [0, 1, -1, lim - 1, lim, lim + 1, -lim + 1, -lim, -lim - 1, INT32_MIN, INT32_MAX, INT32_MIN + 1]


def random_raw_vector(seed: int, n: int, name: str, extreme: float) -> Vector:
    """Raw ffInput_t: plausible flight around hover with, per field and tick, probability
    `extreme` of an edge value (clip limits +-1, INT32 extremes) or a uniform int32; random
    commands (including values no enum names), tick repeats, jumps and wrap, resets."""
    rng = np.random.default_rng(seed)
    raw = np.zeros((n, 9), dtype=np.int64)
    raw[:, 0:3] = rng.normal([0.0, 0.0, 1.0], 0.3, (n, 3)) * Q16
    raw[:, 3:6] = rng.normal(0.0, 200.0, (n, 3)) * Q16
    raw[:, 6:8] = rng.normal(0.0, 40.0, (n, 2)) * Q16
    # bursts shaped like impacts, so the detector fires now and then
    for k in rng.integers(0, n, n // 60):
        raw[k : k + 3, 0] -= int(rng.uniform(1.0, 12.0) * Q16)
    edges = [_edge_q16(16)] * 3 + [_edge_q16(2000)] * 3 + [_edge_q16(180)] * 2
    for j in range(8):
        pick = rng.random(n) < extreme
        choice = rng.random(n)
        edge_vals = np.array(edges[j], dtype=np.int64)[rng.integers(0, len(edges[j]), n)]
        uniform = rng.integers(INT32_MIN, INT32_MAX, n, endpoint=True)
        raw[:, j] = np.where(pick & (choice < 0.7), edge_vals, raw[:, j])
        raw[:, j] = np.where(pick & (choice >= 0.7), uniform, raw[:, j])
    # stuck stretches: repeat a whole sample
    for k in rng.integers(1, n, n // 150):
        raw[k : k + int(rng.integers(5, 40))] = raw[k - 1]
    raw[:, 0:8] = np.clip(raw[:, 0:8], INT32_MIN, INT32_MAX)
    raw[:, 8] = rng.random(n) > extreme * 0.3
    step = np.ones(n, dtype=np.int64)
    r = rng.random(n)
    step[r < extreme * 0.2] = 0
    step[(r >= extreme * 0.2) & (r < extreme * 0.35)] = 2
    step[(r >= extreme * 0.35) & (r < extreme * 0.4)] = int(rng.integers(3, 2**31))
    tick = (int(rng.integers(0, 2**32)) + np.cumsum(step)) & 0xFFFFFFFF
    cmd = np.where(rng.random(n) < 0.03, CMD_START, CMD_NONE)
    cmd = np.where(rng.random(n) < 0.004, CMD_STOP, cmd)
    cmd = np.where(rng.random(n) < extreme * 0.05, rng.integers(3, 256, n), cmd)
    reset = rng.random(n) < 0.01
    strategy = seed % 2
    params = default_params(strategy)
    # short holds and long timeouts so perches and timeouts both happen in random data
    params = _with_param(params, "armDelay_s", 0.05)
    params = _with_param(params, "perchBand_deg", 90.0)
    params = _with_param(params, "perchRate_dps", 200.0)
    params = _with_param(params, "perchHold_s", 0.02)
    # elapsed time per step: the IMU-paced tick (9.5-10.5 ms), now and then 0 (nominal), tiny or huge
    dt_us = rng.integers(9_500, 10_527, n).astype(np.int64)
    odd = rng.random(n)
    dt_us[odd < extreme * 0.1] = 0
    dt_us[(odd >= extreme * 0.1) & (odd < extreme * 0.2)] = rng.integers(1, 2_000)
    dt_us[(odd >= extreme * 0.2) & (odd < extreme * 0.3)] = rng.integers(50_001, 2**32)
    return raw_samples(name, raw, tick, cmd, params=params, reset=reset, dt_us=dt_us)


def _special_floats(rng: np.random.Generator, n: int, scale: float, limit: float) -> np.ndarray:
    pool = np.array(
        [np.nan, np.inf, -np.inf, 0.0, -0.0, 1e-45, -1e-45, 1.1754942e-38, limit, -limit,
         np.nextafter(np.float32(limit), np.float32(np.inf)), 3.4e38, -3.4e38, 3.4028235e38,
         32768.0, -32768.0, 32767.99998, 0.5 / Q16, 1.5 / Q16, -0.5 / Q16, -2.5 / Q16],
        dtype=np.float32,
    )
    x = rng.normal(0.0, scale, n).astype(np.float32)
    pick = rng.random(n) < 0.08
    x[pick] = pool[rng.integers(0, len(pool), int(pick.sum()))]
    ties = rng.random(n) < 0.05
    # exact half-LSB ties of Q16.16: k + 0.5 LSB (rounding direction matters)
    x[ties] = ((rng.integers(-2**20, 2**20, int(ties.sum())) + 0.5) / Q16).astype(np.float32)
    return x


def random_si_vector(seed: int, n: int, name: str) -> Vector:
    """SI floats through the adapter: NaN, infinities, denormals, -0, huge, exact Q16 ties."""
    rng = np.random.default_rng(seed)
    acc = np.stack([_special_floats(rng, n, 3.0, 16.0) for _ in range(3)], axis=1)
    acc[:, 2] += np.float32(1.0)
    gyro = np.stack([_special_floats(rng, n, 300.0, 2000.0) for _ in range(3)], axis=1)
    roll = _special_floats(rng, n, 60.0, 180.0)
    pitch = _special_floats(rng, n, 60.0, 180.0)
    cmd = np.where(rng.random(n) < 0.05, CMD_START, CMD_NONE)
    reset = rng.random(n) < 0.02
    return si_samples(name, acc, gyro, roll, pitch, cmd, params=default_params(seed % 2), reset=reset)


def random_vectors() -> list[Vector]:
    return [
        random_raw_vector(11, 1500, "random-raw-flight-ff", 0.01),
        random_raw_vector(12, 1500, "random-raw-flight-flip", 0.01),
        random_raw_vector(13, 1500, "random-raw-extreme-ff", 0.2),
        random_raw_vector(14, 1000, "random-raw-extreme-flip", 0.5),
        random_si_vector(21, 1500, "random-si-specials-ff"),
        random_si_vector(22, 1000, "random-si-specials-flip"),
    ]


# --------------------------------------------------------------------------------------------
# configurations: every adapter and core error path


def _short_run(params: tuple[float, ...] | None, name: str, config: dict[str, int] | None = None) -> Vector:
    n = 6
    acc = np.tile([0.01, 0.0, 1.0], (n, 1))
    acc[:, 0] += np.arange(n) * 0.001  # never stuck
    gyro = np.zeros((n, 3))
    cmd = np.zeros(n, dtype=np.uint32)
    cmd[1] = CMD_START
    v = si_samples(name, acc, gyro, np.zeros(n), np.zeros(n), cmd, params=params or default_params())
    return replace(v, params=params, config=config)


def _float_cases(name: str) -> list[float]:
    cases = [math.nan, math.inf, -math.inf, -3.4e38, 3.4e38, -1.0, 0.0, 1e-30, -1e-30, 1.0, 1e9]
    specific = {
        "approachPitch_deg": [60.0, 60.00001, -0.00001, 59.99999],
        "approachThrust_N": [0.6387, 0.63871, 0.0, 0.002, 0.0022, 0.0023, 0.447, 0.476, -0.0001],
        "approachDuration_s": [0.005, 0.004999, 60.0, 60.005, 60.00501, 0.015, 0.025],
        "impactAcc_g": [0.5, 0.49999, 16.0, 16.00001],
        "armDelay_s": [3.995, 3.994, 4.0, 0.0],
        "kp": [100.0, 100.00001, 1.0 / Q16, 0.4 / Q16],
        "kd": [100.0, 100.00002, -0.4 / Q16],
        "pdFullScale_N": [0.01, 0.0099, 100.0, 100.0001, 0.009994],
        "flapThrustMax": [1.0, 1.0000001, 0.5, 0.99999994, 1.5 / 65535.0],
        "thetaRef_deg": [90.0, 89.99999, 270.0, 270.00003],
        "legAngle_deg": [90.0, -90.0, 90.00001, -90.00001],
        "perchRate_dps": [1.0 / Q16, 0.4 / Q16, 4.3e-4, 0.99999, 200.0, 200.0001],
        "perchBand_deg": [0.4 / Q16, 4.3e-4, 0.5, 0.49999, 90.0, 90.00001],
        "perchHold_s": [0.005, 0.0049, 60.0, 60.006],
        "flipTimeout_s": [0.005, 60.0, 60.006],
        "flapTimeout_s": [0.005, 60.0, 60.006],
        "stuckTime_s": [0.005, 0.0049, 60.0],
        "clipTime_s": [0.005, 0.0049, 60.0],
        "flapArmRate_dps": [5.0, 4.99999, 500.0, 500.0001, 20.0],
    }
    return cases + specific.get(name, [])


def flap_thrust_tie_cases(count: int = 8) -> list[float]:
    """flapThrustMax values whose x * 65535 lies next to a rounding tie k + 0.5 (the float32
    nearest and its two neighbours): where a fused multiply-add (vfma, allowed by -std=gnu11)
    could round differently from the separate multiply and add."""
    ks = np.linspace(1, 65535, count).astype(np.int64)
    near = ((ks - 0.5) / 65535.0).astype(np.float32)
    out: list[float] = []
    for x in near:
        for y in (np.nextafter(x, np.float32(-1.0)), x, np.nextafter(x, np.float32(2.0))):
            if 0.0 <= y <= 1.0:
                out.append(float(y))
    return out


def config_vectors() -> list[Vector]:
    out: list[Vector] = []
    for strategy in (0, 1):
        out.append(_short_run(default_params(strategy), f"config-default-s{strategy}"))
    base = default_params(1)
    for value in (2.0, 255.0):
        out.append(_short_run(_with_param(base, "strategy", value), f"config-strategy-{int(value)}"))
    for value in (1.0, 2.0, 255.0):  # the BMI088, then unknown sensors
        out.append(_short_run(_with_param(base, "sensor", value), f"config-sensor-{int(value)}"))
    for name in PARAM_FIELDS:
        if name in INT_PARAMS:
            continue
        for k, value in enumerate(_float_cases(name)):
            out.append(_short_run(_with_param(base, name, value), f"param-{name}-{k}"))
    for k, value in enumerate(flap_thrust_tie_cases()):
        out.append(_short_run(_with_param(base, "flapThrustMax", value), f"param-flapThrustMax-tie-{k}"))
    for k, hold in enumerate((0.015, 0.025, 0.035, 0.045, 1.005, 2.675)):
        # x * 100 is inexact: rounding of seconds to ticks
        out.append(_short_run(_with_param(base, "perchHold_s", hold), f"param-perchHold-round-{k}"))

    ffi, lib = _lib()
    default = default_config()
    for fname, ftype in ffi.typeof("ffConfig_t").fields:
        size = ffi.sizeof(ftype.type)
        signed = ftype.type.cname.startswith("int")
        bits = 8 * size
        lo = -(2 ** (bits - 1)) if signed else 0
        hi = 2 ** (bits - 1) - 1 if signed else 2**bits - 1
        d = default[fname]
        for k, value in enumerate(sorted({lo, hi, 0, 1, lo + 1, hi - 1, d - 1, d + 1, -1 if signed else hi})):
            if lo <= value <= hi:
                out.append(_short_run(None, f"raw-{fname}-{k}", config={**default, fname: value}))
    return out


def default_config() -> dict[str, int]:
    """The default params' ffConfig_t, field by field."""
    ffi, lib = _lib()
    p = _params_cdata(default_params(1))
    c = ffi.new("ffConfig_t *")
    rc = lib.ffAdapterConfigFromParams(p, c)
    if rc != 0:
        raise RuntimeError(f"default params refused by the adapter: {rc}")
    return {name: int(getattr(c, name)) for name, _ in ffi.typeof("ffConfig_t").fields}


def _params_cdata(params: tuple[float, ...]) -> Any:
    ffi, _ = _lib()
    p = ffi.new("ffParams_t *")
    for name, value in zip(PARAM_FIELDS, params):
        setattr(p, name, int(value) & 0xFF if name in INT_PARAMS else float(np.float32(value)))
    return p


# --------------------------------------------------------------------------------------------
# simulated trials


def trial_vectors() -> list[Vector]:
    """Core inputs recorded by simulated perching trials (sim_harness.trial.run), replayed through the
    adapter. Empty while the closed loop is not importable."""
    try:  # the closed loop is the simulation's part, not the core's: without it, no trial vectors
        from sim_harness.trial.run import TrialConfig, run_trial
    except ImportError:
        return []
    configs = [
        ("trial-ff-2mps", TrialConfig(strategy="flip-and-flap", v0_mps=2.0, seed=1)),
        ("trial-flip-2mps", TrialConfig(strategy="flip", v0_mps=2.0, seed=2)),
        ("trial-ff-1mps-over30", TrialConfig(strategy="flip-and-flap", v0_mps=1.0, wall_alpha_deg=-30.0, seed=3)),
        ("trial-ff-3mps", TrialConfig(strategy="flip-and-flap", v0_mps=3.0, seed=4)),
    ]
    out: list[Vector] = []
    for name, cfg in configs:
        result = run_trial(cfg, record=True)
        if result.log is not None:
            out.append(_vector_from_log(name, result.log, cfg))
    return out


def _vector_from_log(name: str, log: Any, cfg: Any) -> Vector:
    """The 100 Hz core inputs of a trial: at each core tick (the times of flipflap.phase, or
    every 10 ms), the latest IMU and estimator sample, as the firmware hands them over."""
    if log.has("flipflap.phase"):
        t_s, _ = log.signal("flipflap.phase")
    else:
        ts, _ = log.signal("acc.x")
        t_s = np.arange(ts[0], ts[-1] + 1e-9, 1.0 / TICK_HZ)
    cols = []
    for sig in ("acc.x", "acc.y", "acc.z", "gyro.x", "gyro.y", "gyro.z", "stateEstimate.roll", "stateEstimate.pitch"):
        ts, v = log.signal(sig)
        idx = np.clip(np.searchsorted(ts, t_s + 1e-9, side="right") - 1, 0, len(ts) - 1)
        cols.append(v[idx])
    data = np.stack(cols, axis=1)
    n = len(t_s)
    cmd = np.zeros(n, dtype=np.uint32)
    cmd[_start_index(log, t_s)] = CMD_START
    strategy = 1 if cfg.strategy == "flip-and-flap" else 0
    core = cfg.approach_core()
    choice = {"strategy": float(strategy), "sensor": float(SENSORS.index(core.sensor))}
    params = tuple(choice[f] if f in choice else float(getattr(core, f)) for f in PARAM_FIELDS)
    return si_samples(name, data[:, 0:3], data[:, 3:6], data[:, 6], data[:, 7], cmd, params=params)


def _start_index(log: Any, t_s: np.ndarray) -> int:
    for ev in getattr(log, "events", ()):
        if ev.name in ("start", "cmd_start", "approach"):
            return int(np.clip(np.searchsorted(t_s, ev.t_s), 0, len(t_s) - 1))
    return 0


# --------------------------------------------------------------------------------------------
# expected outputs and the file


def watched_vectors() -> list[Vector]:
    """The firmware's 1 kHz path: every sample through ffCoreWatch, every 10th (with its tick and
    the START on the first) through ffCoreStep too, on wall contacts through the IMU model (both
    sensors), a saturated sample between steps, and noise that crosses the threshold now and then."""
    from sim_harness.sensors.aggressive import FINE_HZ
    from sim_harness.sensors.contact import wall_contact
    from sim_harness.sensors.imu import IMUS, firmware_samples

    def watched(name: str, acc: np.ndarray, sensor: int, impact_acc_g: float | None = None) -> Vector:
        n = len(acc) - len(acc) % 10
        rng = np.random.default_rng(len(name))
        per = np.arange(n)
        step = per % 10 == 9
        # each sample twice where a step happens: the watch sees it first, as in the controller hook
        order = np.repeat(per, np.where(step, 2, 1))
        is_step = np.zeros(len(order), dtype=bool)
        is_step[np.flatnonzero(np.diff(order) == 0) + 1] = True
        tick = (order // 10 + 1).astype(np.uint32)
        cmd = np.zeros(len(order), dtype=np.uint32)
        cmd[np.flatnonzero(is_step)[0]] = CMD_START
        gyro = rng.normal(0.0, 0.05, (n, 3))
        params = _with_param(default_params(1), "sensor", float(sensor))
        if impact_acc_g is not None:
            params = _with_param(params, "impactAcc_g", impact_acc_g)
        v = si_samples(name, acc[order], gyro[order], np.zeros(len(order)), np.full(len(order), -30.0), cmd,
                       tick=tick, params=params)
        v.flags[~is_step] |= TICK_WATCH
        return v

    out: list[Vector] = []
    for sensor, sname in ((0, "mpu9250"), (1, "bmi088")):
        for v0, dur, off in ((0.5, 0.02, 9.5), (4.0, 0.003, 3.0)):
            true, _ = wall_contact(v0, dur, off, 45.0, n_ms=1100)
            acc, _ = firmware_samples(true, np.zeros_like(true), FINE_HZ, IMUS[sname], np.random.default_rng(sensor))
            out.append(watched(f"watch-{sname}-{v0:g}mps-{dur * 1e3:g}ms", acc, sensor))
    rng = np.random.default_rng(5)
    acc = np.tile([-0.05, 0.0, 1.15], (600, 1)) + rng.normal(0.0, 0.01, (600, 3))
    acc[333] = (0.0, 0.0, 15.9995)  # saturated between two steps: only the watch sees it
    out.append(watched("watch-clip-between-steps", acc, 0, impact_acc_g=16.0))
    acc = np.tile([-0.05, 0.0, 1.15], (3000, 1)) + rng.normal(0.0, 0.3, (3000, 3))
    out.append(watched("watch-noise-cut", acc, 0, impact_acc_g=1.0))
    return out


def all_vectors() -> list[Vector]:
    return config_vectors() + scripted_vectors() + random_vectors() + trial_vectors() + watched_vectors()


def expected_words(v: Vector) -> tuple[np.ndarray, np.ndarray]:
    """Run v through the cffi build: (vector header words, ticks (n, TICK_WORDS) uint32)."""
    ffi, lib = _lib()
    config = ffi.new("ffConfig_t *")
    core = ffi.new("ffCore_t *")
    adapter_rc = 0
    if v.config is None:
        params = v.params if v.params is not None else default_params()
        adapter_rc = lib.ffAdapterConfigFromParams(_params_cdata(params), config)
        source = CONFIG_FROM_PARAMS
    else:
        params = default_params()
        for fname, value in v.config.items():
            setattr(config, fname, value)
        source = CONFIG_RAW
    init_rc = lib.ffCoreInit(core, config)
    config_bytes = _config_field_bytes(config)
    config_bytes += b"\0" * (-len(config_bytes) % 4)

    header = [VECTOR_MAGIC]
    header += list(np.frombuffer(_name_bytes(v.name, NAME_LEN), dtype="<u4"))
    header.append(source)
    header += [int(x) & 0xFF if name in INT_PARAMS else _f32_bits(x) for name, x in zip(PARAM_FIELDS, params)]
    header.append(adapter_rc & 0xFFFFFFFF)
    header += list(np.frombuffer(config_bytes, dtype="<u4"))
    header.append(init_rc & 0xFFFFFFFF)
    header.append(v.ticks)

    n = v.ticks
    words = np.zeros((n, TICK_WORDS), dtype=np.uint32)
    words[:, 0] = v.flags
    words[:, 1 : 1 + SI_WORDS] = v.si.view(np.uint32)
    words[:, 1 + SI_WORDS] = v.tick
    words[:, 2 + SI_WORDS] = v.cmd
    acc = ffi.new("float[3]")
    gyro = ffi.new("float[3]")
    inp = ffi.new("ffInput_t *")
    out = ffi.new("ffOutput_t *")
    in0 = 4 + SI_WORDS
    out0 = in0 + INPUT_WORDS
    for i in range(n):
        if v.flags[i] & TICK_RESET:
            lib.ffCoreReset(core)
        if v.flags[i] & TICK_SI:
            si = v.si[i]
            ffi.memmove(acc, si[0:3].tobytes(), 12)
            ffi.memmove(gyro, si[3:6].tobytes(), 12)
            ok = lib.ffAdapterSampleFromSi(acc, gyro, float(si[6]), float(si[7]), int(v.tick[i]), int(v.cmd[i]), inp)
            words[i, 3 + SI_WORDS] = 1 if ok else 0
            words[i, in0 : in0 + INPUT_WORDS] = _input_words(inp)
        else:
            _input_from_words(inp, v.raw[i])
            words[i, in0 : in0 + INPUT_WORDS] = v.raw[i]
        if v.flags[i] & TICK_WATCH:
            words[i, out0 : out0 + OUTPUT_WORDS] = 0
            words[i, out0] = 1 if lib.ffCoreWatch(core, inp) else 0
            continue
        lib.ffCoreStep(core, inp, out)
        words[i, out0 : out0 + OUTPUT_WORDS] = _output_words(out)
    return np.array(header, dtype=np.uint32), words


def _config_field_bytes(config: Any) -> bytes:
    """ffConfig_t's bytes with the padding between fields zeroed: the adapter fills the struct by
    assignment, which copies whatever its padding held on the stack, so the raw bytes would change
    from run to run (the target compares field by field)."""
    ffi, _ = _lib()
    raw = bytearray(ffi.buffer(config))
    keep = bytearray(len(raw))
    for _, f in ffi.typeof("ffConfig_t").fields:
        n = ffi.sizeof(f.type)
        keep[f.offset : f.offset + n] = raw[f.offset : f.offset + n]
    return bytes(keep)


def _name_bytes(name: str, size: int) -> bytes:
    raw = name.encode("ascii")[:size]
    return raw + b"\0" * (size - len(raw))


def _input_words(inp: Any) -> list[int]:
    vals = [inp.accQ16[0], inp.accQ16[1], inp.accQ16[2], inp.gyroQ16[0], inp.gyroQ16[1], inp.gyroQ16[2],
            inp.rollQ16, inp.pitchQ16, inp.tick, inp.cmd, 1 if inp.valid else 0, inp.dtUs]
    return [int(x) & 0xFFFFFFFF for x in vals]


def _input_from_words(inp: Any, w: np.ndarray) -> None:
    s = w.astype(np.uint32).view(np.int32)
    for j in range(3):
        inp.accQ16[j] = int(s[j])
        inp.gyroQ16[j] = int(s[3 + j])
    inp.rollQ16 = int(s[6])
    inp.pitchQ16 = int(s[7])
    inp.tick = int(w[8])
    inp.cmd = int(w[9]) & 0xFF
    inp.valid = bool(w[10])
    inp.dtUs = int(w[11])


def _output_words(out: Any) -> list[int]:
    vals = [out.phase, out.mode, out.abortReason, out.setpointPitchQ16, out.setpointThrust,
            out.motorRatio[0], out.motorRatio[1], out.motorRatio[2], out.motorRatio[3], out.flapThrust,
            out.impactTick, out.detectQ16, out.thetaQ16, out.thetaRateQ16, out.pitchQ16, out.pTermQ16,
            out.dTermQ16]
    return [int(x) & 0xFFFFFFFF for x in vals]


def file_header() -> np.ndarray:
    ffi, _ = _lib()
    fields = ffi.typeof("ffConfig_t").fields
    words = [MAGIC, VERSION, 0, ffi.sizeof("ffConfig_t"), len(fields)]
    for fname, f in fields:
        words += list(np.frombuffer(_name_bytes(fname, FIELD_NAME_LEN), dtype="<u4"))
        words += [f.offset, ffi.sizeof(f.type)]
    return np.array(words, dtype=np.uint32)


def write_golden(path: Path, vectors: Iterable[Vector]) -> dict[str, int]:
    """Write the golden file; returns {"vectors": .., "ticks": ..}."""
    header = file_header()
    parts: list[bytes] = []
    nvec = 0
    nticks = 0
    for v in vectors:
        head, ticks = expected_words(v)
        parts.append(head.astype("<u4").tobytes())
        parts.append(ticks.astype("<u4").tobytes())
        nvec += 1
        nticks += v.ticks
    header[2] = nvec
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    with open(tmp, "wb") as fh:
        fh.write(header.astype("<u4").tobytes())
        for part in parts:
            fh.write(part)
    tmp.replace(path)
    return {"vectors": nvec, "ticks": nticks}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="write the golden vectors of make target-test")
    ap.add_argument("out", type=Path, help="golden file to write (e.g. build/target/golden.bin)")
    args = ap.parse_args(argv)
    counts = write_golden(args.out, all_vectors())
    print(f"golden: {counts['ticks']} ticks in {counts['vectors']} vectors -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
