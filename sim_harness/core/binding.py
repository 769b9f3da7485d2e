"""The flipflap C core from Python, in SI units.

    from sim_harness.core.binding import Core, CoreParams
    core = Core(CoreParams(strategy="flip"))
    out = core.step(acc_g=(0, 0, 1), gyro_dps=(0, 0, 0), roll_deg=0, pitch_deg=0, tick=1, cmd="start")
    out.phase, out.motor, out.theta_rad

The same compiled sources as the firmware (sim_harness.core.build); every sample
goes through the firmware's adapter (ffAdapterSampleFromSi), so the
simulation quantizes exactly as the vehicle does. `Core.run(samples)` steps a
whole numpy structured array (SAMPLE_DTYPE) in one C call. The raw cffi
objects are `sim_harness.core.binding.ffi` / `.lib` (also `sim_harness.core._ffcore`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Sequence

import numpy as np

from host_tools.errors import UsageError
from host_tools.names import ABORT_REASONS, PHASES, SENSORS, STRATEGIES
from sim_harness.core._ffcore import ffi, lib

__all__ = [
    "Core", "CoreOutput", "CoreParams", "SAMPLE_DTYPE", "INPUT_DTYPE", "OUTPUT_DTYPE", "MODES", "CMDS",
    "TICK_HZ", "config_from_params", "ffi", "lib", "make_samples", "param_ranges", "to_si",
]

Q16 = float(lib.FF_Q16_ONE)
MODES: tuple[str, ...] = ("off", "attitude", "motors")  # ffMode_t order
CMDS: dict[str, int] = {"none": lib.FF_CMD_NONE, "start": lib.FF_CMD_START, "stop": lib.FF_CMD_STOP}
TICK_HZ: int = lib.FF_TICK_HZ


_CHOICES: dict[str, tuple[str, ...]] = {"strategy": STRATEGIES, "sensor": SENSORS}  # the uint8 fields


def _c_defaults(sensor: str = SENSORS[0]) -> dict[str, float | str]:
    p = ffi.new("ffParams_t *")
    lib.ffAdapterParamsDefault(p)
    lib.ffAdapterParamsSetSensor(p, SENSORS.index(sensor))
    out: dict[str, float | str] = {}
    for name, _ in ffi.typeof("ffParams_t").fields:
        v = getattr(p, name)
        # float32 -> the decimal it was written as (0.1f -> 0.1).
        out[name] = _CHOICES[name][v] if name in _CHOICES else float(f"{v:.7g}")
    return out


_D = _c_defaults()


@dataclass(frozen=True)
class CoreParams:
    """ffParams_t in SI units; defaults are the C ffAdapterParamsDefault."""

    strategy: str = str(_D["strategy"])  # "flip" | "flip-and-flap"
    approachPitch_deg: float = float(_D["approachPitch_deg"])  # nose-down pitch flown into the wall
    approachThrust_N: float = float(_D["approachThrust_N"])  # total rotor thrust, raw PWM via Foerster's map
    approachDuration_s: float = float(_D["approachDuration_s"])  # longest approach
    impactAcc_g: float = float(_D["impactAcc_g"])  # impact detector threshold
    armDelay_s: float = float(_D["armDelay_s"])  # below approachDuration_s; no longer disarms the detector
    kp: float = float(_D["kp"])  # PD proportional gain [N/rad]
    kd: float = float(_D["kd"])  # PD derivative gain [N s/rad]
    pdFullScale_N: float = float(_D["pdFullScale_N"])  # PD output mapped to full flap thrust
    flapThrustMax: float = float(_D["flapThrustMax"])  # rear motor ratio at full PD output
    thetaRef_deg: float = float(_D["thetaRef_deg"])  # perch reference (paper angle)
    legAngle_deg: float = float(_D["legAngle_deg"])  # leg line vs body -x
    perchRate_dps: float = float(_D["perchRate_dps"])  # settled rate bound
    perchBand_deg: float = float(_D["perchBand_deg"])  # settled angle band
    perchHold_s: float = float(_D["perchHold_s"])  # settled this long -> perched
    flipTimeout_s: float = float(_D["flipTimeout_s"])  # longest flip phase
    flapTimeout_s: float = float(_D["flapTimeout_s"])  # longest flap phase
    stuckTime_s: float = float(_D["stuckTime_s"])  # unchanged IMU this long -> fault
    clipTime_s: float = float(_D["clipTime_s"])  # IMU at its clip limit this long -> fault
    flapArmRate_dps: float = float(_D["flapArmRate_dps"])  # flip-up rate that arms the flap
    sensor: str = str(_D["sensor"])  # "mpu9250" (CF2.0) | "bmi088" (CF2.1): clip limits (ffAdapterConfigFromParams)

    @classmethod
    def for_sensor(cls, sensor: str, **overrides: float | str) -> "CoreParams":
        """The defaults for that IMU (ffAdapterParamsSetSensor: its clip limits and detector default)."""
        if sensor not in SENSORS:
            raise UsageError(f"core param sensor = {sensor!r} unknown: allowed {', '.join(SENSORS)}")
        d = _c_defaults(sensor)
        return cls(**{**{f.name: d[f.name] for f in fields(cls)}, **overrides})


def param_ranges(params: CoreParams | None = None) -> dict[str, tuple[float, float, str]]:
    """Allowed (min, max, unit) of every numeric param, from the C limits."""
    t_max = lib.FF_CFG_TICKS_MAX / TICK_HZ
    tick = 1.0 / TICK_HZ
    dur = (params.approachDuration_s if params is not None else t_max)
    return {
        "approachPitch_deg": (0.0, lib.FF_CFG_APPROACH_PITCH_MAX_Q16 / Q16, "deg"),
        "approachThrust_N": (0.0, round(float(lib.FF_ADAPTER_THRUST_MAX_N), 4), "N"),
        "approachDuration_s": (tick, t_max, "s"),
        "impactAcc_g": (lib.FF_CFG_IMPACT_ACC_MIN_Q16 / Q16, lib.FF_CFG_IMPACT_ACC_MAX_Q16 / Q16, "g"),
        "armDelay_s": (0.0, max(0.0, round(dur - tick, 6)), "s (below approachDuration_s)"),
        "kp": (0.0, lib.FF_CFG_GAIN_MAX_Q16 / Q16, "N/rad"),
        "kd": (0.0, lib.FF_CFG_GAIN_MAX_Q16 / Q16, "N s/rad"),
        "pdFullScale_N": (round(lib.FF_CFG_PD_FULL_SCALE_MIN_Q16 / Q16, 4),
                          lib.FF_CFG_PD_FULL_SCALE_MAX_Q16 / Q16, "N"),
        "flapThrustMax": (0.0, 1.0, ""),
        "thetaRef_deg": (lib.FF_CFG_THETA_REF_MIN_Q16 / Q16, lib.FF_CFG_THETA_REF_MAX_Q16 / Q16, "deg"),
        "legAngle_deg": (-lib.FF_CFG_LEG_ANGLE_MAX_Q16 / Q16, lib.FF_CFG_LEG_ANGLE_MAX_Q16 / Q16, "deg"),
        "perchRate_dps": (lib.FF_CFG_PERCH_RATE_MIN_Q16 / Q16, lib.FF_CFG_PERCH_RATE_MAX_Q16 / Q16, "deg/s"),
        "perchBand_deg": (lib.FF_CFG_PERCH_BAND_MIN_Q16 / Q16, lib.FF_CFG_PERCH_BAND_MAX_Q16 / Q16, "deg"),
        "perchHold_s": (tick, t_max, "s"),
        "flipTimeout_s": (tick, t_max, "s"),
        "flapTimeout_s": (tick, t_max, "s"),
        "stuckTime_s": (tick, t_max, "s"),
        "clipTime_s": (tick, t_max, "s"),
        "flapArmRate_dps": (lib.FF_CFG_FLAP_ARM_RATE_MIN_Q16 / Q16, lib.FF_CFG_FLAP_ARM_RATE_MAX_Q16 / Q16, "deg/s"),
    }


def _c_params(params: CoreParams):  # -> cdata ffParams_t *
    p = ffi.new("ffParams_t *")
    for name, allowed in _CHOICES.items():
        value = getattr(params, name)
        if value not in allowed:
            raise UsageError(f"core param {name} = {value!r} unknown: allowed {', '.join(allowed)}")
        setattr(p, name, allowed.index(value))
    for f in fields(params):
        if f.name in _CHOICES:
            continue
        value = getattr(params, f.name)
        try:
            value = float(value)
        except (TypeError, ValueError):
            raise UsageError(f"core param {f.name} = {value!r} is not a number") from None
        setattr(p, f.name, value)
    return p


def config_from_params(params: CoreParams):  # -> cdata ffConfig_t *
    """The fixed-point config, through the C adapter; UsageError naming a bad field."""
    p = _c_params(params)
    cfg = ffi.new("ffConfig_t *")
    err = lib.ffAdapterConfigFromParams(p, cfg)
    if err != lib.FF_OK:
        name = ffi.string(lib.ffErrorName(err)).decode()
        value = getattr(params, name, None)
        if isinstance(value, float) and not math.isfinite(value):
            raise UsageError(f"core param {name} = {value} is not a finite number")
        lo, hi, unit = param_ranges(params).get(name, (float("nan"), float("nan"), ""))
        raise UsageError(f"core param {name} = {value!r} out of range: allowed {lo:g} .. {hi:g} {unit}".rstrip())
    return cfg


@dataclass(frozen=True)
class CoreOutput:
    """One tick of the core, in SI units."""

    phase: str  # host_tools.names.PHASES
    mode: str  # "off" | "attitude" | "motors"
    motor: tuple[float, float, float, float]  # M1..M4 ratio 0..1 (mode "motors")
    setpoint_pitch_deg: float  # setpoint frame, negative flies forward (mode "attitude")
    setpoint_thrust: int  # raw PWM command 0..65535 (mode "attitude")
    theta_rad: float  # tracked paper angle
    theta_rate_radps: float  # d(theta)/dt
    pitch_deg: float  # tracked pitch, nose up positive, not folded at 90
    detect_g: float  # impact detector signal: deceleration along body x
    p_term_N: float
    d_term_N: float
    flap_thrust: float  # rear-pair command 0..1
    impact_tick: int  # 0 if none yet
    abort_reason: str  # host_tools.names.ABORT_REASONS


# Numpy views of the C structs: offsets and sizes come from the compiler.
def _struct_dtype(ctype: str, spec: dict[str, tuple[str, tuple[int, ...]]]) -> np.dtype:
    names, formats, offsets = [], [], []
    for name, (fmt, shape) in spec.items():
        names.append(name)
        formats.append((fmt, shape) if shape else fmt)
        offsets.append(ffi.offsetof(ctype, name))
    return np.dtype({"names": names, "formats": formats, "offsets": offsets,
                     "itemsize": ffi.sizeof(ctype)})


SAMPLE_DTYPE = _struct_dtype("ffHarnessSample_t", {
    "acc_g": ("<f4", (3,)), "gyro_dps": ("<f4", (3,)), "roll_deg": ("<f4", ()),
    "pitch_deg": ("<f4", ()), "tick": ("<u4", ()), "cmd": ("u1", ()),
})
"""One SI sample per row: acc [g], gyro [deg/s], roll/pitch [deg], tick, cmd (CMDS value)."""

INPUT_DTYPE = _struct_dtype("ffInput_t", {
    "accQ16": ("<i4", (3,)), "gyroQ16": ("<i4", (3,)), "rollQ16": ("<i4", ()), "pitchQ16": ("<i4", ()),
    "tick": ("<u4", ()), "cmd": ("u1", ()), "valid": ("u1", ()), "dtUs": ("<u4", ()),
})
"""ffInput_t, fixed point, for Core.run_fixed."""

OUTPUT_DTYPE = _struct_dtype("ffOutput_t", {
    "phase": ("u1", ()), "mode": ("u1", ()), "abortReason": ("u1", ()), "setpointPitchQ16": ("<i4", ()),
    "setpointThrust": ("<u2", ()), "motorRatio": ("<u2", (4,)), "flapThrust": ("<u2", ()),
    "impactTick": ("<u4", ()), "detectQ16": ("<i4", ()), "thetaQ16": ("<i4", ()),
    "thetaRateQ16": ("<i4", ()), "pitchQ16": ("<i4", ()), "pTermQ16": ("<i4", ()), "dTermQ16": ("<i4", ()),
})
"""ffOutput_t, fixed point, as Core.run returns it (to_si converts)."""


def to_si(out: np.ndarray) -> dict[str, np.ndarray]:
    """OUTPUT_DTYPE rows -> SI arrays keyed as CoreOutput's fields (phase/mode/abort as ints)."""
    return {
        "phase": out["phase"].astype(np.int64),
        "mode": out["mode"].astype(np.int64),
        "abort_reason": out["abortReason"].astype(np.int64),
        "motor": out["motorRatio"] / 65535.0,
        "setpoint_pitch_deg": out["setpointPitchQ16"] / Q16,
        "setpoint_thrust": out["setpointThrust"].astype(np.int64),
        "theta_rad": out["thetaQ16"] / Q16,
        "theta_rate_radps": out["thetaRateQ16"] / Q16,
        "pitch_deg": out["pitchQ16"] / Q16,
        "detect_g": out["detectQ16"] / Q16,
        "p_term_N": out["pTermQ16"] / Q16,
        "d_term_N": out["dTermQ16"] / Q16,
        "flap_thrust": out["flapThrust"] / 65535.0,
        "impact_tick": out["impactTick"].astype(np.int64),
    }


class Core:
    """One core instance (the firmware holds exactly one)."""

    def __init__(self, params: CoreParams | None = None) -> None:
        self.params = params if params is not None else CoreParams()
        self.config = config_from_params(self.params)
        self.c = ffi.new("ffCore_t *")
        err = lib.ffCoreInit(self.c, self.config)
        if err != lib.FF_OK:  # the adapter already checked: a mismatch is a bug
            raise RuntimeError(f"ffCoreInit refused an adapter config: {ffi.string(lib.ffErrorName(err))!r}")
        self._in = ffi.new("ffInput_t *")
        self._out = ffi.new("ffOutput_t *")
        self._acc = ffi.new("float[3]")
        self._gyro = ffi.new("float[3]")

    def reset(self) -> None:
        lib.ffCoreReset(self.c)

    @property
    def phase(self) -> str:
        return PHASES[self.c.state.phase]

    def step(self, acc_g: Sequence[float], gyro_dps: Sequence[float], roll_deg: float, pitch_deg: float,
             tick: int, cmd: str = "none", dt_us: int | None = None) -> CoreOutput:
        """One 100 Hz tick through the adapter; cmd "none" | "start" | "stop"; dt_us the real time since
        the previous tick (None: the adapter's nominal 10 ms)."""
        if cmd not in CMDS:
            raise UsageError(f"core command {cmd!r} unknown: allowed {', '.join(CMDS)}")
        for i in range(3):
            self._acc[i] = acc_g[i]
            self._gyro[i] = gyro_dps[i]
        lib.ffAdapterSampleFromSi(self._acc, self._gyro, roll_deg, pitch_deg, int(tick) & 0xFFFFFFFF,
                                  CMDS[cmd], self._in)
        if dt_us is not None:
            self._in.dtUs = int(dt_us) & 0xFFFFFFFF
        lib.ffCoreStep(self.c, self._in, self._out)
        return self._si(self._out)

    def step_fixed(self, sample) -> CoreOutput:  # sample: cdata ffInput_t *
        """One tick with a raw fixed-point ffInput_t (bypasses the adapter)."""
        lib.ffCoreStep(self.c, sample, self._out)
        return self._si(self._out)

    @staticmethod
    def _si(o) -> CoreOutput:
        return CoreOutput(
            phase=PHASES[o.phase],
            mode=MODES[o.mode],
            motor=tuple(o.motorRatio[i] / 65535.0 for i in range(4)),  # type: ignore[arg-type]
            setpoint_pitch_deg=o.setpointPitchQ16 / Q16,
            setpoint_thrust=int(o.setpointThrust),
            theta_rad=o.thetaQ16 / Q16,
            theta_rate_radps=o.thetaRateQ16 / Q16,
            pitch_deg=o.pitchQ16 / Q16,
            detect_g=o.detectQ16 / Q16,
            p_term_N=o.pTermQ16 / Q16,
            d_term_N=o.dTermQ16 / Q16,
            flap_thrust=o.flapThrust / 65535.0,
            impact_tick=int(o.impactTick),
            abort_reason=ABORT_REASONS[o.abortReason],
        )

    def run(self, samples: np.ndarray) -> np.ndarray:
        """Step every SAMPLE_DTYPE row in one C call; returns OUTPUT_DTYPE rows (see to_si)."""
        samples = np.ascontiguousarray(samples, dtype=SAMPLE_DTYPE)
        out = np.zeros(len(samples), dtype=OUTPUT_DTYPE)
        if len(samples):
            lib.ffHarnessRunSi(self.c, ffi.cast("ffHarnessSample_t *", ffi.from_buffer(samples)),
                               ffi.cast("ffOutput_t *", ffi.from_buffer(out)), len(samples))
        return out

    def run_watched(self, samples: np.ndarray, per_tick: int = 10) -> tuple[np.ndarray, np.ndarray]:
        """The firmware's 1 kHz path: the cut watch on every SAMPLE_DTYPE row, a core step on every
        per_tick-th (with its tick and cmd). Returns (OUTPUT_DTYPE rows, one per step; the watch's
        answer per sample, bool)."""
        samples = np.ascontiguousarray(samples, dtype=SAMPLE_DTYPE)
        out = np.zeros(len(samples) // per_tick, dtype=OUTPUT_DTYPE)
        cut = np.zeros(len(samples), dtype=np.uint8)
        if len(samples):
            lib.ffHarnessRunWatched(self.c, ffi.cast("ffHarnessSample_t *", ffi.from_buffer(samples)),
                                    ffi.cast("ffOutput_t *", ffi.from_buffer(out)),
                                    ffi.cast("uint8_t *", ffi.from_buffer(cut)), len(samples), per_tick)
        return out, cut.astype(bool)

    def watch(self, acc_g: Sequence[float], gyro_dps: Sequence[float], roll_deg: float = 0.0,
              pitch_deg: float = 0.0) -> bool:
        """ffCoreWatch on one 1 kHz SI sample through the adapter: True when the motors must be cut now."""
        for i in range(3):
            self._acc[i] = acc_g[i]
            self._gyro[i] = gyro_dps[i]
        lib.ffAdapterSampleFromSi(self._acc, self._gyro, roll_deg, pitch_deg, 0, CMDS["none"], self._in)
        return bool(lib.ffCoreWatch(self.c, self._in))

    def run_fixed(self, inputs: np.ndarray) -> np.ndarray:
        """As run, for INPUT_DTYPE rows (fixed point, no adapter)."""
        inputs = np.ascontiguousarray(inputs, dtype=INPUT_DTYPE)
        out = np.zeros(len(inputs), dtype=OUTPUT_DTYPE)
        if len(inputs):
            lib.ffHarnessRunFixed(self.c, ffi.cast("ffInput_t *", ffi.from_buffer(inputs)),
                                  ffi.cast("ffOutput_t *", ffi.from_buffer(out)), len(inputs))
        return out


def make_samples(acc_g: np.ndarray, gyro_dps: np.ndarray, roll_deg: np.ndarray, pitch_deg: np.ndarray,
                 tick: np.ndarray | None = None, cmd: np.ndarray | None = None, first_tick: int = 1) -> np.ndarray:
    """Pack SI signal arrays (acc/gyro shaped (n, 3)) into SAMPLE_DTYPE rows."""
    n = len(acc_g)
    s = np.zeros(n, dtype=SAMPLE_DTYPE)
    s["acc_g"] = acc_g
    s["gyro_dps"] = gyro_dps
    s["roll_deg"] = roll_deg
    s["pitch_deg"] = pitch_deg
    s["tick"] = np.arange(first_tick, first_tick + n, dtype=np.uint32) if tick is None else tick
    if cmd is not None:
        s["cmd"] = cmd
    return s
