"""The trial's IMU: the CF2.0's MPU-9250 by default, the CF2.1's BMI088 on request (its 24 g range,
145 Hz acc at 1.6 kHz, and the core's clip levels for it)."""

from __future__ import annotations

import pytest

from core_support import require_core

require_core()

from host_tools.errors import UsageError  # noqa: E402
from sim_harness.core.binding import CoreParams  # noqa: E402
from sim_harness.trial.run import TrialConfig, run_trial  # noqa: E402


def test_that_a_bmi088_trial_detects_the_contact_and_cuts_within_a_millisecond_or_so_of_the_mpu9250_one():
    cfg = dict(v0_mps=1.0, seed=2, duration_s=1.2)
    mpu = run_trial(TrialConfig(**cfg), record=False).metrics
    bmi = run_trial(TrialConfig(**cfg, sensor="bmi088"), record=False).metrics  # the wall's approach, its default
    # its wider hardware filter passes the hit sooner, which its higher threshold (0.9 g) takes back
    # and a little more: at 1 m/s it cuts 2.9 ms after contact against the MPU-9250's 1.9 ms
    assert bmi["motor_cut_delay_s"] is not None
    assert bmi["motor_cut_delay_s"] <= mpu["motor_cut_delay_s"] + 1.5e-3


def test_that_the_simplified_loop_flies_the_bmi088_too():
    m = run_trial(TrialConfig(model="simplified", v0_mps=1.0, seed=2, duration_s=1.2, sensor="bmi088",
                              core=CoreParams.for_sensor("bmi088")), record=False).metrics
    assert m["impact_detect_delay_s"] is not None


def test_that_an_unknown_sensor_is_refused_naming_the_allowed_ones():
    with pytest.raises(UsageError, match="sensor must be one of mpu9250, bmi088"):
        TrialConfig(sensor="icm").validate()
