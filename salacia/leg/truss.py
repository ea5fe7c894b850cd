"""Finite-element model of the triangular truss leg and its spudcan (thesis 2.3-2.7, 5.2.3, App. A).

Three chords A, B, C (indices 0, 1, 2) at 90°, 210° and 330° around the leg axis
(x = y = 0) on a circle of radius ``b_bay/√3``; horizontal braces at every bay level and
one diagonal per face per bay, alternating direction bay by bay ("sideways K", ISO
19905-1).  Every member is a 3D two-node Timoshenko beam (12 DOF); the rigid spudcan is
one node on the leg axis with the lumped mass of a cylinder, tied to the three bottom
chord nodes by stiff massless link elements.

Layers, one place each (style: OpenSees ``ElasticTimoshenkoBeam3d``, SubDyn):

- `local_element_matrices`: the (m, 12, 12) local stiffness and mass of all elements at
  once, written term by term (eq. 2.7/A.26; Przemieniecki 1968 for the consistent
  Timoshenko mass, whose integrand is eq. A.33);
- `element_rotations`: the (m, 3, 3) direction cosines Λ (eq. 2.19-2.20);
- `frame_matrices`: transformation R^T Y R (eq. 2.17) by einsum and COO assembly (2.7.1).

DOF order per node: ``(u, v, w, θx, θy, θz)``; global DOF of node ``n``, component
``d``: ``6 n + d``.  SI units throughout: m, kg, N, Pa, rad, s.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

logger = logging.getLogger(__name__)

__all__ = [
    "SectionProperties",
    "section_properties",
    "LegParameters",
    "LegGeometry",
    "ElementSections",
    "build_leg_geometry",
    "default_z_chord_bottom",
    "element_sections",
    "local_element_matrices",
    "element_rotations",
    "frame_matrices",
    "leg_matrices",
    "local_geometric_stiffness",
    "geometric_stiffness_matrix",
    "buckling_load_factors",
    "spudcan_mass_matrix",
    "gravity_load",
    "leg_mass",
    "buoyancy_load",
    "Modes",
    "eigen_analysis",
    "rayleigh_coefficients",
    "first_two_distinct_frequencies",
    "axial_force_kernel",
    "chord_buckling_load",
    "N_DOF_NODE",
    "CHORD_ANGLES",
    "chord_positions",
]

N_DOF_NODE = 6
"""DOF per node: u, v, w, θx, θy, θz."""

CHORD_ANGLES = np.deg2rad([90.0, 210.0, 330.0])
"""Angles of chords A, B, C around the leg axis [rad] (docs/architecture.md)."""

CHORD, HORIZONTAL, DIAGONAL, LINK = 0, 1, 2, 3
"""Element types (results variable ``element_type``)."""

LINK_STIFFNESS_FACTOR = 100.0
"""Default stiffness factor of the spudcan links on the chord section (see `LegParameters`)."""


# --------------------------------------------------------------------------- sections


@dataclass(frozen=True)
class SectionProperties:
    """Hollow circular section (eq. 5.6a-d).

    A [m²] area, A_s [m²] shear area (Cowper 1966), I_y = I_z [m⁴] second moments of
    area, J [m⁴] torsion constant.
    """

    A: float
    A_s: float
    I_y: float
    I_z: float
    J: float


def section_properties(r_outer: float, r_inner: float, nu: float) -> SectionProperties:
    """Section properties of a circular tube, outer radius ``r_outer`` [m], inner ``r_inner`` [m].

    ``r_inner = 0`` gives a solid bar.  ``nu`` is Poisson's ratio, for Cowper's shear
    area A_s = 2(1+ν)/(4+3ν) A (eq. 5.6b, Cowper's thin-walled-tube coefficient, as in
    the thesis; note it is applied to solid bars too, where Cowper's exact value is
    6(1+ν)/(7+6ν)).
    """
    if not (r_outer > 0.0 and math.isfinite(r_outer)):
        raise ValueError(f"r_outer = {r_outer!r} m: allowed (0, inf)")
    if not (0.0 <= r_inner < r_outer):
        raise ValueError(f"r_inner = {r_inner!r} m: allowed [0, r_outer = {r_outer}) m")
    if not (0.0 <= nu < 0.5):
        raise ValueError(f"nu = {nu!r}: allowed [0, 0.5)")
    A = math.pi * (r_outer**2 - r_inner**2)                      # eq. 5.6a
    A_s = 2.0 * (1.0 + nu) / (4.0 + 3.0 * nu) * A                # eq. 5.6b
    I = math.pi / 4.0 * (r_outer**4 - r_inner**4)                # eq. 5.6c
    J = math.pi / 2.0 * (r_outer**4 - r_inner**4)                # eq. 5.6d
    return SectionProperties(A=A, A_s=A_s, I_y=I, I_z=I, J=J)


# --------------------------------------------------------------------------- parameters


@dataclass(frozen=True)
class LegParameters:
    """Leg, spudcan and FE switches (thesis Tables 5.3-5.5; config [leg] and [simulation]).

    Field names are the ``[leg]`` keys' (``youngs_modulus`` = youngsModulus E, ``poisson_ratio``
    ν, ``density`` ρ, ``chord_outer_radius`` ...).  Lengths in m, E in Pa, density in
    kg/m³, masses in kg.

    ``link_stiffness_factor``: the spudcan is rigid (thesis 5.2.3); its links to the
    three bottom chord nodes carry the chord section with E × this factor and no mass.
    The spudcan's large polar inertia (m r²/2 = 9.6e6 kg m²) twists the leg through the
    links' bending, so the twist mode is the one that feels their compliance: measured
    on the default leg, factor 1 / 10 / 100 / 1e5 give a twist frequency 28 % / 4.9 % /
    0.55 % / 0 below the rigid limit, and a highest leg frequency of 0.41 / 0.76 / 2.3 /
    73 kHz.  100 keeps the twist within 1 % of a rigid spudcan while the highest
    frequency stays far below the stability limit of an explicit step at the 40 µs
    controller sample (≈ 11 kHz) and cond(K + K_support) grows by ~30× only (tests).
    """

    n_bay: int = 15
    h_bay: float = 5.0
    b_bay: float = 9.0
    chord_subdivisions: int = 1
    spudcan_radius: float = 8.0
    spudcan_height: float = 2.5
    spudcan_mass: float = 3.0e5
    spudcan_clearance: float = 1.4
    youngs_modulus: float = 210e9
    poisson_ratio: float = 0.3
    density: float = 7900.0
    chord_outer_radius: float = 0.300
    chord_inner_radius: float = 0.225
    brace_outer_radius: float = 0.150
    brace_inner_radius: float = 0.115
    buoyancy: str = "none"
    mass: str = "consistent"
    rotary_inertia: bool = True
    shear: bool = True
    link_stiffness_factor: float = LINK_STIFFNESS_FACTOR

    def __post_init__(self):
        def positive(name):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"LegParameters.{name} = {value!r}: allowed (0, inf)")

        for name in ("h_bay", "b_bay", "spudcan_radius", "spudcan_height", "spudcan_mass", "youngs_modulus",
                     "density", "chord_outer_radius", "brace_outer_radius", "link_stiffness_factor"):
            positive(name)
        if not (isinstance(self.n_bay, int) and self.n_bay >= 1):
            raise ValueError(f"LegParameters.n_bay = {self.n_bay!r}: allowed integer >= 1")
        if not (isinstance(self.chord_subdivisions, int) and self.chord_subdivisions >= 1):
            raise ValueError(f"LegParameters.chord_subdivisions = {self.chord_subdivisions!r}: "
                             "allowed integer >= 1")
        if not self.spudcan_clearance >= 0.0:
            raise ValueError(f"LegParameters.spudcan_clearance = {self.spudcan_clearance!r}: "
                             "allowed [0, inf)")
        if not (0.0 <= self.poisson_ratio < 0.5):
            raise ValueError(f"LegParameters.poisson_ratio = {self.poisson_ratio!r}: allowed [0, 0.5)")
        for outer, inner in (("chord_outer_radius", "chord_inner_radius"),
                             ("brace_outer_radius", "brace_inner_radius")):
            if not (0.0 <= getattr(self, inner) < getattr(self, outer)):
                raise ValueError(f"LegParameters.{inner} = {getattr(self, inner)!r}: allowed "
                                 f"[0, {outer} = {getattr(self, outer)})")
        if self.buoyancy not in ("none", "flooded", "sealed"):
            raise ValueError(f"LegParameters.buoyancy = {self.buoyancy!r}: allowed none | flooded | sealed")
        if self.mass not in ("consistent", "lumped"):
            raise ValueError(f"LegParameters.mass = {self.mass!r}: allowed consistent | lumped")

    @property
    def G(self) -> float:
        """Shear modulus G = E / 2(1+ν) [Pa] (eq. 5.5)."""
        return self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))

    @property
    def chord_section(self) -> SectionProperties:
        return section_properties(self.chord_outer_radius, self.chord_inner_radius, self.poisson_ratio)

    @property
    def brace_section(self) -> SectionProperties:
        return section_properties(self.brace_outer_radius, self.brace_inner_radius, self.poisson_ratio)

    @classmethod
    def from_config(cls, cfg) -> "LegParameters":
        """From ``cfg.leg`` and the FE switches of ``cfg.simulation`` (a `salacia.config.Config`)."""
        leg, sim = cfg.leg, cfg.simulation
        return cls(
            n_bay=leg.n_bay, h_bay=leg.h_bay, b_bay=leg.b_bay,
            chord_subdivisions=leg.chord_subdivisions,
            spudcan_radius=leg.spudcan_radius, spudcan_height=leg.spudcan_height, spudcan_mass=leg.spudcan_mass,
            spudcan_clearance=leg.spudcan_clearance,
            youngs_modulus=leg.youngs_modulus, poisson_ratio=leg.poisson_ratio, density=leg.density,
            chord_outer_radius=leg.chord_outer_radius, chord_inner_radius=leg.chord_inner_radius,
            brace_outer_radius=leg.brace_outer_radius, brace_inner_radius=leg.brace_inner_radius,
            buoyancy=leg.buoyancy,
            mass="consistent" if sim.use_consistent_mass_method else "lumped",
            rotary_inertia=bool(sim.allow_rotary_inertia), shear=bool(sim.allow_shear),
        )


# --------------------------------------------------------------------------- geometry


@dataclass(frozen=True)
class LegGeometry:
    """Reference geometry of the leg FE model (docs/theory/leg.md).

    Attributes
    ----------
    nodes : (n, 3) reference positions [m]; chord nodes level-major (``3 j + chord``),
        spudcan node last.
    elements : (m, 2) node indices (start, end); chords first, then horizontals,
        diagonals, spudcan links.
    element_type : (m,) 0 chord, 1 horizontal, 2 diagonal, 3 spudcan link.
    element_chord : (m,) chord 0/1/2 of chord members, -1 otherwise.
    node_chord : (n,) chord of a node, -1 for the spudcan node.
    node_level : (n,) index along the chord counting subdivision nodes, -1 for the spudcan.
    spudcan_node : index of the spudcan node.
    chord_nodes : (3, n_chord_nodes) node indices of each chord sorted by z.
    level_nodes : (n_bay + 1, 3) chord node indices at the bay levels (where braces join).
    z_levels : (n_bay + 1,) heights of the bay levels [m].
    z_chord_bottom : height of the bottom chord nodes (top of the spudcan) [m].
    z_spudcan_tip : height of the spudcan tip [m].
    chord_radius : b_bay/√3, distance of the chords from the leg axis [m].
    """

    nodes: np.ndarray
    elements: np.ndarray
    element_type: np.ndarray
    element_chord: np.ndarray
    node_chord: np.ndarray
    node_level: np.ndarray
    spudcan_node: int
    chord_nodes: np.ndarray
    level_nodes: np.ndarray
    z_levels: np.ndarray
    z_chord_bottom: float
    z_spudcan_tip: float
    chord_radius: float

    @property
    def n_nodes(self) -> int:
        return self.nodes.shape[0]

    @property
    def n_elements(self) -> int:
        return self.elements.shape[0]

    @property
    def n_dof(self) -> int:
        return N_DOF_NODE * self.n_nodes

    @property
    def element_length(self) -> np.ndarray:
        """(m,) element lengths [m] (eq. 2.21)."""
        d = self.nodes[self.elements[:, 1]] - self.nodes[self.elements[:, 0]]
        return np.sqrt(np.sum(d * d, axis=1))


def chord_positions(b_bay: float) -> np.ndarray:
    """(3, 2) chord (x, y) [m]: A, B, C at 90°, 210°, 330° (`CHORD_ANGLES`) around the leg
    axis, radius b_bay/√3 (the corners of the equilateral triangle of side ``b_bay``)."""
    r = b_bay / math.sqrt(3.0)
    return np.column_stack((r * np.cos(CHORD_ANGLES), r * np.sin(CHORD_ANGLES)))


def default_z_chord_bottom(params: LegParameters) -> float:
    """Height of the bottom chord nodes [m] at t = 0: spudcan tip ``spudcan_clearance`` above the seabed.

    The spudcan node sits at h/2 + Δz (eq. 5.4); the chords stand on top of the spudcan.
    """
    return params.spudcan_clearance + params.spudcan_height


def build_leg_geometry(params: LegParameters, z_chord_bottom: float | None = None) -> LegGeometry:
    """Nodes and elements of the truss leg with its bottom chord nodes at ``z_chord_bottom`` [m].

    Default ``z_chord_bottom``: `default_z_chord_bottom`.  Face f joins chord f and
    chord (f+1) mod 3 (A-B, B-C, C-A); in bay k its diagonal runs from chord f at level k
    to chord f+1 at level k+1 for even k, and from chord f+1 at level k to chord f at
    level k+1 for odd k (alternating, "sideways K").  Braces join the chords at bay
    levels only; ``chord_subdivisions`` adds chord nodes between them.
    """
    if z_chord_bottom is None:
        z_chord_bottom = default_z_chord_bottom(params)
    z_chord_bottom = float(z_chord_bottom)
    n_bay, n_sub = params.n_bay, params.chord_subdivisions
    n_cn = n_bay * n_sub + 1                       # nodes per chord
    radius = params.b_bay / math.sqrt(3.0)
    xy = chord_positions(params.b_bay)                                            # (3, 2)

    j = np.arange(n_cn)
    z = z_chord_bottom + params.h_bay * j / n_sub
    nodes_chord = np.empty((n_cn, 3, 3))
    nodes_chord[:, :, 0] = xy[None, :, 0]
    nodes_chord[:, :, 1] = xy[None, :, 1]
    nodes_chord[:, :, 2] = z[:, None]
    spudcan = np.array([[0.0, 0.0, z_chord_bottom - 0.5 * params.spudcan_height]])
    nodes = np.vstack([nodes_chord.reshape(-1, 3), spudcan])
    spudcan_node = 3 * n_cn
    chord_nodes = 3 * j[None, :] + np.arange(3)[:, None]                  # (3, n_cn)
    level_nodes = chord_nodes[:, ::n_sub].T.copy()                       # (n_bay+1, 3)

    chord_el = np.stack([chord_nodes[:, :-1], chord_nodes[:, 1:]], axis=-1).reshape(-1, 2)
    chord_of_el = np.repeat(np.arange(3), n_cn - 1)
    face_a, face_b = np.arange(3), (np.arange(3) + 1) % 3
    horiz = np.stack([level_nodes[:, face_a], level_nodes[:, face_b]], axis=-1).reshape(-1, 2)
    k = np.arange(n_bay)[:, None]
    even = (k % 2 == 0)
    lower = np.where(even, level_nodes[:-1][:, face_a], level_nodes[:-1][:, face_b])
    upper = np.where(even, level_nodes[1:][:, face_b], level_nodes[1:][:, face_a])
    diag = np.stack([lower, upper], axis=-1).reshape(-1, 2)
    links = np.stack([np.full(3, spudcan_node), level_nodes[0]], axis=-1)
    elements = np.vstack([chord_el, horiz, diag, links]).astype(np.int64)
    element_type = np.concatenate([np.full(len(chord_el), CHORD), np.full(len(horiz), HORIZONTAL),
                                   np.full(len(diag), DIAGONAL), np.full(3, LINK)]).astype(np.int64)
    element_chord = np.full(len(elements), -1, dtype=np.int64)
    element_chord[:len(chord_el)] = chord_of_el
    node_chord = np.concatenate([np.tile(np.arange(3), n_cn), [-1]]).astype(np.int64)
    node_level = np.concatenate([np.repeat(j, 3), [-1]]).astype(np.int64)
    return LegGeometry(
        nodes=nodes, elements=elements, element_type=element_type, element_chord=element_chord,
        node_chord=node_chord, node_level=node_level, spudcan_node=int(spudcan_node),
        chord_nodes=chord_nodes, level_nodes=level_nodes,
        z_levels=z_chord_bottom + params.h_bay * np.arange(n_bay + 1),
        z_chord_bottom=z_chord_bottom, z_spudcan_tip=z_chord_bottom - params.spudcan_height,
        chord_radius=radius)


@dataclass(frozen=True)
class ElementSections:
    """Per-element material and section arrays, each (m,), SI (E, G [Pa], rho [kg/m³], A, A_s [m²], I [m⁴])."""

    E: np.ndarray
    G: np.ndarray
    rho: np.ndarray
    A: np.ndarray
    A_s: np.ndarray
    I_y: np.ndarray
    I_z: np.ndarray
    J: np.ndarray
    r_outer: np.ndarray
    r_inner: np.ndarray


def element_sections(params: LegParameters, geometry: LegGeometry) -> ElementSections:
    """Section of every element: chord, brace, or the stiff massless spudcan link (chord section, E × factor, ρ = 0)."""
    c, b = params.chord_section, params.brace_section
    is_chord = geometry.element_type == CHORD
    is_link = geometry.element_type == LINK
    chordlike = is_chord | is_link

    def pick(vc, vb):
        return np.where(chordlike, vc, vb).astype(float)

    E = np.where(is_link, params.youngs_modulus * params.link_stiffness_factor, params.youngs_modulus).astype(float)
    G = E / (2.0 * (1.0 + params.poisson_ratio))
    rho = np.where(is_link, 0.0, params.density).astype(float)
    return ElementSections(E=E, G=G, rho=rho, A=pick(c.A, b.A), A_s=pick(c.A_s, b.A_s),
                           I_y=pick(c.I_y, b.I_y), I_z=pick(c.I_z, b.I_z), J=pick(c.J, b.J),
                           r_outer=pick(params.chord_outer_radius, params.brace_outer_radius),
                           r_inner=pick(params.chord_inner_radius, params.brace_inner_radius))


# --------------------------------------------------------------------------- element matrices


def _add_bending_block(X, iv1, ir1, iv2, ir2, k11, k12, k22, k24):
    """Add the symmetric beam-bending pattern of one plane to X (m, 12, 12) at the local DOFs
    (v1, θ1, v2, θ2) = (iv1, ir1, iv2, ir2): [k11, k12, −k11, k12; k12, k22, −k12, k24;
    −k11, −k12, k11, −k12; k12, k24, −k12, k22] — the shape of the bending stiffness (eq. 2.7),
    the rotary inertia (Przemieniecki eq. 11.42) and the geometric stiffness alike."""
    X[:, iv1, iv1] += k11
    X[:, iv2, iv2] += k11
    X[:, iv1, iv2] += -k11
    X[:, iv2, iv1] += -k11
    X[:, iv1, ir1] += k12
    X[:, ir1, iv1] += k12
    X[:, iv1, ir2] += k12
    X[:, ir2, iv1] += k12
    X[:, iv2, ir1] += -k12
    X[:, ir1, iv2] += -k12
    X[:, iv2, ir2] += -k12
    X[:, ir2, iv2] += -k12
    X[:, ir1, ir1] += k22
    X[:, ir2, ir2] += k22
    X[:, ir1, ir2] += k24
    X[:, ir2, ir1] += k24


def local_element_matrices(l, E, G, rho, A, A_s, I_y, I_z, J, consistent, rotary_inertia, shear):
    """Local stiffness and mass of m beam elements, each (m, 12, 12), plain-array kernel.

    Parameters: (m,) arrays ``l`` [m], ``E``, ``G`` [Pa], ``rho`` [kg/m³], ``A``, ``A_s`` [m²],
    ``I_y``, ``I_z``, ``J`` [m⁴]; booleans ``consistent`` (False: lumped), ``rotary_inertia``,
    ``shear``.  Local DOF (u1, v1, w1, θx1, θy1, θz1, u2, ..., θz2); local x along the
    element, v/θz bend in the x-y plane (I_z), w/θy in the x-z plane (I_y).

    Stiffness: Timoshenko beam, eq. 2.7/A.26 with Θ = 12EI/(G A_s l²) (A.14); Θ = 0 when
    ``shear`` is False (Euler-Bernoulli).

    Consistent mass: Przemieniecki (1968) §11.7, the closed form of ρ∫D^T D dV (A.33):
    translational part ρAl/(1+Θ)² [...] and rotary part ρI/(l(1+Θ)²) [...] per bending
    plane; axial ρAl/6 [2 1; 1 2]; torsion ρ(I_y+I_z)l/6 [2 1; 1 2] (the section's polar
    inertia, from v̄ = -zϑ, w̄ = yϑ in A.28, so it is part of the translational integrand
    and kept when ``rotary_inertia`` is False).

    Lumped mass: ρAl/2 on each node's translations (eq. 2.11).  Eq. 2.11 leaves the
    rotational DOFs massless, which makes M singular (no M⁻¹ for the time integration,
    infinite eigenvalues).  So each node also gets the HRZ diagonal scaling (Hinton, Rock &
    Zienkiewicz 1976) of the consistent rotational terms: torsion ρ(I_y+I_z)l/2 and bending
    ρAl³/78 (+ ρIl/2 with ``rotary_inertia``).  Both vanish relative to the translational
    mass under refinement, so lumped and consistent converge to the same frequencies.

    Njit-compatible (no dataclasses, dicts or exceptions).
    """
    m = l.shape[0]
    K = np.zeros((m, 12, 12))
    M = np.zeros((m, 12, 12))
    l2 = l * l
    l3 = l2 * l
    if shear:
        th_z = 12.0 * E * I_z / (G * A_s * l2)            # eq. A.14
        th_y = 12.0 * E * I_y / (G * A_s * l2)
    else:
        th_z = np.zeros(m)
        th_y = np.zeros(m)

    # axial and torsion (eq. 2.7 rows 1, 4)
    ea = E * A / l
    gj = G * J / l
    K[:, 0, 0] = ea
    K[:, 6, 6] = ea
    K[:, 0, 6] = -ea
    K[:, 6, 0] = -ea
    K[:, 3, 3] = gj
    K[:, 9, 9] = gj
    K[:, 3, 9] = -gj
    K[:, 9, 3] = -gj

    # bending, eq. 2.7: plane x-y (v, θz) with sign +1, plane x-z (w, θy) with sign -1 on
    # the v-θ coupling terms (θy = -dw/dx, θz = +dv/dx)
    for (iv1, ir1, iv2, ir2, I, th, s) in ((1, 5, 7, 11, I_z, th_z, 1.0),
                                           (2, 4, 8, 10, I_y, th_y, -1.0)):
        c = E * I / (l3 * (1.0 + th))
        k11 = 12.0 * c
        k12 = s * 6.0 * c * l
        k22 = (4.0 + th) * c * l2
        k24 = (2.0 - th) * c * l2
        _add_bending_block(K, iv1, ir1, iv2, ir2, k11, k12, k22, k24)

        if consistent:
            # translational inertia, Przemieniecki (1968) eq. 11.41
            t = rho * A * l / (1.0 + th) ** 2
            a = t * (13.0 / 35.0 + 7.0 * th / 10.0 + th * th / 3.0)
            b = t * l * (11.0 / 210.0 + 11.0 * th / 120.0 + th * th / 24.0)
            cc = t * (9.0 / 70.0 + 3.0 * th / 10.0 + th * th / 6.0)
            d = t * l * (13.0 / 420.0 + 3.0 * th / 40.0 + th * th / 24.0)
            e = t * l2 * (1.0 / 105.0 + th / 60.0 + th * th / 120.0)
            f = t * l2 * (1.0 / 140.0 + th / 60.0 + th * th / 120.0)
            M[:, iv1, iv1] += a
            M[:, iv2, iv2] += a
            M[:, iv1, iv2] += cc
            M[:, iv2, iv1] += cc
            M[:, iv1, ir1] += s * b
            M[:, ir1, iv1] += s * b
            M[:, iv2, ir2] += -s * b
            M[:, ir2, iv2] += -s * b
            M[:, iv1, ir2] += -s * d
            M[:, ir2, iv1] += -s * d
            M[:, iv2, ir1] += s * d
            M[:, ir1, iv2] += s * d
            M[:, ir1, ir1] += e
            M[:, ir2, ir2] += e
            M[:, ir1, ir2] += -f
            M[:, ir2, ir1] += -f
            if rotary_inertia:
                # rotary inertia, Przemieniecki (1968) eq. 11.42
                r = rho * I / (l * (1.0 + th) ** 2)
                ra = r * 6.0 / 5.0
                rb = r * l * (1.0 / 10.0 - th / 2.0)
                rc = r * l2 * (2.0 / 15.0 + th / 6.0 + th * th / 3.0)
                rd = r * l2 * (-1.0 / 30.0 - th / 6.0 + th * th / 6.0)
                _add_bending_block(M, iv1, ir1, iv2, ir2, ra, s * rb, rc, rd)
        else:
            # lumped: HRZ rotational term ρAl³/78 (+ lumped rotary ρIl/2), see docstring
            rot = rho * A * l3 / 78.0
            if rotary_inertia:
                rot = rot + 0.5 * rho * I * l
            M[:, ir1, ir1] += rot
            M[:, ir2, ir2] += rot

    ip = I_y + I_z
    if consistent:
        ax = rho * A * l / 6.0
        M[:, 0, 0] += 2.0 * ax
        M[:, 6, 6] += 2.0 * ax
        M[:, 0, 6] += ax
        M[:, 6, 0] += ax
        to = rho * ip * l / 6.0
        M[:, 3, 3] += 2.0 * to
        M[:, 9, 9] += 2.0 * to
        M[:, 3, 9] += to
        M[:, 9, 3] += to
    else:
        half = 0.5 * rho * A * l                        # eq. 2.11
        for i in (0, 1, 2, 6, 7, 8):
            M[:, i, i] = half
        M[:, 3, 3] = 0.5 * rho * ip * l
        M[:, 9, 9] = 0.5 * rho * ip * l
    return K, M


def element_rotations(nodes: np.ndarray, elements: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Direction cosines Λ (m, 3, 3) (eq. 2.19; rows e_X, e_Y, e_Z) and lengths l (m,) [m].

    e_X along the element (eq. 2.20).  The cross-section orientation is free for
    axisymmetric sections (thesis 2.7.2); we take e_Y ⟂ global z (horizontal) for every
    member that is not near-vertical, and e_Y = global y projected ⟂ e_X for members within
    ~8° of vertical (|e_X·e_z| > 0.99), so the choice never degenerates.  e_Z = e_X × e_Y.
    """
    d = nodes[elements[:, 1]] - nodes[elements[:, 0]]
    l = np.sqrt(np.sum(d * d, axis=1))
    if np.any(l <= 0.0):
        bad = int(np.flatnonzero(l <= 0.0)[0])
        raise ValueError(f"element {bad} (nodes {elements[bad].tolist()}) has zero length; "
                         "allowed: two distinct nodes")
    ex = d / l[:, None]
    near_vertical = np.abs(ex[:, 2]) > 0.99
    ref = np.where(near_vertical[:, None], np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0]))
    ey = np.cross(ref, ex)                      # ⟂ ref and e_X
    ey = np.where(near_vertical[:, None], ref - np.sum(ref * ex, axis=1)[:, None] * ex, ey)
    ey /= np.linalg.norm(ey, axis=1)[:, None]
    ez = np.cross(ex, ey)
    return np.stack([ex, ey, ez], axis=1), l


def _broadcast(value, m: int, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(m, float(arr))
    if arr.shape != (m,):
        raise ValueError(f"{name}: shape {arr.shape}; allowed a scalar or one value per element ({m},)")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: non-finite values; allowed finite numbers")
    return arr


def frame_matrices(nodes, elements, E, G, rho, A, A_s, I_y, I_z, J, mass: str = "consistent",
                   rotary_inertia: bool = True, shear: bool = True) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """Global stiffness K [N/m, N m/rad] and mass M [kg, kg m²] of a 3D frame of Timoshenko beams.

    Parameters
    ----------
    nodes : (n, 3) node positions [m].
    elements : (m, 2) node indices.
    E, G, rho, A, A_s, I_y, I_z, J : scalar or (m,) — Young's and shear modulus [Pa],
        density [kg/m³], area and shear area [m²], second moments and torsion constant [m⁴].
    mass : "consistent" (A.33, Przemieniecki) or "lumped" (2.11, see `local_element_matrices`).
    rotary_inertia, shear : switches (simulationAllowRotaryInertia, simulationAllowShear).

    Returns
    -------
    K, M : (6n, 6n) `scipy.sparse.csr_matrix`, DOF ``6 node + (u, v, w, θx, θy, θz)``.

    Element matrices are built for all elements at once, rotated with R^T Y R (eq. 2.17)
    by einsum and superposed (2.7.1) through one COO matrix.
    """
    nodes = np.asarray(nodes, dtype=float)
    elements = np.asarray(elements, dtype=np.int64)
    if nodes.ndim != 2 or nodes.shape[1] != 3:
        raise ValueError(f"nodes: shape {nodes.shape}; allowed (n, 3)")
    if elements.ndim != 2 or elements.shape[1] != 2:
        raise ValueError(f"elements: shape {elements.shape}; allowed (m, 2)")
    n, m = nodes.shape[0], elements.shape[0]
    if elements.size and (elements.min() < 0 or elements.max() >= n):
        raise ValueError(f"elements: node indices in [{elements.min()}, {elements.max()}]; "
                         f"allowed [0, {n - 1}]")
    if mass not in ("consistent", "lumped"):
        raise ValueError(f"mass = {mass!r}: allowed consistent | lumped")
    args = {k: _broadcast(v, m, k) for k, v in
            dict(E=E, G=G, rho=rho, A=A, A_s=A_s, I_y=I_y, I_z=I_z, J=J).items()}
    for k in ("E", "G", "A", "I_y", "I_z", "J"):
        if np.any(args[k] <= 0):
            raise ValueError(f"{k}: min {args[k].min()!r}; allowed (0, inf)")
    if np.any(args["rho"] < 0):
        raise ValueError(f"rho: min {args['rho'].min()!r} kg/m^3; allowed [0, inf)")
    if shear and np.any(args["A_s"] <= 0):
        raise ValueError(f"A_s: min {args['A_s'].min()!r} m^2; allowed (0, inf) with shear=True")

    lam, l = element_rotations(nodes, elements)
    K_loc, M_loc = local_element_matrices(l, args["E"], args["G"], args["rho"], args["A"], args["A_s"],
                                          args["I_y"], args["I_z"], args["J"],
                                          mass == "consistent", bool(rotary_inertia), bool(shear))
    R = np.zeros((m, 12, 12))
    for b in range(4):                                 # eq. 2.17c: four Λ blocks
        R[:, 3 * b:3 * b + 3, 3 * b:3 * b + 3] = lam
    K_glob = np.einsum("eji,ejk,ekl->eil", R, K_loc, R)
    M_glob = np.einsum("eji,ejk,ekl->eil", R, M_loc, R)
    dof = (N_DOF_NODE * elements[:, :, None] + np.arange(N_DOF_NODE)).reshape(m, 12)
    rows = np.broadcast_to(dof[:, :, None], (m, 12, 12)).ravel()
    cols = np.broadcast_to(dof[:, None, :], (m, 12, 12)).ravel()
    shape = (N_DOF_NODE * n, N_DOF_NODE * n)
    K = sp.coo_matrix((K_glob.ravel(), (rows, cols)), shape=shape).tocsr()
    M = sp.coo_matrix((M_glob.ravel(), (rows, cols)), shape=shape).tocsr()
    # exact symmetry (einsum round-off is not symmetric to the last bit)
    return ((K + K.T) * 0.5).tocsr(), ((M + M.T) * 0.5).tocsr()


def spudcan_mass_matrix(params: LegParameters) -> np.ndarray:
    """6×6 lumped mass of the rigid spudcan, a solid cylinder (thesis 5.2.3): [kg, kg m²].

    m on the translations, I_xx = I_yy = m(3r² + h²)/12, I_zz = m r²/2 about its centroid.
    """
    m, r, h = params.spudcan_mass, params.spudcan_radius, params.spudcan_height
    i_xx = m * (3.0 * r * r + h * h) / 12.0
    return np.diag([m, m, m, i_xx, i_xx, 0.5 * m * r * r])


def leg_matrices(params: LegParameters, geometry: LegGeometry) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """Stiffness K_s and mass M_s of the leg incl. the spudcan's lumped mass (csr, SI)."""
    s = element_sections(params, geometry)
    K, M = frame_matrices(geometry.nodes, geometry.elements, s.E, s.G, s.rho, s.A, s.A_s,
                          s.I_y, s.I_z, s.J, mass=params.mass,
                          rotary_inertia=params.rotary_inertia, shear=params.shear)
    dofs = N_DOF_NODE * geometry.spudcan_node + np.arange(N_DOF_NODE)
    Ms = sp.coo_matrix((np.diag(spudcan_mass_matrix(params)), (dofs, dofs)), shape=M.shape)
    return K, (M + Ms).tocsr()


# --------------------------------------------------------------------------- geometric stiffness


def local_geometric_stiffness(l, N, A, I_p):
    """Local geometric stiffness K_G (m, 12, 12) of m beam elements under axial force N (m,)
    [N, tension positive], plain-array kernel (same local DOF order as
    `local_element_matrices`).

    The consistent geometric stiffness of the cubic (Euler-Bernoulli) beam, McGuire,
    Gallagher & Ziemian (2000) Matrix Structural Analysis, 2nd ed., eq. 9.19 (Przemieniecki
    1968 §15.4), without the axial terms: per bending plane N/(30 l) [36, 3l, −36, 3l;
    3l, 4l², −3l, −l²; −36, −3l, 36, −3l; 3l, −l², −3l, 4l²] on (v1, θz1, v2, θz2), the
    x-z plane with the signs of θy = −dw/dx; torsion N I_p/(A l) [1, −1; −1, 1] (I_p the
    polar moment of area).  Rigid-body translations carry no energy; a rigid rotation φ
    stores ½ N l φ² (the string term), so a leg hanging under gravity gets its pendulum
    stiffness from the tension below its support.
    """
    m = l.shape[0]
    K = np.zeros((m, 12, 12))
    c = N / (30.0 * l)
    for (iv1, ir1, iv2, ir2, s) in ((1, 5, 7, 11, 1.0), (2, 4, 8, 10, -1.0)):
        k11 = 36.0 * c
        k12 = s * 3.0 * l * c
        k22 = 4.0 * l * l * c
        k24 = -l * l * c
        _add_bending_block(K, iv1, ir1, iv2, ir2, k11, k12, k22, k24)
    kt = N * I_p / (A * l)
    K[:, 3, 3] = kt
    K[:, 9, 9] = kt
    K[:, 3, 9] = -kt
    K[:, 9, 3] = -kt
    return K


def geometric_stiffness_matrix(nodes, elements, N, A, I_p) -> sp.csr_matrix:
    """Global geometric stiffness K_G(N) (6n, 6n) [N/m, N, N m] of a frame whose elements carry
    the axial forces N (m,) [N, tension +] (`local_geometric_stiffness`, rotated R^T k R as
    in `frame_matrices`, eq. 2.17).  Added to K it is the P-Δ (P-δ) linearisation about that
    axial state: compression softens, so that (K + λ K_G) φ = 0 gives the buckling loads
    (`buckling_load_factors`)."""
    nodes = np.asarray(nodes, dtype=float)
    elements = np.asarray(elements, dtype=np.int64)
    m = elements.shape[0]
    lam, l = element_rotations(nodes, elements)
    k_loc = local_geometric_stiffness(l, _broadcast(N, m, "N"), _broadcast(A, m, "A"), _broadcast(I_p, m, "I_p"))
    R = np.zeros((m, 12, 12))
    for b in range(4):
        R[:, 3 * b:3 * b + 3, 3 * b:3 * b + 3] = lam
    k_glob = np.einsum("eji,ejk,ekl->eil", R, k_loc, R)
    dof = (N_DOF_NODE * elements[:, :, None] + np.arange(N_DOF_NODE)).reshape(m, 12)
    rows = np.broadcast_to(dof[:, :, None], (m, 12, 12)).ravel()
    cols = np.broadcast_to(dof[:, None, :], (m, 12, 12)).ravel()
    n = N_DOF_NODE * nodes.shape[0]
    K = sp.coo_matrix((k_glob.ravel(), (rows, cols)), shape=(n, n)).tocsr()
    return ((K + K.T) * 0.5).tocsr()


def buckling_load_factors(K, K_G, free_dofs, n: int = 1) -> np.ndarray:
    """Lowest ``n`` load factors λ > 0 of (K + λ K_G) φ = 0 on the DOFs ``free_dofs`` (the
    others held): the buckling loads are λ × the axial forces K_G was built with (a
    compressive reference state gives positive factors).  Dense, for small models."""
    import scipy.linalg as sla

    f = np.asarray(free_dofs)
    Kf = np.asarray(sp.csr_matrix(K)[f][:, f].todense())
    Gf = np.asarray(sp.csr_matrix(K_G)[f][:, f].todense())
    # K φ = λ (−K_G) φ: generalised symmetric problem with K positive definite
    mu = sla.eigh(-Gf, Kf, eigvals_only=True)             # μ = 1/λ
    lam = 1.0 / mu[mu > 1e-14 * np.max(np.abs(mu))]
    return np.sort(lam)[:n]


# --------------------------------------------------------------------------- loads


def gravity_load(M, g: float) -> np.ndarray:
    """Gravity load f = -g M e_z [N, N m] (e_z: 1 on every translational z DOF).

    Exact for the consistent mass too: M e_z is the consistent nodal load of a uniform
    unit body force along -z (rigid-body translation field), incl. its end moments.
    """
    n_dof = M.shape[0]
    ez = np.zeros(n_dof)
    ez[2::N_DOF_NODE] = 1.0
    return -g * (M @ ez)


def leg_mass(params: LegParameters) -> float:
    """Total mass of the leg [kg]: Σ ρ A l over the members (links massless) + spudcan.

    The one definition of the leg mass (hydrostatics, guide damping, controller inertia,
    the config's draught check): ``leg_mass(LegParameters.from_config(cfg))``.
    """
    geometry = build_leg_geometry(params, 0.0)
    s = element_sections(params, geometry)
    return float(np.sum(s.rho * s.A * geometry.element_length)) + params.spudcan_mass


def buoyancy_load(params: LegParameters, geometry: LegGeometry, z_waterline: float,
                  rho_w: float, g: float) -> np.ndarray:
    """Buoyancy of the submerged leg as a nodal load vector (6n,) [N] (docs/theory/leg.md, ``legBuoyancy``).

    Each member displaces ``A`` (``flooded``: steel area, water inside) or ``π r_outer²``
    (``sealed``: air-filled tube) per metre; the part below the still-water level
    ``z_waterline`` [m] (clipped there) carries an upward load ρ_w g V per metre, mapped
    to its two nodes with linear shape functions (the thesis' load mapping, 2.16,
    linear method).  The spudcan is taken as free-flooding in both modes: its steel
    volume spudcan_mass/ρ_steel acts at its node (below the waterline).  ``none``: zeros.
    Total: ρ_w g V_submerged (Archimedes).
    """
    f = np.zeros(geometry.n_dof)
    if params.buoyancy == "none":
        return f
    s = element_sections(params, geometry)
    member = geometry.element_type != LINK
    if params.buoyancy == "flooded":
        area = s.A
    else:
        area = math.pi * s.r_outer**2
    z1 = geometry.nodes[geometry.elements[:, 0], 2]
    z2 = geometry.nodes[geometry.elements[:, 1], 2]
    l = geometry.element_length
    dz = z2 - z1
    flat = np.abs(dz) < 1e-12 * np.maximum(l, 1.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        t_w = np.clip((z_waterline - z1) / np.where(flat, 1.0, dz), 0.0, 1.0)
    # submerged interval [ta, tb] of the element parameter t ∈ [0, 1]
    ta = np.where(flat, 0.0, np.where(dz > 0, 0.0, t_w))
    tb = np.where(flat, np.where(z1 < z_waterline, 1.0, 0.0), np.where(dz > 0, t_w, 1.0))
    q = np.where(member, rho_w * g * area * l, 0.0)           # N per unit t
    f1 = q * ((tb - ta) - 0.5 * (tb**2 - ta**2))              # ∫ (1 - t) dt
    f2 = q * 0.5 * (tb**2 - ta**2)                            # ∫ t dt
    np.add.at(f, N_DOF_NODE * geometry.elements[:, 0] + 2, f1)
    np.add.at(f, N_DOF_NODE * geometry.elements[:, 1] + 2, f2)
    if geometry.nodes[geometry.spudcan_node, 2] < z_waterline:
        f[N_DOF_NODE * geometry.spudcan_node + 2] += rho_w * g * params.spudcan_mass / params.density
    return f


# --------------------------------------------------------------------------- eigen-analysis


@dataclass(frozen=True)
class Modes:
    """Natural modes of (K + K_support - ω² M) q = 0, ascending.

    frequency_hz (k,) [Hz], omega (k,) [rad/s], shapes (n_dof, k) M-normalised
    (shapesᵀ M shapes = I), descriptions (k,) text, kinds (k,) one of ``rigid``,
    ``twist``, ``surge``, ``sway``, ``heave``, ``bending`` (lateral, oblique), ``local``
    (or ``""`` when no geometry was given).
    """

    frequency_hz: np.ndarray
    omega: np.ndarray
    shapes: np.ndarray
    descriptions: tuple
    kinds: tuple


def _rigid_body_fields(nodes: np.ndarray) -> np.ndarray:
    """(6n, 6) rigid-body displacement fields about the origin: translations x, y, z, rotations x, y, z."""
    n = nodes.shape[0]
    R = np.zeros((n, N_DOF_NODE, 6))
    for d in range(3):
        R[:, d, d] = 1.0
        R[:, 3 + d, 3 + d] = 1.0
    x, y, z = nodes.T
    # rotation about x: (0, -z, y); about y: (z, 0, -x); about z: (-y, x, 0)
    R[:, 1, 3], R[:, 2, 3] = -z, y
    R[:, 0, 4], R[:, 2, 4] = z, -x
    R[:, 0, 5], R[:, 1, 5] = -y, x
    return R.reshape(n * N_DOF_NODE, 6)


def _ordinal(k: int) -> str:
    return f"{k}{'th' if 10 <= k % 100 <= 20 else {1: 'st', 2: 'nd', 3: 'rd'}.get(k % 10, 'th')}"


def _sign_changes(profile: np.ndarray) -> int:
    p = profile[np.abs(profile) > 0.05 * np.max(np.abs(profile))]
    return int(np.sum(np.sign(p[1:]) != np.sign(p[:-1])))


def _classify(shapes, M, geometry: LegGeometry, rigid: np.ndarray):
    """Kinds and descriptions of mode shapes from the chord-section kinematics."""
    n = geometry.n_nodes
    cn = geometry.chord_nodes                                  # (3, nc)
    xy = geometry.nodes[cn[:, 0], :2]                          # (3, 2)
    R = geometry.chord_radius
    tangent = np.stack([-xy[:, 1], xy[:, 0]], axis=1) / R      # e_z × r / |r|
    # "global" DOFs: all translations and the rigid spudcan's rotations
    global_dof = np.concatenate([(N_DOF_NODE * np.arange(n)[:, None] + np.arange(3)).ravel(),
                                 N_DOF_NODE * geometry.spudcan_node + np.arange(3, 6)])
    M_gg = M[global_dof][:, global_dof]
    kinds, descriptions, counters = [], [], {}
    for i in range(shapes.shape[1]):
        phi = shapes[:, i]
        if rigid[i]:
            kinds.append("rigid")
            descriptions.append("rigid body (≈ 0 Hz)")
            continue
        t = phi.reshape(n, N_DOF_NODE)[:, :3]
        tc = t[cn]                                             # (3, nc, 3)
        ux, uy, uz = tc[:, :, 0].mean(0), tc[:, :, 1].mean(0), tc[:, :, 2].mean(0)
        # twist as the mean tangential displacement of the chords [m] (rotation × R)
        twist = (tc[:, :, 0] * tangent[:, 0, None] + tc[:, :, 1] * tangent[:, 1, None]).mean(0)
        # section rotations from the chords' axial displacements: w_c = uz + θy x_c - θx y_c
        rx = -(tc[:, :, 2] * xy[:, 1, None]).sum(0) / (1.5 * R * R)
        ry = (tc[:, :, 2] * xy[:, 0, None]).sum(0) / (1.5 * R * R)
        fit = np.zeros_like(tc)
        fit[:, :, 0] = ux[None] + twist[None] * tangent[:, 0, None]
        fit[:, :, 1] = uy[None] + twist[None] * tangent[:, 1, None]
        fit[:, :, 2] = uz[None] + ry[None] * xy[:, 0, None] - rx[None] * xy[:, 1, None]
        parts = {"surge": 3 * np.sum(ux**2), "sway": 3 * np.sum(uy**2),
                 "heave": 3 * np.sum(uz**2), "twist": 3 * np.sum(twist**2),
                 "distortion": np.sum((tc - fit) ** 2)}
        # bending rotation of the section (chords' differential axial motion) belongs to bending
        lateral = parts["surge"] + parts["sway"] + 1.5 * R * R * np.sum(rx**2 + ry**2)
        total = sum(parts.values()) + 1.5 * R * R * np.sum(rx**2 + ry**2)
        pt = phi[global_dof]
        translational_share = float(pt @ (M_gg @ pt))
        if translational_share < 0.5 or parts["distortion"] > 0.5 * total:
            kind = "local"
            text = ("local: chord/brace member bending with little leg motion "
                    f"(translational kinetic share {translational_share:.2f})")
        else:
            scores = {"twist": parts["twist"], "heave": parts["heave"], "lateral": lateral}
            kind = max(scores, key=scores.get)
            if kind == "lateral":
                share_x = parts["surge"] / max(parts["surge"] + parts["sway"], 1e-300)
                if share_x > 0.9:
                    kind, profile, word = "surge", ux, "surge (x) bending"
                elif share_x < 0.1:
                    kind, profile, word = "sway", uy, "sway (y) bending"
                else:
                    kind, profile = "bending", ux if share_x >= 0.5 else uy
                    word = f"lateral bending at {np.degrees(np.arctan2(np.abs(uy).max(), np.abs(ux).max())):.0f}° from x"
            elif kind == "twist":
                profile, word = twist, "global twist about z"
            else:
                profile, word = uz, "heave (axial)"
            counters[kind] = counters.get(kind, 0) + 1
            z_peak = geometry.nodes[cn[0, np.argmax(np.abs(profile))], 2]
            text = (f"{word}, {_ordinal(counters[kind])} of its kind, "
                    f"{_sign_changes(profile)} sign change(s) along the leg, largest at z = {z_peak:.1f} m")
        kinds.append(kind)
        descriptions.append(text)
    return tuple(kinds), tuple(descriptions)


def eigen_analysis(K, M, K_support=None, n_modes: int = 6, geometry: LegGeometry | None = None,
                   shift: float | None = None, rigid_tol_hz: float = 1e-3,
                   degenerate_rtol: float = 1e-6) -> Modes:
    """Lowest ``n_modes`` natural modes of (K + K_support - ω² M) q = 0 (eq. 2.13).

    ``scipy.sparse.linalg.eigsh`` in shift-invert mode about σ = -``shift`` [rad²/s²]
    (default: 1e-6 × mean diag(K)/diag(M), positive definite K - σM also for a free-free
    structure, where the six rigid-body modes come out at ≈ 0 Hz).  Frequencies below
    ``rigid_tol_hz`` are rigid-body modes.  Degenerate pairs (relative gap <
    ``degenerate_rtol``) are rotated within their subspace to align with x and y, so a
    symmetric leg gives a clean surge and a clean sway mode.  With ``geometry`` each
    mode is classified (see `Modes`).
    """
    K = sp.csr_matrix(K)
    M = sp.csr_matrix(M)
    if K_support is not None:
        K = (K + sp.csr_matrix(K_support)).tocsr()
    n_dof = K.shape[0]
    if not (1 <= n_modes < n_dof):
        raise ValueError(f"n_modes = {n_modes}: allowed [1, {n_dof - 1}]")
    if shift is None:
        dk, dm = K.diagonal(), M.diagonal()
        ok = dm > 0
        shift = 1e-6 * float(np.mean(dk[ok] / dm[ok]))
    # a fixed start vector: ARPACK's default is random, which made the modes, and so every
    # run, differ in the last digits from one process to the next (studies compare runs)
    v0 = np.random.default_rng(0).standard_normal(n_dof)
    lam, vec = spla.eigsh(K, k=n_modes, M=M, sigma=-shift, which="LM", v0=v0)
    order = np.argsort(lam)
    lam, vec = lam[order], vec[:, order]
    omega = np.sqrt(np.maximum(lam, 0.0))
    freq = omega / (2.0 * np.pi)
    rigid = freq < rigid_tol_hz
    # M-normalise (eigsh does, up to round-off) and fix the sign: largest entry positive
    vec = vec / np.sqrt(np.einsum("ik,ik->k", vec, M @ vec))[None, :]
    if geometry is not None:
        Rb = _rigid_body_fields(geometry.nodes)[:, :2]          # x and y translation
        i = 0
        while i < n_modes - 1:
            if not rigid[i] and abs(omega[i + 1] - omega[i]) <= degenerate_rtol * omega[i]:
                # 2×2 participation in x, y; a free leg's flexible modes are M-orthogonal to
                # rigid translation, so then the plain (unweighted) sum of displacements serves
                # (any C3-invariant weight does: the pair's participation is σ × a rotation)
                pair = vec[:, i:i + 2]
                for weighted_pair, weighted_rb in ((M @ pair, M @ Rb), (pair, Rb)):
                    B = weighted_pair.T @ Rb
                    # relative to |pair| |Rb| in the same weight, so round-off never counts
                    scale = math.sqrt(np.max(np.abs(np.einsum("ik,ik->k", weighted_pair, pair)))
                                      * np.max(np.abs(np.einsum("ik,ik->k", weighted_rb, Rb))))
                    sv = np.linalg.svd(B, compute_uv=False)
                    if sv[-1] > 1e-6 * sv[0] and sv[0] > 1e-8 * scale:
                        u, _, vt = np.linalg.svd(B)
                        vec[:, i:i + 2] = pair @ (u @ vt)      # polar factor: aligns with x, y
                        break
                i += 2
            else:
                i += 1
    big = np.argmax(np.abs(vec), axis=0)
    vec = vec * np.sign(vec[big, np.arange(vec.shape[1])])[None, :]
    if geometry is not None:
        kinds, descriptions = _classify(vec, M, geometry, rigid)
    else:
        kinds = descriptions = tuple("" for _ in range(n_modes))
    return Modes(frequency_hz=freq, omega=omega, shapes=vec, descriptions=descriptions, kinds=kinds)


# --------------------------------------------------------------------------- damping


def rayleigh_coefficients(omega_1: float, omega_2: float, zeta: float) -> tuple[float, float]:
    """Rayleigh coefficients a0 [1/s], a1 [s] giving damping ratio ζ at ω1 and ω2 [rad/s] (eq. 2.14).

    C_s = a0 M_s + a1 K_s (eq. 2.12); ζ(ω) = a0/(2ω) + a1 ω/2.
    """
    if not (omega_1 > 0 and omega_2 > 0 and math.isfinite(omega_1) and math.isfinite(omega_2)):
        raise ValueError(f"omega_1 = {omega_1!r}, omega_2 = {omega_2!r} rad/s: allowed (0, inf)")
    if not (0.0 <= zeta <= 1.0):
        raise ValueError(f"zeta = {zeta!r}: allowed [0, 1]")
    a0 = zeta * 2.0 * omega_1 * omega_2 / (omega_1 + omega_2)    # eq. 2.14a
    a1 = zeta * 2.0 / (omega_1 + omega_2)                         # eq. 2.14b
    return a0, a1


def first_two_distinct_frequencies(omega, rigid_tol: float = 2 * np.pi * 1e-3,
                                   rtol: float = 1e-4) -> tuple[float, float]:
    """The first two distinct non-zero natural frequencies [rad/s] from ascending ``omega``.

    Values below ``rigid_tol`` [rad/s] (rigid-body modes) are skipped; a value within
    ``rtol`` (relative) of the previous one belongs to the same degenerate group
    (e.g. the surge/sway pair) and counts once.
    """
    w = np.sort(np.asarray(omega, dtype=float))
    w = w[w >= rigid_tol]
    if w.size == 0:
        raise ValueError("no non-zero frequency in omega; allowed: at least two distinct values above "
                         f"rigid_tol = {rigid_tol} rad/s")
    first = w[0]
    rest = w[w > first * (1.0 + rtol)]
    if rest.size == 0:
        raise ValueError(f"only one distinct non-zero frequency ({first} rad/s); compute more modes")
    return float(first), float(rest[0])


# --------------------------------------------------------------------------- chord loads


def axial_force_kernel(q, nodes, elements, ea):
    """Axial force N (m,) [N], tension positive, from nodal displacements q (6n,) [m, rad].

    N = EA/l · e_X·(u_2 - u_1) (small displacements, eq. 2.7 row 1).  ``nodes`` (n, 3),
    ``elements`` (m, 2) int, ``ea`` (m,) [N].  Plain-array kernel (njit-compatible).
    """
    i = elements[:, 0]
    j = elements[:, 1]
    d = nodes[j] - nodes[i]
    l = np.sqrt(d[:, 0] ** 2 + d[:, 1] ** 2 + d[:, 2] ** 2)
    du0 = q[6 * j] - q[6 * i]
    du1 = q[6 * j + 1] - q[6 * i + 1]
    du2 = q[6 * j + 2] - q[6 * i + 2]
    return ea * (d[:, 0] * du0 + d[:, 1] * du1 + d[:, 2] * du2) / (l * l)


def chord_buckling_load(params: LegParameters) -> float:
    """Euler buckling load of a chord member P_cr = π² E I / (2 l)² [N] (thesis 3.2.1).

    l = h_bay, the chord length between two bracing levels; effective length 2l
    (K = 2, a member fixed at one end and free at the other), the thesis' conservative
    choice that gives its 90.1e6 N for the default chord.  A chord held at both bracing
    levels against sway would have K ≤ 1, i.e. P_cr ≥ 4× this value.
    """
    return math.pi**2 * params.youngs_modulus * params.chord_section.I_y / (2.0 * params.h_bay) ** 2

