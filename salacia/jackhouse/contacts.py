"""Leg-and-hull interface: rack-and-pinion jacking systems and guides (docs/theory/jack-house.md).

The thesis withheld its leg-and-hull interface (5.2.4); this is our design, built on
the thesis' structural conventions (linear load mapping, eq. 2.16) and on ISO 19905-1's
gap-element idea for rack-pinion backlash and rack-guide clearance (thesis 3.2.3.3).

Geometry (docs/architecture.md)
-------------------------------
Global frame on the seabed under the hull centroid, z up.  Hull centroid at
``(0, 0, z_hull)``, keel at ``z_keel = z_hull - h_hull/2``.  Chords A, B, C (0, 1, 2) at
90°, 210°, 330° around the leg axis ``x = y = 0``, radius ``b_bay/√3``.  Pinion level
``l`` sits ``level_heights[l]`` above the keel; each level has two opposed pinions per
chord (side 0/1).  Both pinions of a level act on the rack at the chord's centre line:
the lever arm of their vertical force about the hull centroid is
``r_P = (x_c, y_c, z_keel + level_heights[l] - z_hull)`` (the tangential offset of the
two pinions either side of the rack cancels in the pair and is ignored).  Pinion arrays
are shaped ``(n_chords, n_levels, 2)`` and flattened C-order,
``m = (chord * n_levels + level) * 2 + side``.  Guide contacts: lower/upper guide ×
chord × x/y, flattened ``g = guide * n_chords + chord``, forces shaped ``(2, 3, 2)``.

Moving contact points
---------------------
At time t the pinion at hull point P meshes the rack at the chord's *material*
(reference) coordinate

    s_p = z_P0 + r_p θ_p,

the rack length rolled past the pinion since t = 0 (``z_P0`` the pinion's global height
at t = 0); the guide contacts sit at ``s_g = z_G0 + r_p · mean(θ_p)`` (leg extension).
The chord displacement at s is interpolated linearly between the two chord nodes that
bracket s (the thesis' linear load mapping, eq. 2.16), and the contact force is mapped
back to the same two nodes with the same weights (consistent: virtual work of the
contact equals the work of the nodal forces, so nothing jumps when a contact crosses a
node).  The reaction goes to the hull node with the small-rotation kinematics of the
hull point, ``u_P = u_hull + θ_hull × r_P``.  The convective term ``∂w/∂s · ṡ`` of the
contact velocity is dropped (it is a strain, ~1e-4, times the leg speed).

Rack-pinion contact (per pinion)
--------------------------------
Mesh displacement, positive when the pinion's pitch point has moved *up* relative to
the rack point it meshes (θ_p > 0 moves the pitch point down, i.e. lowers the leg)::

    δ = w_hull(P) − r_p θ_p − w_rack(s_p),     δ̇ = ẇ_hull(P) − r_p ω_p − ẇ_rack(s_p),

    F_rack = max(0, k_m (δ − b/2) + c_m δ̇)   for δ >  b/2   (pinion pushes the rack up:
                                                              the hanging leg, tension)
           = 0                               for |δ| ≤ b/2  (backlash)
           = min(0, k_m (δ + b/2) + c_m δ̇)   for δ < −b/2   (pinion pushes the rack down)

with optional ``k_m(θ_p) = k̄ (1 + ε cos(z θ_p))`` (z teeth).  ``F_rack`` is the force
of the pinion on the rack, +z up; the rack pushes back on the pinion's pitch point, so

    J_p θ̈_p = τ_g + r_p F_rack,
    τ_g = k_g (θ_r/n_g − θ_p) + c_g (ω_r/n_g − ω_p),
    J_r θ̈_r = τ_m − τ_g / n_g,

(docs/theory/jack-house.md; the hanging leg's weight drives the pinion in +θ, the machines hold it with
τ_m < 0).  The mesh damping acts only in contact and is clipped so that the total never
changes sign against the spring part (teeth never pull).  ``contact_state`` is +1, 0, −1
for the three branches.  The same potential ``½ k (δ ∓ b/2)²`` gives the forces on the
rack, the pinion (``r_p F_rack``) and the hull (``−F_rack`` at P), so the interface is
conservative apart from its damping.

Note: docs/architecture.md writes ``δ = r_p θ_p − (w_rack − w_hull)``; with its own
sign of θ_p that would not vanish for a rigid lowering of the leg.  The definition
above is the one the code uses.

Guides
------
Per guide, chord and horizontal direction, the gap ``d = u_leg(s_g) − u_hull(G)``:

    F_guide = −max(0, k_g (d − c) + c_gd ḋ)   for d >  c      (force on the leg)
            =  0                              for |d| ≤ c     (clearance c per side)
            = −min(0, k_g (d + c) + c_gd ḋ)   for d < −c.

Moments and β
-------------
Of the interface forces on the leg, about the x and y axes:

* jacking couple  ``m_jacking = (Σ y_c F_rack, −Σ x_c F_rack)`` (vertical pinion forces
  about the leg axis, lever arm the chord's (x, y));
* guide couple ``m_guides = (−Σ Δz F_y, Σ Δz F_x)`` with ``Δz = z_G − z_lower`` (the
  horizontal guide forces about the lower guide's height).

Their sum is the leg's bending moment at the lower guide carried by the interface; the
observed jacking share is ``β = m_j·m_t / |m_t|²`` with ``m_t = m_jacking + m_guides``
(`salacia.jackhouse.linear.beta_observed`; over a run, the sums run over time too).

Design β (rigid leg, docs/theory/jack-house.md): ``β = K_θ,jack/(K_θ,jack + K_θ,guide)``,
``K_θ,jack = k_v s_c²/2``, ``k_v = 2 n_levels / (1/k_m + r_p²/k_g)`` (per pinion mesh and
gearbox in series, the chord's pinions in parallel), ``s_c = b_bay``;
``K_θ,guide = 3 k_guide h_g²/2`` (h_g the guide spacing).

All functions called from the right-hand side (`interface_forces`, `rack_slope`,
`locate`, `deadzone_force`, `drivetrain_torques`, `drivetrain_accelerations`) take
arrays, floats and the jack house's `InterfaceArrays` (read by name, built by
`interface_arrays`), have no Python loop over pinions or contacts, never raise, and
compile unchanged with ``numba.njit``.
"""

from __future__ import annotations

import logging
import math
from collections import namedtuple
from dataclasses import dataclass

import numpy as np

from salacia.checks import check_range as _check
from salacia.jit import jitable as _jitable
from salacia.leg.truss import LegParameters, chord_positions, leg_mass

__all__ = [
    "N_CHORDS",
    "JackingParameters",
    "GuideParameters",
    "JackHouse",
    "JackHouseError",
    "build_jack_house",
    "jacking_vertical_stiffness",
    "jacking_rotational_stiffness",
    "guide_rotational_stiffness",
    "guide_stiffness_from_beta",
    "design_beta",
    "drivetrain_torques",
    "drivetrain_accelerations",
    "gear_friction_torque",
    "locate",
    "deadzone_force",
    "interface_forces",
    "interface_arrays",
    "InterfaceArrays",
    "leg_moments",
    "leg_moment_kernel",
    "moment_arms",
    "count_contact_transitions",
    "check_jack_house",
    "rack_slope",
    "contact_gaps",
    "guide_slope",
]

log = logging.getLogger(__name__)

N_CHORDS = 3


# --------------------------------------------------------------------------- parameters


@dataclass(frozen=True)
class JackingParameters:
    """Rack-and-pinion jacking systems of one leg (docs/theory/jack-house.md), SI units.

    Attributes
    ----------
    n_levels : int
        Pinion levels per chord (two opposed pinions each).
    level_heights : tuple of float
        Height of each level above the keel [m], ascending.
    r_pinion : float
        Pitch radius r_p [m].
    n_teeth : int
        Pinion teeth z (angle-dependent mesh stiffness).
    J_pinion : float
        Pinion + output stage inertia J_p [kg m²].
    k_mesh : float
        Mean mesh stiffness k̄ [N/m].
    eps_mesh : float
        Mesh stiffness variation ε [-].
    zeta_mesh : float
        Mesh damping ratio on the pinion's reflected mass J_p/r_p² [-].
    backlash : float
        Total backlash b at the pitch line [m].
    n_gear : float
        Gear ratio n_g (rotor speed / pinion speed) [-].
    k_gear : float
        Gearbox torsional stiffness k_g at the pinion side [N m/rad].
    zeta_gear : float
        Gearbox damping ratio (J_p on k_g) [-].
    J_rotor : float
        Rotor + brake + input stage inertia J_r [kg m²].
    n_chords : int
        Number of chords (3).
    """

    n_levels: int = 3
    level_heights: tuple = (9.0, 10.5, 12.0)
    r_pinion: float = 0.35
    n_teeth: int = 7
    J_pinion: float = 100.0
    k_mesh: float = 2.0e9
    eps_mesh: float = 0.0
    zeta_mesh: float = 0.05
    backlash: float = 0.002
    n_gear: float = 3250.0
    k_gear: float = 2.0e8
    zeta_gear: float = 0.05
    J_rotor: float = 1.0
    n_chords: int = N_CHORDS
    eta_gear: float = 1.0

    def __post_init__(self):
        object.__setattr__(self, "level_heights", tuple(float(h) for h in self.level_heights))
        if self.n_chords != N_CHORDS:
            raise ValueError(f"n_chords = {self.n_chords}: only a triangular leg (3 chords) is supported")
        _check("n_levels", self.n_levels, 1, 10)
        if len(self.level_heights) != self.n_levels:
            raise ValueError(f"level_heights = {self.level_heights}: expected n_levels = {self.n_levels} heights")
        if any(b <= a for a, b in zip(self.level_heights, self.level_heights[1:])):
            raise ValueError(f"level_heights = {self.level_heights}: heights must be strictly ascending")
        _check("r_pinion", self.r_pinion, 0.0, lo_open=True, unit="m")
        _check("n_teeth", self.n_teeth, 3, 200)
        _check("J_pinion", self.J_pinion, 0.0, lo_open=True, unit="kg m^2")
        _check("k_mesh", self.k_mesh, 0.0, lo_open=True, unit="N/m")
        _check("eps_mesh", self.eps_mesh, 0.0, 1.0, hi_open=True)
        _check("zeta_mesh", self.zeta_mesh, 0.0, 2.0)
        _check("backlash", self.backlash, 0.0, unit="m")
        _check("n_gear", self.n_gear, 1.0)
        _check("k_gear", self.k_gear, 0.0, lo_open=True, unit="N m/rad")
        _check("zeta_gear", self.zeta_gear, 0.0, 2.0)
        _check("J_rotor", self.J_rotor, 0.0, lo_open=True, unit="kg m^2")
        _check("eta_gear", self.eta_gear, 0.5, 1.0)

    @classmethod
    def from_config(cls, cfg) -> "JackingParameters":
        """From ``cfg.jacking`` (salacia.config.Config)."""
        jk = cfg.jacking
        return cls(n_levels=jk.n_levels, level_heights=tuple(jk.level_heights),
                   r_pinion=jk.pitch_radius, n_teeth=jk.n_teeth, J_pinion=jk.pinion_inertia,
                   k_mesh=jk.mesh_stiffness, eps_mesh=jk.mesh_stiffness_variation,
                   zeta_mesh=jk.mesh_damping_ratio, backlash=jk.backlash, n_gear=jk.gear_ratio,
                   k_gear=jk.gearbox_stiffness, zeta_gear=jk.gearbox_damping_ratio,
                   J_rotor=jk.rotor_inertia, eta_gear=getattr(jk, "gear_efficiency", 1.0))

    @property
    def n_pinions(self) -> int:
        """Pinions (= machines) per leg."""
        return self.n_chords * self.n_levels * 2

    @property
    def m_pinion_reflected(self) -> float:
        """Pinion inertia reflected to the pitch line, J_p/r_p² [kg]."""
        return self.J_pinion / self.r_pinion**2

    @property
    def c_mesh(self) -> float:
        """Mesh damping c_m = 2 ζ √(k̄ J_p/r_p²) [N s/m]."""
        return 2.0 * self.zeta_mesh * math.sqrt(self.k_mesh * self.m_pinion_reflected)

    @property
    def c_gear(self) -> float:
        """Gearbox damping c_g = 2 ζ √(k_g J_p) at the pinion side [N m s/rad]."""
        return 2.0 * self.zeta_gear * math.sqrt(self.k_gear * self.J_pinion)

    @property
    def k_pinion(self) -> float:
        """Vertical stiffness of one pinion, mesh in series with gearbox (rotor held) [N/m]."""
        return 1.0 / (1.0 / self.k_mesh + self.r_pinion**2 / self.k_gear)


@dataclass(frozen=True)
class GuideParameters:
    """Upper and lower guides (docs/theory/jack-house.md), SI units.

    Attributes
    ----------
    lower_height, upper_height : float
        Guide heights above the keel [m].
    clearance : float
        Clearance per side c [m].
    k_guide : float
        Stiffness per chord and direction [N/m] (derived from ``design_beta`` by
        `from_config` unless given).
    design_beta : float
        Design jacking share of the leg moment β [-].
    zeta : float
        Guide contact damping ratio [-].
    m_reference : float
        Mass the damping ratio refers to [kg]: the leg mass per guide contact,
        m_leg / (2 n_chords).
    beta_basis : str
        ``rigid_leg``: ``k_guide`` is the rigid-leg estimate of docs/theory/jack-house.md (`from_config`);
        ``fe_leg``: the geometry builder replaces it by `calibrate_guide_stiffness` on the
        FE leg (`from_config` still returns the rigid-leg value as the starting point).
    """

    lower_height: float = 0.0
    upper_height: float = 16.0
    clearance: float = 0.010
    k_guide: float = 3.79e8
    design_beta: float = 0.6
    zeta: float = 0.02
    m_reference: float = 1.2e5
    beta_basis: str = "rigid_leg"

    def __post_init__(self):
        _check("lower_height", self.lower_height, -50.0, 100.0, unit="m")
        _check("upper_height", self.upper_height, self.lower_height, 100.0, lo_open=True, unit="m")
        _check("clearance", self.clearance, 0.0, unit="m")
        _check("k_guide", self.k_guide, 0.0, lo_open=True, unit="N/m")
        _check("design_beta", self.design_beta, 0.0, 1.0, lo_open=True, hi_open=True)
        _check("zeta", self.zeta, 0.0, 2.0)
        _check("m_reference", self.m_reference, 0.0, lo_open=True, unit="kg")
        if self.beta_basis not in ("rigid_leg", "fe_leg"):
            raise ValueError(f"beta_basis = {self.beta_basis!r}: allowed rigid_leg | fe_leg")

    @classmethod
    def from_config(cls, cfg, jacking: JackingParameters | None = None,
                    m_leg: float | None = None) -> "GuideParameters":
        """From ``cfg.guides``; ``k_guide`` from ``designBeta`` when ``stiffness = 0``.

        ``m_leg`` [kg] (leg steel + spudcan) sets the damping's reference mass; default:
        `salacia.leg.truss.leg_mass` of the configured leg.
        """
        gd = cfg.guides
        jacking = jacking or JackingParameters.from_config(cfg)
        h_g = gd.upper_height - gd.lower_height
        if gd.stiffness > 0.0:
            k_guide = gd.stiffness
        else:
            k_guide = guide_stiffness_from_beta(gd.design_beta, jacking_vertical_stiffness(jacking),
                                                cfg.leg.b_bay, h_g)
        if m_leg is None:
            m_leg = leg_mass(LegParameters.from_config(cfg))
        return cls(lower_height=gd.lower_height, upper_height=gd.upper_height,
                   clearance=gd.clearance, k_guide=k_guide, design_beta=gd.design_beta,
                   zeta=gd.damping_ratio, m_reference=m_leg / (2 * N_CHORDS),
                   beta_basis=gd.beta_basis)

    @property
    def h_guide(self) -> float:
        """Guide spacing h_g [m]."""
        return self.upper_height - self.lower_height

    @property
    def c_guide(self) -> float:
        """Contact damping 2 ζ √(k_guide m_reference) [N s/m]."""
        return 2.0 * self.zeta * math.sqrt(self.k_guide * self.m_reference)


# --------------------------------------------------------------------------- design β


def jacking_vertical_stiffness(jacking: JackingParameters) -> float:
    """k_v of one chord: its 2 n_levels pinions (mesh + gearbox in series) in parallel [N/m]."""
    return 2 * jacking.n_levels * jacking.k_pinion


def jacking_rotational_stiffness(k_vertical_chord: float, s_chord: float) -> float:
    """K_θ,jack = k_v s_c²/2 [N m/rad]: Σ y_c² = s_c²/2 over the three chords."""
    return k_vertical_chord * s_chord**2 / 2.0


def guide_rotational_stiffness(k_guide: float, h_guide: float) -> float:
    """K_θ,guide = 3 k_guide h_g²/2 [N m/rad]: 3 chords × 2 guides at ± h_g/2."""
    return 3.0 * k_guide * h_guide**2 / 2.0


def guide_stiffness_from_beta(beta: float, k_vertical_chord: float, s_chord: float,
                              h_guide: float) -> float:
    """k_guide [N/m] giving the rigid-leg share β = K_θ,jack/(K_θ,jack + K_θ,guide)."""
    _check("design_beta", beta, 0.0, 1.0, lo_open=True, hi_open=True)
    _check("h_guide", h_guide, 0.0, lo_open=True, unit="m")
    k_theta_guide = jacking_rotational_stiffness(k_vertical_chord, s_chord) * (1.0 - beta) / beta
    return 2.0 * k_theta_guide / (3.0 * h_guide**2)


def design_beta(jacking: JackingParameters, guides: GuideParameters, s_chord: float) -> float:
    """Rigid-leg β of the given stiffnesses (docs/theory/jack-house.md)."""
    k_j = jacking_rotational_stiffness(jacking_vertical_stiffness(jacking), s_chord)
    k_g = guide_rotational_stiffness(guides.k_guide, guides.h_guide)
    return k_j / (k_j + k_g)


# --------------------------------------------------------------------------- jack house


@dataclass(frozen=True, eq=False)
class JackHouse:
    """Contact points of the jack house in the global frame at t = 0.

    Attributes
    ----------
    chord_xy : (3, 2) array
        Chord (x, y) [m].
    z_hull, z_keel : float
        Hull centroid and keel heights [m].
    pinion_chord, pinion_level, pinion_side : (n_p,) int arrays
        Chord, level and side of pinion ``m = (chord*n_levels + level)*2 + side``.
    pinion_r : (n_p, 3) array
        Lever arm of the pinion force from the hull centroid [m].
    pinion_z0 : (n_p,) array
        Global height of the pinion at t = 0 [m] (= material coordinate meshed at t = 0).
    guide_chord, guide_level : (n_gp,) int arrays
        Chord and guide (0 lower, 1 upper) of guide point ``g = guide*3 + chord``.
    guide_r : (n_gp, 3) array
        Lever arm of the guide point from the hull centroid [m].
    guide_z0 : (n_gp,) array
        Global height of the guide point at t = 0 [m].
    z_moment_reference : float
        Height about which the guide couple is taken (lower guide) [m].
    """

    chord_xy: np.ndarray
    z_hull: float
    z_keel: float
    pinion_chord: np.ndarray
    pinion_level: np.ndarray
    pinion_side: np.ndarray
    pinion_r: np.ndarray
    pinion_z0: np.ndarray
    guide_chord: np.ndarray
    guide_level: np.ndarray
    guide_r: np.ndarray
    guide_z0: np.ndarray
    z_moment_reference: float

    @property
    def n_pinions(self) -> int:
        return self.pinion_chord.size

    @property
    def n_guide_points(self) -> int:
        return self.guide_chord.size


def build_jack_house(jacking: JackingParameters, guides: GuideParameters, z_hull: float,
                     h_hull: float, b_bay: float | None = None,
                     chord_xy: np.ndarray | None = None) -> JackHouse:
    """Pinion and guide points of the jack house.

    Parameters
    ----------
    jacking, guides : parameters.
    z_hull : float
        Hull centroid height [m] (eq. 5.2).
    h_hull : float
        Hull height [m]; keel at ``z_hull − h_hull/2``.
    b_bay : float, optional
        Chord spacing [m]; chords from `salacia.leg.truss.chord_positions` unless ``chord_xy`` is given.
    chord_xy : (3, 2) array, optional
        Chord (x, y) [m] (e.g. from the leg geometry).
    """
    if chord_xy is None:
        if b_bay is None:
            raise ValueError("give b_bay or chord_xy")
        chord_xy = chord_positions(b_bay)
    chord_xy = np.asarray(chord_xy, dtype=float)
    if chord_xy.shape != (N_CHORDS, 2):
        raise ValueError(f"chord_xy has shape {chord_xy.shape}; expected (3, 2)")
    _check("h_hull", h_hull, 0.0, lo_open=True, unit="m")
    z_keel = z_hull - 0.5 * h_hull
    n_l = jacking.n_levels
    c, lv, sd = np.meshgrid(np.arange(N_CHORDS), np.arange(n_l), np.arange(2), indexing="ij")
    pinion_chord, pinion_level, pinion_side = (a.ravel().astype(np.int64) for a in (c, lv, sd))
    pinion_z0 = z_keel + np.asarray(jacking.level_heights)[pinion_level]
    pinion_r = np.column_stack((chord_xy[pinion_chord], pinion_z0 - z_hull))
    gl, gc = np.meshgrid(np.arange(2), np.arange(N_CHORDS), indexing="ij")
    guide_level, guide_chord = gl.ravel().astype(np.int64), gc.ravel().astype(np.int64)
    guide_z0 = z_keel + np.array([guides.lower_height, guides.upper_height])[guide_level]
    guide_r = np.column_stack((chord_xy[guide_chord], guide_z0 - z_hull))
    return JackHouse(chord_xy=chord_xy, z_hull=float(z_hull), z_keel=float(z_keel),
                     pinion_chord=pinion_chord, pinion_level=pinion_level.astype(np.int64),
                     pinion_side=pinion_side.astype(np.int64), pinion_r=pinion_r,
                     pinion_z0=pinion_z0, guide_chord=guide_chord, guide_level=guide_level,
                     guide_r=guide_r, guide_z0=guide_z0,
                     z_moment_reference=float(z_keel + guides.lower_height))


# --------------------------------------------------------------------------- kernels


@_jitable
def drivetrain_torques(theta_p, omega_p, theta_r, omega_r, k_g, c_g, n_g):
    """Gearbox torque on the pinion τ_g = k_g(θ_r/n_g − θ_p) + c_g(ω_r/n_g − ω_p) [N m].

    Parameters
    ----------
    theta_p, omega_p : (n_p,) arrays
        Pinion angle [rad] and speed [rad/s] (positive lowering).
    theta_r, omega_r : (n_p,) arrays
        Rotor angle [rad] and speed [rad/s] (mechanical).
    k_g, c_g : float or (n_p,)
        Gearbox stiffness [N m/rad] and damping [N m s/rad] at the pinion side.
    n_g : float
        Gear ratio.
    """
    return k_g * (theta_r / n_g - theta_p) + c_g * (omega_r / n_g - omega_p)


#: pinion speed below which the gear-tooth friction fades to zero [rad/s]
#: (`gear_friction_torque`): 1 % of the pinion speed at 0.6 m/min (0.029 rad/s)
GEAR_FRICTION_SMOOTHING_SPEED = 2.9e-4


@_jitable
def gear_friction_torque(tau_mesh, omega_p, eta_gear, omega_smooth):
    """Tooth friction of the gearbox on each pinion [N m], opposing its rotation and
    proportional to the load it transmits: ``−(1 − η_g) |τ_mesh| tanh(ω_p/ω_ε)`` with
    ``τ_mesh = r_p (1 + ∂w/∂s) F_rack`` the rack's torque on the pinion.  Lowering a
    hanging leg at steady speed (the load overhauls the drive) then needs η_g × the
    holding torque at the gearbox, raising it (2 − η_g) ≈ 1/η_g ×; 0 for η_g = 1."""
    return -(1.0 - eta_gear) * np.abs(tau_mesh) * np.tanh(omega_p / omega_smooth)


@_jitable
def drivetrain_accelerations(tau_g, F_rack, tau_m, r_p, J_p, J_r, n_g, rack_slope=0.0, tau_guides=0.0,
                             tau_friction=0.0, tau_loss=0.0):
    """Pinion and rotor angular accelerations [rad/s²] (docs/theory/jack-house.md).

    ``J_p θ̈_p = τ_g + r_p (1 + ∂w/∂s) F_rack + τ_guides + τ_friction``,
    ``J_r θ̈_r = τ_m + τ_loss − τ_g/n_g``; ``F_rack`` [N] the upward force of the pinion
    on the rack, ``tau_m`` [N m] the machine torque (positive drives lowering).
    ``rack_slope`` (`rack_slope`) and ``tau_guides`` [N m] (the guides' share,
    `guide_slope`) make the mesh torque exact for the moving contact point
    (docs/architecture.md); both 0 give the textbook ``τ_g + r_p F``.  Losses:
    ``tau_friction`` the gear-tooth friction on the pinion (`gear_friction_torque`),
    ``tau_loss`` the machine's shaft loss torque on the rotor
    (`salacia.drives.machine.shaft_loss_torque`), both signed.
    """
    alpha_p = (tau_g + r_p * (1.0 + rack_slope) * F_rack + tau_guides + tau_friction) / J_p
    alpha_r = (tau_m + tau_loss - tau_g / n_g) / J_r
    return alpha_p, alpha_r


def locate(chord_node_z, chord_of_contact, s):
    """Bracketing chord nodes of material coordinates ``s`` (vectorised, never raises).

    Parameters
    ----------
    chord_node_z : (3, n_cn) array
        Reference z of each chord's nodes [m], ascending along each row.
    chord_of_contact : (k,) int array
        Chord of each contact.
    s : (k,) array
        Material (reference) coordinate of each contact [m].

    Returns
    -------
    col_lo, col_hi : (k,) int arrays
        Column (position along the chord, into ``chord_nodes``) of the nodes below and
        above ``s``; ``col_hi = col_lo + 1``.
    w_hi : (k,) array
        Linear weight of the upper node (eq. 2.16, linear mapping), in [0, 1].
    outside : (k,) bool array
        ``s`` beyond the chord's ends (clamped to the end node).
    """
    n_cn = chord_node_z.shape[1]
    i_lo, i_hi, w_hi = _bracket(chord_node_z, chord_of_contact, s)
    outside = (s < chord_node_z[chord_of_contact, 0]) | (s > chord_node_z[chord_of_contact, n_cn - 1])
    return i_lo - chord_of_contact * n_cn, i_hi - chord_of_contact * n_cn, w_hi, outside


def deadzone_force(x, x_dot, k, c, half_gap):
    """Gap-element force: spring beyond ``±half_gap``, damping only in contact, never pulling.

    ``max(0, k(x − g) + c ẋ)`` for x > g, ``min(0, k(x + g) + c ẋ)`` for x < −g, 0 between.

    Parameters
    ----------
    x, x_dot : (k,) arrays
        Gap coordinate [m] and its rate [m/s].
    k : float or (k,) array
        Stiffness [N/m].
    c : float
        Damping [N s/m].
    half_gap : float
        Half the dead zone [m] (b/2 for the mesh, the clearance per side for guides).

    Returns
    -------
    force : (k,) array
        Force [N] in the direction of +x.
    state : (k,) int array
        +1, 0, −1: beyond +g, in the gap, beyond −g.
    """
    n = x.shape[0]
    k_arr = k * np.ones(n)  # a float or (k,) stiffness
    force = np.empty(n)
    state = np.empty(n, dtype=np.int64)
    for i in range(n):
        force[i], state[i] = _deadzone(x[i], x_dot[i], k_arr[i], c, half_gap)
    return force, state


@_jitable
def _deadzone(x, x_dot, k, c, half_gap):
    """`deadzone_force` of one gap (floats): (force [N], state)."""
    if x > half_gap:
        return max(k * (x - half_gap) + c * x_dot, 0.0), 1
    if x < -half_gap:
        return min(k * (x + half_gap) + c * x_dot, 0.0), -1
    return 0.0, 0


@_jitable
def _bracket(chord_node_z, chords, s):
    """Flat indices (into ``chord_node_z.ravel()``) of the chord nodes below/above the
    material coordinates ``s`` of contacts on ``chords``, and the upper node's linear
    weight (eq. 2.16); ``s`` beyond a chord's ends is clamped to its end element.
    A loop over the contacts, each a binary search in its chord's nodes (the right-hand
    side calls it four times per evaluation; no temporaries)."""
    n_cn = chord_node_z.shape[1]
    n = s.shape[0]
    i_lo = np.empty(n, dtype=np.int64)
    w_hi = np.empty(n)
    for c in range(n):
        ch = chords[c]
        z = chord_node_z[ch]
        s_c = min(max(s[c], z[0]), z[n_cn - 1])
        col_hi = min(max(np.searchsorted(z, s_c, side="right"), 1), n_cn - 1)
        i_lo[c] = ch * n_cn + col_hi - 1
        w_hi[c] = min(max((s_c - z[col_hi - 1]) / (z[col_hi] - z[col_hi - 1]), 0.0), 1.0)
    return i_lo, i_lo + 1, w_hi


@_jitable
def _gaps(leg_x, hull_x, angle_p, nodes_flat, i_lo, i_hi, w_hi, j_lo, j_hi, v_hi, pinion_r, guide_r, r_p):
    """Mesh displacement δ = w_hull(P) − r_p θ_p − w_rack(s) of every pinion and the guide gaps
    (leg − hull at each guide point, x and y), linear in (leg_x, hull_x, angle_p): with the
    displacements and θ_p they are the gaps, with the velocities and ω_p their rates.
    Brackets ``i_*``/``j_*`` and weights from `_bracket`; hull points u = u_hull + θ_hull × r."""
    n_p = i_lo.shape[0]
    n_gp = j_lo.shape[0]
    delta = np.empty(n_p)
    for c in range(n_p):
        w = w_hi[c]
        w_rack = (1.0 - w) * leg_x[nodes_flat[i_lo[c]], 2] + w * leg_x[nodes_flat[i_hi[c]], 2]
        w_p = hull_x[2] + hull_x[3] * pinion_r[c, 1] - hull_x[4] * pinion_r[c, 0]
        delta[c] = w_p - r_p * angle_p[c] - w_rack
    d_x = np.empty(n_gp)
    d_y = np.empty(n_gp)
    for g in range(n_gp):
        v = v_hi[g]
        m_lo, m_hi = nodes_flat[j_lo[g]], nodes_flat[j_hi[g]]
        gx, gy, gz = guide_r[g, 0], guide_r[g, 1], guide_r[g, 2]
        d_x[g] = ((1.0 - v) * leg_x[m_lo, 0] + v * leg_x[m_hi, 0]) - (hull_x[0] + hull_x[4] * gz - hull_x[5] * gy)
        d_y[g] = ((1.0 - v) * leg_x[m_lo, 1] + v * leg_x[m_hi, 1]) - (hull_x[1] + hull_x[5] * gx - hull_x[3] * gz)
    return delta, d_x, d_y


def contact_gaps(leg_q, hull_q, theta_p, arrays):
    """(δ (n_p,), d_x (n_gp,), d_y (n_gp,)) [m] of `interface_forces` at a state
    (``arrays``: the jack house's `InterfaceArrays`; its contact laws are not used)."""
    a = arrays
    nodes_flat = np.asarray(a.chord_nodes).ravel()
    i_lo, i_hi, w_hi = _bracket(a.chord_node_z, a.pinion_chord, a.pinion_z0 + a.r_p * theta_p)
    j_lo, j_hi, v_hi = _bracket(a.chord_node_z, a.guide_chord, a.guide_z0 + a.r_p * np.mean(theta_p))
    return _gaps(leg_q, hull_q, theta_p, nodes_flat, i_lo, i_hi, w_hi, j_lo, j_hi, v_hi, a.pinion_r,
                 a.guide_r, a.r_p)


@_jitable
def interface_forces(leg_q, leg_v, hull_q, hull_v, theta_p, omega_p, arrays):
    """All leg-and-hull interface forces of one leg (module docstring).

    Parameters
    ----------
    leg_q, leg_v : (n_nodes, 6) arrays
        Leg nodal displacements / velocities (u, v, w, θx, θy, θz) from the reference
        geometry [m, rad; m/s, rad/s].
    hull_q, hull_v : (6,) arrays
        Hull centroid displacement / velocity (surge, sway, heave, roll, pitch, yaw).
    theta_p, omega_p : (n_p,) arrays
        Pinion angles [rad] and speeds [rad/s], positive lowering.
    arrays : InterfaceArrays
        The jack house's contact geometry and laws (`interface_arrays`).

    Returns
    -------
    f_leg : (n_nodes, 6) array
        Generalised forces on the leg nodes [N] (translations only).
    f_hull : (6,) array
        Force and moment on the hull about its centroid [N, N m].
    F_rack : (n_p,) array
        Force of each pinion on its rack [N], +z up.
    F_guide : (2, 3, 2) array
        Guide forces on the leg [N] (guide, chord, x/y).
    contact_state : (n_p,) int array
        +1 (pinion pushes the rack up), 0 (backlash), −1 (pushes it down).
    """
    # numba.njit compiles it (its helpers are register_jitable); loops over the contacts
    chord_nodes, chord_node_z, r_p = arrays.chord_nodes, arrays.chord_node_z, arrays.r_p
    pinion_chord, pinion_r, pinion_z0 = arrays.pinion_chord, arrays.pinion_r, arrays.pinion_z0
    guide_chord, guide_r, guide_z0 = arrays.guide_chord, arrays.guide_r, arrays.guide_z0
    k_mesh, eps_mesh, n_teeth = arrays.k_mesh, arrays.eps_mesh, arrays.n_teeth
    c_mesh, backlash = arrays.c_mesh, arrays.backlash
    k_guide, c_guide, clearance = arrays.k_guide, arrays.c_guide, arrays.clearance
    n_nodes = leg_q.shape[0]
    n_p = theta_p.shape[0]
    n_gp = guide_chord.shape[0]
    nodes_flat = chord_nodes.ravel()

    # ---- pinions: contact at s_p = z_P0 + r_p θ_p (linear mapping, eq. 2.16)
    i_lo, i_hi, w_hi = _bracket(chord_node_z, pinion_chord, pinion_z0 + r_p * theta_p)
    j_lo, j_hi, v_hi = _bracket(chord_node_z, guide_chord, guide_z0 + r_p * np.mean(theta_p))
    delta, d_x, d_y = _gaps(leg_q, hull_q, theta_p, nodes_flat, i_lo, i_hi, w_hi, j_lo, j_hi, v_hi,
                            pinion_r, guide_r, r_p)
    delta_dot, dd_x, dd_y = _gaps(leg_v, hull_v, omega_p, nodes_flat, i_lo, i_hi, w_hi, j_lo, j_hi, v_hi,
                                  pinion_r, guide_r, r_p)
    f_leg = np.zeros((n_nodes, 6))
    f_hull = np.zeros(6)
    F_rack = np.empty(n_p)
    contact_state = np.empty(n_p, dtype=np.int64)
    half_b = 0.5 * backlash
    for c in range(n_p):
        k_m = k_mesh * (1.0 + eps_mesh * math.cos(n_teeth * theta_p[c]))
        F, contact_state[c] = _deadzone(delta[c], delta_dot[c], k_m, c_mesh, half_b)
        F_rack[c] = F
        # the rack's load on the bracketing chord nodes with the same weights; the reaction
        # on the hull -F at the pinion, M = r × (-F)
        f_leg[nodes_flat[i_lo[c]], 2] += (1.0 - w_hi[c]) * F
        f_leg[nodes_flat[i_hi[c]], 2] += w_hi[c] * F
        f_hull[2] -= F
        f_hull[3] -= pinion_r[c, 1] * F
        f_hull[4] += pinion_r[c, 0] * F

    # ---- guides: contact at s_g = z_G0 + r_p mean(θ_p); the force on the leg opposes the
    # gap coordinate (leg relative to hull)
    F_guide = np.empty((n_gp, 2))
    for g in range(n_gp):
        F_x = -_deadzone(d_x[g], dd_x[g], k_guide, c_guide, clearance)[0]
        F_y = -_deadzone(d_y[g], dd_y[g], k_guide, c_guide, clearance)[0]
        F_guide[g, 0] = F_x
        F_guide[g, 1] = F_y
        m_lo, m_hi, v = nodes_flat[j_lo[g]], nodes_flat[j_hi[g]], v_hi[g]
        f_leg[m_lo, 0] += (1.0 - v) * F_x
        f_leg[m_hi, 0] += v * F_x
        f_leg[m_lo, 1] += (1.0 - v) * F_y
        f_leg[m_hi, 1] += v * F_y
        gx, gy, gz = guide_r[g, 0], guide_r[g, 1], guide_r[g, 2]
        f_hull[0] -= F_x
        f_hull[1] -= F_y
        f_hull[3] += gz * F_y
        f_hull[4] -= gz * F_x
        f_hull[5] += gy * F_x - gx * F_y
    return f_leg, f_hull, F_rack, F_guide.reshape((2, n_gp // 2, 2)), contact_state


@_jitable
def rack_slope(leg_q, theta_p, arrays):
    """Slope ∂w_rack/∂s of each pinion's rack at its contact point [-] (vectorised, njit-able).

    The contact point s = z_P0 + r_p θ_p moves with the pinion, so the exact generalised
    force of the mesh on the pinion is ``r_p (1 + ∂w_rack/∂s) F_rack`` (from
    δ = w_hull(P) − r_p θ_p − w_rack(s(θ_p))); `interface_forces` leaves the slope out
    (the chord strain, ~1e-4).  With it the undamped interface is exactly conservative
    (tests/test_triton.py energy test).  Linear interpolation between the bracketing
    chord nodes (eq. 2.16) gives the element's constant slope.  ``arrays``: `InterfaceArrays`.
    """
    a = arrays
    i_lo, i_hi, _ = _bracket(a.chord_node_z, a.pinion_chord, a.pinion_z0 + a.r_p * theta_p)
    nodes_flat = a.chord_nodes.ravel()
    z_flat = a.chord_node_z.ravel()
    return (leg_q[nodes_flat[i_hi], 2] - leg_q[nodes_flat[i_lo], 2]) / (z_flat[i_hi] - z_flat[i_lo])


@_jitable
def guide_slope(leg_q, theta_p, arrays):
    """Slopes ∂u/∂s, ∂v/∂s of the chords at the guide contact points (n_gp, 2) [-] (njit-able).

    The guide contact point s_g = z_G0 + r_p mean(θ_p) moves with the pinions, so the
    guides' generalised force on each pinion is ``r_p/n_p Σ_g (F_x ∂u/∂s + F_y ∂v/∂s)``
    (F_guide on the leg); with it (and `rack_slope`) the undamped interface is exactly
    conservative.  Linear interpolation between the bracketing chord nodes (eq. 2.16).
    ``arrays``: `InterfaceArrays`.
    """
    a = arrays
    i_lo, i_hi, _ = _bracket(a.chord_node_z, a.guide_chord, a.guide_z0 + a.r_p * np.mean(theta_p))
    nodes_flat = a.chord_nodes.ravel()
    z_flat = a.chord_node_z.ravel()
    dz = z_flat[i_hi] - z_flat[i_lo]
    out = np.empty((a.guide_chord.shape[0], 2))
    out[:, 0] = (leg_q[nodes_flat[i_hi], 0] - leg_q[nodes_flat[i_lo], 0]) / dz
    out[:, 1] = (leg_q[nodes_flat[i_hi], 1] - leg_q[nodes_flat[i_lo], 1]) / dz
    return out


InterfaceArrays = namedtuple("InterfaceArrays", [
    "chord_nodes", "chord_node_z", "pinion_chord", "pinion_r", "pinion_z0", "guide_chord", "guide_r",
    "guide_z0", "r_p", "k_mesh", "eps_mesh", "n_teeth", "c_mesh", "backlash", "k_guide", "c_guide",
    "clearance"])
InterfaceArrays.__doc__ = """The compiled arguments of `interface_forces`, `contact_gaps`,
`rack_slope` and `guide_slope` for one jack house (SI units; a numba namedtuple, read by
name), built by `interface_arrays`.

- ``chord_nodes``: (3, n_cn) int array, node index of each chord's nodes, ascending reference z
- ``chord_node_z``: (3, n_cn) array, their reference z [m]
- ``pinion_chord``, ``pinion_r``, ``pinion_z0``: (n_p,), (n_p, 3), (n_p,) from `JackHouse`
- ``guide_chord``, ``guide_r``, ``guide_z0``: (n_gp,), (n_gp, 3), (n_gp,) from `JackHouse`
  (n_gp = 2 × 3)
- ``r_p``, ``k_mesh``, ``eps_mesh``, ``n_teeth``, ``c_mesh``, ``backlash``: pitch radius [m],
  mean mesh stiffness [N/m], its variation ε [-], teeth [-], mesh damping [N s/m], total
  backlash [m]
- ``k_guide``, ``c_guide``, ``clearance``: guide stiffness [N/m], damping [N s/m], clearance
  per side [m]
"""


def interface_arrays(jacking: JackingParameters, guides: GuideParameters, house: JackHouse,
                     chord_nodes, chord_node_z) -> InterfaceArrays:
    """The jack house's `InterfaceArrays` from its parameters and the leg's chord nodes."""
    chord_nodes = np.ascontiguousarray(chord_nodes, dtype=np.int64)
    chord_node_z = np.ascontiguousarray(chord_node_z, dtype=float)
    if chord_nodes.shape != chord_node_z.shape or chord_nodes.shape[0] != N_CHORDS:
        raise ValueError(f"chord_nodes {chord_nodes.shape} and chord_node_z {chord_node_z.shape} "
                         "must both be (3, n_chord_nodes)")
    if chord_nodes.shape[1] < 2 or np.any(np.diff(chord_node_z, axis=1) <= 0.0):
        raise ValueError("chord_node_z must be strictly ascending along each chord (>= 2 nodes)")
    return InterfaceArrays(
        chord_nodes=chord_nodes, chord_node_z=chord_node_z, pinion_chord=house.pinion_chord,
        pinion_r=np.ascontiguousarray(house.pinion_r), pinion_z0=house.pinion_z0,
        guide_chord=house.guide_chord, guide_r=np.ascontiguousarray(house.guide_r), guide_z0=house.guide_z0,
        r_p=float(jacking.r_pinion), k_mesh=float(jacking.k_mesh), eps_mesh=float(jacking.eps_mesh),
        n_teeth=float(jacking.n_teeth), c_mesh=float(jacking.c_mesh), backlash=float(jacking.backlash),
        k_guide=float(guides.k_guide), c_guide=float(guides.c_guide), clearance=float(guides.clearance))


# --------------------------------------------------------------------------- outputs


@_jitable
def leg_moment_kernel(F_rack, F_guide, pinion_xy, guide_dz):
    """Jacking and guide couples on the leg about the x and y axes [N m] at one instant.

    ``F_rack`` (n_p,) pinion forces on the racks [N], +z up; ``F_guide`` (n_gp, 2) guide
    forces on the leg [N] (x, y); ``pinion_xy`` (n_p, 2) each pinion's chord position
    about the leg axis [m]; ``guide_dz`` (n_gp,) each guide point's height above the
    moment reference (the lower guide) [m].  Returns ``m_jacking``, ``m_guides`` (2,)
    (roll, pitch): the vertical pinion forces about the leg axis, the horizontal guide
    forces about the lower guide.
    """
    m_jacking = np.empty(2)
    m_jacking[0] = np.sum(F_rack * pinion_xy[:, 1])
    m_jacking[1] = -np.sum(F_rack * pinion_xy[:, 0])
    m_guides = np.empty(2)
    m_guides[0] = -np.sum(guide_dz * F_guide[:, 1])
    m_guides[1] = np.sum(guide_dz * F_guide[:, 0])
    return m_jacking, m_guides


def moment_arms(house: JackHouse):
    """(pinion_xy (n_p, 2), guide_dz (n_gp,)) [m] of `leg_moment_kernel` for ``house``: the
    pinions' chord positions about the leg's axis (the chords' centroid), wherever the leg
    stands on the hull."""
    axis = np.mean(house.chord_xy, axis=0)
    return (np.ascontiguousarray(house.chord_xy[house.pinion_chord] - axis, dtype=float),
            np.ascontiguousarray(house.guide_z0 - house.z_moment_reference, dtype=float))


def leg_moments(F_rack, F_guide, house: JackHouse):
    """Jacking and guide couples on the leg about the x and y axes [N m] (module docstring).

    ``F_rack`` (n_p,) pinion forces on the racks [N], +z up; ``F_guide`` (2, 3, 2) guide
    forces on the leg [N].  Returns ``m_jacking``, ``m_guides`` (2,) (roll, pitch):
    vertical pinion forces about the leg axis; horizontal guide forces about the lower
    guide's height (`leg_moment_kernel`).
    """
    pinion_xy, guide_dz = moment_arms(house)
    return leg_moment_kernel(np.asarray(F_rack, dtype=float), np.asarray(F_guide, dtype=float).reshape(-1, 2),
                             pinion_xy, guide_dz)


def count_contact_transitions(state_before, state_after):
    """Contact losses and regains between two samples of ``contact_state``, per pinion.

    A loss: in contact before, not in the same contact after; a regain: in contact after,
    not in the same contact before (a flip +1 → −1 between samples counts as both).
    Arrays of any shape; with ``states[:-1], states[1:]`` of a ``(n_t, n_p)`` history, sum
    over axis 0 for counts per pinion.

    Returns
    -------
    losses, regains : int arrays shaped like the inputs
    """
    a = np.asarray(state_before)
    b = np.asarray(state_after)
    changed = a != b
    return (changed & (a != 0)).astype(np.int64), (changed & (b != 0)).astype(np.int64)


class JackHouseError(ValueError):
    """A contact point has left the leg's rack (the leg ran out of the jack house)."""


def check_jack_house(theta_p, house: JackHouse, jacking: JackingParameters, chord_node_z,
                     t: float = float("nan")) -> None:
    """Raise `JackHouseError` if a pinion or guide contact lies beyond a chord's end nodes.

    The right-hand side clamps such contacts to the end node and carries on; the
    integrator calls this after each accepted step (or at output samples).
    """
    theta_p = np.asarray(theta_p, dtype=float)
    chord_node_z = np.asarray(chord_node_z, dtype=float)
    s_p = house.pinion_z0 + jacking.r_pinion * theta_p
    s_g = house.guide_z0 + jacking.r_pinion * np.mean(theta_p)
    for kind, chords, s in (("pinion", house.pinion_chord, s_p), ("guide point", house.guide_chord, s_g)):
        _, _, _, outside = locate(chord_node_z, chords, s)
        if np.any(outside):
            k = int(np.flatnonzero(outside)[0])
            c = int(chords[k])
            raise JackHouseError(
                f"leg has run out of the jack house at t={t:.6g} s: {kind} {k} (chord {'ABC'[c]}) "
                f"meshes material coordinate s={s[k]:.4f} m, outside the chord's nodes "
                f"[{chord_node_z[c, 0]:.4f}, {chord_node_z[c, -1]:.4f}] m "
                f"({int(np.count_nonzero(outside))} contact(s) outside)")
