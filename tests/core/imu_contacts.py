"""Wall contacts as the firmware hands them to the core, through the project's IMU model.

The chain of sim_harness/sensors/imu.py (firmware_samples) per axis: the true specific force -> the
IMU's first order hardware low-pass (the MPU-9250's 41 Hz by default, the BMI088's 145 Hz; on a
0.1 ms grid, as the plant advances it) -> 1 kHz read + datasheet white noise -> clip at full scale
and round to the 16-bit register -> the firmware's 2-pole low-pass at 30 Hz -> every 10th sample
to the core. The contact is
sim_harness.sensors.contact.wall_contact: a half-sine push along body -x (the leg line) that
removes the radial speed v0 cos(pitch) in `contact_s`, during an approach at 30 deg nose-down by
default.
"""

from __future__ import annotations


import numpy as np

from sim_harness.sensors.contact import CONTACT_AT_MS, wall_contact
from sim_harness.sensors.imu import MPU9250, ImuParams, firmware_samples, lpf2p_reference

IMU = MPU9250
FINE = 10  # 0.1 ms steps per 1 kHz sample
RAW_HZ = 1000
DECIM = 10
CONTACT_AT_SAMPLE = CONTACT_AT_MS  # the 1 kHz sample at which the contact tick's window starts
APPROACH_PITCH_DEG = 30.0


def firmware_acc(acc_true_fine: np.ndarray, rng: np.random.Generator | None, decim: int = DECIM,
                 imu: ImuParams = MPU9250) -> np.ndarray:
    """(n * FINE, 3) true specific force [g] -> every decim-th firmware sample: the core's 100 Hz
    samples (n / 10, 3) [g] by default, the watch's 1 kHz stream with decim 1."""
    fw, _ = firmware_samples(acc_true_fine, np.zeros_like(acc_true_fine), RAW_HZ * FINE, imu, rng)
    return fw[decim - 1::decim]


def contact(v0_mps: float, contact_s: float, offset_ms: float, seed: int | None = 0,
            n_samples: int = 1200, pitch_deg: float = APPROACH_PITCH_DEG, decim: int = DECIM,
            imu: ImuParams = MPU9250) -> tuple[np.ndarray, int]:
    """(acc at 100 Hz, index of the first 100 Hz sample whose 10 ms window holds the contact); with
    decim 1: (acc at 1 kHz, index of the 1 kHz sample whose millisecond holds the contact's start).
    The contact: sim_harness.sensors.contact.wall_contact."""
    acc, first_ms = wall_contact(v0_mps, contact_s, offset_ms, pitch_deg, n_samples)
    rng = None if seed is None else np.random.default_rng(seed)
    # 100 Hz sample k is 1 kHz sample 10 k + 9: it closes the window of samples 10 k .. 10 k + 9
    if decim == 1:
        return firmware_acc(acc, rng, 1, imu), first_ms
    return firmware_acc(acc, rng, imu=imu), CONTACT_AT_SAMPLE // DECIM


def firmware_gyro_still(n_ticks: int, seed: int | None = 0, decim: int = DECIM) -> np.ndarray:
    """A gyro at rest through the same chain (white noise at the datasheet density behind the 98 Hz
    filter, 16-bit register, the firmware's 80 Hz filter), so no channel repeats; every decim-th
    sample of n_ticks * decim."""
    rng = np.random.default_rng(seed)
    n = n_ticks * decim
    lsb = IMU.gyro_lsb_dps
    raw = np.round(rng.normal(0.0, IMU.noise_sigma()[1], (n, 3)) / lsb) * lsb
    fw = np.column_stack([lpf2p_reference(raw[:, k], RAW_HZ, IMU.gyro_fw_hz) for k in range(3)])
    return fw[decim - 1::decim]
