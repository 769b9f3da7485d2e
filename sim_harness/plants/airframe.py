"""Physical parameters of the vehicle, its leg and the wall contact, each with its source.

The multilink chain (paper Sec. III.C, IV.C; docs/model.md) is

    body (link 1) --j1-- thigh A (link 2) --j2-- thigh B (link 3) --j3-- cable-tie foreleg (link 4)
                  --j4-- magnet foot (link 5, its tip is the contact point)

The elastic thigh (links 2-3, Sec. II.B: it "provides stiffness and damping ... to cushion the
violent impact force") also gives along its axis: a slide at j1 with the simplified model's leg
spring-damper (k_k, b_k) (Sec. III.A, Eqs. 1-2; multilink.py, docs/model.md "Thigh").

The paper lists five masses (m_c, m2..m5), lengths L1, W1, H1 (body) and L2, L3, L4 and four joint
impedances (k_i, b_i; Eq. 11) but does not say which mass and length go with which link. The
assignment below (documented per field) is ours: link i carries m_i and L_i in the paper's order, the
foot (m5) is the 5 mm magnet, and the leg leaves the body at the front edge (x = +L1/2) along body +x
when every joint is at rest, so the leg line (foot -> body CoM) is the body's -x axis and the core's
`legAngle_deg` = 0 applies. Another assignment is another `Airframe` value, not an edit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from host_tools.errors import UsageError
from host_tools.thrust import foerster_thrust_N  # noqa: F401  (its one home, shared with the plots)

G_MPS2 = 9.80665  # standard gravity
#: The largest finite friction coefficient accepted: dry friction coefficients of solids stay below
#: about 1.5 (clean metals in air); 10 leaves room for a deliberately sticky test, and inf is "no limit".
FOOT_MU_MAX = 10.0


@dataclass(frozen=True)
class Link:
    """A rigid planar link: a rod from its proximal joint to its distal end."""

    name: str
    mass_kg: float
    length_m: float
    #: Pitch inertia about the link's own CoM [kg m^2]; None = slender rod m L^2 / 12.
    inertia_kgm2: float | None = None

    @property
    def i_kgm2(self) -> float:
        if self.inertia_kgm2 is not None:
            return self.inertia_kgm2
        return self.mass_kg * self.length_m**2 / 12.0


@dataclass(frozen=True)
class Joint:
    """Eq. 11 impedance: tau = -(k (q - q0) + b dq/dt)."""

    k_Nm_per_rad: float
    b_Nms_per_rad: float
    rest_rad: float = 0.0


@dataclass(frozen=True)
class Contact:
    """Foot-wall contact (Eqs. 12-13) and the magnet holding law (ours, see multilink.py)."""

    kn_N_per_m: float = 2.0e4  # paper Kn
    dn_Ns_per_m: float = 1.0  # paper Dn
    ds_Ns_per_m: float = 27.0  # paper Ds
    #: Normal damping while the magnet holds [N s/m]. Physics: critical damping of the 68 g paper set
    #: on Kn, 2 sqrt(Kn m) = 74 (1.27x critical for the 42 g vehicle), so the magnet foot lands
    #: plastically as a real one does; with the printed Dn the contact is almost elastic and the
    #: foot bounces off (docs/model.md, "Adhesion").
    hold_dn_Ns_per_m: float = 74.0
    #: Tangential stick spring anchoring the held foot to its touchdown point [N/m]. Ours: = Kn.
    hold_ks_N_per_m: float = 2.0e4
    #: Coulomb friction coefficient of the magnet foot on the whiteboard: the held foot's shear is
    #: limited to foot_mu N, N = max(0, attraction + normal force) (multilink.friction_limit_N; docs/model.md,
    #: "Friction"). math.inf (the default) is no limit: the paper's hypothesis d) "the wall friction
    #: is strong enough". Not measured for this foot; the one published figure for a magnet on steel,
    #: a shear hold of 15-25 % of the pull (a magnet vendor's FAQ), is mu ~ 0.15-0.25.
    foot_mu: float = math.inf
    #: Magnet pull-off capacity [N] (paper Sec. V: "about 1 N").
    adhesion_N: float = 1.0
    #: "printed": Eq. 12-13 unilateral, plus the magnet's pull (up to adhesion_N) within capture_m;
    #: "held": the foot is held from the first touch, its pull limited by the magnet's capacity at
    #: the gap, until the gap exceeds capture_m.
    law: str = "held"
    #: Range of the magnet's attraction for the "printed" law, and the gap past which the "held"
    #: magnet lets go [m] (docs/model.md, "Adhesion": the magnet pulls within 1 mm).
    capture_m: float = 1.0e-3
    #: The held magnet's capacity falls as 1 / (1 + gap / this)^2 [m]: a disc magnet's pull on a
    #: steel sheet decays over a length of the order of its thickness, 1.5 mm (Fig. 2e: 5 x 1.5 mm).
    magnet_falloff_m: float = 1.5e-3
    #: The magnet disc (Fig. 2e: 5 mm diameter, 1.5 mm thick) [m]. A shear on the foot peels it:
    #: tipping about its edge, the capacity falls by (thickness / radius) x |shear| = 0.6 |shear|.
    #: Derived from the disc's geometry, not measured: a rigid disc, the shear applied at its back
    #: face (where the tie is glued), the magnet's pull resultant at its centre. No peel measurement
    #: of this foot exists; a compliant or off-centre glue joint would change the factor.
    magnet_radius_m: float = 2.5e-3
    magnet_thickness_m: float = 1.5e-3
    #: The peel factor itself when given (the sensitivity table brackets it from 0, a shear carried
    #: at the contact face without tipping, to the rigid disc's 0.6); None: thickness / radius.
    magnet_peel: float | None = None

    @property
    def peel(self) -> float:
        return self.magnet_thickness_m / self.magnet_radius_m if self.magnet_peel is None else self.magnet_peel
    #: Body-wall contact (the paper neglects it): the paper's Kn, this damping [N s/m] (the same
    #: critical-damping figure as hold_dn: the frame lands plastically), Coulomb friction body_mu.
    #: Neither is measured for a Crazyflie on a whiteboard; the sensitivity table scales them.
    body_dn_Ns_per_m: float = 74.0
    #: Plastics on enamelled steel, the upper end of the handbook range 0.2-0.5 (not measured).
    body_mu: float = 0.5


@dataclass(frozen=True)
class Rotors:
    """Crazyflie 2.0 rotor layout and thrust (docs/firmware.md)."""

    arm_m: float = 0.046  # centre to motor, CF2.0
    #: Thrust map: "linear" = battery-compensated firmware map, THRUST_MAX per motor;
    #: "foerster" = Foerster 2015 quadratic in the PWM command.
    thrust_map: str = "linear"
    thrust_max_N: float = 0.12  # per motor, firmware THRUST_MAX (battery compensation on)
    #: Commands below this ratio give 0 PWM under battery compensation (docs/firmware.md, "Thrust").
    min_ratio: float = 0.107
    #: First-order lag of each rotor's thrust while it rises [s]. CrazyS's Crazyflie 2 model
    #: (Silano et al. 2018, rotors_description/urdf/crazyflie2.xacro: time_constant_up 0.0125 s,
    #: RotorS's default 1/80 s): a simulator's figure, not an identification of this vehicle.
    tau_up_s: float = 0.0125
    #: ... and while it falls, the spin-down after the cut [s]: the same model's time_constant_down,
    #: 0.025 s (RotorS's 1/40 s). A brushed motor is driven up but coasts down, so the fall is the
    #: slower one. Unmeasured for this vehicle: the project's notes give published Crazyflie values
    #: up to 145-180 ms, and the sensitivity table brackets it from 25 to 180 ms.
    tau_down_s: float = 0.025
    #: Electrical power of one motor at full thrust [W]. Ours: paper Sec. V's 12 W near 80 %
    #: throttle for four motors -> 12 / (4 * 0.8^1.5) = 4.2 W, with P ~ F^1.5 (momentum theory).
    power_full_W: float = 4.2


#: Howell's pseudo-rigid-body model of a cantilever bent by a force at its free end (Howell,
#: "Compliant Mechanisms", Wiley 2001, Sec. 5.2): a pin at (1 - gamma) L from the clamp with a
#: torsion spring K = gamma K_Theta E I / L reproduces the tip's path and load within 0.5 % up to
#: about 60 deg of tip rotation.
PRBM_GAMMA = 0.85
PRBM_K_THETA = 2.65


@dataclass(frozen=True)
class CableTie:
    """The cable-tie foreleg as the beam it is (Sec. II.B: 15 cm, 0.9 g, Fig. 2d), for its own
    bending stiffness; the paper's multilink set instead locks its hinges (k = 50 N m/rad).

    Its cross-section is not in the paper: the width is the standard one of 150 mm ties (ours, an
    assumption) and the thickness follows from the paper's mass at PA66's density (the head's mass
    is left in, so the strap comes out slightly thick: an upper bound on E I)."""

    length_m: float = 0.15  # paper Sec. II.B
    mass_kg: float = 0.0009  # paper Sec. II.B
    width_m: float = 3.6e-3  # the usual width of a 150 mm tie (assumption; not in the paper)
    density_kgpm3: float = 1140.0  # PA66, DuPont Zytel 103HSL datasheet (ISO 1183)
    #: PA66 flexural modulus conditioned at 50 % RH (cable ties are sold moisture-conditioned),
    #: DuPont Zytel 103HSL datasheet (ISO 178): 2800 MPa dry, 1200 MPa conditioned.
    flex_modulus_Pa: float = 1.2e9
    #: Structural loss factor (tan delta) of a semicrystalline polyamide at room temperature: of the
    #: order 0.01-0.1 (not measured for this tie); it only sets how long the hinge rings.
    loss_factor: float = 0.05

    @property
    def thickness_m(self) -> float:
        return self.mass_kg / (self.density_kgpm3 * self.width_m * self.length_m)

    @property
    def ei_Nm2(self) -> float:
        return self.flex_modulus_Pa * self.width_m * self.thickness_m**3 / 12.0

    @property
    def ei_edgewise_Nm2(self) -> float:
        """E I of the strap bent across its width (edgewise), the stiff orientation [N m^2]."""
        return self.flex_modulus_Pa * self.thickness_m * self.width_m**3 / 12.0

    def hinge(self, inertia_kgm2: float, edgewise: bool = False) -> Joint:
        """The tie's root hinge: PRBM stiffness (the pin is put at the root, not 0.15 L from it: the
        chain's joint j3), and a damper giving the loss factor at the hinge's own frequency with
        inertia_kgm2 (what swings about the root: the tie and the foot). The strap bends flat (its
        thin axis in the plane of the swing, the paper's Fig. 2b look) unless edgewise: the paper
        does not say, so the sensitivity table brackets both."""
        ei = self.ei_edgewise_Nm2 if edgewise else self.ei_Nm2
        k = PRBM_GAMMA * PRBM_K_THETA * ei / self.length_m
        omega = math.sqrt(k / inertia_kgm2)
        return Joint(k, self.loss_factor * k / omega)


def cable_tie_hinge(af: "Airframe", tie: CableTie = CableTie(), edgewise: bool = False) -> Joint:
    """j3 of af as the cable tie's own bending (CableTie), for the tie and foot links af carries
    (times its landing_legs: the pair's ties bend side by side)."""
    tie_link, foot = af.legs[2], af.legs[3]
    l = tie_link.length_m
    n = af.landing_legs
    inertia = (tie_link.mass_kg * l * l / 3.0 + foot.mass_kg * l * l) / n
    j = replace(tie, length_m=l).hinge(inertia, edgewise)
    return Joint(n * j.k_Nm_per_rad, n * j.b_Nms_per_rad, j.rest_rad)


#: The thigh's axial stiffness when it is rigid [N/m]: the paper's multilink chain (Sec. III.C, the
#: model of its Fig. 7) has no axial compliance, and Sec. III.A takes the leg's compression to stay
#: under 1 %. The number is a numerical stand-in for "rigid", not a measurement: with the body it
#: puts the thigh's axial mode near 800 Hz, far above the maneuver, and a tenth of it flies the
#: same trial (tests/sim_harness/trial/test_trial_thigh.py). Paper Table IV's (k_k, b_k) for the
#: simplified model's leg spring are the soft alternatives (TrialConfig.thigh_k_N_per_m).
RIGID_THIGH_K_N_PER_M = 1.0e6
#: Its damper [N s/m]: critical for the vehicle's 42 g on that spring, 2 sqrt(k m), so the stand-in
#: does not ring at the catch (undamped, it rang into 1.7 N pushes on the wall).
RIGID_THIGH_B_NS_PER_M = 400.0

#: Allowed thigh axial stiffness [N/m]: > 0 (a zero spring lets the body slide down the leg) and
#: finite; 1e7 is ten times the rigid-limit check's 1e6 (tests/sim_harness/trial).
THIGH_K_RANGE_N_PER_M = (0.0, 1.0e7)
THIGH_B_RANGE_NS_PER_M = (0.0, 1.0e4)


@dataclass(frozen=True)
class Airframe:
    """Everything physical about one vehicle + leg + wall contact."""

    name: str
    body: Link
    legs: tuple[Link, ...]  # links 2..5, proximal to distal, the last is the foot
    joints: tuple[Joint, ...]  # j1..j4
    body_height_m: float  # H1: the body box is length x height for wall contact
    #: Leg mount on the body, body frame (x forward, z up) [m].
    mount_x_m: float
    mount_z_m: float
    contact: Contact = field(default_factory=Contact)
    rotors: Rotors = field(default_factory=Rotors)
    #: The elastic thigh's axial impedance, Eq. 2's -(k_k e + b_k de/dt) on its extension e.
    #: Default rigid (RIGID_THIGH_K_N_PER_M, no damper), as the paper's multilink chain is; the
    #: simplified model's leg spring (Table IV: (20, 0), (15, 0.4), (10, 0.8)) is the soft choice.
    thigh_k_N_per_m: float = RIGID_THIGH_K_N_PER_M
    thigh_b_Ns_per_m: float = RIGID_THIGH_B_NS_PER_M
    #: How many legs land side by side and the planar chain stands for (each with its magnet): 1, or
    #: the front pair (2) of the paper's four legs. The chain's masses, joint impedances and contact
    #: stiffness and dampers are then the pair's sums; the trial's adhesion_N is per magnet.
    landing_legs: int = 1

    @property
    def total_mass_kg(self) -> float:
        return self.body.mass_kg + sum(link.mass_kg for link in self.legs)

    @property
    def leg_length_m(self) -> float:
        """Body CoM to foot tip with every joint at rest [m] (the paper's L_b)."""
        return self.mount_x_m + sum(link.length_m for link in self.legs)

    def validate(self) -> None:
        """Raise UsageError naming the first unphysical field."""
        for link in (self.body, *self.legs):
            if not (link.mass_kg > 0.0):
                raise UsageError(f"airframe {self.name}: link {link.name}: mass must be > 0 kg, got {link.mass_kg}")
            if not (link.length_m > 0.0):
                raise UsageError(f"airframe {self.name}: link {link.name}: length must be > 0 m, got {link.length_m}")
            if not (link.i_kgm2 > 0.0):
                raise UsageError(f"airframe {self.name}: link {link.name}: inertia must be > 0 kg m^2")
        if self.landing_legs not in (1, 2):
            raise UsageError(f"airframe {self.name}: landing_legs must be 1 or 2 (the front pair), got {self.landing_legs}")
        if len(self.legs) != 4 or len(self.joints) != 4:
            raise UsageError(f"airframe {self.name}: the chain needs 4 leg links and 4 joints")
        for i, j in enumerate(self.joints, start=1):
            if not (j.k_Nm_per_rad >= 0.0 and j.b_Nms_per_rad > 0.0):
                raise UsageError(f"airframe {self.name}: joint {i}: need k >= 0 and b > 0, got k={j.k_Nm_per_rad} b={j.b_Nms_per_rad}")
        k_lo, k_hi = THIGH_K_RANGE_N_PER_M
        if not (k_lo < self.thigh_k_N_per_m <= k_hi):
            raise UsageError(f"airframe {self.name}: thigh_k_N_per_m must be in ({k_lo:g}, {k_hi:g}] N/m, "
                             f"got {self.thigh_k_N_per_m}")
        b_lo, b_hi = THIGH_B_RANGE_NS_PER_M
        if not (b_lo <= self.thigh_b_Ns_per_m <= b_hi):
            raise UsageError(f"airframe {self.name}: thigh_b_Ns_per_m must be in [{b_lo:g}, {b_hi:g}] N s/m, "
                             f"got {self.thigh_b_Ns_per_m}")
        if not (self.body_height_m > 0.0):
            raise UsageError(f"airframe {self.name}: body height must be > 0 m")
        c = self.contact
        for fname in ("kn_N_per_m", "ds_Ns_per_m", "hold_dn_Ns_per_m", "hold_ks_N_per_m"):
            if not (getattr(c, fname) > 0.0):
                raise UsageError(f"airframe {self.name}: contact.{fname} must be > 0, got {getattr(c, fname)}")
        if not (c.dn_Ns_per_m >= 0.0):
            raise UsageError(f"airframe {self.name}: contact.dn_Ns_per_m must be >= 0")
        if not (0.0 <= c.adhesion_N <= 100.0):
            raise UsageError(f"airframe {self.name}: contact.adhesion_N must be in [0, 100] N, got {c.adhesion_N}")
        if not (0.0 <= c.foot_mu <= FOOT_MU_MAX or c.foot_mu == math.inf):
            raise UsageError(f"airframe {self.name}: contact.foot_mu must be in [0, {FOOT_MU_MAX:g}] or inf (no limit), "
                             f"got {c.foot_mu}")
        if c.law not in ("held", "printed"):
            raise UsageError(f"airframe {self.name}: contact.law must be 'held' or 'printed', got {c.law!r}")
        r = self.rotors
        if r.thrust_map not in ("linear", "foerster"):
            raise UsageError(f"rotors.thrust_map must be 'linear' or 'foerster', got {r.thrust_map!r}")
        for fname in ("tau_up_s", "tau_down_s"):
            if not (0.001 <= getattr(r, fname) <= 1.0):
                raise UsageError(f"rotors.{fname} (motor_{fname}) must be in [0.001, 1] s, got {getattr(r, fname)}")
        if not (r.thrust_max_N > 0.0 and r.arm_m > 0.0):
            raise UsageError("rotors: thrust_max_N and arm_m must be > 0")


def paper_airframe() -> Airframe:
    """Sec. IV.C's parameters as printed, our link assignment (module docstring).

    Body: m_c = 0.042 kg, length L1 = 0.08 m, height H1 = 0.03 m, pitch inertia 2.3951e-5 kg m^2
    (paper Sec. II, Landry 2015). Links 2..5: m2..m5 = 5, 7, 12, 2 g with L2, L3, L4 = 0.05, 0.04,
    0.15 m and a 5 mm foot (the magnet's diameter, Fig. 2e). Joints: k = 70, 70, 50, 50 (printed "N/rad";
    a torsion stiffness is N m/rad, which we read it as),
    b = 6.75, 6.75, 25.5, 15.75 N s/rad. Total 68 g: the paper's m_c already is the 42 g vehicle
    with legs, so this set double-counts the leg; `crazyflie42_airframe` is the 42 g alternative.
    """
    return Airframe(
        name="paper",
        body=Link("body", 0.042, 0.08, inertia_kgm2=2.3951e-5),
        legs=(
            Link("thigh_a", 0.005, 0.05),
            Link("thigh_b", 0.007, 0.04),
            Link("foreleg", 0.012, 0.15),
            Link("foot", 0.002, 0.005),
        ),
        joints=(Joint(70.0, 6.75), Joint(70.0, 6.75), Joint(50.0, 25.5), Joint(50.0, 15.75)),
        body_height_m=0.03,
        mount_x_m=0.04,
        mount_z_m=0.0,
    )


#: Sec. II.B's measured parts of one extended leg: elastic thigh 1.35 g, cable tie 0.9 g, magnet 0.25 g.
LEG_PARTS_KG = {"thigh": 0.00135, "tie": 0.0009, "magnet": 0.00025}


def crazyflie42_airframe() -> Airframe:
    """The 42 g vehicle the paper flew (Sec. II): the chain is the one leg that lands, with Sec. II.B's
    measured parts (thigh 1.35 g over links 2-3 in proportion to L2:L3, cable tie 0.9 g, magnet
    0.25 g); the quadrotor (32 g, Sec. II.A) and the other three legs (7.5 g) make the body, 39.5 g,
    whose pitch inertia stays the quadrotor's 2.3951e-5 kg m^2 (the three legs' spread is left out).

    Why not the printed m2..m5 scaled to 10 g: the chain's mass moment about the body is what the
    rotors must trim in the approach. Scaled, the leg needs 0.0135 N m at 30 deg, beyond the
    0.0053 N m the front/rear differential gives at the level-flight command: that vehicle could
    not fly the approach at all, which the real one did."""
    base = paper_airframe()
    thigh = LEG_PARTS_KG["thigh"]
    l2, l3 = base.legs[0].length_m, base.legs[1].length_m
    legs = (
        replace(base.legs[0], mass_kg=thigh * l2 / (l2 + l3)),
        replace(base.legs[1], mass_kg=thigh * l3 / (l2 + l3)),
        replace(base.legs[2], mass_kg=LEG_PARTS_KG["tie"]),
        replace(base.legs[3], mass_kg=LEG_PARTS_KG["magnet"]),
    )
    body_kg = 0.042 - sum(LEG_PARTS_KG.values())
    return replace(base, name="crazyflie42", body=replace(base.body, mass_kg=body_kg), legs=legs)


def crazyflie42_four_legs_airframe() -> Airframe:
    """The 42 g vehicle with the paper's four legs (Sec. II.B: "Each support foot of the quadrotor
    has an extended-leg mechanism"; Sec. V, Fig. 8b: "the extended legs start to interact with the
    wall"): at a wall the front pair lands side by side, a magnet each. In the plane the pair is one
    chain carrying both legs (twice the parts' masses, their joints in parallel: twice k and b) and
    both contacts in parallel (twice Kn and the contact dampers and stick spring; the trial doubles
    the adhesion, airframe.landing_legs): they share the normal and shear load through the body
    equally, as the symmetric pair does. The rear pair (5 g) rides in the body, 37 g, at its centre;
    its pitch inertia stays the quadrotor's (the legs' spread left out, as for the one-leg chain).

    Not the default: the paper does not say where the rear pair's legs point, and the plane has no
    place for them but the body's centre, so the front pair's doubled mass moment goes untrimmed:
    the approach's attitude loop cannot hold 30 deg and the vehicle meets the wall at about 35 deg
    (tests/sim_harness/plants/test_four_legs.py). With the rear pair mirrored behind the body their
    moments would cancel; that needs the body's CoM off its centre, which the chain does not carry."""
    one = crazyflie42_airframe()
    legs = tuple(replace(link, mass_kg=2.0 * link.mass_kg) for link in one.legs)
    joints = tuple(replace(j, k_Nm_per_rad=2.0 * j.k_Nm_per_rad, b_Nms_per_rad=2.0 * j.b_Nms_per_rad) for j in one.joints)
    c = one.contact
    contact = replace(c, kn_N_per_m=2.0 * c.kn_N_per_m, dn_Ns_per_m=2.0 * c.dn_Ns_per_m, ds_Ns_per_m=2.0 * c.ds_Ns_per_m,
                      hold_dn_Ns_per_m=2.0 * c.hold_dn_Ns_per_m, hold_ks_N_per_m=2.0 * c.hold_ks_N_per_m)
    body_kg = 0.042 - 2.0 * sum(LEG_PARTS_KG.values())  # the front pair is the chain
    return replace(one, name="crazyflie42-four-legs", body=replace(one.body, mass_kg=body_kg),
                   legs=legs, joints=joints, contact=contact, landing_legs=2,
                   thigh_k_N_per_m=2.0 * one.thigh_k_N_per_m, thigh_b_Ns_per_m=2.0 * one.thigh_b_Ns_per_m)


AIRFRAMES = {"paper": paper_airframe, "crazyflie42": crazyflie42_airframe,
             "crazyflie42-four-legs": crazyflie42_four_legs_airframe}


def airframe_by_name(name: str) -> Airframe:
    try:
        return AIRFRAMES[name]()
    except KeyError:
        raise UsageError(f"unknown airframe {name!r}; known: {', '.join(sorted(AIRFRAMES))}") from None
