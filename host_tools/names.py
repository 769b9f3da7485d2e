"""The one list of names shared by the firmware app, the simulation and the host tools.

Log variables use the firmware's `group.name` spelling, so a flight log and a
simulated one go through the same analysis and plotting path. The firmware
layer (firmware_app/src/) declares exactly these params and logs; a test keeps
the two in step.
"""

from __future__ import annotations

from dataclasses import dataclass

APP_GROUP = "flipflap"

# Phase numbers are the C core's ffPhase_t; a test checks them against the
# compiled core.
PHASES: tuple[str, ...] = ("idle", "approach", "impact", "flip", "flap", "perched", "abort")
PHASE_ID: dict[str, int] = {name: i for i, name in enumerate(PHASES)}

# ffAbort_t, same order.
ABORT_REASONS: tuple[str, ...] = (
    "none",
    "stop",
    "approach_timeout",
    "flip_timeout",
    "flap_timeout",
    "sensor_stuck",
    "sensor_clipped",
    "tick",
    "input",
)

STRATEGIES: tuple[str, ...] = ("flip", "flip-and-flap")  # ffStrategy_t order
SENSORS: tuple[str, ...] = ("mpu9250", "bmi088")  # ffSensor_t order: the CF2.0's and the CF2.1's IMU

# A trial's outcome: the one vocabulary of `sim`, `sweep`, `analyze` and every plot title.
# The simulation judges the plant's truth (sim_harness/trial/outcome.py); a flight log is
# judged from what it holds (host_tools/analysis/segment.py), which reaches only some of them
# (perched, detached, timed_out, not_triggered) plus ABORTED. The app's own phase (its abort
# reason) is reported beside the outcome, never as it.
OUTCOMES: tuple[str, ...] = (
    "perched",  # held on the wall and settled
    "detached",  # the foot let go after the flip's apex and did not land again
    "over_rotated",  # the body hit the wall above the foot
    "bounced",  # the foot let go before the flip's apex
    "diverged",  # the simulation blew up (never a perch)
    "timed_out",  # the foot never reached the wall, or it was still moving at the end
    "not_triggered",  # the foot reached the wall but the impact detector never fired
    "slid",  # held at the end, but the foot was sliding along the wall (friction too weak to hang)
)
#: Logs only: the app cut the motors for a fault or a stop (its reason says which) and nothing
#: in the log says where the vehicle ended; a simulation judges the plant instead.
ABORTED = "aborted"
#: Not an outcome: a log in which the IMU shows no maneuver (no approach, impact and flip).
NO_TRIAL = "no trial"

# uSD-card event the app triggers at every phase change: fields phase (uint8)
# and tick (uint32, the core's 100 Hz tick).
USD_PHASE_EVENT = "flipflapPhase"


@dataclass(frozen=True)
class Var:
    """A log variable or param: full name, firmware type, unit."""

    name: str
    ctype: str  # firmware LOG_/PARAM_ type suffix: UINT8, UINT16, UINT32, FLOAT
    unit: str
    brief: str


# Firmware log variables the app adds (group APP_GROUP).
APP_LOGS: tuple[Var, ...] = (
    Var("flipflap.phase", "UINT8", "", "maneuver phase, index into PHASES"),
    Var("flipflap.abort", "UINT8", "", "abort reason, index into ABORT_REASONS"),
    Var("flipflap.theta", "FLOAT", "deg", "tracked paper angle theta (leg line from wall up)"),
    Var("flipflap.thetaRate", "FLOAT", "deg/s", "d(theta)/dt"),
    Var("flipflap.pitch", "FLOAT", "deg", "tracked pitch, nose up positive, not folded at 90"),
    Var("flipflap.flapThrust", "FLOAT", "", "rear-pair thrust command, fraction of full"),
    Var("flipflap.detect", "FLOAT", "g", "impact detector signal: deceleration along body x"),
    Var("flipflap.pTerm", "FLOAT", "N", "PD proportional term"),
    Var("flipflap.dTerm", "FLOAT", "N", "PD derivative term"),
    Var("flipflap.impactTick", "UINT32", "", "100 Hz tick of the detected impact, 0 if none"),
)

# Firmware log variables of the app task (group "flipflapApp"): the maneuver's bookkeeping, which
# no simulation writes.
APP_TASK_LOGS: tuple[Var, ...] = (
    Var("flipflapApp.refused", "UINT8", "", "why the latest go was refused, index into APP_REFUSALS"),
    Var("flipflapApp.end", "UINT8", "", "why the latest maneuver ended, index into APP_END_REASONS"),
    Var("flipflapApp.state", "UINT8", "", "app state: 0 idle, 1 running, 2 ending, 3 pre-feed, 4 level hold"),
    Var("flipflapApp.hoverThrust", "UINT16", "", "hover thrust command the level hold flies, measured before go"),
)

# Why the app refused a go (flipflapApp.refused indexes it; flipflap_app.h flipflapRefused_t).
APP_REFUSALS: tuple[str, ...] = (
    "none", "params", "platform", "controller", "not_flying", "client_streaming", "motor_power_set",
    "previous", "firmware", "probe_ms", "no_height", "too_low", "not_hover",
)

# Why a maneuver ended (flipflapApp.end indexes it; flipflap_app.h flipflapEnd_t).
APP_END_REASONS: tuple[str, ...] = (
    "none", "perched", "abort", "stop", "timeout", "controller", "client", "highlevel", "missed_wall",
    "free_fall", "supervisor",
)

# Stock firmware log variables the tools read beside the app's own.
FIRMWARE_LOGS: tuple[Var, ...] = (
    Var("acc.x", "FLOAT", "g", "body x specific force"),
    Var("acc.y", "FLOAT", "g", "body y specific force"),
    Var("acc.z", "FLOAT", "g", "body z specific force"),
    Var("gyro.x", "FLOAT", "deg/s", "body x rate"),
    Var("gyro.y", "FLOAT", "deg/s", "body y rate (positive = nose down)"),
    Var("gyro.z", "FLOAT", "deg/s", "body z rate"),
    Var("stateEstimate.roll", "FLOAT", "deg", "estimator roll"),
    Var("stateEstimate.pitch", "FLOAT", "deg", "estimator pitch (nose up positive)"),
    Var("stateEstimate.yaw", "FLOAT", "deg", "estimator yaw"),
    # The estimator's position and velocity, world frame (src/modules/src/stabilizer.c:737-757 at the
    # pinned firmware): with a positioning deck they give the impact speed without integrating acc.
    Var("stateEstimate.x", "FLOAT", "m", "estimator position x (world)"),
    Var("stateEstimate.y", "FLOAT", "m", "estimator position y (world)"),
    Var("stateEstimate.vx", "FLOAT", "m/s", "estimator velocity x (world)"),
    Var("stateEstimate.vy", "FLOAT", "m/s", "estimator velocity y (world)"),
    Var("stateEstimate.z", "FLOAT", "m", "estimator height (a height only with a flow, z-ranger, lighthouse or loco deck)"),
    Var("stateEstimate.vz", "FLOAT", "m/s", "estimator vertical velocity"),
    Var("motor.m1", "UINT16", "", "motor 1 (front right) PWM ratio 0..65535"),
    Var("motor.m2", "UINT16", "", "motor 2 (rear right) PWM ratio 0..65535"),
    Var("motor.m3", "UINT16", "", "motor 3 (rear left) PWM ratio 0..65535"),
    Var("motor.m4", "UINT16", "", "motor 4 (front left) PWM ratio 0..65535"),
    # motor.m* are UINT32 in some firmware releases: read types from the TOC.
    Var("pm.vbat", "FLOAT", "V", "battery voltage"),
)

# Stock controller log variables that `calibrate` reads where no motor.m* or acc.z is logged
# (Bitcraze's tools/param_est flight logs; crazyflie-firmware controller_pid.c:151,158: the
# controller's control->thrust and the filtered sensors->acc.z).
CALIBRATION_LOGS: tuple[Var, ...] = (
    Var("controller.cmd_thrust", "FLOAT", "", "controller's collective thrust command, PWM scale 0..65535"),
    Var("controller.accelz", "FLOAT", "g", "body z specific force as the controller reads it"),
)
#: The signals calibrate takes as the motors' collective command and the body-z specific force,
#: in order of preference.
COMMAND_SIGNALS: tuple[str, ...] = ("motor.m1", "controller.cmd_thrust")
ACC_Z_SIGNALS: tuple[str, ...] = ("acc.z", "controller.accelz")

# Simulation-only truth signals (group "sim"), written beside the firmware
# names so a simulated trial carries what no flight log can.
SIM_LOGS: tuple[Var, ...] = (
    Var("sim.theta", "FLOAT", "deg", "true paper angle of the leg line"),
    Var("sim.pitch", "FLOAT", "deg", "true body pitch, nose up positive"),
    Var("sim.pitchRate", "FLOAT", "deg/s", "true body pitch rate, nose up positive"),
    Var("sim.normalForce", "FLOAT", "N", "wall normal force on the foot (positive pushes)"),
    Var("sim.shearForce", "FLOAT", "N", "wall shear force on the foot"),
    Var("sim.magnetDemand", "FLOAT", "N", "pull the magnet must hold"),
    Var("sim.magnetCapacity", "FLOAT", "N", "pull the magnet holds now, at its gap and shear (0 when the foot is free)"),
    Var("sim.held", "FLOAT", "", "1 while the foot is held by the magnet"),
    Var("sim.footHeight", "FLOAT", "m", "foot distance from the wall"),
    Var("sim.bodyForce", "FLOAT", "N", "wall contact force on the body"),
    Var("sim.footSlide", "FLOAT", "m", "total distance the held foot has slid along the wall"),
    Var("sim.x", "FLOAT", "m", "CoM position normal to the wall"),
    Var("sim.z", "FLOAT", "m", "CoM height"),
    Var("sim.thrustRear", "FLOAT", "N", "rear-pair thrust"),
    Var("sim.thrustFront", "FLOAT", "N", "front-pair thrust"),
    Var("sim.energy", "FLOAT", "J", "mechanical energy"),
    Var("sim.accTrue.x", "FLOAT", "g", "true body x specific force"),
    Var("sim.accTrue.z", "FLOAT", "g", "true body z specific force"),
    Var("sim.thighExtension", "FLOAT", "m", "elastic thigh's axial extension (negative compressed)"),
    # The leg chain's points, so a recording can be drawn: 0 is the leg's mount on the body (the
    # simplified model: the CoM), 4 the foot tip; world X (towards the wall) and Z (up), the wall
    # through the origin.
    *(Var(f"sim.leg{i}.{a}", "FLOAT", "m", f"leg chain point {i} (0 mount .. 4 foot tip), world {a.upper()}")
      for i in range(5) for a in "xz"),
)
SIM_EVENTS: tuple[str, ...] = ("sim.caught", "sim.released")

# App params (group APP_GROUP); field is the ffParams_t member they set.
@dataclass(frozen=True)
class Param:
    name: str
    ctype: str
    unit: str
    field: str  # ffParams_t member, or "" for params outside it
    brief: str


APP_PARAMS: tuple[Param, ...] = (
    Param("flipflap.strategy", "UINT8", "", "strategy", "0 flip, 1 flip-and-flap"),
    Param("flipflap.pitch", "FLOAT", "deg", "approachPitch_deg", "nose-down approach pitch"),
    Param("flipflap.thrust", "FLOAT", "N", "approachThrust_N", "approach total thrust (raw PWM by Foerster's map)"),
    Param("flipflap.duration", "FLOAT", "s", "approachDuration_s", "longest approach"),
    Param("flipflap.impactAcc", "FLOAT", "g", "impactAcc_g", "impact detector threshold"),
    Param("flipflap.armDelay", "FLOAT", "s", "armDelay_s", "below the duration; no longer disarms the detector"),
    Param("flipflap.kp", "FLOAT", "N/rad", "kp", "flap PD proportional gain"),
    Param("flipflap.kd", "FLOAT", "N s/rad", "kd", "flap PD derivative gain"),
    Param("flipflap.pdFullScale", "FLOAT", "N", "pdFullScale_N", "PD output for full thrust"),
    Param("flipflap.flapMax", "FLOAT", "", "flapThrustMax", "rear motor ratio at full PD output"),
    Param("flipflap.thetaRef", "FLOAT", "deg", "thetaRef_deg", "perch reference angle"),
    Param("flipflap.legAngle", "FLOAT", "deg", "legAngle_deg", "leg line vs body -x"),
    Param("flipflap.perchRate", "FLOAT", "deg/s", "perchRate_dps", "settled rate bound"),
    Param("flipflap.perchBand", "FLOAT", "deg", "perchBand_deg", "settled angle band"),
    Param("flipflap.perchHold", "FLOAT", "s", "perchHold_s", "settled time to perch"),
    Param("flipflap.flipTimeout", "FLOAT", "s", "flipTimeout_s", "longest flip phase"),
    Param("flipflap.flapTimeout", "FLOAT", "s", "flapTimeout_s", "longest flap phase"),
    Param("flipflap.stuckTime", "FLOAT", "s", "stuckTime_s", "unchanged sensor fault time"),
    Param("flipflap.clipTime", "FLOAT", "s", "clipTime_s", "clipped sensor fault time"),
    Param("flipflap.flapArmRate", "FLOAT", "deg/s", "flapArmRate_dps", "flip-up rate that arms the flap"),
    Param("flipflap.go", "UINT8", "", "", "write 1 to start a maneuver, 0 to stop"),
)

# The app's bench switch: never a trial's tunable (host tools leave it alone; a user sets it by hand).
APP_BENCH_PARAM = Param("flipflap.bench", "UINT8", "", "", "1: propellers-off bench mode, go accepted on the ground")

# The motor-cut probe's switch and length (docs/vehicles.md): set by hand, never a trial's tunable.
APP_PROBE_PARAMS: tuple[Param, ...] = (
    Param("flipflap.probeEnable", "UINT8", "", "", "1: fly the motor-cut probe once in hover"),
    Param("flipflap.probeMs", "UINT8", "ms", "", "motor-cut probe length, 5..40 ms"),
)

# The firmware's tumble check: the app (not the host) turns it off for a
# maneuver and restores it after; the host only records its value.
TUMBLE_CHECK_PARAM = "supervisor.tmblChckEn"
