// SPDX-License-Identifier: MIT
/**
 * flipflap motors: what the controller does with the core's output, as pure
 * functions of it (no state, no firmware calls), so CI checks the mapping.
 *
 * Motors as the firmware's mixer numbers them: M1 front-right, M2 rear-right,
 * M3 rear-left, M4 front-left (normalizedForces[0..3]); M2+M3 is the rear pair.
 */
#ifndef FLIPFLAP_MOTORS_H
#define FLIPFLAP_MOTORS_H

#include <stdbool.h>
#include <stdint.h>

#include "stabilizer_types.h"
#include "ff_core.h"

typedef enum {
  FLIPFLAP_DRIVE_OFF = 0,       /* every motor off (force mode, all 0) */
  FLIPFLAP_DRIVE_ATTITUDE = 1,  /* the stock PID flies flipflapSetpointAttitude() */
  FLIPFLAP_DRIVE_FORCE = 2,     /* per-motor normalized forces */
  FLIPFLAP_DRIVE_LEVEL = 3,     /* the stock PID flies level at hover thrust (the controller's missed-wall hold) */
} flipflapDrive_t;

/** Motors a phase may drive in force mode, bit i = normalizedForces[i]. */
#define FLIPFLAP_MOTOR_MASK_NONE 0x0u
#define FLIPFLAP_MOTOR_MASK_REAR 0x6u  /* M2 and M3 */

/** The motors each phase may drive in force mode (FLAP: the rear pair only). */
uint8_t flipflapMotorsAllowedMask(uint8_t phase);

/**
 * Map one core output to a drive: ATTITUDE only in the approach, FORCE only
 * in the phases that may drive motors, with every motor outside the phase's
 * mask forced to 0; anything inconsistent is OFF. forces[4] is written for
 * every drive (0..1, all 0 unless FORCE).
 */
flipflapDrive_t flipflapMotorsFromOutput(const ffOutput_t *out, float forces[STABILIZER_NR_OF_MOTORS]);

/**
 * The commander's null setpoint and a manual stop: z not controlled and the
 * thrust not positive (NaN included). The controller turns either into
 * motors off.
 */
bool flipflapSetpointIsNull(const setpoint_t *setpoint);

/**
 * Attitude setpoint for the stock PID: roll 0, pitch pitch_deg (setpoint
 * frame, negative flies forward), yaw rate 0, thrust 0..65535.
 */
void flipflapSetpointAttitude(setpoint_t *setpoint, float pitch_deg, float thrust);

/** The null setpoint: every mode disabled, zero thrust. */
void flipflapSetpointNull(setpoint_t *setpoint);

/** Every motor off in force mode (sets control->controlMode). */
void flipflapControlOff(control_t *control);

#endif /* FLIPFLAP_MOTORS_H */
