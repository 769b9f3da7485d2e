"""Run a Scenario through the sitl extension at 1 kHz and return what happened (the `flipflap sitl` JSON)."""

from __future__ import annotations

import json
import os
from typing import Any

from host_tools import names
from host_tools.errors import UsageError
from host_tools.sitl import build
from host_tools.sitl.scenario import CONTROLLERS, Event, Scenario

HOVER_ACC_G = (0.0, 0.0, 1.0)  # level hover before the first imu event
DECK_IDS = {"none": "SITL_DECK_NONE", "flow2": "SITL_DECK_FLOW2", "zranger2": "SITL_DECK_ZRANGER2",
            "lighthouse4": "SITL_DECK_LIGHTHOUSE4", "loco": "SITL_DECK_LOCO"}
HIGH_LEVEL_IDS = {"takeoff": "SITL_HL_TAKEOFF", "land": "SITL_HL_LAND", "stop": "SITL_HL_STOP",
                  "go_to": "SITL_HL_GO_TO"}


def _split(name: str) -> tuple[bytes, bytes]:
    group, param = name.split(".")
    return group.encode(), param.encode()


def _check_params(lib: Any, ffi: Any, scenario: Scenario) -> None:
    value = ffi.new("double *")
    written = [(f"{scenario.source}: params.{n}", n) for n, _ in scenario.params]
    written += [(f"{scenario.source}: events (t_s {e.t_s:g}).param.{n}", n)
                for e in scenario.events for n, _ in e.param]
    for where, name in written:
        if lib.sitlParamRead(*_split(name), value) != 0:
            raise UsageError(f"{where}: no param {name!r} in the app or the firmware models")


def _simulate(scenario: Scenario) -> dict[str, Any]:
    mod = build.load()
    ffi, lib = mod.ffi, mod.lib
    v = scenario.vehicle
    vehicle = ffi.new("sitlVehicle_t *", {
        "supervisor": {"flying": lib.SITL_SUPERVISOR_FLYING, "landed": lib.SITL_SUPERVISOR_LANDED,
                       "ready": lib.SITL_SUPERVISOR_READY}[v.supervisor],
        "controller": CONTROLLERS[v.controller],
        "clientStreaming": v.client_streaming,
        "motorPowerSet": v.motor_power_set,
        "sensor": 1 if v.sensor == "bmi088" else 0,
        "platform": lib.SITL_PLATFORM_CF21BL if v.platform == "cf21bl" else lib.SITL_PLATFORM_CF2,
        "deck": getattr(lib, DECK_IDS[v.deck]),
    })
    lib.sitlInit(vehicle)
    lib.sitlSetHeight(v.z_m, 0.0)
    _check_params(lib, ffi, scenario)
    for name, value in scenario.params:
        lib.sitlParamWrite(*_split(name), value)

    acc = ffi.new("float[3]", HOVER_ACC_G)
    gyro = ffi.new("float[3]", (0.0, 0.0, 0.0))
    reading = (HOVER_ACC_G, (0.0, 0.0, 0.0))
    revert: tuple[int, tuple[tuple[float, ...], tuple[float, ...]]] | None = None

    def set_imu(acc_g: tuple[float, ...], gyro_dps: tuple[float, ...]) -> None:
        acc[0:3] = list(acc_g)
        gyro[0:3] = list(gyro_dps)
        lib.sitlSetImu(acc, gyro)

    def apply(event: Event, t_ms: int) -> None:
        nonlocal reading, revert
        for name, value in event.param:
            lib.sitlParamWrite(*_split(name), value)
        if event.hl is not None:
            lib.sitlHighLevel(getattr(lib, HIGH_LEVEL_IDS[event.hl]))
        if event.client_setpoint is not None:
            lib.sitlClientStreaming(event.client_setpoint)
        if event.acc_g is not None and event.gyro_dps is not None:
            previous = revert[1] if revert is not None else reading
            reading = (event.acc_g, event.gyro_dps)
            revert = (t_ms + round(event.for_s * 1000), previous) if event.for_s is not None else None
            set_imu(*reading)
        if event.z_m is not None and event.vz_mps is not None:
            lib.sitlSetHeight(event.z_m, event.vz_mps)
        if event.pitch_deg is not None:
            lib.sitlSetAttitude(0.0, event.pitch_deg)

    set_imu(*reading)
    events = list(scenario.events)
    phases: list[dict[str, Any]] = []
    motors: list[list[float]] = []
    end: dict[str, Any] | None = None
    off: list[list[float]] = []  # [first, last] 1 kHz sample of each stretch of every motor off
    last_phase = -1
    out = ffi.new("uint16_t[4]")
    until_ms = round(scenario.until_s * 1000)
    for t_ms in range(until_ms + 1):
        if revert is not None and t_ms >= revert[0]:
            reading, revert = revert[1], None
            set_imu(*reading)
        while events and round(events[0].t_s * 1000) <= t_ms:
            apply(events.pop(0), t_ms)
        lib.sitlStep()
        t_s = t_ms / 1000
        phase = lib.sitlPhase()
        if phase != last_phase:
            phases.append({"t_s": t_s, "phase": names.PHASES[phase]})
            last_phase = phase
        if end is None and lib.sitlEndReason() != 0:
            end = {"t_s": t_s, "phase": names.PHASES[phase],
                   "reason": ffi.string(lib.sitlEndName(lib.sitlEndReason())).decode()}
        lib.sitlMotors(out)
        if not any(out[0:4]):
            if off and off[-1][1] == (t_ms - 1) / 1000:
                off[-1][1] = t_s
            else:
                off.append([t_s, t_s])
        if t_ms % scenario.motor_period_ms == 0:
            motors.append([t_s, *(int(m) for m in out)])
    refusal = lib.sitlRefusal()
    abort = lib.sitlAbortReason()
    return {
        "refused": ffi.string(lib.sitlRefusalName(refusal)).decode() if refusal != 0 else None,
        "phases": phases,
        "motors": motors,
        "end": end,
        "abort": names.ABORT_REASONS[abort] if abort != 0 else None,
        "motors_off": off,  # each stretch of every motor at 0, [first, last] sample (1 kHz)
        "probe_events": lib.sitlProbeEvents(),  # flipflapProbe uSD events fired
        "pid_resets": lib.sitlPidResets(),  # the stock PID's setpoint-mode-change resets
        "pid_reset_t_s": lib.sitlPidResetMs() / 1000,
        "console": ffi.string(lib.sitlConsole()).decode().splitlines(),
    }


def run(scenario: Scenario) -> dict[str, Any]:
    """The scenario's outcome. The firmware layer holds its state in statics (one vehicle per process),
    so each run happens in a child process of its own."""
    build.load()  # build (and report a missing compiler) in this process, once
    if not hasattr(os, "fork"):
        return _simulate(scenario)
    read_fd, write_fd = os.pipe()
    pid = os.fork()
    if pid == 0:  # pragma: no cover - the child's coverage is the parent's result
        os.close(read_fd)
        try:
            payload = {"ok": _simulate(scenario)}
        except UsageError as err:
            payload = {"error": str(err)}
        with os.fdopen(write_fd, "w") as pipe:
            json.dump(payload, pipe)
        os._exit(0)
    os.close(write_fd)
    with os.fdopen(read_fd) as pipe:
        text = pipe.read()
    os.waitpid(pid, 0)
    payload = json.loads(text)
    if "error" in payload:
        raise UsageError(payload["error"])
    return payload["ok"]
