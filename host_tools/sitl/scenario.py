"""A sitl scenario file (JSON) -> a checked, frozen Scenario; every fault is one UsageError line naming the field."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from host_tools.errors import UsageError

SUPERVISOR_STATES = ("flying", "landed", "ready")
# stabilizer.controller's values (controller.h at the pinned firmware: ControllerType); "oot" is this app's
CONTROLLERS = {"pid": 1, "mellinger": 2, "indi": 3, "brescianini": 4, "lee": 5, "oot": 6}
SENSORS = ("mpu9250", "bmi088")
PLATFORMS = ("cf2", "cf21bl")
HIGH_LEVEL = ("takeoff", "land", "stop", "go_to")
# the decks that make stateEstimate.z a height (the probe needs one; docs/vehicles.md)
DECKS = ("none", "flow2", "zranger2", "lighthouse4", "loco")
MAX_UNTIL_S = 60.0


@dataclass(frozen=True)
class Vehicle:
    supervisor: str = "flying"
    controller: str = "oot"
    client_streaming: bool = False
    motor_power_set: bool = False
    sensor: str = "mpu9250"
    platform: str = "cf2"
    deck: str = "none"
    z_m: float = 0.0  # stateEstimate.z at t = 0


@dataclass(frozen=True)
class Event:
    t_s: float
    param: tuple[tuple[str, float], ...] = ()
    acc_g: tuple[float, float, float] | None = None
    gyro_dps: tuple[float, float, float] | None = None
    for_s: float | None = None
    pitch_deg: float | None = None  # stateEstimate.pitch with this reading (nose up positive); None: unchanged
    hl: str | None = None
    client_setpoint: bool | None = None
    z_m: float | None = None  # stateEstimate.z from then on (a height event)
    vz_mps: float | None = None  # stateEstimate.vz from then on


@dataclass(frozen=True)
class Scenario:
    vehicle: Vehicle
    params: tuple[tuple[str, float], ...]
    events: tuple[Event, ...]
    until_s: float
    source: str = ""  # the file, for messages
    motor_period_ms: int = 10  # the "motors" series' period


def _fail(where: str, message: str) -> UsageError:
    return UsageError(f"{where}: {message}")


def _keys(obj: Any, where: str, allowed: tuple[str, ...]) -> dict[str, Any]:
    if not isinstance(obj, dict):
        raise _fail(where, f"expected an object, got {type(obj).__name__}")
    extra = sorted(set(obj) - set(allowed))
    if extra:
        raise _fail(where, f"unknown key {extra[0]!r} (allowed: {', '.join(allowed)})")
    return obj


def _number(value: Any, where: str, lo: float, hi: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise _fail(where, f"expected a number in [{lo:g}, {hi:g}], got {value!r}")
    if not lo <= value <= hi:
        raise _fail(where, f"{value!r} is outside [{lo:g}, {hi:g}]")
    return float(value)


def _choice(value: Any, where: str, allowed: tuple[str, ...]) -> str:
    if value not in allowed:
        raise _fail(where, f"{value!r} is not one of {', '.join(allowed)}")
    return str(value)


def _flag(value: Any, where: str) -> bool:
    if not isinstance(value, bool):
        raise _fail(where, f"expected true or false, got {value!r}")
    return value


def _params(obj: Any, where: str) -> tuple[tuple[str, float], ...]:
    if not isinstance(obj, dict):
        raise _fail(where, f"expected an object of group.name: number, got {type(obj).__name__}")
    out = []
    for name, value in obj.items():
        if not isinstance(name, str) or name.count(".") != 1:
            raise _fail(where, f"param name {name!r} is not group.name")
        out.append((name, _number(value, f"{where}.{name}", -1e9, 1e9)))
    return tuple(out)


def _vector(value: Any, where: str, limit: float) -> tuple[float, float, float]:
    if not isinstance(value, list) or len(value) != 3:
        raise _fail(where, f"expected [x, y, z], got {value!r}")
    x, y, z = (_number(v, f"{where}[{i}]", -limit, limit) for i, v in enumerate(value))
    return (x, y, z)


def _vehicle(obj: Any, where: str) -> Vehicle:
    d = _keys(obj, where, tuple(Vehicle.__dataclass_fields__))
    v = Vehicle()
    return Vehicle(
        supervisor=_choice(d.get("supervisor", v.supervisor), f"{where}.supervisor", SUPERVISOR_STATES),
        controller=_choice(d.get("controller", v.controller), f"{where}.controller", tuple(CONTROLLERS)),
        client_streaming=_flag(d.get("client_streaming", v.client_streaming), f"{where}.client_streaming"),
        motor_power_set=_flag(d.get("motor_power_set", v.motor_power_set), f"{where}.motor_power_set"),
        sensor=_choice(d.get("sensor", v.sensor), f"{where}.sensor", SENSORS),
        platform=_choice(d.get("platform", v.platform), f"{where}.platform", PLATFORMS),
        deck=_choice(d.get("deck", v.deck), f"{where}.deck", DECKS),
        z_m=_number(d.get("z_m", v.z_m), f"{where}.z_m", -1000.0, 10000.0),
    )


def _event(obj: Any, where: str, until_s: float) -> Event:
    d = _keys(obj, where, ("t_s", "param", "imu", "for_s", "hl", "client_setpoint", "height"))
    if "t_s" not in d:
        raise _fail(where, "missing t_s")
    t_s = _number(d["t_s"], f"{where}.t_s", 0.0, until_s)
    kinds = [k for k in ("param", "imu", "hl", "client_setpoint", "height") if k in d]
    if len(kinds) != 1:
        raise _fail(where, "needs exactly one of param, imu, hl, client_setpoint, height")
    if "for_s" in d and kinds[0] != "imu":
        raise _fail(f"{where}.for_s", "only an imu event lasts for_s")
    if kinds[0] == "param":
        return Event(t_s=t_s, param=_params(d["param"], f"{where}.param"))
    if kinds[0] == "hl":
        return Event(t_s=t_s, hl=_choice(d["hl"], f"{where}.hl", HIGH_LEVEL))
    if kinds[0] == "height":
        h = _keys(d["height"], f"{where}.height", ("z_m", "vz_mps"))
        return Event(t_s=t_s, z_m=_number(h.get("z_m", 0.0), f"{where}.height.z_m", -1000.0, 10000.0),
                     vz_mps=_number(h.get("vz_mps", 0.0), f"{where}.height.vz_mps", -100.0, 100.0))
    if kinds[0] == "client_setpoint":
        return Event(t_s=t_s, client_setpoint=_flag(d["client_setpoint"], f"{where}.client_setpoint"))
    imu = _keys(d["imu"], f"{where}.imu", ("acc_g", "gyro_dps", "pitch_deg"))
    pitch = _number(imu["pitch_deg"], f"{where}.imu.pitch_deg", -180.0, 180.0) if "pitch_deg" in imu else None
    for_s = _number(d["for_s"], f"{where}.for_s", 0.001, MAX_UNTIL_S) if "for_s" in d else None
    return Event(t_s=t_s, acc_g=_vector(imu.get("acc_g", [0.0, 0.0, 1.0]), f"{where}.imu.acc_g", 100.0),
                 gyro_dps=_vector(imu.get("gyro_dps", [0.0, 0.0, 0.0]), f"{where}.imu.gyro_dps", 1e5), for_s=for_s,
                 pitch_deg=pitch)


def parse(obj: Any, where: str) -> Scenario:
    """A scenario from its decoded JSON; where names the file in messages."""
    d = _keys(obj, where, ("vehicle", "params", "events", "until_s", "motor_period_ms"))
    period = _number(d.get("motor_period_ms", 10), f"{where}: motor_period_ms", 1, 10)
    if period != int(period):
        raise _fail(f"{where}: motor_period_ms", f"expected a whole number of ms in [1, 10], got {period!r}")
    until_s = _number(d.get("until_s", 4.0), f"{where}: until_s", 0.001, MAX_UNTIL_S)
    events = d.get("events", [])
    if not isinstance(events, list):
        raise _fail(f"{where}: events", "expected a list")
    return Scenario(
        vehicle=_vehicle(d.get("vehicle", {}), f"{where}: vehicle"),
        params=_params(d.get("params", {}), f"{where}: params"),
        events=tuple(sorted((_event(e, f"{where}: events[{i}]", until_s) for i, e in enumerate(events)),
                            key=lambda e: e.t_s)),
        until_s=until_s,
        source=where,
        motor_period_ms=int(period),
    )


def load(path: Path) -> Scenario:
    """Read and check a scenario file."""
    try:
        text = path.read_text()
    except OSError as err:
        raise UsageError(f"{path}: cannot read: {err.strerror}") from None
    try:
        obj = json.loads(text)
    except json.JSONDecodeError as err:
        raise UsageError(f"{path}: line {err.lineno} column {err.colno}: invalid JSON: {err.msg}") from None
    return parse(obj, str(path))
