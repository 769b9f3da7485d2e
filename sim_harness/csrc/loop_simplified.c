/*
 * The closed loop on the paper's simplified plant (sim_harness/trial/loop.py, run_simplified, documents
 * it): steady approach, then the pivoting spring leg of csrc/simplified.c from the impact state,
 * the same IMU, motors and core as the multilink loop. Vertical wall: theta is the paper's angle,
 * the contact at the origin, the CoM at (-L sin theta, L cos theta), body pitch = theta - 90 deg.
 */
#include <math.h>
#include <string.h>

#include "ffsim_loop.h"
#include "simplified.h"

#define FFSIM_HALF_PI_S 1.57079632679489661923
#define FFSIM_PI_S 3.14159265358979323846

static void comVelocity(const double x[6], double L0, double v[2]) {
  double L = L0 - x[2], Ld = -x[3];
  double s = sin(x[0]), c = cos(x[0]);
  v[0] = -Ld * s - L * c * x[1];
  v[1] = Ld * c - L * s * x[1];
}

int ffsimSimplifiedLoopRun(ffsimSimpLoop_t *sim, const ffsimLoopConfig_t *cfg, const ffsimImuConfig_t *imuCfg,
                           ffCore_t *core, int nTicks, double *rec, double *coreRec) {
  const double g = sim->plantParams[4], m = sim->plantParams[0], L0 = sim->plantParams[1];
  const double dt = 1e-3;
  const int sub = 10; /* RK4 steps of 0.1 ms per millisecond */
  double kUp = 1.0 - exp(-dt / cfg->motorTauUp_s), kDown = 1.0 - exp(-dt / cfg->motorTauDown_s);
  if (sim->tick == 0u && sim->imu.sampleCount == 0) {
    /* Before contact the vehicle flies steadily at its pitch: the start's reading (ffsimImuStart). */
    double a[2] = {0.0, 0.0}, acc[3], gyro[3];
    ffsimPlantToFirmware(a, sim->pitch0_rad, 0.0, g, acc, gyro);
    ffsimImuStart(&sim->imu, imuCfg, acc, gyro);
  }
  for (int k = 0; k < nTicks; k++) {
    double *c = coreRec + (size_t)k * FFSIM_C_COUNT;
    if (ffsimCoreTick(core, &sim->imu, sim->tick, sim->t_s, sim->motorCmd, &sim->holdCmd, &sim->approachRatio, c)) {
      sim->impactSeen = 1;
    }
    sim->tick++;
    for (int ms = 0; ms < 10; ms++) {
      double power = 0.0;
      for (int i = 0; i < 4; i++) {
        sim->motorF_N[i] = ffsimMotorLag(sim->motorF_N[i], ffsimMotorThrust(cfg, sim->motorCmd[i]), kUp, kDown);
        power += ffsimMotorPower(cfg, sim->motorF_N[i]);
      }
      sim->hold = ffsimMotorLag(sim->hold, sim->holdCmd, kUp, kDown);
      power += sim->hold * 4.0 * ffsimMotorPower(cfg, ffsimMotorThrust(cfg, sim->approachRatio));
      double thrust = sim->motorF_N[1] + sim->motorF_N[2];
      double pitch, pitchRate, a[2] = {0.0, 0.0}, fnWall = 0.0, theta;
      if (!sim->inContact && sim->t_s + dt > sim->contactT_s + 1e-12) {
        /* The impact: the paper's initial state (CoM velocity v0 horizontal into the wall). */
        sim->inContact = 1;
        double vt = sim->v0_mps * cos(sim->theta0_rad);
        double mL2 = m * L0 * L0;
        sim->x[0] = sim->theta0_rad;
        sim->x[1] = sim->variant == 1 ? -vt / L0 : -m * vt * L0 / (mL2 + sim->plantParams[5]);
        sim->x[2] = 0.0;
        sim->x[3] = sim->v0_mps * sin(sim->theta0_rad);
        sim->x[4] = sim->x[5] = 0.0;
        sim->vPrev[0] = sim->v0_mps;
        sim->vPrev[1] = 0.0;
      }
      if (sim->inContact && !sim->detached && !sim->landed && !sim->upper && !sim->diverged) {
        if (ffsimSimplifiedAdvance(sim->x, thrust, dt / sub, sub, sim->plantParams, sim->variant) != 0) {
          sim->diverged = 1;
        }
        double v[2];
        comVelocity(sim->x, L0, v);
        a[0] = (v[0] - sim->vPrev[0]) / dt;
        a[1] = (v[1] - sim->vPrev[1]) / dt;
        sim->vPrev[0] = v[0];
        sim->vPrev[1] = v[1];
        /* Wall reaction from the free-body diagram: R = m a - m g - F_t, F_t = thrust (cos, sin). */
        double rx = m * a[0] - thrust * cos(sim->x[0]);
        fnWall = -rx; /* along the outward normal n = (-1, 0): + pushes the vehicle off the wall */
        if (sim->x[0] <= 0.0) {
          /* Flipped over the top: the body hits the wall above the foot; the plant stops there. */
          sim->upper = 1;
          sim->x[0] = 0.0;
          sim->x[1] = 0.0;
        }
        if (-fnWall > sim->adhesion_N) {
          sim->detached = 1;
          sim->detachT_s = sim->t_s + dt;
        }
        if (sim->x[0] >= FFSIM_PI_S) {
          /* The body lands flat on the wall: a plastic stop. */
          sim->landed = 1;
          sim->landT_s = sim->t_s + dt;
          sim->landRate_radps = sim->x[1];
          sim->x[0] = FFSIM_PI_S;
          sim->x[1] = 0.0;
          sim->x[3] = 0.0;
        }
      } else if (sim->detached || sim->landed) {
        a[0] = a[1] = 0.0;
        if (sim->detached) {
          a[1] = -g; /* free fall: the IMU reads zero */
        }
      }
      if (sim->inContact) {
        theta = sim->x[0];
        pitch = theta - FFSIM_HALF_PI_S;
        pitchRate = (sim->detached || sim->landed || sim->upper) ? 0.0 : sim->x[1];
      } else {
        theta = FFSIM_HALF_PI_S + sim->pitch0_rad;
        pitch = sim->pitch0_rad;
        pitchRate = 0.0;
      }
      double acc[3], gyro[3];
      ffsimPlantToFirmware(a, pitch, pitchRate, g, acc, gyro);
      ffsimImuHw(&sim->imu, imuCfg, acc, gyro, dt);
      ffsimImuSample(&sim->imu, imuCfg);
      sim->t_s += dt;
      if (cfg->cutWatch && ffsimCoreWatch(core, &sim->imu, sim->motorCmd, &sim->holdCmd)) {
        sim->impactSeen = 1;
        if (sim->cutT_s < 0.0) {
          sim->cutT_s = sim->t_s;
        }
      }
      if (sim->impactSeen) {
        sim->elecEnergy_J += power * dt;
      }
      double *row = rec + ((size_t)k * 10 + (size_t)ms) * FFSIM_R_COUNT;
      memset(row, 0, sizeof(double) * FFSIM_R_COUNT);
      row[FFSIM_R_T] = sim->t_s;
      for (int i = 0; i < 3; i++) {
        row[FFSIM_R_ACCX + i] = sim->imu.acc_g[i];
        row[FFSIM_R_GYROX + i] = sim->imu.gyro_dps[i];
      }
      row[FFSIM_R_ESTPITCH] = sim->imu.estPitchOut_deg;
      double L = L0 - (sim->inContact ? sim->x[2] : 0.0);
      row[FFSIM_R_X] = -L * sin(theta);
      row[FFSIM_R_Z] = L * cos(theta);
      row[FFSIM_R_PHI] = pitch;
      row[FFSIM_R_PHID] = pitchRate;
      row[FFSIM_R_THETA] = theta;
      row[FFSIM_R_FOOTH] = sim->detached ? INFINITY : 0.0;
      row[FFSIM_R_FN] = fnWall;
      row[FFSIM_R_DEMAND] = fnWall < 0.0 ? -fnWall : 0.0;
      row[FFSIM_R_HELD] = sim->inContact && !sim->detached;
      row[FFSIM_R_CAP] = row[FFSIM_R_HELD] > 0.5 ? sim->adhesion_N : 0.0; /* the pivot's pull-off */
      for (int i = 0; i < 4; i++) {
        row[FFSIM_R_F1 + i] = sim->motorF_N[i];
      }
      row[FFSIM_R_HOLD] = sim->hold;
      row[FFSIM_R_POWER] = sim->elecEnergy_J;
      row[FFSIM_R_TRUEACCX] = acc[0];
      row[FFSIM_R_TRUEACCZ] = acc[2];
      row[FFSIM_R_UPPER] = sim->upper;
      if (sim->diverged) {
        return k + 1;
      }
    }
  }
  return nTicks;
}
