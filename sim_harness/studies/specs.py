"""Trial specs: one trial fully determined from its point, index and seed, and how it runs.

A trial's random draws and its simulation seed come from
``numpy.random.SeedSequence(seed, spawn_key=(*point.seed_key, trial_index, stream))``;
nothing depends on the job count or the order trials finish in.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from host_tools.errors import UsageError
from host_tools.names import OUTCOMES
from sim_harness.studies.grid import SweepPoint
from sim_harness.studies.scatter import Nominal, Scatter
from sim_harness.trial.config import MODELS, TrialConfig, wall_core
from sim_harness.sensors.motors import resolve_thrust_map
from sim_harness.trial.run import run_trial
from sim_harness.vehicles.apply import trial_overrides
from sim_harness.vehicles.profile import DEFAULT_VEHICLE, load_vehicle

__all__ = ["MODELS", "OUTCOMES", "ERROR_OUTCOME", "TrialSpec", "TrialOutcome", "TrialFn", "trial_seeds",
           "make_spec", "trial_config", "validate_spec", "run_spec"]

# A trial whose simulation raised is kept as its own outcome so a sweep of
# thousands never dies on one bad trial, and the summary counts it.
ERROR_OUTCOME = "error"


@dataclass(frozen=True)
class TrialSpec:
    """One trial, fully determined: what run_trial gets, in the sweep's terms."""

    point: SweepPoint
    trial_index: int
    seed: int
    v0_mps: float
    impact_pitch_deg: float
    adhesion_N: float
    motor_tau_up_s: float
    motor_tau_down_s: float
    thrust_scale: float
    imu_noise_scale: float
    imu_bias_scale: float
    duration_s: float
    vehicle: str = DEFAULT_VEHICLE


@dataclass(frozen=True)
class TrialOutcome:
    outcome: str
    reason: str
    metrics: Mapping[str, float]


TrialFn = Callable[[TrialSpec], TrialOutcome]


def trial_seeds(seed: int, seed_key: Sequence[int], trial_index: int) -> tuple[np.random.Generator, int]:
    """(generator for the scatter draws, integer seed for the simulation) of one trial."""
    key = (*seed_key, trial_index)
    draws = np.random.SeedSequence(seed, spawn_key=(*key, 0))
    sim = np.random.SeedSequence(seed, spawn_key=(*key, 1))
    return np.random.default_rng(draws), int(sim.generate_state(1, np.uint32)[0])


def make_spec(point: SweepPoint, trial_index: int, seed: int, scatter: Scatter,
              nominal: Nominal) -> TrialSpec:
    rng, sim_seed = trial_seeds(seed, point.seed_key, trial_index)
    dv = scatter.v0_offset_mps.sample(rng)
    dpitch = scatter.impact_pitch_offset_deg.sample(rng)
    adhesion = scatter.adhesion_factor.sample(rng)
    tau = scatter.motor_tau_factor.sample(rng)
    thrust = scatter.thrust_scale.sample(rng)
    noise = scatter.imu_noise_scale.sample(rng)
    bias = scatter.imu_bias_scale.sample(rng)
    return TrialSpec(
        point=point,
        trial_index=trial_index,
        seed=sim_seed,
        v0_mps=max(0.05, point.v_nominal_mps + dv),
        impact_pitch_deg=nominal.pitch_deg(point.wall_alpha_deg) + dpitch,
        adhesion_N=nominal.adhesion_N * adhesion,
        motor_tau_up_s=nominal.motor_tau_up_s * tau,
        motor_tau_down_s=nominal.motor_tau_down_s * tau,
        thrust_scale=thrust,
        imu_noise_scale=noise,
        imu_bias_scale=bias,
        duration_s=nominal.duration_s,
        vehicle=nominal.vehicle,
    )


def trial_config(spec: TrialSpec) -> TrialConfig:
    """The sim_harness.trial.run.TrialConfig of a spec."""
    # Imported here: the binding compiles the core at first import, which the test doubles never need.
    from sim_harness.core.binding import lib

    profile = load_vehicle(spec.vehicle)
    p = spec.point
    changes: dict[str, Any] = {"strategy": p.strategy, "kp": p.kp, "kd": p.kd}
    if p.impact_acc_g is not None:
        changes["impactAcc_g"] = p.impact_acc_g
    core = dataclasses.replace(wall_core(p.wall_alpha_deg, profile.imu.model), **changes)
    vehicle = trial_overrides(profile, float(lib.ffAdapterThrustCommandFromN(core.approachThrust_N)),
                              resolve_thrust_map(TrialConfig.thrust_map))
    return TrialConfig(
        vehicle=spec.vehicle,
        airframe=vehicle["airframe"],
        sensor=vehicle["sensor"],
        model=p.model,
        strategy=p.strategy,
        v0_mps=spec.v0_mps,
        wall_alpha_deg=p.wall_alpha_deg,
        core=core,
        seed=spec.seed,
        impact_pitch_deg=spec.impact_pitch_deg,
        adhesion_N=spec.adhesion_N,
        motor_tau_up_s=spec.motor_tau_up_s,
        motor_tau_down_s=spec.motor_tau_down_s,
        thrust_scale=spec.thrust_scale * vehicle["thrust_scale"],
        imu_noise_scale=spec.imu_noise_scale,
        imu_bias_scale=spec.imu_bias_scale,
        leg_stiffness_scale=p.leg_stiffness_scale,
        duration_s=spec.duration_s,
    )


def validate_spec(spec: TrialSpec) -> None:
    """The checks run_trial would make, without simulating: UsageError naming point and field."""
    from sim_harness.core.binding import config_from_params  # compiles the core: see trial_config

    try:
        cfg = trial_config(spec)
        cfg.validate()
        config_from_params(cfg.approach_core())
    except UsageError as exc:
        p = spec.point
        raise UsageError(f"point {p.index} ({p.strategy}, wall {p.wall_alpha_deg:g} deg, "
                         f"{p.v_nominal_mps:g} m/s) trial {spec.trial_index}: {exc}") from None


def run_spec(spec: TrialSpec) -> TrialOutcome:
    """The real trial: sim_harness.trial.run.run_trial without recording."""
    res = run_trial(trial_config(spec), record=False)
    return TrialOutcome(str(res.outcome), str(res.reason), dict(res.metrics))
