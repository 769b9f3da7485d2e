/**
 * The Crazyflie's IMU as the firmware sees it (sim_harness/sensors/imu.py documents each number and its
 * source: the CF2.0's MPU-9250, the CF2.1's BMI088): hardware low-pass (first order, continuous,
 * advanced with the plant), the accelerometer's own output rate when above 1 kHz, 1 kHz sampling,
 * bias + white noise, clip at the full-scale range, 16-bit quantization, then the firmware's 2-pole
 * Butterworth low-pass (lpf2p form: direct form II biquad at 1 kHz), and a planar complementary
 * (Mahony proportional) pitch estimator at 250 Hz. Body axes x forward, y left, z up; acc in g,
 * gyro in deg/s with gyro.y > 0 nose-down.
 */
#ifndef FFSIM_IMU_H
#define FFSIM_IMU_H

#include <stdint.h>

typedef struct {
  double b0, b1, b2, a1, a2; /* biquad coefficients */
  double d1, d2;             /* delay elements */
  int primed;                /* delay elements set from the first sample */
} ffsimBiquad_t;

typedef struct {
  double accHwHz, gyroHwHz;    /* hardware low-pass cut-offs [Hz] (41, 98) */
  double accFwHz, gyroFwHz;    /* firmware lpf2p cut-offs [Hz] (30, 80) */
  double accClip_g, gyroClip_dps;   /* full-scale ranges (16 g, 2000 deg/s) */
  double accLsb_g, gyroLsb_dps;     /* one LSB of the 16-bit output */
  double accNoise_g, gyroNoise_dps; /* white noise per 1 kHz sample, 1 sigma */
  double accBias_g[3], gyroBias_dps[3]; /* constant biases of this trial */
  double estKp;                /* Mahony proportional gain (twoKp) [1/s] */
  double estRateHz;            /* estimator rate [Hz] (250) */
  double accOdrHz;             /* accelerometer output rate above the 1 kHz read [Hz] (BMI088 1600), 0: the read's */
} ffsimImuConfig_t;

typedef struct {
  double accHw_g[3], gyroHw_dps[3]; /* hardware-filtered true values */
  ffsimBiquad_t accLp[3], gyroLp[3];
  double acc_g[3], gyro_dps[3];     /* the firmware's filtered sample */
  double accRaw_g[3], gyroRaw_dps[3]; /* the quantized register values */
  double estPitch_rad;              /* estimator state (not folded) */
  double estPitchOut_deg;           /* as stateEstimate.pitch: from asin, folds at +-90 */
  uint64_t rng;                     /* splitmix64 state */
  int haveSpare;
  double spare;
  int sampleCount;
  int primedHw;
  double hwDt, hwKa, hwKg;          /* cached low-pass factors for the last step size */
  double accOdr_g[3];               /* the accelerometer's latest output at its own rate (accOdrHz) */
  double odrClock_s;                /* time since that output [s] */
  int primedOdr;                    /* accOdr_g holds an output */
} ffsimImu_t;

void ffsimBiquadInit(ffsimBiquad_t *f, double sampleHz, double cutoffHz);
double ffsimBiquadApply(ffsimBiquad_t *f, double x);
void ffsimImuInit(ffsimImu_t *imu, const ffsimImuConfig_t *cfg, uint64_t seed, double pitch_rad);
/** Advance the hardware low-pass by dt over true body acc [g] (x, y, z) and gyro [deg/s]. */
void ffsimImuHw(ffsimImu_t *imu, const ffsimImuConfig_t *cfg, const double acc_g[3], const double gyro_dps[3],
                double dt);
/** Take the 1 kHz sample: noise, bias, clip, quantize, firmware filter, estimator. */
void ffsimImuSample(ffsimImu_t *imu, const ffsimImuConfig_t *cfg);
/**
 * The sample before the trial's first core tick, of a vehicle already flying the start state: true
 * body acc [g] and gyro [deg/s] held long enough for every filter to settle on them. Without it the
 * core's START sample is the zeroed state, its running mean of acc.x starts at 0 instead of the
 * dash's reading, and the first ticks read that difference as a deceleration (0.50 g of 0.6 g on the
 * nominal trial, a false impact at 1.42 x thrust).
 */
void ffsimImuStart(ffsimImu_t *imu, const ffsimImuConfig_t *cfg, const double acc_g[3], const double gyro_dps[3]);
double ffsimGauss(ffsimImu_t *imu);
/**
 * The one conversion from the planar plant to the firmware's body frame (its Python twin is
 * imu.plant_to_firmware): world CoM acceleration a [m/s^2] (X forward, Z up), pitch [rad] nose up,
 * pitch rate [rad/s] -> specific force acc [g] (level at rest: z = +1) and gyro [deg/s] with
 * gyro.y = -d(pitch)/dt (gyro.y > 0 nose down).
 */
void ffsimPlantToFirmware(const double a_mps2[2], double pitch_rad, double pitchRate_radps, double g_mps2,
                          double acc_g[3], double gyro_dps[3]);

#endif /* FFSIM_IMU_H */
