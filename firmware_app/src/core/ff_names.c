/* Short names of the core's enums, for consoles, logs and the Python tools
 * (host_tools/names.py spells them identically; a test keeps them in step). */
#include "ff_core.h"

const char *ffPhaseName(int phase)
{
  static const char *const names[FF_PHASE_COUNT] = {
    "idle", "approach", "impact", "flip", "flap", "perched", "abort",
  };
  return (phase >= 0 && phase < FF_PHASE_COUNT) ? names[phase] : "?";
}

const char *ffAbortName(int reason)
{
  static const char *const names[FF_ABORT_COUNT] = {
    "none", "stop", "approach_timeout", "flip_timeout", "flap_timeout",
    "sensor_stuck", "sensor_clipped", "tick", "input",
  };
  return (reason >= 0 && reason < FF_ABORT_COUNT) ? names[reason] : "?";
}

/* Each error is named after the ffParams_t field it refuses, so a message can
 * point the user at the param to fix. */
const char *ffErrorName(int error)
{
  static const char *const names[FF_ERR_COUNT] = {
    "ok", "null", "strategy", "approachPitch_deg", "approachThrust_N",
    "approachDuration_s", "impactAcc_g", "armDelay_s", "kp", "kd",
    "pdFullScale_N", "flapThrustMax", "thetaRef_deg", "legAngle_deg",
    "perchRate_dps", "perchBand_deg", "perchHold_s", "flipTimeout_s",
    "flapTimeout_s", "stuckTime_s", "clipTime_s", "flapArmRate_dps",
    "sensor",
  };
  return (error >= 0 && error < FF_ERR_COUNT) ? names[error] : "?";
}
