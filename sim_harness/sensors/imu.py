"""The Crazyflie's IMU and attitude estimate as the firmware sees them (the C model is csrc/imu.c):
the 2.0's MPU-9250 (MPU9250, the default) and the 2.1's BMI088 (BMI088); IMUS names them.

Chain per axis: true specific force / rate at the body CoM -> MPU-9250 hardware low-pass (first
order, advanced with the plant) -> 1 kHz sample + constant bias + white noise -> clip at the full
scale and round to the 16-bit register -> the firmware's 2-pole Butterworth low-pass (lpf2p form)
at 1 kHz -> what the controller (and the flipflap core, every 10th sample) gets. Attitude: a planar
complementary filter (Mahony, proportional part) at 250 Hz on the filtered samples; its pitch is
reported through asin as the firmware's Euler pitch, so it folds at +-90 deg. The accelerometer
pulls it, so an impact disturbs it briefly, as on the vehicle.

Sources (docs/firmware.md): 1 kHz, +-16 g, +-2000 deg/s; DLPF 41 Hz acc / 98 Hz gyro;
firmware lpf2p 30 Hz acc / 80 Hz gyro; noise densities 300 ug/sqrt(Hz), 0.01 deg/s/sqrt(Hz)
(MPU-9250 datasheet); Mahony twoKp = 2 * 0.4 (firmware default), 250 Hz attitude update.
Ours: the per-sample noise sigma is density * sqrt(ENBW) with ENBW = pi/2 * DLPF cut-off (a first
order filter's noise bandwidth); residual biases after the firmware's calibration: 1-sigma 0.02 g
per accelerometer axis and 0.1 deg/s per gyro axis (the gyro bias is estimated at rest by the
firmware; the accelerometer is not), drawn per trial from the seed.

BMI088 (the firmware's driver, sensors_bmi088_bmp3xx.c at 2a18fc29): acc +-24 g (lines 71-73,
BMI088_ACCEL_RANGE_24G), 1600 Hz output data rate with OSR4 (lines 450-452), whose -3 dB
bandwidth is 145 Hz (BMI088 datasheet, accelerometer filter table), read at the sensor task's
1 kHz (line 61): each read takes the latest 1.6 kHz output (acc_odr_hz); gyro +-2000 deg/s
(lines 68-69) at 1000 Hz ODR with 116 Hz bandwidth (lines 411-413); the same firmware 2-pole
filters after them (the sensor task's applyAxis3fLpf, lines 330 and 342). Noise densities
typical 175 ug/sqrt(Hz) (acc) and 0.014 deg/s/sqrt(Hz) (gyro) (BMI088 datasheet). Its digital
filters are modelled as first order at their -3 dB bandwidth, as the MPU-9250's DLPF.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ImuParams:
    acc_hw_hz: float = 41.0
    gyro_hw_hz: float = 98.0
    acc_fw_hz: float = 30.0
    gyro_fw_hz: float = 80.0
    acc_clip_g: float = 16.0
    gyro_clip_dps: float = 2000.0
    acc_noise_density_g: float = 300e-6  # per sqrt(Hz)
    gyro_noise_density_dps: float = 0.01  # per sqrt(Hz)
    acc_bias_sigma_g: float = 0.02
    gyro_bias_sigma_dps: float = 0.1
    est_kp: float = 0.8  # Mahony twoKp [1/s]
    est_rate_hz: float = 250.0
    acc_odr_hz: float = 1000.0  # the accelerometer's output rate; the firmware reads at 1 kHz
    name: str = "mpu9250"  # host_tools.names.SENSORS

    @property
    def acc_lsb_g(self) -> float:
        return self.acc_clip_g / 32768.0

    @property
    def gyro_lsb_dps(self) -> float:
        return self.gyro_clip_dps / 32768.0

    def noise_sigma(self) -> tuple[float, float]:
        """Per-sample white noise (acc [g], gyro [deg/s]) at 1 kHz behind the hardware low-pass."""
        acc = self.acc_noise_density_g * math.sqrt(math.pi / 2 * self.acc_hw_hz)
        gyro = self.gyro_noise_density_dps * math.sqrt(math.pi / 2 * self.gyro_hw_hz)
        return acc, gyro


MPU9250 = ImuParams()
BMI088 = ImuParams(acc_hw_hz=145.0, gyro_hw_hz=116.0, acc_clip_g=24.0, acc_noise_density_g=175e-6,
                   gyro_noise_density_dps=0.014, acc_odr_hz=1600.0, name="bmi088")
IMUS: dict[str, ImuParams] = {p.name: p for p in (MPU9250, BMI088)}
READ_HZ = 1000.0  # the firmware's sensor task reads the IMU at 1 kHz


def firmware_samples(acc_true_g: np.ndarray, gyro_true_dps: np.ndarray, fine_hz: float, params: ImuParams,
                     rng: np.random.Generator | None, n_reads: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """True body-frame specific force [g] and rate [deg/s], (n, 3) each on a grid of fine_hz (a
    multiple of 1 kHz), through the chain above: the hardware low-pass (first order, exact for a
    piecewise-constant input), the accelerometer's output data rate (each 1 kHz read takes its
    latest output), white noise, the full-scale clip and the 16-bit register, the firmware's
    lpf2p. Returns the firmware's 1 kHz samples (acc [g], gyro [deg/s]), (n_reads, 3) each."""
    per = int(round(fine_hz / READ_HZ))
    n = len(acc_true_g) // per if n_reads is None else n_reads
    t_read = (np.arange(n) + 1) * per - 1  # the fine index each 1 kHz read happens at
    out = []
    for x, hw_hz, clip, lsb, fw_hz, odr_hz, k in (
            (acc_true_g, params.acc_hw_hz, params.acc_clip_g, params.acc_lsb_g, params.acc_fw_hz, params.acc_odr_hz, 0),
            (gyro_true_dps, params.gyro_hw_hz, params.gyro_clip_dps, params.gyro_lsb_dps, params.gyro_fw_hz, READ_HZ, 1)):
        hw = np.column_stack([_first_order(x[:, c], math.exp(-2.0 * math.pi * hw_hz / fine_hz)) for c in range(3)])
        # The sensor's j-th output is the value after the fine step that crosses the end of its period,
        # at fine index ceil((j + 1) fine / odr) - 1 (as csrc/imu.c latches it); a read finds the
        # latest output at or before it.
        outs = np.ceil((np.arange(int(len(x) * odr_hz / fine_hz) + 1) + 1) * fine_hz / odr_hz - 1e-9).astype(int) - 1
        idx = outs[np.clip(np.searchsorted(outs, t_read, side="right") - 1, 0, len(outs) - 1)]
        v = hw[np.clip(idx, 0, len(hw) - 1)]
        if rng is not None:
            v = v + rng.normal(0.0, params.noise_sigma()[k], v.shape)
        raw = np.clip(np.round(v / lsb), -32768, 32767) * lsb  # 16-bit register: +full scale is 32767 LSB
        out.append(np.column_stack([lpf2p_reference(raw[:, c], READ_HZ, fw_hz) for c in range(3)]))
    return out[0], out[1]


def _first_order(x: np.ndarray, a: float) -> np.ndarray:
    """y[i] = a y[i-1] + (1 - a) x[i], settled at x[0] (the vehicle was flying before)."""
    y, out, b = float(x[0]), np.empty(len(x)), 1.0 - a
    for i, v in enumerate(x.tolist()):
        y = a * y + b * v
        out[i] = y
    return out


def draw_biases(params: ImuParams, rng: np.random.Generator, scale: float) -> tuple[np.ndarray, np.ndarray]:
    """Constant per-trial biases (acc [g], gyro [deg/s]), 3 axes each."""
    return (rng.normal(0.0, params.acc_bias_sigma_g * scale, 3), rng.normal(0.0, params.gyro_bias_sigma_dps * scale, 3))


def fill_c_config(cfg, params: ImuParams, acc_bias_g: np.ndarray, gyro_bias_dps: np.ndarray, noise_scale: float) -> None:
    """Write params into a cffi ffsimImuConfig_t."""
    an, gn = params.noise_sigma()
    cfg.accHwHz, cfg.gyroHwHz = params.acc_hw_hz, params.gyro_hw_hz
    cfg.accFwHz, cfg.gyroFwHz = params.acc_fw_hz, params.gyro_fw_hz
    cfg.accClip_g, cfg.gyroClip_dps = params.acc_clip_g, params.gyro_clip_dps
    cfg.accLsb_g, cfg.gyroLsb_dps = params.acc_lsb_g, params.gyro_lsb_dps
    cfg.accNoise_g, cfg.gyroNoise_dps = an * noise_scale, gn * noise_scale
    for i in range(3):
        cfg.accBias_g[i] = float(acc_bias_g[i])
        cfg.gyroBias_dps[i] = float(gyro_bias_dps[i])
    cfg.estKp, cfg.estRateHz = params.est_kp, params.est_rate_hz
    cfg.accOdrHz = params.acc_odr_hz if params.acc_odr_hz > READ_HZ else 0.0


def lpf2p_coefficients(sample_hz: float, cutoff_hz: float) -> tuple[float, float, float, float, float]:
    """(b0, b1, b2, a1, a2) of the 2-pole Butterworth by the prewarped bilinear transform."""
    ohm = math.tan(math.pi * cutoff_hz / sample_hz)
    c = 1.0 + 2.0 * math.cos(math.pi / 4) * ohm + ohm * ohm
    b0 = ohm * ohm / c
    return b0, 2 * b0, b0, 2.0 * (ohm * ohm - 1.0) / c, (1.0 - 2.0 * math.cos(math.pi / 4) * ohm + ohm * ohm) / c


def lpf2p_reference(x: np.ndarray, sample_hz: float, cutoff_hz: float) -> np.ndarray:
    """Numpy reference of the firmware-style biquad (direct form II), primed in steady state."""
    b0, b1, b2, a1, a2 = lpf2p_coefficients(sample_hz, cutoff_hz)
    d1 = d2 = float(x[0]) / (1.0 + a1 + a2)
    y = np.empty_like(x, dtype=np.float64)
    for i, v in enumerate(x):
        d0 = v - d1 * a1 - d2 * a2
        y[i] = d0 * b0 + d1 * b1 + d2 * b2
        d2, d1 = d1, d0
    return y


# --- the one adapter between plant and firmware frames ---------------------------------------------


def plant_to_firmware(specific_force_world_mps2: np.ndarray, pitch_rad: float, pitch_rate_radps: float,
                      g_mps2: float) -> tuple[np.ndarray, np.ndarray]:
    """Every unit and sign conversion between the planar plant and the firmware's body frame.

    Plant: world X forward/Z up, pitch counter-clockwise = nose up. Firmware: body x forward, y left,
    z up; acc in g (level at rest z = +1), gyro in deg/s right-handed about body axes, so a nose-up
    rotation is negative about y: gyro.y = -d(pitch)/dt, and stateEstimate.pitch = +pitch (nose up
    positive, legacy frame). Its C twin ffsimPlantToFirmware (csrc/imu.c) is what both loops call; a
    test keeps the two equal.
    """
    sx, sz = float(specific_force_world_mps2[0]), float(specific_force_world_mps2[1])
    c, s = math.cos(pitch_rad), math.sin(pitch_rad)
    acc_g = np.array([(sx * c + sz * s) / g_mps2, 0.0, (-sx * s + sz * c) / g_mps2])
    gyro_dps = np.array([0.0, -math.degrees(pitch_rate_radps), 0.0])
    return acc_g, gyro_dps
