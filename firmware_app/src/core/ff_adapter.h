/**
 * Boundary adapter between SI/firmware units (float) and the portable core
 * (fixed point). Floats are allowed here and nowhere else on the step path.
 * Compiled into the firmware app and into the cffi module alike, so the
 * simulation quantizes exactly as the vehicle does.
 */
#ifndef FF_ADAPTER_H
#define FF_ADAPTER_H

#include "ff_core.h"

/**
 * Every tunable of the maneuver in SI-ish units, as the firmware params and
 * the Python tools name them (see host_tools/names.py). Ranges are enforced
 * by ffAdapterConfigFromParams, which returns the ffError_t of the first bad
 * field.
 */
typedef struct {
  uint8_t strategy;          /* ffStrategy_t */
  float approachPitch_deg;   /* nose-down pitch flown into the wall [deg] */
  float approachThrust_N;    /* total thrust of the four rotors during the approach [N] */
  float approachDuration_s;  /* approach longer than this aborts [s] */
  float impactAcc_g;         /* impact detector threshold [g] */
  float armDelay_s;          /* below approachDuration_s; no longer disarms the detector (docs/detector.md) [s] */
  float kp;                  /* PD proportional gain, paper units [N/rad] */
  float kd;                  /* PD derivative gain, paper units [N s/rad] */
  float pdFullScale_N;       /* PD output mapped to full flap thrust [N] */
  float flapThrustMax;       /* rear motor ratio at full PD output [0..1] */
  float thetaRef_deg;        /* perch reference, paper angle [deg] */
  float legAngle_deg;        /* leg line vs body -x: theta = 90 + pitch - legAngle [deg] */
  float perchRate_dps;       /* |d(theta)/dt| below this counts as settled [deg/s] */
  float perchBand_deg;       /* |theta - thetaRef| below this counts as settled [deg] */
  float perchHold_s;         /* settled this long -> perched [s] */
  float flipTimeout_s;       /* longest flip phase [s] */
  float flapTimeout_s;       /* longest flap phase [s] */
  float stuckTime_s;         /* a sensor unchanged this long is a fault [s] */
  float clipTime_s;          /* a sensor pinned at its clip limit this long is a fault [s] */
  float flapArmRate_dps;     /* flip-up rate |d(theta)/dt| that arms the flap [deg/s] */
  uint8_t sensor;            /* ffSensor_t: the IMU the firmware drives; sets the clip limits */
} ffParams_t;

/** The paper's defaults (kp = 0.1, kd = 1.5, approach 30 deg, level: 0.476 N), MPU-9250. */
void ffAdapterParamsDefault(ffParams_t *params);

/**
 * Select the IMU (ffSensor_t, from the firmware's sensor type at run time)
 * and that sensor's detector default (impactAcc_g; docs/detector.md). An
 * unknown sensor is stored as given: ffAdapterConfigFromParams refuses it
 * (FF_ERR_SENSOR).
 */
void ffAdapterParamsSetSensor(ffParams_t *params, uint8_t sensor);

/**
 * The percentage of a sensor's full scale at and above which a reading
 * counts as clipped. A saturated sensor reads less than full scale after the
 * firmware's scaling: the MPU-9250's acc 15.9995 g / accScale
 * (sensors_mpu9250_lps25h.c:340-342, mpu6500.h:428; accScale is the measured
 * 1 g at rest, sensors_mpu9250_lps25h.c:607-612, within the datasheet's
 * +-3 % sensitivity tolerance), its gyro (32767 - bias) x 4000 / 65536 deg/s
 * (sensors_mpu9250_lps25h.c:334-336, mpu6500.h:423); the BMI088 alike
 * (sensors_bmi088_bmp3xx.c:326-339, 688). 97 % covers accScale up to 1.03 and
 * a gyro bias under 59.9 deg/s ((32767 - bias) x 4000 / 65536 >= 1940 deg/s
 * holds for a bias up to 982 LSB, 59.94 deg/s).
 */
#define FF_ADAPTER_CLIP_PERCENT 97

/**
 * Range-check params and convert them to the core's fixed-point config.
 * Returns FF_OK or the ffError_t of the first bad field (NaN and infinities
 * are bad); config is written only on FF_OK.
 */
int ffAdapterConfigFromParams(const ffParams_t *params, ffConfig_t *config);

/**
 * Largest total approach thrust [N]: just under four motors at full command
 * on Foerster's quadratic (ffAdapterThrustCommandFromN). It converts to
 * 65,525, not 65,535: full command is 4 x 0.159715 = 0.638859 N, which the
 * range (rounded down to 4 digits) does not reach.
 */
#define FF_ADAPTER_THRUST_MAX_N 0.6387f

/**
 * Total thrust [N] -> the raw PWM command (0..65535) that gives it with the
 * firmware's battery compensation off (app-config), inverting the per-motor
 * map of Foerster 2015 (System Identification of the Crazyflie 2.0, the
 * paper's vehicle): F = 2.130295e-11 u^2 + 1.032633e-6 u + 5.484560e-4 N.
 * Below the zero-command force (2.2 mN in all) -> 0; above
 * FF_ADAPTER_THRUST_MAX_N -> 65535. Exact to within 1 count (Newton steps
 * on the quadratic, no libm). Off the 100 Hz path.
 */
uint16_t ffAdapterThrustCommandFromN(float total_N);

/**
 * Convert one firmware sample to the core's input. acc [g], gyro [deg/s],
 * roll/pitch [deg]. acc saturates at the widest sensor range (24 g), gyro
 * at 2000 deg/s (the core then saturates at the configured sensor's range);
 * returns false (and writes a sample the core aborts on) when any value is
 * NaN or infinite. The step's elapsed time is set to the nominal 10 ms
 * (FF_TICK_US); a caller with a clock (the firmware) overwrites in->dtUs.
 */
bool ffAdapterSampleFromSi(const float acc_g[3], const float gyro_dps[3],
                           float roll_deg, float pitch_deg, uint32_t tick,
                           uint8_t cmd, ffInput_t *in);

/** UQ0.16 motor ratio -> normalized force 0..1 for controlModeForce. */
float ffAdapterRatioToUnit(uint16_t ratio);

#endif /* FF_ADAPTER_H */
