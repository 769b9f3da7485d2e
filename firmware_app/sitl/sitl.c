// SPDX-License-Identifier: MIT
/*
 * The flipflap app in the loop (sitl.h) over the firmware models.
 */
#include <string.h>

#include "autoconf.h"

#include "commander.h"
#include "controller.h"
#include "ff_adapter.h"
#include "flipflap_app.h"
#include "flipflap_controller.h"
#include "fw_models.h"
#include "sitl.h"

void sitlInit(const sitlVehicle_t *vehicle)
{
  modelReset();
  model.bmi088 = vehicle->sensor == FF_SENSOR_BMI088;
  model.deviceType = (vehicle->platform == SITL_PLATFORM_CF21BL) ? "C21B" : (model.bmi088 ? "CF21" : "CF20");
  if (vehicle->supervisor == SITL_SUPERVISOR_LANDED) {
    model.planner = MODEL_PLANNER_IDLE;
    modelSupervisorSet(MODEL_SUP_LANDED);
  } else if (vehicle->supervisor == SITL_SUPERVISOR_READY) {
    model.planner = MODEL_PLANNER_IDLE;
    modelSupervisorSet(MODEL_SUP_READY_TO_FLY);
  }
  if (vehicle->supervisor != SITL_SUPERVISOR_FLYING) {
    memset(&model.setpoint, 0, sizeof(model.setpoint));  // on the floor: the commander's boot null setpoint
    model.priority = COMMANDER_PRIORITY_DISABLE;
  }
  model.deckFlow2 = vehicle->deck == SITL_DECK_FLOW2;
  model.deckZRanger2 = vehicle->deck == SITL_DECK_ZRANGER2;
  model.deckLighthouse4 = vehicle->deck == SITL_DECK_LIGHTHOUSE4;
  model.deckLoco = vehicle->deck == SITL_DECK_LOCO;
  model.clientStreaming = vehicle->clientStreaming;
  model.motorPowerEnable = vehicle->motorPowerSet ? 1u : 0u;
  controllerOutOfTreeInit();
  flipflapAppInit();
  // stabilizer.c:182,187: the controller chosen at boot; another one is a write of stabilizer.controller.
  if (vehicle->controller != (uint8_t)ControllerTypeOot) {
    model.controllerParam = vehicle->controller;
  }
}

int sitlParamWrite(const char *group, const char *name, double value)
{
  return modelParamWrite(group, name, value) ? 0 : -1;
}

int sitlParamRead(const char *group, const char *name, double *value)
{
  const double v = modelParamRead(group, name);
  if (v != v) {
    return -1;
  }
  *value = v;
  return 0;
}

void sitlSetImu(const float acc_g[3], const float gyro_dps[3])
{
  for (int i = 0; i < 3; i++) {
    model.sensors.acc.axis[i] = acc_g[i];
    model.sensors.gyro.axis[i] = gyro_dps[i];
  }
}

void sitlSetAttitude(float roll_deg, float pitch_deg)
{
  model.state.attitude.roll = roll_deg;
  model.state.attitude.pitch = pitch_deg;
}

void sitlSetHeight(float z_m, float vz_mps)
{
  model.state.position.z = z_m;
  model.state.velocity.z = vz_mps;
}

int sitlProbeEvents(void)
{
  return model.probeEvents;
}

int sitlHighLevel(int command)
{
  return modelHighLevel((modelHighLevel_t)command);
}

void sitlClientStreaming(bool on)
{
  if (model.clientStreaming && !on) {
    commanderRelaxPriority();  // cflib's notify_setpoint_stop (crtp_commander.c:97-103)
  }
  model.clientStreaming = on;
}

void sitlStep(void)
{
  modelRunMs(1);
}

uint32_t sitlTimeMs(void)
{
  return model.nowMs;
}

void sitlMotors(uint16_t motors[4])
{
  memcpy(motors, model.motors, sizeof(model.motors));
}

uint8_t sitlPhase(void)
{
  return flipflapControllerOutput()->phase;
}

uint8_t sitlAbortReason(void)
{
  return flipflapControllerOutput()->abortReason;
}

uint8_t sitlAppState(void)
{
  return (uint8_t)flipflapAppState();
}

uint8_t sitlEndReason(void)
{
  return (uint8_t)flipflapAppLastEnd();
}

uint8_t sitlRefusal(void)
{
  return (uint8_t)flipflapAppLastRefusal();
}

const char *sitlEndName(int reason)
{
  return flipflapAppEndName(reason);
}

const char *sitlRefusalName(int reason)
{
  return flipflapAppRefusalName(reason);
}

const char *sitlConsole(void)
{
  return model.console;
}

int sitlPidResets(void)
{
  return model.pidResets;
}

uint32_t sitlPidResetMs(void)
{
  return model.pidResetMs;
}
