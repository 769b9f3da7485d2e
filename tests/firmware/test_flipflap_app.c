#define _POSIX_C_SOURCE 200809L /* fork, waitpid */

/*
 * Unit tests of the flipflap firmware layer on the host, through the fakes
 * of the firmware API (fakes.c). Each test runs in its own process so the
 * app's static state starts fresh. `--list-names` prints the declared params
 * and logs for the pytest driver's names check.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include "autoconf.h"
#include "commander.h"
#include "controller.h"
#include "supervisor.h"
#include "fw_models.h"
#include "ff_adapter.h"
#include "flipflap_app.h"
#include "flipflap_controller.h"
#include "flipflap_handoff.h"
#include "flipflap_motors.h"
#include "flipflap_params.h"

static int failures;

#define CHECK(cond) \
  do { \
    if (!(cond)) { \
      printf("    %s:%d: CHECK(%s) failed\n", __FILE__, __LINE__, #cond); \
      failures++; \
    } \
  } while (0)

#define CHECK_NEAR(a, b, tol) CHECK(fabs((double)(a) - (double)(b)) <= (double)(tol))

/* ---------------------------------------------------------------- helpers */

static void boot(void)
{
  static bool booted;
  if (booted) {
    /* The layer's statics outlive a reboot inside one process: wind the
     * previous maneuver down in a healthy world first. */
    model.controllerSilent = false;
    model.runMotorHook = NULL;
    memset(&model.sensors, 0, sizeof(model.sensors));
    model.sensors.acc.z = 1.0f;
    model.state.attitude.pitch = 0.0f;
    modelSupervisorSet(MODEL_SUP_FLYING);
    (void)modelParamWrite("flipflap", "go", 0);
    modelRunMs(FLIPFLAP_APP_END_HOLD_MS + FLIPFLAP_APP_LEVEL_HOLD_MS + 3000u);
  }
  booted = true;
  modelReset();
  controllerOutOfTreeInit();
  flipflapAppInit();
}

/* The core's defaults: tests never restate its numbers. */
static ffParams_t defaults(void)
{
  ffParams_t p;
  ffAdapterParamsDefault(&p);
  return p;
}

static uint32_t secondsToMs(float t_s)
{
  return (uint32_t)(t_s * 1000.0f + 0.5f);
}

/* Run until the app is ending (or maxMs); returns the ms it took. */
static uint32_t runUntilEnding(uint32_t maxMs)
{
  uint32_t ms = 0;
  while (flipflapAppState() != FLIPFLAP_APP_ENDING && ms < maxMs) {
    modelRunMs(1);
    ms++;
  }
  return ms;
}

static uint8_t phase(void)
{
  return flipflapControllerOutput()->phase;
}

static double tumble(void)
{
  return modelParamRead("supervisor", "tmblChckEn");
}

static double go(void)
{
  return modelParamRead("flipflap", "go");
}

/* A client hovering the vehicle with attitude setpoints. */
static void clientHover(float thrust)
{
  setpoint_t sp;
  flipflapSetpointAttitude(&sp, 0.0f, thrust);
  commanderSetSetpoint(&sp, COMMANDER_PRIORITY_CRTP);
}

/* After motors off the supervisor says landed: a new maneuver needs a new takeoff. */
static void takeOffAgain(void)
{
  model.planner = MODEL_PLANNER_FLYING;
  modelSupervisorSet(MODEL_SUP_FLYING);
  modelRunMs(20);
}

/* go = 1, then run through the level pre-feed until the approach is flying (start taken). */
static void startManeuver(void)
{
  CHECK(modelParamWrite("flipflap", "go", 1));
  modelRunMs(FLIPFLAP_APP_PREFEED_MS);
  model.state.attitude.pitch = -30.0f;
  modelRunMs(30);
}

/* Approach for armDelay + a margin, then one tick of a wall hit along -x. */
static void hitTheWall(void)
{
  modelRunMs(600);
  model.sensors.acc.x = -4.0f;
  modelRunMs(10);
  model.sensors.acc.x = 0.0f;
  modelRunMs(10); /* the core reports the impact tick itself, then the flip */
}

/* Flip up (theta falling), then swing down (theta rising) to hanging, then still. */
static void flipThenSwing(void)
{
  model.sensors.gyro.y = 200.0f;   /* theta falling at 3.5 rad/s: arms the flap */
  modelRunMs(100);
  model.sensors.gyro.y = -400.0f;  /* theta rising: the flap brakes the swing */
  modelRunMs(350);
  model.sensors.gyro.y = 0.0f;
}

static int feedGapMaxMs(uint32_t fromMs, uint32_t toMs)
{
  uint32_t last = fromMs;
  int gap = 0;
  for (int i = 0; i < model.feeds; i++) {
    if (model.feedMs[i] < fromMs || model.feedMs[i] > toMs) {
      continue;
    }
    const int d = (int)(model.feedMs[i] - last);
    gap = d > gap ? d : gap;
    last = model.feedMs[i];
  }
  const int tail = (int)(toMs - last);
  return tail > gap ? tail : gap;
}

/* Watches the motors while a scenario runs. */
static struct {
  int flapCalls;          /* calls in the flap phase */
  int flapFrontOn;        /* ... with M1 or M4 on */
  int flapRearOn;         /* ... with M2 and M3 on */
  int flipCallsMotorsOn;  /* calls in flip/impact/perched/abort with any motor on */
} watch;

static void watchMotors(void)
{
  float f[STABILIZER_NR_OF_MOTORS];
  modelMotorForces(f);
  const uint8_t p = phase();
  if (p == FF_PHASE_FLAP) {
    watch.flapCalls++;
    watch.flapFrontOn += (f[0] != 0.0f || f[3] != 0.0f);
    watch.flapRearOn += (f[1] > 0.0f && f[2] > 0.0f);
  } else if (p == FF_PHASE_FLIP || p == FF_PHASE_IMPACT || p == FF_PHASE_PERCHED ||
             p == FF_PHASE_ABORT) {
    watch.flipCallsMotorsOn += !modelMotorsOff();
  }
}

/* ------------------------------------------------------------------ tests */

static void test_that_an_out_of_range_param_is_refused_and_the_last_valid_value_stays(void)
{
  boot();
  CHECK(modelParamWrite("flipflap", "kd", 2.0));
  modelRunMs(10);
  CHECK_NEAR(modelParamRead("flipflap", "kd"), 2.0, 1e-6);

  modelConsoleClear();
  CHECK(modelParamWrite("flipflap", "kd", 500.0));
  modelRunMs(10);
  CHECK_NEAR(modelParamRead("flipflap", "kd"), 2.0, 1e-6);
  CHECK(modelConsoleHas("flipflap.kd"));
  CHECK(modelConsoleHas(ffErrorName(FF_ERR_KD)));
  CHECK(modelConsoleHas("refused"));
  CHECK_NEAR(flipflapParamsValid()->kd, 2.0, 1e-6);
}

static void test_that_nan_and_infinite_params_are_refused(void)
{
  boot();
  CHECK(modelParamWrite("flipflap", "kp", NAN));
  modelRunMs(10);
  CHECK_NEAR(modelParamRead("flipflap", "kp"), defaults().kp, 1e-6);
  CHECK(modelParamWrite("flipflap", "pitch", INFINITY));
  modelRunMs(10);
  CHECK_NEAR(modelParamRead("flipflap", "pitch"), defaults().approachPitch_deg, 1e-6);
  CHECK(modelConsoleHas("flipflap.pitch"));
}

static void test_that_a_param_refused_by_a_cross_check_is_put_back(void)
{
  boot();
  /* The detector must arm before the approach times out. */
  CHECK(modelParamWrite("flipflap", "armDelay", (double)defaults().approachDuration_s + 1.0));
  modelRunMs(10);
  CHECK_NEAR(modelParamRead("flipflap", "armDelay"), defaults().armDelay_s, 1e-6);
  CHECK(modelConsoleHas("flipflap.armDelay"));
  CHECK(modelParamWrite("flipflap", "strategy", 7));
  modelRunMs(10);
  CHECK(modelParamRead("flipflap", "strategy") == (double)defaults().strategy);
}

static void test_that_a_valid_param_change_flies_in_the_next_maneuver(void)
{
  boot();
  CHECK(modelParamWrite("flipflap", "pitch", 20.0));
  CHECK(modelParamWrite("flipflap", "thrust", 0.447)); /* N: the paper's 52000 raw by Foerster's map */
  modelRunMs(10);
  startManeuver();
  CHECK(phase() == FF_PHASE_APPROACH);
  CHECK_NEAR(model.pidSetpoint.attitude.pitch, -20.0, 1e-3);
  CHECK_NEAR(model.pidSetpoint.thrust, (double)ffAdapterThrustCommandFromN(0.447f), 0.5);
  CHECK_NEAR(model.pidSetpoint.thrust, 52000.0, 40.0);
  CHECK(model.pidSetpoint.mode.roll == modeAbs && model.pidSetpoint.mode.pitch == modeAbs);
  CHECK(model.pidSetpoint.mode.yaw == modeVelocity && model.pidSetpoint.attitudeRate.yaw == 0.0f);
  CHECK(model.pidSetpoint.attitude.roll == 0.0f);
}

static void test_that_a_param_written_during_a_maneuver_waits_for_the_next_one(void)
{
  boot();
  startManeuver();
  CHECK(modelParamWrite("flipflap", "pitch", 10.0));
  modelRunMs(30);
  CHECK_NEAR(model.pidSetpoint.attitude.pitch, -defaults().approachPitch_deg, 1e-3);
  CHECK(modelParamWrite("flipflap", "go", 0));
  modelRunMs(FLIPFLAP_APP_END_HOLD_MS + 100u);
  CHECK(flipflapAppState() == FLIPFLAP_APP_IDLE);
  takeOffAgain();
  startManeuver();
  CHECK(phase() == FF_PHASE_APPROACH);
  CHECK_NEAR(model.pidSetpoint.attitude.pitch, -10.0, 1e-3);
}

static void test_that_flap_drives_only_the_rear_pair(void)
{
  ffOutput_t out;
  float f[STABILIZER_NR_OF_MOTORS];
  for (int p = 0; p < FF_PHASE_COUNT; p++) {
    memset(&out, 0, sizeof(out));
    out.phase = (uint8_t)p;
    out.mode = FF_MODE_MOTORS;
    for (int i = 0; i < 4; i++) {
      out.motorRatio[i] = 65535u;
    }
    const flipflapDrive_t drive = flipflapMotorsFromOutput(&out, f);
    if (p == FF_PHASE_FLAP) {
      CHECK(drive == FLIPFLAP_DRIVE_FORCE);
      CHECK(f[0] == 0.0f && f[3] == 0.0f);
      CHECK_NEAR(f[1], 1.0, 1e-6);
      CHECK_NEAR(f[2], 1.0, 1e-6);
    } else {
      CHECK(drive == FLIPFLAP_DRIVE_OFF);
      CHECK(f[0] == 0.0f && f[1] == 0.0f && f[2] == 0.0f && f[3] == 0.0f);
    }
  }
}

static void test_that_attitude_flight_is_only_the_approach(void)
{
  ffOutput_t out;
  float f[STABILIZER_NR_OF_MOTORS];
  for (int p = 0; p < FF_PHASE_COUNT; p++) {
    memset(&out, 0, sizeof(out));
    out.phase = (uint8_t)p;
    out.mode = FF_MODE_ATTITUDE;
    const flipflapDrive_t drive = flipflapMotorsFromOutput(&out, f);
    CHECK(drive == (p == FF_PHASE_APPROACH ? FLIPFLAP_DRIVE_ATTITUDE : FLIPFLAP_DRIVE_OFF));
    memset(&out, 0, sizeof(out));
    out.phase = (uint8_t)p;
    out.mode = FF_MODE_OFF;
    CHECK(flipflapMotorsFromOutput(&out, f) == FLIPFLAP_DRIVE_OFF);
  }
  /* A flap command of zero thrust is motors off, not a force command. */
  memset(&out, 0, sizeof(out));
  out.phase = FF_PHASE_FLAP;
  out.mode = FF_MODE_MOTORS;
  CHECK(flipflapMotorsFromOutput(&out, f) == FLIPFLAP_DRIVE_OFF);
}

static void test_that_a_full_maneuver_perches_with_the_rear_pair_in_flap(void)
{
  boot();
  memset(&watch, 0, sizeof(watch));
  model.runMotorHook = watchMotors;
  CHECK(tumble() == 1.0);

  startManeuver();
  CHECK(phase() == FF_PHASE_APPROACH);
  CHECK(tumble() == 1.0); /* the supervisor's tumble check guards the approach ... */
  CHECK(flipflapAppState() == FLIPFLAP_APP_RUNNING);
  const int pidBefore = model.pidCalls;
  modelRunMs(10);
  CHECK(model.pidCalls == pidBefore + 10); /* the PID runs every ms in the approach */
  CHECK(model.control.controlMode == controlModeLegacy);
  CHECK_NEAR(model.control.thrust, (double)ffAdapterThrustCommandFromN(defaults().approachThrust_N), 0.5);

  hitTheWall();
  CHECK(phase() == FF_PHASE_FLIP);
  CHECK(modelMotorsOff());
  CHECK(flipflapControllerOutput()->impactTick != 0u);
  CHECK(tumble() == 0.0); /* ... and is off from the impact: the flip turns the vehicle over */

  flipThenSwing();
  CHECK(runUntilEnding(1000) < 1000);
  CHECK(phase() == FF_PHASE_PERCHED);
  CHECK(modelMotorsOff());
  CHECK(watch.flapCalls > 0);
  CHECK(watch.flapRearOn > 0);
  CHECK(watch.flapFrontOn == 0);
  CHECK(watch.flipCallsMotorsOn == 0);
  CHECK(flipflapAppState() == FLIPFLAP_APP_ENDING);
  CHECK(flipflapAppLastEnd() == FLIPFLAP_END_PERCHED);
  CHECK(go() == 0.0);

  /* The phase events: approach, impact, flip, flap, perched, each with its tick. */
  CHECK(model.eventName != NULL && strcmp(model.eventName, "flipflapPhase") == 0);
  CHECK(model.events == 5);
  CHECK(model.eventPhase[0] == FF_PHASE_APPROACH);
  CHECK(model.eventPhase[1] == FF_PHASE_IMPACT);
  CHECK(model.eventPhase[2] == FF_PHASE_FLIP);
  CHECK(model.eventPhase[3] == FF_PHASE_FLAP);
  CHECK(model.eventPhase[4] == FF_PHASE_PERCHED);
  CHECK(model.eventTick[1] == flipflapControllerOutput()->impactTick);
  CHECK(model.eventTick[2] == model.eventTick[1] + 1u);
  for (int i = 1; i < 5; i++) {
    CHECK(model.eventTick[i - 1] < model.eventTick[i]);
  }

  /* End hold: motors off, tumble check still off, then restored. */
  modelRunMs(FLIPFLAP_APP_END_HOLD_MS - 20u);
  CHECK(tumble() == 0.0);
  CHECK(modelMotorsOff());
  modelRunMs(40);
  CHECK(tumble() == 1.0);
  CHECK(flipflapAppState() == FLIPFLAP_APP_IDLE);
  CHECK(model.relaxCalls == 2); /* at the start (a client outranks the app) and at the hand-back */
  modelRunMs(30);
  CHECK(phase() == FF_PHASE_IDLE);
  CHECK(model.eventPhase[model.events - 1] == FF_PHASE_IDLE);
  CHECK(model.badModeCalls == 0);
}

static void test_that_the_command_is_held_between_core_ticks(void)
{
  boot();
  startManeuver();
  flipflapStatus_t before;
  flipflapStatus_t after;
  flipflapHandoffStatus(flipflapHandoffShared(), &before);
  modelRunMs(1000);
  flipflapHandoffStatus(flipflapHandoffShared(), &after);
  CHECK(((after.beat - before.beat) & 0x7fff) == 100); /* 100 Hz, not 1 kHz */
}

static void test_that_the_commander_is_fed_every_100_ms_or_faster_through_the_maneuver(void)
{
  boot();
  const uint32_t startMs = model.nowMs;
  startManeuver();
  hitTheWall();
  flipThenSwing();
  modelRunMs(400 + FLIPFLAP_APP_END_HOLD_MS + 100u);
  CHECK(flipflapAppState() == FLIPFLAP_APP_IDLE);
  CHECK(model.feeds > 100);
  CHECK(model.lastPriority == COMMANDER_PRIORITY_HIGHLEVEL);
  CHECK(model.refusedFeeds == 0);
  /* From the start to the end of the end hold, never a gap over 100 ms. */
  uint32_t lastFeed = model.feedMs[model.feeds - 1];
  CHECK(feedGapMaxMs(startMs + 10u, lastFeed) <= 100);
  /* Feeds while running are flight setpoints, the last ones null (motors off). */
  CHECK(!model.feedNull[0]);
  CHECK(model.feedNull[model.feeds - 1]);
}

static void endWithTumbleCheck(double tumbleBefore, void (*ending)(void), flipflapEnd_t expected)
{
  boot();
  CHECK(modelParamWrite("supervisor", "tmblChckEn", tumbleBefore));
  startManeuver();
  CHECK(tumble() == tumbleBefore); /* untouched in the approach */
  ending();
  modelRunMs(50);
  CHECK(flipflapAppState() == FLIPFLAP_APP_ENDING);
  CHECK(flipflapAppLastEnd() == expected);
  CHECK(modelMotorsOff());
  CHECK(go() == 0.0);
  modelRunMs(FLIPFLAP_APP_END_HOLD_MS + 100u);
  CHECK(flipflapAppState() == FLIPFLAP_APP_IDLE);
  CHECK(tumble() == tumbleBefore);
}

static void endByStop(void)
{
  CHECK(modelParamWrite("flipflap", "go", 0));
}

static void endBySupervisor(void)
{
  modelSupervisorSet(MODEL_SUP_LOCKED);
  modelRunMs(20);
  modelSupervisorSet(MODEL_SUP_FLYING);
}

static void endByNanSensor(void)
{
  model.sensors.gyro.z = NAN;
  modelRunMs(20);
  model.sensors.gyro.z = 0.0f;
}

static void endByControllerReinit(void)
{
  /* stabilizer.controller = 0 (auto) past the approach re-runs the controller's
   * init: the maneuver ends at once with motors off (in the approach it is
   * flown level instead: test_that_a_reinit_in_the_approach_flies_level). */
  hitTheWall();
  controllerOutOfTreeInit();
  modelRunMs(1);
  CHECK(modelMotorsOff());
  modelRunMs(20);
}

static void endByPerch(void)
{
  hitTheWall();
  flipThenSwing();
  modelRunMs(400);
  CHECK(phase() == FF_PHASE_PERCHED);
}

static void test_that_the_tumble_check_is_restored_after_every_ending(void)
{
  endWithTumbleCheck(1.0, endByPerch, FLIPFLAP_END_PERCHED);
  endWithTumbleCheck(1.0, endByStop, FLIPFLAP_END_STOP);
  endWithTumbleCheck(1.0, endBySupervisor, FLIPFLAP_END_SUPERVISOR);
  endWithTumbleCheck(1.0, endByNanSensor, FLIPFLAP_END_ABORT);
  endWithTumbleCheck(1.0, endByControllerReinit, FLIPFLAP_END_CONTROLLER);
  /* A check that was off before stays off. */
  endWithTumbleCheck(0.0, endByStop, FLIPFLAP_END_STOP);
}

static void test_that_a_silent_controller_ends_the_maneuver_and_restores_the_tumble_check(void)
{
  boot();
  modelRunMs(20);  /* flying: the controller has commanded hover thrust (go's thrust check) */
  CHECK(modelParamWrite("flipflap", "go", 1));
  model.controllerSilent = true;
  modelRunMs(FLIPFLAP_APP_PREFEED_MS + 10u + FLIPFLAP_APP_ACK_TIMEOUT_MS + 20u);
  CHECK(flipflapAppState() == FLIPFLAP_APP_ENDING);
  CHECK(flipflapAppLastEnd() == FLIPFLAP_END_CONTROLLER);
  CHECK(model.feedNull[model.feeds - 1]);
  modelRunMs(FLIPFLAP_APP_END_HOLD_MS + 100u);
  CHECK(tumble() == 1.0);
  CHECK(go() == 0.0);
}

static void test_that_a_null_setpoint_gives_motors_off_and_stops_the_maneuver(void)
{
  boot();
  startManeuver();
  CHECK(!modelMotorsOff());
  /* A client's stop between two app feeds: zero thrust, z not controlled. */
  modelRunMs(2);
  setpoint_t stop;
  flipflapSetpointNull(&stop);
  commanderSetSetpoint(&stop, COMMANDER_PRIORITY_CRTP);
  modelRunMs(1);
  CHECK(modelMotorsOff());
  modelRunMs(20);
  CHECK(phase() == FF_PHASE_ABORT);
  CHECK(flipflapControllerOutput()->abortReason == FF_ABORT_STOP);
  CHECK(modelMotorsOff());
  CHECK(flipflapSetpointIsNull(&stop));
}

static void test_that_supervisor_refusal_gives_motors_off_at_once(void)
{
  boot();
  startManeuver();
  CHECK(!modelMotorsOff());
  /* The controller itself asks the supervisor, whatever the setpoint says. */
  control_t control;
  modelSupervisorSet(MODEL_SUP_LOCKED);
  setpoint_t sp;
  flipflapSetpointAttitude(&sp, -30.0f, 52000.0f);
  controllerOutOfTree(&control, &sp, &model.sensors, &model.state, model.step + 1u);
  CHECK(control.controlMode == controlModeForce);
  for (int i = 0; i < 4; i++) {
    CHECK(control.normalizedForces[i] == 0.0f);
  }
}

static void test_that_idle_flies_the_commanders_setpoint_and_a_null_one_is_motors_off(void)
{
  boot();
  clientHover(40000.0f);
  modelRunMs(50);
  CHECK(phase() == FF_PHASE_IDLE);
  CHECK(model.control.controlMode == controlModeLegacy);
  CHECK_NEAR(model.control.thrust, 40000.0, 0.5);
  CHECK_NEAR(model.pidSetpoint.thrust, 40000.0, 0.5);
  setpoint_t stop;
  flipflapSetpointNull(&stop);
  commanderSetSetpoint(&stop, COMMANDER_PRIORITY_CRTP);
  modelRunMs(1);
  CHECK(modelMotorsOff());
  clientHover(40000.0f);
  modelSupervisorSet(MODEL_SUP_LOCKED);
  control_t control;
  controllerOutOfTree(&control, &model.setpoint, &model.sensors, &model.state, model.step + 1u);
  CHECK(control.controlMode == controlModeForce && control.normalizedForces[1] == 0.0f);
  CHECK(model.badModeCalls == 0);
}

static void test_that_a_nan_or_infinite_sensor_value_gives_motors_off(void)
{
  const float bad[] = { NAN, INFINITY, -INFINITY };
  for (size_t k = 0; k < sizeof(bad) / sizeof(bad[0]); k++) {
    boot();
    startManeuver();
    CHECK(!modelMotorsOff());
    model.sensors.acc.y = bad[k];
    modelRunMs(10);
    CHECK(phase() == FF_PHASE_ABORT);
    CHECK(flipflapControllerOutput()->abortReason == FF_ABORT_INPUT);
    CHECK(modelMotorsOff());
  }
  /* A NaN estimator pitch too. */
  boot();
  startManeuver();
  model.state.attitude.pitch = NAN;
  modelRunMs(10);
  CHECK(phase() == FF_PHASE_ABORT);
  CHECK(modelMotorsOff());
}

static void test_that_a_missed_wall_ends_level_at_hover_thrust_for_a_second_then_the_planner_lands_it(void)
{
  boot();
  CHECK(modelParamWrite("flipflap", "duration", 1.0));
  modelRunMs(10);
  startManeuver();
  modelRunMs(900);
  CHECK(phase() == FF_PHASE_APPROACH);
  modelRunMs(200);
  CHECK(phase() == FF_PHASE_ABORT);
  CHECK(flipflapControllerOutput()->abortReason == FF_ABORT_APPROACH_TIMEOUT);
  CHECK(flipflapAppLastEnd() == FLIPFLAP_END_MISSED);
  CHECK(flipflapAppState() == FLIPFLAP_APP_LEVEL);
  CHECK(tumble() == 1.0); /* level and powered: the firmware's tumble check is back on */
  /* level at the hover command measured before go, never motors off */
  for (uint32_t i = 0; i < FLIPFLAP_APP_LEVEL_HOLD_MS - 150u; i++) {
    modelRunMs(1);
    CHECK(!modelMotorsOff());
    CHECK(model.pidSetpoint.attitude.pitch == 0.0f && model.pidSetpoint.mode.z == modeDisable);
    CHECK_NEAR(model.motors[0], model.hoverThrust, 1.0);
  }
  modelRunMs(200);
  /* then the planner, which flew it before go, lands it: motors on until it is down */
  CHECK(model.plannerLandCalls == 1);
  CHECK(flipflapAppState() == FLIPFLAP_APP_IDLE);
  CHECK(model.pidSetpoint.mode.z == modeAbs && !modelMotorsOff());
  CHECK(go() == 0.0);
}

static void test_that_the_flip_times_out_to_motors_off(void)
{
  boot();
  startManeuver();
  hitTheWall();
  CHECK(phase() == FF_PHASE_FLIP);
  modelRunMs(secondsToMs(defaults().flipTimeout_s) - 50u); /* no swing */
  CHECK(phase() == FF_PHASE_FLIP);
  modelRunMs(100u);
  CHECK(phase() == FF_PHASE_ABORT);
  CHECK(flipflapControllerOutput()->abortReason == FF_ABORT_FLIP_TIMEOUT);
  CHECK(modelMotorsOff());
}

static void tickForeverInApproach(void)
{
  static uint16_t beat;
  static bool taken;
  ffConfig_t config;
  taken = taken || flipflapHandoffTake(flipflapHandoffShared(), &config) == FLIPFLAP_REQUEST_START;
  /* The motors spin (a controller flying the approach), so the supervisor's own landed -> reset
   * (5 s without thrust) does not end the maneuver before the app's timeout. */
  for (int i = 0; i < 4 && flipflapAppState() != FLIPFLAP_APP_ENDING; i++) {
    model.motors[i] = (uint16_t)model.hoverThrust;
  }
  if (model.step % 10u == 0u) {
    beat = (uint16_t)((beat + 1u) % FLIPFLAP_BEAT_WRAP);
    const flipflapStatus_t status = { .phase = FF_PHASE_APPROACH, .active = taken, .beat = beat };
    flipflapHandoffPublish(flipflapHandoffShared(), &status);
  }
}

static void test_that_the_app_timeout_covers_every_core_timeout(void)
{
  boot();
  CHECK(modelParamWrite("flipflap", "armDelay", 0.5));
  CHECK(modelParamWrite("flipflap", "duration", 2.0));
  CHECK(modelParamWrite("flipflap", "flipTimeout", 1.0));
  CHECK(modelParamWrite("flipflap", "flapTimeout", 1.0));
  modelRunMs(10);
  /* A controller that takes the start and ticks but never ends: only the
   * app's own timeout can. */
  model.controllerSilent = true;
  model.runMotorHook = tickForeverInApproach;
  startManeuver();
  modelRunMs(4000);
  CHECK(flipflapAppState() == FLIPFLAP_APP_RUNNING);
  modelRunMs(FLIPFLAP_APP_TIMEOUT_MARGIN_MS + 100u);
  CHECK(flipflapAppState() == FLIPFLAP_APP_ENDING);
  CHECK(flipflapAppLastEnd() == FLIPFLAP_END_TIMEOUT);
  CHECK(modelMotorsOff());
}

static void test_that_a_start_is_refused_when_the_supervisor_does_not_allow_flight(void)
{
  boot();
  modelSupervisorSet(MODEL_SUP_LOCKED);
  CHECK(modelParamWrite("flipflap", "go", 1));
  modelRunMs(30);
  CHECK(flipflapAppState() == FLIPFLAP_APP_IDLE);
  CHECK(go() == 0.0);
  CHECK(tumble() == 1.0);
  CHECK(phase() == FF_PHASE_IDLE);
  CHECK(modelConsoleHas("start refused"));
}

static void test_that_go_during_the_end_hold_is_ignored(void)
{
  boot();
  startManeuver();
  CHECK(modelParamWrite("flipflap", "go", 0));
  modelRunMs(100);
  CHECK(flipflapAppState() == FLIPFLAP_APP_ENDING);
  CHECK(modelParamWrite("flipflap", "go", 1));
  modelRunMs(20);
  CHECK(go() == 0.0);
  CHECK(flipflapAppState() == FLIPFLAP_APP_ENDING);
  modelRunMs(FLIPFLAP_APP_END_HOLD_MS);
  CHECK(flipflapAppState() == FLIPFLAP_APP_IDLE);
  /* and a second maneuver starts after it */
  takeOffAgain();
  startManeuver();
  CHECK(phase() == FF_PHASE_APPROACH);
}

static void test_that_the_handoff_keeps_a_request_until_it_is_taken(void)
{
  flipflapHandoff_t h;
  ffConfig_t c;
  ffConfig_t got;
  memset(&c, 0, sizeof(c));
  c.approachThrust = 1234u;
  flipflapHandoffInit(&h);
  CHECK(flipflapHandoffTake(&h, &got) == FLIPFLAP_REQUEST_NONE);
  CHECK(flipflapHandoffPost(&h, FLIPFLAP_REQUEST_START, &c));
  CHECK(flipflapHandoffIsPending(&h));
  c.approachThrust = 1u;
  CHECK(!flipflapHandoffPost(&h, FLIPFLAP_REQUEST_STOP, NULL));
  CHECK(flipflapHandoffTake(&h, &got) == FLIPFLAP_REQUEST_START);
  CHECK(got.approachThrust == 1234u);
  CHECK(!flipflapHandoffIsPending(&h));
  CHECK(flipflapHandoffTake(&h, &got) == FLIPFLAP_REQUEST_NONE);
  CHECK(flipflapHandoffPost(&h, FLIPFLAP_REQUEST_STOP, NULL));
  CHECK(flipflapHandoffTake(&h, &got) == FLIPFLAP_REQUEST_STOP);

  const flipflapStatus_t s = { .phase = 5, .abortReason = 8, .active = true, .handedBack = true,
                               .cause = FLIPFLAP_CAUSE_COUNT - 1, .beat = FLIPFLAP_BEAT_WRAP - 1u };
  flipflapStatus_t r;
  flipflapHandoffPublish(&h, &s);
  flipflapHandoffStatus(&h, &r);
  CHECK(r.phase == 5 && r.abortReason == 8 && r.active && r.handedBack);
  CHECK(r.cause == FLIPFLAP_CAUSE_COUNT - 1 && r.beat == FLIPFLAP_BEAT_WRAP - 1u);
}

static void test_that_the_null_setpoint_test_matches_the_commanders_stop(void)
{
  setpoint_t sp;
  flipflapSetpointNull(&sp);
  CHECK(flipflapSetpointIsNull(&sp));
  flipflapSetpointAttitude(&sp, 0.0f, 0.0f);
  CHECK(flipflapSetpointIsNull(&sp));  /* manual flight at zero thrust */
  sp.thrust = NAN;
  CHECK(flipflapSetpointIsNull(&sp));
  sp.thrust = 1.0f;
  CHECK(!flipflapSetpointIsNull(&sp));
  flipflapSetpointNull(&sp);
  sp.mode.z = modeAbs;                 /* position hold computes its own thrust */
  CHECK(!flipflapSetpointIsNull(&sp));
}

/* ----------------------------------------------------------------- runner */


/* One client packet (a hover setpoint, not a stop) lands at each ms of the
 * app's 10 ms feed cycle, in the approach and in the flap: every one stops
 * the maneuver with motors off from the next stabilizer step on. */
static void clientPacketAt(uint32_t offsetMs, bool inFlap)
{
  boot();
  startManeuver();
  if (inFlap) {
    hitTheWall();
    model.sensors.gyro.y = 200.0f;
    modelRunMs(100);
    model.sensors.gyro.y = -400.0f;
    modelRunMs(30);
    CHECK(phase() == FF_PHASE_FLAP);
  }
  while (model.nowMs % FLIPFLAP_APP_PERIOD_MS != 0u) {
    modelRunMs(1);
  }
  modelRunMs(offsetMs);
  CHECK(!modelMotorsOff());
  clientHover(30000.0f);
  modelRunMs(1);
  if (!inFlap) {
    /* In the approach the client's setpoint flies from that very sample: no motor drop. */
    for (int i = 0; i < 30; i++) {
      CHECK(model.motors[0] == 30000u && model.motors[3] == 30000u);
      modelRunMs(1);
      clientHover(30000.0f);
    }
    CHECK(flipflapAppState() == FLIPFLAP_APP_IDLE);
    CHECK(flipflapAppLastEnd() == FLIPFLAP_END_CLIENT);
    CHECK(tumble() == 1.0);
    return;
  }
  CHECK(modelMotorsOff());
  modelRunMs(30);
  CHECK(modelMotorsOff());
  CHECK(flipflapAppState() == FLIPFLAP_APP_ENDING);
  CHECK(flipflapAppLastEnd() == FLIPFLAP_END_CLIENT);
  CHECK(phase() == FF_PHASE_ABORT && flipflapControllerOutput()->abortReason == FF_ABORT_STOP);
  modelRunMs(FLIPFLAP_APP_END_HOLD_MS + 100u);
  CHECK(flipflapAppState() == FLIPFLAP_APP_IDLE);
  CHECK(tumble() == 1.0);
}

static void test_that_a_lone_client_setpoint_at_any_phase_of_the_feed_cycle_stops_the_maneuver(void)
{
  for (uint32_t offset = 0; offset < FLIPFLAP_APP_PERIOD_MS; offset++) {
    clientPacketAt(offset, false);
    clientPacketAt(offset, true);
  }
}

static void test_that_the_planners_null_setpoint_at_boot_does_not_stop_the_maneuver(void)
{
  boot();
  model.planner = MODEL_PLANNER_IDLE; /* stopped, as it boots: a null setpoint at 100 Hz at the app's priority */
  model.controllerParam = (uint8_t)ControllerTypeOot;
  modelRunMs(50);
  CHECK(model.planner == MODEL_PLANNER_IDLE && model.plannerWrites > 0);
  startManeuver();
  CHECK(model.planner == MODEL_PLANNER_DISABLED);
  const int writes = model.plannerWrites;
  modelRunMs(500);
  CHECK(model.plannerWrites == writes);
  CHECK(phase() == FF_PHASE_APPROACH && !modelMotorsOff());
  CHECK(flipflapAppState() == FLIPFLAP_APP_RUNNING);
  CHECK(modelParamWrite("flipflap", "go", 0));
  CHECK(runUntilEnding(100) < 100);
  modelRunMs(FLIPFLAP_APP_END_HOLD_MS + 100u);
  /* handed back as it booted: stopped, motors off, a takeoff accepted again */
  CHECK(flipflapAppState() == FLIPFLAP_APP_IDLE);
  CHECK(model.planner == MODEL_PLANNER_IDLE && model.plannerStopCalls == 1);
  modelRunMs(30);
  CHECK(model.plannerWrites > writes && modelMotorsOff());
}

static void test_that_a_hovering_planner_neither_flies_the_maneuver_nor_resumes_its_hover_after_it(void)
{
  boot();
  model.planner = MODEL_PLANNER_FLYING; /* a client's takeoff: hovering at 0.5 m */
  model.plannerHoverZ = 0.5f;
  modelRunMs(50);
  CHECK(model.pidSetpoint.mode.z == modeAbs);
  startManeuver();
  for (int i = 0; i < 1000; i++) {
    modelRunMs(1);
    CHECK(model.pidCalls == 0 || model.pidSetpoint.mode.z == modeDisable);
    model.pidCalls = 0;
  }
  CHECK(flipflapAppState() == FLIPFLAP_APP_RUNNING || flipflapAppState() == FLIPFLAP_APP_ENDING);
  CHECK(modelParamWrite("flipflap", "go", 0));
  modelRunMs(FLIPFLAP_APP_END_HOLD_MS + 100u);
  CHECK(flipflapAppState() == FLIPFLAP_APP_IDLE);
  /* the hand-back stops the planner: motors off, not back to the hover point */
  CHECK(model.planner == MODEL_PLANNER_IDLE);
  for (int i = 0; i < 100; i++) {
    modelRunMs(1);
    CHECK(modelMotorsOff());
    CHECK(model.pidSetpoint.mode.z == modeDisable);
  }
}

/* go = 1 and run until the app has posted the START, the controller not yet taken it. */
static void postStartUntaken(void)
{
  model.state.attitude.pitch = -30.0f;
  CHECK(modelParamWrite("flipflap", "go", 1));
  for (uint32_t i = 0; i < FLIPFLAP_APP_PREFEED_MS + 20u && flipflapAppState() != FLIPFLAP_APP_RUNNING; i++) {
    modelRunMs(1);
  }
  CHECK(flipflapAppState() == FLIPFLAP_APP_RUNNING);
  CHECK(flipflapHandoffIsPending(flipflapHandoffShared()));
}

/* After a start that went wrong: ended within 30 ms, motors off from then on. */
static void checkEndsWithMotorsOff(flipflapEnd_t reason)
{
  modelRunMs(30);
  CHECK(flipflapAppState() == FLIPFLAP_APP_ENDING);
  CHECK(flipflapAppLastEnd() == reason);
  for (int i = 0; i < 500; i++) {
    modelRunMs(1);
    CHECK(modelMotorsOff());
  }
}

static void test_that_a_controller_tick_anywhere_inside_the_start_sees_the_approach_not_a_stale_setpoint(void)
{
  boot();
  clientHover(30000.0f); /* a client flew it until 0.6 s ago (no longer streaming), at the client's priority */
  modelRunMs(600);
  model.preemptApp = true; /* a 100 Hz tick inside every planner/priority call of the app */
  startManeuver();
  model.preemptApp = false;
  modelRunMs(100);
  CHECK(flipflapAppState() == FLIPFLAP_APP_RUNNING);
  CHECK(phase() == FF_PHASE_APPROACH && !modelMotorsOff());
}

static void test_that_a_controller_reinit_between_the_start_and_its_take_ends_with_motors_off(void)
{
  boot();
  postStartUntaken();
  controllerOutOfTreeInit(); /* stabilizer.controller = 0 */
  checkEndsWithMotorsOff(FLIPFLAP_END_CONTROLLER);
  modelRunMs(FLIPFLAP_APP_END_HOLD_MS);
  CHECK(flipflapAppState() == FLIPFLAP_APP_IDLE);
  /* and the next maneuver starts normally */
  takeOffAgain();
  startManeuver();
  modelRunMs(100);
  CHECK(phase() == FF_PHASE_APPROACH && !modelMotorsOff());
}

static void test_that_a_start_wiped_from_the_handoff_ends_the_maneuver_within_one_beat(void)
{
  boot();
  postStartUntaken();
  /* What a controller that reset the handoff did: the START gone, not taken. */
  flipflapHandoffInit(flipflapHandoffShared());
  checkEndsWithMotorsOff(FLIPFLAP_END_CONTROLLER);
}

static void test_that_a_controller_reinit_during_the_flap_ends_the_maneuver_with_motors_off(void)
{
  boot();
  startManeuver();
  hitTheWall();
  model.sensors.gyro.y = 200.0f;
  modelRunMs(100);
  model.sensors.gyro.y = -400.0f;
  modelRunMs(30);
  CHECK(phase() == FF_PHASE_FLAP && !modelMotorsOff());
  controllerOutOfTreeInit(); /* stabilizer.controller = 0 */
  for (int i = 0; i < 50; i++) {
    modelRunMs(1);
    CHECK(modelMotorsOff());
  }
  CHECK(flipflapAppState() == FLIPFLAP_APP_ENDING);
  CHECK(flipflapAppLastEnd() == FLIPFLAP_END_CONTROLLER);
  modelRunMs(FLIPFLAP_APP_END_HOLD_MS + 100u);
  CHECK(flipflapAppState() == FLIPFLAP_APP_IDLE);
  /* and the next maneuver starts normally */
  takeOffAgain();
  startManeuver();
  CHECK(phase() == FF_PHASE_APPROACH && !modelMotorsOff());
}

static void test_that_a_maneuver_across_the_step_counter_wrap_runs_on(void)
{
  boot();
  model.step = UINT32_MAX - 300u - FLIPFLAP_APP_PREFEED_MS - 30u;  /* wraps 300 ms into the approach */
  startManeuver();
  modelRunMs(600);
  CHECK(model.step < 1000u); /* wrapped */
  CHECK(phase() == FF_PHASE_APPROACH);
  CHECK(flipflapControllerOutput()->abortReason == FF_ABORT_NONE);
}

/* The stabilizer is paced by the IMU: at 950 and 1050 Hz a 100 Hz tick is
 * 10.5 and 9.5 ms. The tracked pitch must follow real time. */
static void trackedPitchAt(uint32_t stepUs)
{
  boot();
  model.stepUs = stepUs;
  startManeuver();
  hitTheWall();
  /* the dither (+-1e-3 deg/s, alternating) keeps the stuck check quiet and cancels out */
  do {
    modelRunMs(1);
  } while (model.step % 10u != 0u); /* a 100 Hz tick has just run */
  const double before = flipflapControllerOutput()->pitchQ16 / 65536.0;
  const uint64_t t0 = model.nowUs;
  model.sensors.gyro.y = -400.0f; /* nose up at 400 deg/s */
  modelRunMs(300);                /* exactly 30 ticks, each integrating its own elapsed time */
  const double after = flipflapControllerOutput()->pitchQ16 / 65536.0;
  const double trueDeg = 400.0 * (double)(model.nowUs - t0) * 1e-6;
  const double swing = after - before;
  CHECK(fabs(swing - trueDeg) <= 0.002 * trueDeg);
  CHECK(fabs(trueDeg - 120.0) > 0.04 * 120.0); /* 10 ms per tick would be 4-5 % off here */
  CHECK(phase() == FF_PHASE_FLIP);
}

static void test_that_the_tracked_pitch_follows_real_time_at_950_and_1050_hz_imu_rates(void)
{
  trackedPitchAt(1053u);
  trackedPitchAt(952u);
}

/* go refused: the reason on the console and in flipflapApp.refused, go back to 0, motors untouched. */
static void checkRefused(flipflapRefused_t why)
{
  modelConsoleClear();
  CHECK(modelParamWrite("flipflap", "go", 1));
  modelRunMs(FLIPFLAP_APP_PREFEED_MS + 50u);
  CHECK(flipflapAppLastRefusal() == why);
  CHECK(flipflapAppState() == FLIPFLAP_APP_IDLE);
  CHECK(modelConsoleHas("start refused"));
  CHECK(go() == 0.0);
  CHECK(phase() == FF_PHASE_IDLE);
}

static void test_that_go_on_the_floor_is_refused_as_not_flying_unless_in_bench_mode(void)
{
  boot();
  modelSupervisorSet(MODEL_SUP_LANDED); /* supervisorCanFly() is true here, supervisorIsFlying() false */
  model.planner = MODEL_PLANNER_IDLE;
  checkRefused(FLIPFLAP_REFUSED_NOT_FLYING);
  CHECK(modelParamWrite("flipflap", "bench", 1));
  modelConsoleClear();
  CHECK(modelParamWrite("flipflap", "go", 1));
  modelRunMs(FLIPFLAP_APP_PREFEED_MS + 30u);
  CHECK(modelConsoleHas("BENCH MODE"));
  CHECK(phase() == FF_PHASE_APPROACH);
}

static void test_that_go_with_another_controller_selected_is_refused(void)
{
  boot();
  CHECK(modelParamWrite("stabilizer", "controller", 1)); /* PID */
  modelRunMs(20);
  checkRefused(FLIPFLAP_REFUSED_CONTROLLER);
}

static void test_that_go_while_a_client_streams_is_refused(void)
{
  boot();
  model.clientStreaming = true;
  modelRunMs(100);
  checkRefused(FLIPFLAP_REFUSED_CLIENT);
}

static void test_that_go_with_motor_power_set_enabled_is_refused(void)
{
  boot();
  CHECK(modelParamWrite("motorPowerSet", "enable", 1));
  checkRefused(FLIPFLAP_REFUSED_MOTOR_POWER);
}

static void test_that_go_on_a_crazyflie_21_brushless_is_refused(void)
{
  boot();
  model.deviceType = "C21B";
  checkRefused(FLIPFLAP_REFUSED_PLATFORM);
}

static void test_that_the_sensor_type_read_at_run_time_reaches_the_params(void)
{
  boot();
  ffParams_t p;
  flipflapParamsDefault(&p);
  CHECK(p.sensor == FF_SENSOR_MPU9250);
  CHECK_NEAR(p.impactAcc_g, 0.6, 1e-6);
  model.bmi088 = true;
  flipflapParamsDefault(&p);
  CHECK(p.sensor == FF_SENSOR_BMI088);
  CHECK_NEAR(p.impactAcc_g, 0.9, 1e-6);
  CHECK_NEAR(p.approachDuration_s, 1.5, 1e-6);
}

static void test_that_nothing_prints_or_fires_an_event_from_the_stabilizer_task(void)
{
  boot();
  startManeuver();
  hitTheWall();
  flipThenSwing();
  modelRunMs(1000);
  controllerOutOfTreeInit();
  modelRunMs(100);
  CHECK(model.events > 0);
  CHECK(model.printsInStabilizer == 0);
  CHECK(model.eventsInStabilizer == 0);
}

static void test_that_a_free_fall_in_the_flip_ends_the_maneuver_as_free_fall(void)
{
  boot();
  startManeuver();
  hitTheWall();
  CHECK(phase() == FF_PHASE_FLIP);
  model.sensors.acc.z = 0.0f; /* let go: every axis near 0 g */
  modelRunMs(60);
  CHECK(flipflapAppLastEnd() == FLIPFLAP_END_FREE_FALL);
  CHECK(modelMotorsOff());
}

static void test_that_a_high_level_land_in_the_approach_hands_the_vehicle_to_the_planner(void)
{
  boot();
  startManeuver();
  CHECK(phase() == FF_PHASE_APPROACH);
  CHECK(modelHighLevel(MODEL_HL_LAND) == 0);
  for (int i = 0; i < 30; i++) {
    modelRunMs(1);
    CHECK(!modelMotorsOff());
  }
  CHECK(flipflapAppLastEnd() == FLIPFLAP_END_HIGHLEVEL);
  CHECK(flipflapAppState() == FLIPFLAP_APP_IDLE);
  CHECK(model.planner == MODEL_PLANNER_LANDING && model.pidSetpoint.mode.z == modeAbs);
}

static void test_that_the_pid_mode_change_happens_in_the_level_prefeed_before_the_start(void)
{
  boot();
  modelRunMs(50); /* the planner's position-mode hover */
  const int resets = model.pidResets;
  CHECK(modelParamWrite("flipflap", "go", 1));
  modelRunMs(FLIPFLAP_APP_PREFEED_MS + 30u);
  CHECK(phase() == FF_PHASE_APPROACH);
  CHECK(model.pidResets == resets + 1); /* one reset: position -> attitude modes, none at the START */
  CHECK(model.nowMs - model.pidResetMs >= FLIPFLAP_APP_PREFEED_MS);
}

static void test_that_past_the_approach_the_commander_holds_a_harmless_setpoint(void)
{
  boot();
  startManeuver();
  hitTheWall();
  CHECK(phase() == FF_PHASE_FLIP);
  CHECK(model.setpoint.thrust == 0.0f && model.setpoint.mode.z == modeDisable);
  /* a controller switched to now flies nothing */
  CHECK(modelParamWrite("stabilizer", "controller", 1));
  for (int i = 0; i < 60; i++) {
    modelRunMs(1);
    CHECK(modelMotorsOff());
  }
}


/* ---- the models themselves, against the firmware's behaviour at 2a18fc29 ---- */

static void test_that_the_supervisor_model_lands_after_2_s_without_thrust_and_resets_3_s_later(void)
{
  modelReset();
  controllerOutOfTreeInit();
  flipflapAppInit();
  model.planner = MODEL_PLANNER_IDLE; /* the planner's null setpoint: motors off */
  modelRunMs(1900);
  CHECK(model.supState == MODEL_SUP_FLYING && supervisorIsFlying());
  modelRunMs(200);
  CHECK(model.supState == MODEL_SUP_LANDED && !supervisorIsFlying() && supervisorCanFly());
  modelRunMs(2900);
  CHECK(model.supState == MODEL_SUP_LANDED);
  modelRunMs(200);
  /* Landed -> Reset -> PreFlChecksNotPassed -> Passed (auto-arm) -> Arming -> ReadyToFly, 40 ms each */
  CHECK(model.supState != MODEL_SUP_LANDED);
  modelRunMs(200);
  CHECK(model.supState == MODEL_SUP_READY_TO_FLY && supervisorCanFly() && !supervisorIsFlying());
}

static void test_that_the_supervisor_model_levels_out_a_stale_setpoint_and_locks_after_2_s(void)
{
  modelReset();
  controllerOutOfTreeInit();
  flipflapAppInit();
  model.planner = MODEL_PLANNER_DISABLED; /* nothing refreshes the planner's last hover setpoint */
  modelRunMs(450);
  CHECK(model.supState == MODEL_SUP_FLYING);
  modelRunMs(100);
  CHECK(model.supState == MODEL_SUP_LEVEL_OUT && supervisorIsFlying());
  modelRunMs(1600);
  CHECK(model.supState == MODEL_SUP_LOCKED && !supervisorCanFly() && modelMotorsOff());
}

static void test_that_the_planner_model_takes_off_only_from_idle_and_lands_from_disabled(void)
{
  modelReset();
  model.planner = MODEL_PLANNER_DISABLED;
  CHECK(modelHighLevel(MODEL_HL_TAKEOFF) != 0);
  CHECK(modelHighLevel(MODEL_HL_LAND) == 0 && model.planner == MODEL_PLANNER_LANDING);
  CHECK(modelHighLevel(MODEL_HL_LAND) != 0); /* already landing */
  CHECK(modelHighLevel(MODEL_HL_STOP) == 0 && model.planner == MODEL_PLANNER_IDLE);
  CHECK(modelHighLevel(MODEL_HL_TAKEOFF) == 0 && model.planner == MODEL_PLANNER_FLYING);
  /* a client setpoint above its priority stops it (commander.c:86-89) */
  clientHover(30000.0f);
  CHECK(model.planner == MODEL_PLANNER_IDLE);
}

static void test_that_motor_power_set_overrides_even_the_supervisors_stop(void)
{
  modelReset();
  controllerOutOfTreeInit();
  flipflapAppInit();
  modelSupervisorSet(MODEL_SUP_LOCKED);
  CHECK(modelParamWrite("motorPowerSet", "m1", 1234));
  CHECK(modelParamWrite("motorPowerSet", "enable", 2));
  modelRunMs(5);
  CHECK(model.motors[0] == 1234u && model.motors[3] == 1234u);
}

typedef struct {
  const char *name;
  void (*fn)(void);

} testCase_t;

/* The cut watch: a hit between two core ticks stops the motors on its own
 * stabilizer step; the core confirms it at its next tick. */
static void test_that_a_hit_between_core_ticks_stops_the_motors_on_its_own_step(void)
{
  boot();
  startManeuver();
  modelRunMs(200);
  while ((model.step + 1u) % 10u != 3u) {  /* the next step is 3 after a core tick */
    modelRunMs(1);
  }
  CHECK(phase() == FF_PHASE_APPROACH);
  CHECK(model.control.controlMode == controlModeLegacy);
  model.sensors.acc.x = -4.0f;
  modelRunMs(1);
  model.sensors.acc.x = 0.0f;
  CHECK(phase() == FF_PHASE_APPROACH); /* no core tick yet */
  CHECK(model.control.controlMode == controlModeForce);
  for (int i = 0; i < STABILIZER_NR_OF_MOTORS; i++) {
    CHECK(model.control.normalizedForces[i] == 0.0f);
  }
  modelRunMs(6);
  CHECK(phase() == FF_PHASE_APPROACH && model.control.controlMode == controlModeForce); /* still cut */
  modelRunMs(1); /* the tick: the core confirms */
  CHECK(phase() == FF_PHASE_IMPACT);
}

/* ---------------------------------------------------------------- motor-cut probe */

/* Flying level and still over a flow deck at z_m, for long enough to probe. */
static void probeReady(float z_m)
{
  boot();
  model.deckFlow2 = 1u;
  model.state.position.z = z_m;
  model.state.velocity.z = 0.0f;
  modelRunMs(FLIPFLAP_PROBE_STILL_MS + 100u);
}

static void test_that_a_probe_clears_its_enable_and_cuts_every_motor_for_probe_ms(void)
{
  probeReady(1.0f);
  CHECK(modelParamWrite("flipflap", "probeMs", 20));
  CHECK(modelParamWrite("flipflap", "probeEnable", 1));
  uint32_t off = 0u;
  for (int i = 0; i < 100; i++) {
    modelRunMs(1);
    off += modelMotorsOff() ? 1u : 0u;
  }
  CHECK(off == 20u);
  CHECK(modelParamRead("flipflap", "probeEnable") == 0.0);
  CHECK(flipflapAppLastRefusal() == FLIPFLAP_REFUSED_NONE);
  CHECK(model.probeEvents == 1);
  CHECK(model.printsInStabilizer == 0 && model.eventsInStabilizer == 0);
}

static void test_that_a_probe_with_a_nan_height_is_refused_as_too_low(void)
{
  probeReady(NAN);
  CHECK(modelParamWrite("flipflap", "probeEnable", 1));
  modelRunMs(100);
  CHECK(flipflapAppLastRefusal() == FLIPFLAP_REFUSED_TOO_LOW);
  CHECK(modelParamRead("flipflap", "probeEnable") == 0.0);
  CHECK(model.probeEvents == 0 && !modelMotorsOff());
}

static void test_that_a_go_during_the_probes_cut_is_refused_and_the_cut_ends_on_time(void)
{
  probeReady(1.0f);
  CHECK(modelParamWrite("flipflap", "probeMs", 40));
  CHECK(modelParamWrite("flipflap", "probeEnable", 1));
  while (!modelMotorsOff() && model.nowMs < 5000u) {
    modelRunMs(1);
  }
  CHECK(modelParamWrite("flipflap", "go", 1));
  modelRunMs(11);
  CHECK(flipflapAppLastRefusal() == FLIPFLAP_REFUSED_PREVIOUS);
  CHECK(flipflapAppState() == FLIPFLAP_APP_IDLE);
  modelRunMs(30);
  CHECK(!modelMotorsOff());
  CHECK(phase() == FF_PHASE_IDLE);
}

#define TEST(fn) { #fn, fn }
static const testCase_t tests[] = {
  TEST(test_that_a_hit_between_core_ticks_stops_the_motors_on_its_own_step),
  TEST(test_that_an_out_of_range_param_is_refused_and_the_last_valid_value_stays),
  TEST(test_that_nan_and_infinite_params_are_refused),
  TEST(test_that_a_param_refused_by_a_cross_check_is_put_back),
  TEST(test_that_a_valid_param_change_flies_in_the_next_maneuver),
  TEST(test_that_a_param_written_during_a_maneuver_waits_for_the_next_one),
  TEST(test_that_flap_drives_only_the_rear_pair),
  TEST(test_that_attitude_flight_is_only_the_approach),
  TEST(test_that_a_full_maneuver_perches_with_the_rear_pair_in_flap),
  TEST(test_that_the_command_is_held_between_core_ticks),
  TEST(test_that_the_commander_is_fed_every_100_ms_or_faster_through_the_maneuver),
  TEST(test_that_the_tumble_check_is_restored_after_every_ending),
  TEST(test_that_a_silent_controller_ends_the_maneuver_and_restores_the_tumble_check),
  TEST(test_that_a_null_setpoint_gives_motors_off_and_stops_the_maneuver),
  TEST(test_that_supervisor_refusal_gives_motors_off_at_once),
  TEST(test_that_idle_flies_the_commanders_setpoint_and_a_null_one_is_motors_off),
  TEST(test_that_a_nan_or_infinite_sensor_value_gives_motors_off),
  TEST(test_that_a_missed_wall_ends_level_at_hover_thrust_for_a_second_then_the_planner_lands_it),
  TEST(test_that_the_flip_times_out_to_motors_off),
  TEST(test_that_the_app_timeout_covers_every_core_timeout),
  TEST(test_that_a_start_is_refused_when_the_supervisor_does_not_allow_flight),
  TEST(test_that_go_during_the_end_hold_is_ignored),
  TEST(test_that_the_handoff_keeps_a_request_until_it_is_taken),
  TEST(test_that_the_null_setpoint_test_matches_the_commanders_stop),
  TEST(test_that_a_lone_client_setpoint_at_any_phase_of_the_feed_cycle_stops_the_maneuver),
  TEST(test_that_the_planners_null_setpoint_at_boot_does_not_stop_the_maneuver),
  TEST(test_that_a_hovering_planner_neither_flies_the_maneuver_nor_resumes_its_hover_after_it),
  TEST(test_that_a_controller_tick_anywhere_inside_the_start_sees_the_approach_not_a_stale_setpoint),
  TEST(test_that_a_controller_reinit_between_the_start_and_its_take_ends_with_motors_off),
  TEST(test_that_a_start_wiped_from_the_handoff_ends_the_maneuver_within_one_beat),
  TEST(test_that_a_controller_reinit_during_the_flap_ends_the_maneuver_with_motors_off),
  TEST(test_that_go_on_the_floor_is_refused_as_not_flying_unless_in_bench_mode),
  TEST(test_that_go_with_another_controller_selected_is_refused),
  TEST(test_that_go_while_a_client_streams_is_refused),
  TEST(test_that_go_with_motor_power_set_enabled_is_refused),
  TEST(test_that_go_on_a_crazyflie_21_brushless_is_refused),
  TEST(test_that_the_sensor_type_read_at_run_time_reaches_the_params),
  TEST(test_that_nothing_prints_or_fires_an_event_from_the_stabilizer_task),
  TEST(test_that_a_free_fall_in_the_flip_ends_the_maneuver_as_free_fall),
  TEST(test_that_a_high_level_land_in_the_approach_hands_the_vehicle_to_the_planner),
  TEST(test_that_the_pid_mode_change_happens_in_the_level_prefeed_before_the_start),
  TEST(test_that_past_the_approach_the_commander_holds_a_harmless_setpoint),
  TEST(test_that_the_supervisor_model_lands_after_2_s_without_thrust_and_resets_3_s_later),
  TEST(test_that_the_supervisor_model_levels_out_a_stale_setpoint_and_locks_after_2_s),
  TEST(test_that_the_planner_model_takes_off_only_from_idle_and_lands_from_disabled),
  TEST(test_that_motor_power_set_overrides_even_the_supervisors_stop),
  TEST(test_that_a_maneuver_across_the_step_counter_wrap_runs_on),
  TEST(test_that_the_tracked_pitch_follows_real_time_at_950_and_1050_hz_imu_rates),
  TEST(test_that_a_probe_clears_its_enable_and_cuts_every_motor_for_probe_ms),
  TEST(test_that_a_probe_with_a_nan_height_is_refused_as_too_low),
  TEST(test_that_a_go_during_the_probes_cut_is_refused_and_the_cut_ends_on_time),
};

static const char *paramTypeName(uint8_t type)
{
  switch (type) {
    case PARAM_UINT8:
      return "UINT8";
    case PARAM_UINT16:
      return "UINT16";
    case PARAM_UINT32:
      return "UINT32";
    case PARAM_FLOAT:
      return "FLOAT";
    default:
      return "?";
  }
}

static const char *logTypeName(uint8_t type)
{
  switch (type) {
    case LOG_UINT8:
      return "UINT8";
    case LOG_UINT16:
      return "UINT16";
    case LOG_UINT32:
      return "UINT32";
    case LOG_FLOAT:
      return "FLOAT";
    default:
      return "?";
  }
}


static int listNames(void)
{
  const char *group = NULL;
  for (size_t i = 0; i < modelParamCount(); i++) {
    const struct param_s *p = modelParamAt(i, &group);
    printf("param %s.%s %s\n", group, p->name, paramTypeName(p->type));
  }
  for (size_t i = 0; i < modelLogCount(); i++) {
    const struct log_s *l = modelLogAt(i, &group);
    printf("log %s.%s %s\n", group, l->name, logTypeName(l->type));
  }
  printf("event flipflapPhase\n");
  for (int k = 0; k < FLIPFLAP_END_COUNT; k++) {
    printf("end %s\n", flipflapAppEndName(k));
  }
  for (int k = 0; k < FLIPFLAP_REFUSED_COUNT; k++) {
    printf("refused %s\n", flipflapAppRefusalName(k));
  }
  return 0;
}

int main(int argc, char **argv)
{
  if (argc > 1 && strcmp(argv[1], "--list-names") == 0) {
    return listNames();
  }
  const char *only = (argc > 1) ? argv[1] : NULL;
  int passed = 0;
  int failed = 0;
  for (size_t i = 0; i < sizeof(tests) / sizeof(tests[0]); i++) {
    if (only != NULL && strcmp(only, tests[i].name) != 0) {
      continue;
    }
    fflush(stdout);
    fflush(stderr);
    const pid_t pid = fork();
    if (pid == 0) {
      failures = 0;
      tests[i].fn();
      fflush(stdout);
      _exit(failures == 0 ? 0 : 1);
    }
    int status = 0;
    const bool ok = pid > 0 && waitpid(pid, &status, 0) == pid && WIFEXITED(status) &&
                    WEXITSTATUS(status) == 0;
    printf("%s %s\n", ok ? "PASS" : "FAIL", tests[i].name);
    if (ok) {
      passed++;
    } else {
      failed++;
    }
  }
  printf("%d passed, %d failed\n", passed, failed);
  return failed == 0 ? 0 : 1;
}
