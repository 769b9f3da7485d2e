/* The closed loop of ffsim_loop.h: plant -> IMU -> adapter -> core -> motors -> plant. */
#include <math.h>
#include <string.h>

#include "ffsim_loop.h"

/* The foot or a body corner closing on the wall faster than this is an impact: fine steps [m/s]. */
#define FFSIM_CLOSING_MPS 0.1

double ffsimMotorThrust(const ffsimLoopConfig_t *cfg, double ratio) {
  if (!(ratio > 0.0)) {
    return 0.0;
  }
  if (ratio > 1.0) {
    ratio = 1.0;
  }
  if (cfg->thrustMap == 1) {
    double u = ratio * 65535.0;
    return cfg->thrustScale * (2.130295e-11 * u * u + 1.032633e-6 * u + 5.484560e-4);
  }
  if (ratio < cfg->minRatio) {
    return 0.0;
  }
  return cfg->thrustScale * ratio * cfg->thrustMax_N;
}

double ffsimMotorLag(double f_N, double target_N, double kUp, double kDown) {
  /* Spin-up and spin-down have their own time constants (a brushed motor is driven up, coasts down). */
  return f_N + (target_N > f_N ? kUp : kDown) * (target_N - f_N);
}

double ffsimMotorPower(const ffsimLoopConfig_t *cfg, double thrust_N) {
  if (!(thrust_N > 0.0)) {
    return 0.0;
  }
  return cfg->powerFull_W * pow(thrust_N / cfg->thrustMax_N, 1.5);
}

void ffsimLoopInit(ffsimLoop_t *sim, const double *p, const double q[FFSIM_NQ], const double qd[FFSIM_NQ],
                   const ffsimImuConfig_t *imuCfg, uint64_t seed) {
  memset(sim, 0, sizeof(*sim));
  for (int i = 0; i < FFSIM_NQ; i++) {
    sim->plant.q[i] = q[i];
    sim->plant.qd[i] = qd[i];
  }
  sim->plant.armed = 1;
  sim->plant.footH_m = INFINITY;
  sim->plant.bodyMinH_m = INFINITY;
  sim->startZ_m = q[1];
  sim->firstCatch_s = -1.0;
  sim->firstRelease_s = -1.0;
  sim->divergeT_s = -1.0;
  sim->tCaught_s = -1.0;
  sim->cutT_s = -1.0;
  ffsimImuInit(&sim->imu, imuCfg, seed, q[2]);
  sim->energyLow_J = ffsimEnergy(p, &sim->plant);
}

static int stateBad(const ffsimPlant_t *x) {
  for (int i = 0; i < FFSIM_NQ; i++) {
    if (!isfinite(x->q[i]) || !isfinite(x->qd[i])) {
      return 1;
    }
    if (fabs(x->qd[i]) > 1e4) {
      return 2;
    }
  }
  if (fabs(x->q[0]) > 1e3 || fabs(x->q[1]) > 1e3) {
    return 2;
  }
  return 0;
}

static double clampAbs(double v, double lim) {
  return v > lim ? lim : (v < -lim ? -lim : v);
}

/*
 * The approach as the firmware flies it (controller_pid.c, attitude_pid_controller.c, pid.c,
 * power_distribution_quadrotor.c): the angle PID turns the pitch error [deg] (setpoint minus the
 * estimator's pitch) into a rate setpoint, the rate PID turns the rate error [deg/s, gyro] into the
 * int16 control.pitch, the legacy mixer adds +pitch/2 to the front motors (M1, M4) and -pitch/2 to
 * the rear (M2, M3) around the commanded thrust, and the cap lowers every motor by the excess of the
 * highest over 65535 (attitude kept, thrust lost), then clamps at 0. Both loops run at attDt_s
 * (the firmware's 500 Hz). The torque authority is whatever those clipped commands give.
 */
static void attitudeStep(ffsimLoop_t *sim, const ffsimLoopConfig_t *cfg) {
  double dt = cfg->attDt_s;
  /* Legacy frame, nose up positive: stateEstimate.pitch and -gyro.y. */
  double err = sim->spPitch_deg - sim->imu.estPitchOut_deg;
  sim->attInteg = clampAbs(sim->attInteg + err * dt, cfg->attILimit);
  double rateSp = cfg->attKp * err + cfg->attKi * sim->attInteg;
  double rateErr = rateSp - (-sim->imu.gyro_dps[1]);
  sim->rateInteg = clampAbs(sim->rateInteg + rateErr * dt, cfg->rateILimit);
  double deriv = (rateErr - sim->ratePrevErr) / dt;
  sim->ratePrevErr = rateErr;
  double ctl = clampAbs(cfg->rateKp * rateErr + cfg->rateKi * sim->rateInteg + cfg->rateKd * deriv, 32767.0);
  double thrust = sim->approachRatio * 65535.0;
  double m[4] = {thrust + 0.5 * ctl, thrust - 0.5 * ctl, thrust - 0.5 * ctl, thrust + 0.5 * ctl};
  double top = m[0] > m[1] ? m[0] : m[1];
  double excess = top > 65535.0 ? top - 65535.0 : 0.0;
  for (int i = 0; i < 4; i++) {
    double v = m[i] - excess;
    sim->motorCmd[i] = (v > 0.0 ? v : 0.0) / 65535.0;
  }
}

/* The plant's input: the rotors' lagged thrusts and, until the foot first touches (the impact
 * stops the flight), the air drag along the flight. */
static void plantInput(const ffsimLoop_t *sim, const ffsimLoopConfig_t *cfg, ffsimInput_t *u) {
  const ffsimPlant_t *x = &sim->plant;
  for (int i = 0; i < 4; i++) {
    u->thrust_N[i] = sim->motorF_N[i];
  }
  u->dragForce_N[0] = u->dragForce_N[1] = 0.0;
  if (sim->firstCatch_s < 0.0) {
    double vd = x->qd[0] * cfg->flightDir[0] + x->qd[1] * cfg->flightDir[1];
    double fd = -cfg->dragC_kgpm * vd * fabs(vd);
    u->dragForce_N[0] = fd * cfg->flightDir[0];
    u->dragForce_N[1] = fd * cfg->flightDir[1];
  }
}

/* The start state's reading: the body's acceleration over one coarse step of a copy of the plant
 * under the start's thrusts and drag (the state itself is not advanced). */
static void startReading(const ffsimLoop_t *sim, const double *p, const ffsimLoopConfig_t *cfg,
                         double acc[3], double gyro[3]) {
  ffsimPlant_t x = sim->plant;
  ffsimInput_t u;
  plantInput(sim, cfg, &u);
  (void)ffsimPlantStep(&x, p, &u, cfg->dtCoarse_s);
  ffsimPlantToFirmware(x.accBody_mps2, sim->plant.q[2], sim->plant.qd[2], p[FFSIM_P_G], acc, gyro);
}

/* One millisecond of plant + IMU; returns nonzero when the run diverged. */
static int plantMillisecond(ffsimLoop_t *sim, const double *p, const ffsimLoopConfig_t *cfg,
                            const ffsimImuConfig_t *imuCfg) {
  ffsimPlant_t *x = &sim->plant;
  double remaining = 1e-3;
  double g = p[FFSIM_P_G];
  double target[4];
  if (sim->holdCmd > 0.5 && sim->t_s >= sim->attNext_s - 1e-9) {
    attitudeStep(sim, cfg);
    sim->attNext_s += cfg->attDt_s;
  }
  for (int i = 0; i < 4; i++) {
    target[i] = ffsimMotorThrust(cfg, sim->motorCmd[i]);
  }
  sim->upperMs = 0;
  while (remaining > 1e-12) {
    /* Fine steps where impacts set the accuracy: the free foot or a body corner closing on the
     * wall (a resting body, barely moving, keeps the coarse step), and just after a catch. */
    int fine = (!x->held && x->footH_m < cfg->fineGap_m && x->footHd_mps < -FFSIM_CLOSING_MPS) ||
               (x->held && sim->t_s - sim->tCaught_s < cfg->fineAfterCatch_s) ||
               (x->bodyMinH_m < cfg->fineGap_m && x->bodyMinHd_mps < -FFSIM_CLOSING_MPS);
    double dt = fine ? cfg->dtFine_s : cfg->dtCoarse_s;
    if (fine) {
      sim->fineSteps++;
    } else {
      sim->coarseSteps++;
    }
    if (dt > remaining) {
      dt = remaining;
    }
    if (dt != sim->motorDt) {
      sim->motorDt = dt;
      sim->motorKUp = 1.0 - exp(-dt / cfg->motorTauUp_s);
      sim->motorKDown = 1.0 - exp(-dt / cfg->motorTauDown_s);
    }
    for (int i = 0; i < 4; i++) {
      sim->motorF_N[i] = ffsimMotorLag(sim->motorF_N[i], target[i], sim->motorKUp, sim->motorKDown);
    }
    ffsimInput_t u;
    plantInput(sim, cfg, &u);
    if (sim->firstCatch_s < 0.0) {
      sim->prevQ[0] = x->q[0];
      sim->prevQ[1] = x->q[1];
      sim->prevQ[2] = x->q[2];
      sim->prevV[0] = x->qd[0];
      sim->prevV[1] = x->qd[1];
    }
    int event = ffsimPlantStep(x, p, &u, dt);
    /* Both judged on the state the step started from, before a release cleared the hold. */
    if (x->upperTouch) {
      sim->upperMs = 1;
    }
    if (x->demand_N > sim->peakDemand_N) {
      sim->peakDemand_N = x->demand_N;
    }
    sim->t_s += dt;
    remaining -= dt;
    if (event == 1) {
      sim->catches++;
      sim->tCaught_s = sim->t_s;
      if (sim->firstCatch_s < 0.0) {
        sim->firstCatch_s = sim->t_s;
        for (int i = 0; i < 3; i++) {
          sim->catchQ[i] = sim->prevQ[i];
        }
        sim->catchV[0] = sim->prevV[0];
        sim->catchV[1] = sim->prevV[1];
      }
    } else if (event == 2) {
      sim->releases++;
      if (sim->firstRelease_s < 0.0) {
        sim->firstRelease_s = sim->t_s;
      }
    }
    sim->extWork_J += x->extPower_W * dt;
    if (sim->firstCatch_s >= 0.0) {
      /* From the first catch on the drag is off: the input work is the rotors' alone. */
      sim->rotorWorkAfterContact_J += x->extPower_W * dt;
    }
    int bad = stateBad(x);
    if (bad) {
      sim->diverged = bad;
      sim->divergeT_s = sim->t_s;
      return bad;
    }
    /* True specific force and rate at the body's IMU, body axes, firmware units. */
    double acc[3], gyro[3];
    ffsimPlantToFirmware(x->accBody_mps2, x->q[2], x->qd[2], g, acc, gyro);
    ffsimImuHw(&sim->imu, imuCfg, acc, gyro, dt);
  }
  ffsimImuSample(&sim->imu, imuCfg);
  if (sim->impactSeen) {
    /* Electrical energy at 1 ms resolution (the motor lag is >= 1 ms). */
    double power = 0.0;
    for (int i = 0; i < 4; i++) {
      power += ffsimMotorPower(cfg, sim->motorF_N[i]);
    }
    sim->elecEnergy_J += power * 1e-3;
  }
  return 0;
}

static void recordMs(const ffsimLoop_t *sim, const double *p, double *row) {
  const ffsimPlant_t *x = &sim->plant;
  double g = p[FFSIM_P_G];
  row[FFSIM_R_T] = sim->t_s;
  for (int i = 0; i < 3; i++) {
    row[FFSIM_R_ACCX + i] = sim->imu.acc_g[i];
    row[FFSIM_R_GYROX + i] = sim->imu.gyro_dps[i];
  }
  row[FFSIM_R_ESTPITCH] = sim->imu.estPitchOut_deg;
  for (int i = 0; i <= FFSIM_R_A4 - FFSIM_R_X; i++) {
    row[FFSIM_R_X + i] = x->q[i];
  }
  row[FFSIM_R_E] = x->q[FFSIM_QE];
  row[FFSIM_R_PHID] = x->qd[2];
  row[FFSIM_R_THETA] = ffsimThetaWall(p, x->q);
  row[FFSIM_R_FOOTH] = x->footH_m;
  row[FFSIM_R_FN] = x->footFn_N;
  row[FFSIM_R_FT] = x->footFt_N;
  row[FFSIM_R_DEMAND] = x->demand_N;
  row[FFSIM_R_BODYFN] = x->bodyFn_N;
  row[FFSIM_R_HELD] = x->held;
  for (int i = 0; i < 4; i++) {
    row[FFSIM_R_F1 + i] = sim->motorF_N[i];
  }
  row[FFSIM_R_ENERGY] = ffsimEnergy(p, x);
  row[FFSIM_R_EXTWORK] = sim->extWork_J;
  row[FFSIM_R_HOLD] = sim->holdCmd;
  row[FFSIM_R_POWER] = sim->elecEnergy_J;
  double acc[3], gyro[3];
  ffsimPlantToFirmware(x->accBody_mps2, x->q[2], x->qd[2], g, acc, gyro);
  row[FFSIM_R_TRUEACCX] = acc[0];
  row[FFSIM_R_TRUEACCZ] = acc[2];
  row[FFSIM_R_UPPER] = sim->upperMs;
  row[FFSIM_R_VX] = x->qd[0];
  row[FFSIM_R_VZ] = x->qd[1];
  row[FFSIM_R_SLIDE] = x->slide_m;
  row[FFSIM_R_CAP] = ffsimMagnetCapacity(p, x);
}

int ffsimCoreTick(ffCore_t *core, const ffsimImu_t *imu, uint32_t tick, double t_s, double motorCmd[4],
                  double *holdCmd, double *approachRatio, double *c) {
  float acc[3], gyro[3];
  for (int i = 0; i < 3; i++) {
    acc[i] = (float)imu->acc_g[i];
    gyro[i] = (float)imu->gyro_dps[i];
  }
  uint8_t cmd = tick == 0 ? (uint8_t)FF_CMD_START : (uint8_t)FF_CMD_NONE;
  ffInput_t in;
  ffOutput_t out;
  bool valid = ffAdapterSampleFromSi(acc, gyro, 0.0f, (float)imu->estPitchOut_deg, tick, cmd, &in);
  ffCoreStep(core, &in, &out);
  if (out.mode == FF_MODE_ATTITUDE) {
    *holdCmd = 1.0;
    *approachRatio = out.setpointThrust / 65535.0;
    for (int i = 0; i < 4; i++) {
      motorCmd[i] = 0.0;
    }
  } else if (out.mode == FF_MODE_MOTORS) {
    *holdCmd = 0.0;
    for (int i = 0; i < 4; i++) {
      motorCmd[i] = out.motorRatio[i] / 65535.0;
    }
  } else {
    *holdCmd = 0.0;
    for (int i = 0; i < 4; i++) {
      motorCmd[i] = 0.0;
    }
  }
  c[FFSIM_C_T] = t_s;
  c[FFSIM_C_PHASE] = out.phase;
  c[FFSIM_C_MODE] = out.mode;
  c[FFSIM_C_ABORT] = out.abortReason;
  for (int i = 0; i < 4; i++) {
    c[FFSIM_C_M1 + i] = out.mode == FF_MODE_ATTITUDE ? out.setpointThrust / 65535.0 : motorCmd[i];
  }
  c[FFSIM_C_SPTHRUST] = out.mode == FF_MODE_ATTITUDE ? out.setpointThrust : 0.0;
  c[FFSIM_C_SPPITCH] = out.mode == FF_MODE_ATTITUDE ? out.setpointPitchQ16 / 65536.0 : 0.0;
  c[FFSIM_C_FLAP] = out.flapThrust / 65535.0;
  c[FFSIM_C_IMPACTTICK] = out.impactTick;
  c[FFSIM_C_DETECT] = out.detectQ16 / 65536.0;
  c[FFSIM_C_THETA] = out.thetaQ16 / 65536.0;
  c[FFSIM_C_THETARATE] = out.thetaRateQ16 / 65536.0;
  c[FFSIM_C_PITCH] = out.pitchQ16 / 65536.0;
  c[FFSIM_C_PTERM] = out.pTermQ16 / 65536.0;
  c[FFSIM_C_DTERM] = out.dTermQ16 / 65536.0;
  c[FFSIM_C_VALID] = valid ? 1.0 : 0.0;
  return out.impactTick != 0u;
}

int ffsimCoreWatch(ffCore_t *core, const ffsimImu_t *imu, double motorCmd[4], double *holdCmd) {
  float acc[3], gyro[3];
  for (int i = 0; i < 3; i++) {
    acc[i] = (float)imu->acc_g[i];
    gyro[i] = (float)imu->gyro_dps[i];
  }
  ffInput_t in;
  (void)ffAdapterSampleFromSi(acc, gyro, 0.0f, (float)imu->estPitchOut_deg, 0u, (uint8_t)FF_CMD_NONE, &in);
  if (!ffCoreWatch(core, &in)) {
    return 0;
  }
  *holdCmd = 0.0;
  for (int i = 0; i < 4; i++) {
    motorCmd[i] = 0.0;
  }
  return 1;
}

int ffsimLoopRun(ffsimLoop_t *sim, const double *p, const ffsimLoopConfig_t *cfg, const ffsimImuConfig_t *imuCfg,
                 ffCore_t *core, int nTicks, double *rec, double *coreRec) {
  if (sim->tick == 0u && sim->imu.sampleCount == 0) {
    double acc[3], gyro[3];
    startReading(sim, p, cfg, acc, gyro);
    ffsimImuStart(&sim->imu, imuCfg, acc, gyro);
  }
  for (int k = 0; k < nTicks; k++) {
    double *c = coreRec + (size_t)k * FFSIM_C_COUNT;
    double held[4] = {sim->motorCmd[0], sim->motorCmd[1], sim->motorCmd[2], sim->motorCmd[3]};
    if (ffsimCoreTick(core, &sim->imu, sim->tick, sim->t_s, sim->motorCmd, &sim->holdCmd, &sim->approachRatio, c)) {
      sim->impactSeen = 1;
    }
    if (sim->holdCmd > 0.5) {
      /* Attitude mode: the attitude loop owns the motors (it last set them; it runs next ms). */
      sim->spPitch_deg = c[FFSIM_C_SPPITCH];
      for (int i = 0; i < 4; i++) {
        sim->motorCmd[i] = held[i];
        c[FFSIM_C_M1 + i] = held[i];
      }
    }
    sim->tick++;
    for (int ms = 0; ms < 10; ms++) {
      int bad = plantMillisecond(sim, p, cfg, imuCfg);
      if (!bad && cfg->cutWatch && ffsimCoreWatch(core, &sim->imu, sim->motorCmd, &sim->holdCmd)) {
        sim->impactSeen = 1;
        if (sim->cutT_s < 0.0) {
          sim->cutT_s = sim->t_s;
        }
      }
      double *row = rec + ((size_t)k * 10 + (size_t)ms) * FFSIM_R_COUNT;
      recordMs(sim, p, row);
      /* The plant only dissipates: energy less input work may never rise above its lowest so
       * far (a rise after the catch's loss would hide under a guard against the start energy). */
      double balance = row[FFSIM_R_ENERGY] - sim->extWork_J;
      double mass = 0.0;
      for (int j = 0; j < 5; j++) {
        mass += p[FFSIM_P_M0 + j];
      }
      const double *v = sim->plant.qd;
      double ke = 0.5 * mass * (v[0] * v[0] + v[1] * v[1]);
      if (!bad && balance > sim->energyLow_J + cfg->energyTol_J + cfg->energyTolRel * ke) {
        bad = 3;
        sim->diverged = 3;
        sim->divergeT_s = sim->t_s;
      }
      if (balance < sim->energyLow_J) {
        sim->energyLow_J = balance;
      }
      if (bad) {
        for (int r = ms + 1; r < 10; r++) {
          memcpy(rec + ((size_t)k * 10 + (size_t)r) * FFSIM_R_COUNT, row, sizeof(double) * FFSIM_R_COUNT);
        }
        return k + 1;
      }
    }
  }
  return nTicks;
}
