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

#include "commander.h"
#include "controller.h"
#include "fakes.h"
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
  fakeReset();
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
    fakeRunMs(1);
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
  return fakeParamRead("supervisor", "tmblChckEn");
}

static double go(void)
{
  return fakeParamRead("flipflap", "go");
}

/* A client hovering the vehicle with attitude setpoints. */
static void clientHover(float thrust)
{
  setpoint_t sp;
  flipflapSetpointAttitude(&sp, 0.0f, thrust);
  commanderSetSetpoint(&sp, COMMANDER_PRIORITY_CRTP);
}

/* go = 1, then run until the approach is flying (start taken). */
static void startManeuver(void)
{
  fake.state.attitude.pitch = -30.0f;
  CHECK(fakeParamWrite("flipflap", "go", 1));
  fakeRunMs(30);
}

/* Approach for armDelay + a margin, then one tick of a wall hit along -x. */
static void hitTheWall(void)
{
  fakeRunMs(600);
  fake.sensors.acc.x = -4.0f;
  fakeRunMs(10);
  fake.sensors.acc.x = 0.0f;
  fakeRunMs(10); /* the core reports the impact tick itself, then the flip */
}

/* Flip up (theta falling), then swing down (theta rising) to hanging, then still. */
static void flipThenSwing(void)
{
  fake.sensors.gyro.y = 200.0f;   /* theta falling at 3.5 rad/s: arms the flap */
  fakeRunMs(100);
  fake.sensors.gyro.y = -400.0f;  /* theta rising: the flap brakes the swing */
  fakeRunMs(350);
  fake.sensors.gyro.y = 0.0f;
}

static int feedGapMaxMs(uint32_t fromMs, uint32_t toMs)
{
  uint32_t last = fromMs;
  int gap = 0;
  for (int i = 0; i < fake.feeds; i++) {
    if (fake.feedMs[i] < fromMs || fake.feedMs[i] > toMs) {
      continue;
    }
    const int d = (int)(fake.feedMs[i] - last);
    gap = d > gap ? d : gap;
    last = fake.feedMs[i];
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
  fakeMotorForces(f);
  const uint8_t p = phase();
  if (p == FF_PHASE_FLAP) {
    watch.flapCalls++;
    watch.flapFrontOn += (f[0] != 0.0f || f[3] != 0.0f);
    watch.flapRearOn += (f[1] > 0.0f && f[2] > 0.0f);
  } else if (p == FF_PHASE_FLIP || p == FF_PHASE_IMPACT || p == FF_PHASE_PERCHED ||
             p == FF_PHASE_ABORT) {
    watch.flipCallsMotorsOn += !fakeMotorsOff();
  }
}

/* ------------------------------------------------------------------ tests */

static void test_that_an_out_of_range_param_is_refused_and_the_last_valid_value_stays(void)
{
  boot();
  CHECK(fakeParamWrite("flipflap", "kd", 2.0));
  fakeRunMs(10);
  CHECK_NEAR(fakeParamRead("flipflap", "kd"), 2.0, 1e-6);

  fakeConsoleClear();
  CHECK(fakeParamWrite("flipflap", "kd", 500.0));
  fakeRunMs(10);
  CHECK_NEAR(fakeParamRead("flipflap", "kd"), 2.0, 1e-6);
  CHECK(fakeConsoleHas("flipflap.kd"));
  CHECK(fakeConsoleHas(ffErrorName(FF_ERR_KD)));
  CHECK(fakeConsoleHas("refused"));
  CHECK_NEAR(flipflapParamsValid()->kd, 2.0, 1e-6);
}

static void test_that_nan_and_infinite_params_are_refused(void)
{
  boot();
  CHECK(fakeParamWrite("flipflap", "kp", NAN));
  fakeRunMs(10);
  CHECK_NEAR(fakeParamRead("flipflap", "kp"), defaults().kp, 1e-6);
  CHECK(fakeParamWrite("flipflap", "pitch", INFINITY));
  fakeRunMs(10);
  CHECK_NEAR(fakeParamRead("flipflap", "pitch"), defaults().approachPitch_deg, 1e-6);
  CHECK(fakeConsoleHas("flipflap.pitch"));
}

static void test_that_a_param_refused_by_a_cross_check_is_put_back(void)
{
  boot();
  /* The detector must arm before the approach times out. */
  CHECK(fakeParamWrite("flipflap", "armDelay", (double)defaults().approachDuration_s + 1.0));
  fakeRunMs(10);
  CHECK_NEAR(fakeParamRead("flipflap", "armDelay"), defaults().armDelay_s, 1e-6);
  CHECK(fakeConsoleHas("flipflap.armDelay"));
  CHECK(fakeParamWrite("flipflap", "strategy", 7));
  fakeRunMs(10);
  CHECK(fakeParamRead("flipflap", "strategy") == (double)defaults().strategy);
}

static void test_that_a_valid_param_change_flies_in_the_next_maneuver(void)
{
  boot();
  CHECK(fakeParamWrite("flipflap", "pitch", 20.0));
  CHECK(fakeParamWrite("flipflap", "thrust", 0.447)); /* N: the paper's 52000 raw by Foerster's map */
  fakeRunMs(10);
  startManeuver();
  CHECK(phase() == FF_PHASE_APPROACH);
  CHECK_NEAR(fake.pidSetpoint.attitude.pitch, -20.0, 1e-3);
  CHECK_NEAR(fake.pidSetpoint.thrust, (double)ffAdapterThrustCommandFromN(0.447f), 0.5);
  CHECK_NEAR(fake.pidSetpoint.thrust, 52000.0, 40.0);
  CHECK(fake.pidSetpoint.mode.roll == modeAbs && fake.pidSetpoint.mode.pitch == modeAbs);
  CHECK(fake.pidSetpoint.mode.yaw == modeVelocity && fake.pidSetpoint.attitudeRate.yaw == 0.0f);
  CHECK(fake.pidSetpoint.attitude.roll == 0.0f);
}

static void test_that_a_param_written_during_a_maneuver_waits_for_the_next_one(void)
{
  boot();
  startManeuver();
  CHECK(fakeParamWrite("flipflap", "pitch", 10.0));
  fakeRunMs(30);
  CHECK_NEAR(fake.pidSetpoint.attitude.pitch, -defaults().approachPitch_deg, 1e-3);
  CHECK(fakeParamWrite("flipflap", "go", 0));
  fakeRunMs(FLIPFLAP_APP_END_HOLD_MS + 50u);
  CHECK(flipflapAppState() == FLIPFLAP_APP_IDLE);
  startManeuver();
  CHECK(phase() == FF_PHASE_APPROACH);
  CHECK_NEAR(fake.pidSetpoint.attitude.pitch, -10.0, 1e-3);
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
  fake.runMotorHook = watchMotors;
  CHECK(tumble() == 1.0);

  startManeuver();
  CHECK(phase() == FF_PHASE_APPROACH);
  CHECK(tumble() == 0.0);
  CHECK(flipflapAppState() == FLIPFLAP_APP_RUNNING);
  const int pidBefore = fake.pidCalls;
  fakeRunMs(10);
  CHECK(fake.pidCalls == pidBefore + 10); /* the PID runs every ms in the approach */
  CHECK(fake.control.controlMode == controlModeLegacy);
  CHECK_NEAR(fake.control.thrust, (double)ffAdapterThrustCommandFromN(defaults().approachThrust_N), 0.5);

  hitTheWall();
  CHECK(phase() == FF_PHASE_FLIP);
  CHECK(fakeMotorsOff());
  CHECK(flipflapControllerOutput()->impactTick != 0u);

  flipThenSwing();
  CHECK(runUntilEnding(1000) < 1000);
  CHECK(phase() == FF_PHASE_PERCHED);
  CHECK(fakeMotorsOff());
  CHECK(watch.flapCalls > 0);
  CHECK(watch.flapRearOn > 0);
  CHECK(watch.flapFrontOn == 0);
  CHECK(watch.flipCallsMotorsOn == 0);
  CHECK(flipflapAppState() == FLIPFLAP_APP_ENDING);
  CHECK(flipflapAppLastEnd() == FLIPFLAP_END_PERCHED);
  CHECK(go() == 0.0);

  /* The phase events: approach, impact, flip, flap, perched, each with its tick. */
  CHECK(fake.eventName != NULL && strcmp(fake.eventName, "flipflapPhase") == 0);
  CHECK(fake.events == 5);
  CHECK(fake.eventPhase[0] == FF_PHASE_APPROACH);
  CHECK(fake.eventPhase[1] == FF_PHASE_IMPACT);
  CHECK(fake.eventPhase[2] == FF_PHASE_FLIP);
  CHECK(fake.eventPhase[3] == FF_PHASE_FLAP);
  CHECK(fake.eventPhase[4] == FF_PHASE_PERCHED);
  CHECK(fake.eventTick[1] == flipflapControllerOutput()->impactTick);
  CHECK(fake.eventTick[2] == fake.eventTick[1] + 1u);
  for (int i = 1; i < 5; i++) {
    CHECK(fake.eventTick[i - 1] < fake.eventTick[i]);
  }

  /* End hold: motors off, tumble check still off, then restored. */
  fakeRunMs(FLIPFLAP_APP_END_HOLD_MS - 20u);
  CHECK(tumble() == 0.0);
  CHECK(fakeMotorsOff());
  fakeRunMs(40);
  CHECK(tumble() == 1.0);
  CHECK(flipflapAppState() == FLIPFLAP_APP_IDLE);
  CHECK(fake.relaxCalls == 2); /* at the start (a client outranks the app) and at the hand-back */
  fakeRunMs(30);
  CHECK(phase() == FF_PHASE_IDLE);
  CHECK(fake.eventPhase[fake.events - 1] == FF_PHASE_IDLE);
  CHECK(fake.badModeCalls == 0);
}

static void test_that_the_command_is_held_between_core_ticks(void)
{
  boot();
  startManeuver();
  flipflapStatus_t before;
  flipflapStatus_t after;
  flipflapHandoffStatus(flipflapHandoffShared(), &before);
  fakeRunMs(1000);
  flipflapHandoffStatus(flipflapHandoffShared(), &after);
  CHECK(((after.beat - before.beat) & 0x7fff) == 100); /* 100 Hz, not 1 kHz */
}

static void test_that_the_commander_is_fed_every_100_ms_or_faster_through_the_maneuver(void)
{
  boot();
  const uint32_t startMs = fake.nowMs;
  startManeuver();
  hitTheWall();
  flipThenSwing();
  fakeRunMs(400 + FLIPFLAP_APP_END_HOLD_MS + 100u);
  CHECK(flipflapAppState() == FLIPFLAP_APP_IDLE);
  CHECK(fake.feeds > 100);
  CHECK(fake.lastPriority == COMMANDER_PRIORITY_HIGHLEVEL);
  CHECK(fake.refusedFeeds == 0);
  /* From the start to the end of the end hold, never a gap over 100 ms. */
  uint32_t lastFeed = fake.feedMs[fake.feeds - 1];
  CHECK(feedGapMaxMs(startMs + 10u, lastFeed) <= 100);
  /* Feeds while running are flight setpoints, the last ones null (motors off). */
  CHECK(!fake.feedNull[0]);
  CHECK(fake.feedNull[fake.feeds - 1]);
}

static void endWithTumbleCheck(double tumbleBefore, void (*ending)(void), flipflapEnd_t expected)
{
  boot();
  CHECK(fakeParamWrite("supervisor", "tmblChckEn", tumbleBefore));
  startManeuver();
  CHECK(tumble() == 0.0);
  ending();
  fakeRunMs(50);
  CHECK(flipflapAppState() == FLIPFLAP_APP_ENDING);
  CHECK(flipflapAppLastEnd() == expected);
  CHECK(fakeMotorsOff());
  CHECK(go() == 0.0);
  fakeRunMs(FLIPFLAP_APP_END_HOLD_MS + 50u);
  CHECK(flipflapAppState() == FLIPFLAP_APP_IDLE);
  CHECK(tumble() == tumbleBefore);
}

static void endByStop(void)
{
  CHECK(fakeParamWrite("flipflap", "go", 0));
}

static void endByApproachTimeout(void)
{
  fakeRunMs(secondsToMs(defaults().approachDuration_s) + 100u); /* no impact */
}

static void endBySupervisor(void)
{
  fake.canFly = false;
  fakeRunMs(20);
  fake.canFly = true;
}

static void endByNanSensor(void)
{
  fake.sensors.gyro.z = NAN;
  fakeRunMs(20);
  fake.sensors.gyro.z = 0.0f;
}

static void endByControllerReinit(void)
{
  /* stabilizer.controller = 0 (auto) mid-maneuver re-runs the controller's
   * init: the maneuver ends at once with motors off. */
  controllerOutOfTreeInit();
  fakeRunMs(1);
  CHECK(fakeMotorsOff());
  fakeRunMs(20);
}

static void endByPerch(void)
{
  hitTheWall();
  flipThenSwing();
  fakeRunMs(400);
  CHECK(phase() == FF_PHASE_PERCHED);
}

static void test_that_the_tumble_check_is_restored_after_every_ending(void)
{
  endWithTumbleCheck(1.0, endByPerch, FLIPFLAP_END_PERCHED);
  endWithTumbleCheck(1.0, endByStop, FLIPFLAP_END_STOP);
  endWithTumbleCheck(1.0, endByApproachTimeout, FLIPFLAP_END_ABORT);
  endWithTumbleCheck(1.0, endBySupervisor, FLIPFLAP_END_ABORT);
  endWithTumbleCheck(1.0, endByNanSensor, FLIPFLAP_END_ABORT);
  endWithTumbleCheck(1.0, endByControllerReinit, FLIPFLAP_END_ABORT);
  /* A check that was off before stays off. */
  endWithTumbleCheck(0.0, endByStop, FLIPFLAP_END_STOP);
}

static void test_that_a_silent_controller_ends_the_maneuver_and_restores_the_tumble_check(void)
{
  boot();
  fake.controllerSilent = true;
  CHECK(fakeParamWrite("flipflap", "go", 1));
  fakeRunMs(10 + FLIPFLAP_APP_ACK_TIMEOUT_MS + 20u);
  CHECK(flipflapAppState() == FLIPFLAP_APP_ENDING);
  CHECK(flipflapAppLastEnd() == FLIPFLAP_END_CONTROLLER);
  CHECK(fake.feedNull[fake.feeds - 1]);
  fakeRunMs(FLIPFLAP_APP_END_HOLD_MS + 20u);
  CHECK(tumble() == 1.0);
  CHECK(go() == 0.0);
}

static void test_that_a_null_setpoint_gives_motors_off_and_stops_the_maneuver(void)
{
  boot();
  startManeuver();
  CHECK(!fakeMotorsOff());
  /* A client's stop between two app feeds: zero thrust, z not controlled. */
  fakeRunMs(2);
  setpoint_t stop;
  flipflapSetpointNull(&stop);
  commanderSetSetpoint(&stop, COMMANDER_PRIORITY_CRTP);
  fakeRunMs(1);
  CHECK(fakeMotorsOff());
  fakeRunMs(20);
  CHECK(phase() == FF_PHASE_ABORT);
  CHECK(flipflapControllerOutput()->abortReason == FF_ABORT_STOP);
  CHECK(fakeMotorsOff());
  CHECK(flipflapSetpointIsNull(&stop));
}

static void test_that_supervisor_refusal_gives_motors_off_at_once(void)
{
  boot();
  startManeuver();
  CHECK(!fakeMotorsOff());
  /* The controller itself asks the supervisor, whatever the setpoint says. */
  control_t control;
  fake.canFly = false;
  setpoint_t sp;
  flipflapSetpointAttitude(&sp, -30.0f, 52000.0f);
  controllerOutOfTree(&control, &sp, &fake.sensors, &fake.state, fake.step + 1u);
  CHECK(control.controlMode == controlModeForce);
  for (int i = 0; i < 4; i++) {
    CHECK(control.normalizedForces[i] == 0.0f);
  }
}

static void test_that_idle_flies_the_commanders_setpoint_and_a_null_one_is_motors_off(void)
{
  boot();
  clientHover(40000.0f);
  fakeRunMs(50);
  CHECK(phase() == FF_PHASE_IDLE);
  CHECK(fake.control.controlMode == controlModeLegacy);
  CHECK_NEAR(fake.control.thrust, 40000.0, 0.5);
  CHECK_NEAR(fake.pidSetpoint.thrust, 40000.0, 0.5);
  setpoint_t stop;
  flipflapSetpointNull(&stop);
  commanderSetSetpoint(&stop, COMMANDER_PRIORITY_CRTP);
  fakeRunMs(1);
  CHECK(fakeMotorsOff());
  clientHover(40000.0f);
  fake.canFly = false;
  control_t control;
  controllerOutOfTree(&control, &fake.setpoint, &fake.sensors, &fake.state, fake.step + 1u);
  CHECK(control.controlMode == controlModeForce && control.normalizedForces[1] == 0.0f);
  CHECK(fake.badModeCalls == 0);
}

static void test_that_a_nan_or_infinite_sensor_value_gives_motors_off(void)
{
  const float bad[] = { NAN, INFINITY, -INFINITY };
  for (size_t k = 0; k < sizeof(bad) / sizeof(bad[0]); k++) {
    boot();
    startManeuver();
    CHECK(!fakeMotorsOff());
    fake.sensors.acc.y = bad[k];
    fakeRunMs(10);
    CHECK(phase() == FF_PHASE_ABORT);
    CHECK(flipflapControllerOutput()->abortReason == FF_ABORT_INPUT);
    CHECK(fakeMotorsOff());
  }
  /* A NaN estimator pitch too. */
  boot();
  startManeuver();
  fake.state.attitude.pitch = NAN;
  fakeRunMs(10);
  CHECK(phase() == FF_PHASE_ABORT);
  CHECK(fakeMotorsOff());
}

static void test_that_the_approach_times_out_to_motors_off(void)
{
  boot();
  CHECK(fakeParamWrite("flipflap", "duration", 1.0));
  fakeRunMs(10);
  startManeuver();
  fakeRunMs(900);
  CHECK(phase() == FF_PHASE_APPROACH);
  fakeRunMs(200);
  CHECK(phase() == FF_PHASE_ABORT);
  CHECK(flipflapControllerOutput()->abortReason == FF_ABORT_APPROACH_TIMEOUT);
  CHECK(fakeMotorsOff());
  CHECK(flipflapAppLastEnd() == FLIPFLAP_END_ABORT);
}

static void test_that_the_flip_times_out_to_motors_off(void)
{
  boot();
  startManeuver();
  hitTheWall();
  CHECK(phase() == FF_PHASE_FLIP);
  fakeRunMs(secondsToMs(defaults().flipTimeout_s) - 50u); /* no swing */
  CHECK(phase() == FF_PHASE_FLIP);
  fakeRunMs(100u);
  CHECK(phase() == FF_PHASE_ABORT);
  CHECK(flipflapControllerOutput()->abortReason == FF_ABORT_FLIP_TIMEOUT);
  CHECK(fakeMotorsOff());
}

static void tickForeverInApproach(void)
{
  static uint16_t beat;
  ffConfig_t config;
  (void)flipflapHandoffTake(flipflapHandoffShared(), &config);
  if (fake.step % 10u == 0u) {
    beat = (uint16_t)((beat + 1u) & 0x7fffu);
    const flipflapStatus_t status = { .phase = FF_PHASE_APPROACH, .active = true, .beat = beat };
    flipflapHandoffPublish(flipflapHandoffShared(), &status);
  }
}

static void test_that_the_app_timeout_covers_every_core_timeout(void)
{
  boot();
  CHECK(fakeParamWrite("flipflap", "armDelay", 0.5));
  CHECK(fakeParamWrite("flipflap", "duration", 2.0));
  CHECK(fakeParamWrite("flipflap", "flipTimeout", 1.0));
  CHECK(fakeParamWrite("flipflap", "flapTimeout", 1.0));
  fakeRunMs(10);
  /* A controller that takes the start and ticks but never ends: only the
   * app's own timeout can. */
  fake.controllerSilent = true;
  fake.runMotorHook = tickForeverInApproach;
  startManeuver();
  fakeRunMs(4000);
  CHECK(flipflapAppState() == FLIPFLAP_APP_RUNNING);
  fakeRunMs(FLIPFLAP_APP_TIMEOUT_MARGIN_MS + 100u);
  CHECK(flipflapAppState() == FLIPFLAP_APP_ENDING);
  CHECK(flipflapAppLastEnd() == FLIPFLAP_END_TIMEOUT);
  CHECK(fakeMotorsOff());
}

static void test_that_a_start_is_refused_when_the_supervisor_does_not_allow_flight(void)
{
  boot();
  fake.canFly = false;
  CHECK(fakeParamWrite("flipflap", "go", 1));
  fakeRunMs(30);
  CHECK(flipflapAppState() == FLIPFLAP_APP_IDLE);
  CHECK(go() == 0.0);
  CHECK(tumble() == 1.0);
  CHECK(phase() == FF_PHASE_IDLE);
  CHECK(fakeConsoleHas("start refused"));
}

static void test_that_go_during_the_end_hold_is_ignored(void)
{
  boot();
  startManeuver();
  CHECK(fakeParamWrite("flipflap", "go", 0));
  fakeRunMs(100);
  CHECK(flipflapAppState() == FLIPFLAP_APP_ENDING);
  CHECK(fakeParamWrite("flipflap", "go", 1));
  fakeRunMs(20);
  CHECK(go() == 0.0);
  CHECK(flipflapAppState() == FLIPFLAP_APP_ENDING);
  fakeRunMs(FLIPFLAP_APP_END_HOLD_MS);
  CHECK(flipflapAppState() == FLIPFLAP_APP_IDLE);
  /* and a second maneuver starts after it */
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

  const flipflapStatus_t s = { .phase = 5, .abortReason = 8, .active = true, .beat = 0x7fff };
  flipflapStatus_t r;
  flipflapHandoffPublish(&h, &s);
  flipflapHandoffStatus(&h, &r);
  CHECK(r.phase == 5 && r.abortReason == 8 && r.active && r.beat == 0x7fff);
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
    fake.sensors.gyro.y = 200.0f;
    fakeRunMs(100);
    fake.sensors.gyro.y = -400.0f;
    fakeRunMs(30);
    CHECK(phase() == FF_PHASE_FLAP);
  }
  while (fake.nowMs % FLIPFLAP_APP_PERIOD_MS != 0u) {
    fakeRunMs(1);
  }
  fakeRunMs(offsetMs);
  CHECK(!fakeMotorsOff());
  clientHover(30000.0f);
  fakeRunMs(1);
  CHECK(fakeMotorsOff());
  fakeRunMs(30);
  CHECK(fakeMotorsOff());
  CHECK(flipflapAppState() == FLIPFLAP_APP_ENDING);
  CHECK(flipflapAppLastEnd() == FLIPFLAP_END_CLIENT);
  CHECK(phase() == FF_PHASE_ABORT && flipflapControllerOutput()->abortReason == FF_ABORT_STOP);
  fakeRunMs(FLIPFLAP_APP_END_HOLD_MS + 50u);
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
  boot(); /* the planner boots stopped: a null setpoint at 100 Hz at the app's priority */
  fakeRunMs(50);
  CHECK(fake.planner == FAKE_PLANNER_IDLE && fake.plannerWrites > 0);
  startManeuver();
  CHECK(fake.planner == FAKE_PLANNER_DISABLED);
  const int writes = fake.plannerWrites;
  fakeRunMs(500);
  CHECK(fake.plannerWrites == writes);
  CHECK(phase() == FF_PHASE_APPROACH && !fakeMotorsOff());
  CHECK(flipflapAppState() == FLIPFLAP_APP_RUNNING);
  CHECK(fakeParamWrite("flipflap", "go", 0));
  CHECK(runUntilEnding(100) < 100);
  fakeRunMs(FLIPFLAP_APP_END_HOLD_MS + 50u);
  /* handed back as it booted: stopped, motors off, a takeoff accepted again */
  CHECK(flipflapAppState() == FLIPFLAP_APP_IDLE);
  CHECK(fake.planner == FAKE_PLANNER_IDLE && fake.plannerStopCalls == 1);
  fakeRunMs(30);
  CHECK(fake.plannerWrites > writes && fakeMotorsOff());
}

static void test_that_a_hovering_planner_neither_flies_the_maneuver_nor_resumes_its_hover_after_it(void)
{
  boot();
  fake.planner = FAKE_PLANNER_FLYING; /* a client's takeoff: hovering at 0.5 m */
  fake.plannerHoverZ = 0.5f;
  fakeRunMs(50);
  CHECK(fake.pidSetpoint.mode.z == modeAbs);
  startManeuver();
  for (int i = 0; i < 3000; i++) {
    fakeRunMs(1);
    CHECK(fake.pidCalls == 0 || fake.pidSetpoint.mode.z == modeDisable);
    fake.pidCalls = 0;
  }
  CHECK(flipflapAppState() == FLIPFLAP_APP_RUNNING || flipflapAppState() == FLIPFLAP_APP_ENDING);
  CHECK(fakeParamWrite("flipflap", "go", 0));
  fakeRunMs(FLIPFLAP_APP_END_HOLD_MS + 100u);
  CHECK(flipflapAppState() == FLIPFLAP_APP_IDLE);
  /* the hand-back stops the planner: motors off, not back to the hover point */
  CHECK(fake.planner == FAKE_PLANNER_IDLE);
  for (int i = 0; i < 100; i++) {
    fakeRunMs(1);
    CHECK(fakeMotorsOff());
    CHECK(fake.pidSetpoint.mode.z == modeDisable);
  }
}

/* go = 1 and run until the app has posted the START, the controller not yet taken it. */
static void postStartUntaken(void)
{
  fake.state.attitude.pitch = -30.0f;
  CHECK(fakeParamWrite("flipflap", "go", 1));
  for (int i = 0; i < 20 && flipflapAppState() != FLIPFLAP_APP_RUNNING; i++) {
    fakeRunMs(1);
  }
  CHECK(flipflapAppState() == FLIPFLAP_APP_RUNNING);
  CHECK(flipflapHandoffIsPending(flipflapHandoffShared()));
}

/* After a start that went wrong: ended within 30 ms, motors off from then on. */
static void checkEndsWithMotorsOff(flipflapEnd_t reason)
{
  fakeRunMs(30);
  CHECK(flipflapAppState() == FLIPFLAP_APP_ENDING);
  CHECK(flipflapAppLastEnd() == reason);
  for (int i = 0; i < 500; i++) {
    fakeRunMs(1);
    CHECK(fakeMotorsOff());
  }
}

static void test_that_a_controller_tick_anywhere_inside_the_start_sees_the_approach_not_a_stale_setpoint(void)
{
  boot();
  clientHover(30000.0f); /* a client flew it until now, at the client's priority */
  fakeRunMs(50);
  fake.preemptApp = true; /* a 100 Hz tick inside every planner/priority call of the app */
  startManeuver();
  fake.preemptApp = false;
  fakeRunMs(100);
  CHECK(flipflapAppState() == FLIPFLAP_APP_RUNNING);
  CHECK(phase() == FF_PHASE_APPROACH && !fakeMotorsOff());
}

static void test_that_a_controller_reinit_between_the_start_and_its_take_ends_with_motors_off(void)
{
  boot();
  postStartUntaken();
  controllerOutOfTreeInit(); /* stabilizer.controller = 0 */
  checkEndsWithMotorsOff(FLIPFLAP_END_ABORT);
  fakeRunMs(FLIPFLAP_APP_END_HOLD_MS);
  CHECK(flipflapAppState() == FLIPFLAP_APP_IDLE);
  /* and the next maneuver starts normally */
  startManeuver();
  fakeRunMs(100);
  CHECK(phase() == FF_PHASE_APPROACH && !fakeMotorsOff());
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
  fake.sensors.gyro.y = 200.0f;
  fakeRunMs(100);
  fake.sensors.gyro.y = -400.0f;
  fakeRunMs(30);
  CHECK(phase() == FF_PHASE_FLAP && !fakeMotorsOff());
  controllerOutOfTreeInit(); /* stabilizer.controller = 0 */
  for (int i = 0; i < 50; i++) {
    fakeRunMs(1);
    CHECK(fakeMotorsOff());
  }
  CHECK(flipflapAppState() == FLIPFLAP_APP_ENDING);
  CHECK(flipflapAppLastEnd() == FLIPFLAP_END_ABORT);
  fakeRunMs(FLIPFLAP_APP_END_HOLD_MS + 50u);
  CHECK(flipflapAppState() == FLIPFLAP_APP_IDLE);
  /* and the next maneuver starts normally */
  startManeuver();
  CHECK(phase() == FF_PHASE_APPROACH && !fakeMotorsOff());
}

static void test_that_a_maneuver_across_the_step_counter_wrap_runs_on(void)
{
  boot();
  fake.step = UINT32_MAX - 300u;
  startManeuver();
  fakeRunMs(600);
  CHECK(fake.step < 1000u); /* wrapped */
  CHECK(phase() == FF_PHASE_APPROACH);
  CHECK(flipflapControllerOutput()->abortReason == FF_ABORT_NONE);
}

/* The stabilizer is paced by the IMU: at 950 and 1050 Hz a 100 Hz tick is
 * 10.5 and 9.5 ms. The tracked pitch must follow real time. */
static void trackedPitchAt(uint32_t stepUs)
{
  boot();
  fake.stepUs = stepUs;
  startManeuver();
  hitTheWall();
  /* the dither (+-1e-3 deg/s, alternating) keeps the stuck check quiet and cancels out */
  do {
    fakeRunMs(1);
  } while (fake.step % 10u != 0u); /* a 100 Hz tick has just run */
  const double before = flipflapControllerOutput()->pitchQ16 / 65536.0;
  const uint64_t t0 = fake.nowUs;
  fake.sensors.gyro.y = -400.0f; /* nose up at 400 deg/s */
  fakeRunMs(300);                /* exactly 30 ticks, each integrating its own elapsed time */
  const double after = flipflapControllerOutput()->pitchQ16 / 65536.0;
  const double trueDeg = 400.0 * (double)(fake.nowUs - t0) * 1e-6;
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
  fakeRunMs(200);
  while ((fake.step + 1u) % 10u != 3u) {  /* the next step is 3 after a core tick */
    fakeRunMs(1);
  }
  CHECK(phase() == FF_PHASE_APPROACH);
  CHECK(fake.control.controlMode == controlModeLegacy);
  fake.sensors.acc.x = -4.0f;
  fakeRunMs(1);
  fake.sensors.acc.x = 0.0f;
  CHECK(phase() == FF_PHASE_APPROACH); /* no core tick yet */
  CHECK(fake.control.controlMode == controlModeForce);
  for (int i = 0; i < STABILIZER_NR_OF_MOTORS; i++) {
    CHECK(fake.control.normalizedForces[i] == 0.0f);
  }
  fakeRunMs(6);
  CHECK(phase() == FF_PHASE_APPROACH && fake.control.controlMode == controlModeForce); /* still cut */
  fakeRunMs(1); /* the tick: the core confirms */
  CHECK(phase() == FF_PHASE_IMPACT);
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
  TEST(test_that_the_approach_times_out_to_motors_off),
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
  TEST(test_that_a_maneuver_across_the_step_counter_wrap_runs_on),
  TEST(test_that_the_tracked_pitch_follows_real_time_at_950_and_1050_hz_imu_rates),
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
  for (size_t i = 0; i < fakeParamCount(); i++) {
    const struct param_s *p = fakeParamAt(i, &group);
    printf("param %s.%s %s\n", group, p->name, paramTypeName(p->type));
  }
  for (size_t i = 0; i < fakeLogCount(); i++) {
    const struct log_s *l = fakeLogAt(i, &group);
    printf("log %s.%s %s\n", group, l->name, logTypeName(l->type));
  }
  printf("event flipflapPhase\n");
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
