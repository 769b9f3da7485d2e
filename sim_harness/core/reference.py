"""Float reference of the flipflap core: the same algorithm as ff_core.c in float64, SI units.

Used to bound the fixed-point error of the C core (tests/core) and by the
simplified-model reproduction of Fig. 6 (`pd_thrust_fraction`). It mirrors
ff_core.c decision for decision; only the arithmetic differs (no rounding, no
saturation inside, the IMU clip limits and the output clamps kept).

    ref = CoreRef(CoreParams())
    out = ref.step(acc_g=(0, 0, 1), gyro_dps=(0, 0, 0), roll_deg=0, pitch_deg=0, tick=1, cmd="start")
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from host_tools.names import ABORT_REASONS, PHASES

from sim_harness.core.binding import CoreOutput, CoreParams, TICK_HZ, config_from_params

ACC_ADAPTER_LIMIT_G = 24.0  # the adapter saturates acc at the widest sensor range (FF_ACC_RANGE_MAX_Q16)
GYRO_ADAPTER_LIMIT_DPS = 2000.0
ATTITUDE_MAX_DEG = 180.0
PERCH_ACC_TOL_G = 0.5  # perched needs | |acc| - 1 g | below this (held, not falling)
MEAN_TICKS = 32.0  # running-mean time constant of the detector [ticks] (2^FF_MEAN_SHIFT)
TICK_US = 10_000  # one nominal tick [us] (FF_TICK_US)
DT_MIN_US, DT_MAX_US = 2_000, 50_000  # the core saturates each step's elapsed time to these
DEG = math.pi / 180.0
Q16 = 65536.0
# Foerster 2015, per motor: F = A u^2 + B u + C [N] (as ff_adapter.c)
FOERSTER_A, FOERSTER_B, FOERSTER_C = 2.130295e-11, 1.032633e-6, 5.484560e-4

_P = {name: i for i, name in enumerate(PHASES)}
_A = {name: i for i, name in enumerate(ABORT_REASONS)}


def pd_terms(theta_rad: float, theta_rate_radps: float, params: CoreParams) -> tuple[float, float]:
    """(pTerm, dTerm) [N]: pTerm = -kp (thetaRef - theta), dTerm = kd dtheta/dt."""
    p = -params.kp * (params.thetaRef_deg * DEG - theta_rad)
    d = params.kd * theta_rate_radps
    return p, d


def pd_thrust_fraction(theta_rad: float, theta_rate_radps: float, params: CoreParams) -> float:
    """Rear-pair thrust command 0..1 of the flap phase:
    clamp((kd dtheta/dt - kp (thetaRef - theta)) / pdFullScale_N, 0, 1) * flapThrustMax."""
    p, d = pd_terms(theta_rad, theta_rate_radps, params)
    return min(max((p + d) / params.pdFullScale_N, 0.0), 1.0) * params.flapThrustMax


def detect_g(acc_g: Sequence[float], mean_g: Sequence[float]) -> float:
    """The impact detector: the deceleration along body x, running mean of acc.x - acc.x [g]."""
    return mean_g[0] - acc_g[0]


def thrust_command_from_n(total_n: float) -> int:
    """Total rotor thrust [N] -> raw PWM command, inverting Foerster's per-motor quadratic."""
    f = total_n / 4.0
    if not f > FOERSTER_C:
        return 0
    u = (-FOERSTER_B + math.sqrt(FOERSTER_B ** 2 - 4.0 * FOERSTER_A * (FOERSTER_C - f))) / (2.0 * FOERSTER_A)
    return min(int(u + 0.5), 65535)


def _adapter_q16(x: float, limit: float) -> int:
    """The adapter's Q16.16 of x: float32, saturated at limit, rounded to nearest (as in C)."""
    f = np.float32(min(max(x, -limit), limit))
    return int(round(float(np.float32(f * np.float32(Q16)))))


def _at_clip(x: float, adapter_limit: float, range_q16: int, clip_q16: int) -> bool:
    """Whether the core sees x (through the adapter, then saturated at the sensor's range) at or above
    its clip level."""
    q = min(max(_adapter_q16(x, adapter_limit), -range_q16), range_q16)
    return abs(q) >= clip_q16


def _ticks(t_s: float) -> int:
    return int(math.floor(t_s * TICK_HZ + 0.5))


@dataclass
class _State:
    last_acc: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    last_gyro: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    mean: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    last_est_pitch_deg: float = 0.0
    pitch_deg: float = 0.0
    last_tick: int = 0
    impact_tick: int = 0
    phase_us: int = 0
    settle_us: int = 0
    stuck: list[int] = field(default_factory=lambda: [0] * 6)
    clip_ticks: int = 0
    phase: int = 0
    abort: int = 0
    have_sample: bool = False
    have_tick: bool = False
    impact: bool = False
    flap_armed: bool = False
    watch_peak: float | None = None  # largest watched statistic since the last step [g]
    watch_clip: bool = False
    watch_cut: bool = False


class CoreRef:
    """The reference core; same interface as sim_harness.core.binding.Core.step."""

    def __init__(self, params: CoreParams | None = None) -> None:
        self.params = params if params is not None else CoreParams()
        c = config_from_params(self.params)  # the same refusals (and clip levels) as the C core
        p = self.params
        self.acc_range_g, self.gyro_range_dps = c.accRangeQ16 / Q16, c.gyroRangeQ16 / Q16
        self._acc_q, self._gyro_q = (c.accRangeQ16, c.accClipQ16), (c.gyroRangeQ16, c.gyroClipQ16)
        self.approach_us = _ticks(p.approachDuration_s) * TICK_US
        self.perch_hold_us = _ticks(p.perchHold_s) * TICK_US
        self.flip_timeout_us = _ticks(p.flipTimeout_s) * TICK_US
        self.flap_timeout_us = _ticks(p.flapTimeout_s) * TICK_US
        self.stuck_ticks = _ticks(p.stuckTime_s)
        self.clip_ticks = _ticks(p.clipTime_s)
        self.s = _State()

    def reset(self) -> None:
        self.s = _State()

    @property
    def phase(self) -> str:
        return PHASES[self.s.phase]

    def _enter(self, phase: str) -> None:
        self.s.phase = _P[phase]
        self.s.phase_us = 0
        self.s.settle_us = 0

    def _abort(self, reason: str) -> None:
        self._enter("abort")
        self.s.abort = _A[reason]

    def _acc_clipped(self, acc: Sequence[float]) -> bool:
        return any(_at_clip(a, ACC_ADAPTER_LIMIT_G, *self._acc_q) for a in acc)

    def watch(self, acc_g: Sequence[float], gyro_dps: Sequence[float], roll_deg: float = 0.0,
              pitch_deg: float = 0.0) -> bool:
        """ffCoreWatch: one 1 kHz sample; True when the motors must be cut now."""
        s = self.s
        raw = [*acc_g, *gyro_dps, roll_deg, pitch_deg]
        valid = all(math.isfinite(v) for v in raw) and abs(roll_deg) <= ATTITUDE_MAX_DEG \
            and abs(pitch_deg) <= ATTITUDE_MAX_DEG
        if not valid or PHASES[s.phase] != "approach":
            return s.watch_cut
        acc = [min(max(a, -self.acc_range_g), self.acc_range_g) for a in acc_g]
        clipped = self._acc_clipped(acc_g)
        detect = detect_g(acc, s.mean)
        s.watch_peak = detect if s.watch_peak is None else max(s.watch_peak, detect)
        s.watch_clip = s.watch_clip or clipped
        s.watch_cut = s.watch_cut or clipped or detect > self.params.impactAcc_g
        return s.watch_cut

    def step(self, acc_g: Sequence[float], gyro_dps: Sequence[float], roll_deg: float, pitch_deg: float,
             tick: int, cmd: str = "none", dt_us: int = TICK_US) -> CoreOutput:
        p, s = self.params, self.s
        dt_us = min(max(int(dt_us) or TICK_US, DT_MIN_US), DT_MAX_US)
        tick = int(tick) & 0xFFFFFFFF
        raw = [*acc_g, *gyro_dps, roll_deg, pitch_deg]
        valid = all(math.isfinite(v) for v in raw) and abs(roll_deg) <= ATTITUDE_MAX_DEG \
            and abs(pitch_deg) <= ATTITUDE_MAX_DEG
        if valid:
            acc = [min(max(a, -self.acc_range_g), self.acc_range_g) for a in acc_g]
            gyro = [min(max(g, -self.gyro_range_dps), self.gyro_range_dps) for g in gyro_dps]
        else:  # the adapter hands the core a zeroed sample
            acc, gyro, pitch_deg = [0.0] * 3, [0.0] * 3, 0.0
        acc_clipped = self._acc_clipped(acc_g if valid else acc)
        gyro_clip = [_at_clip(g, GYRO_ADAPTER_LIMIT_DPS, *self._gyro_q) for g in (gyro_dps if valid else gyro)]
        gyro_y_clipped = gyro_clip[1]
        clipped = acc_clipped or any(gyro_clip)
        tick_ok = (not s.have_tick) or tick == ((s.last_tick + 1) & 0xFFFFFFFF)
        s.last_tick, s.have_tick = tick, True
        if valid:
            if not s.have_sample:
                s.mean = list(acc)
                s.have_sample = True
            same = [a == b for a, b in zip(acc + gyro, s.last_acc + s.last_gyro)]
            s.last_acc, s.last_gyro = list(acc), list(gyro)
            s.stuck = [n + 1 if k else 0 for n, k in zip(s.stuck, same)]
            s.clip_ticks = s.clip_ticks + 1 if clipped else 0

        detect = detect_g(acc, s.mean)
        if s.watch_peak is not None and s.watch_peak > detect:
            detect = s.watch_peak  # max-held over the watched 1 kHz samples
        hit = detect > p.impactAcc_g or acc_clipped or s.watch_clip
        s.watch_peak, s.watch_clip, s.watch_cut = None, False, False
        rate = -gyro[1] * DEG
        pitch_step = -gyro[1] * dt_us * 1e-6
        est_pitch = pitch_deg if valid else s.last_est_pitch_deg

        phase = PHASES[s.phase]
        active = phase in ("approach", "impact", "flip", "flap")
        if active:
            reason = ""
            if not valid:
                reason = "input"
            elif not tick_ok:
                reason = "tick"
            elif max(s.stuck) >= self.stuck_ticks:
                reason = "sensor_stuck"
            elif s.clip_ticks >= self.clip_ticks or (s.impact and gyro_y_clipped):
                reason = "sensor_clipped"
            elif cmd == "stop":
                reason = "stop"
            if reason:
                self._abort(reason)
                active = False
        phase = PHASES[s.phase]
        if active:
            s.phase_us += dt_us
        if phase == "idle":
            if cmd == "start" and valid:
                self._enter("approach")
        elif phase == "approach":
            if hit:  # no arm delay (ff_core.c)
                self._enter("impact")
                s.impact_tick = tick
                s.impact = True
                s.pitch_deg = s.last_est_pitch_deg
            elif s.phase_us >= self.approach_us:
                self._abort("approach_timeout")
        if s.impact and valid:
            s.pitch_deg += pitch_step
        if valid and not s.impact:
            s.last_est_pitch_deg = est_pitch
            s.mean = [m + (a - m) / MEAN_TICKS for a, m in zip(acc, s.mean)]

        pitch_out = s.pitch_deg if s.impact else est_pitch
        theta = (pitch_out + 90.0 - p.legAngle_deg) * DEG

        if phase == "impact":
            self._enter("flip")
            phase = "flip"
        if phase == "flip" and p.strategy == "flip-and-flap":
            if rate < -p.flapArmRate_dps * DEG:
                s.flap_armed = True
            if s.flap_armed and rate > 0:
                self._enter("flap")
            elif s.phase_us >= self.flip_timeout_us:
                self._abort("flip_timeout")
        elif phase in ("flip", "flap"):
            held = abs(math.sqrt(sum(a * a for a in acc)) - 1.0) < PERCH_ACC_TOL_G
            settled = abs(rate) < p.perchRate_dps * DEG and abs(theta - p.thetaRef_deg * DEG) < p.perchBand_deg * DEG \
                and held
            s.settle_us = s.settle_us + dt_us if settled else 0
            if s.settle_us >= self.perch_hold_us:
                self._enter("perched")
            elif s.phase_us >= (self.flip_timeout_us if phase == "flip" else self.flap_timeout_us):
                self._abort("flip_timeout" if phase == "flip" else "flap_timeout")

        p_term, d_term = pd_terms(theta, rate, p)
        frac = pd_thrust_fraction(theta, rate, p)
        phase = PHASES[s.phase]
        mode, motor, sp_pitch, sp_thrust, flap = "off", (0.0, 0.0, 0.0, 0.0), 0.0, 0, 0.0
        if phase == "approach":
            mode, sp_pitch, sp_thrust = "attitude", -p.approachPitch_deg, thrust_command_from_n(p.approachThrust_N)
        elif phase == "flap":
            mode, flap = "motors", frac
            motor = (0.0, frac, frac, 0.0)
        return CoreOutput(
            phase=phase, mode=mode, motor=motor, setpoint_pitch_deg=sp_pitch, setpoint_thrust=sp_thrust,
            theta_rad=theta, theta_rate_radps=rate, pitch_deg=pitch_out, detect_g=detect,
            p_term_N=p_term, d_term_N=d_term, flap_thrust=flap, impact_tick=s.impact_tick,
            abort_reason=ABORT_REASONS[s.abort],
        )
