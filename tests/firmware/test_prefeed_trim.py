"""How long the app's level pre-feed must last for the stock PID to carry the pitch trim into the approach.

The stock PID resets every integrator when the setpoint's modes change (controller_pid.c:43-50,66-83,
attitude_pid_controller.c:183-191; crazyflie-firmware 2a18fc29). From a position-mode hover (the
high-level planner, a flow deck, a lighthouse) the app's attitude setpoint is such a change, so the
app makes it in a level pre-feed (flipflap_app.h FLIPFLAP_APP_PREFEED_MS) rather than at START. The
trim that holds the leg's moment must then be rebuilt before the dash.

The trial: the firmware's pitch cascade at its defaults, run at ATTITUDE_RATE 500 Hz
(stabilizer_types.h:372, controller_pid.c:119-147): the attitude PI (PID_PITCH_KP 6, KI 3, limit 20,
platform_defaults_cf2.h:120-124) gives the rate setpoint; the rate PID (PID_PITCH_RATE_KP 250, KI 500,
KD 2.5 on the measurement, limit 33.3, platform_defaults_cf2.h:102-106; pid.c:58-121) the pitch
command, saturated to int16 (attitude_pid_controller.c:149). The power distribution gives each motor
+-pitch/2 (power_distribution_quadrotor.c:84-93, legacy mode), so the pitch moment is 2 pitch dF/du arm/sqrt(2)
on the cf20 profile (Foerster's map at the 42 g hover, arm 46 mm, Iyy 2.3951e-5 kg m^2); each motor
lags its command first-order at the profile's spin-up time constant, bracketed 12.5-180 ms
(docs/vehicles.md). A constant moment, the leg's, needs a steady pitch command of 1000 units (about
0.5 mm of centre-of-mass offset at 42 g); the system is linear below the limits, so the trim's effect
scales with it. At START the attitude setpoint steps to the approach's -30 deg.

The trim's effect is the pitch with the moment minus the pitch without it, over the approach's first
second (the paper's 2.4 m take about 0.9 s).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from host_tools.thrust import foerster_thrust_N

ATTITUDE_HZ = 500.0
J_KGM2 = 2.3951e-5     # cf20 profile pitch_inertia_kgm2 (paper Sec. II)
ARM_X_M = 0.046 / math.sqrt(2.0)  # cf20 arm_m, motors on the diagonals
MASS_KG = 0.042
G_MPS2 = 9.81
TRIM_UNITS = 1000.0    # steady pitch command that holds the leg's moment
APPROACH_DEG = -30.0


def hover_command() -> float:
    lo, hi = 0.0, 65535.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if foerster_thrust_N(mid) < MASS_KG * G_MPS2 / 4.0 else (lo, mid)
    return 0.5 * (lo + hi)


def moment_per_unit_Nm() -> float:
    u = hover_command()
    return 2.0 * (2.0 * 2.130295e-11 * u + 1.032633e-6) * ARM_X_M


def pitch_trace(tau_s: float, prefeed_s: float, trim_units: float, duration_s: float) -> np.ndarray:
    """Pitch [deg] every 2 ms from the PID's reset (integrators zeroed, the motors still holding the
    trim as in the hover before), the setpoint level until prefeed_s, then the approach's."""
    k = moment_per_unit_Nm()
    dt, sub = 1.0 / ATTITUDE_HZ, 10
    h = dt / sub
    m_leg = -k * trim_units
    theta = omega = integ_att = integ_rate = 0.0
    omega_prev = 0.0
    m_motor = -m_leg
    out = np.empty(int(round(duration_s * ATTITUDE_HZ)))
    for n in range(out.size):
        desired = APPROACH_DEG if (n + 1) * dt > prefeed_s else 0.0
        err_att = desired - theta
        integ_att = min(20.0, max(-20.0, integ_att + err_att * dt))
        rate_desired = 6.0 * err_att + 3.0 * integ_att
        err_rate = rate_desired - omega
        integ_rate = min(33.3, max(-33.3, integ_rate + err_rate * dt))
        u = 250.0 * err_rate + 500.0 * integ_rate + 2.5 * (-(omega - omega_prev) / dt)
        omega_prev = omega
        u = min(32767.0, max(-32768.0, u))
        for _ in range(sub):
            m_motor += (k * u - m_motor) * (h / tau_s)
            omega += (m_leg + m_motor) / J_KGM2 * (180.0 / math.pi) * h
            theta += omega * h
        out[n] = theta
    return out


def trim_error_in_approach_deg(tau_s: float, prefeed_s: float) -> float:
    """Largest |pitch error| the trim's rebuild leaves in the approach's first second [deg]."""
    with_trim = pitch_trace(tau_s, prefeed_s, TRIM_UNITS, prefeed_s + 1.0)
    without = pitch_trace(tau_s, prefeed_s, 0.0, prefeed_s + 1.0)
    start = int(round(prefeed_s * ATTITUDE_HZ))
    return float(np.max(np.abs(with_trim[start:] - without[start:])))


def test_that_the_prefeed_constant_is_the_one_this_trial_chose() -> None:
    from pathlib import Path

    header = (Path(__file__).resolve().parents[2] / "firmware_app" / "src" / "flipflap_app.h").read_text()
    assert "#define FLIPFLAP_APP_PREFEED_MS 1000u" in header


@pytest.mark.parametrize("tau_s", [0.0125, 0.05, 0.18])
def test_that_a_300_ms_prefeed_leaves_most_of_the_trims_error_in_the_approach(tau_s: float) -> None:
    at_start = trim_error_in_approach_deg(tau_s, 0.0)  # the reset at START, as before the pre-feed
    at_300 = trim_error_in_approach_deg(tau_s, 0.3)
    assert at_300 > 0.6 * at_start


@pytest.mark.parametrize("tau_s, most_deg", [(0.0125, 0.08), (0.05, 0.08), (0.18, 0.30)])
def test_that_a_1_s_prefeed_carries_the_trim_into_the_approach(tau_s: float, most_deg: float) -> None:
    at_start = trim_error_in_approach_deg(tau_s, 0.0)
    at_1s = trim_error_in_approach_deg(tau_s, 1.0)
    assert at_1s <= most_deg
    assert at_1s < 0.35 * at_start


def test_that_1000_units_of_trim_is_half_a_millimetre_of_centre_of_mass_offset() -> None:
    offset_m = moment_per_unit_Nm() * TRIM_UNITS / (MASS_KG * G_MPS2)
    assert offset_m == pytest.approx(0.49e-3, rel=0.03)


if __name__ == "__main__":  # the figures docs/safety.md quotes
    for tau in (0.0125, 0.05, 0.18):
        row = [trim_error_in_approach_deg(tau, pf) for pf in (0.0, 0.3, 0.5, 1.0)]
        print(f"spin-up {tau * 1000:5.1f} ms: reset at START {row[0]:.2f} deg, pre-feed 0.3 s {row[1]:.2f}, "
              f"0.5 s {row[2]:.2f}, 1.0 s {row[3]:.2f} (per {TRIM_UNITS:.0f} units of trim)")
