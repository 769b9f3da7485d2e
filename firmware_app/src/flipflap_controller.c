/**
 * flipflap controller: binds the portable core to the stabilizer loop.
 */
#include <stdbool.h>
#include <stdint.h>
#include <string.h>

#include "stabilizer_types.h"
#include "commander.h"
#include "controller.h"
#include "controller_pid.h"
#include "supervisor.h"
#include "log.h"
#include "eventtrigger.h"
#include "usec_time.h"

#define DEBUG_MODULE "FLIPFLAP"
#include "debug.h"

#include "ff_adapter.h"
#include "flipflap_app.h"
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
static bool lost;            // (re)initialised while a maneuver ran: motors off until RESET
static bool startLost;       // (re)initialised with a START pending: that START is lost when taken
static bool haveTick;        // tick/lastStep/lastUs hold the previous 100 Hz tick
static uint32_t tick;        // 100 Hz ticks, counted from the step counter's differences (wraps mod 2^32)
static stabilizerStep_t lastStep;
static uint64_t lastUs;      // usecTimestamp() of the previous 100 Hz tick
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
      // A START posted before a (re)init is taken lost: it ends at once.
      (void)ffCoreInit(&core, &startConfig);
      active = true;
      lost = startLost;
      stopLatched = startLost;
      startLost = false;
      cmd = FF_CMD_START;
      break;
    case FLIPFLAP_REQUEST_STOP:
      cmd = FF_CMD_STOP;
      break;
    case FLIPFLAP_REQUEST_RESET:
      ffCoreReset(&core);
      active = false;
      stopLatched = false;
      lost = false;
      startLost = false;
      break;
    default:
      break;
  }

  // A stop seen at any 1 kHz call since the last tick reaches the core now
  // (one tick after a START, so the core is out of idle to be stopped).
  if (active && stopLatched && cmd != FF_CMD_START && !flipflapControllerIsTerminal(held.phase)) {
    cmd = FF_CMD_STOP;
  }

  // The tick advances by the 100 Hz periods between two calls, rounded, so a
  // missed tick still shows as a jump while the step counter's wrap (2^32 is
  // no multiple of 10: that gap is 6 steps) does not. The step's real time
  // comes from the microsecond clock: the loop is paced by the IMU, about
  // 1 % fast or slow, not by 10 ms.
  const uint64_t nowUs = usecTimestamp();
  uint32_t dtUs = 0u;  // 0: the core takes the nominal 10 ms
  if (haveTick) {
    const uint32_t steps = (uint32_t)(stabilizerStep - lastStep);
    const uint32_t perTick = RATE_MAIN_LOOP / RATE_100_HZ;
    tick += (steps + perTick / 2u) / perTick;
    const uint64_t elapsedUs = nowUs - lastUs;
    dtUs = (elapsedUs > UINT32_MAX) ? UINT32_MAX : (uint32_t)elapsedUs;
  } else {
    tick = stabilizerStep / (RATE_MAIN_LOOP / RATE_100_HZ);
    haveTick = true;
  }
  lastStep = stabilizerStep;
  lastUs = nowUs;

  ffInput_t in;
  (void)ffAdapterSampleFromSi(sensors->acc.axis, sensors->gyro.axis,
                              state->attitude.roll, state->attitude.pitch, tick, cmd, &in);
  in.dtUs = dtUs;
  if (lost) {
    // A maneuver was running when the controller was (re)initialised: its
    // core state is gone, so it ends here, motors off, as an abort the app
    // sees; only the app's RESET (after the end hold) clears it.
    memset(&held, 0, sizeof(held));
    held.phase = FF_PHASE_ABORT;
    held.abortReason = FF_ABORT_STOP;
    held.mode = FF_MODE_OFF;
  } else {
    ffCoreStep(&core, &in, &held);
  }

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
  // Writing stabilizer.controller (0, auto, selects this controller again)
  // runs this while a maneuver may be flying: that maneuver must end with
  // motors off, not fall back to idle while the app's approach setpoint is
  // still in the commander.
  const bool wasActive = active;
  // A START the app posted in the <= 10 ms before this re-init is a maneuver
  // too: the app takes "no longer pending" as "taken" and feeds its approach
  // setpoint, so the START must survive and end with motors off when taken.
  const bool startPending = flipflapHandoffPending(flipflapHandoffShared()) == FLIPFLAP_REQUEST_START;
  // The params' defaults are in place before any client can read them.
  flipflapParamsInit();
  controllerPidInit();
  if (!wasActive && !startPending) {
    // The app's pending request and the status word stay valid across a
    // re-init during a maneuver: the app must see the abort and post RESET.
    flipflapHandoffInit(flipflapHandoffShared());
  }
  memset(&held, 0, sizeof(held));
  active = wasActive;
  stopLatched = wasActive;
  lost = wasActive;
  startLost = startPending;
  haveTick = false;
  beat = 0;
  lastPhase = FF_PHASE_IDLE;
  flipflapControllerInitCore();
  if (wasActive) {
    held.phase = FF_PHASE_ABORT;
    held.abortReason = FF_ABORT_STOP;
    DEBUG_PRINT("controller re-initialised during a maneuver: motors off\n");
  }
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
  // The app feeds the commander at the high-level commander's priority, below
  // the client's: any setpoint from the client (or an external receiver)
  // raises the commander's priority and stays there, refusing the app's
  // later writes, so no client packet is overwritten before this call sees it.
  const bool clientSetpoint = commanderGetActivePriority() > FLIPFLAP_COMMANDER_PRIORITY;
  if (active && (refused || clientSetpoint)) {
    stopLatched = true;
  }

  // The cut watch: the detector on every 1 kHz sample cuts the motors on the
  // sample that shows the hit; the core confirms it at its next tick.
  bool watchCut = false;
  if (active) {
    ffInput_t watchIn;
    (void)ffAdapterSampleFromSi(sensors->acc.axis, sensors->gyro.axis, state->attitude.roll,
                                state->attitude.pitch, 0u, FF_CMD_NONE, &watchIn);
    watchCut = ffCoreWatch(&core, &watchIn);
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
  if (refused || stopLatched || watchCut) {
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
