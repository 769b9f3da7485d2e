/*
 * flipflap core: impact detector, phase machine, pitch tracking and the
 * fixed-point pitch PD thrust law. See ff_core.h for the API and conventions.
 *
 * Impact detector: the deceleration along body x, the running mean of acc.x
 * (an exponential mean with a time constant of 2^FF_MEAN_SHIFT ticks,
 * updated in idle and approach, frozen from the impact on) minus acc.x, in g.
 * A wall hit decelerates the vehicle along its flight direction: a large
 * specific force along body -x (the leg line), smoothed by the IMU's 41 Hz
 * and the firmware's 30 Hz low-passes. A thrust burst acts along body z and
 * does not count; neither does speeding up. Any acc channel at its clip
 * level is itself an impact: ordinary flight never saturates a 16 g
 * accelerometer. The threshold, its margins and the evidence are in
 * docs/detector.md (the logs: tests/core/test_detector_real.py).
 * The softest contact tested (0.5 m/s over 20 ms, through the IMU model of
 * tests/core/imu_contacts.py) shows at least 0.763 g by the tick after it
 * starts at 30 deg approach pitch (1.27x the threshold; minimum over 20
 * offsets within a tick), 0.851 g at 15 deg and 0.623 g at 45 deg (1.04x):
 * the leg line takes v0 cos(pitch) of the speed. Detection within one tick
 * holds for approach pitches of 15-45 deg (tests/core/test_detector.py);
 * at 50-60 deg (0.566-0.440 g) it comes 2 ticks late at 1-3 of 20 offsets.
 * The sample that first exceeds the threshold is the detection tick.
 */
#include "ff_core.h"

#include "ff_q.h"

#define FF_CORE_MAGIC 0x46463031u

/* Running-mean time constant of the detector: 2^5 ticks = 0.32 s. */
#define FF_MEAN_SHIFT 5u

/* deg -> rad in Q0.32 (pi/180 * 2^32, rounded). */
#define FF_DEG2RAD_Q32 74961321
/* One us in s, Q0.32 (2^32 / 1e6 = 4294.967, rounded up: +7.6e-6 relative). */
#define FF_US_Q32 4295u
/* The held test's norm: Q16.16 g -> Q10 g before squaring (3 * (32 g in Q10)^2 < 2^32). */
#define FF_DETECT_DROP_BITS 6u
/* The held test of the settled check, (1 g - tol)^2 < |acc|^2 < (1 g + tol)^2
 * in Q12.20 g^2 (tol = FF_PERCH_ACC_TOL_Q16): compared on squares because a
 * second square root per tick made the settled ticks the costliest (1070
 * instructions on the target against 920 this way; tests/bench/bench_target.py). */
#define FF_ONE_Q10 (FF_Q16_ONE >> FF_DETECT_DROP_BITS)                    /* Q10 g */
#define FF_PERCH_ACC_TOL_Q10 (FF_PERCH_ACC_TOL_Q16 >> FF_DETECT_DROP_BITS) /* Q10 g */
#define FF_HELD_LO_Q10 ((uint32_t)(FF_ONE_Q10 - FF_PERCH_ACC_TOL_Q10))      /* Q10 g */
#define FF_HELD_HI_Q10 ((uint32_t)(FF_ONE_Q10 + FF_PERCH_ACC_TOL_Q10))      /* Q10 g */
#define FF_HELD_SQ_MIN_Q20 (FF_HELD_LO_Q10 * FF_HELD_LO_Q10)                /* Q12.20 g^2 */
#define FF_HELD_SQ_MAX_Q20 (FF_HELD_HI_Q10 * FF_HELD_HI_Q10)                /* Q12.20 g^2 */

/* Q16.16 deg -> Q16.16 rad. Scaling and overflow: Q16.16 x Q0.32 product,
 * 32 bits dropped with rounding to nearest (ties away from zero); |result| is
 * 0.0175 |degQ16|, so it never saturates. */
static int32_t ffDegToRadQ16(int32_t degQ16)
{
  return ffQMulShiftRoundSat(degQ16, FF_DEG2RAD_Q32, 32u);
}

static bool ffInRange(int32_t x, int32_t lo, int32_t hi)
{
  return x >= lo && x <= hi;
}

static bool ffTicksOk(uint32_t ticks)
{
  return ticks >= 1u && ticks <= FF_CFG_TICKS_MAX;
}

/* Config ticks -> us; FF_CFG_TICKS_MAX x 10^4 = 6e7 fits 32 bits. */
static uint32_t ffTicksToUs(uint32_t ticks)
{
  return ticks * FF_TICK_US;
}

int ffCoreConfigCheck(const ffConfig_t *config)
{
  const ffConfig_t *c = config;
  if (c == NULL) {
    return FF_ERR_NULL;
  }
  if (c->strategy > (uint8_t)FF_STRATEGY_FLIP_AND_FLAP) {
    return FF_ERR_STRATEGY;
  }
  if (!ffInRange(c->approachPitchQ16, 0, FF_CFG_APPROACH_PITCH_MAX_Q16)) {
    return FF_ERR_APPROACH_PITCH;
  }
  /* approachThrust and flapThrustMax: every uint16 value is valid. */
  if (!ffTicksOk(c->approachTicks)) {
    return FF_ERR_APPROACH_DURATION;
  }
  if (!ffInRange(c->impactAccQ16, FF_CFG_IMPACT_ACC_MIN_Q16, FF_CFG_IMPACT_ACC_MAX_Q16)) {
    return FF_ERR_IMPACT_ACC;
  }
  /* The detector must get armed before the approach times out. */
  if (c->armTicks >= c->approachTicks) {
    return FF_ERR_ARM_DELAY;
  }
  if (!ffInRange(c->kpQ16, 0, FF_CFG_GAIN_MAX_Q16)) {
    return FF_ERR_KP;
  }
  if (!ffInRange(c->kdQ16, 0, FF_CFG_GAIN_MAX_Q16)) {
    return FF_ERR_KD;
  }
  if (!ffInRange(c->pdFullScaleQ16, FF_CFG_PD_FULL_SCALE_MIN_Q16, FF_CFG_PD_FULL_SCALE_MAX_Q16)) {
    return FF_ERR_PD_FULL_SCALE;
  }
  if (!ffInRange(c->thetaRefQ16, FF_CFG_THETA_REF_MIN_Q16, FF_CFG_THETA_REF_MAX_Q16)) {
    return FF_ERR_THETA_REF;
  }
  if (!ffInRange(c->legAngleQ16, -FF_CFG_LEG_ANGLE_MAX_Q16, FF_CFG_LEG_ANGLE_MAX_Q16)) {
    return FF_ERR_LEG_ANGLE;
  }
  if (!ffInRange(c->perchRateQ16, FF_CFG_PERCH_RATE_MIN_Q16, FF_CFG_PERCH_RATE_MAX_Q16)) {
    return FF_ERR_PERCH_RATE;
  }
  if (!ffInRange(c->perchBandQ16, FF_CFG_PERCH_BAND_MIN_Q16, FF_CFG_PERCH_BAND_MAX_Q16)) {
    return FF_ERR_PERCH_BAND;
  }
  if (!ffTicksOk(c->perchHoldTicks)) {
    return FF_ERR_PERCH_HOLD;
  }
  if (!ffTicksOk(c->flipTimeoutTicks)) {
    return FF_ERR_FLIP_TIMEOUT;
  }
  if (!ffTicksOk(c->flapTimeoutTicks)) {
    return FF_ERR_FLAP_TIMEOUT;
  }
  if (!ffTicksOk(c->stuckTicks)) {
    return FF_ERR_STUCK_TIME;
  }
  if (!ffTicksOk(c->clipTicks)) {
    return FF_ERR_CLIP_TIME;
  }
  if (!ffInRange(c->flapArmRateQ16, FF_CFG_FLAP_ARM_RATE_MIN_Q16, FF_CFG_FLAP_ARM_RATE_MAX_Q16)) {
    return FF_ERR_FLAP_ARM_RATE;
  }
  if (!ffInRange(c->accRangeQ16, FF_CFG_ACC_RANGE_MIN_Q16, FF_CFG_ACC_RANGE_MAX_Q16) ||
      !ffInRange(c->accClipQ16, c->accRangeQ16 / 2, c->accRangeQ16) ||
      !ffInRange(c->gyroRangeQ16, FF_CFG_GYRO_RANGE_MIN_Q16, FF_CFG_GYRO_RANGE_MAX_Q16) ||
      !ffInRange(c->gyroClipQ16, c->gyroRangeQ16 / 2, c->gyroRangeQ16)) {
    return FF_ERR_SENSOR;
  }
  return FF_OK;
}

int ffCoreInit(ffCore_t *core, const ffConfig_t *config)
{
  if (core == NULL) {
    return FF_ERR_NULL;
  }
  core->coeffs.magic = 0u;
  ffCoreReset(core);
  int err = ffCoreConfigCheck(config);
  if (err != FF_OK) {
    return err;
  }
  const ffConfig_t *c = config;
  ffCoeffs_t *k = &core->coeffs;
  k->strategy = c->strategy;
  k->approachThrust = c->approachThrust;
  k->flapThrustMax = c->flapThrustMax;
  k->setpointPitchQ16 = -c->approachPitchQ16;
  k->approachUs = ffTicksToUs(c->approachTicks);
  k->impactAccQ16 = c->impactAccQ16;
  k->kpQ16 = c->kpQ16;
  k->kdQ16 = c->kdQ16;
  /* floor(2^32 / fullScale): 1 N of PD output -> this fraction of full,
   * Q16.16; the full-scale range keeps it within 655 .. 6.6e6. Formed from
   * (2^32 - 1) / fs in 32 bits (a hardware divide, no 64-bit helper call):
   * one more when fs divides 2^32. */
  uint32_t fs = (uint32_t)c->pdFullScaleQ16;  /* Q16.16 N, > 0 (checked) */
  uint32_t inv = UINT32_MAX / fs;             /* Q16.16 1/N */
  if (UINT32_MAX - inv * fs == fs - 1u) {
    inv++;
  }
  k->invFullScaleQ16 = (int32_t)inv;
  k->thetaRefQ16 = ffDegToRadQ16(c->thetaRefQ16);
  k->thetaOffsetQ16 = 90 * FF_Q16_ONE - c->legAngleQ16;
  k->perchRateQ16 = ffDegToRadQ16(c->perchRateQ16);
  k->perchBandQ16 = ffDegToRadQ16(c->perchBandQ16);
  k->flapArmRateQ16 = ffDegToRadQ16(c->flapArmRateQ16);
  k->perchHoldUs = ffTicksToUs(c->perchHoldTicks);
  k->flipTimeoutUs = ffTicksToUs(c->flipTimeoutTicks);
  k->flapTimeoutUs = ffTicksToUs(c->flapTimeoutTicks);
  k->stuckTicks = c->stuckTicks;
  k->clipTicks = c->clipTicks;
  k->accRangeQ16 = c->accRangeQ16;
  k->accClipQ16 = c->accClipQ16;
  k->gyroRangeQ16 = c->gyroRangeQ16;
  k->gyroClipQ16 = c->gyroClipQ16;
  k->magic = FF_CORE_MAGIC;
  return FF_OK;
}

void ffCoreReset(ffCore_t *core)
{
  if (core == NULL) {
    return;
  }
  ffState_t *s = &core->state;
  for (int i = 0; i < 3; i++) {
    s->lastAccQ16[i] = 0;
    s->lastGyroQ16[i] = 0;
  }
  s->accMeanXQ16 = 0;
  for (int i = 0; i < 6; i++) {
    s->stuckCount[i] = 0u;
  }
  s->lastEstPitchQ16 = 0;
  s->pitchQ16 = 0;
  s->lastTick = 0u;
  s->impactTick = 0u;
  s->phaseUs = 0u;
  s->settleUs = 0u;
  s->stuckTicks = 0u;
  s->clipTicks = 0u;
  s->phase = (uint8_t)FF_PHASE_IDLE;
  s->abortReason = (uint8_t)FF_ABORT_NONE;
  s->haveSample = false;
  s->haveTick = false;
  s->impact = false;
  s->flapArmed = false;
  s->watchPeakQ16 = 0;
  s->watchSeen = false;
  s->watchClip = false;
  s->watchCut = false;
}

/* n + 1 for tick counters; stays at UINT32_MAX instead of wrapping to 0. */
static uint32_t ffIncSat(uint32_t n)
{
  return (n == UINT32_MAX) ? n : n + 1u;
}

/* n + d for the us clocks; stays at UINT32_MAX (71 min) instead of wrapping. */
static uint32_t ffAddSatU32(uint32_t n, uint32_t d)
{
  return (n > UINT32_MAX - d) ? UINT32_MAX : n + d;
}

/* A channel's repeat count + 1 or 0; saturates at UINT16_MAX (above every
 * stuckTicks, FF_CFG_TICKS_MAX). */
static uint16_t ffRepeat(uint16_t n, bool same)
{
  return same ? (uint16_t)((n == UINT16_MAX) ? n : n + 1u) : 0u;
}

static void ffEnter(ffState_t *s, ffPhase_t phase)
{
  s->phase = (uint8_t)phase;
  s->phaseUs = 0u;
  s->settleUs = 0u;
}

static void ffAbort(ffState_t *s, ffAbort_t reason)
{
  ffEnter(s, FF_PHASE_ABORT);
  s->abortReason = (uint8_t)reason;
}

/* Squared Euclidean norm of a vector of Q16.16 g (each |v[i]| <= 32 g), in
 * Q12.20 g^2: each component rounded to Q10 first, so the three squares
 * (each <= 2^30) and their sum (< 2^32) fit 32 bits. */
static uint32_t ffNormSqQ20(const int32_t v[3])
{
  uint32_t sum = 0u;  /* Q12.20 g^2 */
  for (int i = 0; i < 3; i++) {
    int32_t d10 = ffQ16ShiftRightRound(v[i], FF_DETECT_DROP_BITS); /* Q10 g, |d10| <= 2^15 */
    sum += (uint32_t)(d10 * d10);
  }
  return sum;
}

/* Held on the foot: | |acc| - 1 g | < FF_PERCH_ACC_TOL_Q16, judged on squares. */
static bool ffHeld(uint32_t accSqQ20)
{
  return accSqQ20 > FF_HELD_SQ_MIN_Q20 && accSqQ20 < FF_HELD_SQ_MAX_Q20;
}

static void ffOutputOff(ffOutput_t *out)
{
  out->mode = (uint8_t)FF_MODE_OFF;
  out->setpointPitchQ16 = 0;
  out->setpointThrust = 0u;
  for (int i = 0; i < 4; i++) {
    out->motorRatio[i] = 0u;
  }
  out->flapThrust = 0u;
}

/* Saturate a sample's acc at the sensor's range into acc[]; true when a
 * channel sits at or above the clip level. */
static bool ffAccClamp(const ffCoeffs_t *k, const int32_t in[3], int32_t acc[3])
{
  bool clipped = false;
  for (int i = 0; i < 3; i++) {
    acc[i] = ffQ16Clamp(in[i], -k->accRangeQ16, k->accRangeQ16);
    clipped = clipped || ffQ16AbsSat(acc[i]) >= k->accClipQ16;
  }
  return clipped;
}

bool ffCoreWatch(ffCore_t *core, const ffInput_t *in)
{
  if (core == NULL || in == NULL || core->coeffs.magic != FF_CORE_MAGIC) {
    return true;
  }
  const ffCoeffs_t *k = &core->coeffs;
  ffState_t *s = &core->state;
  if (!in->valid || s->phase != (uint8_t)FF_PHASE_APPROACH) {
    return s->watchCut;
  }
  int32_t acc[3];  /* Q16.16 g, within +-accRange */
  bool clipped = ffAccClamp(k, in->accQ16, acc);
  /* |mean|, |acc.x| <= 24 g: the difference fits. */
  int32_t detectQ16 = s->accMeanXQ16 - acc[0];  /* Q16.16 g, deceleration along body x */
  if (!s->watchSeen || detectQ16 > s->watchPeakQ16) {
    s->watchPeakQ16 = detectQ16;
  }
  s->watchSeen = true;
  s->watchClip = s->watchClip || clipped;
  s->watchCut = s->watchCut || clipped || detectQ16 > k->impactAccQ16;
  return s->watchCut;
}

void ffCoreStep(ffCore_t *core, const ffInput_t *in, ffOutput_t *out)
{
  if (out == NULL) {
    return;
  }
  ffOutputOff(out);
  out->impactTick = 0u;
  out->detectQ16 = 0;
  out->thetaQ16 = 0;
  out->thetaRateQ16 = 0;
  out->pitchQ16 = 0;
  out->pTermQ16 = 0;
  out->dTermQ16 = 0;
  if (core == NULL || in == NULL || core->coeffs.magic != FF_CORE_MAGIC) {
    out->phase = (uint8_t)FF_PHASE_ABORT;
    out->abortReason = (uint8_t)FF_ABORT_INPUT;
    return;
  }
  const ffCoeffs_t *k = &core->coeffs;
  ffState_t *s = &core->state;

  /* Never trust the sample: saturate the IMU at the sensor's range, reject
   * attitude outside +-180 deg. */
  int32_t acc[3];   /* Q16.16 g, within +-accRange */
  int32_t gyro[3];  /* Q16.16 deg/s, within +-gyroRange */
  bool accClipped = ffAccClamp(k, in->accQ16, acc);
  bool gyroClipped = false;
  for (int i = 0; i < 3; i++) {
    gyro[i] = ffQ16Clamp(in->gyroQ16[i], -k->gyroRangeQ16, k->gyroRangeQ16);
    gyroClipped = gyroClipped || ffQ16AbsSat(gyro[i]) >= k->gyroClipQ16;
  }
  bool gyroYClipped = ffQ16AbsSat(gyro[1]) >= k->gyroClipQ16;
  uint32_t dtUs = in->dtUs;  /* us, saturated: never trust the caller's clock */
  if (dtUs == 0u) {
    dtUs = FF_TICK_US;  /* a caller without a clock (zeroed field): nominal */
  }
  dtUs = (dtUs < FF_DT_MIN_US) ? FF_DT_MIN_US : ((dtUs > FF_DT_MAX_US) ? FF_DT_MAX_US : dtUs);
  bool valid = in->valid && ffInRange(in->rollQ16, -FF_ATTITUDE_MAX_Q16, FF_ATTITUDE_MAX_Q16) &&
               ffInRange(in->pitchQ16, -FF_ATTITUDE_MAX_Q16, FF_ATTITUDE_MAX_Q16);
  bool tickOk = !s->haveTick || in->tick == s->lastTick + 1u;
  s->lastTick = in->tick;
  s->haveTick = true;

  if (valid) {
    if (!s->haveSample) {
      /* Start the mean at the first sample, not at zero. (The stuck count
       * compares it with the zeroed state: one count at most, for an all-zero
       * first sample.) */
      s->accMeanXQ16 = acc[0];
      s->haveSample = true;
    }
    /* Stuck: one frozen channel is enough (a frozen gyro.y alone would fly
     * the flap on a constant rate). */
    uint16_t longest = 0u;
    for (int i = 0; i < 3; i++) {
      s->stuckCount[i] = ffRepeat(s->stuckCount[i], acc[i] == s->lastAccQ16[i]);
      s->stuckCount[i + 3] = ffRepeat(s->stuckCount[i + 3], gyro[i] == s->lastGyroQ16[i]);
      longest = (s->stuckCount[i] > longest) ? s->stuckCount[i] : longest;
      longest = (s->stuckCount[i + 3] > longest) ? s->stuckCount[i + 3] : longest;
      s->lastAccQ16[i] = acc[i];
      s->lastGyroQ16[i] = gyro[i];
    }
    s->stuckTicks = longest;
    s->clipTicks = (accClipped || gyroClipped) ? ffIncSat(s->clipTicks) : 0u;
  }

  /* |acc.x|, |mean| <= 16 g, so the deviation fits and stays within 32 g. */
  int32_t devXQ16 = acc[0] - s->accMeanXQ16;  /* Q16.16 g, acc.x - its running mean */
  int32_t detectQ16 = -devXQ16;                /* Q16.16 g, deceleration along body x */
  if (s->watchSeen && s->watchPeakQ16 > detectQ16) {
    detectQ16 = s->watchPeakQ16;  /* max-held over the watched 1 kHz samples */
  }
  bool hit = detectQ16 > k->impactAccQ16 || accClipped || s->watchClip;
  s->watchPeakQ16 = 0;
  s->watchSeen = false;
  s->watchClip = false;
  s->watchCut = false;
  /* theta = 90 deg + pitch - legAngle and d(pitch)/dt = -gyro.y (gyro.y > 0
   * is nose-down), so d(theta)/dt = -gyro.y, in rad/s. */
  int32_t rateQ16 = ffQMulShiftRoundSat(gyro[1], -FF_DEG2RAD_Q32, 32u);  /* Q16.16 rad/s */
  /* dtUs <= 5e4, so dt in Q0.32 s stays below 2^28. */
  int32_t dtQ32 = (int32_t)(dtUs * FF_US_Q32);                           /* Q0.32 s */
  int32_t pitchStepQ16 = ffQMulShiftRoundSat(gyro[1], -dtQ32, 32u);     /* Q16.16 deg this step */
  int32_t estPitchQ16 = valid ? in->pitchQ16 : s->lastEstPitchQ16;      /* Q16.16 deg */

  uint8_t cmd = in->cmd;
  ffPhase_t phase = (ffPhase_t)s->phase;
  bool active = phase == FF_PHASE_APPROACH || phase == FF_PHASE_IMPACT ||
                phase == FF_PHASE_FLIP || phase == FF_PHASE_FLAP;
  if (active) {
    ffAbort_t reason = FF_ABORT_NONE;
    if (!valid) {
      reason = FF_ABORT_INPUT;
    } else if (!tickOk) {
      reason = FF_ABORT_TICK;
    } else if (s->stuckTicks >= k->stuckTicks) {
      reason = FF_ABORT_SENSOR_STUCK;
    } else if (s->clipTicks >= k->clipTicks || (s->impact && gyroYClipped)) {
      reason = FF_ABORT_SENSOR_CLIPPED;
    } else if (cmd == (uint8_t)FF_CMD_STOP) {
      reason = FF_ABORT_STOP;
    }
    if (reason != FF_ABORT_NONE) {
      ffAbort(s, reason);
      active = false;
    }
  }

  phase = (ffPhase_t)s->phase;
  if (active) {
    s->phaseUs = ffAddSatU32(s->phaseUs, dtUs);
  }
  switch (phase) {
    case FF_PHASE_IDLE:
      if (cmd == (uint8_t)FF_CMD_START && valid) {
        ffEnter(s, FF_PHASE_APPROACH);
      }
      break;
    case FF_PHASE_APPROACH:
      /* No arm delay on the detector: a hit right after START is a real
       * wall (docs/detector.md), and ignoring it let the running mean
       * adapt to the vehicle pressing on the wall (issue 20). */
      if (hit) {
        ffEnter(s, FF_PHASE_IMPACT);
        s->impactTick = in->tick;
        s->impact = true;
        /* The estimator already sees the hit through its accelerometer: start
         * from the previous tick's estimate (this tick's rotation is added
         * below). */
        s->pitchQ16 = s->lastEstPitchQ16;
      } else if (s->phaseUs >= k->approachUs) {
        ffAbort(s, FF_ABORT_APPROACH_TIMEOUT);
      }
      break;
    default:
      break;
  }
  /* Pitch from the impact on: integrated gyro from the pre-impact estimate
   * (valid past 90 deg, where the Euler pitch folds). */
  if (s->impact && valid) {
    s->pitchQ16 = ffQ16AddSat(s->pitchQ16, pitchStepQ16);
  }
  if (valid && !s->impact) {
    s->lastEstPitchQ16 = estPitchQ16;
    s->accMeanXQ16 += ffQ16ShiftRightRound(devXQ16, FF_MEAN_SHIFT);
  }

  int32_t pitchOutQ16 = (s->impact) ? s->pitchQ16 : estPitchQ16;                  /* Q16.16 deg */
  int32_t thetaQ16 = ffDegToRadQ16(ffQ16AddSat(pitchOutQ16, k->thetaOffsetQ16));  /* Q16.16 rad */
  int32_t thetaErrQ16 = ffQ16SubSat(thetaQ16, k->thetaRefQ16);  /* Q16.16 rad, theta - thetaRef */

  if (phase == FF_PHASE_IMPACT) {
    ffEnter(s, FF_PHASE_FLIP);
    phase = FF_PHASE_FLIP;
  }
  bool flip = phase == FF_PHASE_FLIP;
  if (flip && k->strategy == (uint8_t)FF_STRATEGY_FLIP_AND_FLAP) {
    /* Flap on the turn from flipping up (theta falling faster than the
     * settled bound) to swinging down (theta rising). */
    if (rateQ16 < -k->flapArmRateQ16) {
      s->flapArmed = true;
    }
    if (s->flapArmed && rateQ16 > 0) {
      ffEnter(s, FF_PHASE_FLAP);
    } else if (s->phaseUs >= k->flipTimeoutUs) {
      ffAbort(s, FF_ABORT_FLIP_TIMEOUT);
    }
  } else if (flip || phase == FF_PHASE_FLAP) {
    /* The flip strategy's swing and the flap phase both end settled: slow,
     * near the reference, and held (a vehicle hanging on its foot feels
     * about 1 g; one that came off and falls feels about 0 g). */
    bool settled = ffQ16AbsSat(rateQ16) < k->perchRateQ16 &&
                   ffQ16AbsSat(thetaErrQ16) < k->perchBandQ16 &&
                   ffHeld(ffNormSqQ20(acc));
    s->settleUs = settled ? ffAddSatU32(s->settleUs, dtUs) : 0u;
    if (s->settleUs >= k->perchHoldUs) {
      ffEnter(s, FF_PHASE_PERCHED);
    } else if (s->phaseUs >= (flip ? k->flipTimeoutUs : k->flapTimeoutUs)) {
      ffAbort(s, flip ? FF_ABORT_FLIP_TIMEOUT : FF_ABORT_FLAP_TIMEOUT);
    }
  }

  /* PD thrust law: u = kd*rate - kp*(thetaRef - theta) [N]. */
  int32_t pTermQ16 = ffQ16MulSat(k->kpQ16, thetaErrQ16);                           /* Q16.16 N */
  int32_t dTermQ16 = ffQ16MulSat(k->kdQ16, rateQ16);                                 /* Q16.16 N */
  int32_t uQ16 = ffQ16AddSat(pTermQ16, dTermQ16);                                    /* Q16.16 N */
  /* fraction of full in Q16.16, clamped to [0, 1], then scaled by the UQ0.16
   * maximum: 65536 * 65535 + 32768 < 2^32, result <= 65535. */
  uint32_t fracQ16 = (uint32_t)ffQ16Clamp(ffQ16MulSat(uQ16, k->invFullScaleQ16), 0, FF_Q16_ONE);
  uint16_t flapThrust = (uint16_t)((fracQ16 * k->flapThrustMax + 32768u) >> 16);  /* UQ0.16 */

  phase = (ffPhase_t)s->phase;
  out->phase = (uint8_t)phase;
  out->abortReason = s->abortReason;
  if (phase == FF_PHASE_APPROACH) {
    out->mode = (uint8_t)FF_MODE_ATTITUDE;
    out->setpointPitchQ16 = k->setpointPitchQ16;
    out->setpointThrust = k->approachThrust;
  } else if (phase == FF_PHASE_FLAP) {
    out->mode = (uint8_t)FF_MODE_MOTORS;
    out->motorRatio[1] = flapThrust;
    out->motorRatio[2] = flapThrust;
    out->flapThrust = flapThrust;
  }
  out->impactTick = s->impactTick;
  out->detectQ16 = detectQ16;
  out->thetaQ16 = thetaQ16;
  out->thetaRateQ16 = rateQ16;
  out->pitchQ16 = pitchOutQ16;
  out->pTermQ16 = pTermQ16;
  out->dTermQ16 = dTermQ16;
}
