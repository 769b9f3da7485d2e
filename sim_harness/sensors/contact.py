"""A wall contact as the IMU feels it, on the true signals' grid (sim_harness.sensors.aggressive.FINE_HZ).

During an approach at pitch_deg nose-down the leg line (body x) meets the wall at 90 - pitch_deg:
the contact removes the speed along it, v0 cos(pitch), with a half-sine push along body -x lasting
contact_s (sim_harness.sensors.scenario.impact_pulse_g's shape); holding the height takes thrust
acc.z = 1 / cos(pitch); a 0.05 g air drag along -x. The contact starts offset_ms into the
millisecond window of 1 kHz read CONTACT_AT_MS.
"""

from __future__ import annotations

import math

import numpy as np

from sim_harness.sensors.aggressive import FINE_HZ, G_MPS2

CONTACT_AT_MS = 1000  # the 1 kHz read whose millisecond holds a contact starting at offset 0
DRAG_G = 0.05


def wall_contact(v0_mps: float, contact_s: float, offset_ms: float, pitch_deg: float,
                 n_ms: int = 1200) -> tuple[np.ndarray, int]:
    """(true acc at the IMU [g], (n_ms * FINE_HZ / 1000, 3); the 1 kHz read whose millisecond holds the
    contact's start)."""
    per = int(round(FINE_HZ / 1000.0))
    acc = np.tile([-DRAG_G, 0.0, 1.0 / math.cos(math.radians(pitch_deg))], (n_ms * per, 1))
    n = max(1, int(round(contact_s * FINE_HZ)))
    t = (np.arange(n) + 0.5) / FINE_HZ
    v_radial = v0_mps * math.cos(math.radians(pitch_deg))
    peak_g = math.pi * v_radial / (2.0 * contact_s) / G_MPS2
    i0 = int(round((CONTACT_AT_MS + offset_ms) * per))
    acc[i0:i0 + n, 0] -= peak_g * np.sin(math.pi * t / contact_s)
    return acc, CONTACT_AT_MS + int(offset_ms)


__all__ = ["CONTACT_AT_MS", "wall_contact"]
