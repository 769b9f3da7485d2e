// SPDX-License-Identifier: MIT
/*
 * Models of the firmware modules the flipflap app touches, each written from
 * that module's source at crazyflie-firmware 2a18fc29 (file:line beside each
 * part in fw_models.c), and a stabilizer loop that drives the app as the
 * firmware does: every 1 ms the planner, the commander, the supervisor (25 Hz),
 * the supervisor's setpoint override, the controller, power distribution and
 * the motors; every 10 ms the app task. The app's sources compile against
 * fw_include/ (declarations matching the firmware's headers) and link here.
 *
 * What is not modelled: the estimator (state_t is what the caller sets), the
 * attitude dynamics and the PID's outputs beyond thrust (roll, pitch and yaw
 * commands are 0), battery voltage, emergency-stop packets, decks.
 */
#ifndef FW_MODELS_H
#define FW_MODELS_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "stabilizer_types.h"
#include "param.h"
#include "log.h"
#include "eventtrigger.h"

#define MODEL_MAX_FEEDS 4096
#define MODEL_MAX_EVENTS 64
#define MODEL_CONSOLE_SIZE 8192

/* supervisor_state_machine.h:30-42, same order. */
typedef enum {
  MODEL_SUP_NOT_INITIALIZED = 0,
  MODEL_SUP_PREFL_NOT_PASSED,
  MODEL_SUP_PREFL_PASSED,
  MODEL_SUP_ARMING,
  MODEL_SUP_READY_TO_FLY,
  MODEL_SUP_FLYING,
  MODEL_SUP_LANDED,
  MODEL_SUP_RESET,
  MODEL_SUP_LEVEL_OUT,
  MODEL_SUP_EXCEPT_FREE_FALL,
  MODEL_SUP_LOCKED,
  MODEL_SUP_CRASHED,
  MODEL_SUP_COUNT,
} modelSupervisor_t;

/* planner.h:47-57 */
typedef enum {
  MODEL_PLANNER_IDLE = 0,      /* stopped: a null setpoint at 100 Hz (motors off) */
  MODEL_PLANNER_FLYING = 1,    /* hovering at plannerHoverZ: position setpoints at 100 Hz */
  MODEL_PLANNER_LANDING = 3,   /* descending; idle once the land's duration is over */
  MODEL_PLANNER_DISABLED = 4,  /* writes nothing */
} modelPlanner_t;

/* High-level commands a client sends (crtp_commander_high_level.c handleCommand). */
typedef enum {
  MODEL_HL_TAKEOFF = 0,
  MODEL_HL_LAND = 1,
  MODEL_HL_STOP = 2,
  MODEL_HL_GO_TO = 3,
  MODEL_HL_COUNT = 4,
} modelHighLevel_t;

typedef struct {
  /* time */
  uint32_t nowMs;
  uint64_t nowUs;            /* usecTimestamp() */
  uint32_t stepUs;           /* one IMU sample (stabilizer step) in us: 1000 at 1 kHz */
  stabilizerStep_t step;

  /* platform: the device type string and the IMU (platform_cf2.c:36-55) */
  const char *deviceType;    /* "CF20", "CF21", "C21B" */
  bool bmi088;               /* SensorImplementation_bmi088_bmp3xx, else mpu9250 */

  /* supervisor (supervisor.c) */
  modelSupervisor_t supState;
  bool supArmed;
  bool supCrashed;
  bool supIsFlying;          /* updateLogData: state Flying or level-out */
  uint32_t supLatestThrustTick;
  uint32_t supInitialTumbleTick;
  uint32_t supLatestArmingTick;
  uint32_t supLatestLandingTick;
  int supTransitions;        /* state changes seen */

  /* commander (commander.c) */
  setpoint_t setpoint;       /* the queue's setpoint: null at boot (commanderInit) */
  int priority;              /* the commander's active priority */
  uint32_t lastUpdate;       /* timestamp of the setpoint the stabilizer last read */
  int lastPriority;          /* priority of the latest accepted write */
  int refusedFeeds;          /* writes below the active priority (dropped) */
  uint32_t feedMs[MODEL_MAX_FEEDS];   /* the app's accepted writes (from the app task) */
  bool feedNull[MODEL_MAX_FEEDS];
  int feeds;
  int relaxCalls;

  /* high-level commander and planner (crtp_commander_high_level.c, planner.c) */
  modelPlanner_t planner;
  bool plannerBlocked;       /* crtpCommanderBlock(!canFly) every loop */
  float plannerHoverZ;       /* m, the height a FLYING planner holds */
  uint64_t plannerLandEndUs; /* when a LANDING planner goes idle */
  int plannerWrites;         /* setpoints it wrote */
  int plannerStopCalls;
  int plannerDisableCalls;
  int plannerLandCalls;

  /* client: a cfclient/cflib setpoint stream at 100 Hz, priority CRTP */
  bool clientStreaming;
  float clientThrust;        /* thrust command of its attitude setpoints */

  /* controller selection (stabilizer.c:229-238, controller.c) */
  uint8_t controllerParam;   /* stabilizer.controller */
  int controllerType;        /* controllerGetType() */
  int controllerInits;

  /* the stock PID (controller_pid.c) */
  int pidCalls;
  int pidResets;             /* setpoint mode changes (controllerPidReinitialize) */
  uint32_t pidResetMs;       /* time of the latest one */
  setpoint_mode_t pidMode;   /* previous_mode */
  setpoint_t pidSetpoint;    /* setpoint of the latest controllerPid call */
  float hoverThrust;         /* thrust command the position modes hover at */

  /* motors (motors.c, power_distribution_quadrotor.c) */
  uint8_t motorPowerEnable;  /* motorPowerSet.enable */
  uint16_t motorPowerSet[4];
  uint16_t motors[4];        /* the ratios the motors got this step */

  /* decks: 1 once initialised, as their read-only deck.* params (0 for a deck not fitted) */
  uint8_t deckFlow;          /* deck.bcFlow (flowdeck_v1v2.c:329) */
  uint8_t deckFlow2;         /* deck.bcFlow2 (flowdeck_v1v2.c:334) */
  uint8_t deckZRanger;       /* deck.bcZRanger (zranger.c:134) */
  uint8_t deckZRanger2;      /* deck.bcZRanger2 (zranger2.c:166) */
  uint8_t deckLighthouse4;   /* deck.bcLighthouse4 (lighthouse.c:112) */
  uint8_t deckLoco;          /* deck.bcLoco (locodeck.c:702) */

  /* events and console */
  int probeEvents;           /* flipflapProbe events fired */
  int events;
  uint8_t eventPhase[MODEL_MAX_EVENTS];
  uint32_t eventTick[MODEL_MAX_EVENTS];
  const char *eventName;
  int eventsInStabilizer;    /* eventTrigger calls from the stabilizer task */
  char console[MODEL_CONSOLE_SIZE];
  size_t consoleLen;
  int printsInStabilizer;    /* DEBUG_PRINTs from the stabilizer task */
  bool inStabilizer;

  /* what the stabilizer ran last */
  sensorData_t sensors;
  state_t state;
  control_t control;
  bool dither;               /* vary the IMU by a hair each tick, as real noise does */
  bool controllerSilent;     /* skip the controller: only the app task runs */
  int badModeCalls;          /* controller calls that left controlMode unset */
  void (*runMotorHook)(void);/* called after every controller call */
  bool preemptApp;           /* a 100 Hz stabilizer step runs inside each planner/priority call of the app */
} fwModel_t;

extern fwModel_t model;

/** Fresh world: time 0, flying (Flying, the planner hovering), tumble check on, level hover. */
void modelReset(void);

/** Put the supervisor in a state as if it got there (Flying: motors seen running now). */
void modelSupervisorSet(modelSupervisor_t state);

/** Run the stabilizer loop and the app task for ms IMU samples (ms milliseconds at 1 kHz). */
void modelRunMs(uint32_t ms);

/** A client's high-level command, as crtp_commander_high_level.c takes it; its return code. */
int modelHighLevel(modelHighLevel_t command);

/** Write a param like a client does: set the value, then the callback. */
bool modelParamWrite(const char *group, const char *name, double value);

/** Read a registered param as a double (NaN if missing). */
double modelParamRead(const char *group, const char *name);

/** Registered params and logs, for the names check. */
size_t modelParamCount(void);
const struct param_s *modelParamAt(size_t i, const char **group);
size_t modelLogCount(void);
const struct log_s *modelLogAt(size_t i, const char **group);

/** True if the console output contains text. */
bool modelConsoleHas(const char *text);
void modelConsoleClear(void);

/** Motors as the power distribution gave them, 0..1 of full (model.motors / 65535). */
void modelMotorForces(float forces[STABILIZER_NR_OF_MOTORS]);
bool modelMotorsOff(void);

#endif
