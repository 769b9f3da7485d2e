"""A vehicle profile: one TOML file, every value as `{ value = ..., source = "..." }`, unit in the name.

    [vehicle]  name, description, base (a user's file: the built-in profile it starts from)
    [airframe] chain (sim_harness.plants.airframe.AIRFRAMES), mass_kg, pitch_inertia_kgm2, arm_m
    [imu]      model ("mpu9250" | "bmi088"), ranges, sample rates, hardware and firmware low-passes,
               noise densities, residual-bias sigmas
    [motors]   thrust_map ("pwm-quadratic": F(u) = c0 + c1 u + c2 u^2, u the raw 16-bit command;
               "vmotor-cubic": F(v) = c0 + c1 v + c2 v^2 + c3 v^3, v = battery voltage * u / 65535),
               thrust_coefficients, spin-up / spin-down time constants and their published bracket,
               the battery-compensated THRUST_MAX / THRUST_MIN
    [stabilizer] loop_hz
    [battery]  voltage_loaded_V and its bracket

The built-ins (cf20.toml, cf21.toml) beside this module give every field; a user's file names a
`base` and overrides what it measured (`flipflap calibrate -o` writes such a file). Bad input is one
UsageError naming the file, the field and its allowed range.
"""

from __future__ import annotations

import functools
import math
import tomllib
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Mapping

from host_tools.errors import UsageError

BUILTIN_DIR = Path(__file__).resolve().parent
BUILTINS: tuple[str, ...] = ("cf20", "cf21")
DEFAULT_VEHICLE = "cf20"
IMU_MODELS: tuple[str, ...] = ("mpu9250", "bmi088")
THRUST_MAPS: tuple[str, ...] = ("pwm-quadratic", "vmotor-cubic")

_NUM = "number"
_STR = "string"
_PAIR = "pair"  # [lo, hi], lo <= hi
_LIST = "list"  # thrust coefficients

#: section -> field -> (kind, lo, hi, unit or choices). The ranges are what a Crazyflie-class vehicle
#: can physically have, wide enough for any honest measurement, narrow enough to catch a unit slip.
SCHEMA: dict[str, dict[str, tuple[str, float, float, Any]]] = {
    "airframe": {
        "chain": (_STR, 0, 0, None),  # checked against AIRFRAMES when the profile is used
        "mass_kg": (_NUM, 0.01, 0.5, "kg"),
        "pitch_inertia_kgm2": (_NUM, 1e-6, 1e-3, "kg m^2"),
        "arm_m": (_NUM, 0.01, 0.2, "m"),
    },
    "imu": {
        "model": (_STR, 0, 0, IMU_MODELS),
        "acc_range_g": (_NUM, 2.0, 32.0, "g"),
        "gyro_range_dps": (_NUM, 125.0, 4000.0, "deg/s"),
        "acc_odr_hz": (_NUM, 100.0, 10000.0, "Hz"),
        "gyro_odr_hz": (_NUM, 100.0, 10000.0, "Hz"),
        "read_hz": (_NUM, 100.0, 10000.0, "Hz"),
        "acc_hw_lpf_hz": (_NUM, 5.0, 2000.0, "Hz"),
        "gyro_hw_lpf_hz": (_NUM, 5.0, 2000.0, "Hz"),
        "acc_fw_lpf_hz": (_NUM, 5.0, 400.0, "Hz"),
        "gyro_fw_lpf_hz": (_NUM, 5.0, 400.0, "Hz"),
        "acc_noise_density_g_per_rthz": (_NUM, 1e-6, 1e-2, "g/sqrt(Hz)"),
        "gyro_noise_density_dps_per_rthz": (_NUM, 1e-4, 1.0, "deg/s/sqrt(Hz)"),
        "acc_bias_sigma_g": (_NUM, 0.0, 0.5, "g"),
        "gyro_bias_sigma_dps": (_NUM, 0.0, 20.0, "deg/s"),
    },
    "motors": {
        "thrust_map": (_STR, 0, 0, THRUST_MAPS),
        "thrust_coefficients": (_LIST, -1.0, 1.0, "N per unit power of u or v"),
        "tau_up_s": (_NUM, 0.001, 1.0, "s"),
        "tau_down_s": (_NUM, 0.001, 1.0, "s"),
        "tau_bracket_s": (_PAIR, 0.001, 1.0, "s"),
        "thrust_max_compensated_N": (_NUM, 0.01, 1.0, "N"),
        "thrust_min_compensated_N": (_NUM, 0.0, 0.5, "N"),
    },
    "stabilizer": {
        "loop_hz": (_NUM, 100.0, 10000.0, "Hz"),
    },
    "battery": {
        "voltage_loaded_V": (_NUM, 2.5, 4.35, "V"),
        "voltage_bracket_V": (_PAIR, 2.5, 4.35, "V"),
    },
}


@dataclass(frozen=True)
class AirframeSpec:
    chain: str
    mass_kg: float
    pitch_inertia_kgm2: float
    arm_m: float


@dataclass(frozen=True)
class ImuSpec:
    model: str
    acc_range_g: float
    gyro_range_dps: float
    acc_odr_hz: float
    gyro_odr_hz: float
    read_hz: float
    acc_hw_lpf_hz: float
    gyro_hw_lpf_hz: float
    acc_fw_lpf_hz: float
    gyro_fw_lpf_hz: float
    acc_noise_density_g_per_rthz: float
    gyro_noise_density_dps_per_rthz: float
    acc_bias_sigma_g: float
    gyro_bias_sigma_dps: float


@dataclass(frozen=True)
class MotorSpec:
    thrust_map: str
    thrust_coefficients: tuple[float, ...]
    tau_up_s: float
    tau_down_s: float
    tau_bracket_s: tuple[float, float]
    thrust_max_compensated_N: float
    thrust_min_compensated_N: float


@dataclass(frozen=True)
class StabilizerSpec:
    loop_hz: float


@dataclass(frozen=True)
class BatterySpec:
    voltage_loaded_V: float
    voltage_bracket_V: tuple[float, float]


_SECTIONS = {"airframe": AirframeSpec, "imu": ImuSpec, "motors": MotorSpec, "stabilizer": StabilizerSpec,
             "battery": BatterySpec}


@dataclass(frozen=True)
class VehicleProfile:
    name: str
    description: str
    airframe: AirframeSpec
    imu: ImuSpec
    motors: MotorSpec
    stabilizer: StabilizerSpec
    battery: BatterySpec
    #: "section.field" -> where the value comes from (a datasheet, a paper, a log stretch, "assumed: ...")
    sources: Mapping[str, str]
    origin: str  # the built-in name or the file it was read from

    def value(self, key: str) -> Any:
        section, name = key.split(".")
        return getattr(getattr(self, section), name)

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"name": self.name, "description": self.description, "origin": self.origin}
        for section in _SECTIONS:
            spec = getattr(self, section)
            out[section] = {f.name: {"value": _plain(getattr(spec, f.name)), "source": self.sources[f"{section}.{f.name}"]}
                            for f in fields(spec)}
        return out


def _plain(v: Any) -> Any:
    return list(v) if isinstance(v, tuple) else v


def load_vehicle(name_or_path: str) -> VehicleProfile:
    """A built-in profile by name, or a profile file (UsageError naming the file and the field)."""
    if name_or_path in BUILTINS:
        return _load_file(BUILTIN_DIR / f"{name_or_path}.toml", origin=name_or_path)
    path = Path(name_or_path)
    if not path.is_file():
        raise UsageError(f"--vehicle {name_or_path}: neither a built-in profile ({', '.join(BUILTINS)}) nor a file")
    return _load_file(path, origin=str(path))


@functools.lru_cache(maxsize=32)
def _cached(path: str, mtime_ns: int, origin: str) -> VehicleProfile:
    return _parse(Path(path), origin)


def _load_file(path: Path, origin: str) -> VehicleProfile:
    try:
        mtime = path.stat().st_mtime_ns
    except OSError as exc:
        raise UsageError(f"{path}: cannot read ({exc.strerror})") from None
    return _cached(str(path), mtime, origin)


def _parse(path: Path, origin: str) -> VehicleProfile:
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise UsageError(f"{path}: cannot read ({exc.strerror})") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise UsageError(f"{path}: not a TOML file ({exc})") from None
    head = doc.get("vehicle")
    if not isinstance(head, dict) or not isinstance(head.get("name"), str) or not head["name"]:
        raise UsageError(f"{path}: [vehicle] name = \"...\" is missing")
    unknown = sorted(set(doc) - {"vehicle", *SCHEMA})
    if unknown:
        raise UsageError(f"{path}: unknown section [{unknown[0]}]; known: vehicle, {', '.join(SCHEMA)}")
    base_name = head.get("base")
    if base_name is not None:
        if base_name not in BUILTINS:
            raise UsageError(f"{path}: [vehicle] base must be one of {', '.join(BUILTINS)}, got {base_name!r}")
        base = load_vehicle(base_name)
        values = {k: base.value(k) for k in base.sources}
        sources = dict(base.sources)
    else:
        values, sources = {}, {}
    for section, spec in SCHEMA.items():
        table = doc.get(section, {})
        if not isinstance(table, dict):
            raise UsageError(f"{path}: [{section}] must be a table")
        extra = sorted(set(table) - set(spec))
        if extra:
            raise UsageError(f"{path}: {section}.{extra[0]}: unknown field; known: {', '.join(spec)}")
        for name, rule in spec.items():
            key = f"{section}.{name}"
            if name not in table:
                if key not in values:
                    raise UsageError(f"{path}: {key} is missing (give it, or name a [vehicle] base)")
                continue
            entry = table[name]
            if not isinstance(entry, dict) or "value" not in entry or not isinstance(entry.get("source"), str) \
                    or not entry["source"].strip():
                raise UsageError(f"{path}: {key} must be {{ value = ..., source = \"...\" }} (every value carries its source)")
            values[key] = _checked(path, key, entry["value"], rule)
            sources[key] = entry["source"].strip()
    profile = VehicleProfile(
        name=head["name"], description=str(head.get("description", "")),
        **{s: cls(**{f.name: values[f"{s}.{f.name}"] for f in fields(cls)}) for s, cls in _SECTIONS.items()},
        sources=sources, origin=origin,
    )
    _check_consistent(path, profile)
    return profile


def _checked(path: Path, key: str, v: Any, rule: tuple[str, float, float, Any]) -> Any:
    kind, lo, hi, unit = rule
    if kind == _STR:
        if not isinstance(v, str) or (unit is not None and v not in unit):
            allowed = f"one of {', '.join(unit)}" if unit else "a string"
            raise UsageError(f"{path}: {key} must be {allowed}, got {v!r}")
        return v
    if kind == _NUM:
        return _number(path, key, v, lo, hi, unit)
    if not isinstance(v, list):
        raise UsageError(f"{path}: {key} must be a list of numbers, got {v!r}")
    if kind == _PAIR:
        if len(v) != 2:
            raise UsageError(f"{path}: {key} must be [low, high] in {unit}, got {v!r}")
        pair = tuple(_number(path, key, x, lo, hi, unit) for x in v)
        if pair[0] > pair[1]:
            raise UsageError(f"{path}: {key} must be [low, high] with low <= high, got {v!r}")
        return pair
    if not 2 <= len(v) <= 4:
        raise UsageError(f"{path}: {key} must hold 2 to 4 coefficients, got {len(v)}")
    return tuple(_number(path, key, x, lo, hi, unit) for x in v)


def _number(path: Path, key: str, v: Any, lo: float, hi: float, unit: str) -> float:
    ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
    if not ok or not lo <= v <= hi:
        raise UsageError(f"{path}: {key} must be in [{lo:g}, {hi:g}] {unit}, got {v!r}")
    return float(v)


def _check_consistent(path: Path, p: VehicleProfile) -> None:
    m = p.motors
    if m.thrust_map == "pwm-quadratic" and len(m.thrust_coefficients) != 3:
        raise UsageError(f"{path}: motors.thrust_coefficients: pwm-quadratic needs 3 (c0, c1, c2), "
                         f"got {len(m.thrust_coefficients)}")
    if m.thrust_map == "vmotor-cubic" and len(m.thrust_coefficients) != 4:
        raise UsageError(f"{path}: motors.thrust_coefficients: vmotor-cubic needs 4 (c0..c3), "
                         f"got {len(m.thrust_coefficients)}")
    if m.thrust_min_compensated_N >= m.thrust_max_compensated_N:
        raise UsageError(f"{path}: motors.thrust_min_compensated_N must be below thrust_max_compensated_N")
    b = p.battery
    if not b.voltage_bracket_V[0] <= b.voltage_loaded_V <= b.voltage_bracket_V[1]:
        raise UsageError(f"{path}: battery.voltage_loaded_V must lie in voltage_bracket_V {list(b.voltage_bracket_V)}")


def _toml_value(v: Any) -> str:
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (tuple, list)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return repr(float(v))


def to_toml(p: VehicleProfile, base: str | None = None, only: set[str] | None = None) -> str:
    """The profile as a file load_vehicle reads back; with base, only the keys in `only` (a
    calibrated profile: what was measured, the rest from its base)."""
    head = [f"[vehicle]", f"name = {_toml_value(p.name)}", f"description = {_toml_value(p.description)}"]
    if base is not None:
        head.append(f"base = {_toml_value(base)}")
    out = ["\n".join(head)]
    for section, cls in _SECTIONS.items():
        rows = []
        for f in fields(cls):
            key = f"{section}.{f.name}"
            if only is not None and key not in only:
                continue
            rows.append(f"{f.name} = {{ value = {_toml_value(p.value(key))}, source = {_toml_value(p.sources[key])} }}")
        if rows:
            out.append("\n".join([f"[{section}]", *rows]))
    return "\n\n".join(out) + "\n"
