"""Error messages in the words the user typed: internal field names and labels -> the command's flags.

The layers below the command line name their fields (`v0_mps`, `core param impactAcc_g`, `seed:`);
each command rewrites a UsageError at its boundary with its own table, so `sim` says `--wall` where
`sweep` says `--walls` for the same field.
"""

from __future__ import annotations

import re
from typing import Mapping

from host_tools.errors import UsageError

#: TrialConfig and CoreParams fields -> the option of `sim` that sets them.
SIM_FLAGS: dict[str, str] = {
    "model": "--model", "strategy": "--strategy", "v0_mps": "--v0", "wall_alpha_deg": "--wall",
    "impact_pitch_deg": "--pitch", "approachPitch_deg": "--pitch", "kp": "--kp", "kd": "--kd",
    "pdFullScale_N": "--pd-full-scale", "adhesion_N": "--adhesion", "foot_mu": "--foot-mu", "airframe": "--airframe",
    "contact_law": "--contact-law", "thrust_map": "--thrust-map", "motor_tau_s": "--motor-tau",
    "duration_s": "--duration", "seed": "--seed", "tie": "--tie", "thigh_k_N_per_m": "--thigh-k", "thigh_b_Ns_per_m": "--thigh-b",
    "sensor": "--sensor",
}

#: Fields and message labels of the studies (grid, plan, runner, tune) shared by `sweep` and `tune`.
_STUDY_FLAGS: dict[str, str] = {
    "model": "--model", "seed": "--seed", "jobs": "--jobs", "trials": "--trials", "duration": "--duration",
    "scatter": "--hold", "kp": "--kp", "kd": "--kd", "kp range": "--kp", "kd range": "--kd",
    "speeds": "--speeds", "speeds_mps": "--speeds", "impact-acc": "--impact-acc", "impactAcc_g": "--impact-acc",
    "impact_acc_g": "--impact-acc", "impact threshold": "--impact-acc", "impact-acc range": "--impact-acc",
    "leg-stiffness": "--leg-stiffness", "leg stiffness scale": "--leg-stiffness",
    "leg_stiffness_scale": "--leg-stiffness", "leg-stiffness range": "--leg-stiffness",
    "duration_s": "--duration", "scheduler": "--scheduler",
}
SWEEP_FLAGS: dict[str, str] = {
    **_STUDY_FLAGS, "wall angle": "--walls", "wall_angles_deg": "--walls", "walls": "--walls",
    "strategy": "--strategies", "strategies": "--strategies", "plots": "--plots",
}
TUNE_FLAGS: dict[str, str] = {
    **_STUDY_FLAGS, "wall angle": "--wall", "wall_alpha_deg": "--wall", "target": "--target",
    "budget": "--budget", "confirmation trials": "--confirm", "points per axis": "--points-per-axis",
}

# "point 3 (flip, wall 0 deg, 1 m/s) trial 0: " before a trial's own message: the value is the flag's,
# not the point's, so it goes.
_WHERE = re.compile(r"^point \d+ \([^)]*\) trial \d+: ")
# a leading label: "core param kd = ...", "grid: speeds_mps is empty", "seed: -1", "kp range: ..."
_LEAD = re.compile(r"^(?:core param |grid: )?([A-Za-z][\w-]*(?: [a-z][\w-]*)*?)(?=[:=]| =| is | must |$)")


def flag_error(exc: UsageError, flags: Mapping[str, str]) -> UsageError:
    """The same message with internal field names and labels replaced by their flags."""
    text = _WHERE.sub("", str(exc))
    m = _LEAD.match(text)
    if m and m.group(1) in flags:
        text = flags[m.group(1)] + text[m.end():]
    # a field named inside the sentence: only the ones no English word shares (they hold a "_")
    return UsageError(re.sub(r"\b\w+_\w+\b", lambda w: flags.get(w.group(0), w.group(0)), text))
