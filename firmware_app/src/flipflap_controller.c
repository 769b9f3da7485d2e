/**
 * flipflap controller: binds the portable core to the stabilizer loop.
 */
#include <stdbool.h>
#include <stdint.h>
#include <string.h>

#include "stabilizer_types.h"
#include "controller.h"
#include "controller_pid.h"
#include "supervisor.h"
#include "log.h"
#include "eventtrigger.h"

#define DEBUG_MODULE "FLIPFLAP"
#include "debug.h"

#include "ff_adapter.h"
#include "flipflap_controller.h"
#include "flipflap_handoff.h"
#include "flipflap_motors.h"
#include "flipflap_params.h"

/* Decoded by the host tools: one record per phase change, stamped in us by the uSD deck. */
EVENTTRIGGER(flipflapPhase, uint8, phase, uint32, tick)

#define FLIPFLAP_RAD_TO_DEG 57.29577951f
#define FLIPFLAP_Q16_TO_UNIT (1.0f / 65536.0f)

static ffCore_t core;
static ffOutput_t held;      // the core's command, held between 100 Hz ticks
static bool active;          // a maneuver owns the motors (START taken, no RESET yet)
static uint16_t beat;        // 100 Hz ticks stepped (status word, wraps at 32768)
static uint8_t lastPhase;    // phase of the previous tick, for the phase events
static bool stopLatched;     // a refusal was seen during a maneuver: stop at the next tick
// Kept off the stabilizer task's stack: the START's config and the approach setpoint.
static ffConfig_t startConfig;
static setpoint_t attitudeSetpoint;

// Log mirrors, written at 100 Hz from held.
static uint8_t logPhase;
static uint8_t logAbort;
static float logTheta;       // deg
static float logThetaRate;   // deg/s
static float logPitch;       // deg
static float logFlapThrust;  // fraction of full
static float logDetect;      // g
static float logPTerm;       // N
static float logDTerm;       // N
static uint32_t logImpactTick;

static void flipflapControllerInitCore(void)
{
  ffParams_t params;
  ffConfig_t config;
  ffAdapterParamsDefault(&params);
  int err = ffAdapterConfigFromParams(&params, &config);
  if (err == FF_OK) {
    err = ffCoreInit(&core, &config);
  }
  if (err != FF_OK) {
    DEBUG_PRINT("default config refused: %s\n", ffErrorName(err));
  }
}

static void flipflapControllerUpdateLogs(void)
{
  logPhase = held.phase;
  logAbort = held.abortReason;
  logTheta = (float)held.thetaQ16 * FLIPFLAP_Q16_TO_UNIT * FLIPFLAP_RAD_TO_DEG;
  logThetaRate = (float)held.thetaRateQ16 * FLIPFLAP_Q16_TO_UNIT * FLIPFLAP_RAD_TO_DEG;
  logPitch = (float)held.pitchQ16 * FLIPFLAP_Q16_TO_UNIT;
  logFlapThrust = ffAdapterRatioToUnit(held.flapThrust);
  logDetect = (float)held.detectQ16 * FLIPFLAP_Q16_TO_UNIT;
  logPTerm = (float)held.pTermQ16 * FLIPFLAP_Q16_TO_UNIT;
  logDTerm = (float)held.dTermQ16 * FLIPFLAP_Q16_TO_UNIT;
  logImpactTick = held.impactTick;
}

static void flipflapControllerTriggerPhase(uint32_t tick)
{
  if (held.phase == lastPhase) {
    return;
  }
  lastPhase = held.phase;
  eventTrigger_flipflapPhase_payload.phase = held.phase;
  eventTrigger_flipflapPhase_payload.tick = tick;
  eventTrigger(&eventTrigger_flipflapPhase);
}

static bool flipflapControllerIsTerminal(uint8_t phase)
{
  return (phase == FF_PHASE_PERCHED) || (phase == FF_PHASE_ABORT);
}

/** One 100 Hz tick: requests, safety stop, sensor sample -> core -> held. */
static void flipflapControllerTick(const sensorData_t *sensors, const state_t *state,
                                   const stabilizerStep_t stabilizerStep)
{
  uint8_t cmd = FF_CMD_NONE;

  switch (flipflapHandoffTake(flipflapHandoffShared(), &startConfig)) {
    case FLIPFLAP_REQUEST_START:
      // A refused config leaves the core unusable: it then reports an abort
      // with motors off, which ends the maneuver through the app.
      (void)ffCoreInit(&core, &startConfig);
      active = true;
      stopLatched = false;
      cmd = FF_CMD_START;
      break;
    case FLIPFLAP_REQUEST_STOP:
      cmd = FF_CMD_STOP;
      break;
    case FLIPFLAP_REQUEST_RESET:
      ffCoreReset(&core);
      active = false;
      stopLatched = false;
      break;
    default:
      break;
  }

  // A stop seen at any 1 kHz call since the last tick reaches the core now
  // (one tick after a START, so the core is out of idle to be stopped).
  if (active && stopLatched && cmd != FF_CMD_START && !flipflapControllerIsTerminal(held.phase)) {
    cmd = FF_CMD_STOP;
  }

  const uint32_t tick = stabilizerStep / (RATE_MAIN_LOOP / RATE_100_HZ);
  ffInput_t in;
  (void)ffAdapterSampleFromSi(sensors->acc.axis, sensors->gyro.axis,
                              state->attitude.roll, state->attitude.pitch, tick, cmd, &in);
  ffCoreStep(&core, &in, &held);

  beat = (uint16_t)((beat + 1u) & 0x7fffu);
  const flipflapStatus_t status = {
    .phase = held.phase,
    .abortReason = held.abortReason,
    .active = active,
    .beat = beat,
  };
  flipflapHandoffPublish(flipflapHandoffShared(), &status);
  flipflapControllerUpdateLogs();
  flipflapControllerTriggerPhase(tick);
}

void controllerOutOfTreeInit(void)
{
  // The params' defaults are in place before any client can read them.
  flipflapParamsInit();
  controllerPidInit();
  flipflapHandoffInit(flipflapHandoffShared());
  memset(&held, 0, sizeof(held));
  active = false;
  stopLatched = false;
  beat = 0;
  lastPhase = FF_PHASE_IDLE;
  flipflapControllerInitCore();
}

bool controllerOutOfTreeTest(void)
{
  return controllerPidTest();
}

void controllerOutOfTree(control_t *control, const setpoint_t *setpoint,
                         const sensorData_t *sensors, const state_t *state,
                         const stabilizerStep_t stabilizerStep)
{
  const bool refused = flipflapSetpointIsNull(setpoint) || !supervisorCanFly();
  if (active && refused) {
    stopLatched = true;
  }

  if (RATE_DO_EXECUTE(RATE_100_HZ, stabilizerStep)) {
    flipflapControllerTick(sensors, state, stabilizerStep);
  }

  if (!active) {
    // No maneuver: fly the commander's setpoint as the stock firmware would.
    controllerPid(control, setpoint, sensors, state, stabilizerStep);
    if (refused) {
      flipflapControlOff(control);
    }
    return;
  }

  float forces[STABILIZER_NR_OF_MOTORS];
  flipflapDrive_t drive = flipflapMotorsFromOutput(&held, forces);
  if (refused || stopLatched) {
    drive = FLIPFLAP_DRIVE_OFF;
  }
  switch (drive) {
    case FLIPFLAP_DRIVE_ATTITUDE:
      flipflapSetpointAttitude(&attitudeSetpoint, (float)held.setpointPitchQ16 * FLIPFLAP_Q16_TO_UNIT,
                               (float)held.setpointThrust);
      controllerPid(control, &attitudeSetpoint, sensors, state, stabilizerStep);
      break;
    case FLIPFLAP_DRIVE_FORCE:
      control->controlMode = controlModeForce;
      for (int i = 0; i < STABILIZER_NR_OF_MOTORS; i++) {
        control->normalizedForces[i] = forces[i];
      }
      break;
    default:
      flipflapControlOff(control);
      break;
  }
}

const ffOutput_t *flipflapControllerOutput(void)
{
  return &held;
}

/**
 * The maneuver as the core sees it, at 100 Hz. Names and units are the host
 * tools' (host_tools/names.py APP_LOGS).
 */
LOG_GROUP_START(flipflap)
/** @brief Maneuver phase, index into names.PHASES (0 idle .. 6 abort) [index] */
LOG_ADD(LOG_UINT8, phase, &logPhase)
/** @brief Abort reason, index into names.ABORT_REASONS (0 none) [index] */
LOG_ADD(LOG_UINT8, abort, &logAbort)
/** @brief Tracked paper angle theta, leg line from the wall's up [deg] */
LOG_ADD(LOG_FLOAT, theta, &logTheta)
/** @brief Rate of theta, d(theta)/dt [deg/s] */
LOG_ADD(LOG_FLOAT, thetaRate, &logThetaRate)
/** @brief Tracked pitch, nose up positive, not folded at 90 deg [deg] */
LOG_ADD(LOG_FLOAT, pitch, &logPitch)
/** @brief Rear-pair thrust command, fraction of full thrust [0..1] */
LOG_ADD(LOG_FLOAT, flapThrust, &logFlapThrust)
/** @brief Impact detector signal [g] */
LOG_ADD(LOG_FLOAT, detect, &logDetect)
/** @brief PD proportional term -kp*(thetaRef - theta) [N] */
LOG_ADD(LOG_FLOAT, pTerm, &logPTerm)
/** @brief PD derivative term kd*d(theta)/dt [N] */
LOG_ADD(LOG_FLOAT, dTerm, &logDTerm)
/** @brief 100 Hz tick of the detected impact, 0 if none [tick] */
LOG_ADD(LOG_UINT32, impactTick, &logImpactTick)
LOG_GROUP_STOP(flipflap)
