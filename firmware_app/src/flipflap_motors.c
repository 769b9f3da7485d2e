// SPDX-License-Identifier: MIT
/**
 * flipflap motors: phase-to-motor mapping and setpoint builders.
 */
#include <string.h>

#include "ff_adapter.h"
#include "flipflap_motors.h"

uint8_t flipflapMotorsAllowedMask(uint8_t phase)
{
  switch (phase) {
    case FF_PHASE_FLAP:
      return FLIPFLAP_MOTOR_MASK_REAR;
    default:
      // Impact, flip, perched and abort are motors-off phases; idle and
      // approach never drive single motors.
      return FLIPFLAP_MOTOR_MASK_NONE;
  }
}

flipflapDrive_t flipflapMotorsFromOutput(const ffOutput_t *out, float forces[STABILIZER_NR_OF_MOTORS])
{
  for (int i = 0; i < STABILIZER_NR_OF_MOTORS; i++) {
    forces[i] = 0.0f;
  }

  if (out->mode == FF_MODE_ATTITUDE) {
    return (out->phase == FF_PHASE_APPROACH) ? FLIPFLAP_DRIVE_ATTITUDE : FLIPFLAP_DRIVE_OFF;
  }
  if (out->mode != FF_MODE_MOTORS) {
    return FLIPFLAP_DRIVE_OFF;
  }

  const uint8_t mask = flipflapMotorsAllowedMask(out->phase);
  bool any = false;
  for (int i = 0; i < STABILIZER_NR_OF_MOTORS; i++) {
    if ((mask & (1u << i)) != 0u) {
      forces[i] = ffAdapterRatioToUnit(out->motorRatio[i]);
      any = any || (forces[i] > 0.0f);
    }
  }
  return any ? FLIPFLAP_DRIVE_FORCE : FLIPFLAP_DRIVE_OFF;
}

bool flipflapSetpointIsNull(const setpoint_t *setpoint)
{
  return (setpoint->mode.z == modeDisable) && !(setpoint->thrust > 0.0f);
}

void flipflapSetpointAttitude(setpoint_t *setpoint, float pitch_deg, float thrust)
{
  memset(setpoint, 0, sizeof(*setpoint));
  setpoint->mode.x = modeDisable;
  setpoint->mode.y = modeDisable;
  setpoint->mode.z = modeDisable;
  setpoint->mode.roll = modeAbs;
  setpoint->mode.pitch = modeAbs;
  setpoint->mode.yaw = modeVelocity;
  setpoint->mode.quat = modeDisable;
  setpoint->attitude.roll = 0.0f;
  setpoint->attitude.pitch = pitch_deg;
  setpoint->attitudeRate.yaw = 0.0f;
  setpoint->thrust = thrust;
}

void flipflapSetpointNull(setpoint_t *setpoint)
{
  memset(setpoint, 0, sizeof(*setpoint));
}

void flipflapControlOff(control_t *control)
{
  control->controlMode = controlModeForce;
  for (int i = 0; i < STABILIZER_NR_OF_MOTORS; i++) {
    control->normalizedForces[i] = 0.0f;
  }
}
