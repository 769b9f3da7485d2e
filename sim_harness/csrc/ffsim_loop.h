/**
 * The closed loop in C (sim_harness/trial/loop.py drives it and documents it): the multilink plant
 * integrated with fine/coarse substeps, the IMU at 1 kHz, the estimator at 250 Hz, the C core at
 * 100 Hz through ffAdapterSampleFromSi, its command held for the 10 ms tick (cut at once by the
 * cut watch on the 1 kHz samples when cfg->cutWatch), first-order motors.
 */
#ifndef FFSIM_LOOP_H
#define FFSIM_LOOP_H

#include "ff_adapter.h"
#include "ff_core.h"
#include "ffsim.h"
#include "ffsim_imu.h"

/* Columns of the 1 kHz record (plant truth + what the firmware sees). */
enum {
  FFSIM_R_T = 0, FFSIM_R_ACCX, FFSIM_R_ACCY, FFSIM_R_ACCZ, FFSIM_R_GYROX, FFSIM_R_GYROY, FFSIM_R_GYROZ,
  FFSIM_R_ESTPITCH, FFSIM_R_X, FFSIM_R_Z, FFSIM_R_PHI, FFSIM_R_A1, FFSIM_R_A2, FFSIM_R_A3, FFSIM_R_A4,
  FFSIM_R_PHID, FFSIM_R_THETA, FFSIM_R_FOOTH, FFSIM_R_FN, FFSIM_R_FT, FFSIM_R_DEMAND, FFSIM_R_BODYFN,
  FFSIM_R_HELD, FFSIM_R_F1, FFSIM_R_F2, FFSIM_R_F3, FFSIM_R_F4, FFSIM_R_ENERGY, FFSIM_R_EXTWORK,
  FFSIM_R_HOLD, FFSIM_R_POWER, FFSIM_R_TRUEACCX, FFSIM_R_TRUEACCZ, FFSIM_R_UPPER, FFSIM_R_VX, FFSIM_R_VZ,
  FFSIM_R_SLIDE, /* total distance the held foot has slid along the wall [m] */
  FFSIM_R_E, /* the thigh's extension [m] */
  FFSIM_R_CAP, /* what the magnet holds now [N] (ffsimMagnetCapacity) */
  FFSIM_R_COUNT
};

/* Columns of the 100 Hz core record. */
enum {
  FFSIM_C_T = 0, FFSIM_C_PHASE, FFSIM_C_MODE, FFSIM_C_ABORT, FFSIM_C_M1, FFSIM_C_M2, FFSIM_C_M3, FFSIM_C_M4,
  FFSIM_C_SPTHRUST, FFSIM_C_SPPITCH, FFSIM_C_FLAP, FFSIM_C_IMPACTTICK, FFSIM_C_DETECT, FFSIM_C_THETA,
  FFSIM_C_THETARATE, FFSIM_C_PITCH, FFSIM_C_PTERM, FFSIM_C_DTERM, FFSIM_C_VALID,
  FFSIM_C_COUNT
};

typedef struct {
  double dtCoarse_s, dtFine_s;  /* plant steps away from / near contact [s] */
  double fineGap_m;             /* foot or body closer than this to the wall -> fine steps [m] */
  double fineAfterCatch_s;      /* fine steps this long after the foot is caught [s] */
  double motorTauUp_s;          /* first-order motor lag while a rotor's thrust rises [s] */
  double motorTauDown_s;        /* ... and while it falls (the spin-down after the cut) [s] */
  int thrustMap;                /* 0 linear (thrustMax_N per motor), 1 Foerster 2015 quadratic */
  double thrustMax_N;           /* linear map: thrust at ratio 1 [N] */
  double minRatio;              /* linear map: ratios below give no thrust */
  double thrustScale;           /* battery state multiplier */
  double powerFull_W;           /* electrical power of one motor at thrustMax_N [W] */
  /* Approach: the firmware's attitude PID (controller_pid), angle [deg] -> rate [deg/s] -> int16. */
  double attKp, attKi, attILimit;           /* angle loop: [1/s], [1/s^2], integral limit [deg s] */
  double rateKp, rateKi, rateKd, rateILimit; /* rate loop: per deg/s, per deg, per deg/s^2; limit [deg] */
  double attDt_s;                           /* the attitude loop's period [s] */
  double dragC_kgpm;            /* approach air drag along the flight: F = -c (v.d)|v.d| [kg/m] */
  double flightDir[2];          /* unit flight direction d, world X/Z */
  double energyTol_J;           /* energy less input work above its lowest so far by this -> diverged [J] */
  double energyTolRel;          /* ... plus this fraction of the CoM's kinetic energy (a long fall's scale) */
  int cutWatch;                 /* 1: the cut watch (ffCoreWatch) on every 1 kHz IMU sample cuts the motors */
} ffsimLoopConfig_t;

typedef struct {
  ffsimPlant_t plant;
  ffsimImu_t imu;
  double motorF_N[4];     /* lagged rotor thrusts [N] */
  double motorCmd[4];     /* held motor ratios 0..1 */
  double hold;            /* lagged approach steady-flight fraction 0..1 */
  double holdCmd;
  double approachRatio;   /* last attitude-mode thrust command 0..1 */
  double t_s;
  double tCaught_s;
  double energyLow_J;     /* lowest mechanical energy less input work so far [J] */
  double extWork_J;
  double elecEnergy_J;    /* electrical energy after the detected impact [J] */
  uint32_t tick;
  int diverged;           /* 1 non-finite, 2 runaway state, 3 energy gain */
  int impactSeen;
  int catches, releases;
  double firstCatch_s, firstRelease_s;
  double divergeT_s;
  double motorDt, motorKUp, motorKDown; /* cached lag factors (rising, falling) for the last step size */
  double rotorWorkAfterContact_J; /* work of the rotors' thrust on the chain from the first catch on [J] */
  long fineSteps, coarseSteps; /* plant steps taken, by size */
  int upperMs;            /* a body corner touched above the held foot during the last millisecond */
  double peakDemand_N;    /* largest magnet demand seen at any step [N] */
  double spPitch_deg;     /* the core's attitude-mode pitch setpoint (setpoint frame, nose up +) [deg] */
  double attInteg, rateInteg, ratePrevErr; /* attitude PID state */
  double attNext_s;       /* next attitude-loop update [s] */
  double startZ_m;        /* body CoM height at the start [m] */
  double catchQ[3], catchV[2]; /* X, Z, pitch and CoM velocity just before the first catch */
  double prevQ[3], prevV[2];
  double cutT_s;          /* when the cut watch cut the motors [s], -1 if it did not */
} ffsimLoop_t;

/**
 * Run ticks [tick0, tick0 + nTicks) of the loop from sim's state; rows go to rec (1 kHz, 10 per
 * tick, FFSIM_R_COUNT columns) and coreRec (one per tick, FFSIM_C_COUNT columns). Stops early when
 * the run diverges. Returns the number of ticks run.
 */
int ffsimLoopRun(ffsimLoop_t *sim, const double *p, const ffsimLoopConfig_t *cfg, const ffsimImuConfig_t *imuCfg,
                 ffCore_t *core, int nTicks, double *rec, double *coreRec);

void ffsimLoopInit(ffsimLoop_t *sim, const double *p, const double q[FFSIM_NQ], const double qd[FFSIM_NQ],
                   const ffsimImuConfig_t *imuCfg, uint64_t seed);

/** Thrust of one rotor for a command ratio 0..1 under cfg's map [N]. */
double ffsimMotorThrust(const ffsimLoopConfig_t *cfg, double ratio);
/** One first-order lag step of a rotor's thrust f_N towards target_N, with the factor of its direction. */
double ffsimMotorLag(double f_N, double target_N, double kUp, double kDown);
/** Electrical power of one rotor at thrust_N [W]. */
double ffsimMotorPower(const ffsimLoopConfig_t *cfg, double thrust_N);
/**
 * One core tick on the IMU's current sample (start command on tick 0): fills the core record row c
 * and the held motor command (ratios, approach-hold flag, approach thrust ratio). Returns 1 once
 * the core has detected the impact.
 */
int ffsimCoreTick(ffCore_t *core, const ffsimImu_t *imu, uint32_t tick, double t_s, double motorCmd[4],
                  double *holdCmd, double *approachRatio, double *c);

/**
 * The cut watch on the IMU's latest 1 kHz sample (the firmware's controller hook): when it answers
 * cut, every motor command goes to 0 at once (the approach's attitude loop included). Returns 1 then.
 */
int ffsimCoreWatch(ffCore_t *core, const ffsimImu_t *imu, double motorCmd[4], double *holdCmd);

/** The closed loop on the paper's simplified plant (csrc/simplified.c), vertical wall. */
typedef struct {
  ffsimImu_t imu;
  double x[6];            /* ffsimSimplifiedAdvance state */
  double plantParams[6];  /* its params: m, L0, k, b, g, Iyy */
  int variant;            /* 0 consistent, 1 paper */
  double theta0_rad, v0_mps; /* impact state is set from these at contactT_s */
  double pitch0_rad;      /* approach pitch [rad] */
  double contactT_s;      /* the foot touches at this time [s] */
  double adhesion_N;      /* pull-off capacity [N] */
  double motorF_N[4], motorCmd[4], hold, holdCmd, approachRatio;
  double vPrev[2];        /* CoM velocity at the previous millisecond [m/s] */
  double t_s, elecEnergy_J;
  uint32_t tick;
  int inContact, detached, landed, impactSeen, diverged, upper;
  double detachT_s, landT_s, landRate_radps;
  double cutT_s;          /* when the cut watch cut the motors [s], -1 if it did not */
} ffsimSimpLoop_t;

int ffsimSimplifiedLoopRun(ffsimSimpLoop_t *sim, const ffsimLoopConfig_t *cfg, const ffsimImuConfig_t *imuCfg,
                           ffCore_t *core, int nTicks, double *rec, double *coreRec);

#endif /* FFSIM_LOOP_H */
