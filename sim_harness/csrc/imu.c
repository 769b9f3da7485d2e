/* The IMU and estimator model of ffsim_imu.h. */
#include <math.h>
#include <string.h>

#include "ffsim_imu.h"

#define FFSIM_PI 3.14159265358979323846

void ffsimPlantToFirmware(const double a_mps2[2], double pitch_rad, double pitchRate_radps, double g_mps2,
                          double acc_g[3], double gyro_dps[3]) {
  double sfx = a_mps2[0], sfz = a_mps2[1] + g_mps2;
  double c = cos(pitch_rad), s = sin(pitch_rad);
  acc_g[0] = (sfx * c + sfz * s) / g_mps2;
  acc_g[1] = 0.0;
  acc_g[2] = (-sfx * s + sfz * c) / g_mps2;
  gyro_dps[0] = 0.0;
  gyro_dps[1] = -pitchRate_radps * (180.0 / FFSIM_PI);
  gyro_dps[2] = 0.0;
}

void ffsimBiquadInit(ffsimBiquad_t *f, double sampleHz, double cutoffHz) {
  /* Second-order Butterworth by the bilinear transform with prewarping (the lpf2p design). */
  double ohm = tan(FFSIM_PI * cutoffHz / sampleHz);
  double c = 1.0 + 2.0 * cos(FFSIM_PI / 4.0) * ohm + ohm * ohm;
  f->b0 = ohm * ohm / c;
  f->b1 = 2.0 * f->b0;
  f->b2 = f->b0;
  f->a1 = 2.0 * (ohm * ohm - 1.0) / c;
  f->a2 = (1.0 - 2.0 * cos(FFSIM_PI / 4.0) * ohm + ohm * ohm) / c;
  f->d1 = f->d2 = 0.0;
  f->primed = 0;
}

double ffsimBiquadApply(ffsimBiquad_t *f, double x) {
  if (!f->primed) {
    /* The vehicle has been flying before the trial: start in steady state, not from zero. */
    double d = x / (1.0 + f->a1 + f->a2);
    f->d1 = f->d2 = d;
    f->primed = 1;
  }
  double d0 = x - f->d1 * f->a1 - f->d2 * f->a2;
  if (!isfinite(d0)) {
    d0 = x;
  }
  double y = d0 * f->b0 + f->d1 * f->b1 + f->d2 * f->b2;
  f->d2 = f->d1;
  f->d1 = d0;
  return y;
}

static uint64_t splitmix64(uint64_t *s) {
  uint64_t z = (*s += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

double ffsimGauss(ffsimImu_t *imu) {
  if (imu->haveSpare) {
    imu->haveSpare = 0;
    return imu->spare;
  }
  double u1 = ((double)(splitmix64(&imu->rng) >> 11) + 0.5) * (1.0 / 9007199254740992.0);
  double u2 = ((double)(splitmix64(&imu->rng) >> 11) + 0.5) * (1.0 / 9007199254740992.0);
  double r = sqrt(-2.0 * log(u1));
  imu->spare = r * sin(2.0 * FFSIM_PI * u2);
  imu->haveSpare = 1;
  return r * cos(2.0 * FFSIM_PI * u2);
}

void ffsimImuInit(ffsimImu_t *imu, const ffsimImuConfig_t *cfg, uint64_t seed, double pitch_rad) {
  memset(imu, 0, sizeof(*imu));
  for (int i = 0; i < 3; i++) {
    ffsimBiquadInit(&imu->accLp[i], 1000.0, cfg->accFwHz);
    ffsimBiquadInit(&imu->gyroLp[i], 1000.0, cfg->gyroFwHz);
  }
  imu->rng = seed;
  imu->estPitch_rad = pitch_rad;
  imu->estPitchOut_deg = asin(sin(pitch_rad)) * 180.0 / FFSIM_PI;
}

void ffsimImuHw(ffsimImu_t *imu, const ffsimImuConfig_t *cfg, const double acc_g[3], const double gyro_dps[3],
                double dt) {
  if (!imu->primedHw) {
    for (int i = 0; i < 3; i++) {
      imu->accHw_g[i] = acc_g[i];
      imu->gyroHw_dps[i] = gyro_dps[i];
    }
    imu->primedHw = 1;
  }
  /* Exact first-order step for an input held over dt (cached: dt takes two values in a run). */
  if (dt != imu->hwDt) {
    imu->hwDt = dt;
    imu->hwKa = 1.0 - exp(-2.0 * FFSIM_PI * cfg->accHwHz * dt);
    imu->hwKg = 1.0 - exp(-2.0 * FFSIM_PI * cfg->gyroHwHz * dt);
  }
  double ka = imu->hwKa, kg = imu->hwKg;
  for (int i = 0; i < 3; i++) {
    imu->accHw_g[i] += ka * (acc_g[i] - imu->accHw_g[i]);
    imu->gyroHw_dps[i] += kg * (gyro_dps[i] - imu->gyroHw_dps[i]);
  }
  /* The sensor's own output at its rate, latched on the plant step that crosses each period (at
   * most one step, 0.2 ms, late); the 1 kHz read takes the latest. */
  if (cfg->accOdrHz > 0.0) {
    double period = 1.0 / cfg->accOdrHz;
    imu->odrClock_s += dt;
    if (imu->odrClock_s >= period || !imu->primedOdr) {
      for (int i = 0; i < 3; i++) {
        imu->accOdr_g[i] = imu->accHw_g[i];
      }
      if (imu->primedOdr) {
        imu->odrClock_s = fmod(imu->odrClock_s, period);
      }
      imu->primedOdr = 1;
    }
  }
}

void ffsimImuStart(ffsimImu_t *imu, const ffsimImuConfig_t *cfg, const double acc_g[3], const double gyro_dps[3]) {
  /* The filters prime at their first input (steady state), so one step and one sample give what a
   * vehicle that has flown this state for a while reads, noise and bias included. */
  ffsimImuHw(imu, cfg, acc_g, gyro_dps, 1e-3);
  ffsimImuSample(imu, cfg);
}

static double quantizeClip(double x, double lsb, double clip) {
  /* The register is int16: round to the LSB, saturate at -32768..32767 (= the full-scale range). */
  double counts = nearbyint(x / lsb);
  double maxCounts = floor(clip / lsb);
  if (counts > maxCounts - 1.0) {
    counts = maxCounts - 1.0;
  }
  if (counts < -maxCounts) {
    counts = -maxCounts;
  }
  if (!isfinite(x)) {
    counts = 0.0;
  }
  return counts * lsb;
}

void ffsimImuSample(ffsimImu_t *imu, const ffsimImuConfig_t *cfg) {
  for (int i = 0; i < 3; i++) {
    double hw = cfg->accOdrHz > 0.0 ? imu->accOdr_g[i] : imu->accHw_g[i];
    double a = hw + cfg->accBias_g[i] + cfg->accNoise_g * ffsimGauss(imu);
    double g = imu->gyroHw_dps[i] + cfg->gyroBias_dps[i] + cfg->gyroNoise_dps * ffsimGauss(imu);
    imu->accRaw_g[i] = quantizeClip(a, cfg->accLsb_g, cfg->accClip_g);
    imu->gyroRaw_dps[i] = quantizeClip(g, cfg->gyroLsb_dps, cfg->gyroClip_dps);
    imu->acc_g[i] = ffsimBiquadApply(&imu->accLp[i], imu->accRaw_g[i]);
    imu->gyro_dps[i] = ffsimBiquadApply(&imu->gyroLp[i], imu->gyroRaw_dps[i]);
  }
  imu->sampleCount++;
  int every = (int)(1000.0 / cfg->estRateHz + 0.5);
  if (every < 1) {
    every = 1;
  }
  if (imu->sampleCount % every == 0) {
    double dt = every * 1e-3;
    /* Planar Mahony: rotate by the gyro, pull towards the accelerometer's gravity direction with
     * the sine of the angle between them (the cross product of the unit vectors). */
    double rate = -imu->gyro_dps[1] * FFSIM_PI / 180.0;
    double ax = imu->acc_g[0], az = imu->acc_g[2];
    double err = 0.0;
    double norm = hypot(ax, az);
    if (norm > 0.0) {
      double accPitch = atan2(ax, az);
      err = sin(accPitch - imu->estPitch_rad);
    }
    imu->estPitch_rad += dt * (rate + cfg->estKp * err);
    imu->estPitchOut_deg = asin(sin(imu->estPitch_rad)) * 180.0 / FFSIM_PI;
  }
}
