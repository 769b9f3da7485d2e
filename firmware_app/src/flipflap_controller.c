// SPDX-License-Identifier: MIT
/**
 * flipflap controller: binds the portable core to the stabilizer loop.
 */
#include <limits.h>
#include <stdbool.h>
#include <stdint.h>
#include <string.h>

#include "stabilizer_types.h"
#include "commander.h"
#include "controller.h"
#include "controller_pid.h"
#include "supervisor.h"
#include "log.h"
#include "usec_time.h"
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wabsolute-value"  // the firmware's math3d.h, see flipflap_app.c
#include "planner.h"
#include "crtp_commander_high_level.h"
#pragma GCC diagnostic pop

#include "ff_adapter.h"
#include "flipflap_app.h"
#include "flipflap_controller.h"
#include "flipflap_handoff.h"
#include "flipflap_motors.h"
#include "flipflap_params.h"

#define FLIPFLAP_RAD_TO_DEG 57.29577951f
#define FLIPFLAP_Q16_TO_UNIT (1.0f / 65536.0f)

/*
 * Free fall in flip or flap: the vehicle let go of the wall. Every axis of a
 * falling body's accelerometer reads about 0 g (the supervisor's own free-fall
 * test is each axis under 0.1 g, supervisor.c:312,330); hanging on the leg or
 * swinging on it reads about 1 g or more. 0.3 g leaves room for the spin of a
 * tumbling fall (0.3 g at the IMU's ~1 cm from the CoM is 17 rad/s) and the
 * filters' lag; 30 ms of it (3 of the core's ticks) is not a bounce.
 */
#define FLIPFLAP_FREE_FALL_G 0.3f
#define FLIPFLAP_FREE_FALL_MS 30u

/*
 * The thrust command of ordinary flight, averaged before a START, is the hover
 * command the approach-timeout level hold flies: measured on this vehicle and
 * battery rather than assumed. 1/256 per 1 ms sample: a 0.26 s time constant,
 * many attitude-loop periods, short against a battery's sag.
 */
#define FLIPFLAP_HOVER_MEAN_GAIN (1.0f / 256.0f)
/* The mean is used once it has seen four time constants of flight (98 % settled). */
#define FLIPFLAP_HOVER_MEAN_MIN_SAMPLES 1024u

/*
 * The motor-cut probe's hover test (docs/vehicles.md): level within 5 deg (the estimator's roll and
 * pitch) and still within 0.2 m/s vertically (stateEstimate.vz), so the specific force before the
 * cut is the hover's 1 g along body z the spin-down fit starts from.
 */
#define FLIPFLAP_PROBE_LEVEL_DEG 5.0f
#define FLIPFLAP_PROBE_STILL_MPS 0.2f
/* stateEstimate.z as whole mm in the handoff, saturated here (1000 km: no vehicle's height). */
#define FLIPFLAP_HEIGHT_MM_LIMIT 1000000000.0f

static ffCore_t core;
static ffOutput_t held;      // the core's command, held between 100 Hz ticks
static bool active;          // a maneuver owns the motors (START taken, no RESET yet)
static uint16_t beat;        // 100 Hz ticks stepped (status word, wraps at 32768)
static uint8_t lastPhase;    // phase of the previous tick, for the phase events
static bool stopLatched;     // a refusal was seen during a maneuver: stop at the next tick
static bool lost;            // (re)initialised while a maneuver ran: motors off until RESET
static bool lostLevel;       // ... while it flew the approach or the level hold: level at hover thrust instead
static bool startLost;       // (re)initialised with a START pending: that START is lost when taken
static bool handedBack;      // the maneuver ended by handing the motors to the commander's setpoint
static uint8_t cause;        // flipflapCause_t latched with stopLatched or handedBack
static uint32_t freeFallMs;  // ms of consecutive free-fall samples in flip or flap
static float hoverMean;      // thrust command 0..65535, mean of ordinary flight (no maneuver)
static uint32_t hoverSamples; // samples in hoverMean, saturating
static uint32_t probeLeft;   // samples of the motor-cut probe still to cut (0: none)
static uint32_t stillMs;     // ms of ordinary flight level and still, saturating
static uint32_t quietMs;     // ms since this controller last commanded thrust above idle, saturating
static bool haveTick;        // tick/lastStep/lastUs hold the previous 100 Hz tick
static uint32_t tick;        // 100 Hz ticks, counted from the step counter's differences (wraps mod 2^32)
static stabilizerStep_t lastStep;
static uint64_t lastUs;      // usecTimestamp() of the previous 100 Hz tick
// Kept off the stabilizer task's stack: the START's config and the approach setpoint.
static ffConfig_t startConfig;
static setpoint_t attitudeSetpoint;
static setpoint_t nullSetpoint;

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
  flipflapParamsDefault(&params);
  int err = ffAdapterConfigFromParams(&params, &config);
  if (err == FF_OK) {
    err = ffCoreInit(&core, &config);
  }
  if (err != FF_OK) {
    atomic_fetch_or(&flipflapHandoffShared()->notes, FLIPFLAP_NOTE_DEFAULTS_REFUSED);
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

/* The app task fires the uSD event: eventTrigger can block on the deck's mutex (usddeck.c). */
static void flipflapControllerQueuePhase(uint32_t tick)
{
  if (held.phase == lastPhase) {
    return;
  }
  lastPhase = held.phase;
  (void)flipflapHandoffPushPhase(flipflapHandoffShared(), held.phase, tick);
}

static bool flipflapControllerIsTerminal(uint8_t phase)
{
  return (phase == FF_PHASE_PERCHED) || (phase == FF_PHASE_ABORT);
}

/* A missed wall: the core's approach timeout, flown level at hover thrust until the app hands it back. */
static bool flipflapControllerIsLevelHold(void)
{
  return ((held.phase == FF_PHASE_ABORT) && (held.abortReason == FF_ABORT_APPROACH_TIMEOUT)) || lostLevel;
}

/* The phases in which the motors fly the commander's kind of setpoint, so handing back drops nothing. */
static bool flipflapControllerCanHandBack(void)
{
  return (held.phase == FF_PHASE_APPROACH) || flipflapControllerIsLevelHold();
}

static void flipflapControllerLatchStop(uint8_t why)
{
  if (!stopLatched && !handedBack) {
    cause = why;
  }
  stopLatched = true;
}

uint16_t flipflapControllerHoverThrust(void)
{
  const unsigned int measured = atomic_load(&flipflapHandoffShared()->hoverThrust);
  if (measured > 0u) {
    return (uint16_t)measured;
  }
  // No ordinary flight seen (a bench start): the paper's 42 g vehicle's weight
  // (0.042 kg x 9.81 m/s^2) through Foerster's raw-PWM map.
  return ffAdapterThrustCommandFromN(FLIPFLAP_HOVER_WEIGHT_N);
}

/** One 100 Hz tick: requests, safety stop, sensor sample -> core -> held. */
static void flipflapControllerTick(const sensorData_t *sensors, const state_t *state,
                                   const stabilizerStep_t stabilizerStep)
{
  uint8_t cmd = FF_CMD_NONE;
  // Read before the take: the app may write the slot again once it is taken.
  const uint8_t probeMs = (flipflapHandoffPending(flipflapHandoffShared()) == FLIPFLAP_REQUEST_PROBE)
                              ? flipflapHandoffShared()->probeMs : 0u;

  switch (flipflapHandoffTake(flipflapHandoffShared(), &startConfig)) {
    case FLIPFLAP_REQUEST_PROBE:
      // Cut from this very sample; a maneuver's START (never posted while a probe runs) would end it.
      if (!active) {
        probeLeft = probeMs;
        atomic_store(&flipflapHandoffShared()->probeCutUs, (unsigned int)(uint32_t)usecTimestamp());
        atomic_fetch_add(&flipflapHandoffShared()->probeCuts, 1u);
        atomic_store(&flipflapHandoffShared()->probeLeftMs, (unsigned int)probeLeft);
      }
      break;
    case FLIPFLAP_REQUEST_START:
      probeLeft = 0u;
      atomic_store(&flipflapHandoffShared()->probeLeftMs, 0u);
      // A refused config leaves the core unusable: it then reports an abort
      // with motors off, which ends the maneuver through the app.
      // A START posted before a (re)init is taken lost: it ends at once.
      (void)ffCoreInit(&core, &startConfig);
      active = true;
      lost = startLost;
      lostLevel = false;
      stopLatched = startLost;
      cause = startLost ? FLIPFLAP_CAUSE_REINIT : FLIPFLAP_CAUSE_NONE;
      handedBack = false;
      freeFallMs = 0;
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
      lostLevel = false;
      startLost = false;
      handedBack = false;
      cause = FLIPFLAP_CAUSE_NONE;
      break;
    default:
      break;
  }

  // A stop seen at any 1 kHz call since the last tick reaches the core now
  // (one tick after a START, so the core is out of idle to be stopped).
  if (active && (stopLatched || handedBack) && cmd != FF_CMD_START && !flipflapControllerIsTerminal(held.phase)) {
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

  beat = (uint16_t)((beat + 1u) % FLIPFLAP_BEAT_WRAP);
  const flipflapStatus_t status = {
    .phase = held.phase,
    .abortReason = held.abortReason,
    .active = active,
    .handedBack = handedBack,
    .cause = cause,
    .beat = beat,
  };
  flipflapHandoffPublish(flipflapHandoffShared(), &status);
  if (!active && hoverSamples >= FLIPFLAP_HOVER_MEAN_MIN_SAMPLES) {
    atomic_store(&flipflapHandoffShared()->hoverThrust, (unsigned int)(hoverMean + 0.5f));
  }
  // Past the approach nothing in the commander may fly: a controller switched
  // to now (stabilizer.controller) would fly whatever is there. The app feeds
  // the same from its next tick; this closes the gap to it. A client's or the
  // planner's setpoint outranks or replaces it (commander.c:81).
  if (active && !handedBack && !flipflapControllerCanHandBack() && held.phase != FF_PHASE_IDLE) {
    commanderSetSetpoint(&nullSetpoint, FLIPFLAP_COMMANDER_PRIORITY);
  }
  flipflapControllerUpdateLogs();
  flipflapControllerQueuePhase(tick);
}

void controllerOutOfTreeInit(void)
{
  // Writing stabilizer.controller (0, auto, selects this controller again)
  // runs this while a maneuver may be flying: that maneuver must end with
  // motors off, not fall back to idle while the app's approach setpoint is
  // still in the commander.
  const bool wasActive = active;
  // In the air at the approach's speed (or level after it), motors off would drop it: the level
  // setpoint at the hover command instead, which needs none of the core's lost state, until the
  // app's level hold hands it back.
  const bool wasFlying = active && !handedBack && !stopLatched &&
                         ((held.phase == FF_PHASE_APPROACH) || flipflapControllerIsLevelHold());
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
  flipflapSetpointNull(&nullSetpoint);
  active = wasActive;
  stopLatched = wasActive && !wasFlying;
  lost = wasActive;
  lostLevel = wasFlying;
  startLost = startPending;
  handedBack = false;
  cause = wasFlying ? FLIPFLAP_CAUSE_REINIT_LEVEL : (wasActive ? FLIPFLAP_CAUSE_REINIT : FLIPFLAP_CAUSE_NONE);
  freeFallMs = 0;
  hoverMean = 0.0f;
  hoverSamples = 0u;
  probeLeft = 0u;
  stillMs = 0u;
  quietMs = FLIPFLAP_QUIET_MS_MAX;
  atomic_store(&flipflapHandoffShared()->probeLeftMs, 0u);
  haveTick = false;
  beat = 0;
  lastPhase = FF_PHASE_IDLE;
  flipflapControllerInitCore();
  if (wasActive) {
    held.phase = FF_PHASE_ABORT;
    held.abortReason = FF_ABORT_STOP;
    atomic_fetch_or(&flipflapHandoffShared()->notes, FLIPFLAP_NOTE_REINIT);
  }
}

/* The probe's preconditions as the estimator sees them, for the app task's check. */
static void flipflapControllerTrackHover(const state_t *state)
{
  const float roll = state->attitude.roll;
  const float pitch = state->attitude.pitch;
  const float vz = state->velocity.z;
  const float lim = FLIPFLAP_PROBE_LEVEL_DEG;
  const float still = FLIPFLAP_PROBE_STILL_MPS;
  // Written so that NaN fails every comparison, hence the test.
  const bool hovering = (roll < lim) && (roll > -lim) && (pitch < lim) && (pitch > -lim) && (vz < still) &&
                        (vz > -still);
  if (hovering && !active && probeLeft == 0u && supervisorIsFlying()) {
    stillMs = (stillMs < UINT16_MAX) ? stillMs + 1u : stillMs;
  } else {
    stillMs = 0u;
  }
  atomic_store(&flipflapHandoffShared()->stillMs, (unsigned int)stillMs);
  const float zMm = state->position.z * 1000.0f;
  int heightMm = INT_MIN;
  if (zMm > -FLIPFLAP_HEIGHT_MM_LIMIT && zMm < FLIPFLAP_HEIGHT_MM_LIMIT) {
    heightMm = (int)zMm;
  } else if (zMm >= FLIPFLAP_HEIGHT_MM_LIMIT) {
    heightMm = (int)FLIPFLAP_HEIGHT_MM_LIMIT;
  }
  atomic_store(&flipflapHandoffShared()->heightMm, heightMm);
}

/*
 * Thrust above idle in the command this sample gives the motors: the supervisor's own test of
 * flying (isFlyingCheck, supervisor.c:278-301), without its 2 s hysteresis. The brushed motors'
 * idle thrust is 0 (DEFAULT_IDLE_THRUST, power_distribution_quadrotor.c:43-49).
 */
static void flipflapControllerTrackThrust(const control_t *control)
{
  bool thrust = false;
  if (control->controlMode == controlModeForce) {
    for (int i = 0; i < STABILIZER_NR_OF_MOTORS; i++) {
      thrust = thrust || (control->normalizedForces[i] > 0.0f);
    }
  } else {
    thrust = control->thrust > 0.0f;
  }
  quietMs = thrust ? 0u : ((quietMs < FLIPFLAP_QUIET_MS_MAX) ? quietMs + 1u : quietMs);
  atomic_store(&flipflapHandoffShared()->quietMs, (unsigned int)quietMs);
}

/*
 * Hits outside the approach (the pre-feed, the level hold, ordinary flight): the largest horizontal
 * specific force of any 1 kHz sample, max-held for the app task, which takes it every 10 ms (a hit
 * lasts 3-20 ms: docs/detector.md). Level hover reads about 0 g on body x and y (only drag and the
 * IMU's offset from the centre of mass), so the reading itself is the detector's deceleration
 * statistic there (its running mean, about 0 g level). Written so a NaN reads as the peak's top.
 */
static void flipflapControllerTrackSideAcc(const sensorData_t *sensors)
{
  const float xMg = sensors->acc.axis[0] * 1000.0f;
  const float yMg = sensors->acc.axis[1] * 1000.0f;
  const float limit = (float)FLIPFLAP_SIDE_ACC_PEAK_MAX_MG;
  unsigned int sample = FLIPFLAP_SIDE_ACC_PEAK_MAX_MG;
  if (xMg < limit && xMg > -limit && yMg < limit && yMg > -limit) {
    const float xAbs = (xMg < 0.0f) ? -xMg : xMg;
    const float yAbs = (yMg < 0.0f) ? -yMg : yMg;
    sample = (unsigned int)((xAbs > yAbs) ? xAbs : yAbs);  // truncated toward 0: at most 1 mg low
  }
  unsigned int peak = atomic_load(&flipflapHandoffShared()->sideAccPeakMg);
  // The app only ever lowers it to 0: a compare-exchange loop keeps the larger of the two.
  while (sample > peak && !atomic_compare_exchange_weak(&flipflapHandoffShared()->sideAccPeakMg, &peak, sample)) {
  }
}

bool controllerOutOfTreeTest(void)
{
  return controllerPidTest();
}

/* Free fall: every sample of flip or flap under FLIPFLAP_FREE_FALL_G for FLIPFLAP_FREE_FALL_MS. */
static bool flipflapControllerFreeFall(const sensorData_t *sensors)
{
  const bool inFlight = active && ((held.phase == FF_PHASE_FLIP) || (held.phase == FF_PHASE_FLAP));
  const float ax = sensors->acc.axis[0];
  const float ay = sensors->acc.axis[1];
  const float az = sensors->acc.axis[2];
  const float limit = FLIPFLAP_FREE_FALL_G * FLIPFLAP_FREE_FALL_G;
  if (inFlight && (ax * ax + ay * ay + az * az < limit)) {
    freeFallMs++;
  } else {
    freeFallMs = 0;
  }
  return freeFallMs >= FLIPFLAP_FREE_FALL_MS;
}

void controllerOutOfTree(control_t *control, const setpoint_t *setpoint,
                         const sensorData_t *sensors, const state_t *state,
                         const stabilizerStep_t stabilizerStep)
{
  // ---- 1 kHz: every stabilizer sample, before the 100 Hz tick ----
  const bool supervisorRefuses = !supervisorCanFly();
  // In the approach (and its level hold) the app feeds the setpoint flown, so
  // a null one is a refusal (the supervisor's override, a stop packet); past
  // it the app feeds the null setpoint on purpose (harmless to any other
  // controller) and only the supervisor refuses.
  const bool nullRefuses = flipflapSetpointIsNull(setpoint) && (!active || flipflapControllerCanHandBack());
  const bool refused = supervisorRefuses || nullRefuses;
  // The app feeds at the planner's priority, below a client's: a client's
  // setpoint raises the active priority and stays (commander.c:81).
  const bool clientSetpoint = commanderGetActivePriority() > FLIPFLAP_COMMANDER_PRIORITY;
  // The app disables the planner for the maneuver; any high-level command
  // (land, go_to, spiral, start_trajectory, stop) moves it out of DISABLED.
  const bool highLevel = crtpCommanderHighLevelGetPlannerState() != TRAJECTORY_STATE_DISABLED;
  if (active && !handedBack && !stopLatched) {
    if ((clientSetpoint || highLevel) && flipflapControllerCanHandBack() && !supervisorRefuses) {
      // Hand over at once, in this very sample: the commander's setpoint is
      // the client's or the planner's, flown like any other; the core is
      // stopped at its next tick.
      handedBack = true;
      cause = clientSetpoint ? FLIPFLAP_CAUSE_CLIENT : FLIPFLAP_CAUSE_HIGHLEVEL;
    } else if (supervisorRefuses) {
      flipflapControllerLatchStop(FLIPFLAP_CAUSE_SUPERVISOR);
    } else if (clientSetpoint) {
      flipflapControllerLatchStop(FLIPFLAP_CAUSE_CLIENT);
    } else if (highLevel) {
      flipflapControllerLatchStop(FLIPFLAP_CAUSE_HIGHLEVEL);
    } else if (nullRefuses) {
      flipflapControllerLatchStop(FLIPFLAP_CAUSE_SETPOINT);
    }
  }
  if (flipflapControllerFreeFall(sensors) && !stopLatched) {
    flipflapControllerLatchStop(FLIPFLAP_CAUSE_FREE_FALL);
  }
  flipflapControllerTrackHover(state);
  if (!active || flipflapControllerIsLevelHold()) {
    flipflapControllerTrackSideAcc(sensors);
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

  if (!active || handedBack) {
    // No maneuver, or handed back: fly the commander's setpoint as the stock
    // firmware would.
    controllerPid(control, setpoint, sensors, state, stabilizerStep);
    if (probeLeft > 0u) {
      // The probe: motors off for its samples while the PID keeps flying the commander's setpoint
      // underneath, so the motors come back to the PID's own command, level and powered.
      flipflapControlOff(control);
      probeLeft--;
      atomic_store(&flipflapHandoffShared()->probeLeftMs, (unsigned int)probeLeft);
    } else if (refused) {
      flipflapControlOff(control);
    } else if (!active && supervisorIsFlying() && control->controlMode == controlModeLegacy) {
      hoverMean = (hoverSamples == 0u) ? control->thrust
                                       : hoverMean + (control->thrust - hoverMean) * FLIPFLAP_HOVER_MEAN_GAIN;
      hoverSamples = (hoverSamples < UINT32_MAX) ? hoverSamples + 1u : hoverSamples;
    }
    flipflapControllerTrackThrust(control);
    return;
  }

  float forces[STABILIZER_NR_OF_MOTORS];
  flipflapDrive_t drive = flipflapMotorsFromOutput(&held, forces);
  if (flipflapControllerIsLevelHold()) {
    // A missed wall ends level and powered, never motors off in the air.
    drive = FLIPFLAP_DRIVE_LEVEL;
  }
  if (refused || stopLatched || watchCut) {
    drive = FLIPFLAP_DRIVE_OFF;
  }
  switch (drive) {
    case FLIPFLAP_DRIVE_ATTITUDE:
      flipflapSetpointAttitude(&attitudeSetpoint, (float)held.setpointPitchQ16 * FLIPFLAP_Q16_TO_UNIT,
                               (float)held.setpointThrust);
      controllerPid(control, &attitudeSetpoint, sensors, state, stabilizerStep);
      break;
    case FLIPFLAP_DRIVE_LEVEL:
      flipflapSetpointAttitude(&attitudeSetpoint, 0.0f, (float)flipflapControllerHoverThrust());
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
  flipflapControllerTrackThrust(control);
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
/** @brief Rear-pair motor command, PWM ratio of full (raw PWM: battery compensation off) [0..1] */
LOG_ADD(LOG_FLOAT, flapThrust, &logFlapThrust)
/** @brief Impact detector signal [g] */
LOG_ADD(LOG_FLOAT, detect, &logDetect)
/** @brief PD proportional term -kp*(thetaRef - theta), the paper's N, not rotor force [N] */
LOG_ADD(LOG_FLOAT, pTerm, &logPTerm)
/** @brief PD derivative term kd*d(theta)/dt, the paper's N, not rotor force [N] */
LOG_ADD(LOG_FLOAT, dTerm, &logDTerm)
/** @brief 100 Hz tick of the detected impact, 0 if none [tick] */
LOG_ADD(LOG_UINT32, impactTick, &logImpactTick)
LOG_GROUP_STOP(flipflap)
