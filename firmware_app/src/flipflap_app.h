// SPDX-License-Identifier: MIT
/**
 * flipflap app: the maneuver's supervisor in the app task (100 Hz).
 *
 * On flipflap.go it checks that the vehicle may start (flying, this app's
 * controller, no client streaming, no motorPowerSet override, the previous
 * maneuver handed back, a cf2 platform), refusing with a console line and
 * flipflap.refused otherwise. It then pre-feeds a level attitude setpoint
 * (the stock PID's mode change happens in hover), turns the supervisor's
 * tumble check off and hands a START with the last valid config to the
 * controller, feeding the commander every tick so its watchdog never levels
 * or locks the vehicle. How it ends:
 *  - a client setpoint or a high-level command in the approach: the
 *    controller has flown the commander's setpoint since that sample; the app
 *    only tidies up (no motor drop);
 *  - a missed wall (the core's approach timeout): level at hover thrust for
 *    FLIPFLAP_APP_LEVEL_HOLD_MS, then landed by the planner if it flew the
 *    vehicle before go, else handed to the client;
 *  - anything else (perched, abort, stop, free fall, timeouts): the null
 *    setpoint (motors off) until the supervisor has seen the motors stop.
 * Then it restores the tumble check and sets go back to 0.
 *
 * On flipflap.probeEnable (and no go) it flies the motor-cut probe instead:
 * refused under go's start conditions and unless a deck measures the height,
 * the height is at least FLIPFLAP_PROBE_MIN_HEIGHT_MM and the vehicle has
 * hovered still for FLIPFLAP_PROBE_STILL_MS; then the controller holds every
 * motor off for flipflap.probeMs samples under the running PID
 * (docs/vehicles.md). probeEnable clears itself whatever the outcome.
 */
#ifndef FLIPFLAP_APP_H
#define FLIPFLAP_APP_H

#include <stdbool.h>
#include <stdint.h>

/**
 * The app feeds the commander at the high-level commander's priority
 * (COMMANDER_PRIORITY_HIGHLEVEL, the lowest that flies; commander.h), below a
 * client's (COMMANDER_PRIORITY_CRTP): a client's setpoint is then never
 * overwritten by the app's next feed, and the controller sees it (the
 * commander's active priority is above the app's).
 */
#define FLIPFLAP_COMMANDER_PRIORITY COMMANDER_PRIORITY_HIGHLEVEL

/** App task period [ms] (100 Hz). */
#define FLIPFLAP_APP_PERIOD_MS 10u
/** A START not taken by the controller within this aborts [ms]. */
#define FLIPFLAP_APP_ACK_TIMEOUT_MS 100u
/** The controller's status not advancing for this long aborts [ms]. */
#define FLIPFLAP_APP_BEAT_TIMEOUT_MS 50u
/** Added to approach + flip + flap timeouts for the app's own timeout [ms]. */
#define FLIPFLAP_APP_TIMEOUT_MARGIN_MS 500u
/**
 * Null setpoint fed after the end [ms]: longer than the supervisor's 2 s
 * is-flying hysteresis (supervisor.c:56), so it has moved to "landed" before
 * the feed stops and its 2 s commander watchdog cannot lock the vehicle.
 */
#define FLIPFLAP_APP_END_HOLD_MS 2500u
/**
 * A client whose last setpoint is younger than this is streaming [ms]: the
 * supervisor's own "setpoint still fresh" bound (COMMANDER_WDT_TIMEOUT_STABILIZE,
 * supervisor.c:58); an older one is already treated as lost by the firmware.
 */
#define FLIPFLAP_APP_CLIENT_RECENT_MS 500u
/**
 * go needs thrust above idle commanded within this [ms]. supervisorIsFlying() stays true for 2 s
 * after the last motor above idle (IS_FLYING_HYSTERESIS_THRESHOLD, supervisor.c:56, 278-301), so a
 * go after a high-level stop or a client's stop would start the dash from the floor. A hovering
 * vehicle's controller commands thrust on every 1 ms sample; 100 ms is ten attitude-loop periods,
 * while a vehicle whose motors stopped 100 ms ago has fallen g t^2 / 2 = 5 cm and is no longer flying.
 */
#define FLIPFLAP_APP_THRUST_RECENT_MS 100u
/**
 * Level attitude setpoint fed before the START [ms]. The stock PID resets its
 * attitude and rate integrators when the setpoint's modes change
 * (controller_pid.c:66-83); from a high-level, flow-deck or lighthouse hover
 * (position modes) that change happens here, level in hover, and the
 * integrators rebuild the pitch trim before the approach. The firmware's
 * default gains rebuild it with a time constant near the rate loop's
 * Kp/Ki = 0.5 s (tests/firmware/test_prefeed_trim.py): after 300 ms the
 * approach still showed 0.42 deg of the trim's error per 1000 units of trim
 * (a reset at START: 0.39), after 1 s 0.08 (with a 50 ms spin-up; 0.29 against
 * 0.97 at 180 ms). The cost: 1 s of attitude-mode hover at the measured hover
 * thrust, a height drift of g t^2 / 2 x the thrust's error (0.1 m at 2 %).
 */
#define FLIPFLAP_APP_PREFEED_MS 1000u
/*
 * The motor-cut probe runs only this high [mm]: in a cut of at most 40 ms the vehicle gains at most
 * g T = 0.39 m/s of sink and loses as much again while the rotors spin back up (the deficit of any
 * symmetric lag integrates to g T), a drop of g T^2 / 2 + g T tau_up = 8 mm + 20 mm at a 50 ms lag,
 * 0.08 m at the bracket's 180 ms; 0.5 m leaves the altitude loop several times that to stop it.
 */
#define FLIPFLAP_PROBE_MIN_HEIGHT_MM 500
/* ... and only after this long level (|roll|, |pitch| < 5 deg) and still (|vz| < 0.2 m/s) [ms]. */
#define FLIPFLAP_PROBE_STILL_MS 1000u

/** A missed wall is flown level at hover thrust for this long before the hand-back [ms]. */
#define FLIPFLAP_APP_LEVEL_HOLD_MS 1000u

typedef enum {
  FLIPFLAP_APP_IDLE = 0,     /* ordinary flight; waiting for go */
  FLIPFLAP_APP_RUNNING = 1,  /* maneuver: approach setpoint, then the null setpoint, fed every tick */
  FLIPFLAP_APP_ENDING = 2,   /* motors off: null setpoint fed for the end hold */
  FLIPFLAP_APP_PREFEED = 3,  /* level attitude setpoint fed before the START */
  FLIPFLAP_APP_LEVEL = 4,    /* missed wall: level at hover thrust, then handed back */
} flipflapAppState_t;

/** Why the latest maneuver ended; names in names.APP_END_REASONS (same order). */
typedef enum {
  FLIPFLAP_END_NONE = 0,
  FLIPFLAP_END_PERCHED = 1,     /* the core reports perched */
  FLIPFLAP_END_ABORT = 2,       /* the core aborted (its reason is in flipflap.abort) */
  FLIPFLAP_END_STOP = 3,        /* go set to 0 by the client */
  FLIPFLAP_END_TIMEOUT = 4,     /* the app's own maneuver timeout */
  FLIPFLAP_END_CONTROLLER = 5,  /* the controller did not take the start, lost it, or stopped ticking */
  FLIPFLAP_END_CLIENT = 6,      /* a setpoint from the client (or an external receiver) */
  FLIPFLAP_END_HIGHLEVEL = 7,   /* a high-level command (the planner left DISABLED) */
  FLIPFLAP_END_MISSED = 8,      /* no wall within the approach: flown level, then handed back */
  FLIPFLAP_END_FREE_FALL = 9,   /* the vehicle let go of the wall in flip or flap */
  FLIPFLAP_END_SUPERVISOR = 10, /* the supervisor stopped allowing flight (landed -> reset, crash, lock) */
  FLIPFLAP_END_COUNT = 11,
} flipflapEnd_t;

/** Why a go was refused; names in names.APP_REFUSALS (same order). */
typedef enum {
  FLIPFLAP_REFUSED_NONE = 0,
  FLIPFLAP_REFUSED_PARAMS = 1,       /* no valid params */
  FLIPFLAP_REFUSED_PLATFORM = 2,     /* not a cf2 (a Crazyflie 2.1 Brushless idles its motors) */
  FLIPFLAP_REFUSED_CONTROLLER = 3,   /* stabilizer.controller is not this app's */
  FLIPFLAP_REFUSED_NOT_FLYING = 4,   /* the supervisor does not say airborne (and no bench mode) */
  FLIPFLAP_REFUSED_CLIENT = 5,       /* a client is streaming setpoints */
  FLIPFLAP_REFUSED_MOTOR_POWER = 6,  /* motorPowerSet.enable overrides the motors */
  FLIPFLAP_REFUSED_PREVIOUS = 7,     /* the previous maneuver has not been handed back */
  FLIPFLAP_REFUSED_FIRMWARE = 8,     /* a firmware param the app needs was not found */
  FLIPFLAP_REFUSED_PROBE_MS = 9,     /* probe: flipflap.probeMs outside 5..40 ms */
  FLIPFLAP_REFUSED_NO_HEIGHT = 10,   /* probe: no deck measures the height (stateEstimate.z is the barometer's) */
  FLIPFLAP_REFUSED_TOO_LOW = 11,     /* probe: stateEstimate.z below FLIPFLAP_PROBE_MIN_HEIGHT_MM */
  FLIPFLAP_REFUSED_NOT_HOVER = 12,   /* probe: not level and still for FLIPFLAP_PROBE_STILL_MS */
  FLIPFLAP_REFUSED_COUNT = 13,
} flipflapRefused_t;

/** Look up param ids (once) and reset the maneuver state. */
void flipflapAppInit(void);

/** One 100 Hz step of the app task at time nowMs [ms since boot]. */
void flipflapAppStep(uint32_t nowMs);

flipflapAppState_t flipflapAppState(void);

/** Why the latest maneuver ended (FLIPFLAP_END_NONE before the first). */
flipflapEnd_t flipflapAppLastEnd(void);

/** Why the latest go was refused (FLIPFLAP_REFUSED_NONE if it was not). */
flipflapRefused_t flipflapAppLastRefusal(void);

/** Short names of the end reasons and refusals, as names.py spells them ("" if out of range). */
const char *flipflapAppEndName(int reason);
const char *flipflapAppRefusalName(int reason);

#endif /* FLIPFLAP_APP_H */
