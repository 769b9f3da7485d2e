"""A profile onto the simulation: the one place a VehicleProfile becomes TrialConfig values and the
IMU model's parameters (docs/vehicles.md, "In the simulation")."""

from __future__ import annotations

from typing import Any

from host_tools.errors import UsageError
from host_tools.thrust import foerster_thrust_N
from sim_harness.plants.airframe import airframe_by_name
from sim_harness.sensors.imu import ImuParams
from sim_harness.vehicles.profile import VehicleProfile
from sim_harness.vehicles.thrust import motor_thrust_N


def trial_overrides(p: VehicleProfile, approach_cmd: float, thrust_map: str) -> dict[str, Any]:
    """TrialConfig fields the profile sets, for a trial whose approach command is approach_cmd
    (0..65535) under the sim's resolved thrust_map ("foerster": raw PWM, "linear": compensated).
    The plant flies its chain's masses: a profile whose mass differs from them by more than half a
    gram (a weighed vehicle) is refused rather than flown as another."""
    problem = chain_mass_problem(p)
    if problem is not None:
        raise UsageError(f"--vehicle {p.origin}: {problem}")
    return {
        "airframe": p.airframe.chain,
        "motor_tau_up_s": p.motors.tau_up_s,
        "motor_tau_down_s": p.motors.tau_down_s,
        "sensor": p.imu.model,
        "thrust_scale": raw_thrust_scale(p, approach_cmd) if thrust_map == "foerster" else 1.0,
    }


def chain_mass_problem(p: VehicleProfile) -> str | None:
    """Why the plant cannot fly the profile's mass (None: it can): it flies its chain's masses, and a
    profile more than half a gram off them (a weighed vehicle) would be flown as another."""
    chain_kg = airframe_by_name(p.airframe.chain).total_mass_kg
    if abs(p.airframe.mass_kg - chain_kg) <= 5e-4:
        return None
    return (f"airframe.mass_kg {p.airframe.mass_kg:g} kg differs from its chain {p.airframe.chain!r} ({chain_kg:g} kg), "
            "whose masses the plant flies; no chain of that mass exists yet (sim_harness/plants/airframe.py)")


def raw_thrust_scale(p: VehicleProfile, cmd: float) -> float:
    """The sim's raw-PWM map is Foerster's shape (csrc/loop.c); another map is flown as Foerster's
    scaled to agree with it at the approach command (at the profile's loaded battery voltage).
    Exact for cf20; for a motor-voltage fit it holds at that command only (docs/vehicles.md gives
    the spread over the flap's commands)."""
    if p.motors.thrust_map == "pwm-quadratic" and p.motors.thrust_coefficients == _FOERSTER:
        return 1.0
    return motor_thrust_N(p.motors, cmd, "raw", p.battery.voltage_loaded_V) / foerster_thrust_N(float(cmd))


_FOERSTER = (float(foerster_thrust_N(0.0)), 1.032633e-6, 2.130295e-11)


def imu_params(p: VehicleProfile) -> ImuParams:
    """The IMU model's parameters from the profile's values (for cf20 they are ImuParams' defaults:
    a test checks it). The BMI088's 1.6 kHz accelerometer read at 1 kHz is the IMU model's to add
    (sensors/imu.py); until then the bmi088 profile flies its bandwidths, ranges and noise."""
    i = p.imu
    return ImuParams(
        acc_hw_hz=i.acc_hw_lpf_hz, gyro_hw_hz=i.gyro_hw_lpf_hz, acc_fw_hz=i.acc_fw_lpf_hz, gyro_fw_hz=i.gyro_fw_lpf_hz,
        acc_clip_g=i.acc_range_g, gyro_clip_dps=i.gyro_range_dps,
        acc_noise_density_g=i.acc_noise_density_g_per_rthz, gyro_noise_density_dps=i.gyro_noise_density_dps_per_rthz,
        acc_bias_sigma_g=i.acc_bias_sigma_g, gyro_bias_sigma_dps=i.gyro_bias_sigma_dps,
        acc_odr_hz=i.acc_odr_hz, name=i.model,
    )
