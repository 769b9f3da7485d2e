"""A trial starts with the vehicle already in the dash: the first sample the core sees is the dash's
reading (csrc/imu.c, ffsimImuStart), so its running mean of acc.x starts there, as the firmware's
would have settled on it, and the first ticks read no deceleration."""

from __future__ import annotations

import numpy as np
import pytest

from sim_harness.trial.config import TrialConfig
from sim_harness.trial.run import run_trial

# A calibrated profile of the flight CSV scales cf20's map by 1.42 (docs/vehicles.md): the dash's
# drag then reads -0.72 g along body x, which the zeroed start took for a 0.72 g hit on the first tick.
THRUST_SCALES = (1.0, 1.42)


@pytest.mark.parametrize("model, wall_deg", [("multilink", 0.0), ("multilink", -30.0), ("simplified", 0.0)])
@pytest.mark.parametrize("sensor", ["mpu9250", "bmi088"])
@pytest.mark.parametrize("thrust_scale", THRUST_SCALES)
def test_that_the_core_reads_no_deceleration_on_its_first_ticks_in_the_dash(model, wall_deg, sensor, thrust_scale):
    r = run_trial(TrialConfig(model=model, wall_alpha_deg=wall_deg, sensor=sensor, thrust_scale=thrust_scale,
                              duration_s=0.2), record=True)
    t, detect_g = r.log.signal("flipflap.detect")
    assert np.max(np.abs(detect_g[:5])) < 0.02, detect_g[:5]
    _, acc_x = r.log.signal("acc.x")
    # the dash's drag along body x (-0.50 g at 30 deg, -0.39 g at the -30 deg wall's 25 deg): the mean
    # starts there, not at 0
    assert acc_x[0] < -0.3


@pytest.mark.parametrize("thrust_scale", THRUST_SCALES)
def test_that_the_first_detection_comes_after_the_foot_touches_the_wall(thrust_scale):
    r = run_trial(TrialConfig(thrust_scale=thrust_scale, duration_s=1.2), record=False)
    m = r.metrics
    assert m["catches"] >= 1  # the foot reached the wall
    assert m["impact_detect_t_s"] >= m["contact_t_s"]


def test_that_the_nominal_trial_detects_the_wall_within_two_ticks_of_the_touch():
    m = run_trial(TrialConfig(duration_s=1.2), record=False).metrics
    assert 0.0 <= m["impact_detect_delay_s"] < 0.021, m["impact_detect_delay_s"]
