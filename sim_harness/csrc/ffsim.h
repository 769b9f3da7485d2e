/**
 * flipflap simulation in C: the multilink plant (multilink.c), the IMU, motor and estimator models
 * and the closed loop with the core (loop.c). Doubles throughout: this is the plant side, not the
 * firmware. The numpy reference of the same equations is sim_harness/plants/multilink.py; the parameter
 * vector layout is multilink.PARAM_NAMES (ffsimParamIndex checks it).
 */
#ifndef FFSIM_H
#define FFSIM_H

#include <stdint.h>

#define FFSIM_NQ 8
#define FFSIM_QE 7 /* the thigh's extension e [m] in q, last so the others keep their index */

/* Indices into the flat parameter vector (same order as multilink.PARAM_NAMES). */
enum {
  FFSIM_P_M0 = 0,   /* link masses [kg], body first, 5 entries */
  FFSIM_P_I0 = 5,   /* link pitch inertias about their CoM [kg m^2], 5 */
  FFSIM_P_L1 = 10,  /* leg link lengths [m], 4 */
  FFSIM_P_K1 = 14,  /* joint stiffness [N m/rad], 4 */
  FFSIM_P_B1 = 18,  /* joint damping [N m s/rad], 4 */
  FFSIM_P_R1 = 22,  /* joint rest angles [rad], 4 */
  FFSIM_P_MOUNTX = 26, FFSIM_P_MOUNTZ, FFSIM_P_BODYL, FFSIM_P_BODYH,
  FFSIM_P_KN, FFSIM_P_DN, FFSIM_P_DS, FFSIM_P_HOLDDN, FFSIM_P_HOLDKS, FFSIM_P_ADHESION,
  FFSIM_P_CAPTURE, FFSIM_P_BODYMU, FFSIM_P_LAWHELD, FFSIM_P_ALPHA, FFSIM_P_G,
  FFSIM_P_ROTORX, FFSIM_P_PAPERTORQUE, FFSIM_P_LEGLENGTH, FFSIM_P_BODYDN, FFSIM_P_MAGFALLOFF, FFSIM_P_MAGPEEL,
  FFSIM_P_FOOTMU, /* held foot's Coulomb friction coefficient (INFINITY: no limit) */
  FFSIM_P_KTHIGH, FFSIM_P_BTHIGH, /* the thigh's axial spring [N/m] and damper [N s/m] */
  FFSIM_P_BODYCONTACT, /* 1: the body's corners meet the wall; 0: they pass through (the paper's model) */
  FFSIM_NPARAMS
};

/** Inputs held over a plant step. */
typedef struct {
  double thrust_N[4];    /* rotor thrusts M1..M4 [N], along body z */
  double dragForce_N[2]; /* approach air drag at the body CoM, world X/Z [N] (zero from the first catch) */
} ffsimInput_t;

/** The plant's continuous and discrete state plus the outputs of its last step. */
typedef struct {
  double q[FFSIM_NQ];   /* X [m], Z [m], body pitch [rad], joint angles a1..a4 [rad], thigh extension e [m] */
  double qd[FFSIM_NQ];  /* their rates */
  double accBody_mps2[2]; /* body CoM acceleration over the last step, world [m/s^2] */
  int held;             /* foot held by the magnet (printed law: within capture range) */
  int armed;            /* may be caught again (has left the wall plane since a pull-off) */
  double anchorS_m;     /* along-wall coordinate where the foot was caught [m] */
  /* outputs of the last force evaluation */
  double footH_m, footHd_mps, footS_m; /* foot height over the wall, its rate, along-wall position */
  double footFn_N;      /* wall normal force on the foot the last step applied, + pushes away [N] */
  double footFt_N;      /* wall shear force on the foot along t [N] */
  double footSd_mps;    /* foot along-wall rate at the step's start [m/s] */
  double footDnImp, footDsImp; /* implicit normal / shear coefficients of the last step [N s/m] */
  int footSat;          /* this step holds the magnet's pull at its capacity */
  int footSlip;         /* this step slides the held foot: its shear is slipFt_N, the anchor follows */
  double slipFt_N;      /* the sliding shear on the foot along t, +-mu N [N] */
  double footSdEnd_mps; /* foot along-wall rate at the step's end [m/s] */
  double slide_m;       /* total distance the held foot's anchor has slid along the wall [m] */
  double demand_N;      /* pull the swing asks of the magnet in the last step: max(0, -footFn) of its
                         * first pass, the foot stuck and held (above the capacity when saturated) [N] */
  double bodyFn_N;      /* wall normal force on the body corners [N] */
  int upperTouch;       /* with the foot held, a body corner touched on the flipped-up side (above the foot) */
  double bodyMinH_m;    /* lowest body corner height over the wall plane [m] */
  double bodyMinHd_mps; /* its rate [m/s] (< 0 closing) */
  double extPower_W;    /* power of thrust and hold inputs at the end of the step [W] */
} ffsimPlant_t;

int ffsimParamIndex(const char *name);
void ffsimMassMatrix(const double *p, const double q[FFSIM_NQ], double m[FFSIM_NQ * FFSIM_NQ]);
void ffsimBiasForces(const double *p, const double q[FFSIM_NQ], const double qd[FFSIM_NQ], double c[FFSIM_NQ]);
void ffsimGravityForces(const double *p, const double q[FFSIM_NQ], double g[FFSIM_NQ]);
/** f = Q - c and the damping matrix D (dampers, joint and contact) at the plant's state and contact mode. */
void ffsimForces(const double *p, ffsimPlant_t *x, const ffsimInput_t *u, double f[FFSIM_NQ],
                 double d[FFSIM_NQ * FFSIM_NQ]);
/** One semi-implicit step of dt [s]; returns 0, 1 (foot caught) or 2 (foot released). */
int ffsimPlantStep(ffsimPlant_t *x, const double *p, const ffsimInput_t *u, double dt);
/** Mechanical energy: kinetic + gravitational + joint and thigh springs + contact springs [J]. */
double ffsimEnergy(const double *p, const ffsimPlant_t *x);
/** The paper's theta [rad]: wall up -> leg line (foot -> body CoM), towards the wall normal. */
double ffsimThetaWall(const double *p, const double q[FFSIM_NQ]);
double ffsimMagnetCapacity(const double *p, const ffsimPlant_t *x);

#endif /* FFSIM_H */
