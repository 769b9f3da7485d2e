"""The approach flight before contact: a point mass from hover at a start distance, pitched nose-down
at a fixed angle under a fixed thrust command, until it reaches the wall plane.

Model (docs/vehicles.md, "The approach"): the vehicle starts at rest (the hover before the dash)
and takes the approach pitch at once (the attitude loop settles in about 0.1 s, left out: it
shortens the dash a little); thrust = 4 x the profile's per-motor map at the command, along body z;
gravity; and a drag with a source, bracketed:
- "rotor" (the low end): Foerster 2015's identified rotor drag of the Crazyflie 2.0,
  F = -K_aero (sum of the rotor speeds) v in the body frame, K_aero = diag(9.1785e-7, 10.311e-7)
  kg/rad (body x, z), rotor speed Omega = 0.04076521 u + 380.8359 rad/s per motor (u the raw
  command of the same thrust: Foerster's fit, used for the cf21 too, not identified there);
- "rotor+form" (the high end): that plus the frame's form drag as a flat plate,
  0.5 rho Cd A |v| v with Cd = 1.17 (a flat plate normal to the flow, Hoerner 1965), A = 0.111 m x
  0.03 m: the width over the propeller tips (the 0.046 m arms at 45 deg put the motors 0.065 m
  apart, plus a 0.0231 m propeller radius each side) by the paper's body height H1;
  rho = 1.204 kg/m^3 (air at 20 C, sea level).
Neither end is measured on this vehicle in flight; the paper itself takes drag as negligible.

Wall: the plane through the point `distance_m` ahead of the start at the start height, inclined
by alpha (0 vertical, -30 the paper's overhang), its normal n = (-cos alpha, sin alpha) as the
multilink plant's (plants/multilink.py Wall). The normal speed at contact is -v . n.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from host_tools.errors import UsageError
from host_tools.thrust import foerster_thrust_N
from sim_harness.plants.airframe import G_MPS2
from sim_harness.vehicles.profile import VehicleProfile
from sim_harness.vehicles.thrust import FULL_COMMAND, THRUST_MODES, command_for_thrust, motor_thrust_N

#: Foerster 2015: rotor drag K_aero [kg/rad] along body x and z, and rotor speed [rad/s] = a u + b.
KAERO_XY_KG_PER_RAD = 9.1785e-7
KAERO_Z_KG_PER_RAD = 10.311e-7
ROTOR_SPEED_PER_CMD_RADPS = 0.04076521
ROTOR_SPEED_OFFSET_RADPS = 380.8359
#: Flat-plate form drag (the bracket's high end): Cd (Hoerner 1965), frontal area [m^2], air density.
FLAT_PLATE_CD = 1.17
FRAME_FRONTAL_AREA_M2 = 0.111 * 0.03
AIR_DENSITY_KGPM3 = 1.204
#: "none" is the paper's own assumption (Sec. III: "the aerodynamic drag is assumed to be negligible").
DRAGS: tuple[str, ...] = ("rotor", "rotor+form")
DRAG_MODELS: tuple[str, ...] = ("none", *DRAGS)

DT_S = 1e-3
T_MAX_S = 5.0
DISTANCE_RANGE_M = (0.05, 20.0)
PITCH_RANGE_DEG = (0.0, 60.0)


@dataclass(frozen=True)
class ApproachSettings:
    """What the app flies: nose-down pitch [deg], thrust command 0..65535, distance to the wall [m]."""

    pitch_deg: float
    thrust_cmd: float
    distance_m: float
    wall_alpha_deg: float = 0.0
    thrust_mode: str = "raw"  # "raw" (the app's build: battery compensation off) | "compensated"

    def validate(self) -> None:
        for name, v, (lo, hi), unit in (("pitch", self.pitch_deg, PITCH_RANGE_DEG, "deg"),
                                        ("thrust", self.thrust_cmd, (0.0, FULL_COMMAND), ""),
                                        ("distance", self.distance_m, DISTANCE_RANGE_M, "m"),
                                        ("wall", self.wall_alpha_deg, (-90.0, 90.0), "deg")):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and lo <= v <= hi):
                raise UsageError(f"{name} must be in [{lo:g}, {hi:g}] {unit}, got {v!r}".replace(" ,", ","))
        if self.thrust_mode not in THRUST_MODES:
            raise UsageError(f"thrust mode must be one of {', '.join(THRUST_MODES)}, got {self.thrust_mode!r}")


@dataclass(frozen=True)
class ApproachPrediction:
    reached: bool  # False: the vehicle sank or stalled before the wall (within T_MAX_S)
    normal_speed_mps: float  # towards the wall, along -n, at contact
    time_to_contact_s: float
    height_change_m: float  # + up, at contact
    pitch_deg: float  # nose-down, held through the approach
    speed_mps: float  # |v| at contact
    climb_deg: float  # flight-path angle at contact, + climbing
    thrust_total_N: float
    battery_V: float
    drag: str


def paper_approach(wall_alpha_deg: float) -> ApproachSettings | None:
    """Fig. 8's settings for the paper's two walls: (a, b) the vertical wall at 30 deg, 52,000 over
    2.4 m; (c, d) the -30 deg wall at 25 deg, 50,000 over 1.8 m (raw PWM: the paper predates battery
    compensation). None for another wall."""
    if wall_alpha_deg == 0.0:
        return ApproachSettings(30.0, 52000.0, 2.4, 0.0)
    if wall_alpha_deg == -30.0:
        return ApproachSettings(25.0, 50000.0, 1.8, -30.0)
    return None


def thrust_total_N(thrust_cmd: float) -> float:
    """The four rotors' thrust [N] of a raw command by Foerster's map, the force the app asks for
    (its adapter inverts the same map, so the command flies as the paper's)."""
    return 4.0 * float(foerster_thrust_N(thrust_cmd))


#: The paper's highest flip-and-flap perch speeds with those settings (Sec. IV.D, Fig. 8) [m/s].
PAPER_MAX_PERCH_SPEED_MPS = {0.0: 3.4, -30.0: 2.8}


def _rotor_speed_radps(f_motor_N: float) -> float:
    """Rotor speed of one motor making f_motor_N, by Foerster's raw command of that thrust."""
    if f_motor_N <= 0.0:
        return 0.0
    lo, hi = 0.0, FULL_COMMAND
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if foerster_thrust_N(mid) < f_motor_N else (lo, mid)
    return ROTOR_SPEED_PER_CMD_RADPS * 0.5 * (lo + hi) + ROTOR_SPEED_OFFSET_RADPS


def predict(profile: VehicleProfile, s: ApproachSettings, drag: str = "rotor",
            battery_V: float | None = None) -> ApproachPrediction:
    """Fly the approach (module docstring) and report the state at contact."""
    s.validate()
    if drag not in DRAG_MODELS:
        raise UsageError(f"drag must be one of {', '.join(DRAG_MODELS)}, got {drag!r}")
    v_bat = profile.battery.voltage_loaded_V if battery_V is None else battery_V
    f_motor = motor_thrust_N(profile.motors, s.thrust_cmd, s.thrust_mode, v_bat)
    thrust = 4.0 * f_motor
    m = profile.airframe.mass_kg
    th = math.radians(s.pitch_deg)
    zb = np.array([math.sin(th), math.cos(th)])  # body z (thrust), nose-down pitch tilts it to the wall
    xb = np.array([math.cos(th), -math.sin(th)])
    omega_sum = 0.0 if drag == "none" else 4.0 * _rotor_speed_radps(f_motor)
    a = math.radians(s.wall_alpha_deg)
    n = np.array([-math.cos(a), math.sin(a)])
    p_wall = np.array([s.distance_m, 0.0])
    form = 0.5 * AIR_DENSITY_KGPM3 * FLAT_PLATE_CD * FRAME_FRONTAL_AREA_M2 if drag == "rotor+form" else 0.0

    def accel(v: np.ndarray) -> np.ndarray:
        f = thrust * zb + np.array([0.0, -m * G_MPS2])
        f -= omega_sum * (KAERO_XY_KG_PER_RAD * float(v @ xb) * xb + KAERO_Z_KG_PER_RAD * float(v @ zb) * zb)
        f -= form * float(np.hypot(*v)) * v
        return f / m

    p, v, t = np.zeros(2), np.zeros(2), 0.0
    gap = float((p - p_wall) @ n)  # > 0 in front of the wall
    while t < T_MAX_S:
        # RK4 on (p, v): the forces depend on v alone
        k1v = accel(v); k1p = v
        k2v = accel(v + 0.5 * DT_S * k1v); k2p = v + 0.5 * DT_S * k1v
        k3v = accel(v + 0.5 * DT_S * k2v); k3p = v + 0.5 * DT_S * k2v
        k4v = accel(v + DT_S * k3v); k4p = v + DT_S * k3v
        p_new = p + DT_S / 6.0 * (k1p + 2 * k2p + 2 * k3p + k4p)
        v_new = v + DT_S / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v)
        gap_new = float((p_new - p_wall) @ n)
        if gap_new <= 0.0:
            w = gap / (gap - gap_new)  # the crossing inside the step, linearly
            p, v, t = p + w * (p_new - p), v + w * (v_new - v), t + w * DT_S
            return _prediction(True, p, v, t, s, n, thrust, v_bat, drag)
        p, v, t, gap = p_new, v_new, t + DT_S, gap_new
    return _prediction(False, p, v, t, s, n, thrust, v_bat, drag)


def _prediction(reached: bool, p: np.ndarray, v: np.ndarray, t: float, s: ApproachSettings, n: np.ndarray,
                thrust: float, v_bat: float, drag: str) -> ApproachPrediction:
    nan = math.nan
    return ApproachPrediction(
        reached=reached, normal_speed_mps=float(-(v @ n)) if reached else nan, time_to_contact_s=t if reached else nan,
        height_change_m=float(p[1]) if reached else nan, pitch_deg=s.pitch_deg, speed_mps=float(np.hypot(*v)),
        climb_deg=math.degrees(math.atan2(v[1], v[0])), thrust_total_N=thrust, battery_V=v_bat, drag=drag)


def solve_thrust(profile: VehicleProfile, s: ApproachSettings, speed_mps: float, drag: str = "rotor",
                 battery_V: float | None = None) -> float:
    """The thrust command giving normal speed speed_mps at contact with s's pitch and distance
    (bisection: more thrust, a faster contact), or nan when even full command falls short."""
    def v_at(cmd: float) -> float:
        pr = predict(profile, ApproachSettings(s.pitch_deg, cmd, s.distance_m, s.wall_alpha_deg, s.thrust_mode),
                     drag, battery_V)
        return pr.normal_speed_mps if pr.reached else -math.inf

    if v_at(FULL_COMMAND) < speed_mps:
        return math.nan
    lo, hi = 0.0, FULL_COMMAND
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if v_at(mid) < speed_mps else (lo, mid)
    return 0.5 * (lo + hi)


def solve_distance(profile: VehicleProfile, s: ApproachSettings, speed_mps: float, drag: str = "rotor",
                   battery_V: float | None = None) -> float:
    """The start distance giving normal speed speed_mps at contact with s's pitch and thrust, or nan
    when no distance in DISTANCE_RANGE_M does (the flight's terminal speed is below it)."""
    def v_at(d: float) -> float:
        pr = predict(profile, ApproachSettings(s.pitch_deg, s.thrust_cmd, d, s.wall_alpha_deg, s.thrust_mode),
                     drag, battery_V)
        return pr.normal_speed_mps if pr.reached else -math.inf

    lo, hi = DISTANCE_RANGE_M
    if v_at(lo) > speed_mps or v_at(hi) < speed_mps:
        return math.nan
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if v_at(mid) < speed_mps else (lo, mid)
    return 0.5 * (lo + hi)


def command_for_total_thrust(profile: VehicleProfile, total_N: float, mode: str = "raw",
                             battery_V: float | None = None) -> float:
    """The command whose four motors together make total_N (nan beyond full command)."""
    v_bat = profile.battery.voltage_loaded_V if battery_V is None else battery_V
    return command_for_thrust(profile.motors, total_N / 4.0, mode, v_bat)
