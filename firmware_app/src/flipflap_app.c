// SPDX-License-Identifier: MIT
/**
 * flipflap app: appMain() and the maneuver's start checks, feed, timeouts and end.
 */
#include <stdbool.h>
#include <stdint.h>
#include <string.h>

#include "autoconf.h"  // CONFIG_CONTROLLER_OOT: controller.h declares ControllerTypeOot only under it
#include "app.h"
#include "FreeRTOS.h"
#include "task.h"
#include "commander.h"
#include "controller.h"
/*
 * crtp_commander_high_level.h pulls in the firmware's math3d.h, whose fcloseulps() calls fabsf on an
 * int. The firmware builds without -Wextra; this app adds it (src/Kbuild), which turns on
 * -Wabsolute-value, and the firmware's -Werror would stop the build on a header we don't own.
 * planner.h declares the planner states crtp_commander_high_level.h returns (planner.h:47).
 */
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wabsolute-value"
#include "planner.h"
#include "crtp_commander_high_level.h"
#pragma GCC diagnostic pop
#include "supervisor.h"
#include "platform.h"
#include "param.h"
#include "log.h"
#include "eventtrigger.h"

#define DEBUG_MODULE "FLIPFLAP"
#include "debug.h"

#include "flipflap_app.h"
#include "flipflap_controller.h"
#include "flipflap_handoff.h"
#include "flipflap_motors.h"
#include "flipflap_params.h"

#ifdef CONFIG_PLATFORM_CF21BL
#error "flipflap: the Crazyflie 2.1 Brushless arms with an idle thrust (capMinThrust), so its motors off still spin: the maneuver's motor cuts do not hold there"
#endif

/* Decoded by the host tools: one record per phase change, stamped in us by the uSD deck. */
EVENTTRIGGER(flipflapPhase, uint8, phase, uint32, tick)
/* One record per motor-cut probe: its length [ms] and its first sample's usecTimestamp() [us, low 32 bits]. */
EVENTTRIGGER(flipflapProbe, uint8, ms, uint32, cutUs)

/* The Crazyflie 2.1 Brushless's device type (platform_cf21bl.c:39). */
#define FLIPFLAP_APP_BRUSHLESS_TYPE "C21B"

static struct {
  flipflapAppState_t state;
  flipflapEnd_t lastEnd;
  flipflapRefused_t lastRefusal;
  uint32_t startMs;     // ms, START posted
  uint32_t stateMs;     // ms, the pre-feed, level hold or end hold started
  uint32_t timeoutMs;   // ms, maneuver length allowed
  uint32_t beatMs;      // ms, controller status last seen advancing
  uint16_t beat;
  bool startTaken;      // the controller copied the START
  uint16_t takenBeat;   // status beat read when the START was seen taken
  bool stopWanted;      // post a STOP as soon as the slot is free
  bool resetWanted;     // post a RESET as soon as the slot is free
  bool tumbleSaved;
  bool tumbleOff;       // the app turned supervisor.tmblChckEn off at the impact
  int tumbleValue;      // supervisor.tmblChckEn before the maneuver
  bool plannerFlew;     // the high-level planner flew the vehicle when go came
  bool bench;           // the maneuver runs in bench mode
  bool levelDone;       // the level hold's time is over (the hand-back was asked for)
  setpoint_t setpoint;  // the app's setpoint, fed every tick while a maneuver runs
} app;

static paramVarId_t tumbleId;
static paramVarId_t motorPowerId;

/*
 * The decks whose measurement makes stateEstimate.z a height: the flow deck's and the z-ranger's
 * range finder (flowdeck_v1v2.c:329,334, zranger.c:134, zranger2.c:166) and the lighthouse and loco
 * positioning systems (lighthouse.c:112, locodeck.c:702), each a read-only deck.* param that is 1
 * once the deck is initialised. Without one, stateEstimate.z is the barometer's altitude above sea
 * level (position_estimator_altitude.c:94-113), hundreds of metres whatever the height.
 */
static const char *const heightDecks[] = { "bcFlow", "bcFlow2", "bcZRanger", "bcZRanger2", "bcLighthouse4", "bcLoco" };
#define FLIPFLAP_HEIGHT_DECKS (sizeof(heightDecks) / sizeof(heightDecks[0]))
static paramVarId_t heightDeckIds[FLIPFLAP_HEIGHT_DECKS];
static unsigned int probeCutsSeen;  // the controller's probe cuts already reported
static uint8_t probeMsPosted;       // ms, the length of the latest probe posted

// Log mirrors (names.APP_LOGS).
static uint8_t logRefused;
static uint8_t logEnd;
static uint8_t logState;
static uint16_t logHoverThrust;

static const char *const endNames[FLIPFLAP_END_COUNT] = {
  "none", "perched", "abort", "stop", "timeout", "controller", "client", "highlevel", "missed_wall",
  "free_fall", "supervisor",
};

static const char *const refusalNames[FLIPFLAP_REFUSED_COUNT] = {
  "none", "params", "platform", "controller", "not_flying", "client_streaming", "motor_power_set",
  "previous", "firmware", "probe_ms", "no_height", "too_low", "not_hover",
};

static const char *const refusalTexts[FLIPFLAP_REFUSED_COUNT] = {
  "",
  "no valid params",
  "a Crazyflie 2.1 Brushless: its motors idle when off",
  "stabilizer.controller is not the flipflap (out-of-tree) controller",
  "not flying: the supervisor says so, or no thrust above idle for 100 ms (take off first, or flipflap.bench=1 with propellers off)",
  "a client is streaming setpoints (stop it, or send notify_setpoint_stop)",
  "motorPowerSet.enable overrides the motors",
  "the previous maneuver has not been handed back yet",
  "a firmware param the app needs was not found",
  "flipflap.probeMs is outside 5..40 ms",
  "no deck measures the height (flow, z-ranger, lighthouse or loco deck needed)",
  "stateEstimate.z is below the probe's 0.5 m",
  "not level and still (|roll|, |pitch| < 5 deg, |vz| < 0.2 m/s) for 1 s",
};

const char *flipflapAppEndName(int reason)
{
  return (reason >= 0 && reason < FLIPFLAP_END_COUNT) ? endNames[reason] : "";
}

const char *flipflapAppRefusalName(int reason)
{
  return (reason >= 0 && reason < FLIPFLAP_REFUSED_COUNT) ? refusalNames[reason] : "";
}

static bool flipflapAppIsTerminal(uint8_t phase)
{
  return (phase == FF_PHASE_PERCHED) || (phase == FF_PHASE_ABORT);
}

static void flipflapAppFeed(void)
{
  commanderSetSetpoint(&app.setpoint, FLIPFLAP_COMMANDER_PRIORITY);
}

static bool flipflapAppClientAbove(void)
{
  return commanderGetActivePriority() > FLIPFLAP_COMMANDER_PRIORITY;
}

static bool flipflapAppPlannerActive(void)
{
  return crtpCommanderHighLevelGetPlannerState() != TRAJECTORY_STATE_DISABLED;
}

/*
 * Ending: the controller holds the motors off whatever the setpoint says, so
 * the app may take the commander back from a client (a lone stop packet would
 * otherwise age past the supervisor's 2 s watchdog while it still counts the
 * vehicle as flying) and feed the null setpoint through the end hold.
 */
static void flipflapAppFeedEnding(void)
{
  if (flipflapAppClientAbove()) {
    commanderRelaxPriority();
  }
  flipflapAppFeed();
}

static void flipflapAppRestoreTumble(void)
{
  if (app.tumbleSaved) {
    paramSetInt(tumbleId, app.tumbleValue);
    app.tumbleSaved = false;
    app.tumbleOff = false;
  }
}

static void flipflapAppRefuse(flipflapRefused_t why)
{
  app.lastRefusal = why;
  logRefused = (uint8_t)why;
  DEBUG_PRINT("start refused: %s\n", refusalTexts[why]);
  flipflapParamsGoReset();
}

static void flipflapAppRefuseProbe(flipflapRefused_t why)
{
  app.lastRefusal = why;
  logRefused = (uint8_t)why;
  DEBUG_PRINT("probe refused: %s\n", refusalTexts[why]);
}

static bool flipflapAppIsBrushless(void)
{
  const char *type = platformConfigGetDeviceType();
  return (type != NULL) && (strcmp(type, FLIPFLAP_APP_BRUSHLESS_TYPE) == 0);
}

/* A motor-cut probe posted or cutting: no maneuver may start over it. */
static bool flipflapAppProbeBusy(void)
{
  return flipflapHandoffPending(flipflapHandoffShared()) == FLIPFLAP_REQUEST_PROBE ||
         atomic_load(&flipflapHandoffShared()->probeLeftMs) != 0u;
}

/* benchAllowed: a go in bench mode may start on the ground; a probe never does. */
static flipflapRefused_t flipflapAppCheckStart(const flipflapStatus_t *status, bool benchAllowed)
{
  if (flipflapParamsConfig() == NULL || flipflapParamsValid() == NULL) {
    return FLIPFLAP_REFUSED_PARAMS;
  }
  if (flipflapAppIsBrushless()) {
    return FLIPFLAP_REFUSED_PLATFORM;
  }
  if (controllerGetType() != ControllerTypeOot) {
    return FLIPFLAP_REFUSED_CONTROLLER;
  }
  // supervisorCanFly() is true on the floor too (ReadyToFly, Landed: supervisor.c:132-140).
  const bool thrustRecent = atomic_load(&flipflapHandoffShared()->quietMs) < FLIPFLAP_APP_THRUST_RECENT_MS;
  const bool flying = supervisorIsFlying() && thrustRecent;
  if (!supervisorCanFly() || (!flying && !(benchAllowed && flipflapParamsBench() != 0u))) {
    return FLIPFLAP_REFUSED_NOT_FLYING;
  }
  if (flipflapAppClientAbove() && commanderGetInactivityTime() < FLIPFLAP_APP_CLIENT_RECENT_MS) {
    return FLIPFLAP_REFUSED_CLIENT;
  }
  if (!PARAM_VARID_IS_VALID(tumbleId) || !PARAM_VARID_IS_VALID(motorPowerId)) {
    return FLIPFLAP_REFUSED_FIRMWARE;
  }
  // motorPowerSet overrides every motor command, the supervisor's stop included (motors.c:709-716).
  if (paramGetUint(motorPowerId) != 0u) {
    return FLIPFLAP_REFUSED_MOTOR_POWER;
  }
  if (flipflapHandoffIsPending(flipflapHandoffShared()) || status->active || flipflapAppProbeBusy()) {
    return FLIPFLAP_REFUSED_PREVIOUS;
  }
  return FLIPFLAP_REFUSED_NONE;
}

static bool flipflapAppHasHeight(void)
{
  for (size_t i = 0; i < FLIPFLAP_HEIGHT_DECKS; i++) {
    if (PARAM_VARID_IS_VALID(heightDeckIds[i]) && paramGetUint(heightDeckIds[i]) != 0u) {
      return true;
    }
  }
  return false;
}

/*
 * The motor-cut probe (docs/vehicles.md): refused under go's own start conditions (bench mode
 * excepted: it never runs on the ground) and unless the height is measured, at least 0.5 m, and the
 * vehicle has hovered level and still for 1 s; then every motor off for probeMs samples, cut by the
 * controller. One probe per enable: the param clears itself whatever the outcome.
 */
static void flipflapAppProbe(const flipflapStatus_t *status)
{
  flipflapParamsProbeReset();
  const flipflapHandoff_t *shared = flipflapHandoffShared();
  const uint8_t ms = flipflapParamsProbeMs();
  flipflapRefused_t why = flipflapAppCheckStart(status, false);
  if (why == FLIPFLAP_REFUSED_NONE && (ms < FLIPFLAP_PROBE_MS_MIN || ms > FLIPFLAP_PROBE_MS_MAX)) {
    why = FLIPFLAP_REFUSED_PROBE_MS;
  }
  if (why == FLIPFLAP_REFUSED_NONE && !flipflapAppHasHeight()) {
    why = FLIPFLAP_REFUSED_NO_HEIGHT;
  }
  if (why == FLIPFLAP_REFUSED_NONE && atomic_load(&shared->heightMm) < FLIPFLAP_PROBE_MIN_HEIGHT_MM) {
    why = FLIPFLAP_REFUSED_TOO_LOW;
  }
  if (why == FLIPFLAP_REFUSED_NONE && atomic_load(&shared->stillMs) < FLIPFLAP_PROBE_STILL_MS) {
    why = FLIPFLAP_REFUSED_NOT_HOVER;
  }
  if (why != FLIPFLAP_REFUSED_NONE) {
    flipflapAppRefuseProbe(why);
    return;
  }
  if (!flipflapHandoffPostProbe(flipflapHandoffShared(), ms)) {
    flipflapAppRefuseProbe(FLIPFLAP_REFUSED_PREVIOUS);
    return;
  }
  probeMsPosted = ms;
  app.lastRefusal = FLIPFLAP_REFUSED_NONE;
  logRefused = 0;
  DEBUG_PRINT("motor-cut probe: every motor off for %u ms\n", (unsigned int)ms);
}

/* The controller's probe cuts become uSD events here, off the stabilizer task. */
static void flipflapAppFireProbeEvents(void)
{
  const unsigned int cuts = atomic_load(&flipflapHandoffShared()->probeCuts);
  if (cuts == probeCutsSeen) {
    return;
  }
  probeCutsSeen = cuts;
  eventTrigger_flipflapProbe_payload.ms = probeMsPosted;
  eventTrigger_flipflapProbe_payload.cutUs = atomic_load(&flipflapHandoffShared()->probeCutUs);
  eventTrigger(&eventTrigger_flipflapProbe);
}

static void flipflapAppSetLevel(void)
{
  flipflapSetpointAttitude(&app.setpoint, 0.0f, (float)flipflapControllerHoverThrust());
}

static void flipflapAppBegin(const flipflapStatus_t *status, uint32_t nowMs)
{
  const flipflapRefused_t why = flipflapAppCheckStart(status, true);
  if (why != FLIPFLAP_REFUSED_NONE) {
    flipflapAppRefuse(why);
    return;
  }
  app.lastRefusal = FLIPFLAP_REFUSED_NONE;
  logRefused = 0;
  app.bench = flipflapParamsBench() != 0u;
  app.plannerFlew = crtpCommanderHighLevelGetPlannerState() == TRAJECTORY_STATE_FLYING;
  // The high-level planner writes at the app's priority at 100 Hz just before
  // the controller runs (stabilizer.c:335-337): a null setpoint when stopped,
  // which would stop the maneuver, or its hover, which would fly the vehicle
  // back there. Disabled, it writes nothing until the hand-back. No priority
  // of the app's own avoids it: the only one between the planner's and the
  // client's is none (commander.h: 1 and 2).
  (void)crtpCommanderHighLevelDisable();
  // From here on any client setpoint outranks the app's feed, including one
  // from a client that flew the vehicle until now.
  commanderRelaxPriority();
  flipflapAppSetLevel();
  flipflapAppFeed();
  (void)atomic_exchange(&flipflapHandoffShared()->sideAccPeakMg, 0u);  // the pre-feed's own hits only
  app.state = FLIPFLAP_APP_PREFEED;
  app.stateMs = nowMs;
  app.stopWanted = false;
  if (app.bench) {
    DEBUG_PRINT("BENCH MODE: propellers must be off\n");
  }
  DEBUG_PRINT("maneuver starting: level for %u ms\n", (unsigned int)FLIPFLAP_APP_PREFEED_MS);
}

static void flipflapAppStart(uint32_t nowMs)
{
  const ffConfig_t *config = flipflapParamsConfig();
  const ffParams_t *params = flipflapParamsValid();
  // Saved here, turned off only at the impact (flipflapAppTumbleOffOnTheWall): in the approach a
  // vehicle that tumbles (a propeller strike, a gust) is the supervisor's to stop.
  app.tumbleValue = paramGetInt(tumbleId);
  app.tumbleSaved = true;
  app.tumbleOff = false;

  flipflapSetpointAttitude(&app.setpoint, -params->approachPitch_deg, (float)config->approachThrust);
  const float total_s = params->approachDuration_s + params->flipTimeout_s + params->flapTimeout_s;
  app.timeoutMs = (uint32_t)(total_s * 1000.0f) + FLIPFLAP_APP_TIMEOUT_MARGIN_MS;
  app.startMs = nowMs;
  app.beatMs = nowMs;
  app.startTaken = false;
  app.state = FLIPFLAP_APP_RUNNING;
  flipflapAppFeed();
  // Posted last: the stabilizer task can run between any two of these lines,
  // and a START taken before the approach setpoint is in the commander would
  // fly the pre-feed's level setpoint for one tick.
  (void)flipflapHandoffPost(flipflapHandoffShared(), FLIPFLAP_REQUEST_START, config);
}

static void flipflapAppSetEnd(flipflapEnd_t reason)
{
  app.lastEnd = reason;
  logEnd = (uint8_t)reason;
  DEBUG_PRINT("maneuver ended: %s\n", endNames[reason]);
}

/* Motors off: the null setpoint until the supervisor has seen the motors stop. */
static void flipflapAppEnd(flipflapEnd_t reason, uint32_t nowMs)
{
  app.state = FLIPFLAP_APP_ENDING;
  app.stateMs = nowMs;
  // Perched and abort are the core's own ends; anything else must stop it.
  app.stopWanted = (reason != FLIPFLAP_END_PERCHED) && (reason != FLIPFLAP_END_ABORT);
  flipflapSetpointNull(&app.setpoint);
  flipflapAppFeedEnding();
  flipflapParamsGoReset();
  flipflapAppSetEnd(reason);
  if (reason == FLIPFLAP_END_HIGHLEVEL) {
    // Past the approach the vehicle is on the wall or falling: a land or go_to
    // flown from here would spin the motors up on it. The planner is stopped
    // (motors off, as it boots) and the command dropped.
    (void)crtpCommanderHighLevelStop();
    DEBUG_PRINT("the high-level command is dropped: the vehicle was past the approach\n");
  }
}

/* The commander's setpoint (a client's, the planner's) flies on: no null hold. */
static void flipflapAppHandBack(flipflapEnd_t reason)
{
  flipflapAppRestoreTumble();
  app.resetWanted = true;
  app.stopWanted = false;
  app.state = FLIPFLAP_APP_IDLE;
  flipflapParamsGoReset();
  if (reason != FLIPFLAP_END_NONE) {
    flipflapAppSetEnd(reason);
  }
}

static void flipflapAppFinish(void)
{
  flipflapAppRestoreTumble();
  app.resetWanted = true;
  app.stopWanted = false;
  // The planner back to stopped, as it boots: it requests motors off (the
  // vehicle is perched or down) and accepts a new takeoff, which a disabled
  // planner refuses.
  (void)crtpCommanderHighLevelStop();
  commanderRelaxPriority();
  app.state = FLIPFLAP_APP_IDLE;
}

static void flipflapAppPostPending(void)
{
  if (app.stopWanted && flipflapHandoffPost(flipflapHandoffShared(), FLIPFLAP_REQUEST_STOP, NULL)) {
    app.stopWanted = false;
  }
  if (app.resetWanted && flipflapHandoffPost(flipflapHandoffShared(), FLIPFLAP_REQUEST_RESET, NULL)) {
    app.resetWanted = false;
  }
}

static bool flipflapAppOtherController(void);
static void flipflapAppEnterLevel(flipflapEnd_t reason, uint32_t nowMs);

/*
 * A hit outside the approach, seen by the controller on any 1 kHz sample since the app's last tick
 * (flipflapControllerTrackSideAcc): above flipflap.impactAcc, the approach detector's own threshold.
 */
static bool flipflapAppHitSeen(void)
{
  const unsigned int peakMg = atomic_exchange(&flipflapHandoffShared()->sideAccPeakMg, 0u);
  const ffParams_t *params = flipflapParamsValid();
  return params != NULL && (float)peakMg > params->impactAcc_g * 1000.0f;
}

static void flipflapAppPrefeed(uint8_t go, uint32_t nowMs)
{
  if (flipflapAppOtherController()) {
    flipflapAppEnterLevel(FLIPFLAP_END_CONTROLLER, nowMs);
  } else if (flipflapAppHitSeen()) {
    // Something hit the vehicle while it hovers: no dash after it. Still a hover: nothing to cut.
    DEBUG_PRINT("a hit in the pre-feed: start cancelled\n");
    flipflapAppEnterLevel(FLIPFLAP_END_ABORT, nowMs);
  } else if (flipflapAppClientAbove()) {
    flipflapAppHandBack(FLIPFLAP_END_CLIENT);
  } else if (flipflapAppPlannerActive()) {
    flipflapAppHandBack(FLIPFLAP_END_HIGHLEVEL);
  } else if (!supervisorCanFly()) {
    flipflapAppEnd(FLIPFLAP_END_SUPERVISOR, nowMs);
  } else if (go == 0u) {
    // Still a plain hover, nothing to cut: go = 0 (Ctrl-C in flipflap fly) cancels it into the level
    // hold, which lands it with the planner or hands it back, as after a missed wall.
    flipflapAppEnterLevel(FLIPFLAP_END_STOP, nowMs);
  } else if (nowMs - app.stateMs >= FLIPFLAP_APP_PREFEED_MS) {
    flipflapAppStart(nowMs);
  } else {
    flipflapAppFeed();
  }
}

static flipflapEnd_t flipflapAppEndOfCause(uint8_t cause)
{
  switch (cause) {
    case FLIPFLAP_CAUSE_CLIENT:
      return FLIPFLAP_END_CLIENT;
    case FLIPFLAP_CAUSE_HIGHLEVEL:
      return FLIPFLAP_END_HIGHLEVEL;
    case FLIPFLAP_CAUSE_FREE_FALL:
      return FLIPFLAP_END_FREE_FALL;
    case FLIPFLAP_CAUSE_SUPERVISOR:
      return FLIPFLAP_END_SUPERVISOR;
    case FLIPFLAP_CAUSE_REINIT:
      return FLIPFLAP_END_CONTROLLER;
    case FLIPFLAP_CAUSE_SETPOINT:
      return FLIPFLAP_END_ABORT;
    default:
      return FLIPFLAP_END_NONE;
  }
}

/*
 * On the wall the vehicle pitches past 90 deg on purpose, which the supervisor's tumble check
 * takes for a crash: upside down (acc.z < -0.2 g) for 100 ms, or tilted past 60 deg (acc.z < 0.5 g)
 * for 1 s (supervisor.c:311-359, platform_defaults.h:157-171). The check is turned off at the
 * first app tick that sees the impact, at most 20 ms after it (the core's 10 ms tick, then the
 * app's): the flip reaches upside down after that, and the check needs 100 ms of it more.
 */
static void flipflapAppTumbleOffOnTheWall(const flipflapStatus_t *status)
{
  const bool onTheWall = (status->phase == FF_PHASE_IMPACT) || (status->phase == FF_PHASE_FLIP) ||
                         (status->phase == FF_PHASE_FLAP) || (status->phase == FF_PHASE_PERCHED);
  if (onTheWall && app.tumbleSaved && !app.tumbleOff) {
    paramSetInt(tumbleId, 0);
    app.tumbleOff = true;
  }
}

/* The level hold at hover thrust: a missed wall, or another controller selected before the impact. */
static void flipflapAppEnterLevel(flipflapEnd_t reason, uint32_t nowMs)
{
  app.state = FLIPFLAP_APP_LEVEL;
  app.stateMs = nowMs;
  app.levelDone = false;
  // The approach's own readings (its impact, the hit that cancelled a pre-feed) are not the hold's.
  (void)atomic_exchange(&flipflapHandoffShared()->sideAccPeakMg, 0u);
  flipflapAppRestoreTumble();
  flipflapAppSetLevel();
  flipflapAppFeed();
  flipflapParamsGoReset();
  flipflapAppSetEnd(reason);
}

/*
 * stabilizer.controller switched to another controller before the impact: that controller flies
 * whatever the commander holds (stabilizer.c:273-276, 335-345), the approach's -30 deg at approach
 * thrust, and this controller no longer runs, so its START is never taken or its status stops. A
 * null setpoint there would be motors off at speed; the level setpoint at the hover command is
 * what any controller flies harmlessly, so the level hold takes over.
 */
static bool flipflapAppOtherController(void)
{
  return controllerGetType() != ControllerTypeOot;
}

static void flipflapAppRun(const flipflapStatus_t *status, uint8_t go, uint32_t nowMs)
{
  if (flipflapAppOtherController() &&
      (!app.startTaken || !status->active || status->phase == FF_PHASE_APPROACH || status->phase == FF_PHASE_IDLE)) {
    flipflapAppEnterLevel(FLIPFLAP_END_CONTROLLER, nowMs);
    return;
  }
  if (!app.startTaken) {
    if (!flipflapHandoffIsPending(flipflapHandoffShared())) {
      app.startTaken = true;
      app.takenBeat = status->beat;
    } else if (nowMs - app.startMs > FLIPFLAP_APP_ACK_TIMEOUT_MS) {
      flipflapAppEnd(FLIPFLAP_END_CONTROLLER, nowMs);
      return;
    }
  }
  const bool started = app.startTaken && status->active;
  if (started) {
    flipflapAppTumbleOffOnTheWall(status);
  }
  const flipflapEnd_t caused = started ? flipflapAppEndOfCause(status->cause) : FLIPFLAP_END_NONE;

  if (started && status->handedBack) {
    flipflapAppHandBack(caused);
  } else if (started && status->phase == FF_PHASE_ABORT && status->abortReason == FF_ABORT_APPROACH_TIMEOUT) {
    // The controller flies it level at hover thrust since that tick.
    flipflapAppEnterLevel(FLIPFLAP_END_MISSED, nowMs);
  } else if (app.startTaken && status->cause == FLIPFLAP_CAUSE_REINIT_LEVEL) {
    // Re-initialised in the approach (stabilizer.controller written 0): flown level at hover thrust.
    flipflapAppEnterLevel(FLIPFLAP_END_CONTROLLER, nowMs);
  } else if (caused != FLIPFLAP_END_NONE) {
    flipflapAppEnd(caused, nowMs);
  } else if (flipflapAppClientAbove()) {
    if (!started || status->phase == FF_PHASE_APPROACH) {
      // The controller hands the approach to the client in the sample it sees
      // the setpoint (its status may not say so yet): no null feed here.
      flipflapAppHandBack(FLIPFLAP_END_CLIENT);
    } else {
      flipflapAppEnd(FLIPFLAP_END_CLIENT, nowMs);
    }
  } else if (app.startTaken && status->beat != app.takenBeat && !status->active) {
    // A tick after the START was taken says no maneuver runs: the START was
    // wiped (a controller re-init). The status read with the take may predate it.
    flipflapAppEnd(FLIPFLAP_END_CONTROLLER, nowMs);
  } else if (!supervisorCanFly()) {
    flipflapAppEnd(FLIPFLAP_END_SUPERVISOR, nowMs);
  } else if (started && flipflapAppIsTerminal(status->phase)) {
    flipflapAppEnd(status->phase == FF_PHASE_PERCHED ? FLIPFLAP_END_PERCHED : FLIPFLAP_END_ABORT, nowMs);
  } else if (nowMs - app.beatMs > FLIPFLAP_APP_BEAT_TIMEOUT_MS) {
    flipflapAppEnd(FLIPFLAP_END_CONTROLLER, nowMs);
  } else if (go == 0u) {
    flipflapAppEnd(FLIPFLAP_END_STOP, nowMs);
  } else if (nowMs - app.startMs > app.timeoutMs) {
    flipflapAppEnd(FLIPFLAP_END_TIMEOUT, nowMs);
  } else {
    if (started && status->phase != FF_PHASE_APPROACH && status->phase != FF_PHASE_IDLE) {
      // Past the approach: nothing any controller would fly (the controller
      // itself wrote it at that tick).
      flipflapSetpointNull(&app.setpoint);
    }
    flipflapAppFeed();
  }
}

static void flipflapAppLevel(const flipflapStatus_t *status, uint32_t nowMs)
{
  if (status->handedBack) {
    flipflapAppHandBack(FLIPFLAP_END_NONE);
    DEBUG_PRINT("level hold over: handed back to the %s\n",
                (status->cause == FLIPFLAP_CAUSE_CLIENT) ? "client" : "high-level planner");
    return;
  }
  if (!supervisorCanFly()) {
    app.state = FLIPFLAP_APP_ENDING;
    app.stateMs = nowMs;
    flipflapSetpointNull(&app.setpoint);
    flipflapAppFeedEnding();
    return;
  }
  if (flipflapAppHitSeen() && app.lastEnd == FLIPFLAP_END_MISSED) {
    // After a missed wall (a hold begun in the pre-feed is a plain hover, as the firmware flies one):
    // hover thrust pressed on whatever it hit (a missed wall's wall, met late) is the propellers on
    // it: motors off, as a hit in the approach is, at the approach detector's threshold. Not
    // measured on real level holds: a false cut here is a fall from hover (docs/safety.md).
    DEBUG_PRINT("a hit in the level hold: motors off\n");
    flipflapAppEnd(FLIPFLAP_END_ABORT, nowMs);
    return;
  }
  flipflapAppFeed();
  if (!app.levelDone && nowMs - app.stateMs >= FLIPFLAP_APP_LEVEL_HOLD_MS) {
    app.levelDone = true;
    // Held level for the hold once; the planner lands it, else the client takes it.
    if (app.plannerFlew) {
      // A land re-activates a disabled planner from the position it tracked
      // (crtp_commander_high_level.c:359-362, 601-628); velocity 0: its default.
      (void)crtpCommanderHighLevelLandWithVelocity(0.0f, 0.0f, false);
      DEBUG_PRINT("level hold over: landing with the high-level planner\n");
      if (flipflapAppOtherController() || !status->active) {
        // No maneuver in this controller (it no longer runs, or the hold began in the pre-feed)
        // sees the planner take over and hands back: the app does, so the planner's setpoints fly.
        flipflapAppHandBack(FLIPFLAP_END_NONE);
      }
    } else {
      // No planner to land it, and no height to descend by (without a deck stateEstimate.z is the
      // barometer's): hovering on open-loop in altitude drifts up or down without bound. The feed
      // stops and the level setpoint ages as a lost client's would: the supervisor holds it level
      // from 0.5 s and stops the motors at 2 s (supervisor.c:58-59, 481-487,
      // supervisor_state_machine.c:286-295), unless a client sends setpoints before then.
      DEBUG_PRINT("level hold over: feed stopped, motors off in 2 s unless a client sends setpoints\n");
      flipflapAppHandBack(FLIPFLAP_END_NONE);
    }
  }
}

static void flipflapAppHoldEnd(uint32_t nowMs)
{
  flipflapAppFeedEnding();
  if (nowMs - app.stateMs >= FLIPFLAP_APP_END_HOLD_MS) {
    flipflapAppFinish();
  }
}

/* The controller's queued phase changes become uSD events here, off the stabilizer task. */
static void flipflapAppFirePhaseEvents(void)
{
  uint8_t phase;
  uint32_t tick;
  while (flipflapHandoffPopPhase(flipflapHandoffShared(), &phase, &tick)) {
    eventTrigger_flipflapPhase_payload.phase = phase;
    eventTrigger_flipflapPhase_payload.tick = tick;
    eventTrigger(&eventTrigger_flipflapPhase);
  }
}

static void flipflapAppPrintNotes(void)
{
  const unsigned int notes = atomic_exchange(&flipflapHandoffShared()->notes, 0u);
  if ((notes & FLIPFLAP_NOTE_REINIT) != 0u) {
    DEBUG_PRINT("controller re-initialised during a maneuver: motors off\n");
  }
  if ((notes & FLIPFLAP_NOTE_DEFAULTS_REFUSED) != 0u) {
    DEBUG_PRINT("the core refused its default config\n");
  }
  if (flipflapParamsTakeBenchChanged()) {
    DEBUG_PRINT("%s\n", (flipflapParamsBench() != 0u) ? "BENCH MODE on: go accepted on the ground, propellers must be off"
                                                      : "bench mode off");
  }
}

void flipflapAppInit(void)
{
  flipflapParamsInit();
  flipflapParamsLookUp();
  tumbleId = paramGetVarId("supervisor", "tmblChckEn");
  motorPowerId = paramGetVarId("motorPowerSet", "enable");
  for (size_t i = 0; i < FLIPFLAP_HEIGHT_DECKS; i++) {
    heightDeckIds[i] = paramGetVarId("deck", heightDecks[i]);
  }
  probeCutsSeen = atomic_load(&flipflapHandoffShared()->probeCuts);
  memset(&app, 0, sizeof(app));
  app.state = FLIPFLAP_APP_IDLE;
  app.lastEnd = FLIPFLAP_END_NONE;
  app.lastRefusal = FLIPFLAP_REFUSED_NONE;
  logRefused = 0;
  logEnd = 0;
  flipflapSetpointNull(&app.setpoint);
}

void flipflapAppStep(uint32_t nowMs)
{
  if (flipflapParamsTakeDirty()) {
    (void)flipflapParamsCheck();
  }
  flipflapAppFirePhaseEvents();
  flipflapAppFireProbeEvents();
  flipflapAppPrintNotes();

  flipflapStatus_t status;
  flipflapHandoffStatus(flipflapHandoffShared(), &status);
  if (status.beat != app.beat) {
    app.beat = status.beat;
    app.beatMs = nowMs;
  }

  const uint8_t go = flipflapParamsGo();
  if (flipflapParamsProbeEnable() != 0u && (app.state != FLIPFLAP_APP_IDLE || go != 0u)) {
    // Never queued for later: a probe asked for during a maneuver would cut the motors whenever it ends.
    flipflapParamsProbeReset();
    flipflapAppRefuseProbe(FLIPFLAP_REFUSED_PREVIOUS);
  }
  if (go != 0u && app.state != FLIPFLAP_APP_IDLE && app.state != FLIPFLAP_APP_RUNNING &&
      app.state != FLIPFLAP_APP_PREFEED) {
    flipflapAppRefuse(FLIPFLAP_REFUSED_PREVIOUS);
  }
  switch (app.state) {
    case FLIPFLAP_APP_IDLE:
      flipflapAppPostPending();
      if (go != 0u && (app.resetWanted || flipflapHandoffIsPending(flipflapHandoffShared()))) {
        break;  // the previous maneuver's own RESET is on its way: go waits a tick for it
      }
      if (go != 0u) {
        flipflapAppBegin(&status, nowMs);
      } else if (flipflapParamsProbeEnable() != 0u) {
        flipflapAppProbe(&status);
      }
      break;
    case FLIPFLAP_APP_PREFEED:
      flipflapAppPrefeed(go, nowMs);
      break;
    case FLIPFLAP_APP_RUNNING:
      flipflapAppRun(&status, go, nowMs);
      break;
    case FLIPFLAP_APP_LEVEL:
      flipflapAppLevel(&status, nowMs);
      break;
    default:
      flipflapAppPostPending();
      flipflapAppHoldEnd(nowMs);
      break;
  }
  logState = (uint8_t)app.state;
  logHoverThrust = flipflapControllerHoverThrust();
}

flipflapAppState_t flipflapAppState(void)
{
  return app.state;
}

flipflapEnd_t flipflapAppLastEnd(void)
{
  return app.lastEnd;
}

flipflapRefused_t flipflapAppLastRefusal(void)
{
  return app.lastRefusal;
}

void appMain(void)
{
  flipflapAppInit();
  DEBUG_PRINT("ready: set flipflap.go to 1 to start\n");

  TickType_t lastWakeTime = xTaskGetTickCount();
  while (1) {
    vTaskDelayUntil(&lastWakeTime, M2T(FLIPFLAP_APP_PERIOD_MS));
    flipflapAppStep(T2M(xTaskGetTickCount()));
  }
}

/**
 * The app task's view of the maneuver, at 100 Hz (host_tools/names.py APP_LOGS).
 */
LOG_GROUP_START(flipflapApp)
/** @brief Why the latest go was refused, index into names.APP_REFUSALS (0 none) [index] */
LOG_ADD(LOG_UINT8, refused, &logRefused)
/** @brief Why the latest maneuver ended, index into names.APP_END_REASONS (0 none) [index] */
LOG_ADD(LOG_UINT8, end, &logEnd)
/** @brief App state: 0 idle, 1 running, 2 ending, 3 pre-feed, 4 level hold [index] */
LOG_ADD(LOG_UINT8, state, &logState)
/** @brief Hover thrust command the level hold flies, measured before go [0..65535] */
LOG_ADD(LOG_UINT16, hoverThrust, &logHoverThrust)
LOG_GROUP_STOP(flipflapApp)
