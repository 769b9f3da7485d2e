"""Scripted IMU signals for the core: ordinary flight and a wall impact, filtered as the firmware does.

A small stand-in for the full simulation, used by `flipflap demo`, the core's
tests and its benchmark. Raw body-frame specific force and rate are made at
1 kHz, noised at the datasheet densities, clipped at the IMU limits (+-16 g,
+-2000 deg/s), low-passed with 2-pole Butterworth filters at the firmware's
cut-offs (acc 30 Hz, gyro 80 Hz) and decimated to the core's 100 Hz.

Impact model: at contact the leg compresses; the wall pushes the CoM along
the leg line (body -x) with a half-sine force that removes the radial speed
v0 sin(theta0) in `contact_s`; the tangential part starts the flip at
d(theta)/dt = -v0 cos(theta0) / L. After that the vehicle is a pendulum on
its leg about the foot (theta'' = g/L sin(theta) - damping - thrust torque).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from sim_harness.core.binding import TICK_HZ
from sim_harness.sensors.imu import lpf2p_coefficients, lpf2p_reference

G_MPS2 = 9.81
RAW_HZ = 1000
DECIM = RAW_HZ // TICK_HZ
ACC_CLIP_G = 16.0
GYRO_CLIP_DPS = 2000.0
ACC_NOISE_G_RTHZ = 300e-6  # MPU-9250 datasheet
GYRO_NOISE_DPS_RTHZ = 0.01


class Lpf2p:
    """The firmware's 2-pole low-pass on one channel, one sample at a time (the closed-loop script
    needs its output before the next input exists); coefficients and priming as sim_harness.sensors.imu."""

    def __init__(self, sample_hz: float, cutoff_hz: float) -> None:
        self.b0, self.b1, self.b2, self.a1, self.a2 = lpf2p_coefficients(sample_hz, cutoff_hz)
        self.d1 = self.d2 = 0.0
        self.primed = False

    def apply(self, x: float) -> float:
        if not self.primed:  # start settled at the first value
            self.d1 = self.d2 = x / (1.0 + self.a1 + self.a2)
            self.primed = True
        d0 = x - self.d1 * self.a1 - self.d2 * self.a2
        y = d0 * self.b0 + self.d1 * self.b1 + self.d2 * self.b2
        self.d2, self.d1 = self.d1, d0
        return y


def filter_imu(acc_raw_g: np.ndarray, gyro_raw_dps: np.ndarray, seed: int | None = 0,
               noise_scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Raw 1 kHz (n, 3) signals -> what the firmware hands the core at 100 Hz (every 10th sample)."""
    rng = np.random.default_rng(seed)
    sig_a = ACC_NOISE_G_RTHZ * math.sqrt(RAW_HZ / 2) * noise_scale
    sig_g = GYRO_NOISE_DPS_RTHZ * math.sqrt(RAW_HZ / 2) * noise_scale
    acc = np.clip(acc_raw_g + rng.normal(0.0, sig_a, acc_raw_g.shape), -ACC_CLIP_G, ACC_CLIP_G)
    gyro = np.clip(gyro_raw_dps + rng.normal(0.0, sig_g, gyro_raw_dps.shape), -GYRO_CLIP_DPS, GYRO_CLIP_DPS)
    out_a = np.column_stack([lpf2p_reference(acc[:, k], RAW_HZ, 30.0) for k in range(3)])
    out_g = np.column_stack([lpf2p_reference(gyro[:, k], RAW_HZ, 80.0) for k in range(3)])
    return out_a[DECIM - 1::DECIM], out_g[DECIM - 1::DECIM]


def impact_pulse_g(v_radial_mps: float, contact_s: float) -> np.ndarray:
    """Half-sine deceleration [g] at 1 kHz that removes v_radial_mps in contact_s."""
    n = max(1, int(round(contact_s * RAW_HZ)))
    t = (np.arange(n) + 0.5) / RAW_HZ
    peak = math.pi * v_radial_mps / (2.0 * contact_s) / G_MPS2
    return peak * np.sin(math.pi * t / contact_s)


def ordinary_flight_raw(duration_s: float, kind: str, thrust_g: float = 1.2) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Raw (acc_g, gyro_dps, pitch_deg) at 1 kHz of a flight without an impact.

    kind: "hover" (1 g), "takeoff" (thrust ramps 0 -> 1.4 g -> 1 g), "approach" (pitch to -30 deg over
    0.3 s at thrust_g with drag growing to 0.1 g), "maneuver" (pitch +-20 deg doublets at 2 Hz).
    """
    n = int(round(duration_s * RAW_HZ))
    t = np.arange(n) / RAW_HZ
    acc = np.zeros((n, 3))
    gyro = np.zeros((n, 3))
    pitch = np.zeros(n)
    if kind == "hover":
        acc[:, 2] = 1.0
    elif kind == "takeoff":
        acc[:, 2] = np.interp(t, [0.0, 0.15, 0.6, 1.0], [0.0, 1.4, 1.4, 1.0])
    elif kind == "approach":
        ramp = np.clip(t / 0.3, 0.0, 1.0)
        pitch = -30.0 * (0.5 - 0.5 * np.cos(math.pi * ramp))
        gyro[:, 1] = -np.gradient(pitch, 1.0 / RAW_HZ)  # gyro.y > 0 is nose-down
        acc[:, 2] = np.interp(t, [0.0, 0.1], [1.0, thrust_g])
        acc[:, 0] = -0.1 * np.clip(t / max(duration_s, 1e-9), 0.0, 1.0)
    elif kind == "maneuver":
        pitch = 20.0 * np.sin(2.0 * math.pi * 2.0 * t)
        gyro[:, 1] = -np.gradient(pitch, 1.0 / RAW_HZ)
        acc[:, 2] = 1.0 / np.cos(np.radians(pitch))
    else:
        raise ValueError(f"unknown flight kind {kind!r}")
    return acc, gyro, pitch


@dataclass(frozen=True)
class Scenario:
    """A scripted perching run, open loop up to the impact and closed loop through the core after."""

    v0_mps: float = 2.0
    contact_s: float = 0.006  # leg compression time
    leg_m: float = 0.15
    hover_s: float = 0.3  # before the start command
    approach_s: float = 1.2  # start command -> contact
    after_s: float = 4.5
    thrust_g: float = 1.2  # approach specific force along body z
    damping_per_s: float = 1.5  # pendulum damping of the hinge/leg
    flap_accel_radps2: float = 19.0  # angular deceleration of full rear-pair thrust
    seed: int = 0
    noise_scale: float = 1.0


@dataclass
class ScriptedRun:
    t_s: np.ndarray
    phase: list[str]
    theta_rad: np.ndarray  # the scripted (true) theta
    contact_tick: int  # the first tick whose sample includes the contact
    outputs: list  # the step function's outputs


def run_scripted(step: Callable[..., object], sc: Scenario = Scenario(), first_tick: int = 1,
                 watch: Callable[..., bool] | None = None) -> ScriptedRun:
    """Drive step(acc_g, gyro_dps, roll_deg, pitch_deg, tick, cmd) -> CoreOutput through the scenario;
    with watch(acc_g, gyro_dps, roll_deg, pitch_deg) -> bool (the cut watch) on every 1 kHz sample,
    the approach thrust stops on the sample it answers true, as the firmware's controller hook does."""
    rng = np.random.default_rng(sc.seed)
    fa = [Lpf2p(RAW_HZ, 30.0) for _ in range(3)]
    fg = [Lpf2p(RAW_HZ, 80.0) for _ in range(3)]
    sig_a = ACC_NOISE_G_RTHZ * math.sqrt(RAW_HZ / 2) * sc.noise_scale
    sig_g = GYRO_NOISE_DPS_RTHZ * math.sqrt(RAW_HZ / 2) * sc.noise_scale
    approach_pitch = -30.0
    theta0 = math.radians(90.0 + approach_pitch)
    pulse = impact_pulse_g(sc.v0_mps * math.sin(theta0), sc.contact_s)
    g_over_l = G_MPS2 / sc.leg_m

    n_ticks = int(round((sc.hover_s + sc.approach_s + sc.after_s) * TICK_HZ))
    start_tick = int(round(sc.hover_s * TICK_HZ))
    contact_raw = int(round((sc.hover_s + sc.approach_s) * RAW_HZ))
    theta, rate = theta0, -sc.v0_mps * math.cos(theta0) / sc.leg_m
    flap, thrust_on = 0.0, True
    ts, phases, thetas, outs = [], [], [], []
    i_raw = 0
    for k in range(n_ticks):
        for _ in range(DECIM):
            t = i_raw / RAW_HZ
            if i_raw < contact_raw:
                ta = t - sc.hover_s
                if ta < 0:
                    p, q, az = 0.0, 0.0, 1.0
                else:
                    ramp = min(ta / 0.3, 1.0)
                    p = approach_pitch * (0.5 - 0.5 * math.cos(math.pi * ramp))
                    q = -approach_pitch * 0.5 * math.pi / 0.3 * math.sin(math.pi * ramp) if ramp < 1.0 else 0.0
                    az = 1.0 + (sc.thrust_g - 1.0) * min(ta / 0.1, 1.0)
                acc_raw = [(-0.05 if ta >= 0 else 0.0), 0.0, az]
                gyro_raw = [0.0, q, 0.0]  # q: nose-down rate, deg/s
                pitch_true = p
            else:
                j = i_raw - contact_raw
                in_contact = j < len(pulse)
                if in_contact:  # the leg compresses; the tangential rate carries on
                    acc_ang = 0.0
                else:  # pendulum on the leg about the foot; rear thrust brakes the downswing
                    brake = sc.flap_accel_radps2 * flap if rate > 0 else 0.0
                    acc_ang = g_over_l * math.sin(theta) - sc.damping_per_s * rate - brake
                rate += acc_ang / RAW_HZ
                theta += rate / RAW_HZ
                # Specific force at the CoM in body axes [g], CoM at L(-sin th, cos th) from the foot,
                # x_b = (sin th, -cos th) towards the foot, z_b = (cos th, sin th):
                # f.x_b = L th'^2 - g cos th, f.z_b = -L th'' + g sin th; the wall's push is along -x_b.
                ax_b = sc.leg_m * rate * rate / G_MPS2 - math.cos(theta) - (pulse[j] if in_contact else 0.0)
                az_b = -sc.leg_m * acc_ang / G_MPS2 + math.sin(theta) + (sc.thrust_g if thrust_on else 0.0)
                acc_raw = [ax_b, 0.0, az_b]
                gyro_raw = [0.0, -math.degrees(rate), 0.0]  # d(theta)/dt = -gyro.y
                pitch_true = math.degrees(theta) - 90.0
            a = [fa[c].apply(min(max(acc_raw[c] + rng.normal(0.0, sig_a), -ACC_CLIP_G), ACC_CLIP_G))
                 for c in range(3)]
            w = [fg[c].apply(min(max(gyro_raw[c] + rng.normal(0.0, sig_g), -GYRO_CLIP_DPS), GYRO_CLIP_DPS))
                 for c in range(3)]
            if watch is not None and watch(a, w, 0.0, 0.0):
                thrust_on = False
            i_raw += 1
        # The estimator's Euler pitch folds at +-90 deg and the impact disturbs it: the core must not need it.
        est_pitch = max(-90.0, min(90.0, pitch_true))
        cmd = "start" if k == start_tick else "none"
        out = step(a, w, 0.0, est_pitch, first_tick + k, cmd)
        outs.append(out)
        ph = getattr(out, "phase")
        thrust_on = ph == "approach"
        flap = float(getattr(out, "flap_thrust"))
        ts.append(k / TICK_HZ)
        phases.append(ph)
        thetas.append(theta)
    # The tick whose 10 raw samples hold the first contact sample.
    contact_tick = first_tick + contact_raw // DECIM
    return ScriptedRun(np.array(ts), phases, np.array(thetas), contact_tick, outs)
