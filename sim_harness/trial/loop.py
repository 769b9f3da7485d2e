"""The closed loop of one trial: plant -> IMU -> adapter -> C core -> motors -> plant.

Multilink: the whole loop runs in C (csrc/loop.c), one call per trial: every 10 ms the core steps
on the latest firmware-filtered IMU sample and estimator pitch through ffAdapterSampleFromSi
(tick 0 carries the start command); its command is held for the tick; inside it the plant advances
1 ms at a time (the IMU's 1 kHz), with 100 us steps, or 2 us steps while the foot or the body is
within 1 mm of the wall plane and closing on it faster than 0.1 m/s, or in the 5 ms after the foot is caught (impacts set the accuracy:
tests/sim_harness/plants/test_multilink_convergence.py).

Approach (before contact), flown as the firmware flies it: the core's setpointThrust goes to every
motor through the firmware's attitude PID and mixer (csrc/loop.c attitudeStep, gains below), each
motor's 16-bit command through the thrust map that firmware_app/app-config selects
(sensors/motors.py), each rotor lagging with motor_tau_up_s / motor_tau_down_s as its thrust
rises / falls, thrust along body z at the rotors. Nothing
holds the weight: a command whose vertical component is short of the weight sinks, and the trial
reports the pitch, normal speed and vertical drift it actually reached at the first touch. Along
the flight the premise is the paper's steady dash at v0: an air drag -c (v.d)|v.d| along the
flight direction d with c set so that the commanded thrust's component along d balances it at v0
(zero where that component is not positive), acting until the foot first touches. The trial starts
from that steady flight trimmed: the rate loop's integral holds the front/rear split whose moment
about the composite CoM is zero (_approach_trim), as the flight before the approach leaves it. After the cut
the rotors spin down with motor_tau_down_s; no other force remains. The rotors' work on the chain
from the first catch on is the metric rotor_work_after_contact_J.

Simplified: the paper engineer's plant (sim_harness.plants.simplified) in the same loop (see
run_simplified).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from host_tools.errors import UsageError
from host_tools.names import PHASES
from sim_harness.core.binding import Core, ffi, lib
from sim_harness.plants import multilink as ml
from sim_harness.plants.airframe import Airframe, G_MPS2, airframe_by_name, cable_tie_hinge
from sim_harness.plants.params_paper import FlipParams
from sim_harness.plants.simplified import _VARIANT_ID
from sim_harness.sensors import imu as imu_model
from sim_harness.sensors import motors as motor_model
from sim_harness.trial.outcome import classify, sliding_at_end
from sim_harness.trial.result import TrialResult, config_json
from sim_harness.trial.simlog import build_log, chain_points, pivot_points
from sim_harness.vehicles.apply import imu_params
from sim_harness.vehicles.profile import load_vehicle

if TYPE_CHECKING:  # pragma: no cover
    from sim_harness.trial.config import TrialConfig

# Away from contact the implicit dampers keep 0.2 ms stable; halving it moved no outcome and
# theta by < 0.1 deg (tests/sim_harness/plants/test_multilink_convergence.py checks a 4x finer schedule).
DT_COARSE_S = 2e-4
DT_FINE_S = 2e-6
FINE_GAP_M = 1e-3
FINE_AFTER_CATCH_S = 5e-3
# The firmware's attitude PID for pitch (crazyflie-firmware platform_defaults_cf2.h, run at
# ATTITUDE_RATE 500 Hz by controller_pid.c): angle kp 6, ki 3, kd 0, integration limit 20;
# rate kp 250, ki 500, kd 2.5, integration limit 33.3.
ATT_ANGLE_PID = (6.0, 3.0, 20.0)
ATT_RATE_PID = (250.0, 500.0, 2.5, 33.3)
ATT_DT_S = 1.0 / 500.0
#: The energy guard [J]: mechanical energy less the input work may rise by at most this above its
#: lowest value so far (csrc/loop.c). A quarter of the smallest energy that decides an outcome, the
#: ~20 mJ the flip needs at 1 m/s (issue 21), and over twice the largest numerical rise seen in
#: the default trials (2.1 mJ, flip-only at 0.5 m/s; tests/sim_harness/trial/test_energy_guard.py).
ENERGY_TOL_J = 5e-3
#: ... plus this fraction of the CoM's kinetic energy: after a pull-off the vehicle can fall for
#: seconds, tumbling, and the step's relative error (about 1e-4 of the energy) then grows past any
#: fixed figure (Kn x2 at 0.25 m/s: 5 mJ at 3.2 s, 2 m below the foot, ~6 J of kinetic energy).
#: At the maneuver's 0.1 J it adds 0.1 mJ.
ENERGY_TOL_REL = 1e-3


@dataclass(frozen=True)
class RawRun:
    """What the C loop returns, before outcome classification and log naming."""

    rec: np.ndarray  # (n_ms, FFSIM_R_COUNT)
    core: np.ndarray  # (n_ticks, FFSIM_C_COUNT)
    diverged: int  # 0 no, 1 non-finite, 2 runaway, 3 energy gain
    diverge_t_s: float
    catches: int
    releases: int
    first_catch_t_s: float
    first_release_t_s: float
    electrical_energy_J: float
    peak_demand_N: float  # over every plant step, not only the 1 kHz records
    rotor_work_after_contact_J: float  # the rotors' work on the chain from the first catch on
    contact_t_s: float  # planned foot contact time
    steps: tuple  # (fine, coarse) plant steps
    airframe: Airframe
    params: np.ndarray
    v_normal_mps: float
    impact: dict | None = None  # run_multilink_raw: _impact_state
    cut_t_s: float = -1.0  # when the cut watch cut the motors, -1 if it did not


def trial_airframe(name: str, leg_stiffness_scale: float, adhesion_N: float, contact_law: str,
                   motor_tau_s: tuple[float, float], thrust_map: str, contact_scale: float = 1.0,
                   foot_mu: float | None = None, thigh_k_N_per_m: float | None = None,
                   thigh_b_Ns_per_m: float | None = None) -> Airframe:
    """The airframe with the trial's adhesion, contact law, leg scale, thigh, foot friction (None:
    the airframe's) and motor settings (motor_tau_s: spin-up and spin-down time constants [s])."""
    af = airframe_by_name(name)
    s = leg_stiffness_scale
    joints = tuple(replace(j, k_Nm_per_rad=j.k_Nm_per_rad * s, b_Nms_per_rad=j.b_Nms_per_rad * s) for j in af.joints)
    return replace(
        af,
        joints=joints,
        thigh_k_N_per_m=af.thigh_k_N_per_m if thigh_k_N_per_m is None else thigh_k_N_per_m,
        thigh_b_Ns_per_m=(af.thigh_b_Ns_per_m if thigh_k_N_per_m is None else
                          0.0 if thigh_b_Ns_per_m is None else thigh_b_Ns_per_m),
        contact=replace(af.contact, adhesion_N=adhesion_N * af.landing_legs, law=contact_law,
                        foot_mu=af.contact.foot_mu if foot_mu is None else foot_mu,
                        kn_N_per_m=af.contact.kn_N_per_m * contact_scale,
                        hold_dn_Ns_per_m=af.contact.hold_dn_Ns_per_m * contact_scale,
                        body_dn_Ns_per_m=af.contact.body_dn_Ns_per_m * contact_scale),
        rotors=replace(af.rotors, tau_up_s=motor_tau_s[0], tau_down_s=motor_tau_s[1], thrust_map=motor_model.resolve_thrust_map(thrust_map)),
    )


def _cfg_airframe(cfg: "TrialConfig") -> Airframe:
    af = trial_airframe(cfg.airframe, cfg.leg_stiffness_scale, cfg.adhesion_N, cfg.contact_law,
                        (cfg.motor_tau_up_s, cfg.motor_tau_down_s),
                        cfg.thrust_map, cfg.contact_scale, cfg.foot_mu, cfg.thigh_k_N_per_m,
                        cfg.thigh_b_Ns_per_m)
    j3 = cable_tie_hinge(af, edgewise=cfg.tie == "cable-tie-edgewise") if cfg.tie != "paper" else af.joints[2]
    s = cfg.tie_stiffness_scale
    j3 = replace(j3, k_Nm_per_rad=j3.k_Nm_per_rad * s, b_Nms_per_rad=j3.b_Nms_per_rad * s)
    c = af.contact
    contact = replace(c, magnet_peel=c.magnet_peel if cfg.magnet_peel is None else cfg.magnet_peel,
                      magnet_falloff_m=c.magnet_falloff_m if cfg.magnet_falloff_m is None else cfg.magnet_falloff_m)
    return replace(af, joints=(*af.joints[:2], j3, af.joints[3]), contact=contact)


def _imu_config(seed: int, bias_scale: float, noise_scale: float,
                vehicle: str, sensor: str) -> tuple[np.random.Generator, object]:
    """The trial's RNG and its IMU's C config (biases are the RNG's first draws, so a seed fixes them):
    the vehicle's IMU, or the named sensor's datasheet model where the trial flies another IMU."""
    rng = np.random.default_rng(seed)
    ip = imu_params(load_vehicle(vehicle))
    if ip.name != sensor:
        ip = imu_model.IMUS[sensor]
    acc_b, gyro_b = imu_model.draw_biases(ip, rng, bias_scale)
    imu_cfg = ffi.new("ffsimImuConfig_t *")
    imu_model.fill_c_config(imu_cfg, ip, acc_b, gyro_b, noise_scale)
    return rng, imu_cfg


def run_multilink_raw(cfg: "TrialConfig", dt_fine_s: float = DT_FINE_S, dt_coarse_s: float = DT_COARSE_S) -> RawRun:
    af = _cfg_airframe(cfg)
    alpha = math.radians(cfg.wall_alpha_deg)
    p = ml.pack_params(af, alpha, paper_torque=cfg.thrust_model == "paper_torque",
                       body_contact=cfg.body_contact == "corners")
    pv = ml.P(p)
    v_n = cfg.v0_mps
    q0, qd0 = ml.initial_state(pv, -math.radians(cfg.approach_pitch_deg()), v_n, v_n * cfg.approach_s)
    core_params = cfg.approach_core()
    core = Core(core_params)

    rng, imu_cfg = _imu_config(cfg.seed, cfg.imu_bias_scale, cfg.imu_noise_scale, cfg.vehicle, cfg.sensor)

    loop_cfg = ffi.new("ffsimLoopConfig_t *")
    loop_cfg.dtCoarse_s, loop_cfg.dtFine_s = dt_coarse_s, dt_fine_s
    loop_cfg.fineGap_m, loop_cfg.fineAfterCatch_s = FINE_GAP_M, FINE_AFTER_CATCH_S
    motor_model.fill_c_config(loop_cfg, af.rotors, cfg.thrust_scale)
    loop_cfg.attKp, loop_cfg.attKi, loop_cfg.attILimit = ATT_ANGLE_PID
    loop_cfg.rateKp, loop_cfg.rateKi, loop_cfg.rateKd, loop_cfg.rateILimit = ATT_RATE_PID
    loop_cfg.attDt_s = ATT_DT_S
    d = ml.approach_direction(alpha)
    loop_cfg.flightDir = d.tolist()
    ratio = lib.ffAdapterThrustCommandFromN(core_params.approachThrust_N) / 65535.0
    zb = np.array([-math.sin(q0[2]), math.cos(q0[2])])
    speed = float(np.hypot(qd0[0], qd0[1]))
    # The flight before the approach has trimmed the attitude loop: the drag balances the push
    # along the flight, and the rate loop's integral holds the front/rear split that puts the
    # rotors' moment about the composite CoM (the leg moves it off the rotors' centre) at zero.
    drag_N, ctl = 0.0, 0.0
    for _ in range(2):  # the split barely changes the push; the drag barely changes the split
        ctl, motor_cmd, motor_f = _approach_trim(pv, q0, ratio, af, cfg.thrust_scale, -drag_N * d)
        push = float(sum(motor_f)) * float(zb @ d) - af.total_mass_kg * G_MPS2 * float(d[1])
        drag_N = max(0.0, push)
    q0, qd0, speed = _normal_speed_at_contact(cfg, pv, q0, d, float(sum(motor_f)) * zb, af.total_mass_kg)
    loop_cfg.dragC_kgpm = drag_N / speed**2
    loop_cfg.energyTol_J = ENERGY_TOL_J
    loop_cfg.energyTolRel = ENERGY_TOL_REL
    loop_cfg.cutWatch = int(cfg.cut_watch)

    p_c = ffi.new("double[]", p.tolist())
    sim = ffi.new("ffsimLoop_t *")
    seed = int(rng.integers(1, 2**63 - 1))
    lib.ffsimLoopInit(sim, p_c, ffi.new(f"double[{ml.NQ}]", q0.tolist()),
                      ffi.new(f"double[{ml.NQ}]", qd0.tolist()), imu_cfg, seed)
    sim.motorF_N = motor_f  # the rotors already spin at the trimmed approach commands
    sim.motorCmd = motor_cmd
    sim.rateInteg = ctl / ATT_RATE_PID[1]
    n_ticks = int(round(cfg.duration_s * 100))
    rec = np.zeros((n_ticks * 10, lib.FFSIM_R_COUNT))
    core_rec = np.zeros((n_ticks, lib.FFSIM_C_COUNT))
    ran = lib.ffsimLoopRun(
        sim, p_c, loop_cfg, imu_cfg, core.c, n_ticks,
        ffi.cast("double *", ffi.from_buffer(rec)), ffi.cast("double *", ffi.from_buffer(core_rec)),
    )
    return RawRun(
        rec=rec[: ran * 10], core=core_rec[:ran], diverged=int(sim.diverged), diverge_t_s=float(sim.divergeT_s),
        catches=int(sim.catches), releases=int(sim.releases), first_catch_t_s=float(sim.firstCatch_s),
        first_release_t_s=float(sim.firstRelease_s), electrical_energy_J=float(sim.elecEnergy_J),
        peak_demand_N=float(sim.peakDemand_N), rotor_work_after_contact_J=float(sim.rotorWorkAfterContact_J),
        contact_t_s=cfg.approach_s, airframe=af, params=p, v_normal_mps=v_n,
        steps=(int(sim.fineSteps), int(sim.coarseSteps)),
        impact=_impact_state(sim, pv, af) if sim.firstCatch_s >= 0 else None, cut_t_s=float(sim.cutT_s),
    )


def _normal_speed_at_contact(cfg: "TrialConfig", pv: ml.P, q0: np.ndarray, d: np.ndarray, thrust_N: np.ndarray,
                             mass_kg: float) -> tuple[np.ndarray, np.ndarray, float]:
    """The start state whose speed towards the wall at the foot's touch, approach_s later, is v0.

    The trimmed flight keeps its speed along d (the drag balances the push there), while the
    thrust's component across d, short of or beyond the weight's, changes the velocity across d
    at the constant rate a; on an inclined wall that velocity has a normal component. So the flight
    starts at v_d = (v0 + a T (p . n)) / (-d . n) along d (p across d), the foot T (v_d (-d . n)) -
    a T^2 (p . n) / 2 from the wall. On a vertical wall, a ceiling or a floor p . n = 0: v_d (-d . n) = v0."""
    n = pv.n
    perp = np.array([-d[1], d[0]])
    a = float(thrust_N @ perp) / mass_kg - G_MPS2 * float(perp[1])
    t = cfg.approach_s
    dn, pn = float(d @ n), float(perp @ n)
    v_d = (cfg.v0_mps + a * t * pn) / -dn
    if not v_d > 0.05:
        raise UsageError(f"v0_mps {cfg.v0_mps:g}: at impact_pitch_deg {cfg.approach_pitch_deg():g} the approach's "
                         f"climb or sink alone brings the normal speed past it within approach_s {t:g} s")
    gap = -v_d * dn * t - 0.5 * a * t * t * pn
    q, qd = ml.initial_state(pv, float(q0[2]), v_d * -dn, gap)
    return q, qd, v_d


def _mix(ratio: float, ctl: float) -> list[float]:
    """The legacy mixer and cap of attitudeStep (csrc/loop.c): command ratios M1..M4."""
    thrust = ratio * 65535.0
    m = [thrust + 0.5 * ctl, thrust - 0.5 * ctl, thrust - 0.5 * ctl, thrust + 0.5 * ctl]
    excess = max(0.0, max(m) - 65535.0)
    return [max(0.0, v - excess) / 65535.0 for v in m]


def _approach_trim(pv: ml.P, q0: np.ndarray, ratio: float, af: Airframe, thrust_scale: float,
                   drag_force_N: np.ndarray) -> tuple[float, list[float], list[float]]:
    """The attitude loop's steady pitch control at q0: (control.pitch, ratios, thrusts [N]).

    The moment about the composite CoM is affine in the front and rear pairs' thrusts
    (multilink.trim_moment_terms); bisection on the int16 control then finds its zero (the moment rises with
    the front rotors' share), saturating at +-32767 as attitudeStep's control does."""
    per_front, per_rear, arm = ml.trim_moment_terms(pv, q0)
    m0 = -float(arm[0] * drag_force_N[1] - arm[1] * drag_force_N[0])

    def moment(ctl: float) -> float:
        f = [motor_model.thrust_N(af.rotors, r, thrust_scale) for r in _mix(ratio, ctl)]
        return m0 + per_front * (f[0] + f[3]) + per_rear * (f[1] + f[2])

    lo, hi = -32767.0, 32767.0
    if moment(lo) >= 0.0 or moment(hi) <= 0.0:  # beyond the control's reach: it saturates
        ctl = lo if moment(lo) >= 0.0 else hi
    else:
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if moment(mid) < 0.0 else (lo, mid)
        ctl = 0.5 * (lo + hi)
    cmd = _mix(ratio, ctl)
    return ctl, cmd, [motor_model.thrust_N(af.rotors, r, thrust_scale) for r in cmd]


def _impact_state(sim, pv: ml.P, af: Airframe) -> dict:
    """What the approach actually reached at the foot's first touch (body CoM, just before it)."""
    v = np.array(list(sim.catchV))
    return {
        "impact_pitch_deg": -math.degrees(float(sim.catchQ[2])),
        "impact_normal_speed_mps": float(-(v @ pv.n)),
        "impact_vertical_speed_mps": float(v[1]),
        "approach_vertical_drift_m": float(sim.catchQ[1] - sim.startZ_m),
    }


def run_multilink(cfg: "TrialConfig", record: bool = True) -> TrialResult:
    """Run, classify, measure and (when record) name the time series: a TrialResult."""
    return _result(cfg, run_multilink_raw(cfg), record, "multilink")


def _result(cfg: "TrialConfig", raw: RawRun, record: bool, model: str) -> TrialResult:
    # theta from atan2 jumps at +-180 deg (hanging on a vertical wall): unwrap it once, for everyone.
    raw.rec[:, lib.FFSIM_R_THETA] = np.unwrap(raw.rec[:, lib.FFSIM_R_THETA])
    R = lambda name: raw.rec[:, getattr(lib, "FFSIM_R_" + name)]  # noqa: E731
    C = lambda name: raw.core[:, getattr(lib, "FFSIM_C_" + name)]  # noqa: E731
    t = R("T")
    outcome, reason, timing = classify(
        t, R("THETA"), R("PHID"), R("HELD"), R("UPPER"), raw.diverged, raw.diverge_t_s,
        raw.first_catch_t_s, raw.first_release_t_s, C("PHASE"), slide_m=R("SLIDE"),
    )
    metrics = _metrics(raw, lib, t, R, C)
    metrics.update(timing)
    if outcome == "diverged":
        metrics["diverge_t_s"] = raw.diverge_t_s
    log = None
    if record:
        meta = {"config": config_json(cfg), "outcome": outcome, "reason": reason, "metrics": dict(metrics),
                "airframe": raw.airframe.name, "model": model, "vehicle": load_vehicle(cfg.vehicle).to_json()}
        if model == "multilink":
            chain, meta["chain"] = chain_points(raw.rec, lib, raw.params)
        else:
            chain, meta["chain"] = pivot_points(raw.rec, lib, raw.airframe)
        log = build_log(raw.rec, raw.core, lib, meta, chain)
    return TrialResult(outcome=outcome, reason=reason, metrics=metrics, log=log, config=cfg)


#: Touchdown spikes (the catch, a body corner meeting the wall) last ~1 ms and do not converge
#: with the step; the swing's margin leaves out the catch's first TOUCHDOWN_S and every
#: millisecond within TOUCHDOWN_S of a body contact.
TOUCHDOWN_S = 5e-3


def _swing_samples(t, held, body_fn, first_catch_t_s: float) -> np.ndarray:
    """1 kHz samples of the held swing, away from touchdown spikes."""
    if first_catch_t_s < 0:
        return np.zeros_like(t, dtype=bool)
    n = int(round(TOUCHDOWN_S / 1e-3))
    touching = np.convolve((body_fn > 0).astype(float), np.ones(2 * n + 1), "same") > 0
    return (held > 0.5) & (t > first_catch_t_s + TOUCHDOWN_S) & ~touching


def _metrics(raw: RawRun, lib, t, R, C) -> dict:
    after = t >= raw.first_catch_t_s if raw.first_catch_t_s >= 0 else np.zeros_like(t, dtype=bool)
    impact_tick = C("IMPACTTICK")
    detected = impact_tick > 0
    detect_t = float(impact_tick[detected][0]) / 100.0 if np.any(detected) else None
    rear_on = (C("M2") > 0) | (C("M3") > 0)
    fn = R("FN")
    thigh_e = R("E")[after] if np.any(after) else np.zeros(1)
    swing = _swing_samples(t, R("HELD"), R("BODYFN"), raw.first_catch_t_s)
    peak_swing = float(R("DEMAND")[swing].max()) if np.any(swing) else 0.0
    return {
        "peak_magnet_demand_N": raw.peak_demand_N,
        "peak_swing_demand_N": peak_swing,
        "swing_magnet_margin_N": raw.airframe.contact.adhesion_N - peak_swing,
        "peak_pitch_rate_dps": float(np.degrees(np.abs(R("PHID")[after])).max()) if np.any(after) else 0.0,
        "peak_normal_force_N": float(np.abs(fn[after]).max()) if np.any(after) else 0.0,
        "peak_body_force_N": float(R("BODYFN").max()),
        # The thigh's slide from the first catch on (0 for the simplified model: its loop leaves
        # the column at 0, its leg spring is the plant's own state).
        "peak_thigh_compression_m": float(max(0.0, -thigh_e.min())),
        "peak_thigh_extension_m": float(max(0.0, thigh_e.max())),
        "thrust_on_s": float(np.count_nonzero(rear_on & (C("PHASE") >= lib.FF_PHASE_FLIP)) / 100.0),
        "electrical_energy_J": raw.electrical_energy_J,
        "rotor_work_after_contact_J": raw.rotor_work_after_contact_J,
        "contact_t_s": raw.first_catch_t_s if raw.first_catch_t_s >= 0 else None,
        "impact_detect_t_s": detect_t,
        "impact_detect_delay_s": (detect_t - raw.first_catch_t_s) if (detect_t is not None and raw.first_catch_t_s >= 0) else None,
        # The motors' cut after the first touch: the watch's millisecond, else the core's impact tick.
        "motor_cut_delay_s": _cut_delay(raw, detect_t),
        "catches": raw.catches,
        "plant_steps_fine": raw.steps[0],
        "plant_steps_coarse": raw.steps[1],
        "releases": raw.releases,
        "foot_slide_m": float(R("SLIDE")[-1]) if t.size else 0.0,
        "foot_sliding_at_end": sliding_at_end(t, R("SLIDE")),
        "normal_speed_mps": raw.v_normal_mps,
        "final_theta_deg": float(np.degrees(R("THETA")[-1]) % 360.0),
        "core_final_phase": PHASES[int(C("PHASE")[-1])],
        **(raw.impact or {}),
    }


def _cut_delay(raw: RawRun, detect_t_s: float | None) -> float | None:
    cut = raw.cut_t_s if raw.cut_t_s >= 0 else detect_t_s
    return cut - raw.first_catch_t_s if (cut is not None and raw.first_catch_t_s >= 0) else None


def run_simplified_raw(cfg: "TrialConfig") -> RawRun:
    """The simplified plant (sim_harness.plants.simplified, Eqs. 1-2 with the thrust) in the same loop.

    Vertical wall only (Eqs. 1-8 put gravity along the wall). Before contact the vehicle flies
    steadily at the impact pitch (the accelerometer reads 1 g up); at contact the plant starts from
    the paper's impact state (theta0 = 90 deg - impact pitch, CoM velocity v0 into the wall, leg
    relaxed) with the leg (k_k, b_k) of Table IV's first group (20 N/m, 0), or the trial's thigh
    (this leg spring is the multilink thigh's), times leg_stiffness_scale.
    The IMU sees the CoM acceleration averaged over each millisecond and the leg line's rate. The
    foot is a pivot: the wall reaction comes from the free-body diagram (R = m a - m g - F_t); a pull
    beyond the adhesion detaches it (the trial ends there), theta <= 0 is an over-rotation, and
    theta reaching 180 deg is the body landing flat on the wall (a plastic stop).
    """
    if cfg.wall_alpha_deg != 0.0:
        raise UsageError(f"model simplified: Eqs. 1-8 hold for a vertical wall only; wall_alpha_deg must be 0, "
                         f"got {cfg.wall_alpha_deg} (use the multilink model)")
    base = FlipParams()
    s = cfg.leg_stiffness_scale
    k = base.k_k_Npm if cfg.thigh_k_N_per_m is None else cfg.thigh_k_N_per_m
    b = base.b_k_Nspm if cfg.thigh_k_N_per_m is None else (cfg.thigh_b_Ns_per_m or 0.0)
    fp = FlipParams(v0_mps=cfg.v0_mps, theta0_rad=math.radians(90.0 - cfg.approach_pitch_deg()),
                    k_k_Npm=k * s, b_k_Nspm=b * s)
    af = _cfg_airframe(cfg)
    core = Core(cfg.approach_core())
    rng, imu_cfg = _imu_config(cfg.seed, cfg.imu_bias_scale, cfg.imu_noise_scale, cfg.vehicle, cfg.sensor)
    loop_cfg = ffi.new("ffsimLoopConfig_t *")
    motor_model.fill_c_config(loop_cfg, af.rotors, cfg.thrust_scale)
    loop_cfg.cutWatch = int(cfg.cut_watch)
    sim = ffi.new("ffsimSimpLoop_t *")
    sim.cutT_s = -1.0
    pitch0 = -math.radians(cfg.approach_pitch_deg())
    lib.ffsimImuInit(ffi.addressof(sim, "imu"), imu_cfg, int(rng.integers(1, 2**63 - 1)), pitch0)
    sim.plantParams = [fp.m_c_kg, fp.L0_m, fp.k_k_Npm, fp.b_k_Nspm, fp.g_mps2, fp.I_yy_kgm2]
    sim.variant = _VARIANT_ID[cfg.simplified_variant]
    sim.theta0_rad, sim.v0_mps, sim.pitch0_rad = fp.theta0_rad, fp.v0_mps, pitch0
    sim.contactT_s, sim.adhesion_N = cfg.approach_s, cfg.adhesion_N
    sim.hold = sim.holdCmd = 1.0
    n_ticks = int(round(cfg.duration_s * 100))
    rec = np.zeros((n_ticks * 10, lib.FFSIM_R_COUNT))
    core_rec = np.zeros((n_ticks, lib.FFSIM_C_COUNT))
    ran = lib.ffsimSimplifiedLoopRun(sim, loop_cfg, imu_cfg, core.c, n_ticks,
                                     ffi.cast("double *", ffi.from_buffer(rec)),
                                     ffi.cast("double *", ffi.from_buffer(core_rec)))
    rec, core_rec = rec[: ran * 10], core_rec[:ran]
    return RawRun(
        rec=rec, core=core_rec, diverged=int(sim.diverged), diverge_t_s=float(sim.t_s) if sim.diverged else -1.0,
        catches=1 if sim.inContact else 0, releases=int(sim.detached), first_catch_t_s=cfg.approach_s if sim.inContact else -1.0,
        first_release_t_s=float(sim.detachT_s) if sim.detached else -1.0, electrical_energy_J=float(sim.elecEnergy_J),
        peak_demand_N=float(rec[:, lib.FFSIM_R_DEMAND].max()) if rec.size else 0.0,
        rotor_work_after_contact_J=float(sim.x[5]),  # the plant integrates the thrust's work from contact
        contact_t_s=cfg.approach_s, airframe=af, params=np.array(list(sim.plantParams)), v_normal_mps=cfg.v0_mps,
        steps=(0, int(ran) * 10 * 10), cut_t_s=float(sim.cutT_s),
    )


def run_simplified(cfg: "TrialConfig", record: bool = True) -> TrialResult:
    return _result(cfg, run_simplified_raw(cfg), record, "simplified")
