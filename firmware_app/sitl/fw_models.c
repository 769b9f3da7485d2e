// SPDX-License-Identifier: MIT
/*
 * Models of the firmware modules the app touches (see fw_models.h). Citations
 * are file:line in crazyflie-firmware at 2a18fc29.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "autoconf.h"
#include "FreeRTOS.h"
#include "task.h"
#include "commander.h"
#include "planner.h"
#include "crtp_commander_high_level.h"
#include "controller.h"
#include "controller_pid.h"
#include "supervisor.h"
#include "platform.h"
#include "param.h"
#include "log.h"
#include "eventtrigger.h"
#include "usec_time.h"
#include "debug.h"

#include "ff_adapter.h"
#include "fw_models.h"
#include "flipflap_app.h"

fwModel_t model;

/* ---- the firmware's own params the app reads or writes, and a client may ---- */
static uint8_t tumbleCheckEnabled = 1;  /* supervisor.c:459, SUPERVISOR_TUMBLE_CHECK_ENABLE */

PARAM_GROUP_START(supervisor)
PARAM_ADD(PARAM_UINT8, tmblChckEn, &tumbleCheckEnabled)  /* supervisor.c:755 */
PARAM_GROUP_STOP(supervisor)

PARAM_GROUP_START(stabilizer)
PARAM_ADD(PARAM_UINT8, controller, &model.controllerParam)  /* stabilizer.c:404 */
PARAM_GROUP_STOP(stabilizer)

PARAM_GROUP_START(motorPowerSet)
PARAM_ADD(PARAM_UINT8, enable, &model.motorPowerEnable)  /* motors.c:1034 */
PARAM_ADD(PARAM_UINT16, m1, &model.motorPowerSet[0])
PARAM_ADD(PARAM_UINT16, m2, &model.motorPowerSet[1])
PARAM_ADD(PARAM_UINT16, m3, &model.motorPowerSet[2])
PARAM_ADD(PARAM_UINT16, m4, &model.motorPowerSet[3])
PARAM_GROUP_STOP(motorPowerSet)

/* The decks' read-only init flags (PARAM_RONLY in the firmware; a client cannot write them there). */
PARAM_GROUP_START(deck)
PARAM_ADD(PARAM_UINT8, bcFlow, &model.deckFlow)            /* flowdeck_v1v2.c:329 */
PARAM_ADD(PARAM_UINT8, bcFlow2, &model.deckFlow2)          /* flowdeck_v1v2.c:334 */
PARAM_ADD(PARAM_UINT8, bcZRanger, &model.deckZRanger)      /* zranger.c:134 */
PARAM_ADD(PARAM_UINT8, bcZRanger2, &model.deckZRanger2)    /* zranger2.c:166 */
PARAM_ADD(PARAM_UINT8, bcLighthouse4, &model.deckLighthouse4)  /* lighthouse.c:112 */
PARAM_ADD(PARAM_UINT8, bcLoco, &model.deckLoco)            /* locodeck.c:702 */
PARAM_GROUP_STOP(deck)

/* ---- registries ---- */
#define MAX_GROUPS 12

static struct {
  const struct param_s *entries;
  size_t count;
} paramGroups[MAX_GROUPS];
static size_t paramGroupCount;

static struct {
  const struct log_s *entries;
  size_t count;
} logGroups[MAX_GROUPS];
static size_t logGroupCount;

void modelParamRegisterGroup(const struct param_s *entries, size_t count)
{
  if (paramGroupCount < MAX_GROUPS) {
    paramGroups[paramGroupCount].entries = entries;
    paramGroups[paramGroupCount].count = count;
    paramGroupCount++;
  }
}

void modelLogRegisterGroup(const struct log_s *entries, size_t count)
{
  if (logGroupCount < MAX_GROUPS) {
    logGroups[logGroupCount].entries = entries;
    logGroups[logGroupCount].count = count;
    logGroupCount++;
  }
}

/* Variable ids count the variables across groups (group markers excluded). */
static const struct param_s *paramById(uint16_t id)
{
  uint16_t n = 0;
  for (size_t g = 0; g < paramGroupCount; g++) {
    for (size_t i = 0; i < paramGroups[g].count; i++) {
      const struct param_s *p = &paramGroups[g].entries[i];
      if ((p->type & PARAM_GROUP) != 0) {
        continue;
      }
      if (n == id) {
        return p;
      }
      n++;
    }
  }
  return NULL;
}

size_t modelParamCount(void)
{
  size_t n = 0;
  for (size_t g = 0; g < paramGroupCount; g++) {
    for (size_t i = 0; i < paramGroups[g].count; i++) {
      n += (paramGroups[g].entries[i].type & PARAM_GROUP) == 0;
    }
  }
  return n;
}

const struct param_s *modelParamAt(size_t index, const char **group)
{
  size_t n = 0;
  for (size_t g = 0; g < paramGroupCount; g++) {
    for (size_t i = 0; i < paramGroups[g].count; i++) {
      const struct param_s *p = &paramGroups[g].entries[i];
      if ((p->type & PARAM_GROUP) != 0) {
        continue;
      }
      if (n == index) {
        *group = paramGroups[g].entries[0].name;
        return p;
      }
      n++;
    }
  }
  return NULL;
}

size_t modelLogCount(void)
{
  size_t n = 0;
  for (size_t g = 0; g < logGroupCount; g++) {
    for (size_t i = 0; i < logGroups[g].count; i++) {
      n += (logGroups[g].entries[i].type & LOG_GROUP) == 0;
    }
  }
  return n;
}

const struct log_s *modelLogAt(size_t index, const char **group)
{
  size_t n = 0;
  for (size_t g = 0; g < logGroupCount; g++) {
    for (size_t i = 0; i < logGroups[g].count; i++) {
      const struct log_s *l = &logGroups[g].entries[i];
      if ((l->type & LOG_GROUP) != 0) {
        continue;
      }
      if (n == index) {
        *group = logGroups[g].entries[0].name;
        return l;
      }
      n++;
    }
  }
  return NULL;
}

paramVarId_t paramGetVarId(const char *group, const char *name)
{
  paramVarId_t invalid = { .id = 0xffffu, .index = 0xffffu };
  uint16_t n = 0;
  for (size_t g = 0; g < paramGroupCount; g++) {
    const bool inGroup = strcmp(paramGroups[g].entries[0].name, group) == 0;
    for (size_t i = 0; i < paramGroups[g].count; i++) {
      const struct param_s *p = &paramGroups[g].entries[i];
      if ((p->type & PARAM_GROUP) != 0) {
        continue;
      }
      if (inGroup && strcmp(p->name, name) == 0) {
        return (paramVarId_t){ .id = n, .index = n };
      }
      n++;
    }
  }
  return invalid;
}

static const struct param_s *paramChecked(paramVarId_t varid)
{
  const struct param_s *p = PARAM_VARID_IS_VALID(varid) ? paramById(varid.id) : NULL;
  if (p == NULL) {
    /* The firmware asserts (and stops the motors) on an invalid id. */
    fprintf(stderr, "model param: invalid id %u\n", (unsigned)varid.id);
  }
  return p;
}

static double paramValue(const struct param_s *p)
{
  switch (p->type) {
    case PARAM_UINT8:
      return *(const uint8_t *)p->address;
    case PARAM_UINT16:
      return *(const uint16_t *)p->address;
    case PARAM_UINT32:
      return *(const uint32_t *)p->address;
    default:
      return *(const float *)p->address;
  }
}

static void paramStore(const struct param_s *p, double value)
{
  switch (p->type) {
    case PARAM_UINT8:
      *(uint8_t *)p->address = (uint8_t)(int)value;
      break;
    case PARAM_UINT16:
      *(uint16_t *)p->address = (uint16_t)(int)value;
      break;
    case PARAM_UINT32:
      *(uint32_t *)p->address = (uint32_t)value;
      break;
    default:
      *(float *)p->address = (float)value;
      break;
  }
  if (p->callback != NULL) {
    p->callback();
  }
}

int paramGetInt(paramVarId_t varid)
{
  const struct param_s *p = paramChecked(varid);
  return (p == NULL) ? 0 : (int)paramValue(p);
}

unsigned int paramGetUint(paramVarId_t varid)
{
  const struct param_s *p = paramChecked(varid);
  return (p == NULL) ? 0u : (unsigned int)paramValue(p);
}

float paramGetFloat(paramVarId_t varid)
{
  const struct param_s *p = paramChecked(varid);
  return (p == NULL) ? 0.0f : (float)paramValue(p);
}

void paramSetInt(paramVarId_t varid, int valuei)
{
  const struct param_s *p = paramChecked(varid);
  if (p != NULL && (p->type & PARAM_TYPE_FLOAT) == 0) {
    paramStore(p, valuei);
  }
}

void paramSetFloat(paramVarId_t varid, float valuef)
{
  const struct param_s *p = paramChecked(varid);
  if (p != NULL && (p->type & PARAM_TYPE_FLOAT) != 0) {
    paramStore(p, valuef);
  }
}

bool modelParamWrite(const char *group, const char *name, double value)
{
  const paramVarId_t id = paramGetVarId(group, name);
  const struct param_s *p = PARAM_VARID_IS_VALID(id) ? paramById(id.id) : NULL;
  if (p == NULL) {
    return false;
  }
  paramStore(p, value);
  return true;
}

double modelParamRead(const char *group, const char *name)
{
  const paramVarId_t id = paramGetVarId(group, name);
  const struct param_s *p = PARAM_VARID_IS_VALID(id) ? paramById(id.id) : NULL;
  return (p == NULL) ? (double)NAN : paramValue(p);
}

/* ---- FreeRTOS: 1 tick = 1 ms ---- */
TickType_t xTaskGetTickCount(void)
{
  return model.nowMs;
}

void vTaskDelayUntil(TickType_t *previousWakeTime, TickType_t timeIncrement)
{
  *previousWakeTime += timeIncrement;
  if (model.nowMs < *previousWakeTime) {
    model.nowMs = *previousWakeTime;
  }
}

uint64_t usecTimestamp(void)
{
  return model.nowUs;
}

/* ---- console ---- */
int modelConsolePrintf(const char *format, ...)
{
  if (model.inStabilizer) {
    model.printsInStabilizer++;
  }
  va_list args;
  va_start(args, format);
  const size_t room = sizeof(model.console) - model.consoleLen;
  int n = vsnprintf(model.console + model.consoleLen, room, format, args);
  va_end(args);
  if (n > 0) {
    model.consoleLen += ((size_t)n < room) ? (size_t)n : room - 1;
  }
  return n;
}

bool modelConsoleHas(const char *text)
{
  return strstr(model.console, text) != NULL;
}

void modelConsoleClear(void)
{
  model.console[0] = '\0';
  model.consoleLen = 0;
}

/* ---- platform (platform_cf2.c:36-55, platform_cf21bl.c:39) ---- */
const char *platformConfigGetDeviceType(void)
{
  return model.deviceType;
}

SensorImplementation_t platformConfigGetSensorImplementation(void)
{
  return model.bmi088 ? SensorImplementation_bmi088_bmp3xx : SensorImplementation_mpu9250_lps25h;
}

static void modelPreempt(void);
static bool commanderAccept(setpoint_t *setpoint, int priority);

/* ---- high-level commander and planner ---- */
static void modelPlannerStop(void)
{
  model.planner = MODEL_PLANNER_IDLE;  /* plan_stop, planner.c:74-77 */
}

int crtpCommanderHighLevelStop(void)
{
  model.plannerStopCalls++;
  modelPlannerStop();  /* stop(), crtp_commander_high_level.c:630-639: no isBlocked check */
  return 0;
}

int crtpCommanderHighLevelDisable(void)
{
  modelPreempt();
  model.plannerDisableCalls++;
  model.planner = MODEL_PLANNER_DISABLED;  /* plan_disable, planner.c:101-104 */
  return 0;
}

enum trajectory_state crtpCommanderHighLevelGetPlannerState(void)
{
  return (enum trajectory_state)model.planner;  /* crtp_commander_high_level.c:1071-1073 */
}

/* plan_land (planner.c:169-182): refused while landing; from any other state, disabled included. */
static int modelPlannerLand(float duration_s)
{
  if (model.plannerBlocked) {
    return 16;  /* EBUSY, crtp_commander_high_level.c:603-605 */
  }
  if (model.planner == MODEL_PLANNER_LANDING) {
    return 1;
  }
  model.planner = MODEL_PLANNER_LANDING;
  model.plannerLandEndUs = model.nowUs + (uint64_t)(duration_s * 1e6f);
  model.plannerLandCalls++;
  return 0;
}

int crtpCommanderHighLevelLandWithVelocity(const float height_m, const float velocity_m_s, bool relative)
{
  /* land_with_velocity, crtp_commander_high_level.c:601-628: defaultLandingVelocity 0.5 m/s (:113) */
  const float target_m = relative ? model.plannerHoverZ - height_m : height_m;
  const float velocity = (velocity_m_s > 0.0f) ? velocity_m_s : 0.5f;
  return modelPlannerLand(fabsf(target_m - model.plannerHoverZ) / velocity);
}

int modelHighLevel(modelHighLevel_t command)
{
  switch (command) {
    case MODEL_HL_TAKEOFF:
      /* plan_takeoff needs IDLE (planner.c:154-162) */
      if (model.plannerBlocked) {
        return 16;
      }
      if (model.planner != MODEL_PLANNER_IDLE) {
        return 1;
      }
      model.planner = MODEL_PLANNER_FLYING;
      return 0;
    case MODEL_HL_LAND:
      return modelPlannerLand(model.plannerHoverZ / 0.5f);
    case MODEL_HL_STOP:
      return crtpCommanderHighLevelStop();
    case MODEL_HL_GO_TO:
      /* plan_go_to from any state, disabled included (planner.c:184-212) */
      if (model.plannerBlocked) {
        return 16;
      }
      model.planner = MODEL_PLANNER_FLYING;
      return 0;
    default:
      return 8;  /* ENOEXEC */
  }
}

/* crtpCommanderBlock (crtp_commander_high_level.c:929-949). */
static void modelPlannerBlock(bool doBlock)
{
  if (doBlock && !model.plannerBlocked && model.planner != MODEL_PLANNER_DISABLED &&
      model.planner != MODEL_PLANNER_IDLE) {
    modelPlannerStop();
  }
  model.plannerBlocked = doBlock;
}

/* crtpCommanderHighLevelGetSetpoint (crtp_commander_high_level.c:345-412) without its rate gate. */
static bool modelPlannerSetpointAt(setpoint_t *sp)
{
  if (model.planner == MODEL_PLANNER_LANDING && model.nowUs >= model.plannerLandEndUs) {
    model.planner = MODEL_PLANNER_IDLE;  /* plan_current_goal, planner.c:114-117 */
  }
  if (model.planner == MODEL_PLANNER_DISABLED) {
    return false;
  }
  memset(sp, 0, sizeof(*sp));
  if (model.planner == MODEL_PLANNER_IDLE) {
    return true;  /* the null setpoint: stopped wants motors off */
  }
  sp->mode.x = modeAbs;
  sp->mode.y = modeAbs;
  sp->mode.z = modeAbs;
  sp->mode.yaw = modeAbs;
  sp->position.z = model.plannerHoverZ;
  return true;
}

/* ... at RATE_HL_COMMANDER, 100 Hz (stabilizer_types.h:374). */
static bool modelPlannerSetpoint(setpoint_t *sp)
{
  return RATE_DO_EXECUTE(RATE_100_HZ, model.step) && modelPlannerSetpointAt(sp);
}

/* ---- commander (commander.c:74-129) ---- */
static bool setpointIsZero(const setpoint_t *sp)
{
  return sp->mode.z == modeDisable && !(sp->thrust > 0.0f);
}

static bool commanderAccept(setpoint_t *setpoint, int priority)
{
  if (priority < model.priority) {
    return false;
  }
  setpoint->timestamp = model.nowMs;
  model.setpoint = *setpoint;
  model.priority = priority;
  model.lastPriority = priority;
  if (priority > COMMANDER_PRIORITY_HIGHLEVEL) {
    modelPlannerStop();  /* commander.c:86-89: crtpCommanderHighLevelStop */
  }
  return true;
}

void commanderSetSetpoint(setpoint_t *setpoint, int priority)
{
  if (!commanderAccept(setpoint, priority)) {
    model.refusedFeeds++;
    return;
  }
  if (!model.inStabilizer && model.feeds < MODEL_MAX_FEEDS) {
    model.feedMs[model.feeds] = model.nowMs;
    model.feedNull[model.feeds] = setpointIsZero(setpoint);
    model.feeds++;
  }
}

void commanderRelaxPriority(void)
{
  modelPreempt();
  model.relaxCalls++;
  model.priority = COMMANDER_PRIORITY_LOWEST;
}

int commanderGetActivePriority(void)
{
  return model.priority;
}

uint32_t commanderGetInactivityTime(void)
{
  return model.nowMs - model.lastUpdate;
}

/* ---- supervisor (supervisor.c, supervisor_state_machine.c) ---- */
#define CB_ARMED (1u << 0)
#define CB_IS_FLYING (1u << 1)
#define CB_IS_TUMBLED (1u << 2)
#define CB_WDT_WARNING (1u << 3)
#define CB_WDT_TIMEOUT (1u << 4)
#define CB_CRASHED (1u << 6)
#define CB_PREFLIGHT_TIMEOUT (1u << 7)
#define CB_LANDING_TIMEOUT (1u << 8)

bool supervisorCanFly(void)
{
  /* supervisor.c:132-140 */
  return model.supState == MODEL_SUP_READY_TO_FLY || model.supState == MODEL_SUP_FLYING ||
         model.supState == MODEL_SUP_LEVEL_OUT || model.supState == MODEL_SUP_LANDED;
}

bool supervisorIsFlying(void)
{
  return model.supIsFlying;  /* supervisor.c:142-144, set in updateLogData :542 */
}

static bool modelMotorsAllowed(void)
{
  /* supervisor.c:644-651 */
  return model.supState == MODEL_SUP_ARMING || supervisorCanFly();
}

/* isFlyingCheck, supervisor.c:278-301: a motor above idle (0 on brushed, power_distribution_quadrotor.c:63-67). */
static bool modelIsFlyingCheck(uint32_t tick)
{
  for (int i = 0; i < 4; i++) {
    if (model.motors[i] > 0u) {
      model.supLatestThrustTick = tick;
      break;
    }
  }
  return model.supLatestThrustTick != 0u && (tick - model.supLatestThrustTick) < 2000u;
}

/* isTumbledCheck, supervisor.c:311-359 (crash-g detection off: CONFIG_SUPERVISOR_CRASH_DETECTION_G default 0). */
static bool modelIsTumbledCheck(const sensorData_t *data, uint32_t tick)
{
  const bool freeFalling = fabsf(data->acc.z) < 0.1f && fabsf(data->acc.y) < 0.1f && fabsf(data->acc.x) < 0.1f;
  if (freeFalling) {
    model.supInitialTumbleTick = 0;
  }
  if (data->acc.z < 0.5f) {  /* SUPERVISOR_TUMBLE_CHECK_ACCEPTED_TILT_ACCZ, platform_defaults.h:157 */
    if (model.supInitialTumbleTick == 0u) {
      model.supInitialTumbleTick = tick;
    }
    const uint32_t ticks = tick - model.supInitialTumbleTick;
    if (data->acc.z < -0.2f && ticks > 100u) {  /* platform_defaults.h:166,171 */
      return true;
    }
    if (ticks > 1000u) {  /* platform_defaults.h:162 */
      return true;
    }
  } else {
    model.supInitialTumbleTick = 0;
  }
  return false;
}

static uint32_t modelConditions(const sensorData_t *sensors, const setpoint_t *setpoint, uint32_t tick)
{
  /* updateAndPopulateConditions, supervisor.c:461-538 */
  uint32_t c = 0;
  if (model.supArmed) {
    c |= CB_ARMED;
  }
  if (modelIsFlyingCheck(tick)) {
    c |= CB_IS_FLYING;
  }
  if (modelIsTumbledCheck(sensors, tick) && tumbleCheckEnabled) {
    c |= CB_IS_TUMBLED;
  }
  const uint32_t age = tick - setpoint->timestamp;
  if (age > 500u) {
    c |= CB_WDT_WARNING;  /* COMMANDER_WDT_TIMEOUT_STABILIZE, supervisor.c:58 */
  }
  if (age > 2000u) {
    c |= CB_WDT_TIMEOUT;  /* COMMANDER_WDT_TIMEOUT_SHUTDOWN, supervisor.c:59 */
  }
  if (model.supCrashed) {
    c |= CB_CRASHED;
  }
  if (model.supState == MODEL_SUP_READY_TO_FLY && tick - model.supLatestArmingTick > 30000u) {
    c |= CB_PREFLIGHT_TIMEOUT;  /* supervisor.c:174-181, PREFLIGHT_TIMEOUT_MS 30000 */
  }
  if (model.supLatestLandingTick != 0u && tick - model.supLatestLandingTick > 3000u) {
    c |= CB_LANDING_TIMEOUT;  /* supervisor.c:183-190, LANDING_TIMEOUT_MS 3000 */
  }
  return c;  /* RPM at arming: valid without DSHOT (supervisor.c:528) */
}

/* The transition lists of supervisor_state_machine.c:73-356, first match wins (:414-429). */
static modelSupervisor_t modelTransition(modelSupervisor_t s, uint32_t c)
{
  const bool armed = (c & CB_ARMED) != 0u;
  const bool tumbled = (c & CB_IS_TUMBLED) != 0u;
  switch (s) {
    case MODEL_SUP_NOT_INITIALIZED:
      return MODEL_SUP_PREFL_NOT_PASSED;
    case MODEL_SUP_PREFL_NOT_PASSED:
      return tumbled ? s : MODEL_SUP_PREFL_PASSED;
    case MODEL_SUP_PREFL_PASSED:
      if (tumbled) {
        return MODEL_SUP_PREFL_NOT_PASSED;
      }
      return armed ? MODEL_SUP_ARMING : s;
    case MODEL_SUP_ARMING:
      if (tumbled || !armed) {
        return MODEL_SUP_PREFL_NOT_PASSED;
      }
      return MODEL_SUP_READY_TO_FLY;
    case MODEL_SUP_READY_TO_FLY:
      if (tumbled || (c & CB_PREFLIGHT_TIMEOUT) != 0u || !armed) {
        return MODEL_SUP_PREFL_NOT_PASSED;
      }
      return ((c & CB_IS_FLYING) != 0u) ? MODEL_SUP_FLYING : s;
    case MODEL_SUP_FLYING:
      if ((c & CB_WDT_TIMEOUT) != 0u) {
        return MODEL_SUP_EXCEPT_FREE_FALL;
      }
      if (tumbled) {
        return MODEL_SUP_CRASHED;
      }
      if (!armed) {
        return MODEL_SUP_RESET;
      }
      if ((c & CB_WDT_WARNING) != 0u) {
        return MODEL_SUP_LEVEL_OUT;
      }
      return ((c & CB_IS_FLYING) == 0u) ? MODEL_SUP_LANDED : s;
    case MODEL_SUP_LANDED:
      if ((c & CB_LANDING_TIMEOUT) != 0u || !armed) {
        return MODEL_SUP_RESET;
      }
      return ((c & CB_IS_FLYING) != 0u) ? MODEL_SUP_FLYING : s;
    case MODEL_SUP_RESET:
      return MODEL_SUP_PREFL_NOT_PASSED;
    case MODEL_SUP_LEVEL_OUT:
      if ((c & (CB_WDT_TIMEOUT | CB_IS_TUMBLED)) != 0u) {
        return MODEL_SUP_EXCEPT_FREE_FALL;
      }
      return ((c & (CB_WDT_WARNING | CB_WDT_TIMEOUT)) == 0u) ? MODEL_SUP_FLYING : s;
    case MODEL_SUP_EXCEPT_FREE_FALL:
      return MODEL_SUP_LOCKED;
    case MODEL_SUP_CRASHED:
      return ((c & (CB_CRASHED | CB_IS_TUMBLED)) == 0u) ? MODEL_SUP_PREFL_NOT_PASSED : s;
    default:
      return s;
  }
}

/* postTransitionActions, supervisor.c:372-457 (auto-arming: CONFIG_MOTORS_REQUIRE_ARMING unset). */
static void modelPostTransition(modelSupervisor_t s, uint32_t tick)
{
  if (s == MODEL_SUP_READY_TO_FLY) {
    model.supLatestArmingTick = tick;
  }
  if (s == MODEL_SUP_LANDED) {
    model.supLatestLandingTick = tick;
  }
  if (s == MODEL_SUP_CRASHED) {
    model.supCrashed = true;
  }
  if (s != MODEL_SUP_ARMING && s != MODEL_SUP_READY_TO_FLY && !supervisorCanFly()) {
    model.supArmed = false;
  }
  if (s == MODEL_SUP_PREFL_PASSED) {
    model.supArmed = true;
  }
}

/* supervisorUpdate at RATE_SUPERVISOR 25 Hz (supervisor.c:588-610). */
static void modelSupervisorUpdate(const sensorData_t *sensors, const setpoint_t *setpoint)
{
  if (!RATE_DO_EXECUTE(RATE_25_HZ, model.step)) {
    return;
  }
  const uint32_t tick = model.nowMs;
  const uint32_t c = modelConditions(sensors, setpoint, tick);
  const modelSupervisor_t next = modelTransition(model.supState, c);
  if (next != model.supState) {
    model.supState = next;
    model.supTransitions++;
    modelPostTransition(next, tick);
  }
  model.supIsFlying = model.supState == MODEL_SUP_FLYING || model.supState == MODEL_SUP_LEVEL_OUT;
}

/* supervisorOverrideSetpoint, supervisor.c:612-642. */
static void modelSupervisorOverride(setpoint_t *sp)
{
  switch (model.supState) {
    case MODEL_SUP_ARMING:
    case MODEL_SUP_READY_TO_FLY:
    case MODEL_SUP_LANDED:
    case MODEL_SUP_FLYING:
      break;
    case MODEL_SUP_LEVEL_OUT:
      sp->mode.x = modeDisable;
      sp->mode.y = modeDisable;
      sp->mode.roll = modeAbs;
      sp->mode.pitch = modeAbs;
      sp->mode.yaw = modeVelocity;
      sp->attitude.roll = 0.0f;
      sp->attitude.pitch = 0.0f;
      sp->attitudeRate.yaw = 0.0f;
      break;
    default:
      memset(sp, 0, sizeof(*sp));  /* the null setpoint, timestamp 0 included */
      break;
  }
}

void modelSupervisorSet(modelSupervisor_t state)
{
  model.supState = state;
  model.supArmed = state == MODEL_SUP_ARMING || state == MODEL_SUP_READY_TO_FLY || state == MODEL_SUP_FLYING ||
                   state == MODEL_SUP_LEVEL_OUT || state == MODEL_SUP_LANDED;
  model.supIsFlying = state == MODEL_SUP_FLYING || state == MODEL_SUP_LEVEL_OUT;
  model.supLatestThrustTick = model.supIsFlying ? (model.nowMs > 0u ? model.nowMs : 1u) : 0u;
  model.supLatestArmingTick = model.nowMs;
  model.supLatestLandingTick = (state == MODEL_SUP_LANDED) ? (model.nowMs > 0u ? model.nowMs : 1u) : 0u;
}

/* ---- controllers ---- */
/* The stock PID's thrust (controller_pid.c:74-150): the setpoint's own in attitude modes; the
 * position controller's hover in position modes; roll, pitch and yaw commands are not modelled (0). */
static void modelPidOutput(control_t *control, const setpoint_t *setpoint)
{
  control->controlMode = controlModeLegacy;
  control->roll = 0;
  control->pitch = 0;
  control->yaw = 0;
  control->thrust = (setpoint->mode.z == modeDisable) ? setpoint->thrust : model.hoverThrust;
  if (control->thrust < 0.0f) {
    control->thrust = 0.0f;
  }
}

void controllerPidInit(void)
{
  memset(&model.pidMode, 0, sizeof(model.pidMode));
}

bool controllerPidTest(void)
{
  return true;
}

void controllerPid(control_t *control, const setpoint_t *setpoint,
                   const sensorData_t *sensors, const state_t *state,
                   const stabilizerStep_t stabilizerStep)
{
  (void)sensors;
  (void)state;
  (void)stabilizerStep;
  model.pidCalls++;
  model.pidSetpoint = *setpoint;
  /* setpointModeChanged -> controllerPidReinitialize: the integrators zeroed (controller_pid.c:66-83) */
  if (memcmp(&setpoint->mode, &model.pidMode, sizeof(model.pidMode)) != 0) {
    model.pidResets++;
    model.pidResetMs = model.nowMs;
    model.pidMode = setpoint->mode;
  }
  modelPidOutput(control, setpoint);
}

ControllerType controllerGetType(void)
{
  return (ControllerType)model.controllerType;  /* controller.c:71-73 */
}

/* controllerInit (controller.c:39-69): auto selects the out-of-tree one (CONFIG_CONTROLLER_OOT). */
static void modelControllerInit(int type)
{
  if (type < 0 || type >= (int)ControllerType_COUNT) {
    return;
  }
  model.controllerType = (type == (int)ControllerTypeAutoSelect) ? (int)ControllerTypeOot : type;
  model.controllerInits++;
  if (model.controllerType == (int)ControllerTypeOot) {
    controllerOutOfTreeInit();
  } else {
    controllerPidInit();
  }
}

/* The controllers other than this app's and the PID fly the setpoint as the PID model does. */
static void modelController(control_t *control, const setpoint_t *sp, const sensorData_t *sensors)
{
  if (model.controllerType == (int)ControllerTypeOot) {
    controllerOutOfTree(control, sp, sensors, &model.state, model.step);
  } else if (model.controllerType == (int)ControllerTypePID) {
    controllerPid(control, sp, sensors, &model.state, model.step);
  } else {
    modelPidOutput(control, sp);
  }
}

/* ---- event trigger ---- */
void eventTrigger(const eventtrigger *event)
{
  if (model.inStabilizer) {
    model.eventsInStabilizer++;  /* usddeck.c: eventTrigger takes logBufferMutex, portMAX_DELAY */
  }
  model.eventName = event->name;
  if (strcmp(event->name, "flipflapProbe") == 0) {
    model.probeEvents++;
    return;
  }
  if (model.events < MODEL_MAX_EVENTS && event->payloadSize == 5) {
    const uint8_t *payload = (const uint8_t *)event->payload;
    uint32_t tick;
    memcpy(&tick, payload + 1, sizeof(tick));
    model.eventPhase[model.events] = payload[0];
    model.eventTick[model.events] = tick;
  }
  model.events++;
}

/* ---- power distribution and motors ---- */
static uint16_t modelCap(float value)
{
  if (!(value > 0.0f)) {
    return 0u;
  }
  return (value >= 65535.0f) ? 65535u : (uint16_t)value;
}

/* powerDistribution (power_distribution_quadrotor.c:84-140) with roll/pitch/yaw 0, the cap
 * (:176-190), battery compensation off (motors.c: the command unchanged), then motorsSetRatio's
 * motorPowerSet override (motors.c:702-716), which the supervisor's stop does not bypass. */
static void modelMotorsOut(const control_t *control, bool allowed)
{
  for (int i = 0; i < 4; i++) {
    uint16_t ratio = 0u;
    if (allowed) {
      if (control->controlMode == controlModeForce) {
        float f = control->normalizedForces[i];
        f = (f < 0.0f) ? 0.0f : ((f > 1.0f) ? 1.0f : f);
        ratio = modelCap(f * 65535.0f);
      } else if (control->controlMode == controlModeLegacy) {
        ratio = modelCap(control->thrust);
      }
    }
    if (model.motorPowerEnable == 1u) {
      ratio = model.motorPowerSet[i];
    } else if (model.motorPowerEnable == 2u) {
      ratio = model.motorPowerSet[0];
    }
    model.motors[i] = ratio;
  }
}

void modelMotorForces(float forces[STABILIZER_NR_OF_MOTORS])
{
  for (int i = 0; i < STABILIZER_NR_OF_MOTORS; i++) {
    forces[i] = (float)model.motors[i] / 65535.0f;
  }
}

bool modelMotorsOff(void)
{
  return model.motors[0] == 0u && model.motors[1] == 0u && model.motors[2] == 0u && model.motors[3] == 0u;
}

/* ---- the world ---- */
void modelReset(void)
{
  memset(&model, 0, sizeof(model));
  model.step = 1; /* stabilizer.c:306 */
  model.stepUs = 1000u;
  model.priority = COMMANDER_PRIORITY_DISABLE;  /* commander.c:65 */
  model.sensors.acc.z = 1.0f;
  model.dither = true;
  model.deviceType = "CF20";
  model.plannerHoverZ = 0.5f;
  /* The paper's 42 g vehicle hovers at its weight, 0.412 N, through Foerster's raw-PWM map. */
  model.hoverThrust = (float)ffAdapterThrustCommandFromN(0.412f);
  model.clientThrust = model.hoverThrust;
  model.controllerType = (int)ControllerTypeOot;
  model.controllerParam = (uint8_t)ControllerTypeOot;  /* stabilizer.c:182,187 */
  tumbleCheckEnabled = 1;
  /* Flying under the planner after a takeoff: the commander holds its hover. */
  model.planner = MODEL_PLANNER_FLYING;
  modelSupervisorSet(MODEL_SUP_FLYING);
  setpoint_t hover;
  (void)modelPlannerSetpointAt(&hover);
  (void)commanderAccept(&hover, COMMANDER_PRIORITY_HIGHLEVEL);
}

static void modelStabilizerStep(void);

void modelRunMs(uint32_t ms)
{
  for (uint32_t n = 0; n < ms; n++) {
    const uint32_t beforeMs = model.nowMs;
    model.nowUs += model.stepUs;
    model.nowMs = (uint32_t)(model.nowUs / 1000u);
    model.step++;

    if (model.clientStreaming && RATE_DO_EXECUTE(RATE_100_HZ, model.step)) {
      /* a cflib send_setpoint stream: attitude modes, priority CRTP (crtp_commander.c) */
      setpoint_t sp;
      memset(&sp, 0, sizeof(sp));
      sp.mode.roll = modeAbs;
      sp.mode.pitch = modeAbs;
      sp.mode.yaw = modeVelocity;
      sp.thrust = model.clientThrust;
      (void)commanderAccept(&sp, COMMANDER_PRIORITY_CRTP);
    }

    modelStabilizerStep();

    if (model.nowMs / FLIPFLAP_APP_PERIOD_MS != beforeMs / FLIPFLAP_APP_PERIOD_MS) {
      flipflapAppStep(model.nowMs);
    }
  }
}

/* One stabilizer step (stabilizer.c:317-367). */
static void modelStabilizerStep(void)
{
  model.inStabilizer = true;
  sensorData_t sensors = model.sensors;
  if (model.dither) {
    /* a hair of noise, alternating per 100 Hz tick, so the core's stuck-sensor check sees a live IMU */
    const float hair = ((model.step / 10u) & 1u) ? 1e-3f : -1e-3f;
    for (int i = 0; i < 3; i++) {
      sensors.acc.axis[i] += hair;
      sensors.gyro.axis[i] += hair;
    }
  }

  /* updateStateEstimatorAndControllerTypes (stabilizer.c:229-238) */
  if (controllerGetType() != (ControllerType)model.controllerParam) {
    modelControllerInit(model.controllerParam);
    model.controllerParam = (uint8_t)controllerGetType();
  }

  const bool canFly = supervisorCanFly();
  modelPlannerBlock(!canFly);
  setpoint_t planned;
  if (canFly && modelPlannerSetpoint(&planned)) {
    if (commanderAccept(&planned, COMMANDER_PRIORITY_HIGHLEVEL)) {
      model.plannerWrites++;
    }
  }
  setpoint_t setpoint = model.setpoint;  /* commanderGetSetpoint, commander.c:100-109 */
  model.lastUpdate = setpoint.timestamp;
  if (!canFly) {
    memset(&setpoint, 0, sizeof(setpoint));  /* stabilizer.c:340-343 */
  }
  modelSupervisorUpdate(&sensors, &setpoint);
  modelSupervisorOverride(&setpoint);

  /* Garbage in the output: the controller must set every field it uses, the mode included. */
  memset(&model.control, 0xa5, sizeof(model.control));
  if (model.controllerSilent) {
    model.control.controlMode = controlModeForce;
    memset(model.control.normalizedForces, 0, sizeof(model.control.normalizedForces));
  } else {
    modelController(&model.control, &setpoint, &sensors);
  }
  if (model.control.controlMode != controlModeLegacy && model.control.controlMode != controlModeForce) {
    model.badModeCalls++;
  }
  modelMotorsOut(&model.control, modelMotorsAllowed());
  if (model.runMotorHook != NULL) {
    model.runMotorHook();
  }
  model.inStabilizer = false;
}

/* The stabilizer task outranks the app's: its 100 Hz step can run in the
 * middle of any app call. Moves the step counter on to the next tick. */
static void modelPreempt(void)
{
  if (!model.preemptApp || model.inStabilizer) {
    return;
  }
  model.step += 10u - (model.step % 10u);
  modelStabilizerStep();
}
