// SPDX-License-Identifier: MIT
/*
 * The flipflap app in the loop on the host: the app's firmware-facing C and
 * the portable core, driven at the stabilizer's 1 kHz against the models of
 * the firmware modules it touches (fw_models.h). One vehicle per process.
 *
 * Use: sitlInit(vehicle), then sitlParamWrite / sitlSetImu / sitlHighLevel /
 * sitlClientStreaming as a scenario says, and sitlStep() once per 1 ms sample,
 * reading sitlMotors(), sitlPhase(), sitlEndReason() and sitlRefusal() between
 * steps. host_tools/sitl drives it from a scenario file (`flipflap sitl`).
 */
#ifndef SITL_H
#define SITL_H

#include <stdbool.h>
#include <stdint.h>

/* The supervisor's state at t = 0. */
#define SITL_SUPERVISOR_FLYING 0u /* Flying, the high-level planner hovering after a takeoff */
#define SITL_SUPERVISOR_LANDED 1u /* Landed (motors stopped under 2 s ago), planner stopped */
#define SITL_SUPERVISOR_READY 2u  /* ReadyToFly on the floor, planner stopped */

#define SITL_PLATFORM_CF2 0u    /* Crazyflie 2.0 / 2.1 (device type CF20 / CF21 by the sensor) */
#define SITL_PLATFORM_CF21BL 1u /* Crazyflie 2.1 Brushless (device type C21B) */

/* Decks that measure the height (deck.* params), or none. */
#define SITL_DECK_NONE 0u
#define SITL_DECK_FLOW2 1u
#define SITL_DECK_ZRANGER2 2u
#define SITL_DECK_LIGHTHOUSE4 3u
#define SITL_DECK_LOCO 4u

/* High-level commands (as a client's high-level commander packets). */
#define SITL_HL_TAKEOFF 0
#define SITL_HL_LAND 1
#define SITL_HL_STOP 2
#define SITL_HL_GO_TO 3

typedef struct {
  uint8_t supervisor;    /* SITL_SUPERVISOR_* */
  uint8_t controller;    /* stabilizer.controller: 1 PID, 2 Mellinger, 3 INDI, 4 Brescianini, 5 Lee, 6 the app's */
  bool clientStreaming;  /* a client sends attitude setpoints at hover thrust, 100 Hz, from t = 0 */
  bool motorPowerSet;    /* motorPowerSet.enable = 1 (each motor at its motorPowerSet.m*, 0) */
  uint8_t sensor;        /* FF_SENSOR_MPU9250 or FF_SENSOR_BMI088 */
  uint8_t platform;      /* SITL_PLATFORM_* */
  uint8_t deck;          /* SITL_DECK_*: the deck that makes stateEstimate.z a height */
} sitlVehicle_t;

/** Boot: the models at t = 0 in the vehicle's state, the controller and the app initialised. */
void sitlInit(const sitlVehicle_t *vehicle);

/** A client's param write (value, then the param's callback); 0, or -1 for an unknown param. */
int sitlParamWrite(const char *group, const char *name, double value);

/** A param's value; 0, or -1 for an unknown param. */
int sitlParamRead(const char *group, const char *name, double *value);

/** What sensorData reads from the next step on: body acc [g] and gyro [deg/s]. */
void sitlSetImu(const float acc_g[3], const float gyro_dps[3]);

/** What the estimator reports from the next step on: roll and pitch [deg], pitch nose up positive. */
void sitlSetAttitude(float roll_deg, float pitch_deg);

/** What the estimator reports from the next step on: stateEstimate.z [m] and .vz [m/s]. */
void sitlSetHeight(float z_m, float vz_mps);

/** flipflapProbe events fired so far. */
int sitlProbeEvents(void);

/** A high-level command (SITL_HL_*); the firmware's return code (0 accepted). */
int sitlHighLevel(int command);

/** A client starts streaming attitude setpoints at 100 Hz, or stops (notify_setpoint_stop: relax priority). */
void sitlClientStreaming(bool on);

/** One 1 ms stabilizer step (and the app task every 10 ms). */
void sitlStep(void);

/** Time since boot [ms]. */
uint32_t sitlTimeMs(void);

/** The motor commands of the latest step, 0..65535, M1..M4. */
void sitlMotors(uint16_t motors[4]);

/** The core's phase (ffPhase_t), abort reason (ffAbort_t), the app's state (flipflapAppState_t). */
uint8_t sitlPhase(void);
uint8_t sitlAbortReason(void);
uint8_t sitlAppState(void);

/** Why the latest maneuver ended (flipflapEnd_t, 0 none) and why the latest go was refused (0 none). */
uint8_t sitlEndReason(void);
uint8_t sitlRefusal(void);

/** Names as names.APP_END_REASONS / names.APP_REFUSALS spell them. */
const char *sitlEndName(int reason);
const char *sitlRefusalName(int reason);

/** The console (DEBUG_PRINT) text so far, NUL-terminated. */
const char *sitlConsole(void);

/** Stock PID mode-change resets so far and the time of the latest [ms]. */
int sitlPidResets(void);
uint32_t sitlPidResetMs(void);

#endif
