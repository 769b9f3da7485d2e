"""A trial's configuration: every field that defines one trial, its allowed ranges and its check.

`strategy` here overrides `core.strategy` (one place to choose it); every other maneuver setting
(gains, thresholds, approach pitch/thrust) lives in `core` (sim_harness.core.binding.CoreParams).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

from host_tools.errors import UsageError
from host_tools.names import SENSORS, STRATEGIES
from sim_harness.plants.approach import paper_approach, thrust_total_N
from sim_harness.plants.airframe import AIRFRAMES, FOOT_MU_MAX, THIGH_B_RANGE_NS_PER_M, THIGH_K_RANGE_N_PER_M
from sim_harness.plants.params_paper import TABLE_IV
from sim_harness.vehicles.profile import DEFAULT_VEHICLE, load_vehicle

if TYPE_CHECKING:  # pragma: no cover
    from sim_harness.core.binding import CoreParams

MODELS: tuple[str, ...] = ("multilink", "simplified")
TIES: tuple[str, ...] = ("paper", "cable-tie", "cable-tie-edgewise")
#: The body's contact with the wall: "corners" (the box's corners meet it, Kn, body_dn, body_mu) |
#: "none" (they pass through: the paper's model has the foot's contact only, Sec. III.C).
BODY_CONTACTS: tuple[str, ...] = ("corners", "none")

V0_RANGE_MPS = (0.05, 10.0)
ALPHA_RANGE_DEG = (-90.0, 90.0)
IMPACT_PITCH_RANGE_DEG = (0.0, 60.0)  # nose-down, the core's approachPitch range
DURATION_RANGE_S = (0.05, 30.0)
#: Table IV's (k_k [N/m], b_k [N s/m]): the simplified model's leg springs, as the thigh's.
TABLE_IV_THIGHS: tuple[tuple[float, float], ...] = tuple((row[0], row[1]) for row in TABLE_IV)


def wall_core(wall_alpha_deg: float, sensor: str = "mpu9250") -> "CoreParams":
    """The app's parameters with the approach the paper flew at this wall (Fig. 8, plants.approach.
    paper_approach: its pitch, and its raw thrust command carried as the force Foerster's map makes
    of it, which the app's adapter turns back into the command); the core's defaults on another wall.
    sensor: the IMU (its clip levels and detector default, CoreParams.for_sensor)."""
    # Deferred: importing the binding compiles the core at first use; a config alone needs no compiler.
    from sim_harness.core.binding import CoreParams

    s = paper_approach(wall_alpha_deg)
    if s is None:
        return CoreParams.for_sensor(sensor)
    return CoreParams.for_sensor(sensor, approachPitch_deg=s.pitch_deg, approachThrust_N=thrust_total_N(s.thrust_cmd))


@dataclass(frozen=True)
class TrialConfig:
    """Everything that defines one trial. SI units; angles in degrees where named so."""

    model: str = "multilink"  # "multilink" | "simplified"
    strategy: str = "flip-and-flap"  # "flip" | "flip-and-flap"; overrides core.strategy
    v0_mps: float = 2.0  # speed towards the wall (along its normal) at contact; the paper's "normal velocity"
    wall_alpha_deg: float = 0.0  # 0 vertical, < 0 overhanging (the paper's -30), 90 floor, -90 ceiling
    # The app's parameters; None: wall_core(wall_alpha_deg), the paper's approach at its walls. Read
    # them through approach_core(), which puts the strategy and the impact pitch in.
    core: "CoreParams | None" = None
    seed: int = 0
    # Nose-down pitch flown into the wall; None: the wall_core's (Fig. 8: 30 deg at 0, 25 deg at -30).
    impact_pitch_deg: float | None = None
    adhesion_N: float = 1.0  # pull-off capacity of each landing leg's magnet (paper Sec. V: "about 1 N")
    # Coulomb friction coefficient of the held foot on the wall; None: the airframe's (airframe.Contact.foot_mu,
    # inf: no limit, the paper's hypothesis d); math.inf: no limit
    foot_mu: float | None = None
    # First-order motor lags while the thrust rises and while it falls (the spin-down after the cut)
    # [s]; defaults from CrazyS's Crazyflie 2 model (airframe.Rotors, where their sources are).
    motor_tau_up_s: float = 0.0125
    motor_tau_down_s: float = 0.025
    thrust_scale: float = 1.0  # battery state: thrust = scale * map(command)
    imu_noise_scale: float = 1.0  # x datasheet noise densities (0: the samples repeat and the core aborts, sensor_stuck)
    imu_bias_scale: float = 1.0  # x our residual-bias sigmas (imu.py)
    leg_stiffness_scale: float = 1.0  # x every joint's k (and b: the impedance scales as a whole); not the thigh's slide
    # The thigh's axial spring k_k [N/m] and damper b_k [N s/m]; k None: the airframe's (multilink: rigid,
    # airframe.RIGID_THIGH_K_N_PER_M with its damper; simplified: its leg spring, Table IV's first
    # group). With k given, b None is 0 (Table IV's first group has none); b needs k. The simplified
    # model's one leg spring is this thigh's, so it takes these too.
    thigh_k_N_per_m: float | None = None
    thigh_b_Ns_per_m: float | None = None
    contact_scale: float = 1.0  # x the wall contacts' stiffness Kn and dampers (foot held, body)
    # The tie's root hinge j3: "paper" (Sec. IV.C's k3, b3, which lock it) | "cable-tie" (the tie's
    # own bending, airframe.CableTie); tie_stiffness_scale then scales that hinge's k and b.
    tie: str = "paper"
    tie_stiffness_scale: float = 1.0
    # The body's contact with the wall (BODY_CONTACTS): the bottom of the swing's corner contact is
    # the crowbar that levers the foot off (issue 21); "none" brackets it from the other side.
    body_contact: str = "corners"
    # The magnet's peel factor (capacity lost per newton of shear) and its gap falloff length [m];
    # None: the airframe's (0.6 from the disc's geometry; 1.5 mm, its thickness). Unmeasured both.
    magnet_peel: float | None = None
    magnet_falloff_m: float | None = None
    duration_s: float = 4.0  # simulated time after the start command (settling needs ~2 s after contact)
    # sim_harness.plants.airframe.AIRFRAMES: "crazyflie42" one landing leg; "crazyflie42-four-legs" the
    # paper's four, the front pair landing; "paper" Sec. IV.C's masses (they double-count the leg)
    airframe: str = "crazyflie42"
    contact_law: str = "held"  # "held" | "printed" (airframe.Contact.law)
    thrust_model: str = "motors"  # "motors": thrust at the rotors; "paper_torque": tau = 0.5 L_b F_t
    # "app-config": what firmware_app/app-config builds (sensors/motors.py) | "linear" (battery-compensated,
    # THRUST_MAX 0.12 N) | "foerster" (raw PWM, Foerster 2015)
    thrust_map: str = "app-config"
    simplified_variant: str = "consistent"  # model="simplified": "consistent" | "paper" (Eqs. 1-2 as printed)
    approach_s: float = 0.8  # free flight from the start command to the foot's contact (> core.armDelay_s)
    # The vehicle profile (sim_harness/vehicles: a built-in name or a file): its IMU flies here; its
    # airframe, motors and thrust map come in through vehicles.apply.trial_overrides.
    vehicle: str = DEFAULT_VEHICLE
    # The cut watch (ffCoreWatch) on every 1 kHz IMU sample cuts the motors within 1 ms of the
    # detection, as the firmware's controller hook does; False: the 100 Hz core's cut alone.
    cut_watch: bool = True
    # The IMU (host_tools.names.SENSORS): the CF2.0's MPU-9250 or the CF2.1's BMI088 (sensors/imu.py);
    # overrides core.sensor (its clip levels); core's threshold stays as given (CoreParams.for_sensor
    # gives that sensor's default).
    sensor: str = "mpu9250"

    def approach_pitch_deg(self) -> float:
        """The nose-down pitch flown into the wall [deg]: impact_pitch_deg, or the wall's default."""
        if self.impact_pitch_deg is not None:
            return self.impact_pitch_deg
        return float(wall_core(self.wall_alpha_deg).approachPitch_deg)

    def approach_core(self) -> "CoreParams":
        """The core's parameters this trial flies: core (or the wall's) with the strategy and the
        impact pitch (one knob for the setpoint and the starting attitude)."""
        base = self.core if self.core is not None else wall_core(self.wall_alpha_deg, self.sensor)
        return replace(base, strategy=self.strategy, approachPitch_deg=self.approach_pitch_deg(), sensor=self.sensor)

    def validate(self) -> None:
        """Raise UsageError naming the first bad field and its allowed range."""
        if self.model not in MODELS:
            raise UsageError(f"model must be one of {', '.join(MODELS)}, got {self.model!r}")
        if self.strategy not in STRATEGIES:
            raise UsageError(f"strategy must be one of {', '.join(STRATEGIES)}, got {self.strategy!r}")
        _check_range("v0_mps", self.v0_mps, *V0_RANGE_MPS, "m/s")
        _check_range("wall_alpha_deg", self.wall_alpha_deg, *ALPHA_RANGE_DEG, "deg")
        if self.impact_pitch_deg is not None:
            _check_range("impact_pitch_deg", self.impact_pitch_deg, *IMPACT_PITCH_RANGE_DEG, "deg")
        _check_range("adhesion_N", self.adhesion_N, 0.0, 100.0, "N")
        if self.foot_mu is not None and self.foot_mu != math.inf:
            ok = isinstance(self.foot_mu, numbers.Real) and not isinstance(self.foot_mu, bool)
            if not ok or not (0.0 <= self.foot_mu <= FOOT_MU_MAX):
                raise UsageError(f"foot_mu must be in [0, {FOOT_MU_MAX:g}] or inf (no limit), got {self.foot_mu!r}")
            if self.model != "multilink" or self.contact_law != "held":
                raise UsageError(f"foot_mu: the friction limit belongs to the multilink model's held contact law, "
                                 f"not to model {self.model} with contact_law {self.contact_law}")
        _check_range("motor_tau_up_s", self.motor_tau_up_s, 0.001, 1.0, "s")
        _check_range("motor_tau_down_s", self.motor_tau_down_s, 0.001, 1.0, "s")
        _check_range("thrust_scale", self.thrust_scale, 0.0, 2.0, "")
        _check_range("imu_noise_scale", self.imu_noise_scale, 0.0, 100.0, "")
        _check_range("imu_bias_scale", self.imu_bias_scale, 0.0, 100.0, "")
        _check_range("leg_stiffness_scale", self.leg_stiffness_scale, 0.01, 100.0, "")
        _check_range("contact_scale", self.contact_scale, 0.01, 100.0, "")
        if self.tie not in TIES:
            raise UsageError(f"tie must be one of {', '.join(TIES)}, got {self.tie!r}")
        _check_range("tie_stiffness_scale", self.tie_stiffness_scale, 0.01, 100.0, "")
        if self.magnet_peel is not None:
            _check_range("magnet_peel", self.magnet_peel, 0.0, 2.0, "")
        if self.magnet_falloff_m is not None:
            _check_range("magnet_falloff_m", self.magnet_falloff_m, 1e-5, 0.1, "m")
        if self.body_contact not in BODY_CONTACTS:
            raise UsageError(f"body_contact must be one of {', '.join(BODY_CONTACTS)}, got {self.body_contact!r}")
        if self.model != "multilink" and self.body_contact != "corners":
            raise UsageError(f"body_contact: the body's wall contact belongs to the multilink chain, not to model {self.model}")
        if self.model != "multilink" and (self.tie != "paper" or self.tie_stiffness_scale != 1.0):
            raise UsageError(f"tie: the tie's hinge belongs to the multilink chain, not to model {self.model}")
        if self.thigh_k_N_per_m is not None:
            lo, hi = THIGH_K_RANGE_N_PER_M
            _check_range("thigh_k_N_per_m", self.thigh_k_N_per_m, max(lo, 1e-3), hi, "N/m")
        if self.thigh_b_Ns_per_m is not None:
            if self.thigh_k_N_per_m is None:
                # The rigid stand-in's damper belongs to it; a damper alone on it would mean nothing.
                raise UsageError("thigh_b_Ns_per_m needs thigh_k_N_per_m (the thigh is rigid unless its spring is given)")
            _check_range("thigh_b_Ns_per_m", self.thigh_b_Ns_per_m, *THIGH_B_RANGE_NS_PER_M, "N s/m")
        _check_range("duration_s", self.duration_s, *DURATION_RANGE_S, "s")
        _check_range("approach_s", self.approach_s, 0.02, 5.0, "s")
        if not isinstance(self.seed, numbers.Integral) or isinstance(self.seed, bool) or self.seed < 0:
            raise UsageError(f"seed must be a non-negative integer, got {self.seed!r}")
        if self.sensor not in SENSORS:
            raise UsageError(f"sensor must be one of {', '.join(SENSORS)}, got {self.sensor!r}")
        if not isinstance(self.cut_watch, bool):
            raise UsageError(f"cut_watch must be true or false, got {self.cut_watch!r}")
        if self.contact_law not in ("held", "printed"):
            raise UsageError(f"contact_law must be 'held' or 'printed', got {self.contact_law!r}")
        if self.thrust_model not in ("motors", "paper_torque"):
            raise UsageError(f"thrust_model must be 'motors' or 'paper_torque', got {self.thrust_model!r}")
        if self.simplified_variant not in ("consistent", "paper"):
            raise UsageError(f"simplified_variant must be 'consistent' or 'paper', got {self.simplified_variant!r}")
        if self.model == "simplified" and self.wall_alpha_deg != 0.0:
            raise UsageError(f"model simplified: Eqs. 1-8 hold for a vertical wall only; wall_alpha_deg must be 0, "
                             f"got {self.wall_alpha_deg} (use the multilink model)")
        if self.thrust_map not in ("app-config", "linear", "foerster"):
            raise UsageError(f"thrust_map must be 'app-config', 'linear' or 'foerster', got {self.thrust_map!r}")
        if self.airframe not in AIRFRAMES:
            raise UsageError(f"airframe must be one of {', '.join(sorted(AIRFRAMES))}, got {self.airframe!r}")
        load_vehicle(self.vehicle)  # a missing or bad profile is one line naming its file and field


def _check_range(name: str, value: Any, lo: float, hi: float, unit: str) -> None:
    ok = isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or not (lo <= value <= hi):
        u = f" {unit}" if unit else ""
        raise UsageError(f"{name} must be in [{lo}, {hi}]{u}, got {value!r}")
