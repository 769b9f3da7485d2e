"""The chain's points a recording carries for drawing come from the plant's own kinematics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from core_support import require_core

require_core()

from sim_harness.trial.run import TrialConfig, run_trial  # noqa: E402


@pytest.mark.parametrize("wall_deg", [0.0, -30.0])
def test_that_the_leg_points_end_at_the_plants_foot_and_start_at_its_mount(wall_deg):
    from sim_harness.plants import multilink as ml
    from sim_harness.plants.airframe import airframe_by_name

    log = run_trial(TrialConfig(strategy="flip-and-flap", wall_alpha_deg=wall_deg, duration_s=1.5)).log
    t, foot_h = log.signal("sim.footHeight")
    fx, fz = log.signal("sim.leg4.x")[1], log.signal("sim.leg4.z")[1]
    n = ml.Wall(math.radians(wall_deg)).n
    # The foot tip's distance from the wall is the plant's foot height, within the record's skew of
    # one 0.2 ms step (the height is the last step's start) at the foot's own speed.
    speed = np.hypot(np.diff(fx), np.diff(fz)) / np.diff(t)  # over each millisecond
    skew = np.abs(fx * n[0] + fz * n[1] - foot_h)[1:]
    assert np.all(skew < 1e-4 + 2e-4 * 1.5 * speed), (skew / np.maximum(speed, 1e-9)).max()
    af = airframe_by_name(TrialConfig().airframe)
    mount = math.hypot(af.mount_x_m, af.mount_z_m)
    sig = lambda name: log.signal(name)[1]  # noqa: E731
    d = np.hypot(sig("sim.leg0.x") - sig("sim.x"), sig("sim.leg0.z") - sig("sim.z"))
    assert np.allclose(d, mount, atol=1e-9)
    corners = np.array(log.meta["chain"]["body_corners_m"])
    assert corners.shape == (4, 2) and np.ptp(corners[:, 0]) == pytest.approx(af.body.length_m)


def test_that_the_simplified_models_leg_is_a_straight_line_from_its_com_to_the_pivot():
    log = run_trial(TrialConfig(model="simplified", strategy="flip", v0_mps=1.0, duration_s=1.2)).log
    x, z = log.signal("sim.x")[1], log.signal("sim.z")[1]
    assert np.allclose(log.signal("sim.leg0.x")[1], x) and np.allclose(log.signal("sim.leg0.z")[1], z)
    assert np.allclose(log.signal("sim.leg4.x")[1], 0.0) and np.allclose(log.signal("sim.leg2.z")[1], z / 2)
    assert len(log.meta["chain"]["body_corners_m"]) == 4
