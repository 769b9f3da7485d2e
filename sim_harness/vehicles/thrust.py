"""A profile's thrust map: per-motor static thrust [N] from a 16-bit motor command.

Two ways a command becomes a force (docs/vehicles.md, "Thrust"):
- "raw": battery compensation off (the app's app-config): the command is the PWM duty; the
  profile's map gives the force, "pwm-quadratic" in the command itself (Foerster 2015), or
  "vmotor-cubic" in the motor voltage battery_V * u / 65535 (Bitcraze's fits, which is why a raw
  command's force depends on the battery);
- "compensated": the firmware's battery compensation (motors.c motorsCompensateBatteryVoltage):
  force = u / 65535 * THRUST_MAX, none below THRUST_MIN.
"""

from __future__ import annotations

import math

from host_tools.errors import UsageError
from sim_harness.vehicles.profile import MotorSpec

THRUST_MODES: tuple[str, ...] = ("raw", "compensated")
FULL_COMMAND = 65535.0


def motor_thrust_N(motors: MotorSpec, cmd: float, mode: str, battery_V: float) -> float:
    """Static thrust of one motor [N] for a command 0..65535 (clipped); a stopped motor gives none."""
    u = min(max(float(cmd), 0.0), FULL_COMMAND)
    if u <= 0.0:
        return 0.0
    if mode == "compensated":
        f = u / FULL_COMMAND * motors.thrust_max_compensated_N
        return f if f >= motors.thrust_min_compensated_N else 0.0
    if mode != "raw":
        raise UsageError(f"thrust mode must be one of {', '.join(THRUST_MODES)}, got {mode!r}")
    x = u if motors.thrust_map == "pwm-quadratic" else battery_V * u / FULL_COMMAND
    return max(0.0, sum(c * x**i for i, c in enumerate(motors.thrust_coefficients)))


def command_for_thrust(motors: MotorSpec, f_N: float, mode: str, battery_V: float) -> float:
    """The command 0..65535 whose per-motor thrust is f_N (bisection: every map rises with u);
    math.nan when even full command falls short."""
    if motor_thrust_N(motors, FULL_COMMAND, mode, battery_V) < f_N:
        return math.nan
    lo, hi = 0.0, FULL_COMMAND
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if motor_thrust_N(motors, mid, mode, battery_V) < f_N else (lo, mid)
    return 0.5 * (lo + hi)
