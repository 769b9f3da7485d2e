/*
 * SI <-> fixed-point boundary of the flipflap core (floats allowed here only).
 *
 * Params: NaN and infinities are refused by field; every value is converted
 * with rounding to nearest and saturation, then ffCoreConfigCheck judges the
 * ranges, so the FF_CFG_* limits in ff_core_types.h are the only statement of
 * them. A non-zero value never rounds to zero (it keeps its sign as one LSB),
 * so a tiny negative gain or a tiny positive bound is judged by its sign.
 */
#include "ff_adapter.h"

/* Largest float below 2^31: anything at or above saturates. */
#define FF_F_INT32_LIMIT 2147483520.0f

static bool ffFinite(float x)
{
  /* x - x is NaN for NaN and for both infinities, 0 for every finite x. */
  return x - x == 0.0f;
}

/* x * scale, rounded to nearest (ties away from zero), saturated to int32. */
static int32_t ffRoundSat(float x, float scale)
{
  float v = x * scale;
  if (v >= FF_F_INT32_LIMIT) {
    return INT32_MAX;
  }
  if (v <= -FF_F_INT32_LIMIT) {
    return INT32_MIN;
  }
  /* Truncate, then round on the exact remainder: adding 0.5f first would
   * itself round once |v| passes 2^23. */
  int32_t r = (int32_t)v;
  float rest = v - (float)r;
  if (rest >= 0.5f) {
    r++;
  } else if (rest <= -0.5f) {
    r--;
  }
  return r;
}

/* A param in Q16.16: as ffRoundSat, but a non-zero value keeps its sign. */
static int32_t ffParamQ16(float x)
{
  int32_t r = ffRoundSat(x, 65536.0f);
  if (r == 0 && x != 0.0f) {
    r = (x < 0.0f) ? -1 : 1;
  }
  return r;
}

/* Seconds -> 100 Hz ticks (rounded); a negative time maps out of range. */
static uint32_t ffTicksFromSeconds(float t_s)
{
  if (t_s < 0.0f) {
    return UINT32_MAX;
  }
  return (uint32_t)ffRoundSat(t_s, (float)FF_TICK_HZ);
}

/* Foerster 2015, per motor: F = A u^2 + B u + C [N], u the raw command. */
#define FF_FOERSTER_A 2.130295e-11f
#define FF_FOERSTER_B 1.032633e-6f
#define FF_FOERSTER_C 5.484560e-4f

uint16_t ffAdapterThrustCommandFromN(float total_N)
{
  const float f = 0.25f * total_N;  /* N per motor */
  if (!(f > FF_FOERSTER_C)) {
    return 0u;  /* also NaN */
  }
  /* Newton on g(u) = A u^2 + B u + C - f from the top: g is convex and
   * increasing on u >= 0, so the iterates fall monotonically onto the root. */
  float u = 65535.0f;
  for (int i = 0; i < 8; i++) {
    const float g = (FF_FOERSTER_A * u + FF_FOERSTER_B) * u + FF_FOERSTER_C - f;
    u -= g / (2.0f * FF_FOERSTER_A * u + FF_FOERSTER_B);
  }
  if (u >= 65535.0f) {
    return 65535u;
  }
  return (uint16_t)(u + 0.5f);
}

void ffAdapterParamsDefault(ffParams_t *params)
{
  if (params == NULL) {
    return;
  }
  params->strategy = (uint8_t)FF_STRATEGY_FLIP_AND_FLAP;
  params->sensor = (uint8_t)FF_SENSOR_MPU9250;
  params->approachPitch_deg = 30.0f;
  /* Level flight at 30 deg on the paper's 42 g Crazyflie 2.0: m g / cos 30
   * = 0.042 kg x 9.81 m/s^2 / 0.866 = 0.476 N (about 54,200 raw). The
   * paper's 52000 raw is 0.447 N by Foerster's map: 0.387 N vertical against
   * 0.412 N weight, -0.58 m/s^2, 0.29 m lost in the first second. */
  params->approachThrust_N = 0.476f;
  /* At most 1.5 s, the firmware layer's default too (flipflap_params.c): at
   * 30 deg the approach accelerates at up to g tan 30 deg = 5.7 m/s^2, so the
   * paper's 2.4 m take 0.92 s without drag, and a missed wall ends 1.5 s on,
   * not many metres. The sim's trials touch at 0.8 s (TrialConfig.approach_s). */
  params->approachDuration_s = 1.5f;
  /* impactAcc_g: ffAdapterParamsSetSensor, per sensor */
  params->armDelay_s = 0.5f;
  params->kp = 0.1f;
  params->kd = 1.5f;
  /* The paper leaves the normalization open: a design choice, picked on the
   * multilink model at the paper's gains, where it perches up to 2.09 m/s on
   * a vertical wall (1 N keeps the rear pair saturated and nothing perches;
   * 4 N gives 2.10 m/s; README, the study's sensitivity table). */
  params->pdFullScale_N = 2.0f;
  params->flapThrustMax = 1.0f;
  params->thetaRef_deg = 180.0f;
  params->legAngle_deg = 0.0f;
  params->perchRate_dps = 20.0f;
  /* Wide: the tracked theta is the body's, and a hanging body sits several
   * degrees off the leg line (the thigh bends), e.g. 170..177 deg in the
   * multilink model; the rate bound and the held check do the real work. */
  params->perchBand_deg = 25.0f;
  params->perchHold_s = 0.3f;
  params->flipTimeout_s = 3.0f;
  params->flapTimeout_s = 4.0f;
  params->stuckTime_s = 0.2f;
  params->clipTime_s = 0.2f;
  /* The arming bound the flap used before it had its own: 20 deg/s. */
  params->flapArmRate_dps = 20.0f;
  ffAdapterParamsSetSensor(params, (uint8_t)FF_SENSOR_MPU9250);
}

void ffAdapterParamsSetSensor(ffParams_t *params, uint8_t sensor)
{
  if (params == NULL) {
    return;
  }
  params->sensor = sensor;
  /* Each just under the softest contact's statistic by the deadline (0.5 m/s
   * over 20 ms at 45 deg, the worst offset in a tick), rounded down to
   * 0.05 g: 0.623 g behind the MPU-9250's 41 Hz filter, 0.956 g behind the
   * BMI088's 145 Hz (docs/detector.md, python -m
   * sim_harness.studies.detector_evidence). */
  if (sensor == (uint8_t)FF_SENSOR_BMI088) {
    params->impactAcc_g = 0.9f;
  } else if (sensor == (uint8_t)FF_SENSOR_MPU9250) {
    params->impactAcc_g = 0.6f;
  }
}

/* range x FF_ADAPTER_CLIP_PERCENT / 100 in Q16.16, rounded down, for a
 * range >= 0: split at 100 so every product fits 32 bits (no 64-bit
 * division helper). */
static int32_t ffClipLevel(int32_t rangeQ16)
{
  return (rangeQ16 / 100) * FF_ADAPTER_CLIP_PERCENT + ((rangeQ16 % 100) * FF_ADAPTER_CLIP_PERCENT) / 100;
}

int ffAdapterConfigFromParams(const ffParams_t *params, ffConfig_t *config)
{
  if (params == NULL || config == NULL) {
    return FF_ERR_NULL;
  }
  const ffParams_t *p = params;
  if (p->strategy > (uint8_t)FF_STRATEGY_FLIP_AND_FLAP) {
    return FF_ERR_STRATEGY;
  }
  /* The float fields in ffError_t order, so the first bad one is reported. */
  static const struct {
    uint8_t offset;
    uint8_t error;
  } floats[] = {
    {offsetof(ffParams_t, approachPitch_deg), FF_ERR_APPROACH_PITCH},
    {offsetof(ffParams_t, approachThrust_N), FF_ERR_APPROACH_THRUST},
    {offsetof(ffParams_t, approachDuration_s), FF_ERR_APPROACH_DURATION},
    {offsetof(ffParams_t, impactAcc_g), FF_ERR_IMPACT_ACC},
    {offsetof(ffParams_t, armDelay_s), FF_ERR_ARM_DELAY},
    {offsetof(ffParams_t, kp), FF_ERR_KP},
    {offsetof(ffParams_t, kd), FF_ERR_KD},
    {offsetof(ffParams_t, pdFullScale_N), FF_ERR_PD_FULL_SCALE},
    {offsetof(ffParams_t, flapThrustMax), FF_ERR_FLAP_THRUST_MAX},
    {offsetof(ffParams_t, thetaRef_deg), FF_ERR_THETA_REF},
    {offsetof(ffParams_t, legAngle_deg), FF_ERR_LEG_ANGLE},
    {offsetof(ffParams_t, perchRate_dps), FF_ERR_PERCH_RATE},
    {offsetof(ffParams_t, perchBand_deg), FF_ERR_PERCH_BAND},
    {offsetof(ffParams_t, perchHold_s), FF_ERR_PERCH_HOLD},
    {offsetof(ffParams_t, flipTimeout_s), FF_ERR_FLIP_TIMEOUT},
    {offsetof(ffParams_t, flapTimeout_s), FF_ERR_FLAP_TIMEOUT},
    {offsetof(ffParams_t, stuckTime_s), FF_ERR_STUCK_TIME},
    {offsetof(ffParams_t, clipTime_s), FF_ERR_CLIP_TIME},
    {offsetof(ffParams_t, flapArmRate_dps), FF_ERR_FLAP_ARM_RATE},
  };
  for (size_t i = 0; i < sizeof floats / sizeof floats[0]; i++) {
    const float *f = (const float *)(const void *)((const char *)p + floats[i].offset);
    if (!ffFinite(*f)) {
      return floats[i].error;
    }
  }
  /* The two fields whose fixed-point type spans exactly their range. */
  if (!(p->approachThrust_N >= 0.0f && p->approachThrust_N <= FF_ADAPTER_THRUST_MAX_N)) {
    return FF_ERR_APPROACH_THRUST;
  }
  if (!(p->flapThrustMax >= 0.0f && p->flapThrustMax <= 1.0f)) {
    return FF_ERR_FLAP_THRUST_MAX;
  }
  ffConfig_t c;
  c.strategy = p->strategy;
  c.approachPitchQ16 = ffParamQ16(p->approachPitch_deg);
  c.approachThrust = ffAdapterThrustCommandFromN(p->approachThrust_N);
  c.approachTicks = ffTicksFromSeconds(p->approachDuration_s);
  c.impactAccQ16 = ffParamQ16(p->impactAcc_g);
  c.armTicks = ffTicksFromSeconds(p->armDelay_s);
  c.kpQ16 = ffParamQ16(p->kp);
  c.kdQ16 = ffParamQ16(p->kd);
  c.pdFullScaleQ16 = ffParamQ16(p->pdFullScale_N);
  c.flapThrustMax = (uint16_t)(p->flapThrustMax * 65535.0f + 0.5f);
  c.thetaRefQ16 = ffParamQ16(p->thetaRef_deg);
  c.legAngleQ16 = ffParamQ16(p->legAngle_deg);
  c.perchRateQ16 = ffParamQ16(p->perchRate_dps);
  c.perchBandQ16 = ffParamQ16(p->perchBand_deg);
  c.perchHoldTicks = ffTicksFromSeconds(p->perchHold_s);
  c.flipTimeoutTicks = ffTicksFromSeconds(p->flipTimeout_s);
  c.flapTimeoutTicks = ffTicksFromSeconds(p->flapTimeout_s);
  c.stuckTicks = ffTicksFromSeconds(p->stuckTime_s);
  c.clipTicks = ffTicksFromSeconds(p->clipTime_s);
  c.flapArmRateQ16 = ffParamQ16(p->flapArmRate_dps);
  if (p->sensor == (uint8_t)FF_SENSOR_MPU9250) {
    c.accRangeQ16 = FF_ACC_RANGE_MPU9250_Q16;
  } else if (p->sensor == (uint8_t)FF_SENSOR_BMI088) {
    c.accRangeQ16 = FF_ACC_RANGE_BMI088_Q16;
  } else {
    return FF_ERR_SENSOR;
  }
  c.accClipQ16 = ffClipLevel(c.accRangeQ16);
  c.gyroRangeQ16 = FF_GYRO_RANGE_Q16;
  c.gyroClipQ16 = ffClipLevel(c.gyroRangeQ16);
  int err = ffCoreConfigCheck(&c);
  if (err == FF_OK) {
    *config = c;
  }
  return err;
}

static float ffClampF(float x, float limit)
{
  if (x > limit) {
    return limit;
  }
  if (x < -limit) {
    return -limit;
  }
  return x;
}

bool ffAdapterSampleFromSi(const float acc_g[3], const float gyro_dps[3],
                           float roll_deg, float pitch_deg, uint32_t tick,
                           uint8_t cmd, ffInput_t *in)
{
  if (in == NULL) {
    return false;
  }
  in->tick = tick;
  in->cmd = cmd;
  in->dtUs = FF_TICK_US;
  bool ok = acc_g != NULL && gyro_dps != NULL && ffFinite(roll_deg) && ffFinite(pitch_deg) &&
            roll_deg >= -180.0f && roll_deg <= 180.0f && pitch_deg >= -180.0f &&
            pitch_deg <= 180.0f;
  for (int i = 0; ok && i < 3; i++) {
    ok = ffFinite(acc_g[i]) && ffFinite(gyro_dps[i]);
  }
  if (!ok) {
    for (int i = 0; i < 3; i++) {
      in->accQ16[i] = 0;
      in->gyroQ16[i] = 0;
    }
    in->rollQ16 = 0;
    in->pitchQ16 = 0;
    in->valid = false;
    return false;
  }
  for (int i = 0; i < 3; i++) {
    in->accQ16[i] = ffRoundSat(ffClampF(acc_g[i], (float)(FF_ACC_RANGE_MAX_Q16 / FF_Q16_ONE)), 65536.0f);
    in->gyroQ16[i] = ffRoundSat(ffClampF(gyro_dps[i], (float)(FF_GYRO_RANGE_Q16 / FF_Q16_ONE)), 65536.0f);
  }
  in->rollQ16 = ffRoundSat(roll_deg, 65536.0f);
  in->pitchQ16 = ffRoundSat(pitch_deg, 65536.0f);
  in->valid = true;
  return true;
}

float ffAdapterRatioToUnit(uint16_t ratio)
{
  return (float)ratio / 65535.0f;
}
