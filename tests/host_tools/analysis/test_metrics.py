"""Per-trial metrics, each checked against the synthetic trial's known truth."""

from __future__ import annotations

import numpy as np
import pytest

from host_tools.analysis.metrics import find_meta, trial_metrics
from host_tools.logs.flightlog import FlightLog
from logs_fixtures import SYNTHETIC_V0_MPS as V0_TRUE
from logs_fixtures import fixture, synthetic_trial


def test_that_impact_speed_is_integrated_from_the_approach_within_3_percent():
    m = trial_metrics(synthetic_trial())
    assert m.impact_speed_mps == pytest.approx(V0_TRUE, rel=0.03)
    assert "logged approach start" in m.impact_speed_method


def test_that_impact_speed_without_phases_is_integrated_too_and_says_so():
    m = trial_metrics(synthetic_trial(with_app=False, rate_hz=100.0))
    assert m.impact_speed_mps == pytest.approx(V0_TRUE, rel=0.05)
    assert "from the last level pitch at t = 0.410 s" in m.impact_speed_method  # 3 deg into the 0.4 s tilt


def test_that_a_simulations_v0_is_taken_from_its_metadata():
    m = trial_metrics(synthetic_trial(v0_in_meta=True))
    assert m.impact_speed_mps == 2.0 and "meta v0_mps" in m.impact_speed_method


def test_that_find_meta_looks_one_level_down():
    assert find_meta({"config": {"v0_mps": 3.0}}, "v0_mps") == 3.0
    assert find_meta({"x": 1}, "v0_mps") is None


def test_that_peak_flip_angle_comes_from_the_tracked_pitch():
    m = trial_metrics(synthetic_trial())
    assert m.peak_flip_angle_deg == pytest.approx(130.0, abs=0.5)
    assert m.peak_flip_angle_source == "flipflap.pitch" and m.min_theta_deg == pytest.approx(50.0, abs=0.5)


def test_that_without_the_app_the_peak_is_integrated_from_the_gyro_beyond_90_deg():
    m = trial_metrics(synthetic_trial(with_app=False))
    assert m.peak_flip_angle_deg == pytest.approx(130.0, abs=1.0)
    assert "integrated" in m.peak_flip_angle_source


def test_that_flap_duration_and_thrust_on_time_match_the_log():
    m = trial_metrics(synthetic_trial())
    assert m.flap_duration_s == pytest.approx(0.90, abs=0.011)  # flap 1.12 .. 2.02 s
    assert m.thrust_on_s == pytest.approx(0.60, abs=0.011)  # thrust 1.12 .. 1.72 s
    assert m.perched and m.outcome == "perched" and m.abort_reason is None


def test_that_a_detached_trial_is_not_perched():
    m = trial_metrics(synthetic_trial("detached", with_app=False))
    assert not m.perched and m.outcome == "detached" and m.thrust_on_s is None


def test_that_log30s_landing_is_no_trial_and_measures_nothing():
    m = trial_metrics(fixture_log("log30"))
    assert not m.trial and not m.perched and m.outcome == "no trial"
    assert m.impact_speed_mps is None and m.peak_acc_g is None and m.peak_flip_angle_deg is None


def test_that_the_apex_of_a_simulated_flip_is_its_smallest_theta():
    m = trial_metrics(synthetic_trial())
    assert m.min_theta_deg == pytest.approx(180.0 - m.peak_flip_angle_deg, abs=0.5)


def fixture_log(name):
    from host_tools.logs.logio import read_log

    return read_log(fixture(name))


def test_that_metrics_are_json_ready():
    import json

    json.dumps(trial_metrics(synthetic_trial()).to_json())


def test_that_the_peak_of_a_nose_down_flip_is_its_most_negative_pitch():
    m = trial_metrics(synthetic_trial(flip_sign=-1.0))
    assert m.peak_flip_angle_deg == pytest.approx(-190.0, abs=0.5)


def test_that_a_tumble_after_the_flip_does_not_count_as_the_flips_peak():
    import numpy as np

    from host_tools.analysis.metrics import flip_extreme

    t = np.linspace(0.0, 2.0, 201)
    # Flip down to -56 deg at 0.2 s, swing back, then tumble through whole turns.
    pitch = np.where(t < 0.2, -30.0 - 130.0 * t, -56.0 + 900.0 * (t - 0.2) ** 2)
    peak_t, peak = flip_extreme(t, pitch, 0.0, 2.0)
    assert peak == pytest.approx(-56.0) and peak_t == pytest.approx(0.2)


def _drifting_gyro_at_rest(seconds: float = 60.0):
    """A vehicle at rest on its feet for a minute: 1 g up, a gyro.y bias of 3 deg/s, no maneuver."""
    import numpy as np

    from host_tools.logs.flightlog import FlightLog

    t = np.arange(0.0, seconds, 0.01)
    rng = np.random.default_rng(3)
    imu = {"t_s": t, "acc.x": rng.normal(0, 2e-3, t.size), "acc.y": rng.normal(0, 2e-3, t.size),
           "acc.z": 1.0 + rng.normal(0, 2e-3, t.size), "gyro.y": 3.0 + rng.normal(0, 0.1, t.size)}
    return FlightLog.from_blocks({"imu": imu}, source="cfclient")


def test_that_without_a_maneuver_the_gyro_is_not_integrated_into_a_drifting_pitch():
    from host_tools.analysis.metrics import pitch_deg

    t, p, src = pitch_deg(_drifting_gyro_at_rest(), None)
    assert abs(p).max() < 2.0  # integrated, the bias alone would reach 180 deg
    assert "accelerometer tilt" in src and "gyro" not in src


def test_that_the_flight_plot_of_a_log_without_a_trial_says_which_pitch_it_shows():
    import numpy as np

    from host_tools.plots.flight import trial_figure

    fig = trial_figure([_drifting_gyro_at_rest()], labels=["rest"])
    pitch = [ln for ln in fig.axes[0].get_lines() if "pitch" in ln.get_label() and not ln.get_label().startswith("(")]
    assert pitch and "accelerometer tilt" in pitch[0].get_label()
    assert np.abs(pitch[0].get_ydata()).max() < 2.0


def test_that_log30s_pitch_is_not_a_gyro_integral_over_the_whole_flight():
    from host_tools.analysis.metrics import pitch_deg

    t, p, src = pitch_deg(fixture_log("log30"), None)
    assert "integrated" not in src


def _with_block(log, block):
    blocks = {b.name: {"t_s": b.t_s, **b.values} for b in log.blocks}
    blocks["state"] = block
    return FlightLog.from_blocks(blocks, source="cfclient")


def test_that_the_impact_speed_comes_from_the_logged_estimator_velocity_when_there():
    base = synthetic_trial(with_app=False)
    t = np.arange(0.0, 2.6, 0.01)
    v = np.where(t < 0.85, 1.2, 0.0)
    m = trial_metrics(_with_block(base, {"t_s": t, "stateEstimate.vx": v, "stateEstimate.vy": 0.5 + 0 * t}))
    assert m.impact_speed_mps == pytest.approx(1.3)  # hypot(1.2, 0.5)
    assert m.impact_speed_method.startswith("stateEstimate.vx, stateEstimate.vy at t = 0.830 s, 0.020 s before")


def test_that_the_impact_speed_comes_from_the_logged_position_without_a_velocity():
    base = synthetic_trial(with_app=False)
    t = np.arange(0.0, 2.6, 0.01)
    x = np.minimum(t, 0.85) * 1.5
    m = trial_metrics(_with_block(base, {"t_s": t, "stateEstimate.x": x}))
    assert m.impact_speed_mps == pytest.approx(1.5)
    assert "stateEstimate.x change over 0.0" in m.impact_speed_method


def test_that_an_impact_speed_from_the_accelerometer_is_flagged_as_estimated():
    m = trial_metrics(synthetic_trial(with_app=False))
    assert m.impact_speed_mps == pytest.approx(V0_TRUE, rel=0.05)
    assert m.impact_speed_method.startswith("estimated: integrated horizontal specific force")
