// SPDX-License-Identifier: MIT
/**
 * flipflap params: shadow, validation, refusal.
 */
#include <stdatomic.h>
#include <stddef.h>
#include <string.h>

#include "param.h"
#include "platform.h"

#define DEBUG_MODULE "FLIPFLAP"
#include "debug.h"

#include "flipflap_params.h"

/*
 * The app's default approach: at most 1.5 s, the core's default too (one value
 * for the sim and the vehicle). At the default 30 deg the approach accelerates at up to
 * g tan 30 deg = 5.7 m/s^2: the paper's 2.4 m to the vertical wall take
 * sqrt(2 x 2.4 / 5.7) = 0.92 s without drag, so 1.5 s leaves room for drag and
 * a slow start while a missed wall ends after at most 1.5 s, not many metres on.
 */
#define FLIPFLAP_PARAMS_APPROACH_DEFAULT_S 1.5f

static ffParams_t shadow;           // written by the param system
static uint8_t go;                  // flipflap.go
static uint8_t bench;               // flipflap.bench
static uint8_t probeEnable;         // flipflap.probeEnable
static uint8_t probeMs = FLIPFLAP_PROBE_MS_DEFAULT;  // flipflap.probeMs [ms]
static ffParams_t valid;            // last valid set
static ffConfig_t validConfig;
static bool validOk;               // a set has passed the check
static atomic_bool dirty;
static atomic_bool benchChanged;
static bool isInit;
static paramVarId_t goId;
static paramVarId_t probeEnableId;

typedef struct {
  const char *name;     // param name inside the group
  uint8_t type;         // PARAM_UINT8 / PARAM_UINT16 / PARAM_FLOAT
  void *value;          // in the shadow
  const void *last;     // in the last valid set
  int error;            // the ffError_t that names this field
  paramVarId_t id;      // for client notifications
} flipflapParamEntry_t;

#define ENTRY(NAME, TYPE, FIELD, ERROR) \
  { .name = NAME, .type = TYPE, .value = &shadow.FIELD, .last = &valid.FIELD, .error = ERROR }

static flipflapParamEntry_t entries[] = {
  ENTRY("strategy", PARAM_UINT8, strategy, FF_ERR_STRATEGY),
  ENTRY("pitch", PARAM_FLOAT, approachPitch_deg, FF_ERR_APPROACH_PITCH),
  ENTRY("thrust", PARAM_FLOAT, approachThrust_N, FF_ERR_APPROACH_THRUST),
  ENTRY("duration", PARAM_FLOAT, approachDuration_s, FF_ERR_APPROACH_DURATION),
  ENTRY("impactAcc", PARAM_FLOAT, impactAcc_g, FF_ERR_IMPACT_ACC),
  ENTRY("armDelay", PARAM_FLOAT, armDelay_s, FF_ERR_ARM_DELAY),
  ENTRY("kp", PARAM_FLOAT, kp, FF_ERR_KP),
  ENTRY("kd", PARAM_FLOAT, kd, FF_ERR_KD),
  ENTRY("pdFullScale", PARAM_FLOAT, pdFullScale_N, FF_ERR_PD_FULL_SCALE),
  ENTRY("flapMax", PARAM_FLOAT, flapThrustMax, FF_ERR_FLAP_THRUST_MAX),
  ENTRY("thetaRef", PARAM_FLOAT, thetaRef_deg, FF_ERR_THETA_REF),
  ENTRY("legAngle", PARAM_FLOAT, legAngle_deg, FF_ERR_LEG_ANGLE),
  ENTRY("perchRate", PARAM_FLOAT, perchRate_dps, FF_ERR_PERCH_RATE),
  ENTRY("perchBand", PARAM_FLOAT, perchBand_deg, FF_ERR_PERCH_BAND),
  ENTRY("perchHold", PARAM_FLOAT, perchHold_s, FF_ERR_PERCH_HOLD),
  ENTRY("flipTimeout", PARAM_FLOAT, flipTimeout_s, FF_ERR_FLIP_TIMEOUT),
  ENTRY("flapTimeout", PARAM_FLOAT, flapTimeout_s, FF_ERR_FLAP_TIMEOUT),
  ENTRY("stuckTime", PARAM_FLOAT, stuckTime_s, FF_ERR_STUCK_TIME),
  ENTRY("clipTime", PARAM_FLOAT, clipTime_s, FF_ERR_CLIP_TIME),
  ENTRY("flapArmRate", PARAM_FLOAT, flapArmRate_dps, FF_ERR_FLAP_ARM_RATE),
};

#define ENTRY_COUNT (sizeof(entries) / sizeof(entries[0]))

static size_t flipflapParamsSize(uint8_t type)
{
  switch (type) {
    case PARAM_UINT8:
      return sizeof(uint8_t);
    case PARAM_UINT16:
      return sizeof(uint16_t);
    default:
      return sizeof(float);
  }
}

static bool flipflapParamsDiffers(const flipflapParamEntry_t *entry)
{
  return memcmp(entry->value, entry->last, flipflapParamsSize(entry->type)) != 0;
}

/** Value of a shadow or last-valid field, for the console. */
static double flipflapParamsAsDouble(uint8_t type, const void *address)
{
  switch (type) {
    case PARAM_UINT8:
      return (double)*(const uint8_t *)address;
    case PARAM_UINT16:
      return (double)*(const uint16_t *)address;
    default:
      return (double)*(const float *)address;
  }
}

static void flipflapParamsNotify(const flipflapParamEntry_t *entry)
{
  if (!PARAM_VARID_IS_VALID(entry->id)) {
    return;
  }
  // Writing through the param system tells a connected client the value it
  // sent was replaced; the callback this triggers finds the set valid.
  switch (entry->type) {
    case PARAM_UINT8:
      paramSetInt(entry->id, *(const uint8_t *)entry->value);
      break;
    case PARAM_UINT16:
      paramSetInt(entry->id, *(const uint16_t *)entry->value);
      break;
    default:
      paramSetFloat(entry->id, *(const float *)entry->value);
      break;
  }
}

static void flipflapParamsChanged(void)
{
  atomic_store(&dirty, true);
}

static void flipflapParamsBenchChanged(void)
{
  atomic_store(&benchChanged, true);
}

uint8_t flipflapParamsSensor(void)
{
  // The cf2 image carries both drivers and picks one at boot from the board
  // (platform_cf2.c:36-55, sensors.c:156); the enum's members exist only for
  // the drivers compiled in (platform.h:37-55).
  const SensorImplementation_t implementation = platformConfigGetSensorImplementation();
#ifdef CONFIG_SENSORS_BMI088_BMP3XX
  if (implementation == SensorImplementation_bmi088_bmp3xx) {
    return FF_SENSOR_BMI088;
  }
#endif
#ifdef CONFIG_SENSORS_BMI088_SPI
  if (implementation == SensorImplementation_bmi088_spi_bmp3xx) {
    return FF_SENSOR_BMI088;
  }
#endif
  (void)implementation;
  return FF_SENSOR_MPU9250;
}

void flipflapParamsDefault(ffParams_t *params)
{
  ffAdapterParamsDefault(params);
  // The sensor and its detector default (impactAcc), docs/detector.md.
  ffAdapterParamsSetSensor(params, flipflapParamsSensor());
  params->approachDuration_s = FLIPFLAP_PARAMS_APPROACH_DEFAULT_S;
}

void flipflapParamsInit(void)
{
  if (isInit) {
    return;
  }
  flipflapParamsDefault(&shadow);
  go = 0;
  bench = 0;
  probeEnable = 0;
  probeMs = FLIPFLAP_PROBE_MS_DEFAULT;
  atomic_init(&benchChanged, false);
  memset(&valid, 0, sizeof(valid));
  memset(&validConfig, 0, sizeof(validConfig));
  validOk = false;
  for (size_t i = 0; i < ENTRY_COUNT; i++) {
    entries[i].id = (paramVarId_t){ .id = 0xffffu, .index = 0xffffu };
  }
  goId = (paramVarId_t){ .id = 0xffffu, .index = 0xffffu };
  probeEnableId = goId;
  atomic_init(&dirty, false);
  isInit = true;
  // The defaults must pass the check; if they did not, no config is valid
  // and every start is refused.
  (void)flipflapParamsCheck();
}

void flipflapParamsLookUp(void)
{
  for (size_t i = 0; i < ENTRY_COUNT; i++) {
    entries[i].id = paramGetVarId("flipflap", entries[i].name);
  }
  goId = paramGetVarId("flipflap", "go");
  probeEnableId = paramGetVarId("flipflap", "probeEnable");
}

bool flipflapParamsTakeDirty(void)
{
  return atomic_exchange(&dirty, false);
}

int flipflapParamsCheck(void)
{
  const ffParams_t candidate = shadow;
  ffConfig_t config;
  const int err = ffAdapterConfigFromParams(&candidate, &config);
  if (err == FF_OK) {
    valid = candidate;
    validConfig = config;
    validOk = true;
    return FF_OK;
  }

  const flipflapParamEntry_t *named = NULL;
  for (size_t i = 0; i < ENTRY_COUNT; i++) {
    if (entries[i].error == err) {
      named = &entries[i];
      break;
    }
  }
  if (named != NULL) {
    DEBUG_PRINT("flipflap.%s = %.3f refused (%s: outside the core's range), kept %.3f\n",
                named->name, flipflapParamsAsDouble(named->type, named->value), ffErrorName(err),
                flipflapParamsAsDouble(named->type, named->last));
  } else {
    DEBUG_PRINT("params refused (%s), kept the last valid set\n", ffErrorName(err));
  }

  for (size_t i = 0; i < ENTRY_COUNT; i++) {
    if (flipflapParamsDiffers(&entries[i])) {
      memcpy(entries[i].value, entries[i].last, flipflapParamsSize(entries[i].type));
      flipflapParamsNotify(&entries[i]);
    }
  }
  return err;
}

const ffParams_t *flipflapParamsValid(void)
{
  return validOk ? &valid : NULL;
}

const ffConfig_t *flipflapParamsConfig(void)
{
  return validOk ? &validConfig : NULL;
}

uint8_t flipflapParamsBench(void)
{
  return *(volatile const uint8_t *)&bench;
}

bool flipflapParamsTakeBenchChanged(void)
{
  return atomic_exchange(&benchChanged, false);
}

/* A switch back to 0 through the param system, so a connected client sees it; directly before the look-up. */
static void flipflapParamsClear(paramVarId_t id, uint8_t *value)
{
  if (PARAM_VARID_IS_VALID(id)) {
    paramSetInt(id, 0);
  } else {
    *value = 0;
  }
}

uint8_t flipflapParamsProbeEnable(void)
{
  return *(volatile const uint8_t *)&probeEnable;
}

void flipflapParamsProbeReset(void)
{
  flipflapParamsClear(probeEnableId, &probeEnable);
}

uint8_t flipflapParamsProbeMs(void)
{
  return *(volatile const uint8_t *)&probeMs;
}

uint8_t flipflapParamsGo(void)
{
  return *(volatile const uint8_t *)&go;
}

void flipflapParamsGoReset(void)
{
  flipflapParamsClear(goId, &go);
}

/**
 * The maneuver's tunables (host_tools/names.py APP_PARAMS). Every write is
 * validated by the app task; a value outside the core's range is put back.
 */
PARAM_GROUP_START(flipflap)
/** @brief Strategy: 0 flip, 1 flip-and-flap [index] */
PARAM_ADD_WITH_CALLBACK(PARAM_UINT8, strategy, &shadow.strategy, &flipflapParamsChanged)
/** @brief Nose-down approach pitch [deg] */
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, pitch, &shadow.approachPitch_deg, &flipflapParamsChanged)
/** @brief Approach total thrust, converted to raw PWM by Foerster's CF2.0 map (battery compensation off) [N] */
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, thrust, &shadow.approachThrust_N, &flipflapParamsChanged)
/** @brief Longest approach before an abort [s] */
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, duration, &shadow.approachDuration_s, &flipflapParamsChanged)
/** @brief Impact detector threshold [g] */
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, impactAcc, &shadow.impactAcc_g, &flipflapParamsChanged)
/** @brief Detector disarmed for this long after the start [s] */
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, armDelay, &shadow.armDelay_s, &flipflapParamsChanged)
/** @brief Flap PD proportional gain [N/rad] */
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, kp, &shadow.kp, &flipflapParamsChanged)
/** @brief Flap PD derivative gain [N s/rad] */
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, kd, &shadow.kd, &flipflapParamsChanged)
/** @brief PD output that gives full flap thrust [N] */
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, pdFullScale, &shadow.pdFullScale_N, &flipflapParamsChanged)
/** @brief Rear motor ratio at full PD output [0..1] */
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, flapMax, &shadow.flapThrustMax, &flipflapParamsChanged)
/** @brief Perch reference, paper angle theta [deg] */
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, thetaRef, &shadow.thetaRef_deg, &flipflapParamsChanged)
/** @brief Leg line against body -x [deg] */
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, legAngle, &shadow.legAngle_deg, &flipflapParamsChanged)
/** @brief Settled when |d(theta)/dt| is below this [deg/s] */
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, perchRate, &shadow.perchRate_dps, &flipflapParamsChanged)
/** @brief Settled when |theta - thetaRef| is below this [deg] */
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, perchBand, &shadow.perchBand_deg, &flipflapParamsChanged)
/** @brief Settled this long counts as perched [s] */
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, perchHold, &shadow.perchHold_s, &flipflapParamsChanged)
/** @brief Longest flip phase [s] */
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, flipTimeout, &shadow.flipTimeout_s, &flipflapParamsChanged)
/** @brief Longest flap phase [s] */
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, flapTimeout, &shadow.flapTimeout_s, &flipflapParamsChanged)
/** @brief A sensor unchanged this long is a fault [s] */
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, stuckTime, &shadow.stuckTime_s, &flipflapParamsChanged)
/** @brief A sensor pinned at its clip limit this long is a fault [s] */
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, clipTime, &shadow.clipTime_s, &flipflapParamsChanged)
/** @brief The flap arms once the flip-up is faster than this [deg/s] */
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, flapArmRate, &shadow.flapArmRate_dps, &flipflapParamsChanged)
/** @brief Write 1 to start a maneuver, 0 to stop it; back to 0 at the end [0/1] */
PARAM_ADD(PARAM_UINT8, go, &go)
/** @brief 1: propellers-off bench mode, go accepted on the ground (console says so) [0/1] */
PARAM_ADD_WITH_CALLBACK(PARAM_UINT8, bench, &bench, &flipflapParamsBenchChanged)
/** @brief 1: fly the motor-cut probe once in hover (0 at boot, back to 0 after; docs/vehicles.md) [0/1] */
PARAM_ADD(PARAM_UINT8, probeEnable, &probeEnable)
/** @brief Motor-cut probe length, 5..40 (others refused at the probe) [ms] */
PARAM_ADD(PARAM_UINT8, probeMs, &probeMs)
PARAM_GROUP_STOP(flipflap)
