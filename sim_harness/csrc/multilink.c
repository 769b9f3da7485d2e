/*
 * The multilink planar plant: the equations of sim_harness/plants/multilink.py (read its docstring for the
 * frames, the contact/adhesion law and the integrator), written for speed. A point on the chain is
 * the body CoM plus segments l_s u(psi_k + off_s), psi_0 = body angle, psi_k = psi_0 + a1 + .. + ak;
 * thigh A's segment (k = 1) is l1 + e long, e = q[FFSIM_QE] the thigh's slide at j1.
 */
#include <math.h>
#include <string.h>

#include "ffsim.h"

#define NQ FFSIM_NQ

static const char *const paramNames[FFSIM_NPARAMS] = {
    "m0", "m1", "m2", "m3", "m4", "i0", "i1", "i2", "i3", "i4", "l1", "l2", "l3", "l4",
    "k1", "k2", "k3", "k4", "b1", "b2", "b3", "b4", "r1", "r2", "r3", "r4",
    "mountX", "mountZ", "bodyL", "bodyH", "kn", "dn", "ds", "holdDn", "holdKs", "adhesion",
    "capture", "bodyMu", "lawHeld", "alphaRad", "g", "rotorX", "paperTorque", "legLength", "bodyDn", "magFalloff", "magPeel",
    "footMu", "kThigh", "bThigh", "bodyContact"};

int ffsimParamIndex(const char *name) {
  for (int i = 0; i < FFSIM_NPARAMS; i++) {
    if (strcmp(name, paramNames[i]) == 0) {
      return i;
    }
  }
  return -1;
}

/* Segment i: the vector (lc, ls) in the frame of link k (lc along the link, ls across it). */
typedef struct {
  int n;
  int k[6];
  double lc[6];
  double ls[6];
} segs_t;

typedef struct {
  double psi[5];
  double w[5];
  double c[5];
  double s[5];
  double e, ed; /* the thigh's extension [m] and its rate [m/s] */
} chain_t;

static void chainInit(const double q[NQ], const double qd[NQ], chain_t *ch) {
  ch->psi[0] = q[2];
  ch->w[0] = qd ? qd[2] : 0.0;
  for (int k = 1; k < 5; k++) {
    ch->psi[k] = ch->psi[k - 1] + q[2 + k];
    ch->w[k] = ch->w[k - 1] + (qd ? qd[2 + k] : 0.0);
  }
  for (int k = 0; k < 5; k++) {
    ch->c[k] = cos(ch->psi[k]);
    ch->s[k] = sin(ch->psi[k]);
  }
  ch->e = q[FFSIM_QE];
  ch->ed = qd ? qd[FFSIM_QE] : 0.0;
}

static void segsBody(segs_t *sg, double bx, double bz) {
  sg->n = 1;
  sg->k[0] = 0;
  sg->lc[0] = bx;
  sg->ls[0] = bz;
}

/* which: 0 = body CoM, 1..4 = leg link CoM, 5 = foot tip. */
static void segsChain(const double *p, int which, segs_t *sg) {
  if (which == 0) {
    sg->n = 0;
    return;
  }
  segsBody(sg, p[FFSIM_P_MOUNTX], p[FFSIM_P_MOUNTZ]);
  int full = which == 5 ? 4 : which - 1;
  for (int k = 1; k <= full; k++) {
    sg->k[sg->n] = k;
    sg->lc[sg->n] = p[FFSIM_P_L1 + k - 1];
    sg->ls[sg->n] = 0.0;
    sg->n++;
  }
  if (which < 5) {
    sg->k[sg->n] = which;
    sg->lc[sg->n] = 0.5 * p[FFSIM_P_L1 + which - 1];
    sg->ls[sg->n] = 0.0;
    sg->n++;
  }
}

/* Position, velocity, Jacobian (row-major 2 x NQ) and bias acceleration of a chain point. */
static void pointKin(const double q[NQ], const double qd[NQ], const chain_t *ch, const segs_t *sg,
                     double pos[2], double vel[2], double jac[2 * NQ], double accBias[2]) {
  memset(jac, 0, sizeof(double) * 2 * NQ);
  jac[0] = 1.0;
  jac[NQ + 1] = 1.0;
  pos[0] = q[0];
  pos[1] = q[1];
  accBias[0] = accBias[1] = 0.0;
  for (int i = 0; i < sg->n; i++) {
    int k = sg->k[i];
    double lc = sg->lc[i];
    if (k == 1) {
      /* The slide at j1: the distal chain moves by e u(psi_1) (multilink.py point_kin). */
      lc += ch->e;
      jac[FFSIM_QE] += ch->c[1];
      jac[NQ + FFSIM_QE] += ch->s[1];
      double cor = 2.0 * ch->ed * ch->w[1];
      accBias[0] -= cor * ch->s[1];
      accBias[1] += cor * ch->c[1];
    }
    /* The segment in world axes: R(psi_k) (lc, ls). */
    double vx = lc * ch->c[k] - sg->ls[i] * ch->s[k];
    double vz = lc * ch->s[k] + sg->ls[i] * ch->c[k];
    pos[0] += vx;
    pos[1] += vz;
    for (int col = 2; col <= 2 + k; col++) {
      jac[col] -= vz;
      jac[NQ + col] += vx;
    }
    double w2 = ch->w[k] * ch->w[k];
    accBias[0] -= w2 * vx;
    accBias[1] -= w2 * vz;
  }
  if (vel) {
    vel[0] = vel[1] = 0.0;
    for (int col = 0; col < NQ; col++) {
      vel[0] += jac[col] * qd[col];
      vel[1] += jac[NQ + col] * qd[col];
    }
  }
}

/*
 * A chain point built segment by segment: pointKin's sums, accumulated along the chain so that one
 * pass from the body out gives every link's CoM and the foot tip (the same operations in the same
 * order as pointKin over segsChain's segments, so the same bits).
 */
typedef struct {
  double pos[2];
  double jac[2 * NQ];
  double bias[2];
} chainPt_t;

static void ptInit(chainPt_t *pt, const double q[NQ]) {
  memset(pt->jac, 0, sizeof(pt->jac));
  pt->jac[0] = 1.0;
  pt->jac[NQ + 1] = 1.0;
  pt->pos[0] = q[0];
  pt->pos[1] = q[1];
  pt->bias[0] = pt->bias[1] = 0.0;
}

static void ptAddSegment(chainPt_t *pt, const chain_t *ch, int k, double lc, double ls) {
  if (k == 1) {
    lc += ch->e;
    pt->jac[FFSIM_QE] += ch->c[1];
    pt->jac[NQ + FFSIM_QE] += ch->s[1];
    double cor = 2.0 * ch->ed * ch->w[1];
    pt->bias[0] -= cor * ch->s[1];
    pt->bias[1] += cor * ch->c[1];
  }
  double vx = lc * ch->c[k] - ls * ch->s[k];
  double vz = lc * ch->s[k] + ls * ch->c[k];
  pt->pos[0] += vx;
  pt->pos[1] += vz;
  for (int col = 2; col <= 2 + k; col++) {
    pt->jac[col] -= vz;
    pt->jac[NQ + col] += vx;
  }
  double w2 = ch->w[k] * ch->w[k];
  pt->bias[0] -= w2 * vx;
  pt->bias[1] -= w2 * vz;
}

/* The point's velocity J qd, summed as pointKin sums it. */
static void ptVelocity(const chainPt_t *pt, const double qd[NQ], double vel[2]) {
  vel[0] = vel[1] = 0.0;
  for (int col = 0; col < NQ; col++) {
    vel[0] += pt->jac[col] * qd[col];
    vel[1] += pt->jac[NQ + col] * qd[col];
  }
}

/* out += J^T F for a 2 x NQ Jacobian. */
static void addJtF(const double jac[2 * NQ], double fx, double fz, double out[NQ]) {
  for (int col = 0; col < NQ; col++) {
    out[col] += jac[col] * fx + jac[NQ + col] * fz;
  }
}

/* D += J^T (c n n^T) J as the outer product of r = J^T n. */
static void addDamp(const double jac[2 * NQ], double nx, double nz, double c, double d[NQ * NQ]) {
  double r[NQ];
  for (int col = 0; col < NQ; col++) {
    r[col] = jac[col] * nx + jac[NQ + col] * nz;
  }
  for (int i = 0; i < NQ; i++) {
    for (int j = 0; j < NQ; j++) {
      d[i * NQ + j] += c * r[i] * r[j];
    }
  }
}

/* Mass matrix (when m is not NULL), c (moved to the left side) and gravity force in one pass. */
/* The rates come in through ch (chainInit with qd). */
/* One link's share of the mass matrix (when m is not NULL), c and the gravity force, at its CoM pt. */
static void linkAccumulate(const double *p, int j, const chainPt_t *pt, double m[NQ * NQ], double c[NQ],
                           double g[NQ]) {
  const double *jac = pt->jac;
  double mass = p[FFSIM_P_M0 + j];
  addJtF(jac, mass * pt->bias[0], mass * pt->bias[1], c);
  addJtF(jac, 0.0, -mass * p[FFSIM_P_G], g);
  if (!m) {
    return;
  }
  double inertia = p[FFSIM_P_I0 + j];
  /* Only columns 0, 1, 2..2+j and, distal to the slide (j >= 1), e are non-zero for link j; the
   * link's rotational inertia goes on the rotation columns 2..2+j only. */
  int last = 2 + j;
  int cols[NQ], n = 0;
  for (int a = 0; a <= last; a++) {
    cols[n++] = a;
  }
  if (j >= 1) {
    cols[n++] = FFSIM_QE;
  }
  for (int ia = 0; ia < n; ia++) {
    int a = cols[ia];
    for (int ib = ia; ib < n; ib++) {
      int b = cols[ib];
      double v = mass * (jac[a] * jac[b] + jac[NQ + a] * jac[NQ + b]);
      if (a >= 2 && b <= last) {
        v += inertia;
      }
      m[a * NQ + b] += v;
    }
  }
}

/* Mass matrix (when m is not NULL), c (moved to the left side) and gravity force in one pass from
 * the body out; the rates come in through ch (chainInit with qd). foot (when not NULL) gets the
 * foot tip, which the same pass reaches last. */
static void linkTermsCh(const double *p, const double q[NQ], const chain_t *ch, double m[NQ * NQ], double c[NQ],
                        double g[NQ], chainPt_t *foot) {
  if (m) {
    memset(m, 0, sizeof(double) * NQ * NQ);
  }
  memset(c, 0, sizeof(double) * NQ);
  memset(g, 0, sizeof(double) * NQ);
  chainPt_t joint, com;
  ptInit(&joint, q);
  linkAccumulate(p, 0, &joint, m, c, g);
  ptAddSegment(&joint, ch, 0, p[FFSIM_P_MOUNTX], p[FFSIM_P_MOUNTZ]);
  for (int j = 1; j < 5; j++) {
    double l = p[FFSIM_P_L1 + j - 1];
    com = joint;
    ptAddSegment(&com, ch, j, 0.5 * l, 0.0);
    linkAccumulate(p, j, &com, m, c, g);
    ptAddSegment(&joint, ch, j, l, 0.0);
  }
  if (foot) {
    *foot = joint;
  }
  if (m) {
    for (int a = 0; a < NQ; a++) {
      for (int b = 0; b < a; b++) {
        m[a * NQ + b] = m[b * NQ + a];
      }
    }
  }
}

static void massMatrixCh(const double *p, const double q[NQ], const chain_t *ch, double m[NQ * NQ]) {
  double c[NQ], g[NQ];
  linkTermsCh(p, q, ch, m, c, g, NULL);
}

void ffsimMassMatrix(const double *p, const double q[NQ], double m[NQ * NQ]) {
  chain_t ch;
  chainInit(q, NULL, &ch);
  massMatrixCh(p, q, &ch, m);
}

void ffsimBiasForces(const double *p, const double q[NQ], const double qd[NQ], double c[NQ]) {
  chain_t ch;
  double g[NQ];
  chainInit(q, qd, &ch);
  linkTermsCh(p, q, &ch, NULL, c, g, NULL);
}

void ffsimGravityForces(const double *p, const double q[NQ], double g[NQ]) {
  chain_t ch;
  double c[NQ], qd[NQ] = {0};
  chainInit(q, qd, &ch);
  linkTermsCh(p, q, &ch, NULL, c, g, NULL);
}

/* The held contact's stretch at which its spring holds the full attraction [m] (multilink.py
 * touch_stretch_m): up to it the foot touches the wall. */
static double touchStretch(const double *p) {
  return p[FFSIM_P_KN] > 0.0 ? p[FFSIM_P_ADHESION] / p[FFSIM_P_KN] : 0.0;
}

/* The held foot's real separation from the wall at height h [m] (multilink.py magnet_gap_m). */
static double magnetGap(const double *p, double h) {
  double g = h - touchStretch(p);
  return g > 0.0 ? g : 0.0;
}

/* The magnet's attraction at foot height h [N] (multilink.py magnet_attraction_N). */
static double magnetAttraction(const double *p, double h) {
  double fall = 1.0 + magnetGap(p, h) / p[FFSIM_P_MAGFALLOFF];
  return p[FFSIM_P_ADHESION] / (fall * fall);
}

/* The held magnet's capacity at foot height h under shear ft [N] (multilink.py magnet_capacity_N). */
static double magnetCap(const double *p, double h, double ft) {
  double cap = magnetAttraction(p, h) - p[FFSIM_P_MAGPEEL] * fabs(ft);
  return cap > 0.0 ? cap : 0.0;
}

/* What the magnet holds now [N]: the held law's capacity at the gap and the shear the last step
 * applied, 0 when the foot is free; the printed law's pull within the capture range. */
double ffsimMagnetCapacity(const double *p, const ffsimPlant_t *x) {
  if (p[FFSIM_P_LAWHELD] > 0.5) {
    return x->held ? magnetCap(p, x->footH_m, x->footFt_N) : 0.0;
  }
  return x->footH_m < p[FFSIM_P_CAPTURE] ? p[FFSIM_P_ADHESION] : 0.0;
}

/* The held foot's friction limit mu N, N = max(0, attraction + fn) [N], fn the normal force on the
 * foot, outwards positive: a pull unloads the contact, a push loads it (multilink.py friction_limit_N). */
static double frictionLimit(const double *p, double h, double fn) {
  double mu = p[FFSIM_P_FOOTMU];
  if (isinf(mu)) {
    return INFINITY;
  }
  double n = magnetAttraction(p, h) + fn;
  return mu * (n > 0.0 ? n : 0.0);
}

/*
 * d collects what the step treats implicitly: the dampers, plus dt times the contact springs (so
 * that M + dt d is the linearly implicit Euler matrix for them; dt = 0 gives the damping alone).
 */
static void forcesCh(const double *p, ffsimPlant_t *x, const ffsimInput_t *u, const chain_t *ch,
                     double f[NQ], double d[NQ * NQ], double fext[NQ], double m[NQ * NQ], double dt,
                     chainPt_t *foot) {
  const double *q = x->q;
  const double *qd = x->qd;
  double c[NQ], g[NQ];
  linkTermsCh(p, q, ch, m, c, g, foot);
  memset(d, 0, sizeof(double) * NQ * NQ);
  memset(fext, 0, sizeof(double) * NQ);
  for (int i = 0; i < NQ; i++) {
    f[i] = g[i] - c[i];
  }
  for (int i = 0; i < 4; i++) {
    f[3 + i] -= p[FFSIM_P_K1 + i] * (q[3 + i] - p[FFSIM_P_R1 + i]) + p[FFSIM_P_B1 + i] * qd[3 + i];
    d[(3 + i) * NQ + 3 + i] += p[FFSIM_P_B1 + i];
  }
  /* The thigh's axial spring-damper (Eq. 2), both implicit (multilink.py: the rigid limit). */
  f[FFSIM_QE] -= p[FFSIM_P_KTHIGH] * q[FFSIM_QE] + p[FFSIM_P_BTHIGH] * qd[FFSIM_QE];
  d[FFSIM_QE * NQ + FFSIM_QE] += p[FFSIM_P_BTHIGH] + dt * p[FFSIM_P_KTHIGH];
  double zbx = -ch->s[0], zbz = ch->c[0];
  double pos[2], vel[2], jac[2 * NQ], ab[2];
  segs_t sg;
  double front = u->thrust_N[0] + u->thrust_N[3];
  double rear = u->thrust_N[1] + u->thrust_N[2];
  if (front != 0.0) {
    segsBody(&sg, p[FFSIM_P_ROTORX], 0.0);
    pointKin(q, qd, ch, &sg, pos, vel, jac, ab);
    addJtF(jac, front * zbx, front * zbz, fext);
  }
  if (p[FFSIM_P_PAPERTORQUE] > 0.5) {
    fext[2] += -0.5 * p[FFSIM_P_LEGLENGTH] * rear;
  } else if (rear != 0.0) {
    segsBody(&sg, -p[FFSIM_P_ROTORX], 0.0);
    pointKin(q, qd, ch, &sg, pos, vel, jac, ab);
    addJtF(jac, rear * zbx, rear * zbz, fext);
  }
  fext[0] += u->dragForce_N[0];
  fext[1] += u->dragForce_N[1];
  for (int i = 0; i < NQ; i++) {
    f[i] += fext[i];
  }

  double alpha = p[FFSIM_P_ALPHA];
  double nx = -cos(alpha), nz = sin(alpha);
  double tx = sin(alpha), tz = cos(alpha);
  double kn = p[FFSIM_P_KN], adhesion = p[FFSIM_P_ADHESION];
  ptVelocity(foot, qd, vel);
  double h = foot->pos[0] * nx + foot->pos[1] * nz, hd = vel[0] * nx + vel[1] * nz;
  double s = foot->pos[0] * tx + foot->pos[1] * tz, sd = vel[0] * tx + vel[1] * tz;
  double fn = 0.0, ft = 0.0, dnImp = 0.0, dsImp = 0.0;
  if (p[FFSIM_P_LAWHELD] > 0.5) {
    if (x->held) {
      fn = -(kn * h + p[FFSIM_P_HOLDDN] * hd);
      if (x->footSlip) {
        ft = x->slipFt_N; /* Coulomb: the friction limit, explicit (no stick spring or damper) */
      } else {
        ft = -(p[FFSIM_P_HOLDKS] * (s - x->anchorS_m) + p[FFSIM_P_DS] * sd);
        dsImp = p[FFSIM_P_DS] + dt * p[FFSIM_P_HOLDKS];
      }
      double cap = magnetCap(p, h, ft);
      /* Saturated from the start when the spring's stretch alone asks more than the capacity; the
       * damper's share is left to the implicit step (multilink.py forces). */
      if (kn * h > cap || x->footSat) {
        fn = -cap;
      } else {
        dnImp = p[FFSIM_P_HOLDDN] + dt * kn;
      }
    }
  } else if (h <= 0.0) {
    fn = -(kn * h + p[FFSIM_P_DN] * hd);
    ft = -p[FFSIM_P_DS] * sd;
    dsImp = p[FFSIM_P_DS];
    if (fn < -adhesion) {
      fn = -adhesion;
    } else {
      dnImp = p[FFSIM_P_DN] + dt * kn;
    }
  } else if (h < p[FFSIM_P_CAPTURE]) {
    fn = -adhesion;
  }
  addJtF(foot->jac, fn * nx + ft * tx, fn * nz + ft * tz, f);
  if (dnImp > 0.0) {
    addDamp(foot->jac, nx, nz, dnImp, d);
  }
  if (dsImp > 0.0) {
    addDamp(foot->jac, tx, tz, dsImp, d);
  }
  x->footH_m = h;
  x->footHd_mps = hd;
  x->footS_m = s;
  x->footSd_mps = sd;
  x->footFn_N = fn;
  x->footFt_N = ft;
  x->footDnImp = dnImp;
  x->footDsImp = dsImp;
  double footX = foot->pos[0], footZ = foot->pos[1];

  double hx = 0.5 * p[FFSIM_P_BODYL], hz = 0.5 * p[FFSIM_P_BODYH];
  const double corners[4][2] = {{hx, -hz}, {hx, hz}, {-hx, hz}, {-hx, -hz}};
  x->bodyFn_N = 0.0;
  x->upperTouch = 0;
  x->bodyMinH_m = INFINITY;
  for (int i = 0; i < 4; i++) {
    /* Height first (cheap); the Jacobian only for a corner in the wall. */
    double cx = q[0] + corners[i][0] * ch->c[0] - corners[i][1] * ch->s[0];
    double cz = q[1] + corners[i][0] * ch->s[0] + corners[i][1] * ch->c[0];
    double bh = cx * nx + cz * nz;
    if (bh < x->bodyMinH_m && p[FFSIM_P_BODYCONTACT] > 0.5) {
      x->bodyMinH_m = bh;
      /* Its normal rate: v_CoM + omega x r, r = (cx - X, cz - Z). */
      double w = qd[2];
      x->bodyMinHd_mps = (qd[0] - w * (cz - q[1])) * nx + (qd[1] + w * (cx - q[0])) * nz;
    }
    if (bh < 0.0 && p[FFSIM_P_BODYCONTACT] > 0.5) {
      segsBody(&sg, corners[i][0], corners[i][1]);
      pointKin(q, qd, ch, &sg, pos, vel, jac, ab);
      double fnc = -(kn * bh + p[FFSIM_P_BODYDN] * (vel[0] * nx + vel[1] * nz));
      if (fnc > 0.0) {
        double vs = vel[0] * tx + vel[1] * tz;
        double ftc = -p[FFSIM_P_BODYMU] * fnc * tanh(vs / 1e-3);
        addJtF(jac, fnc * nx + ftc * tx, fnc * nz + ftc * tz, f);
        addDamp(jac, nx, nz, p[FFSIM_P_BODYDN] + dt * kn, d);
        x->bodyFn_N += fnc;
        if (x->held && (q[0] - footX) * tx + (q[1] - footZ) * tz > 0.0) {
          x->upperTouch = 1;
        }
      }
    }
  }
}

void ffsimForces(const double *p, ffsimPlant_t *x, const ffsimInput_t *u, double f[NQ], double d[NQ * NQ]) {
  chain_t ch;
  chainPt_t foot;
  double fext[NQ];
  chainInit(x->q, x->qd, &ch);
  forcesCh(p, x, u, &ch, f, d, fext, NULL, 0.0, &foot);
}

/* Solve L L^T y = b in place, L the Cholesky factor cholSolve left in the lower triangle of a. */
static void cholSubst(const double a[NQ * NQ], double b[NQ]) {
  for (int i = 0; i < NQ; i++) {
    double t = b[i];
    for (int k = 0; k < i; k++) {
      t -= a[i * NQ + k] * b[k];
    }
    b[i] = t / a[i * NQ + i];
  }
  for (int i = NQ - 1; i >= 0; i--) {
    double t = b[i];
    for (int k = i + 1; k < NQ; k++) {
      t -= a[k * NQ + i] * b[k];
    }
    b[i] = t / a[i * NQ + i];
  }
}

/* Solve A y = b in place for symmetric positive definite A (Cholesky); returns 0 if not SPD. */
static int cholSolve(double a[NQ * NQ], double b[NQ]) {
  for (int j = 0; j < NQ; j++) {
    double s = a[j * NQ + j];
    for (int k = 0; k < j; k++) {
      s -= a[j * NQ + k] * a[j * NQ + k];
    }
    if (!(s > 0.0)) {
      return 0;
    }
    double ljj = sqrt(s);
    a[j * NQ + j] = ljj;
    for (int i = j + 1; i < NQ; i++) {
      double t = a[i * NQ + j];
      for (int k = 0; k < j; k++) {
        t -= a[i * NQ + k] * a[j * NQ + k];
      }
      a[i * NQ + j] = t / ljj;
    }
  }
  cholSubst(a, b);
  return 1;
}

static int contactUpdate(const double *p, ffsimPlant_t *x) {
  if (p[FFSIM_P_LAWHELD] > 0.5) {
    if (x->held && magnetGap(p, x->footH_m) > p[FFSIM_P_CAPTURE]) {
      x->held = 0;
      x->armed = 0;
      return 2;
    }
    if (!x->held) {
      if (x->footH_m > 0.0) {
        x->armed = 1;
      } else if (x->armed) {
        x->held = 1;
        x->anchorS_m = x->footS_m;
        return 1;
      }
    }
    return 0;
  }
  int on = x->footH_m <= p[FFSIM_P_CAPTURE];
  if (on != x->held) {
    x->held = on;
    return on ? 1 : 2;
  }
  return 0;
}

/*
 * The held law's catch: a plastic impulse that stops the foot tip, along and across the wall, as a
 * magnet foot lands (the paper's pivot premise). Over the catch the joint dampers make the leg
 * rigid, so the impulse acts on A = M + FFSIM_CATCH_S * Bjoints (the implicit step's matrix over a
 * catch of that duration), not on M alone, which would spin the 2 g foot instead of stopping the
 * vehicle: dqd = -A^-1 J^T (J A^-1 J^T)^-1 J qd. The thigh's slide enters as that step has it,
 * FFSIM_CATCH_S b_k + FFSIM_CATCH_S^2 k_k (its spring is implicit too).
 */
#define FFSIM_CATCH_S 1e-3

static void catchImpulse(const double *p, ffsimPlant_t *x, chain_t *ch) {
  double m[NQ * NQ], pos[2], vel[2], jac[2 * NQ], ab[2];
  double mij[2][NQ];
  segs_t sg;
  segsChain(p, 5, &sg);
  pointKin(x->q, x->qd, ch, &sg, pos, vel, jac, ab);
  for (int r = 0; r < 2; r++) {
    massMatrixCh(p, x->q, ch, m);
    for (int i = 0; i < 4; i++) {
      m[(3 + i) * NQ + 3 + i] += FFSIM_CATCH_S * p[FFSIM_P_B1 + i];
    }
    m[FFSIM_QE * NQ + FFSIM_QE] += FFSIM_CATCH_S * p[FFSIM_P_BTHIGH] + FFSIM_CATCH_S * FFSIM_CATCH_S * p[FFSIM_P_KTHIGH];
    for (int i = 0; i < NQ; i++) {
      mij[r][i] = jac[r * NQ + i];
    }
    if (!cholSolve(m, mij[r])) {
      return;
    }
  }
  double a00 = 0.0, a01 = 0.0, a11 = 0.0;
  for (int i = 0; i < NQ; i++) {
    a00 += jac[i] * mij[0][i];
    a01 += jac[i] * mij[1][i];
    a11 += jac[NQ + i] * mij[1][i];
  }
  double det = a00 * a11 - a01 * a01;
  if (!(det > 0.0)) {
    return;
  }
  /* The impulse on the foot (world axes) that stops it: -W^-1 v, W = J A^-1 J^T. */
  double px = -(a11 * vel[0] - a01 * vel[1]) / det;
  double pz = -(-a01 * vel[0] + a00 * vel[1]) / det;
  double mu = p[FFSIM_P_FOOTMU];
  double alpha = p[FFSIM_P_ALPHA];
  double nx = -cos(alpha), nz = sin(alpha), tx = sin(alpha), tz = cos(alpha);
  double pn = px * nx + pz * nz, pt = px * tx + pz * tz;
  if (!isinf(mu) && fabs(pt) > mu * (pn > 0.0 ? pn : 0.0)) {
    /* Coulomb: the shear impulse at mu times the normal one, lambda stopping the normal motion
     * alone; the foot skids on (multilink.py catch_impulse). */
    double dx = nx + copysign(mu, pt) * tx, dz = nz + copysign(mu, pt) * tz;
    double wn = nx * (a00 * dx + a01 * dz) + nz * (a01 * dx + a11 * dz);
    double vn = vel[0] * nx + vel[1] * nz;
    double lam = (wn > 0.0 && vn < 0.0) ? -vn / wn : 0.0;
    px = lam * dx;
    pz = lam * dz;
  }
  for (int i = 0; i < NQ; i++) {
    x->qd[i] += mij[0][i] * px + mij[1][i] * pz;
  }
  chainInit(x->q, x->qd, ch);
}

/*
 * The foot force the step actually applied: the implicit terms act on the velocity change, so the
 * force is f_start - (D + dt K)(v_end - v_start) along n and t (the start-of-step value carries a
 * spurious ~dt w^2 r term on a rotating chain that the solve cancels). demand_N is its pull here;
 * ffsimPlantStep keeps the first pass's.
 */
static void footApplied(const double *p, ffsimPlant_t *x, const chainPt_t *foot, const double qdEnd[NQ]) {
  double vel[2];
  /* The foot's Jacobian is the step's start q's: q moves only after the solve. */
  ptVelocity(foot, qdEnd, vel);
  double alpha = p[FFSIM_P_ALPHA];
  double nx = -cos(alpha), nz = sin(alpha), tx = sin(alpha), tz = cos(alpha);
  double hd = vel[0] * nx + vel[1] * nz, sd = vel[0] * tx + vel[1] * tz;
  x->footFn_N -= x->footDnImp * (hd - x->footHd_mps);
  x->footFt_N -= x->footDsImp * (sd - x->footSd_mps);
  x->footSdEnd_mps = sd;
  x->demand_N = x->footFn_N < 0.0 ? -x->footFn_N : 0.0;
}

int ffsimPlantStep(ffsimPlant_t *x, const double *p, const ffsimInput_t *u, double dt) {
  chain_t ch;
  chainPt_t foot;
  double f[NQ], d[NQ * NQ], a[NQ * NQ], fext[NQ];
  chainInit(x->q, x->qd, &ch);
  /* Every step first tries to stick and hold, as multilink.py's step does: a saturation left over
   * from the last step would hold the pull at the capacity however the foot moves (on the thigh's
   * light distal chain it drove the foot through the wall). */
  x->footSlip = 0;
  x->footSat = 0;
  forcesCh(p, x, u, &ch, f, d, fext, a, dt, &foot);
  double qdBefore[2] = {x->qd[0], x->qd[1]};
  int event = contactUpdate(p, x);
  if (event == 1 && p[FFSIM_P_LAWHELD] > 0.5) {
    catchImpulse(p, x, &ch);
  }
  if (event) {
    forcesCh(p, x, u, &ch, f, d, fext, a, dt, &foot);
  }
  double qdEnd[NQ];
  double askN = 0.0; /* the first pass's pull [N] */
  for (int pass = 0;; pass++) {
    for (int i = 0; i < NQ * NQ; i++) {
      a[i] += dt * d[i];
    }
    for (int i = 0; i < NQ; i++) {
      f[i] *= dt;
    }
    if (!cholSolve(a, f)) {
      for (int i = 0; i < NQ; i++) {
        x->qd[i] = NAN;
      }
      return event;
    }
    for (int i = 0; i < NQ; i++) {
      qdEnd[i] = x->qd[i] + f[i];
    }
    footApplied(p, x, &foot, qdEnd);
    if (pass == 0) {
      askN = x->demand_N;
    }
    if (pass == 0 && p[FFSIM_P_LAWHELD] > 0.5 && x->held) {
      /* The stick force beyond friction at this step's pull: redo the step sliding, the shear at the
       * limit (should the pull then saturate, it falls to the capacity: the compression only grows). */
      double limit = frictionLimit(p, x->footH_m, x->footFn_N);
      if (fabs(x->footFt_N) > limit) {
        x->footSlip = 1;
        x->slipFt_N = copysign(limit, x->footFt_N);
      }
      /* The linearly implicit pull overshot what the magnet can give at this gap and the shear the
       * step will apply: redo the step with the pull at the capacity (the magnet cannot apply more,
       * whatever the linearisation says). */
      x->footSat = x->demand_N > magnetCap(p, x->footH_m, x->footSlip ? x->slipFt_N : x->footFt_N);
      if (x->footSat || x->footSlip) {
        forcesCh(p, x, u, &ch, f, d, fext, a, dt, &foot);
        continue;
      }
    }
    if (pass == 1 && x->footSat) {
      /* The capacity's pull drives the foot into the wall: the pull is not at its limit after all
       * (the sliding shear eased the peel). Redo the step holding it (multilink.py step). */
      double vel[2];
      ptVelocity(&foot, qdEnd, vel);
      double alpha = p[FFSIM_P_ALPHA];
      double hdEnd = vel[0] * -cos(alpha) + vel[1] * sin(alpha);
      if (hdEnd < 0.0 && x->footH_m + dt * hdEnd <= touchStretch(p)) {
        x->footSat = 0;
        forcesCh(p, x, u, &ch, f, d, fext, a, dt, &foot);
        continue;
      }
    }
    break;
  }
  /* The demand is what the swing asks of the magnet: the first pass's pull, the foot stuck and
   * held by the same implicit solve; a redone step applies the capacity or the sliding shear
   * instead (footFn_N), but the swing still asked this (multilink.py step). */
  x->demand_N = askN;
  if (x->footSlip) {
    /* Where the stick spring alone asks more than the limit, its anchor slips to where the spring
     * holds exactly the limit (an elastoplastic "spring with a slipping anchor", moved towards the
     * foot: the spring's energy only falls; multilink.py step). */
    double ks = p[FFSIM_P_HOLDKS];
    double sEnd = x->footS_m + dt * x->footSdEnd_mps;
    double stretch = sEnd - x->anchorS_m;
    double hold = fabs(x->slipFt_N) / ks;
    if (fabs(stretch) > hold) {
      double anchor = sEnd - copysign(hold, stretch);
      x->slide_m += fabs(anchor - x->anchorS_m);
      x->anchorS_m = anchor;
    }
  }
  /* The body's acceleration over the step, a catch impulse included (the IMU sees its area). */
  x->accBody_mps2[0] = (qdEnd[0] - qdBefore[0]) / dt;
  x->accBody_mps2[1] = (qdEnd[1] - qdBefore[1]) / dt;
  double power = 0.0;
  for (int i = 0; i < NQ; i++) {
    x->qd[i] = qdEnd[i];
    power += fext[i] * x->qd[i];
  }
  for (int i = 0; i < NQ; i++) {
    x->q[i] += dt * x->qd[i];
  }
  x->extPower_W = power;
  return event;
}

double ffsimEnergy(const double *p, const ffsimPlant_t *x) {
  chain_t ch;
  double m[NQ * NQ], pos[2], jac[2 * NQ], ab[2];
  segs_t sg;
  chainInit(x->q, x->qd, &ch);
  massMatrixCh(p, x->q, &ch, m);
  double e = 0.0;
  for (int i = 0; i < NQ; i++) {
    for (int j = 0; j < NQ; j++) {
      e += 0.5 * x->qd[i] * m[i * NQ + j] * x->qd[j];
    }
  }
  for (int j = 0; j < 5; j++) {
    segsChain(p, j, &sg);
    pointKin(x->q, NULL, &ch, &sg, pos, NULL, jac, ab);
    e += p[FFSIM_P_M0 + j] * p[FFSIM_P_G] * pos[1];
  }
  for (int i = 0; i < 4; i++) {
    double da = x->q[3 + i] - p[FFSIM_P_R1 + i];
    e += 0.5 * p[FFSIM_P_K1 + i] * da * da;
  }
  e += 0.5 * p[FFSIM_P_KTHIGH] * x->q[FFSIM_QE] * x->q[FFSIM_QE];
  if (p[FFSIM_P_LAWHELD] > 0.5) {
    if (x->held) {
      /* The held normal law's potential (multilink.py held_normal_energy_J): the contact spring up
       * to the touch stretch, the magnet's attraction over the real gap beyond. */
      double h = x->footH_m, ht = touchStretch(p);
      if (h <= ht) {
        e += 0.5 * p[FFSIM_P_KN] * h * h;
      } else {
        double lf = p[FFSIM_P_MAGFALLOFF];
        e += 0.5 * p[FFSIM_P_KN] * ht * ht + p[FFSIM_P_ADHESION] * lf * (1.0 - 1.0 / (1.0 + (h - ht) / lf));
      }
      double ds = x->footS_m - x->anchorS_m;
      e += 0.5 * p[FFSIM_P_HOLDKS] * ds * ds;
    }
  } else if (x->footH_m < 0.0) {
    e += 0.5 * p[FFSIM_P_KN] * x->footH_m * x->footH_m;
  }
  return e;
}

double ffsimThetaWall(const double *p, const double q[NQ]) {
  chain_t ch;
  double pos[2], jac[2 * NQ], ab[2];
  segs_t sg;
  chainInit(q, NULL, &ch);
  segsChain(p, 5, &sg);
  pointKin(q, NULL, &ch, &sg, pos, NULL, jac, ab);
  double alpha = p[FFSIM_P_ALPHA];
  double dx = q[0] - pos[0], dz = q[1] - pos[1];
  return atan2(-dx * cos(alpha) + dz * sin(alpha), dx * sin(alpha) + dz * cos(alpha));
}
