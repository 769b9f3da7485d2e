// SPDX-License-Identifier: MIT
/**
 * flipflap handoff: the lock-free link between the app task (100 Hz, low
 * priority) and the out-of-tree controller (stabilizer task, 1 kHz).
 *
 * One writer per field: the app posts requests (with the config a START
 * runs on), the controller takes them and publishes its status word. A
 * request stays pending until the controller has copied it, so the
 * controller never reads a config the app is still writing.
 */
#ifndef FLIPFLAP_HANDOFF_H
#define FLIPFLAP_HANDOFF_H

#include <stdatomic.h>
#include <stdbool.h>
#include <stdint.h>

#include "ff_core.h"

typedef enum {
  FLIPFLAP_REQUEST_NONE = 0,
  FLIPFLAP_REQUEST_START = 1,  /* init the core with config, then FF_CMD_START */
  FLIPFLAP_REQUEST_STOP = 2,   /* FF_CMD_STOP: abort, motors off */
  FLIPFLAP_REQUEST_RESET = 3,  /* maneuver over: core back to idle, pass-through flight */
  FLIPFLAP_REQUEST_PROBE = 4,  /* motor-cut probe: every motor off for probeMs samples, then the PID's command */
} flipflapRequest_t;

/** Why the controller stopped a maneuver, or handed it back, on its own. */
typedef enum {
  FLIPFLAP_CAUSE_NONE = 0,
  FLIPFLAP_CAUSE_CLIENT = 1,      /* a client's setpoint outranks the app's */
  FLIPFLAP_CAUSE_HIGHLEVEL = 2,   /* the planner left DISABLED: a high-level command */
  FLIPFLAP_CAUSE_FREE_FALL = 3,   /* |acc| below FLIPFLAP_FREE_FALL_G in flip or flap */
  FLIPFLAP_CAUSE_SUPERVISOR = 4,  /* the supervisor no longer allows flight */
  FLIPFLAP_CAUSE_SETPOINT = 5,    /* the commander's setpoint went null in the approach */
  FLIPFLAP_CAUSE_REINIT = 6,      /* the controller was re-initialised during the maneuver */
  FLIPFLAP_CAUSE_REINIT_LEVEL = 7, /* ... in the approach or level hold: flown level at the hover command */
  FLIPFLAP_CAUSE_COUNT = 8,
} flipflapCause_t;

/** What the controller publishes after each 100 Hz tick, as one word. */
typedef struct {
  uint8_t phase;        /* ffPhase_t */
  uint8_t abortReason;  /* ffAbort_t */
  bool active;          /* a maneuver owns the motors (START taken, no RESET yet) */
  bool handedBack;      /* the controller flies the commander's setpoint again (no motor drop) */
  uint8_t cause;        /* flipflapCause_t of a stop or hand-back the controller latched */
  uint16_t beat;        /* 100 Hz ticks stepped, wraps at FLIPFLAP_BEAT_WRAP */
} flipflapStatus_t;

/** The status beat counts modulo this (it only has to change tick to tick). */
#define FLIPFLAP_BEAT_WRAP 2048u

/** Phase changes queued by the controller for the app task's uSD event. */
#define FLIPFLAP_PHASE_QUEUE 8u

/** Console notes the controller leaves for the app task (never printed at 1 kHz). */
#define FLIPFLAP_NOTE_REINIT 0x1u           /* re-initialised during a maneuver: motors off */
#define FLIPFLAP_NOTE_DEFAULTS_REFUSED 0x2u /* the core refused its default config */
/** quietMs saturates here [ms]: any value at or above it is "never" for the app's checks. */
#define FLIPFLAP_QUIET_MS_MAX 65535u
/** sideAccPeakMg saturates here [mg] (a NaN sample reads as this): past any sensor's 24 g range. */
#define FLIPFLAP_SIDE_ACC_PEAK_MAX_MG 65535u

typedef struct {
  atomic_uint postSeq;    /* app: incremented after request and config are written */
  atomic_uint takeSeq;    /* controller: set to postSeq once the request is copied */
  atomic_uint status;     /* controller: packed flipflapStatus_t */
  uint8_t request;        /* flipflapRequest_t, owned by the app while postSeq == takeSeq */
  ffConfig_t config;      /* for START, same ownership as request */
  uint8_t probeMs;        /* for PROBE: samples (ms at 1 kHz) of motors off, same ownership as request */
  atomic_uint probeLeftMs;  /* controller: samples of the probe's cut still to come (0: none running) */
  atomic_uint probeCuts;    /* controller: probe cuts begun since boot */
  atomic_uint probeCutUs;   /* controller: usecTimestamp() of the latest cut's first sample, low 32 bits */
  atomic_uint stillMs;      /* controller: ms of ordinary flight level and still (probe precondition), saturating */
  atomic_uint quietMs;      /* controller: ms since it last commanded thrust above idle, saturating */
  atomic_uint sideAccPeakMg; /* controller: max |acc.x|, |acc.y| [mg] outside the approach since the app took it, saturating */
  atomic_int heightMm;      /* controller: stateEstimate.z [mm], saturated; INT_MIN when not finite */
  atomic_uint hoverThrust;  /* controller: mean thrust command (0..65535) of ordinary flight before START */
  atomic_uint notes;        /* controller sets FLIPFLAP_NOTE_* bits, the app clears them */
  atomic_uint phaseHead;    /* controller: phase changes pushed */
  atomic_uint phaseTail;    /* app: phase changes popped */
  uint8_t phaseQueued[FLIPFLAP_PHASE_QUEUE];   /* ffPhase_t */
  uint32_t tickQueued[FLIPFLAP_PHASE_QUEUE];   /* the core's 100 Hz tick of each change */
} flipflapHandoff_t;

/** The one link between the app task and the controller. */
flipflapHandoff_t *flipflapHandoffShared(void);

void flipflapHandoffInit(flipflapHandoff_t *handoff);

/**
 * App side: post a request (config only read for START). Returns false and
 * changes nothing while the previous request has not been taken yet.
 */
bool flipflapHandoffPost(flipflapHandoff_t *handoff, flipflapRequest_t request,
                         const ffConfig_t *config);

/** App side: post a PROBE of probeMs samples; false while the previous request has not been taken. */
bool flipflapHandoffPostProbe(flipflapHandoff_t *handoff, uint8_t probeMs);

/**
 * Controller side: the request waiting to be taken, without taking it
 * (FLIPFLAP_REQUEST_NONE when nothing is pending).
 */
flipflapRequest_t flipflapHandoffPending(const flipflapHandoff_t *handoff);

/** App side: true while a posted request waits for the controller. */
bool flipflapHandoffIsPending(const flipflapHandoff_t *handoff);

/**
 * Controller side: take the pending request, if any. Returns the request
 * (FLIPFLAP_REQUEST_NONE when nothing is pending); config is written for START.
 */
flipflapRequest_t flipflapHandoffTake(flipflapHandoff_t *handoff, ffConfig_t *config);

/** Controller side: publish the status after a tick. */
void flipflapHandoffPublish(flipflapHandoff_t *handoff, const flipflapStatus_t *status);

/** App side: read the latest published status. */
void flipflapHandoffStatus(const flipflapHandoff_t *handoff, flipflapStatus_t *status);

/** Controller side: queue a phase change; false (dropped) when the app has FLIPFLAP_PHASE_QUEUE unread. */
bool flipflapHandoffPushPhase(flipflapHandoff_t *handoff, uint8_t phase, uint32_t tick);

/** App side: the oldest queued phase change; false when none. */
bool flipflapHandoffPopPhase(flipflapHandoff_t *handoff, uint8_t *phase, uint32_t *tick);

#endif /* FLIPFLAP_HANDOFF_H */
