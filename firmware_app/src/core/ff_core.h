/**
 * flipflap portable core: impact detection, phase machine and the fixed-point
 * pitch PD thrust loop of the flip-and-flap perching maneuver.
 *
 * Portable C11: no floats, no heap, no globals, nothing beyond <stdint.h>,
 * <stdbool.h> and <stddef.h>. The caller owns every instance (ffCore_t).
 * The same file is compiled into the Crazyflie app and, through cffi, into
 * the simulation and the tests, so flight and simulation quantize alike.
 *
 * Conventions (see DEVELOPERS.md):
 *  - QmN in a name or beside a field: signed fixed point with N fraction bits
 *    (Q16 = Q16.16, one unit = 65536). UQ0.16 is unsigned, 65535 = full.
 *  - Body frame as the firmware: x forward, y left, z up. acc in g
 *    (level at rest: z = +1), gyro in deg/s right-handed (gyro.y > 0 is
 *    nose-down). Estimator pitch in the legacy frame: positive = nose up.
 *  - The paper's angle theta: angle of the leg line (contact -> CoM) from the
 *    wall's "up"; theta decreasing = flipping up; 180 deg = hanging.
 *    With the leg along body x: theta = 90 deg + pitch (nose-up positive).
 *  - Motors: M1 front-right, M2 rear-right, M3 rear-left, M4 front-left.
 *
 * The SI-unit parameter block and float conversions live in ff_adapter.h
 * (floats are allowed there and nowhere else on the step path).
 */
#ifndef FF_CORE_H
#define FF_CORE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/** Step rate of the core. */
#define FF_TICK_HZ 100

typedef enum {
  FF_PHASE_IDLE = 0,
  FF_PHASE_APPROACH = 1,  /* fly the commanded pitch/thrust; detector armed */
  FF_PHASE_IMPACT = 2,    /* the tick the impact was detected; motors off */
  FF_PHASE_FLIP = 3,      /* all motors off, swinging up on the leg */
  FF_PHASE_FLAP = 4,      /* pitch PD on the rear pair M2+M3 */
  FF_PHASE_PERCHED = 5,   /* motors off, hanging on the wall */
  FF_PHASE_ABORT = 6,     /* motors off after a timeout, a fault or a stop */
  FF_PHASE_COUNT = 7
} ffPhase_t;

typedef enum {
  FF_STRATEGY_FLIP = 0,          /* the paper's basic method: cut at impact */
  FF_STRATEGY_FLIP_AND_FLAP = 1  /* cut at impact, PD braking on the downswing */
} ffStrategy_t;

/** What the caller must do with the motors this tick. */
typedef enum {
  FF_MODE_OFF = 0,       /* all motors off */
  FF_MODE_ATTITUDE = 1,  /* fly setpointPitchQ16/setpointThrust with the stock controller */
  FF_MODE_MOTORS = 2     /* drive each motor with motorRatio[] directly */
} ffMode_t;

/** Commands delivered with a sample. */
typedef enum {
  FF_CMD_NONE = 0,
  FF_CMD_START = 1,  /* idle -> approach; ignored in any other phase */
  FF_CMD_STOP = 2    /* any active phase -> abort (motors off) */
} ffCmd_t;

/** Why the core is in FF_PHASE_ABORT. */
typedef enum {
  FF_ABORT_NONE = 0,
  FF_ABORT_STOP = 1,              /* FF_CMD_STOP received */
  FF_ABORT_APPROACH_TIMEOUT = 2,  /* no impact within the approach duration */
  FF_ABORT_FLIP_TIMEOUT = 3,      /* no flap trigger / perch within the flip timeout */
  FF_ABORT_FLAP_TIMEOUT = 4,      /* not perched within the flap timeout */
  FF_ABORT_SENSOR_STUCK = 5,      /* a sensor value did not change for too long */
  FF_ABORT_SENSOR_CLIPPED = 6,    /* a value pinned at the clip limit for too long */
  FF_ABORT_TICK = 7,              /* the sample counter repeated or jumped */
  FF_ABORT_INPUT = 8,             /* the input was out of range (adapter or core) */
  FF_ABORT_COUNT = 9
} ffAbort_t;

/**
 * Config/params error codes: one per field, so a refusal can name it.
 * FF_OK is 0; every error is positive.
 */
typedef enum {
  FF_OK = 0,
  FF_ERR_NULL,
  FF_ERR_STRATEGY,
  FF_ERR_APPROACH_PITCH,
  FF_ERR_APPROACH_THRUST,
  FF_ERR_APPROACH_DURATION,
  FF_ERR_IMPACT_ACC,
  FF_ERR_ARM_DELAY,
  FF_ERR_KP,
  FF_ERR_KD,
  FF_ERR_PD_FULL_SCALE,
  FF_ERR_FLAP_THRUST_MAX,
  FF_ERR_THETA_REF,
  FF_ERR_LEG_ANGLE,
  FF_ERR_PERCH_RATE,
  FF_ERR_PERCH_BAND,
  FF_ERR_PERCH_HOLD,
  FF_ERR_FLIP_TIMEOUT,
  FF_ERR_FLAP_TIMEOUT,
  FF_ERR_STUCK_TIME,
  FF_ERR_CLIP_TIME,
  FF_ERR_FLAP_ARM_RATE,
  FF_ERR_SENSOR,  /* ffParams_t.sensor unknown, or a config's range/clip pair */
  FF_ERR_COUNT
} ffError_t;

/** One sample (100 Hz for ffCoreStep, 1 kHz for ffCoreWatch), already converted to fixed point by the adapter. */
typedef struct {
  int32_t accQ16[3];   /* Q16.16 g, body x/y/z, saturated at the sensor's range (16 or 24 g) */
  int32_t gyroQ16[3];  /* Q16.16 deg/s, body x/y/z, saturated at +-2000 deg/s */
  int32_t rollQ16;     /* Q16.16 deg, estimator roll */
  int32_t pitchQ16;    /* Q16.16 deg, estimator pitch, legacy frame (nose up > 0) */
  uint32_t tick;       /* 100 Hz sample counter; must advance by exactly 1 per step (mod 2^32) */
  uint8_t cmd;         /* ffCmd_t */
  bool valid;          /* false: the adapter rejected the sample (NaN/inf) -> abort */
  uint32_t dtUs;       /* us of real time since the previous step; 0: the nominal FF_TICK_US;
                          else saturated to [FF_DT_MIN_US, FF_DT_MAX_US] */
} ffInput_t;

/** Everything the caller acts on or logs, for one tick. */
typedef struct {
  uint8_t phase;              /* ffPhase_t */
  uint8_t mode;               /* ffMode_t */
  uint8_t abortReason;        /* ffAbort_t, FF_ABORT_NONE unless phase is abort */
  int32_t setpointPitchQ16;   /* Q16.16 deg, setpoint frame (negative flies forward); mode ATTITUDE */
  uint16_t setpointThrust;    /* thrust command 0..65535; mode ATTITUDE */
  uint16_t motorRatio[4];     /* UQ0.16 of full motor thrust (65535 = full), M1..M4; mode MOTORS */
  uint16_t flapThrust;        /* UQ0.16 of full thrust commanded to the rear pair (log) */
  uint32_t impactTick;        /* tick at which the impact was detected, 0 if none yet */
  int32_t detectQ16;          /* Q16.16 g, impact detector signal: deceleration along body x,
                                 max-held over the watched 1 kHz samples since the previous tick */
  int32_t thetaQ16;           /* Q16.16 rad, tracked paper angle theta */
  int32_t thetaRateQ16;       /* Q16.16 rad/s, d(theta)/dt (= -gyro.y in rad/s) */
  int32_t pitchQ16;           /* Q16.16 deg, tracked pitch, legacy frame, not folded at 90 */
  int32_t pTermQ16;           /* Q16.16 N, PD proportional term */
  int32_t dTermQ16;           /* Q16.16 N, PD derivative term */
} ffOutput_t;

/*
 * The fixed-point configuration (ffConfig_t) and the context (ffCore_t) are
 * defined in ff_core_types.h so that this header stays the API; callers treat
 * ffCore_t as opaque storage and never write into it.
 */
#include "ff_core_types.h"

/**
 * Check every field of config against the FF_CFG_* limits (ff_core_types.h).
 * Returns FF_OK or the ffError_t of the first bad field. Off the 100 Hz path.
 */
int ffCoreConfigCheck(const ffConfig_t *config);

/**
 * Validate config and prepare core: derives every coefficient once (off the
 * 100 Hz path) and resets to idle. Returns FF_OK, or the ffError_t naming the
 * first bad field; on error core is left unusable (ffCoreStep keeps motors
 * off and reports FF_ABORT_INPUT).
 */
int ffCoreInit(ffCore_t *core, const ffConfig_t *config);

/** Back to idle with the same config. */
void ffCoreReset(ffCore_t *core);

/**
 * One 100 Hz tick: consume in, fill out (every field, every tick). Never
 * fails; faults end in abort with motors off.
 *
 * Behaviour. Durations are real elapsed time: each step adds its in->dtUs
 * (saturated) to the phase's clock, and a duration of N ticks in the config
 * is N x 10 ms of it (at exactly 100 Hz, N steps).
 *  - START is taken in idle only, with a valid sample; the START step starts
 *    the approach clock at 0. The detector is armed from the START on: a
 *    detection or a clip inside armTicks is the impact like any other
 *    (docs/detector.md: a hit that early is a real wall at a perchable
 *    speed); approachTicks without an impact aborts (approach_timeout).
 *  - Detector (wall hits, not any jolt): the deceleration along body x, i.e.
 *    the running mean of acc.x (0.32 s time constant, runs in idle and
 *    approach, freezes at the impact) minus acc.x, above impactAccQ16 -> impact
 *    on that very sample; so is any acc channel at its clip level (only a
 *    hard hit saturates the accelerometer). Thrust along body z, up or down,
 *    does not count. With the cut watch (ffCoreWatch) on the 1 kHz samples,
 *    the statistic is the largest of the watched samples and this one, and a
 *    watched clip counts: the step confirms what the watch cut.
 *  - impact lasts exactly one tick, then flip; both with motors off. Pitch is
 *    tracked from the impact on by integrating -gyro.y x dtUs from the
 *    previous tick's estimator pitch (valid past 90 deg); theta = 90 + pitch -
 *    legAngle. A gyro.y at its clip limit on any tick after the impact makes the tracked
 *    pitch unknown: sensor_clipped at once (it never drives the flap).
 *  - flip (strategy flip): perched once settled (|rate| < perchRate,
 *    |theta - thetaRef| < perchBand, and held: | |acc| - 1 g | below
 *    FF_PERCH_ACC_TOL_Q16, so a vehicle falling off the wall is not perched)
 *    for perchHoldTicks without a break;
 *    flip (strategy flip-and-flap): flap on the first d(theta)/dt > 0 after
 *    the rate was below -flapArmRate (flipping up, so noise around zero cannot
 *    trigger it). flipTimeoutTicks in the flip aborts (flip_timeout).
 *  - flap: M2 = M3 = the PD fraction, M1 = M4 = 0; perched when settled as
 *    above; flapTimeoutTicks in the flap aborts (flap_timeout).
 *  - In any active phase (approach, impact, flip, flap), in this order: an
 *    invalid sample (in->valid false, |roll| or |pitch| > 180 deg) -> input;
 *    a tick other than the previous + 1 (mod 2^32; the first step after
 *    init/reset takes any tick) -> tick; any one IMU channel bit-identical
 *    to its previous valid sample for stuckTicks samples -> sensor_stuck; an
 *    IMU channel at its clip limit for clipTicks samples -> sensor_clipped;
 *    FF_CMD_STOP -> stop. In idle these are counted but change nothing.
 *  - perched and abort are terminal: START and STOP are ignored until
 *    ffCoreReset.
 *  - acc/gyro beyond the sensor's range are saturated to it (a caller may
 *    bypass the adapter); a channel at or above its clip level (config
 *    accClipQ16/gyroClipQ16, below the range) counts as clipped.
 */
void ffCoreStep(ffCore_t *core, const ffInput_t *in, ffOutput_t *out);

/**
 * The cut watch: the detector on one 1 kHz sample, between the 100 Hz steps
 * (in->tick and in->cmd are not used). Returns true when the motors must be
 * cut now: the approach saw the impact (the deceleration above impactAccQ16,
 * or an acc channel at its clip level) on this or an earlier sample since the
 * previous ffCoreStep, which then confirms it (impact, motors off). Also true
 * for a NULL or unusable core (ffCoreStep keeps those off too). Invalid
 * samples are skipped (the step judges its own sample). Holds the largest
 * statistic for the next step (ffOutput_t.detectQ16). Off the approach it
 * returns false: the step's output governs.
 */
bool ffCoreWatch(ffCore_t *core, const ffInput_t *in);

/** Short, static, NUL-terminated names (for consoles and logs). */
const char *ffPhaseName(int phase);
const char *ffAbortName(int reason);
const char *ffErrorName(int error);

#endif /* FF_CORE_H */
