"""Aggressive flight without contact, as the IMU feels it: what the impact detector must not take for a wall.

The detector's statistic is the deceleration along body x (the running mean of acc.x minus acc.x).
Thrust acts along body z, so in free flight acc.x is what the air and the IMU's place on the body
make of it; each scenario builds that true specific force at the IMU on a 0.1 ms grid, and
sim_harness.sensors.imu.firmware_samples turns it into the firmware's 1 kHz samples.

At the IMU, r (IMU minus CoM, body frame) away from the CoM, the specific force is the CoM's plus
the rigid body's omega_dot x r + omega x (omega x r) (physics). Along x that is
omega_dot_y r_z - omega_dot_z r_y + omega_x (omega . r) - r_x |omega|^2: a nose-up snap with the IMU
above the CoM, or a fast pitch or yaw with it ahead, reads as a deceleration.

Scenarios (each from level flight at speed_mps along body x):
 - pitch_snap: full differential thrust (one pair at full command, the other at 0; Foerster 2015's
   0.1597 N per motor at full, on the arm's 0.046 m / sqrt 2 lever) nose-up then nose-down then
   back, each torque step lagging with the motor time constant: a doublet that would reach
   peak_rate_dps without the lag (790 deg/s with it, at 12.5 ms).
 - roll_snap: the same about x while yawing at yaw_rate_dps (a banked turn).
 - thrust_burst: all four motors from hover to 3 g and back (more than the 42 g vehicle can: four
   motors at full give 1.55 g), 0.15 s, with the rotor drag growing as the square root of thrust.
 - gust: a 1 - cos gust of gust_mps along body x over gust_s, against rotor drag and body drag.
 - prop_strike: one propeller tip stops on an obstacle: the blade's angular momentum leaves as an
   impulse in the rotor plane (along -x, the worst direction) within 1 ms, then that motor's
   thrust is gone, which snaps the vehicle nose-up on the lost motor's side.

Unmeasured quantities are bracketed (Bracket): the IMU offset r, the drag coefficients, the
stored angular momentum of a propeller; `flight(kind, vehicle)` builds one scenario, `BRACKETS`
names both ends of each so the evidence can show its verdict at both.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

G_MPS2 = 9.81
FINE_HZ = 10_000.0  # the true signals' grid [Hz]
RHO_KGPM3 = 1.2  # air at room conditions
KINDS: tuple[str, ...] = ("pitch_snap", "roll_snap", "thrust_burst", "gust", "prop_strike")


@dataclass(frozen=True)
class Vehicle:
    """The paper's 42 g Crazyflie 2.0 with its leg; every value SI."""

    mass_kg: float = 0.042  # the paper's vehicle (docs/model.md)
    inertia_kgm2: float = 2.3951e-5  # pitch inertia, Landry 2015 (the paper's); roll taken alike (symmetric frame)
    lever_m: float = 0.046 / math.sqrt(2.0)  # centre to motor 0.046 m, motors on the diagonals
    motor_max_N: float = 0.1597  # per motor at full command, Foerster 2015's quadratic at 65535
    # Published motor time constants run from 12.5 ms (simulators) to 145-180 ms (measured): the
    # fastest gives the sharpest torque step, the worst case for the detector.
    motor_tau_s: float = 0.0125
    # IMU minus CoM [m], body frame: unmeasured. The MPU-9250 sits at the board's centre and the
    # battery below it, the leg shifts the CoM: within 10 mm on each axis (the frame is 29 mm tall).
    imu_offset_m: tuple[float, float, float] = (0.0, 0.0, 0.005)
    # Rotor drag f = -c v along the rotor plane, c per unit mass [1/s] at hover thrust, growing as
    # sqrt(thrust) (with the summed rotor speed): unmeasured on this vehicle. Foerster 2015's drag
    # matrix, -9.1785e-7 kg/rad times the summed rotor speed, at about 2,000 rad/s per rotor in hover
    # (not measured here) gives 7.3e-3 kg/s: 0.27 1/s on the bare 27 g vehicle, 0.17 1/s on the
    # 42 g one; bracketed 0.1-0.4 1/s.
    rotor_drag_per_s: float = 0.25
    # Body drag 1/2 rho Cd A v|v|: Cd A unmeasured; a bluff body (Cd 1-1.2) of the frame's 92 x 30 mm
    # side plus battery and leg: 0.002-0.005 m^2.
    cda_m2: float = 0.0035
    # Angular momentum of one spinning propeller and motor rotor [N m s]: I 3e-8..6e-8 kg m^2 (a
    # 0.25 g, 45 mm blade, m r^2 / 3, plus the rotor) at 1500..2500 rad/s.
    prop_momentum_Nms: float = 6e-5
    prop_radius_m: float = 0.0225  # the 45 mm propeller's tip


@dataclass(frozen=True)
class Bracket:
    """Both ends of the unmeasured quantities (the worst for the detector first)."""

    name: str
    worst: Vehicle
    best: Vehicle


BRACKETS: tuple[Bracket, ...] = (
    Bracket("imu_offset", replace(Vehicle(), imu_offset_m=(0.010, 0.010, 0.010)),
            replace(Vehicle(), imu_offset_m=(0.0, 0.0, 0.0))),
    Bracket("drag", replace(Vehicle(), rotor_drag_per_s=0.4, cda_m2=0.005),
            replace(Vehicle(), rotor_drag_per_s=0.1, cda_m2=0.002)),
    Bracket("prop_momentum", replace(Vehicle(), prop_momentum_Nms=1.5e-4), replace(Vehicle(), prop_momentum_Nms=4.5e-5)),
    Bracket("motor_tau", replace(Vehicle(), motor_tau_s=0.0125), replace(Vehicle(), motor_tau_s=0.15)),
)


def _lag(x: np.ndarray, tau_s: float) -> np.ndarray:
    """First-order lag on the fine grid (a motor's thrust after its command), settled at x[0]."""
    a = math.exp(-1.0 / (tau_s * FINE_HZ))
    y, out = float(x[0]), np.empty(len(x))
    for i, v in enumerate(x.tolist()):
        y = a * y + (1.0 - a) * v
        out[i] = y
    return out


def _doublet(n: int, start: int, step_n: int, amp: float) -> np.ndarray:
    """+amp for step_n, -amp for 2 step_n, +amp for step_n: a rate doublet's torque command."""
    u = np.zeros(n)
    u[start:start + step_n] = amp
    u[start + step_n:start + 3 * step_n] = -amp
    u[start + 3 * step_n:start + 4 * step_n] = amp
    return u


def _at_imu(omega: np.ndarray, omega_dot: np.ndarray, r: np.ndarray) -> np.ndarray:
    """omega_dot x r + omega x (omega x r) [m/s^2], rows of body rates [rad/s] and accelerations."""
    return np.cross(omega_dot, r) + np.cross(omega, np.cross(omega, r))


def flight(kind: str, vehicle: Vehicle = Vehicle(), duration_s: float = 1.5, speed_mps: float = 3.0,
           peak_rate_dps: float = 1000.0, yaw_rate_dps: float = 300.0, gust_mps: float = 4.0,
           gust_s: float = 0.1, event_s: float = 0.8) -> tuple[np.ndarray, np.ndarray]:
    """(acc [g], gyro [deg/s]) true at the IMU on the FINE_HZ grid, (n, 3) each, of one scenario
    (KINDS); the event starts at event_s."""
    if kind not in KINDS:
        raise ValueError(f"kind must be one of {', '.join(KINDS)}, got {kind!r}")
    v = vehicle
    n = int(round(duration_s * FINE_HZ))
    k0 = int(round(event_s * FINE_HZ))
    dt = 1.0 / FINE_HZ
    m = v.mass_kg
    hover_N = m * G_MPS2
    thrust_N = np.full(n, hover_N)
    air_x = np.full(n, speed_mps)  # airspeed along body x [m/s]
    omega = np.zeros((n, 3))
    extra_x = np.zeros(n)  # other body-x specific force [m/s^2]
    if kind in ("pitch_snap", "roll_snap"):
        axis = 1 if kind == "pitch_snap" else 0
        # Full differential: torque = 2 F_max lever, the total thrust at 2 F_max meanwhile.
        alpha = 2.0 * v.motor_max_N * v.lever_m / v.inertia_kgm2
        step_n = int(round(math.radians(peak_rate_dps) / alpha * FINE_HZ))
        # nose-up first (omega_y < 0): with the IMU above the CoM the worst sign for a deceleration
        torque = _lag(_doublet(n, k0, step_n, -alpha), v.motor_tau_s)
        omega[:, axis] = np.cumsum(torque) * dt
        busy = slice(k0, k0 + 4 * step_n)
        thrust_N[busy] = 2.0 * v.motor_max_N
        if kind == "roll_snap":
            omega[:, 2] = math.radians(yaw_rate_dps)
    elif kind == "thrust_burst":
        cmd = np.full(n, hover_N)
        cmd[k0:k0 + int(0.15 * FINE_HZ)] = 3.0 * hover_N
        thrust_N = _lag(cmd, v.motor_tau_s)
    elif kind == "gust":
        k = np.arange(n) - k0
        g_n = int(round(gust_s * FINE_HZ))
        inside = (k >= 0) & (k < g_n)
        air_x = air_x + np.where(inside, 0.5 * gust_mps * (1.0 - np.cos(2.0 * math.pi * k / g_n)), 0.0)
    else:  # prop_strike
        j_n = int(round(1e-3 * FINE_HZ))
        impulse_Ns = v.prop_momentum_Nms / v.prop_radius_m
        extra_x[k0:k0 + j_n] = -impulse_Ns / m / (j_n * dt)
        # The struck motor (front-right, M1) gives no thrust afterwards: a nose-up and roll torque.
        lost = np.zeros(n)
        lost[k0:] = hover_N / 4.0
        lost = _lag(lost, v.motor_tau_s)
        torque = lost * v.lever_m / v.inertia_kgm2
        omega[:, 1] = -np.cumsum(torque) * dt  # nose-up
        omega[:, 0] = -np.cumsum(torque) * dt
        thrust_N = thrust_N - lost
    omega_dot = np.gradient(omega, dt, axis=0)
    drag_x = -(v.rotor_drag_per_s * np.sqrt(np.maximum(thrust_N, 0.0) / hover_N) * air_x
               + 0.5 * RHO_KGPM3 * v.cda_m2 * air_x * np.abs(air_x) / m)
    f = _at_imu(omega, omega_dot, np.asarray(v.imu_offset_m))
    f[:, 0] += drag_x + extra_x
    f[:, 2] += thrust_N / m
    return f / G_MPS2, np.degrees(omega)


__all__ = ["BRACKETS", "Bracket", "FINE_HZ", "KINDS", "Vehicle", "flight"]
