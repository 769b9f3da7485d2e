"""Simulated logs of known truth for the calibration estimators: a vehicle at rest, a hover with
command steps, a hover with the motor-cut probe (docs/vehicles.md, "Validation").

The sensor is simulated as the physics has it, not by the trial loop's shortcut: white noise of
the datasheet density and the true signal at HI_HZ through the sensor's first-order low-pass,
sampled at the read rate, biased, quantized to the range's LSB and filtered by the firmware's lpf2p
(sensors/imu.py). The motors: each a first-order lag, spin-up and spin-down apart, on the profile's
raw thrust map. Only the truth each estimator recovers is known; nothing is fitted.
"""

from __future__ import annotations

import math

import numpy as np

from host_tools.logs.flightlog import FlightLog
from sim_harness.plants.airframe import G_MPS2
from sim_harness.sensors.imu import lpf2p_reference
from sim_harness.vehicles.estimate import first_order
from sim_harness.vehicles.profile import VehicleProfile
from sim_harness.vehicles.thrust import command_for_thrust, motor_thrust_N

HI_HZ = 8000.0  # the sensor's analogue side, simulated 8x faster than the 1 kHz read


def sense(p: VehicleProfile, true_acc_g: np.ndarray, true_gyro_dps: np.ndarray, rng: np.random.Generator,
          acc_bias_g: np.ndarray | None = None, gyro_bias_dps: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(acc [n, 3], gyro [n, 3]) as the firmware logs them at the read rate from true signals at HI_HZ."""
    imu = p.imu
    step = int(round(HI_HZ / imu.read_hz))
    out = []
    for true, d, hw, fw, rng_full, bias in (
            (true_acc_g, imu.acc_noise_density_g_per_rthz, imu.acc_hw_lpf_hz, imu.acc_fw_lpf_hz, imu.acc_range_g,
             acc_bias_g),
            (true_gyro_dps, imu.gyro_noise_density_dps_per_rthz, imu.gyro_hw_lpf_hz, imu.gyro_fw_lpf_hz,
             imu.gyro_range_dps, gyro_bias_dps)):
        noisy = true + rng.normal(0.0, d * math.sqrt(HI_HZ / 2.0), true.shape)  # one-sided density d
        cols = []
        for i in range(3):
            sampled = first_order(noisy[:, i], 1.0 / HI_HZ, hw)[::step]
            if bias is not None:
                sampled = sampled + bias[i]
            lsb = rng_full / 32768.0
            sampled = np.clip(np.round(sampled / lsb), -32768, 32767) * lsb
            cols.append(lpf2p_reference(sampled, imu.read_hz, fw))
        out.append(np.column_stack(cols))
    return out[0], out[1]


def _imu_block(p: VehicleProfile, t_hi: np.ndarray, acc: np.ndarray, gyro: np.ndarray) -> dict:
    step = int(round(HI_HZ / p.imu.read_hz))
    t = t_hi[::step]
    return {"t_s": t, **{f"acc.{a}": acc[:, i] for i, a in enumerate("xyz")},
            **{f"gyro.{a}": gyro[:, i] for i, a in enumerate("xyz")}}


def rest_log(p: VehicleProfile, duration_s: float = 10.0, seed: int = 0) -> FlightLog:
    """The vehicle standing level and still; gyro biases of 0.2, -0.1, 0.05 deg/s."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, duration_s, 1.0 / HI_HZ)
    acc = np.tile([0.0, 0.0, 1.0], (t.size, 1))
    gyro = np.zeros((t.size, 3))
    a, g = sense(p, acc, gyro, rng, gyro_bias_dps=np.array([0.2, -0.1, 0.05]))
    return FlightLog.from_blocks({"imu": _imu_block(p, t, a, g)}, source="synthetic")


def hover_command(p: VehicleProfile) -> float:
    """The raw command whose four motors hold the weight at the profile's loaded battery voltage."""
    w = p.airframe.mass_kg * G_MPS2
    return command_for_thrust(p.motors, w / 4.0, "raw", p.battery.voltage_loaded_V)


def motor_forces_N(p: VehicleProfile, cmd_hi: np.ndarray, tau_up_s: float, tau_down_s: float) -> np.ndarray:
    """Per-motor thrust [N] at HI_HZ: the static map at each command, lagged up and down apart."""
    f_cmd = np.array([motor_thrust_N(p.motors, c, "raw", p.battery.voltage_loaded_V) for c in cmd_hi])
    k_up, k_dn = 1.0 - math.exp(-1.0 / (HI_HZ * tau_up_s)), 1.0 - math.exp(-1.0 / (HI_HZ * tau_down_s))
    f = np.empty_like(f_cmd)
    acc = float(f_cmd[0])
    for i, target in enumerate(f_cmd):
        acc += (k_up if target > acc else k_dn) * (float(target) - acc)
        f[i] = acc
    return f


def hover_steps_log(p: VehicleProfile, tau_s: float, duration_s: float = 20.0, seed: int = 0,
                    log_hz: float = 500.0, step_cmd: float = 4000.0) -> FlightLog:
    """Hover with the collective command stepped +-step_cmd about the hover command every 0.2-0.6 s
    (a vehicle climbing and sinking a little), motors lagging with tau_s; logged at log_hz as
    Bitcraze's param_est flights are (controller.cmd_thrust, controller.accelz)."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, duration_s, 1.0 / HI_HZ)
    u_h = hover_command(p)
    cmd = np.full(t.size, u_h)
    edge = 0.5
    while edge < duration_s:
        nxt = edge + rng.uniform(0.2, 0.6)
        cmd[(t >= edge) & (t < nxt)] = u_h + step_cmd * rng.choice([-1.0, 0.0, 1.0])
        edge = nxt
    f = motor_forces_N(p, cmd, tau_s, tau_s)
    az = 4.0 * f / (p.airframe.mass_kg * G_MPS2)
    acc = np.column_stack([np.zeros_like(az), np.zeros_like(az), az])
    a, _ = sense(p, acc, np.zeros_like(acc), rng)
    t_imu = t[:: int(round(HI_HZ / p.imu.read_hz))]
    every = int(round(p.imu.read_hz / log_hz))
    i_log = np.arange(0, t_imu.size, every)
    i_cmd = np.searchsorted(t, t_imu[i_log])
    return FlightLog.from_blocks({"paramEst": {"t_s": t_imu[i_log], "controller.cmd_thrust": cmd[i_cmd],
                                               "controller.accelz": a[i_log, 2]}}, source="synthetic")


def probe_log(p: VehicleProfile, tau_down_s: float, tau_up_s: float, cut_s: float = 0.040, seed: int = 0,
              duration_s: float = 3.0, t_cut_s: float = 2.0) -> FlightLog:
    """Hover, then the probe: every motor to 0 for cut_s at t_cut_s, then back to the hover command;
    motor.m1..m4 and acc.* / gyro.* at the read rate (the uSD deck at 1 kHz)."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, duration_s, 1.0 / HI_HZ)
    cmd = np.full(t.size, hover_command(p))
    cmd[(t >= t_cut_s) & (t < t_cut_s + cut_s)] = 0.0
    f = motor_forces_N(p, cmd, tau_up_s, tau_down_s)
    az = 4.0 * f / (p.airframe.mass_kg * G_MPS2)
    acc = np.column_stack([np.zeros_like(az), np.zeros_like(az), az])
    a, g = sense(p, acc, np.zeros_like(acc), rng)
    block = _imu_block(p, t, a, g)
    i = np.searchsorted(t, block["t_s"])
    block.update({f"motor.m{k}": np.round(cmd[i]) for k in range(1, 5)})
    return FlightLog.from_blocks({"imu": block}, source="synthetic")
