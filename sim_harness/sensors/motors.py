"""Crazyflie 2.0 rotors: thrust map, first-order lag, electrical power (the C twin is in csrc/loop.c).

Thrust maps (docs/firmware.md, "Thrust"): "linear", the firmware's battery-compensated map,
thrust = ratio * THRUST_MAX (0.12 N per motor), commands below 10.7 % give no thrust; "foerster",
Foerster 2015's static fit F(u) = 2.130295e-11 u^2 + 1.032633e-6 u + 5.484560e-4 N, u = ratio * 65535.
Both times `thrust_scale` (battery state). Lag: dF/dt = (F_cmd - F) / tau, exact per step, with
tau = motor_tau_up_s while the thrust rises and motor_tau_down_s while it falls (airframe.Rotors).
Electrical power: P = power_full_W * (F / F_full)^1.5 per motor (momentum theory), power_full_W from
the paper's 12 W near 80 % throttle (airframe.Rotors).
"""

from __future__ import annotations

import math
from pathlib import Path

from sim_harness.plants.airframe import Rotors, foerster_thrust_N


def thrust_N(rotors: Rotors, ratio: float, thrust_scale: float = 1.0) -> float:
    """Static thrust of one rotor for a command ratio 0..1 [N]."""
    if not ratio > 0.0:
        return 0.0
    ratio = min(ratio, 1.0)
    if rotors.thrust_map == "foerster":
        return thrust_scale * foerster_thrust_N(ratio * 65535.0)
    if ratio < rotors.min_ratio:
        return 0.0
    return thrust_scale * ratio * rotors.thrust_max_N


#: The app's Kconfig fragment: the firmware build and the simulation read the same file (in a
#: checkout; a wheel carries a copy beside this module, setup.py).
_CHECKOUT_APP_CONFIG = Path(__file__).resolve().parents[2] / "firmware_app" / "app-config"
APP_CONFIG = _CHECKOUT_APP_CONFIG if _CHECKOUT_APP_CONFIG.is_file() else Path(__file__).with_name("app-config")
BAT_COMPENSATION = "CONFIG_ENABLE_THRUST_BAT_COMPENSATED"


def app_config_thrust_map(path: Path = APP_CONFIG) -> str:
    """The thrust map the app's firmware flies: "linear" while battery compensation is on (the
    firmware's default, also when the fragment does not mention it or is absent), "foerster" when
    the fragment turns it off (`# CONFIG_ENABLE_THRUST_BAT_COMPENSATED is not set` or `=n`): then a
    16-bit command is raw PWM and the per-motor force follows Foerster 2015's fit."""
    try:
        lines = path.read_text().splitlines()
    except OSError:
        return "linear"
    mode = "linear"
    for line in lines:
        s = line.strip()
        if s == f"# {BAT_COMPENSATION} is not set" or s == f"{BAT_COMPENSATION}=n":
            mode = "foerster"
        elif s == f"{BAT_COMPENSATION}=y":
            mode = "linear"
    return mode


def resolve_thrust_map(name: str) -> str:
    """A trial's thrust_map: "app-config" reads firmware_app/app-config, else the name itself."""
    return app_config_thrust_map() if name == "app-config" else name


def full_thrust_N(rotors: Rotors) -> float:
    """Thrust at ratio 1 (scale 1) under the map [N]."""
    return thrust_N(rotors, 1.0)


def lag_step(f_N: float, f_cmd_N: float, dt_s: float, tau_up_s: float, tau_down_s: float) -> float:
    """One exact first-order lag step for a command held over dt, with the time constant of the
    thrust's direction (the C twin is csrc/loop.c ffsimMotorLag)."""
    tau = tau_up_s if f_cmd_N > f_N else tau_down_s
    return f_N + (1.0 - math.exp(-dt_s / tau)) * (f_cmd_N - f_N)


def power_W(rotors: Rotors, f_N: float) -> float:
    if not f_N > 0.0:
        return 0.0
    return rotors.power_full_W * (f_N / full_thrust_N(rotors)) ** 1.5


def fill_c_config(cfg, rotors: Rotors, thrust_scale: float) -> None:
    """Write the rotor fields of a cffi ffsimLoopConfig_t."""
    cfg.motorTauUp_s = rotors.tau_up_s
    cfg.motorTauDown_s = rotors.tau_down_s
    cfg.thrustMap = 1 if rotors.thrust_map == "foerster" else 0
    cfg.thrustMax_N = full_thrust_N(rotors)
    cfg.minRatio = rotors.min_ratio
    cfg.thrustScale = thrust_scale
    cfg.powerFull_W = rotors.power_full_W
