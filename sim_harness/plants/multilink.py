"""The paper's multilink planar model (Sec. III.C): body + elastic thigh + cable-tie foreleg + magnet foot.

Frames. World X horizontal (the flight direction, towards the wall), Z up; angles counter-clockwise
from +X, so the body angle is the firmware's pitch (nose up positive). The wall passes through the
origin with inclination alpha: its "up" direction t = (sin a, cos a) and its outward normal
n = (-cos a, sin a) (alpha < 0 overhangs: -30 deg is the paper's inclined wall, +-90 a floor/ceiling).
The paper's theta is the angle from t to the leg line (foot -> body CoM), towards n.

Coordinates q = [X, Z, phi, a1, a2, a3, a4, e]: body CoM, body angle, the four relative joint angles,
and the elastic thigh's extension e [m] (positive longer; appended last so the others keep their
index). The thigh's axial give is a slide at j1, along thigh A's axis u(psi_1): everything distal to
j1 (links 2..5) translates by e u(psi_1), so thigh A's segment is l1 + e long in every chain point;
the slide is massless (its mass is the links'). A chain point's Jacobian column of e is u(psi_1),
the rotation columns of phi and a1 gain e u_perp(psi_1) and its bias acceleration gains
2 de/dt omega_1 u_perp - e omega_1^2 u (docs/model.md, "Thigh").
Dynamics: M(q) qdd + c(q, qd) = Q(q, qd, u) with M = sum_j m_j Jv_j^T Jv_j + I_j Jw_j^T Jw_j and
c = sum_j m_j Jv_j^T (dJv_j/dt qd) (the planar chain's centripetal/Coriolis terms); a direct
Lagrangian form, identical to Newton-Euler's Eq. 9-10.

Forces: gravity on every link; Eq. 11 joint impedances tau_i = -(k_i (a_i - a_i0) + b_i da_i/dt);
the thigh's axial spring-damper, Eq. 2's -(k_k e + b_k de/dt) (airframe.Airframe.thigh_k_N_per_m);
rotor thrust along body z at the rotors (or the paper's pure torque tau = -0.5 L_b F_t, nose down);
foot-wall contact; body-corner-wall contact (Kn, Dn, Coulomb friction).

Foot contact and adhesion (the law is ours, see docs/model.md, "Adhesion"):
- "held" (default): from the first touch (foot reaches the wall plane) the magnet holds the foot:
  f_n = -(Kn h + Dh dh/dt) acts both ways (h = foot height over the wall, Dh = hold_dn, near critical)
  up to the magnet's capacity at the real gap g = max(0, h - adhesion / Kn) (the contact spring's
  stretch up to adhesion / Kn is the penalty law's compliance while touching, not a separation),
  adhesion / (1 + g / magnet_falloff)^2, beyond which the pull is that capacity (a step whose
  capacity pull would drive the foot into the wall is redone holding it); the foot is released
  once the real gap exceeds capture_m (1 mm), so
  a millisecond's touchdown spike pulls it a fraction of a millimetre and lets it land back,
  while a sustained overload opens the gap and lets go;
  and a stick spring-damper -(Ks (s - s0) + Ds ds/dt) holds it along the wall at its anchor s0 (first
  the touchdown point), limited by Coulomb friction (docs/model.md, "Friction"): the magnet presses the
  foot on the wall with its attraction at the gap, adhesion / (1 + h / magnet_falloff)^2, the
  chain's pull unloads it and its push loads it, so N = max(0, attraction + f_n); when the step's
  stick force exceeds foot_mu N the step is redone with the shear at foot_mu N (its sign the stick
  force's, no implicit shear term), and where the spring alone then asks more, its anchor slips
  towards the foot to where the spring holds exactly foot_mu N (an elastoplastic "spring with a
  slipping anchor"); the catch's impulse is limited the same way (catch_impulse: the foot skids
  on when stopping it along the wall needs more than foot_mu); foot_mu = inf (the default) is the paper's
  hypothesis d, friction strong enough, and never slips. The magnet demand is the pull max(0, -f_n);
  the demand is the pull the implicit step actually applied (not the start-of-step value, which on a
  rotating chain carries a spurious ~dt w^2 r term); once released the foot flies free, and is caught again when it next
  reaches the wall plane (after having left it).
- "printed": Eq. 12-13 exactly (f_n = -(Kn h + Dn dh/dt), f_s = -Ds ds/dt for h <= 0) plus the magnet's
  pull, at most adhesion_N, within capture_m of the wall. Nearly elastic: the foot bounces off.

Integration (`step`): semi-implicit Euler with every damper implicit (MuJoCo's implicitfast idea),
the joint springs explicit and the contact springs linearly implicit: (M + h D + h^2 K) dqd =
h f(q, qd), qd += dqd, q += h qd. D collects the joint dampers, the thigh's damper and the contact
dampers, K the thigh's axial spring and the contact springs (Kn, and the held foot's stick spring),
the contact terms projected through the contact Jacobians. The thigh spring is implicit, unlike the
joint springs: it has no large damper beside it (Table IV's first group has b_k = 0), and a stiff
thigh (the rigid limit, k_k = 1e6 N/m on the 2.5 g distal chain) would be unstable explicit at
the 0.2 ms step (stable only for k_k < 4 m / dt^2, about 2.5e5 N/m). It is
stable at the paper's stiff constants at any step; its accuracy is set by the step used at impacts
(loop.py refines it near contact) and is checked against Radau.

This module is the numpy reference; csrc/multilink.c implements the same equations for speed, and
tests check the two against each other and against scipy's Radau.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sim_harness.plants.airframe import G_MPS2, Airframe

NQ = 8
E = 7  # index of the thigh's extension e [m] in q
NLINK = 5  # body + 4 leg links

# Param vector layout (shared with csrc/ffsim.h, ffsimParams_t; a test checks the two).
PARAM_NAMES: tuple[str, ...] = (
    "m0", "m1", "m2", "m3", "m4",
    "i0", "i1", "i2", "i3", "i4",
    "l1", "l2", "l3", "l4",
    "k1", "k2", "k3", "k4",
    "b1", "b2", "b3", "b4",
    "r1", "r2", "r3", "r4",
    "mountX", "mountZ", "bodyL", "bodyH",
    "kn", "dn", "ds", "holdDn", "holdKs", "adhesion", "capture", "bodyMu",
    "lawHeld", "alphaRad", "g",
    "rotorX", "paperTorque", "legLength", "bodyDn", "magFalloff", "magPeel", "footMu",
    "kThigh", "bThigh", "bodyContact",
)


@dataclass(frozen=True)
class Wall:
    """The wall line through the origin, by its inclination [rad]."""

    alpha_rad: float

    @property
    def n(self) -> np.ndarray:
        return np.array([-math.cos(self.alpha_rad), math.sin(self.alpha_rad)])

    @property
    def t(self) -> np.ndarray:
        return np.array([math.sin(self.alpha_rad), math.cos(self.alpha_rad)])


def pack_params(af: Airframe, alpha_rad: float, paper_torque: bool = False, body_contact: bool = True) -> np.ndarray:
    """The flat float64 parameter vector that both the numpy and the C model read (body_contact
    False: the body's corners pass through the wall, as in the paper's model, which has the foot's
    contact only)."""
    af.validate()
    c = af.contact
    links = (af.body, *af.legs)
    vals = {
        **{f"m{i}": links[i].mass_kg for i in range(5)},
        **{f"i{i}": links[i].i_kgm2 for i in range(5)},
        **{f"l{i}": af.legs[i - 1].length_m for i in range(1, 5)},
        **{f"k{i}": af.joints[i - 1].k_Nm_per_rad for i in range(1, 5)},
        **{f"b{i}": af.joints[i - 1].b_Nms_per_rad for i in range(1, 5)},
        **{f"r{i}": af.joints[i - 1].rest_rad for i in range(1, 5)},
        "mountX": af.mount_x_m, "mountZ": af.mount_z_m, "bodyL": af.body.length_m, "bodyH": af.body_height_m,
        "kn": c.kn_N_per_m, "dn": c.dn_Ns_per_m, "ds": c.ds_Ns_per_m, "holdDn": c.hold_dn_Ns_per_m,
        "holdKs": c.hold_ks_N_per_m, "adhesion": c.adhesion_N, "capture": c.capture_m, "bodyMu": c.body_mu,
        "lawHeld": 1.0 if c.law == "held" else 0.0, "alphaRad": alpha_rad, "g": G_MPS2,
        "rotorX": af.rotors.arm_m * math.cos(math.pi / 4), "paperTorque": 1.0 if paper_torque else 0.0,
        "legLength": af.leg_length_m, "bodyDn": c.body_dn_Ns_per_m, "magFalloff": c.magnet_falloff_m,
        "magPeel": c.peel, "footMu": c.foot_mu,
        "kThigh": af.thigh_k_N_per_m, "bThigh": af.thigh_b_Ns_per_m,
        "bodyContact": 1.0 if body_contact else 0.0,
    }
    return np.array([vals[k] for k in PARAM_NAMES], dtype=np.float64)


class P:
    """Named view of a packed parameter vector (reference code readability)."""

    def __init__(self, p: np.ndarray) -> None:
        for i, name in enumerate(PARAM_NAMES):
            setattr(self, name, float(p[i]))
        self.m = np.array([self.m0, self.m1, self.m2, self.m3, self.m4])
        self.inertia = np.array([self.i0, self.i1, self.i2, self.i3, self.i4])
        self.l = np.array([self.l1, self.l2, self.l3, self.l4])
        self.k = np.array([self.k1, self.k2, self.k3, self.k4])
        self.b = np.array([self.b1, self.b2, self.b3, self.b4])
        self.rest = np.array([self.r1, self.r2, self.r3, self.r4])
        self.n = np.array([-math.cos(self.alphaRad), math.sin(self.alphaRad)])
        self.t = np.array([math.sin(self.alphaRad), math.cos(self.alphaRad)])


# --- kinematics -------------------------------------------------------------------------------------
# A point on the chain is P_body + sum_s l_s u(psi_{k_s} + off_s): segments (k, l, off) where k is the
# link whose angle psi_k the segment follows (0 = body, 1..4 = leg links).


def _body_seg(bx: float, bz: float) -> tuple[int, float, float]:
    return (0, math.hypot(bx, bz), math.atan2(bz, bx))


def point_segments(p: P, which: str, j: int = 0) -> list[tuple[int, float, float]]:
    """Segments of: "com" of link j (0 body), "foot" tip, "joint" j (1..4), "body" point by index."""
    mount = [_body_seg(p.mountX, p.mountZ)]
    if which == "com":
        if j == 0:
            return []
        return mount + [(k, p.l[k - 1], 0.0) for k in range(1, j)] + [(j, 0.5 * p.l[j - 1], 0.0)]
    if which == "foot":
        return mount + [(k, p.l[k - 1], 0.0) for k in range(1, 5)]
    raise ValueError(which)


def body_points(p: P) -> list[tuple[float, float]]:
    """Body-frame points that can touch the wall: the box corners, nose first."""
    hx, hz = 0.5 * p.bodyL, 0.5 * p.bodyH
    return [(hx, -hz), (hx, hz), (-hx, hz), (-hx, -hz)]


def link_angles(q: np.ndarray) -> np.ndarray:
    return q[2] + np.concatenate(([0.0], np.cumsum(q[3:7])))


def link_rates(qd: np.ndarray) -> np.ndarray:
    return qd[2] + np.concatenate(([0.0], np.cumsum(qd[3:7])))


def _ang_jac(k: int) -> np.ndarray:
    jw = np.zeros(NQ)
    jw[2 : 3 + k] = 1.0
    return jw


def point_kin(q: np.ndarray, qd: np.ndarray, segs) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Position, velocity, Jacobian (2 x NQ) and bias acceleration dJ/dt qd of a chain point.

    Thigh A's segment (k = 1, in every point distal to the body) is l1 + e long: the slide at j1."""
    psi = link_angles(q)
    w = link_rates(qd)
    pos = np.array([q[0], q[1]])
    jac = np.zeros((2, NQ))
    jac[0, 0] = jac[1, 1] = 1.0
    acc_bias = np.zeros(2)
    for k, length, off in segs:
        a = psi[k] + off
        c, s = math.cos(a), math.sin(a)
        if k == 1:
            length = length + q[E]
            jac[:, E] += (c, s)
            acc_bias += 2.0 * qd[E] * w[1] * np.array([-s, c])
        pos += length * np.array([c, s])
        jac[:, 2 : 3 + k] += length * np.array([[-s], [c]])
        acc_bias -= length * w[k] ** 2 * np.array([c, s])
    return pos, jac @ qd, jac, acc_bias


def mass_matrix(p: P, q: np.ndarray) -> np.ndarray:
    M = np.zeros((NQ, NQ))
    zero = np.zeros(NQ)
    for j in range(NLINK):
        _, _, J, _ = point_kin(q, zero, point_segments(p, "com", j))
        jw = _ang_jac(j)
        M += p.m[j] * J.T @ J + p.inertia[j] * np.outer(jw, jw)
    return M


def bias_forces(p: P, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """c(q, qd): the centripetal/Coriolis generalized force (move to the left-hand side)."""
    c = np.zeros(NQ)
    for j in range(NLINK):
        _, _, J, ab = point_kin(q, qd, point_segments(p, "com", j))
        c += p.m[j] * J.T @ ab
    return c


def gravity_forces(p: P, q: np.ndarray) -> np.ndarray:
    """Generalized gravity force (right-hand side)."""
    g = np.zeros(NQ)
    zero = np.zeros(NQ)
    for j in range(NLINK):
        _, _, J, _ = point_kin(q, zero, point_segments(p, "com", j))
        g += J.T @ np.array([0.0, -p.m[j] * p.g])
    return g


@dataclass
class ContactState:
    """Discrete state of the foot: held or not, where it was caught, whether it may be caught again."""

    held: bool = False
    anchor_s_m: float = 0.0
    armed: bool = True  # may be caught: false after a pull-off until the foot has left the wall plane
    # The pull the swing asked of the magnet in the last step: the first pass's, the foot stuck and
    # held (above the capacity when the step saturated; info["fn"] is what the step applied).
    demand_N: float = 0.0
    saturated: bool = False  # this step holds the magnet's pull at its capacity
    slipping: bool = False  # this step slides the held foot: its shear is slip_ft_N, the anchor follows
    slip_ft_N: float = 0.0  # the sliding shear on the foot along t, +-foot_mu N [N]
    slide_m: float = 0.0  # total distance the anchor has slid along the wall [m]


@dataclass
class ExtInput:
    """External inputs held over a step: rotor thrusts [N] M1..M4 and the approach's air drag."""

    thrust_N: np.ndarray  # (4,)
    drag_force_N: np.ndarray  # (2,) world force at the body CoM


def forces(p: P, q: np.ndarray, qd: np.ndarray, u: ExtInput, cs: ContactState, dt: float = 0.0):
    """Right-hand side f = Q - c, the implicit matrix D, and contact outputs.

    D holds the dampers plus dt times the contact springs, so M + dt D is the step's linearly
    implicit matrix (dt = 0: the damping matrix alone).

    Returns (f, D, info) with info: foot h, s, f_n (on the foot, + pushes away), demand, body contact
    normal force and whether a body corner touched on the flipped-up side.
    """
    f = gravity_forces(p, q) - bias_forces(p, q, qd)
    D = np.zeros((NQ, NQ))
    # Eq. 11 joint impedances.
    for i in range(4):
        f[3 + i] -= p.k[i] * (q[3 + i] - p.rest[i]) + p.b[i] * qd[3 + i]
        D[3 + i, 3 + i] += p.b[i]
    # The thigh's axial spring-damper (Eq. 2), both implicit (module docstring).
    f[E] -= p.kThigh * q[E] + p.bThigh * qd[E]
    D[E, E] += p.bThigh + dt * p.kThigh
    # Rotor thrust (body z) at front (M1, M4) and rear (M2, M3) rotors.
    phi = q[2]
    zb = np.array([-math.sin(phi), math.cos(phi)])
    if p.paperTorque > 0.5:
        f[2] += -0.5 * p.legLength * (u.thrust_N[1] + u.thrust_N[2])
        front = u.thrust_N[0] + u.thrust_N[3]
        _, _, J, _ = point_kin(q, qd, [_body_seg(p.rotorX, 0.0)])
        f += J.T @ (front * zb)
    else:
        for x_b, thrust in ((p.rotorX, u.thrust_N[0] + u.thrust_N[3]), (-p.rotorX, u.thrust_N[1] + u.thrust_N[2])):
            _, _, J, _ = point_kin(q, qd, [_body_seg(x_b, 0.0)])
            f += J.T @ (thrust * zb)
    f[0:2] += u.drag_force_N
    # Foot.
    pos, vel, J, _ = point_kin(q, qd, point_segments(p, "foot"))
    h, hd = float(pos @ p.n), float(vel @ p.n)
    s, sd = float(pos @ p.t), float(vel @ p.t)
    fn = ft = 0.0
    dn_imp = ds_imp = 0.0
    if p.lawHeld > 0.5:
        if cs.held:
            fn = -(p.kn * h + p.holdDn * hd)
            if cs.slipping:
                ft = cs.slip_ft_N  # Coulomb: the friction limit, explicit (no stick spring or damper)
            else:
                ft = -(p.holdKs * (s - cs.anchor_s_m) + p.ds * sd)
                ds_imp = p.ds + dt * p.holdKs
            cap = magnet_capacity_N(p, h, ft)
            # Saturated from the start when the spring's stretch alone asks more than the capacity;
            # the damper's share at the step's start is left to the implicit step (the test on the
            # whole start force saturated steps the implicit pull kept below the capacity, and the
            # recorded demand alternated 0.60 <-> 0.88 N at 1 kHz near saturation, issue 21).
            if p.kn * h > cap or cs.saturated:
                fn = -cap  # the magnet's pull at this gap is all it can give
            else:
                dn_imp = p.holdDn + dt * p.kn
    else:
        if h <= 0.0:
            fn = -(p.kn * h + p.dn * hd)
            ft = -p.ds * sd
            ds_imp = p.ds
            if fn < -p.adhesion:
                fn = -p.adhesion
            else:
                dn_imp = p.dn + dt * p.kn
        elif h < p.capture:
            fn = -p.adhesion
    demand = max(0.0, -fn)
    f += J.T @ (fn * p.n + ft * p.t)
    D += J.T @ (dn_imp * np.outer(p.n, p.n) + ds_imp * np.outer(p.t, p.t)) @ J
    # Body corners.
    body_fn = 0.0
    upper_touch = False
    for bx, bz in (body_points(p) if p.bodyContact > 0.5 else []):
        bpos, bvel, bJ, _ = point_kin(q, qd, [_body_seg(bx, bz)])
        bh = float(bpos @ p.n)
        if bh < 0.0:
            fnc = -(p.kn * bh + p.bodyDn * float(bvel @ p.n))
            if fnc > 0.0:
                vs = float(bvel @ p.t)
                ftc = -p.bodyMu * fnc * math.tanh(vs / 1e-3)
                f += bJ.T @ (fnc * p.n + ftc * p.t)
                D += (p.bodyDn + dt * p.kn) * np.outer(bJ.T @ p.n, bJ.T @ p.n)
                body_fn += fnc
                if cs.held and float((np.array([q[0], q[1]]) - pos) @ p.t) > 0.0:
                    upper_touch = True
    info = {"h": h, "hd": hd, "s": s, "sd": sd, "fn": fn, "ft": ft, "demand": demand, "body_fn": body_fn,
            "upper_touch": upper_touch, "dn_imp": dn_imp, "ds_imp": ds_imp}
    return f, D, info


def touch_stretch_m(p: P) -> float:
    """The held contact's stretch at which its spring holds the magnet's full attraction [m]:
    adhesion / Kn. Up to it the foot still touches the wall (the stretch is the penalty contact's
    numerical compliance, not a separation); only beyond it does a real gap open."""
    return p.adhesion / p.kn if p.kn > 0.0 else 0.0


def magnet_gap_m(p: P, h: float) -> float:
    """The real separation of the held foot from the wall at height h [m]: h less the touch
    stretch (touch_stretch_m), never below 0. The attraction falls, and the release test acts, on
    this gap only, so the pull-off force does not depend on the contact stiffness Kn."""
    return max(0.0, h - touch_stretch_m(p))


def magnet_attraction_N(p: P, h: float) -> float:
    """The magnet's attraction at foot height h [N]: adhesion while touching, falling as
    1 / (1 + gap / magFalloff)^2 with the real gap (magnet_gap_m; airframe.Contact.magnet_falloff_m)."""
    return p.adhesion / (1.0 + magnet_gap_m(p, h) / p.magFalloff) ** 2


def magnet_capacity_N(p: P, h: float, ft: float = 0.0) -> float:
    """The held magnet's pull-off capacity at foot height h under a shear ft on the foot [N]: its
    attraction less the peel of the shear, magPeel |ft| (the disc tips about its edge: the shear acts
    at the tie, the magnet's thickness above the wall, the pull at its centre, one radius from the edge)."""
    return max(0.0, magnet_attraction_N(p, h) - p.magPeel * abs(ft))


def held_normal_energy_J(p: P, h: float) -> float:
    """Potential of the held foot's normal law at height h [J]: the contact spring 0.5 Kn h^2 up to
    the touch stretch h_t, then the magnet's attraction over the real gap g, whose integral is
    adhesion magFalloff (1 - 1 / (1 + g / magFalloff)). The saturated pull is the attraction (less
    the peel, which only removes energy), never the spring's Kn h: counting 0.5 Kn h^2 there put a
    phantom ~10 mJ into the energy before every release."""
    h_t = touch_stretch_m(p)
    if h <= h_t:
        return 0.5 * p.kn * h * h
    g = h - h_t
    return 0.5 * p.kn * h_t * h_t + p.adhesion * p.magFalloff * (1.0 - 1.0 / (1.0 + g / p.magFalloff))


def friction_limit_N(p: P, h: float, fn_N: float) -> float:
    """The most shear the held foot's friction gives [N]: foot_mu N with the normal compression
    N = max(0, attraction(h) + fn) (fn the held law's normal force on the foot, outwards positive:
    the magnet presses the foot on the wall, the chain's pull, fn < 0, unloads it, and its push,
    fn > 0, loads it more). inf without a limit (foot_mu = inf)."""
    if math.isinf(p.footMu):
        return math.inf
    return p.footMu * max(0.0, magnet_attraction_N(p, h) + fn_N)


def contact_update(p: P, h: float, s: float, demand: float, cs: ContactState) -> str:
    """Discrete foot events before a step: "caught", "released" or ""."""
    if p.lawHeld > 0.5:
        if cs.held and magnet_gap_m(p, h) > p.capture:
            cs.held = False
            cs.armed = False
            return "released"
        if not cs.held:
            if h > 0.0:
                cs.armed = True
            elif cs.armed:
                cs.held = True
                cs.anchor_s_m = s
                return "caught"
        return ""
    on = h <= p.capture
    if on != cs.held:
        cs.held = on
        return "caught" if on else "released"
    return ""


#: Duration over which the joint dampers stiffen the leg during the held law's catch [s].
CATCH_S = 1e-3


def catch_impulse(p: P, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """qd after the held law's plastic catch: the foot tip stopped, along and across the wall.

    The impulse acts on A = M + CATCH_S * B_joints: over the catch the joint dampers make the leg
    rigid; on M alone it would spin the 2 g foot instead of stopping the vehicle. The thigh's slide
    enters as the implicit step over CATCH_S would have it, CATCH_S b_k + CATCH_S^2 k_k: a soft
    thigh (Table IV) lets the body run on into the spring, a very stiff one stops it with the foot.

    The tangential part is limited by Coulomb friction (foot_mu): when stopping the foot along the
    wall needs a shear impulse beyond foot_mu times the normal one, the impulse is redone at that
    limit, (n + sign(P_t) foot_mu t) lambda with lambda stopping the normal motion alone, and the
    foot keeps skidding along the wall (the held step's friction then slows it: the skid is the
    anchor's slide). The magnet's own press over the catch (adhesion x CATCH_S, ~1 mN s against the
    impact's ~0.1 N s) is left out of the normal impulse.
    """
    _, vel, J, _ = point_kin(q, qd, point_segments(p, "foot"))
    A = mass_matrix(p, q)
    A[3:7, 3:7] += CATCH_S * np.diag(p.b)
    A[E, E] += CATCH_S * p.bThigh + CATCH_S**2 * p.kThigh
    AiJt = np.linalg.solve(A, J.T)
    W = J @ AiJt
    lam = np.linalg.solve(W, vel)
    impulse = -lam  # on the foot, world axes [N s]
    pn, pt = float(impulse @ p.n), float(impulse @ p.t)
    if not math.isinf(p.footMu) and abs(pt) > p.footMu * max(pn, 0.0):
        d = p.n + math.copysign(p.footMu, pt) * p.t
        wn = float(p.n @ W @ d)
        vn = float(vel @ p.n)
        impulse = (-vn / wn) * d if (wn > 0.0 and vn < 0.0) else np.zeros(2)
    return qd + AiJt @ impulse


def step(p: P, q: np.ndarray, qd: np.ndarray, u: ExtInput, cs: ContactState, dt: float):
    """One semi-implicit step (the C ffsimPlantStep); returns (q, qd, info, event)."""
    pos, _, _, _ = point_kin(q, qd, point_segments(p, "foot"))
    event = contact_update(p, float(pos @ p.n), float(pos @ p.t), cs.demand_N, cs)
    if event == "caught" and p.lawHeld > 0.5:
        qd = catch_impulse(p, q, qd)
    cs.saturated = cs.slipping = False
    for pass_ in range(3):
        first = pass_ == 0
        f, D, info = forces(p, q, qd, u, cs, dt)
        A = mass_matrix(p, q) + dt * D
        qd_new = qd + dt * np.linalg.solve(A, f)
        # The foot force the step applied: the implicit terms act on the velocity change (C footApplied).
        _, vel, _, _ = point_kin(q, qd_new, point_segments(p, "foot"))
        sd_end = float(vel @ p.t)
        hd_end = float(vel @ p.n)
        info["fn"] -= info["dn_imp"] * (hd_end - info["hd"])
        info["ft"] -= info["ds_imp"] * (sd_end - info["sd"])
        pull = max(0.0, -info["fn"])
        if first:
            asked = pull
        if first and p.lawHeld > 0.5 and cs.held:
            # A stick force beyond friction at this step's pull: redo the step sliding, the shear at
            # the limit. (Should the pull then saturate, it falls to the capacity: the compression
            # only grows, and the shear stays within the limit.)
            limit = friction_limit_N(p, info["h"], info["fn"])
            if abs(info["ft"]) > limit:
                cs.slipping = True
                cs.slip_ft_N = math.copysign(limit, info["ft"])
            # A linearly implicit pull beyond the magnet's capacity (at the shear the step will
            # apply): redo the step with the pull at it.
            cs.saturated = pull > magnet_capacity_N(p, info["h"], cs.slip_ft_N if cs.slipping else info["ft"])
            if cs.saturated or cs.slipping:
                continue
        if pass_ == 1 and cs.saturated and hd_end < 0.0 and info["h"] + dt * hd_end <= touch_stretch_m(p):
            # The capacity's pull drives the foot into the wall: the pull is not at its limit after
            # all (the sliding shear eased the peel). Redo the step holding it (C ffsimPlantStep).
            cs.saturated = False
            continue
        break
    # What the swing asked, whatever the redone step applied (C ffsimPlantStep).
    info["demand"] = cs.demand_N = asked
    if cs.slipping:
        # Where the stick spring alone asks more than the limit, its anchor slips to where the spring
        # holds exactly the limit (towards the foot: the spring's energy only falls; C ffsimPlantStep).
        stretch = info["s"] + dt * sd_end - cs.anchor_s_m
        if p.holdKs * abs(stretch) > abs(cs.slip_ft_N):
            anchor = info["s"] + dt * sd_end - math.copysign(abs(cs.slip_ft_N) / p.holdKs, stretch)
            cs.slide_m += abs(anchor - cs.anchor_s_m)
            cs.anchor_s_m = anchor
    info["slipping"] = cs.slipping
    return q + dt * qd_new, qd_new, info, event


def accel(p: P, q: np.ndarray, qd: np.ndarray, u: ExtInput, cs: ContactState) -> np.ndarray:
    """qdd = M^-1 f for a fixed contact state (the continuous-time equations, for stiff solvers)."""
    f, _, _ = forces(p, q, qd, u, cs)
    return np.linalg.solve(mass_matrix(p, q), f)


def trim_moment_terms(p: P, q: np.ndarray) -> tuple[float, float, np.ndarray]:
    """The pitch moment about the chain's composite CoM, the chain rigid at q and the foot free, as
    M = per_front F_front + per_rear F_rear - arm x F_drag: (per_front [m], per_rear [m], arm [m]).

    Gravity acts at the composite CoM (no moment); the rotors push along body z at body x =
    +-rotorX (or, with paperTorque, the rear pair as the couple -0.5 legLength F); the drag acts at
    the body's origin, arm = r_com - r_body. Zero is trim: no angular acceleration."""
    zero = np.zeros(NQ)
    r_com = p.m[0] * q[0:2]
    for j in range(1, NLINK):
        pos, _, _, _ = point_kin(q, zero, point_segments(p, "com", j))
        r_com = r_com + p.m[j] * pos
    arm = r_com / float(np.sum(p.m)) - q[0:2]
    arm_x = float(arm[0] * math.cos(q[2]) + arm[1] * math.sin(q[2]))  # along body x
    per_front = p.rotorX - arm_x
    per_rear = -0.5 * p.legLength if p.paperTorque > 0.5 else -p.rotorX - arm_x
    return per_front, per_rear, arm


def theta_wall_rad(p: P, q: np.ndarray) -> float:
    """The paper's theta: from the wall's up t to the leg line (foot -> body CoM), towards n."""
    pos, _, _, _ = point_kin(q, np.zeros(NQ), point_segments(p, "foot"))
    d = np.array([q[0], q[1]]) - pos
    return math.atan2(float(d @ p.n), float(d @ p.t))


def approach_direction(alpha_rad: float) -> np.ndarray:
    """Unit flight direction at contact: horizontal (+X) for |alpha| <= 60 deg, else along -n."""
    if abs(alpha_rad) <= math.radians(60.0) + 1e-12:
        return np.array([1.0, 0.0])
    return -Wall(alpha_rad).n


def normal_speed_mps(alpha_rad: float, flight_speed_mps: float) -> float:
    """Speed towards the wall, along -n, of a flight at flight_speed_mps."""
    return float(-(approach_direction(alpha_rad) @ Wall(alpha_rad).n)) * flight_speed_mps


def initial_state(p: P, pitch_rad: float, v0_normal_mps: float, foot_gap_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Straight leg at rest, body at pitch, flying along approach_direction with normal speed
    v0_normal_mps, the foot foot_gap_m from the wall plane; the thigh at its deflection in that
    steady flight, e = m_distal (g . u(psi_1)) / k_k (the weight of links 2..5 along thigh A,
    0.6 mm at 30 deg nose down on Table IV's 20 N/m): started relaxed, Table IV's undamped
    spring would ring through the approach and the IMU would read it."""
    q = np.zeros(NQ)
    q[2] = pitch_rad
    q[3:7] = p.rest
    psi1 = pitch_rad + p.rest[0]
    q[E] = float(np.sum(p.m[1:])) * (-p.g * math.sin(psi1)) / p.kThigh
    pos, _, _, _ = point_kin(q, np.zeros(NQ), point_segments(p, "foot"))
    d = approach_direction(p.alphaRad)
    dn = float(d @ p.n)  # < 0: the flight closes on the wall
    shift = (float(pos @ p.n) - foot_gap_m) / dn
    q[0:2] -= shift * d
    qd = np.zeros(NQ)
    qd[0:2] = d * (v0_normal_mps / -dn)
    return q, qd
