"""The held foot's Coulomb friction: a stick spring with a slipping anchor (multilink.py, docs/model.md)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from core_support import require_core

require_core()

from sim_harness.plants import multilink as ml  # noqa: E402
from sim_harness.plants.airframe import crazyflie42_airframe, paper_airframe  # noqa: E402
from _mlhelp import CPlant  # noqa: E402

MU = 0.5


def _index(name: str) -> int:
    return ml.PARAM_NAMES.index(name)


def _block(mu: float = MU) -> tuple[np.ndarray, ml.P, np.ndarray, np.ndarray]:
    """The chain as a block on the vertical wall: straight along it, hanging from the held foot,
    no gravity and a line-thin body (no corner contact), so a force along the wall at the CoM is pure
    tension through the foot: the foot carries all of it as shear, and no pull."""
    af = paper_airframe()
    p = ml.pack_params(replace(af, contact=replace(af.contact, foot_mu=mu)), 0.0)
    p[_index("g")] = 0.0
    p[_index("bodyH")] = 0.0
    pv = ml.P(p)
    q = np.zeros(ml.NQ)
    q[2] = math.pi / 2  # body x up the wall: the foot, at the leg's end, is above the CoM
    q[3:7] = pv.rest
    foot, _, _, _ = ml.point_kin(q, np.zeros(ml.NQ), ml.point_segments(pv, "foot"))
    q[0:2] -= foot
    q[0] -= 1e-12  # a hair off the wall plane, foot and body
    return p, pv, q, np.zeros(ml.NQ)


def _held_numpy(pv: ml.P, q: np.ndarray) -> ml.ContactState:
    foot, _, _, _ = ml.point_kin(q, np.zeros(ml.NQ), ml.point_segments(pv, "foot"))
    return ml.ContactState(held=True, anchor_s_m=float(foot @ pv.t), armed=False)


def _held_c(p: np.ndarray, pv: ml.P, q: np.ndarray, qd: np.ndarray) -> CPlant:
    plant = CPlant(p, q, qd)
    foot, _, _, _ = ml.point_kin(q, np.zeros(ml.NQ), ml.point_segments(pv, "foot"))
    plant.x.held, plant.x.armed, plant.x.anchorS_m = 1, 0, float(foot @ pv.t)
    return plant


def _mass(pv: ml.P) -> float:
    return float(np.sum(pv.m))


def test_that_a_held_foot_under_a_shear_below_mu_n_sticks():
    p, pv, q, qd = _block()
    limit = ml.friction_limit_N(pv, 0.0, 0.0)
    assert limit == pytest.approx(MU * pv.adhesion)
    force = 0.8 * limit
    cs = _held_numpy(pv, q)
    u = ml.ExtInput(np.zeros(4), np.zeros(2))
    for k in range(2000):  # 0.4 s at the loop's coarse step
        # Loaded over 50 ms: a sudden load would overshoot on the underdamped stick spring (zeta 0.37).
        u.drag_force_N = -force * min(1.0, k / 250) * pv.t
        q, qd, info, _ = ml.step(pv, q, qd, u, cs, 2e-4)
        assert not info["slipping"]
    assert cs.slide_m == 0.0
    # At rest, the stick spring stretched by force / Ks.
    assert info["s"] - cs.anchor_s_m == pytest.approx(-force / pv.holdKs, rel=1e-3)
    assert abs(info["sd"]) < 1e-6


def test_that_a_held_foot_under_a_shear_above_mu_n_slides_at_the_coulomb_rate_never_beyond_mu_n():
    p, pv, q, qd = _block()
    limit = ml.friction_limit_N(pv, 0.0, 0.0)
    force = 1.6 * limit
    cs = _held_numpy(pv, q)
    u = ml.ExtInput(np.zeros(4), -force * pv.t)
    dt, sd, slips = 2e-4, [], 0
    for _ in range(1000):
        q, qd, info, _ = ml.step(pv, q, qd, u, cs, dt)
        # The shear the step applied never exceeds foot_mu N at the normal load it applied.
        assert abs(info["ft"]) <= ml.friction_limit_N(pv, info["h"], info["fn"]) * (1 + 1e-9) + 1e-12
        slips += info["slipping"]
        _, vel, _, _ = ml.point_kin(q, qd, ml.point_segments(pv, "foot"))
        sd.append(float(vel @ pv.t))
    assert slips > 990
    # Coulomb: the whole chain accelerates down the wall at (F - mu N) / m.
    accel = (sd[-1] - sd[99]) / (dt * (len(sd) - 100))
    assert accel == pytest.approx(-(force - limit) / _mass(pv), rel=1e-3)
    # The anchor slid as far as the foot moved, less the spring's stretch.
    assert cs.slide_m == pytest.approx(abs(sum(sd) * dt), rel=2e-3)


def test_that_the_c_plant_slides_as_the_numpy_reference_does():
    p, pv, q, qd = _block()
    plant = _held_c(p, pv, q, qd)
    cs = _held_numpy(pv, q)
    force = 1.6 * ml.friction_limit_N(pv, 0.0, 0.0)
    u = ml.ExtInput(np.zeros(4), np.zeros(2))
    for k in range(600):
        # Stick, then slide, then stick again as the force drops.
        f = force if k < 400 else 0.3 * force
        u.drag_force_N = -f * pv.t
        plant.u.dragForce_N = u.drag_force_N.tolist()
        plant.step(2e-4)
        q, qd, info, _ = ml.step(pv, q, qd, u, cs, 2e-4)
        assert plant.x.footSlip == int(info["slipping"])
    np.testing.assert_allclose(plant.q, q, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(plant.qd, qd, rtol=1e-7, atol=1e-9)
    assert plant.x.slide_m == pytest.approx(cs.slide_m, rel=1e-9)
    assert cs.slide_m > 0.0


def test_that_energy_never_rises_over_a_slip():
    # A force swinging both ways past the friction limit: stick, slide, reverse, slide back. Over
    # every step the mechanical energy (springs and the stick spring included) may rise by no more
    # than the work the force put in: the slipping anchor only ever takes energy out.
    from sim_harness.core._ffcore import lib

    p, pv, q, qd = _block()
    plant = _held_c(p, pv, q, qd)
    amp = 2.0 * ml.friction_limit_N(pv, 0.0, 0.0)
    dt = 2e-4
    e = lib.ffsimEnergy(plant.p, plant.x)
    slipped = dissipated = 0.0
    for k in range(5000):
        f = amp * math.sin(2 * math.pi * 5.0 * k * dt) * pv.t
        plant.u.dragForce_N = f.tolist()
        plant.step(dt)
        work = plant.x.extPower_W * dt
        e_new = lib.ffsimEnergy(plant.p, plant.x)
        assert e_new - e <= work + 1e-12, k
        if plant.x.footSlip:
            slipped += 1
            dissipated += work - (e_new - e)
        e = e_new
    assert slipped > 1000 and dissipated > 0.0


def _hang_start(pv: ml.P, theta_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """The chain at rest, straight, its leg line at theta from the wall's up, the foot on the wall."""
    th = math.radians(theta_deg)
    d = math.cos(th) * pv.t + math.sin(th) * pv.n  # foot -> CoM
    return ml.initial_state(pv, math.atan2(-d[1], -d[0]), 0.0, 0.0)


def _settled_hang(alpha_deg: float) -> tuple[CPlant, ml.P]:
    """The 42 g vehicle hanging from its held foot with friction unlimited, settled (2 s, no thrust),
    from rest near its hang: on the vertical wall its body rests on the wall (theta ~176 deg), under
    the -30 deg overhang it hangs plumb (theta = 180 deg + alpha) and barely damped, so it starts there."""
    p = ml.pack_params(crazyflie42_airframe(), math.radians(alpha_deg))
    pv = ml.P(p)
    q, qd = _hang_start(pv, 176.0 if alpha_deg == 0.0 else 180.0 + alpha_deg)
    plant = _held_c(p, pv, q, qd)
    for _ in range(10000):
        plant.step(2e-4)
    assert plant.x.held == 1 and np.abs(plant.qd).max() < 1e-3
    return plant, pv


@pytest.mark.parametrize("alpha_deg", [0.0, -30.0])
def test_that_the_hang_slides_below_the_friction_it_needs_and_holds_above(alpha_deg):
    plant, pv = _settled_hang(alpha_deg)
    # The friction the hang needs, from the plant's own equilibrium: the foot's shear over its normal
    # compression, the magnet's attraction at the gap less the chain's pull.
    attraction = ml.magnet_attraction_N(pv, plant.x.footH_m)
    needed = abs(plant.x.footFt_N) / (attraction - plant.x.demand_N)
    assert 0.3 < needed < 0.6, needed
    state = (plant.q, plant.qd, plant.x.anchorS_m)
    slides = {}
    for mu in (0.3, 0.6):
        plant.p[_index("footMu")] = mu
        plant.x.q, plant.x.qd, plant.x.anchorS_m, plant.x.slide_m = state[0].tolist(), state[1].tolist(), state[2], 0.0
        half = 0.0
        for k in range(5000):  # 1 s
            plant.step(2e-4)
            if k == 2499:
                half = plant.x.slide_m
        assert plant.x.held == 1
        slides[mu] = (half, plant.x.slide_m)
    # Below the need it slides, and is still sliding at the end; above it, the anchor never moves.
    assert slides[0.3][0] > 1e-3 and slides[0.3][1] > slides[0.3][0]
    assert slides[0.6] == (0.0, 0.0)


def test_that_the_c_step_matches_the_numpy_step_through_a_catch_that_slides():
    af = paper_airframe()
    p = ml.pack_params(replace(af, contact=replace(af.contact, foot_mu=0.1)), math.radians(-30.0))
    pv = ml.P(p)
    q, qd = ml.initial_state(pv, math.radians(-30), 2.0, 2e-4)
    plant = CPlant(p, q, qd)
    cs = ml.ContactState()
    u = ml.ExtInput(np.zeros(4), np.zeros(2))
    slips = 0
    for k in range(1200):  # the catch at 1 us steps, then 10 ms of the swing at 10 us
        dt = 1e-6 if k < 200 else 1e-5
        plant.step(dt)
        q, qd, info, _ = ml.step(pv, q, qd, u, cs, dt)
        assert plant.x.footSlip == int(info.get("slipping", False))
        slips += plant.x.footSlip
    assert slips > 0 and cs.held
    assert cs.slide_m > 0.0  # the catch itself skids at mu 0.1 (multilink.catch_impulse), in both twins
    np.testing.assert_allclose(plant.q, q, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(plant.qd, qd, rtol=1e-7, atol=1e-9)
    assert plant.x.slide_m == pytest.approx(cs.slide_m, rel=1e-6, abs=1e-12)
