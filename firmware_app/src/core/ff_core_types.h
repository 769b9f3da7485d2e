/**
 * flipflap core types: the fixed-point configuration (ffConfig_t), the
 * caller-owned context (ffCore_t) and the limits every config field must lie
 * in. Included by ff_core.h; callers treat ffCore_t as opaque storage.
 *
 * Formats: Q16 = signed Q16.16 (65536 = 1.0 of the unit beside it);
 * UQ0.16 = unsigned, 65535 = full; "Ticks" = 100 Hz samples (10 ms each at the
 * nominal rate); "Us" = microseconds of real elapsed time (ffInput_t.dtUs).
 */
#ifndef FF_CORE_TYPES_H
#define FF_CORE_TYPES_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/** One unit in Q16.16. */
#define FF_Q16_ONE 65536

/*
 * The IMU, from the firmware's sensor type at run time (ffParams_t.sensor):
 * the same cf2 image drives the CF2.0's MPU-9250 or the CF2.1's BMI088
 * (platform_cf2.c, sensors.c). Full scales as the firmware configures them:
 * MPU-9250 acc +-16 g, gyro +-2000 deg/s (sensors_mpu9250_lps25h.c:63,66);
 * BMI088 acc +-24 g, gyro +-2000 deg/s (sensors_bmi088_bmp3xx.c:68-73).
 */
typedef enum {
  FF_SENSOR_MPU9250 = 0,  /* Crazyflie 2.0 (default) */
  FF_SENSOR_BMI088 = 1,   /* Crazyflie 2.1 */
  FF_SENSOR_COUNT = 2
} ffSensor_t;
#define FF_ACC_RANGE_MPU9250_Q16 (16 * FF_Q16_ONE)  /* Q16.16 g */
#define FF_ACC_RANGE_BMI088_Q16 (24 * FF_Q16_ONE)   /* Q16.16 g */
#define FF_GYRO_RANGE_Q16 (2000 * FF_Q16_ONE)       /* Q16.16 deg/s, both sensors */
/* The widest full scale of any sensor: the adapter saturates samples here,
 * the core then at the configured sensor's range. */
#define FF_ACC_RANGE_MAX_Q16 FF_ACC_RANGE_BMI088_Q16  /* Q16.16 g */
#define FF_ATTITUDE_MAX_Q16 (180 * FF_Q16_ONE) /* Q16.16 deg, |roll|,|pitch| beyond -> invalid */
/* Perched needs | |acc| - 1 g | below this: held on the foot, not falling. */
#define FF_PERCH_ACC_TOL_Q16 (FF_Q16_ONE / 2)  /* Q16.16 g */

/*
 * Config limits, inclusive, in the config's own units (Q16.16 of the unit,
 * or ticks). The adapter converts SI params and lets ffCoreConfigCheck judge
 * them, so these numbers are the only statement of the allowed ranges (the
 * Python side reads them through cffi).
 */
#define FF_CFG_TICKS_MAX 6000u                          /* ticks, 60 s for every duration */
#define FF_CFG_APPROACH_PITCH_MAX_Q16 (60 * FF_Q16_ONE) /* Q16.16 deg, min 0 */
#define FF_CFG_APPROACH_THRUST_MAX 65535u               /* thrust command, min 0 */
#define FF_CFG_IMPACT_ACC_MIN_Q16 (FF_Q16_ONE / 2)      /* Q16.16 g, 0.5 g */
#define FF_CFG_IMPACT_ACC_MAX_Q16 (16 * FF_Q16_ONE)     /* Q16.16 g, 16 g */
#define FF_CFG_GAIN_MAX_Q16 (100 * FF_Q16_ONE)          /* Q16.16 N/rad or N s/rad, min 0 */
#define FF_CFG_PD_FULL_SCALE_MIN_Q16 655                /* Q16.16 N, 0.01 N */
#define FF_CFG_PD_FULL_SCALE_MAX_Q16 (100 * FF_Q16_ONE) /* Q16.16 N, 100 N */
#define FF_CFG_THETA_REF_MIN_Q16 (90 * FF_Q16_ONE)      /* Q16.16 deg */
#define FF_CFG_THETA_REF_MAX_Q16 (270 * FF_Q16_ONE)     /* Q16.16 deg */
#define FF_CFG_LEG_ANGLE_MAX_Q16 (90 * FF_Q16_ONE)      /* Q16.16 deg, range +-max */
/* The settled bounds: below 1 deg/s and 0.5 deg the IMU's own noise and the
 * filter's ripple (a few 0.1 deg/s, tests/core) would keep a hanging vehicle
 * from ever counting as settled; above 200 deg/s a swing still under way would. */
#define FF_CFG_PERCH_RATE_MIN_Q16 FF_Q16_ONE            /* Q16.16 deg/s, 1 deg/s */
#define FF_CFG_PERCH_RATE_MAX_Q16 (200 * FF_Q16_ONE)    /* Q16.16 deg/s */
#define FF_CFG_PERCH_BAND_MIN_Q16 (FF_Q16_ONE / 2)      /* Q16.16 deg, 0.5 deg */
#define FF_CFG_PERCH_BAND_MAX_Q16 (90 * FF_Q16_ONE)     /* Q16.16 deg */
/* The flap arms once the flip-up is faster than this: above 5 deg/s so noise
 * around zero cannot arm it, at most 500 deg/s because the slowest useful
 * flip (0.5 m/s on a 15 cm leg, v cos 60 deg / L) turns at about 95 deg/s and
 * the gyro clips at 2000 deg/s. */
#define FF_CFG_FLAP_ARM_RATE_MIN_Q16 (5 * FF_Q16_ONE)   /* Q16.16 deg/s */
#define FF_CFG_FLAP_ARM_RATE_MAX_Q16 (500 * FF_Q16_ONE) /* Q16.16 deg/s */
/* A sensor's full scale (range) and the level at which a reading counts as
 * clipped (clip): the clip sits below the range because a saturated sensor
 * reads less than full scale after the firmware's scaling (ff_adapter.c). */
#define FF_CFG_ACC_RANGE_MIN_Q16 (2 * FF_Q16_ONE)       /* Q16.16 g */
#define FF_CFG_ACC_RANGE_MAX_Q16 FF_ACC_RANGE_MAX_Q16   /* Q16.16 g */
#define FF_CFG_GYRO_RANGE_MIN_Q16 (125 * FF_Q16_ONE)    /* Q16.16 deg/s */
#define FF_CFG_GYRO_RANGE_MAX_Q16 FF_GYRO_RANGE_Q16     /* Q16.16 deg/s */

/* Real elapsed time per step (ffInput_t.dtUs): nominal 10 ms; anything
 * outside [2, 50] ms is saturated to it (a caller's clock cannot stretch one
 * step's integration beyond 5 nominal ticks). */
#define FF_TICK_US 10000u   /* us, one nominal tick */
#define FF_DT_MIN_US 2000u  /* us */
#define FF_DT_MAX_US 50000u /* us */

/** The fixed-point configuration, built by ffAdapterConfigFromParams. */
typedef struct {
  uint8_t strategy;           /* ffStrategy_t */
  uint16_t approachThrust;    /* thrust command 0..65535 during the approach */
  uint16_t flapThrustMax;     /* UQ0.16 motor ratio at full PD output (65535 = full) */
  int32_t approachPitchQ16;   /* Q16.16 deg, nose-down pitch flown into the wall, >= 0 */
  uint32_t approachTicks;     /* ticks, approach longer than this aborts, >= 1 */
  int32_t impactAccQ16;       /* Q16.16 g, impact detector threshold */
  uint32_t armTicks;          /* ticks, < approachTicks; no longer disarms the detector (ff_core.h) */
  int32_t kpQ16;              /* Q16.16 N/rad, PD proportional gain */
  int32_t kdQ16;              /* Q16.16 N s/rad, PD derivative gain */
  int32_t pdFullScaleQ16;     /* Q16.16 N, PD output mapped to flapThrustMax */
  int32_t thetaRefQ16;        /* Q16.16 deg, perch reference (paper angle) */
  int32_t legAngleQ16;        /* Q16.16 deg, leg line vs body -x */
  int32_t perchRateQ16;       /* Q16.16 deg/s, settled rate bound, > 0 */
  int32_t perchBandQ16;       /* Q16.16 deg, settled angle band, > 0 */
  int32_t flapArmRateQ16;     /* Q16.16 deg/s, flip-up rate that arms the flap */
  uint32_t perchHoldTicks;    /* ticks settled -> perched, >= 1 */
  uint32_t flipTimeoutTicks;  /* ticks, longest flip phase, >= 1 */
  uint32_t flapTimeoutTicks;  /* ticks, longest flap phase, >= 1 */
  uint32_t stuckTicks;        /* samples with any one IMU channel unchanged -> fault, >= 1 */
  uint32_t clipTicks;         /* ticks with an IMU channel at its clip limit -> fault, >= 1 */
  int32_t accRangeQ16;        /* Q16.16 g, the accelerometer's full scale: samples saturate here */
  int32_t accClipQ16;         /* Q16.16 g, |acc| at or above this counts as clipped, in [range/2, range] */
  int32_t gyroRangeQ16;       /* Q16.16 deg/s, the gyro's full scale */
  int32_t gyroClipQ16;        /* Q16.16 deg/s, |gyro| at or above this counts as clipped, in [range/2, range] */
} ffConfig_t;

/** Coefficients derived once by ffCoreInit; constant while stepping. */
typedef struct {
  uint32_t magic;             /* FF_CORE_MAGIC once a valid config was accepted */
  uint8_t strategy;           /* ffStrategy_t */
  uint16_t approachThrust;    /* thrust command 0..65535 */
  uint16_t flapThrustMax;     /* UQ0.16 */
  int32_t setpointPitchQ16;   /* Q16.16 deg, setpoint frame: -approachPitch */
  uint32_t approachUs;        /* us */
  int32_t impactAccQ16;       /* Q16.16 g */
  int32_t kpQ16;              /* Q16.16 N/rad */
  int32_t kdQ16;              /* Q16.16 N s/rad */
  int32_t invFullScaleQ16;    /* Q16.16 1/N: PD output -> fraction of full (65536 = 1) */
  int32_t thetaRefQ16;        /* Q16.16 rad */
  int32_t thetaOffsetQ16;     /* Q16.16 deg, 90 - legAngle: theta = pitch + offset */
  int32_t perchRateQ16;       /* Q16.16 rad/s */
  int32_t perchBandQ16;       /* Q16.16 rad */
  int32_t flapArmRateQ16;     /* Q16.16 rad/s */
  uint32_t perchHoldUs;       /* us */
  uint32_t flipTimeoutUs;     /* us */
  uint32_t flapTimeoutUs;     /* us */
  uint32_t stuckTicks;        /* samples */
  uint32_t clipTicks;         /* samples */
  int32_t accRangeQ16;        /* Q16.16 g */
  int32_t accClipQ16;         /* Q16.16 g */
  int32_t gyroRangeQ16;       /* Q16.16 deg/s */
  int32_t gyroClipQ16;        /* Q16.16 deg/s */
} ffCoeffs_t;

/** Everything that changes while stepping (kept <= 128 bytes). */
typedef struct {
  int32_t lastAccQ16[3];      /* Q16.16 g, previous valid sample (stuck check) */
  int32_t lastGyroQ16[3];     /* Q16.16 deg/s, previous valid sample (stuck check) */
  int32_t accMeanXQ16;        /* Q16.16 g, running mean of acc.x before the impact (the detector's reference) */
  int32_t lastEstPitchQ16;    /* Q16.16 deg, estimator pitch of the previous valid tick */
  int32_t pitchQ16;           /* Q16.16 deg, gyro-tracked pitch after the impact */
  uint32_t lastTick;          /* tick of the previous step */
  uint32_t impactTick;        /* tick of the detected impact, 0 if none */
  uint32_t phaseUs;           /* us since the current phase was entered (saturating) */
  uint32_t settleUs;          /* us settled without a break (saturating) */
  uint16_t stuckCount[6];     /* consecutive samples each channel (acc x/y/z, gyro x/y/z) repeated */
  uint32_t stuckTicks;        /* the longest of stuckCount */
  uint32_t clipTicks;         /* consecutive samples with an IMU channel at its limit */
  uint8_t phase;              /* ffPhase_t */
  uint8_t abortReason;        /* ffAbort_t */
  bool haveSample;            /* lastAcc/lastGyro/accMean hold a sample */
  bool haveTick;              /* lastTick holds a tick */
  bool impact;                /* the impact happened: pitch is gyro-tracked */
  bool flapArmed;             /* flip-up seen (theta rate < -flapArmRate) */
  /* The cut watch (ffCoreWatch) since the previous tick: */
  int32_t watchPeakQ16;       /* Q16.16 g, largest detector statistic of the watched samples */
  bool watchSeen;             /* watchPeakQ16 holds a sample */
  bool watchClip;             /* a watched sample had an acc channel at its clip level */
  bool watchCut;              /* the watch detected the impact in the approach: motors cut */
} ffState_t;

_Static_assert(sizeof(ffState_t) <= 128, "ffState_t must stay within 128 bytes");

/** The caller-owned context: one per vehicle. */
typedef struct {
  ffCoeffs_t coeffs;
  ffState_t state;
} ffCore_t;

#endif /* FF_CORE_TYPES_H */
