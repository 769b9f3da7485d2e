"""Issue 21's plant artefacts, each gone: the catch's friction, a pull-off free of the contact stiffness,
the energy without a phantom spring, and twins agreeing on every flag."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from core_support import require_core

require_core()

from sim_harness.plants import multilink as ml  # noqa: E402
from sim_harness.plants.airframe import paper_airframe  # noqa: E402
from _mlhelp import CPlant, random_state  # noqa: E402


def _index(name: str) -> int:
    return ml.PARAM_NAMES.index(name)


def _normal_pull_chain(kn_scale: float) -> tuple[np.ndarray, ml.P, np.ndarray]:
    """The chain straight out from the vertical wall, its foot on it, no gravity and a line-thin
    body: a force on the body along the wall's outward normal is pure tension through the foot."""
    af = paper_airframe()
    c = af.contact
    af = replace(af, contact=replace(c, kn_N_per_m=c.kn_N_per_m * kn_scale,
                                     hold_dn_Ns_per_m=c.hold_dn_Ns_per_m * math.sqrt(kn_scale)))
    p = ml.pack_params(af, 0.0)
    p[_index("g")] = 0.0
    p[_index("bodyH")] = 0.0
    pv = ml.P(p)
    q = np.zeros(ml.NQ)
    q[3:7] = pv.rest
    foot, _, _, _ = ml.point_kin(q, np.zeros(ml.NQ), ml.point_segments(pv, "foot"))
    q[0:2] -= foot
    q[0] += 1e-9  # the foot a hair into the wall (n = -X): caught on the first step
    return p, pv, q


def _pull_off(kn_scale: float) -> dict:
    """Pull the held chain off the wall with a slowly rising force (2 N/s): the largest pull the
    foot held, the energy balance's worst excess, and whether the magnet let go."""
    p, pv, q = _normal_pull_chain(kn_scale)
    plant = CPlant(p, q, np.zeros(ml.NQ))
    dt, pull0 = 1e-5, 0.8
    e0 = None
    work, worst, held_pull, released = 0.0, -math.inf, 0.0, False
    asked = []  # (recorded demand, applied pull, capacity) on saturated steps
    held = []  # (recorded demand, applied pull) on held steps neither saturated nor sliding
    for k in range(40000):
        pull = pull0 + 2.0 * k * dt
        plant.u.dragForce_N = [-pull, 0.0]  # along n = -X, away from the wall
        ev = plant.step(dt)
        if e0 is None:
            e0 = float(plant.lib.ffsimEnergy(plant.p, plant.x))
        work += plant.x.extPower_W * dt
        if ev == 2:
            released = True
            break
        held_pull = max(held_pull, -plant.x.footFn_N)
        if plant.x.footSat:
            cap = ml.magnet_capacity_N(pv, plant.x.footH_m, plant.x.footFt_N)
            asked.append((plant.x.demand_N, -plant.x.footFn_N, cap))
        elif not plant.x.footSlip:
            held.append((plant.x.demand_N, max(0.0, -plant.x.footFn_N)))
        worst = max(worst, float(plant.lib.ffsimEnergy(plant.p, plant.x)) - e0 - work)
    return {"held_pull_N": held_pull, "energy_excess_J": worst, "released": released, "adhesion": pv.adhesion,
            "asked": np.array(asked), "held": np.array(held)}


@pytest.mark.parametrize("kn_scale", [0.5, 1.0, 2.0])
def test_that_the_pull_off_is_the_magnets_capacity_whatever_the_contact_stiffness(kn_scale):
    # The falloff acts on a real gap, not on the penalty spring's stretch while touching (which
    # gave 0.89 / 0.94 / 0.97 N at Kn x0.5 / x1 / x2 for a 1 N magnet).
    r = _pull_off(kn_scale)
    assert r["released"]
    assert r["held_pull_N"] == pytest.approx(r["adhesion"], rel=2e-3)


def test_that_a_saturated_steps_demand_is_what_the_pull_asks_not_the_capacity_it_gets():
    # Pulled slowly off the wall, the saturated steps apply the capacity, yet record the larger pull
    # the stuck foot would have needed (the first pass's); the held steps before them record what
    # they applied.
    r = _pull_off(1.0)
    demand, applied, cap = r["asked"].T
    assert len(demand) > 0
    np.testing.assert_allclose(applied, cap, rtol=1e-6)
    assert np.all(demand > cap)
    held_demand, held_pull = r["held"].T
    assert len(held_demand) > 1000
    np.testing.assert_array_equal(held_demand, held_pull)


def test_that_the_trials_peak_demand_is_the_largest_pull_asked_not_the_capacity():
    from sim_harness.trial.run import TrialConfig, run_trial

    res = run_trial(TrialConfig(strategy="flip", v0_mps=2.0, duration_s=1.6), record=True)
    _, demand = res.log.signal("sim.magnetDemand")
    _, fn = res.log.signal("sim.normalForce")
    _, held = res.log.signal("sim.held")
    on = held > 0.5
    # Unsaturated records: the demand is the applied pull; the peak covers every step, the records too.
    assert np.sum(demand[on] == np.maximum(0.0, -fn[on])) > 0.9 * on.sum()
    assert res.metrics["peak_magnet_demand_N"] >= float(np.max(demand))


def test_that_the_energy_carries_no_phantom_spring_while_the_magnet_is_saturated():
    # Before the fix 0.5 Kn h^2 at the ~1 mm release gap counted +10 mJ the work never put in.
    r = _pull_off(1.0)
    assert r["energy_excess_J"] < 2e-4


def test_that_the_held_normal_potential_is_the_spring_then_the_magnets_attraction():
    _, pv, _ = _normal_pull_chain(1.0)
    h_t = ml.touch_stretch_m(pv)
    hs = np.linspace(-h_t, h_t + 2e-3, 4001)
    u = np.array([ml.held_normal_energy_J(pv, h) for h in hs])
    force = np.gradient(u, hs)  # the pull the potential stands for
    law = np.where(hs <= h_t, pv.kn * hs, [ml.magnet_attraction_N(pv, h) for h in hs])
    np.testing.assert_allclose(force[1:-1], law[1:-1], atol=5e-3)


def _catch(mu: float, alpha_deg: float = -30.0, v_mps: float = 1.0, af=None):
    af = paper_airframe() if af is None else af
    p = ml.pack_params(replace(af, contact=replace(af.contact, foot_mu=mu)), math.radians(alpha_deg))
    pv = ml.P(p)
    q, qd = ml.initial_state(pv, math.radians(-30.0), v_mps, 0.0)
    qd2 = ml.catch_impulse(pv, q, qd)
    _, vel, J, _ = ml.point_kin(q, qd2, ml.point_segments(pv, "foot"))
    A = ml.mass_matrix(pv, q)
    A[3:7, 3:7] += ml.CATCH_S * np.diag(pv.b)
    A[ml.E, ml.E] += ml.CATCH_S * pv.bThigh + ml.CATCH_S**2 * pv.kThigh
    impulse = np.linalg.lstsq(J.T, A @ (qd2 - qd), rcond=None)[0]
    return pv, float(vel @ pv.n), float(vel @ pv.t), float(impulse @ pv.n), float(impulse @ pv.t)


def test_that_the_catch_is_limited_by_coulomb_friction_and_the_foot_skids():
    # On the -30 deg wall stopping the foot along it needs mu >= 1.67: with no limit the foot stops.
    _, vn, vt, pn, pt = _catch(math.inf)
    assert abs(vn) < 1e-9 and abs(vt) < 1e-9 and abs(pt) / pn > 1.0
    # At mu 0.5 the shear impulse is exactly mu times the normal one, the normal motion still stops
    # and the foot keeps skidding along the wall.
    _, vn, vt, pn, pt = _catch(0.5)
    assert abs(vn) < 1e-9 and abs(vt) > 0.05
    assert pn > 0.0 and abs(pt) == pytest.approx(0.5 * pn, rel=1e-9)


def test_that_the_42_gram_vehicles_catch_needs_the_friction_issue_21_names():
    # Stopping the foot along the wall at the 30 deg approach needs |P_t| / P_n of 0.556 on the
    # vertical wall and 1.669 on the -30 deg one (docs/model.md, "Friction").
    from sim_harness.plants.airframe import crazyflie42_airframe

    for alpha, need in ((0.0, 0.556), (-30.0, 1.669)):
        _, _, _, pn, pt = _catch(math.inf, alpha, af=crazyflie42_airframe())
        assert abs(pt) / pn == pytest.approx(need, abs=2e-3)


@pytest.mark.parametrize("held", [False, True])
def test_that_the_twins_agree_on_every_flag_of_a_step(held):
    # Random states, some with a body corner in the wall on the flipped-up side: the over-rotation
    # flag (the numpy twin raised it with the foot free), saturation, slip and the event agree.
    af = paper_airframe()
    p = ml.pack_params(replace(af, contact=replace(af.contact, foot_mu=0.4)), 0.0)
    pv = ml.P(p)
    rng = np.random.default_rng(21)
    seen = {"upper": 0, "sat": 0}
    for _ in range(300):
        q, qd = random_state(rng, pv)
        q[0] = rng.uniform(-0.15, 0.05)
        foot, _, _, _ = ml.point_kin(q, qd, ml.point_segments(pv, "foot"))
        h = float(foot @ pv.n)
        plant = CPlant(p, q, qd)
        cs = ml.ContactState(held=held, anchor_s_m=float(foot @ pv.t) + rng.uniform(-1e-4, 1e-4), armed=not held)
        if held:
            plant.x.held, plant.x.armed, plant.x.anchorS_m = 1, 0, cs.anchor_s_m
        plant.x.footH_m = h
        u = ml.ExtInput(np.zeros(4), np.zeros(2))
        ev_c = plant.step(1e-5)
        _, _, info, ev = ml.step(pv, q, qd, u, cs, 1e-5)
        assert ev_c == {"": 0, "caught": 1, "released": 2}[ev]
        assert plant.x.upperTouch == int(info["upper_touch"])
        assert plant.x.footSat == int(cs.saturated) and plant.x.footSlip == int(cs.slipping)
        assert plant.x.demand_N == pytest.approx(info["demand"], rel=1e-6, abs=1e-9)
        seen["upper"] += int(info["upper_touch"])
        seen["sat"] += int(cs.saturated)
    if held:
        assert seen["upper"] > 0 and seen["sat"] > 0


def test_that_the_recorded_demand_does_not_alternate_as_the_magnet_saturates():
    # The saturation test once took the damper's start-of-step share too and saturated steps the
    # implicit pull kept below the capacity: the 1 kHz demand jumped by 0.33 N from one sample
    # to the next before the 2 m/s flip-only release. What is left (up to 0.15 N, docs/model.md)
    # is in samples whose demand is the pull they applied: the contact's dynamics, not the record.
    from sim_harness.trial.run import TrialConfig, run_trial

    res = run_trial(TrialConfig(strategy="flip", v0_mps=2.0, duration_s=1.6), record=True)
    t, demand = res.log.signal("sim.magnetDemand")
    _, fn = res.log.signal("sim.normalForce")
    before = (t > res.metrics["detach_t_s"] - 0.06) & (t < res.metrics["detach_t_s"])
    assert before.sum() > 50
    assert float(np.max(np.abs(np.diff(demand[before])))) < 0.16
    np.testing.assert_array_equal(demand[before], np.maximum(0.0, -fn[before]))
