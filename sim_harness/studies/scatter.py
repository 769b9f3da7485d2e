"""Trial-to-trial scatter: the stated distributions of the impact conditions and the vehicle,
and the trial model's nominal values they apply to."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Sequence, Union

import numpy as np

from host_tools.errors import UsageError
from sim_harness.trial.config import TrialConfig
from sim_harness.vehicles.profile import DEFAULT_VEHICLE, load_vehicle

@dataclass(frozen=True)
class Fixed:
    """Always `value` (turns a scatter source off)."""

    value: float

    def sample(self, rng: np.random.Generator) -> float:
        return float(self.value)

    def describe(self) -> dict[str, Any]:
        return {"dist": "fixed", "value": self.value}


@dataclass(frozen=True)
class Normal:
    """Normal(mean, std) truncated to [lo, hi] by redrawing (at most 64 times, then clipped)."""

    mean: float
    std: float
    lo: float = -math.inf
    hi: float = math.inf

    def sample(self, rng: np.random.Generator) -> float:
        for _ in range(64):
            x = float(rng.normal(self.mean, self.std))
            if self.lo <= x <= self.hi:
                return x
        return float(min(max(x, self.lo), self.hi))

    def describe(self) -> dict[str, Any]:
        d: dict[str, Any] = {"dist": "normal", "mean": self.mean, "std": self.std}
        if math.isfinite(self.lo):
            d["lo"] = self.lo
        if math.isfinite(self.hi):
            d["hi"] = self.hi
        return d


@dataclass(frozen=True)
class Uniform:
    lo: float
    hi: float

    def sample(self, rng: np.random.Generator) -> float:
        return float(rng.uniform(self.lo, self.hi))

    def describe(self) -> dict[str, Any]:
        return {"dist": "uniform", "lo": self.lo, "hi": self.hi}


@dataclass(frozen=True)
class LogNormal:
    """exp(Normal(ln median, sigma)): a positive scale factor with the given median."""

    median: float
    sigma: float

    def sample(self, rng: np.random.Generator) -> float:
        return float(self.median * math.exp(rng.normal(0.0, self.sigma)))

    def describe(self) -> dict[str, Any]:
        return {"dist": "lognormal", "median": self.median, "sigma": self.sigma}


Dist = Union[Fixed, Normal, Uniform, LogNormal]


@dataclass(frozen=True)
class Scatter:
    """Trial-to-trial scatter of the impact conditions and the vehicle.

    Offsets add to the grid point's nominal value, factors multiply the
    trial model's default, scales are passed to the trial as they are.
    Draws happen in field order from one generator per trial.
    """

    # Speed control of a hand-tuned approach (paper: "gradually increasing the speed"): +-0.1 m/s.
    v0_offset_mps: Dist = Normal(0.0, 0.1, lo=-0.3, hi=0.3)
    # Approach pitch at the impact: the attitude loop holds 30 deg within a few degrees.
    impact_pitch_offset_deg: Dist = Normal(0.0, 3.0, lo=-9.0, hi=9.0)
    # Magnet pull-off capacity ("approximately 1 N"): whiteboard, paint and tilt spread it.
    adhesion_factor: Dist = Normal(1.0, 0.15, lo=0.5, hi=1.5)
    # Motor spin-up time constant, unit to unit and with propeller wear.
    motor_tau_factor: Dist = Uniform(0.8, 1.25)
    # Battery state: thrust available from a full to a tired pack under load.
    thrust_scale: Dist = Uniform(0.85, 1.0)
    # IMU noise density relative to the datasheet figure, unit to unit.
    imu_noise_scale: Dist = LogNormal(1.0, 0.3)
    # IMU bias relative to the model's nominal bias (0: calibrated out, 2: twice).
    imu_bias_scale: Dist = Uniform(0.0, 2.0)

    @classmethod
    def none(cls) -> "Scatter":
        """No scatter: every trial at the nominal conditions (noise still seeded per trial)."""
        return cls(
            v0_offset_mps=Fixed(0.0),
            impact_pitch_offset_deg=Fixed(0.0),
            adhesion_factor=Fixed(1.0),
            motor_tau_factor=Fixed(1.0),
            thrust_scale=Fixed(1.0),
            imu_noise_scale=Fixed(1.0),
            imu_bias_scale=Fixed(1.0),
        )

    def without(self, names: Sequence[str]) -> "Scatter":
        """This scatter with the named sources held at their nominal value (as in Scatter.none())."""
        known = [f.name for f in dataclasses.fields(self)]
        for n in names:
            if n not in known:
                raise UsageError(f"scatter: unknown source {n!r} (one of {', '.join(known)})")
        off = Scatter.none()
        return dataclasses.replace(self, **{n: getattr(off, n) for n in names})

    def describe(self) -> dict[str, Any]:
        how = {
            "v0_offset_mps": "v0_mps = v_nominal_mps + x (at least 0.05 m/s)",
            "impact_pitch_offset_deg": "impact_pitch_deg = nominal + x",
            "adhesion_factor": "adhesion_N = nominal * x",
            "motor_tau_factor": "motor_tau_up_s and motor_tau_down_s = nominal * x",
            "thrust_scale": "thrust_scale = x",
            "imu_noise_scale": "imu_noise_scale = x",
            "imu_bias_scale": "imu_bias_scale = x",
        }
        return {f.name: {**getattr(self, f.name).describe(), "applies": how[f.name]}
                for f in dataclasses.fields(self)}


@dataclass(frozen=True)
class Nominal:
    """The trial model's nominal values the scatter is applied to."""

    impact_pitch_deg: float | None  # None: each wall's (trial.config.wall_core: the paper's approach)
    adhesion_N: float
    motor_tau_up_s: float
    motor_tau_down_s: float
    duration_s: float
    vehicle: str = DEFAULT_VEHICLE  # the profile every trial flies (sim_harness/vehicles)

    @classmethod
    def from_trial_defaults(cls, vehicle: str = DEFAULT_VEHICLE) -> "Nominal":
        """The defaults of sim_harness.trial.run.TrialConfig (one source of truth), the motor lag
        the vehicle's (cf20's is TrialConfig's)."""
        defaults = {f.name: f.default for f in dataclasses.fields(TrialConfig)}
        return cls(
            impact_pitch_deg=defaults["impact_pitch_deg"],
            adhesion_N=float(defaults["adhesion_N"]),
            motor_tau_up_s=float(load_vehicle(vehicle).motors.tau_up_s),
            motor_tau_down_s=float(load_vehicle(vehicle).motors.tau_down_s),
            duration_s=float(defaults["duration_s"]),
            vehicle=vehicle,
        )

    def pitch_deg(self, wall_alpha_deg: float) -> float:
        """The nominal impact pitch at this wall [deg]."""
        if self.impact_pitch_deg is not None:
            return self.impact_pitch_deg
        return TrialConfig(wall_alpha_deg=wall_alpha_deg).approach_pitch_deg()
