"""Hydrodynamic loads on the leg's members and on the spudcan (thesis 3.5.2).

``[leg] hydrodynamics = morison`` (default ``none``: the thesis, whose §5.2.3 left the
Morison loads out as negligible for the slender truss) adds, in the leg's equation:

Members (chords, horizontal and diagonal braces; the spudcan links are inside the
spudcan and carry none).  The Morison equation with relative velocity on the component
normal to the member's axis e (thesis eq. 3.3-3.8; DNV-RP-C205 (2010) §6.2.2, ISO
19905-1 A.7.3.2), per unit length::

    f = ½ ρ C_D D |u_n,rel| u_n,rel + ρ C_M A a_n,w − ρ (C_M − 1) A a_n,member
    u_rel = u_w + u_c − v_member,   ( )_n = ( ) − (( )·e) e,   A = π D²/4

with the wave kinematics u_w, a_w of `salacia.sea.waves` (the regular wave is one Airy
component; an irregular sea is the same kernel over all its components, `WaveComponents`)
and a current u_c(z) (`current_speed_kernel`).  The last term, the added mass of the
structure, is not a force here: ρ (C_M − 1) A (I − e eᵀ) per metre is part of the leg's
mass matrix (`member_added_mass_matrix`, consistent with linear shape functions), so the
explicit integrator is unchanged and the leg's modes include it.  The loads are
integrated with ``morisonGaussPoints`` Gauss-Legendre points over each element's wetted
part and lumped to its two end nodes with the same linear shape functions (the
consistent load vector of a linear variation), vectorised over elements × points
(`morison_nodal_forces`).

The member loads act on the leg's coordinates below ``[leg] morisonCutoffFrequency``
(default 20 Hz; 0: all 262): the loads' velocities and the generalised forces use the same
rows, so drag still only dissipates.  Waves and current are slow (0.1 Hz) and the leg's
global modes lie below 5 Hz; above 20 Hz are the jack house's and the members' local modes,
whose quasi-static share of a wave load and whose drag are negligible: against all
coordinates, a 20 s run with Morison (the default case with V/Hz at 2 kHz) differs by 1e-6
of the range in the spudcan's and the hull's motion and 0.4 % of the range in the chord
load at the pinions (50 Hz: 0.05 %); the default DTC run costs 1.26× instead of 1.38× the
run without Morison.

Wetted length: the part of a member below ``z_top = min(d, z_keel)``, the mean still-water
level d or, where the leg passes through the hull's leg well (the thesis' leg at the hull
centroid), the hull's mean keel: the water inside the leg well above the keel is
sheltered.  No Wheeler stretching: the kinematics are linear and cut off at the mean
level.  The wetted interval of each element follows the leg's current position (it moves
down as the leg is lowered); the added mass in the mass matrix uses the submergence at
t = 0 (an approximation: lowering by Δ changes the submerged member length by Δ out of
≈ 32 m, e.g. 1.4 m → 4 % of the members' added mass, itself < 10 % of the leg's).

Coefficients (``[leg]``, per member type): DNV-RP-C205 (2010) §6.7.2, the steady-flow drag
coefficient of a circular cylinder at post-critical Reynolds numbers (Re ≈ 6e5 here),
C_DS = 0.65 smooth (k/D < 1e-4) and 1.05 rough (k/D > 1e-2): default 1.05 for the chords
(their racks and marine growth) and 0.65 for the painted braces; C_M = 1 + C_A with
C_A = 1 (DNV-RP-C205 Table A-1, circular cylinder; §6.7.3 for KC < 3, the small motions of
the leg's vibration).  At the wave's KC ≈ 13-27 DNV's §6.7.3 gives C_A ≈ 0.6 for the
wave term; the config keys set both.

Spudcan (``[leg] spudcanHydrodynamics``, with ``hydrodynamics = morison``): a closed
cylinder of radius r and height h (the thesis' rigid spudcan), at its node:

- added mass in surge/sway, heave and roll/pitch, from Capytaine (BEM, unbounded fluid,
  `SPUDCAN_FAR_FIELD`, vs h/2r; checked against the thin-disc limits (8/3) ρ r³ and
  (16/45) ρ r⁵ of DNV-RP-C205 Table A-2 and its vertical-cylinder surge C_A = 0.62 at
  b/2a = 1.2; benchmarks/spudcan_added_mass.py): 1.67e6 kg in heave for the default
  spudcan, 1.19 × the thin disc's (8/3) ρ r³ = 1.40e6 kg, for its 2.5 m thickness
  (5.5 × its 0.3e6 kg of steel);
- its growth near the seabed (``seabed``): the seabed is a rigid wall, the added mass a
  function of gap/r tabulated by the method of images (`SPUDCAN_SEABED_TABLE`, same
  script), monotone, with the lubrication limit π ρ r⁴/(8 gap) (squeeze flow) as gap → 0
  and the image-dipole limit m∞ + ρ p²/(16 π h_c³) far from it (p = m∞/ρ + V the body's
  dipole moment per unit velocity, h_c the centre's height; tests): 2.95e6 kg at the
  default 1.4 m clearance (gap/r = 0.175), 1.9e7 kg at the 0.1 m cap; held constant
  below ``spudcanMinimumGap`` (seabed unevenness; potential flow would grow without bound
  and stop the spudcan before contact) and once the spudcan penetrates;
- drag ½ ρ C_D A |v_rel| v_rel: heave on the plan area π r² with C_D = 1.17 (a disc
  normal to the flow, Hoerner 1965, Fluid-Dynamic Drag §3), surge/sway on the side
  projection 2 r h with C_D = 0.63 (a cylinder across the flow, l/d = 1, Hoerner's lowest
  tabulated aspect ratio);
- wave inertia (Froude-Krylov + diffraction, Morison form for D/λ < 0.2): (ρ V + m_a) a_w
  on each translation, V = π r² h;
- the water inside a flooded spudcan (``[leg] buoyancy = flooded``): ρ (π r² h − m_s/ρ_s)
  moving with it, as rigid mass (its weight is balanced by its own buoyancy).

Gap-dependent mass in an explicit integrator (`spudcan_mass_update`): the mass matrix of
the leg holds the spudcan's added mass at the initial gap (so the modes at t = 0 are the
right ones); the difference Δm(gap) = m(gap) − m(gap_0) on the five spudcan DOFs
(surge, sway, heave, roll, pitch) is a rank-5 update of the identity mass of the
mass-normalised coordinates, solved exactly in the right-hand side by the Woodbury
identity, ẍ = f − U D (I + G D)⁻¹ Uᵀ f, U the basis rows of the five DOFs, G = UᵀU,
D = diag(Δm).  Energy: with T = ½ Σ_j m_j(z) v_j² (z the spudcan's height), Lagrange's
equations add the generalised forces −m_j'(z) ż v_j + δ_jz ½ Σ_k m_k'(z) v_k² (the "½ ż²
dm/dz" term), so that the undamped system conserves T + V exactly
(`spudcan_gap_forces`; `plant.mechanical_energy` counts ½ Σ Δm_j v_j²).  The
surge-roll coupling of the added mass near the wall (< 0.2 ρ r⁴, table) is neglected.

Units SI: m, s, kg, N; angles in radians (degrees only in config.ini).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from salacia.jit import jitable
from salacia.sea.waves import airy_acceleration_kernel, airy_velocity_kernel

# the regular-wave kernels of salacia.sea.waves, callable from compiled code (register_jitable
# returns the function itself: Python callers see no change)
_airy_velocity = jitable(airy_velocity_kernel)
_airy_acceleration = jitable(airy_acceleration_kernel)

__all__ = [
    "HYDRODYNAMICS_MODELS",
    "SPUDCAN_MODELS",
    "SPUDCAN_FAR_FIELD",
    "SPUDCAN_SEABED_TABLE",
    "LegHydroParameters",
    "WaveComponents",
    "MorisonElements",
    "morison_elements",
    "gauss_legendre",
    "current_speed_kernel",
    "wave_kinematics_kernel",
    "morison_nodal_forces",
    "wave_constants",
    "point_kinematics",
    "morison_forces_loop",
    "member_added_mass_matrix",
    "SpudcanHydro",
    "spudcan_hydro",
    "spudcan_far_field_coefficients",
    "spudcan_added_mass_kernel",
    "spudcan_gap_forces",
    "spudcan_mass_update",
    "spudcan_fluid_forces",
    "spudcan_added_mass_matrix",
    "trapped_water_mass",
]

HYDRODYNAMICS_MODELS = ("none", "morison")
SPUDCAN_MODELS = ("seabed", "far_field", "none")

# --------------------------------------------------------------------------- spudcan tables
#
# benchmarks/spudcan_added_mass.py (Capytaine 3.0, ω = ∞, unbounded fluid; JSON beside it).
# Far field: h/(2r) → (heave [ρ r³], surge [ρ r³], roll/pitch about the centre [ρ r⁵]).
SPUDCAN_FAR_FIELD = np.array([
    # h/2r     heave     surge     roll
    [0.02, 2.78258, 0.00600, 0.37804],
    [0.05, 2.92072, 0.02833, 0.39777],
    [0.1, 3.07272, 0.09265, 0.41337],
    [0.15625, 3.17720, 0.19844, 0.41984],
    [0.2, 3.24274, 0.30034, 0.42211],
    [0.3, 3.34792, 0.58721, 0.41911],
    [0.5, 3.49591, 1.32190, 0.41905],
    [1.0, 3.70660, 3.69369, 0.82393],
    [1.2, 3.76681, 4.76286, 1.34207],
])
#: Seabed: gap/r → (heave, surge [ρ r³], roll/pitch [ρ r⁵]) of the default spudcan
#: (h/2r = 0.15625) above a rigid wall (method of images); the gap is the lower face's height.
SPUDCAN_SEABED_TABLE = np.array([
    # gap/r    heave     surge     roll
    [0.005, 82.72787, 0.31094, 7.28857],
    [0.01, 43.83382, 0.30701, 3.93102],
    [0.02, 24.20010, 0.29944, 2.23253],
    [0.035, 15.52719, 0.28991, 1.47463],
    [0.05, 11.94884, 0.28204, 1.15791],
    [0.075, 9.10538, 0.27144, 0.90214],
    [0.1, 7.63531, 0.26302, 0.76947],
    [0.15, 6.08308, 0.25028, 0.63254],
    [0.2, 5.26601, 0.24107, 0.56207],
    [0.3, 4.42908, 0.22866, 0.49321],
    [0.5, 3.76533, 0.21540, 0.44526],
    [0.75, 3.46382, 0.20772, 0.42842],
    [1, 3.33692, 0.20397, 0.42325],
    [1.5, 3.24035, 0.20079, 0.42060],
    [2, 3.20788, 0.19962, 0.42008],
    [3, 3.18758, 0.19885, 0.41988],
])
#: the thickness ratio h/2r the seabed table was computed for
SPUDCAN_SEABED_THICKNESS = 0.15625


@dataclass(frozen=True)
class LegHydroParameters:
    """``[leg]`` hydrodynamics keys (SI; angles in rad), `from_config`.

    model : "none" | "morison"; spudcan : "seabed" | "far_field" | "none".
    rho [kg/m³], depth d [m] (still-water level at z = d), gravity [m/s²].
    cd_chord, cm_chord, cd_brace, cm_brace [-]: Morison coefficients per member type.
    cd_spudcan_heave, cd_spudcan_lateral [-]; spudcan_min_gap [m].
    current_speed [m/s] at the still-water level, current_direction [rad] (towards, from x
    to y), current_profile "uniform" | "power", current_exponent [-].
    n_gauss : Gauss points per element; flooded_spudcan : trapped water moves with it.
    cutoff_hz [Hz]: the member loads act on the leg coordinates below it (0: all).
    """

    model: str = "none"
    spudcan: str = "seabed"
    rho: float = 1025.0
    depth: float = 40.0
    gravity: float = 9.81
    cd_chord: float = 1.05
    cm_chord: float = 2.0
    cd_brace: float = 0.65
    cm_brace: float = 2.0
    cd_spudcan_heave: float = 1.17
    cd_spudcan_lateral: float = 0.63
    spudcan_min_gap: float = 0.1
    current_speed: float = 0.0
    current_direction: float = 0.0
    current_profile: str = "uniform"
    current_exponent: float = 1.0 / 7.0
    n_gauss: int = 2
    flooded_spudcan: bool = False
    cutoff_hz: float = 0.0

    def __post_init__(self):
        if self.model not in HYDRODYNAMICS_MODELS:
            raise ValueError(f"model = {self.model!r}: allowed {' | '.join(HYDRODYNAMICS_MODELS)}")
        if self.spudcan not in SPUDCAN_MODELS:
            raise ValueError(f"spudcan = {self.spudcan!r}: allowed {' | '.join(SPUDCAN_MODELS)}")
        if self.current_profile not in ("uniform", "power"):
            raise ValueError(f"current_profile = {self.current_profile!r}: allowed uniform | power")
        if not 1 <= int(self.n_gauss) <= 8:
            raise ValueError(f"n_gauss = {self.n_gauss!r}: allowed 1..8")

    @property
    def on(self) -> bool:
        return self.model == "morison"

    @classmethod
    def from_config(cls, cfg) -> "LegHydroParameters":
        leg, sea = cfg.leg, cfg.sea
        return cls(model=leg.hydrodynamics, spudcan=leg.spudcan_hydrodynamics, rho=sea.water_density,
                   depth=sea.water_depth, gravity=sea.gravity,
                   cd_chord=leg.chord_drag_coefficient, cm_chord=leg.chord_inertia_coefficient,
                   cd_brace=leg.brace_drag_coefficient, cm_brace=leg.brace_inertia_coefficient,
                   cd_spudcan_heave=leg.spudcan_heave_drag_coefficient,
                   cd_spudcan_lateral=leg.spudcan_lateral_drag_coefficient,
                   spudcan_min_gap=leg.spudcan_minimum_gap, current_speed=leg.current_speed,
                   current_direction=math.radians(leg.current_direction), current_profile=leg.current_profile,
                   current_exponent=leg.current_exponent, n_gauss=leg.morison_gauss_points,
                   flooded_spudcan=leg.buoyancy == "flooded", cutoff_hz=leg.morison_cutoff_frequency)


# --------------------------------------------------------------------------- kinematics


@dataclass(frozen=True, eq=False)
class WaveComponents:
    """The sea as Airy components for the compiled loads: amplitude a [m], ω [rad/s], k
    [1/m], direction ψ [rad], phase [rad], each (n,), and the depth d [m].  A regular wave
    (`SeaState`) is one component (``from_sea_state``); an `IrregularSea` its components
    (``from_irregular``): the same kernel serves both."""

    amplitude: np.ndarray
    omega: np.ndarray
    k: np.ndarray
    direction: np.ndarray
    phase: np.ndarray
    depth: float

    @classmethod
    def from_sea_state(cls, sea) -> "WaveComponents":
        """One component, or none for still water (H = 0)."""
        n = 1 if sea.wave_amplitude > 0.0 else 0
        one = lambda v: np.full(n, float(v))  # noqa: E731
        return cls(one(sea.wave_amplitude), one(sea.omega), one(sea.wave_number), one(sea.wave_direction),
                   one(sea.wave_phase), float(sea.water_depth))

    @classmethod
    def from_irregular(cls, sea) -> "WaveComponents":
        a, w, k, d, psi, ph = sea.kernel_args()
        arr = lambda v: np.ascontiguousarray(np.asarray(v, dtype=float))  # noqa: E731
        return cls(arr(a), arr(w), arr(k), arr(psi), arr(ph), float(d))


@jitable
def wave_kinematics_kernel(x, y, z, t, a, omega, k, depth, psi, phase):
    """Water velocity and local acceleration at points (x, y, z) (n,) [m] at time t [s]:
    the sum over components i of `sea.airy_velocity_kernel` / `sea.airy_acceleration_kernel`
    (eq. 3.9-3.11); returns (u (n, 3) [m/s], du/dt (n, 3) [m/s²]).  One component = the
    regular wave exactly (the same kernels as `SeaState`)."""
    n = x.shape[0]
    u = np.zeros((n, 3))
    du = np.zeros((n, 3))
    for i in range(a.shape[0]):  # wave components (1 for the regular wave), vectorised over points
        ux, uy, uz = _airy_velocity(x, y, z, t, a[i], omega[i], k[i], depth, psi[i], phase[i])
        ax, ay, az = _airy_acceleration(x, y, z, t, a[i], omega[i], k[i], depth, psi[i], phase[i])
        u[:, 0] += ux
        u[:, 1] += uy
        u[:, 2] += uz
        du[:, 0] += ax
        du[:, 1] += ay
        du[:, 2] += az
    return u, du


@jitable
def current_speed_kernel(z, speed, depth, exponent, power):
    """Current speed [m/s] at heights z [m] above the seabed (array): ``speed`` at the
    still-water level z = d; ``power``: U(z) = U_0 (z/d)^α (DNV-RP-C205 (2010) §4.1.4, the
    tidal-current power profile v(z) = v(0) ((d + z')/d)^α, z' ≤ 0 from the still-water
    level, α = 1/7), else uniform.  0 above the still-water level and below the seabed."""
    zc = np.minimum(np.maximum(z, 0.0), depth)
    if power:
        s = speed * (zc / depth) ** exponent
    else:
        s = speed * np.ones_like(zc)
    return np.where(z <= depth, s, 0.0)


def gauss_legendre(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre points s (n,) on [0, 1] and weights (sum 1)."""
    x, w = np.polynomial.legendre.leggauss(int(n))
    return np.ascontiguousarray(0.5 * (x + 1.0)), np.ascontiguousarray(0.5 * w)


# --------------------------------------------------------------------------- members


@dataclass(frozen=True, eq=False)
class MorisonElements:
    """The leg elements that carry Morison loads, as plain arrays (`morison_elements`).

    - ``nodes`` (n_h,): leg node indices that carry loads (sorted); ``T_hyd`` rows are their
      translations (3 per node, node-major);
    - ``end_a``, ``end_b`` (m,): positions of each element's end nodes in ``nodes``;
    - ``element`` (m,): leg element indices;
    - ``axis`` (m, 3): unit vector a → b; ``length`` (m,) [m]; ``diameter`` (m,) [m];
    - ``cd``, ``cm`` (m,): Morison coefficients;
    - ``s_gauss``, ``w_gauss``: Gauss points on [0, 1] and weights;
    - ``z_top``: top of the wetted length [m] (min of still-water level and keel);
    - ``incidence_a``, ``incidence_b`` (n_h, m): 0/1 maps from element ends to nodes (a
      vectorised scatter-add: F_node = P_a F_a + P_b F_b).
    """

    nodes: np.ndarray
    end_a: np.ndarray
    end_b: np.ndarray
    element: np.ndarray
    axis: np.ndarray
    length: np.ndarray
    diameter: np.ndarray
    cd: np.ndarray
    cm: np.ndarray
    s_gauss: np.ndarray
    w_gauss: np.ndarray
    z_top: float
    incidence_a: np.ndarray
    incidence_b: np.ndarray


def morison_elements(leg_params, geometry, hp: LegHydroParameters, z_top: float,
                     margin: float | None = None) -> MorisonElements:
    """Members (chords, horizontals, diagonals) that may be wetted during the run: those whose
    lower end is below ``z_top + margin`` at t = 0 (default margin: the spudcan clearance
    plus one bay, more than the leg can be lowered onto the seabed and into it); the
    kernel clips each one's wetted part to ``z_top`` at its current position."""
    from salacia.leg import truss as leg_fe

    if margin is None:
        margin = leg_params.spudcan_clearance + leg_params.h_bay
    el = geometry.elements
    typ = geometry.element_type
    z = geometry.nodes[:, 2]
    z_low = np.minimum(z[el[:, 0]], z[el[:, 1]])
    sel = np.flatnonzero((typ != leg_fe.LINK) & (z_low < z_top + margin))
    nodes = np.unique(el[sel].ravel())
    pos = {int(n): i for i, n in enumerate(nodes)}
    a = np.array([pos[int(n)] for n in el[sel, 0]], dtype=np.int64)
    b = np.array([pos[int(n)] for n in el[sel, 1]], dtype=np.int64)
    d = geometry.nodes[el[sel, 1]] - geometry.nodes[el[sel, 0]]
    length = np.sqrt(np.sum(d * d, axis=1))
    chord = typ[sel] == leg_fe.CHORD
    diameter = np.where(chord, 2.0 * leg_params.chord_outer_radius, 2.0 * leg_params.brace_outer_radius)
    s, w = gauss_legendre(hp.n_gauss)
    m, n_h = sel.size, nodes.size
    inc_a = np.zeros((n_h, m))
    inc_b = np.zeros((n_h, m))
    inc_a[a, np.arange(m)] = 1.0
    inc_b[b, np.arange(m)] = 1.0
    c = np.ascontiguousarray
    return MorisonElements(nodes=nodes.astype(np.int64), end_a=a, end_b=b, element=sel.astype(np.int64),
                           axis=c(d / length[:, None]), length=c(length), diameter=c(diameter.astype(float)),
                           cd=c(np.where(chord, hp.cd_chord, hp.cd_brace).astype(float)),
                           cm=c(np.where(chord, hp.cm_chord, hp.cm_brace).astype(float)),
                           s_gauss=s, w_gauss=w, z_top=float(z_top), incidence_a=c(inc_a), incidence_b=c(inc_b))


@jitable
def _wetted_interval(za, zb, z_top):
    """Parameter interval [ta, tb] ⊂ [0, 1] of the segment z(t) = za + t (zb − za) below z_top
    (arrays): the buoyancy_load rule of `leg.buoyancy_load`."""
    dz = zb - za
    flat = np.abs(dz) < 1e-12
    t_w = np.minimum(np.maximum((z_top - za) / np.where(flat, 1.0, dz), 0.0), 1.0)
    ta = np.where(flat, 0.0, np.where(dz > 0.0, 0.0, t_w))
    tb = np.where(flat, np.where(za < z_top, 1.0, 0.0), np.where(dz > 0.0, t_w, 1.0))
    return ta, tb


@jitable
def morison_nodal_forces(pos, vel, t, ramp, a, omega, k, depth, psi, phase, rho, end_a, end_b, axis, length,
                         diameter, cd, cm, s_gauss, w_gauss, z_top, inc_a, inc_b, u_current, dir_current,
                         exp_current, power_current):
    """Morison loads on the members, lumped to their nodes (n_h, 3) [N] (module docstring).

    ``pos``, ``vel`` (n_h, 3): current positions [m] and velocities [m/s] of the load nodes;
    ``t`` [s]; ``ramp`` [-] factor on the waves and the current; the wave components
    (``a``, ``omega``, ``k``, ``depth``, ``psi``, ``phase``, `WaveComponents`); ``rho``
    [kg/m³]; the element arrays of `MorisonElements`; the current: speed [m/s] at the
    still-water level, direction [rad], profile exponent, power (bool).  Drag on the
    relative normal velocity, inertia on the water's normal acceleration; the structure's
    added mass is in the mass matrix.  Vectorised over elements × Gauss points.
    """
    m = end_a.shape[0]
    n_g = s_gauss.shape[0]
    pa = pos[end_a]
    pb = pos[end_b]
    ta, tb = _wetted_interval(pa[:, 2], pb[:, 2], z_top)
    span = tb - ta                                                   # wetted fraction (m,)
    tg = ta.reshape((m, 1)) + span.reshape((m, 1)) * s_gauss.reshape((1, n_g))   # (m, n_g)
    wl = (span * length).reshape((m, 1)) * w_gauss.reshape((1, n_g))             # [m] per point
    tgr = tg.reshape(m * n_g)
    ia = np.repeat(np.arange(m), n_g)
    p = pa[ia] + tgr.reshape((-1, 1)) * (pb[ia] - pa[ia])           # (m n_g, 3)
    v = vel[end_a][ia] + tgr.reshape((-1, 1)) * (vel[end_b][ia] - vel[end_a][ia])
    u, du = wave_kinematics_kernel(p[:, 0], p[:, 1], p[:, 2], t, a, omega, k, depth, psi, phase)
    u = ramp * u
    du = ramp * du
    if u_current != 0.0:
        uc = ramp * current_speed_kernel(p[:, 2], u_current, depth, exp_current, power_current)
        u[:, 0] += uc * math.cos(dir_current)
        u[:, 1] += uc * math.sin(dir_current)
    e = axis[ia]
    ur = u - v
    ur_n = ur - np.sum(ur * e, axis=1).reshape((-1, 1)) * e
    du_n = du - np.sum(du * e, axis=1).reshape((-1, 1)) * e
    speed = np.sqrt(np.sum(ur_n * ur_n, axis=1))
    dd = diameter[ia]
    f = (0.5 * rho * cd[ia] * dd * speed).reshape((-1, 1)) * ur_n \
        + (rho * cm[ia] * 0.25 * math.pi * dd * dd).reshape((-1, 1)) * du_n      # [N/m]
    fw = f * wl.reshape(m * n_g).reshape((-1, 1))
    fa = (fw * (1.0 - tgr).reshape((-1, 1))).reshape((m, n_g, 3)).sum(axis=1)
    fb = (fw * tgr.reshape((-1, 1))).reshape((m, n_g, 3)).sum(axis=1)
    return inc_a @ fa + inc_b @ fb


@jitable
def wave_constants(a, omega, k, depth, psi):
    """Per-component constants of `point_kinematics` (each (n,)): cos ψ, sin ψ, e^{−2kd} and
    ω a / (1 − e^{−2kd}) [m/s] (computed once per right-hand side, not per point)."""
    den = -np.expm1(-2.0 * k * depth)
    return np.cos(psi), np.sin(psi), np.exp(-2.0 * k * depth), omega * a / den


@jitable
def point_kinematics(px, py, pz, t, omega, k, depth, phase, cos_psi, sin_psi, e2d, wa):
    """Water velocity and local acceleration at one point (px, py, pz) [m], time t [s]:
    (u_x, u_y, u_z [m/s], a_x, a_y, a_z [m/s²]), the sum over the components of eq.
    3.9-3.11 written once for both (the expressions of `sea.airy_velocity_kernel` and
    `sea.airy_acceleration_kernel`, sharing θ, sin θ, cos θ and e^{k(z−d)}, with
    e^{−k(z+d)} = e^{−2kd}/e^{k(z−d)}; tested equal to them).  ``cos_psi``, ``sin_psi``,
    ``e2d``, ``wa`` from `wave_constants`.  Scalar, allocation-free: the compiled loop's
    form (`morison_forces_loop`)."""
    ux = 0.0
    uy = 0.0
    uz = 0.0
    ax = 0.0
    ay = 0.0
    az = 0.0
    for i in range(omega.shape[0]):  # wave components (1 for the regular wave)
        cp = cos_psi[i]
        sp_ = sin_psi[i]
        th = omega[i] * t - k[i] * (px * cp + py * sp_) + phase[i]
        sn = math.sin(th)
        cs = math.cos(th)
        e1 = math.exp(k[i] * (pz - depth))
        ch = wa[i] * (e1 + e2d[i] / e1)
        sh = wa[i] * (e1 - e2d[i] / e1)
        uh = ch * sn
        ah = omega[i] * ch * cs
        ux += uh * cp
        uy += uh * sp_
        uz += sh * cs
        ax += ah * cp
        ay += ah * sp_
        az -= omega[i] * sh * sn
    return ux, uy, uz, ax, ay, az


@jitable
def morison_forces_loop(ref, qv, t, ramp, a, omega, k, depth, psi, phase, rho, end_a, end_b, axis, length,
                        diameter, cd, cm, s_gauss, w_gauss, z_top, u_current, dir_current, exp_current,
                        power_current):
    """`morison_nodal_forces` as one compiled pass over elements × Gauss points (the
    right-hand side's form: no temporaries, dry elements skipped; tested equal to the
    vectorised reference, like `control_kernels._dtc_sample_loop`).

    ``ref`` (n_h, 3) reference positions [m]; ``qv`` (3 n_h, 2) the load nodes'
    translations [m] (column 0) and velocities [m/s] (column 1), node-major (``T_hyd @ [x,
    ẋ]``); the other arguments as `morison_nodal_forces` but the incidence maps.  Returns
    the nodal forces flat (3 n_h,) [N], node-major (for ``T_hydᵀ``).
    """
    F = np.zeros(qv.shape[0])
    cpsi, spsi, e2d, wa = wave_constants(a, omega, k, depth, psi)
    cx = math.cos(dir_current)
    cy = math.sin(dir_current)
    for j in range(end_a.shape[0]):
        ia = 3 * end_a[j]
        ib = 3 * end_b[j]
        na = end_a[j]
        nb_ = end_b[j]
        xa = ref[na, 0] + qv[ia, 0]
        ya = ref[na, 1] + qv[ia + 1, 0]
        za = ref[na, 2] + qv[ia + 2, 0]
        dx = ref[nb_, 0] + qv[ib, 0] - xa
        dy = ref[nb_, 1] + qv[ib + 1, 0] - ya
        dz = ref[nb_, 2] + qv[ib + 2, 0] - za
        if abs(dz) < 1e-12:
            ta = 0.0
            tb = 1.0 if za < z_top else 0.0
        else:
            tw = min(max((z_top - za) / dz, 0.0), 1.0)
            ta = 0.0 if dz > 0.0 else tw
            tb = tw if dz > 0.0 else 1.0
        span = tb - ta
        if span <= 0.0:
            continue
        ex = axis[j, 0]
        ey = axis[j, 1]
        ez = axis[j, 2]
        dj = diameter[j]
        c_drag = 0.5 * rho * cd[j] * dj
        c_inertia = rho * cm[j] * 0.25 * math.pi * dj * dj
        va0 = qv[ia, 1]
        va1 = qv[ia + 1, 1]
        va2 = qv[ia + 2, 1]
        dv0 = qv[ib, 1] - va0
        dv1 = qv[ib + 1, 1] - va1
        dv2 = qv[ib + 2, 1] - va2
        for g in range(s_gauss.shape[0]):
            tt = ta + span * s_gauss[g]
            w = span * length[j] * w_gauss[g]
            pz = za + tt * dz
            ux, uy, uz, ax, ay, az = point_kinematics(xa + tt * dx, ya + tt * dy, pz, t, omega, k, depth, phase,
                                                      cpsi, spsi, e2d, wa)
            ux *= ramp
            uy *= ramp
            uz *= ramp
            ax *= ramp
            ay *= ramp
            az *= ramp
            if u_current != 0.0 and pz <= depth:
                zc = min(max(pz, 0.0), depth)
                uc = u_current * (zc / depth) ** exp_current if power_current else u_current
                ux += ramp * uc * cx
                uy += ramp * uc * cy
            rx = ux - (va0 + tt * dv0)
            ry = uy - (va1 + tt * dv1)
            rz = uz - (va2 + tt * dv2)
            ra = rx * ex + ry * ey + rz * ez
            rx -= ra * ex
            ry -= ra * ey
            rz -= ra * ez
            aa = ax * ex + ay * ey + az * ez
            ax -= aa * ex
            ay -= aa * ey
            az -= aa * ez
            cdr = c_drag * math.sqrt(rx * rx + ry * ry + rz * rz)
            fx = (cdr * rx + c_inertia * ax) * w
            fy = (cdr * ry + c_inertia * ay) * w
            fz = (cdr * rz + c_inertia * az) * w
            F[ia] += (1.0 - tt) * fx
            F[ia + 1] += (1.0 - tt) * fy
            F[ia + 2] += (1.0 - tt) * fz
            F[ib] += tt * fx
            F[ib + 1] += tt * fy
            F[ib + 2] += tt * fz
    return F


def member_added_mass_matrix(geometry, me: MorisonElements, rho: float) -> sp.csr_matrix:
    """Added mass of the wetted members at t = 0 (6n, 6n) [kg], sparse: ρ (C_M − 1) A per
    metre normal to each member's axis, (I − e eᵀ), consistent with the linear shape
    functions of the Morison load (N_a = 1 − t, N_b = t) over the wetted interval [ta, tb]:
    l ∫ N_i N_j dt on the two nodes' translations."""
    z = geometry.nodes[:, 2]
    el = geometry.elements[me.element]
    ta, tb = _wetted_interval(z[el[:, 0]], z[el[:, 1]], me.z_top)
    ma = rho * (me.cm - 1.0) * 0.25 * math.pi * me.diameter ** 2 * me.length     # kg per unit t
    i_aa = (1.0 - ta) ** 3 / 3.0 - (1.0 - tb) ** 3 / 3.0            # ∫ (1 − t)² dt
    i_bb = (tb ** 3 - ta ** 3) / 3.0                                 # ∫ t² dt
    i_ab = (tb ** 2 - ta ** 2) / 2.0 - (tb ** 3 - ta ** 3) / 3.0     # ∫ t (1 − t) dt
    P = np.eye(3)[None] - me.axis[:, :, None] * me.axis[:, None, :]  # (m, 3, 3)
    blocks = np.zeros((len(el), 2, 2, 3, 3))
    for (i, j), w in (((0, 0), i_aa), ((1, 1), i_bb), ((0, 1), i_ab), ((1, 0), i_ab)):
        blocks[:, i, j] = (ma * w)[:, None, None] * P
    dof = 6 * el[:, :, None] + np.arange(3)                          # (m, 2, 3)
    rows = np.broadcast_to(dof[:, :, None, :, None], blocks.shape).ravel()
    cols = np.broadcast_to(dof[:, None, :, None, :], blocks.shape).ravel()
    n = geometry.n_dof
    M = sp.coo_matrix((blocks.ravel(), (rows, cols)), shape=(n, n)).tocsr()
    return ((M + M.T) * 0.5).tocsr()


# --------------------------------------------------------------------------- spudcan


def spudcan_far_field_coefficients(h_over_2r: float) -> np.ndarray:
    """(heave, surge [ρ r³], roll [ρ r⁵]) of a closed cylinder in unbounded fluid, linear in
    `SPUDCAN_FAR_FIELD` over h/2r (clipped to the table, 0.02-1.2)."""
    x = float(np.clip(h_over_2r, SPUDCAN_FAR_FIELD[0, 0], SPUDCAN_FAR_FIELD[-1, 0]))
    return np.array([np.interp(x, SPUDCAN_FAR_FIELD[:, 0], SPUDCAN_FAR_FIELD[:, j]) for j in (1, 2, 3)])


@dataclass(frozen=True, eq=False)
class SpudcanHydro:
    """The spudcan's hydrodynamic constants (`spudcan_hydro`), SI.

    - ``mass_far`` (5,): added masses in unbounded fluid (surge, sway, heave [kg], roll,
      pitch [kg m²]);
    - ``mass_ref`` (5,): at the initial gap (what the mass matrix holds);
    - ``gap_ref``: initial gap [m]; ``radius``, ``height`` [m]; ``volume`` π r² h [m³];
    - ``table_x`` (n,): ln(gap/r) breakpoints; ``table_c`` (4, n−1, 3): PCHIP coefficients of
      (heave, surge, roll) [kg, kg, kg m²] on them (`spudcan_added_mass_kernel`);
    - ``tail`` (3,): values at the last breakpoint; ``x_min``: ln(min gap / r) of the cap;
    - ``seabed``: gap-dependent (False: constant ``mass_far``);
    - ``trapped_water``: mass [kg] of the water inside a flooded spudcan (0 otherwise).
    """

    mass_far: np.ndarray
    mass_ref: np.ndarray
    gap_ref: float
    radius: float
    height: float
    volume: float
    table_x: np.ndarray
    table_c: np.ndarray
    tail: np.ndarray
    x_min: float
    seabed: bool
    trapped_water: float


def _pchip_coefficients(x, y):
    """PCHIP (Fritsch-Carlson, scipy's) cubic coefficients c (4, n−1, k) of y (n, k) on x (n,)."""
    from scipy.interpolate import PchipInterpolator

    return np.ascontiguousarray(PchipInterpolator(x, y, axis=0).c)


def trapped_water_mass(leg_params, rho: float) -> float:
    """Water inside a flooded spudcan [kg]: ρ (π r² h − m_s/ρ_steel)."""
    lp = leg_params
    v = math.pi * lp.spudcan_radius ** 2 * lp.spudcan_height - lp.spudcan_mass / lp.density
    return max(rho * v, 0.0)


def spudcan_hydro(leg_params, hp: LegHydroParameters) -> SpudcanHydro:
    """Added masses of the spudcan (module docstring), scaled from the tables by ρ r³, ρ r⁵."""
    r, h, rho = leg_params.spudcan_radius, leg_params.spudcan_height, hp.rho
    scale = np.array([rho * r ** 3, rho * r ** 3, rho * r ** 5])  # heave, surge, roll
    far = spudcan_far_field_coefficients(0.5 * h / r) * scale
    table = SPUDCAN_SEABED_TABLE
    # the table's ratio to its own far field carries the wall effect over to other thicknesses
    ref = spudcan_far_field_coefficients(SPUDCAN_SEABED_THICKNESS)
    ratios = table[:, 1:4] / ref[None, :]
    values = ratios * far[None, :]
    x = np.log(table[:, 0])
    c = _pchip_coefficients(x, values)
    x_min = math.log(min(max(hp.spudcan_min_gap / r, table[0, 0]), table[-1, 0]))
    seabed = hp.spudcan == "seabed"
    gap0 = leg_params.spudcan_clearance
    five = lambda v: np.array([v[1], v[1], v[0], v[2], v[2]])  # noqa: E731  (surge, sway, heave, roll, pitch)
    far5 = five(far)
    if seabed:
        m0, _ = spudcan_added_mass_kernel(gap0, r, h, x, c, values[-1], far, x_min)
        ref5 = five(m0)
    else:
        ref5 = far5.copy()
    water = trapped_water_mass(leg_params, rho) if hp.flooded_spudcan else 0.0
    return SpudcanHydro(mass_far=far5, mass_ref=ref5, gap_ref=float(gap0), radius=float(r), height=float(h),
                        volume=math.pi * r * r * h, table_x=np.ascontiguousarray(x), table_c=c,
                        tail=np.ascontiguousarray(values[-1]), x_min=float(x_min), seabed=seabed,
                        trapped_water=float(water))


@jitable
def spudcan_added_mass_kernel(gap, radius, height, table_x, table_c, tail, far, x_min):
    """Added masses (heave, surge [kg], roll [kg m²]) (3,) and their derivatives d/dgap (3,)
    at ``gap`` [m] above the seabed: PCHIP in ln(gap/r) over the table (monotone); held
    below ``exp(x_min) r`` (cap, also for a penetrating spudcan, gap < 0); beyond the
    table the image-dipole decay m∞ + (m_last − m∞)(h_last/h_c)³, h_c = gap + h/2 the
    centre's distance from the wall."""
    m = np.empty(3)
    dm = np.zeros(3)
    x_last = table_x[-1]
    g_min = math.exp(x_min) * radius
    if gap <= g_min:
        xx = x_min
        inside = True
    else:
        xx = math.log(gap / radius)
        inside = xx <= x_last
    if inside:
        i = min(max(np.searchsorted(table_x, xx) - 1, 0), table_x.shape[0] - 2)
        d = xx - table_x[i]
        for j in range(3):
            c0, c1, c2, c3 = table_c[0, i, j], table_c[1, i, j], table_c[2, i, j], table_c[3, i, j]
            m[j] = ((c0 * d + c1) * d + c2) * d + c3
            if gap > g_min:
                dm[j] = ((3.0 * c0 * d + 2.0 * c1) * d + c2) / gap
    else:
        h_last = math.exp(x_last) * radius + 0.5 * height
        hc = gap + 0.5 * height
        f = (h_last / hc) ** 3
        for j in range(3):
            m[j] = far[j] + (tail[j] - far[j]) * f
            dm[j] = -3.0 * (tail[j] - far[j]) * f / hc
    return m, dm


@jitable
def spudcan_gap_forces(v5, dm5):
    """Lagrange's velocity terms of a gap-dependent mass T = ½ Σ m_j(z) v_j² (module
    docstring): generalised forces (5,) on (surge, sway, heave, roll, pitch), −m_j' ż v_j +
    δ_jz ½ Σ_k m_k' v_k²; ``v5`` the spudcan velocities, ``dm5`` dm_j/dz."""
    wz = v5[2]
    f = -dm5 * wz * v5
    f[2] += 0.5 * np.sum(dm5 * v5 * v5)
    return f


@jitable
def spudcan_mass_update(f, U, G, dm5):
    """ẍ = (I + U D Uᵀ)⁻¹ f by the Woodbury identity (module docstring): f (n_x,) the
    generalised forces of the mass-normalised coordinates, U (n_x, 5) the basis rows of the
    spudcan's five DOFs, G = UᵀU (5, 5), D = diag(dm5) (5,) [kg, kg m²]."""
    uf = U.T @ f
    A = np.eye(5) + G * dm5.reshape((1, 5))
    y = _solve_small(A, uf)
    return f - U @ (dm5 * y)


@jitable
def _solve_small(A, b):
    """x = A⁻¹ b for a small dense A (Gaussian elimination with partial pivoting, in place on
    copies: the 5 × 5 of `spudcan_mass_update` without a LAPACK call's overhead)."""
    n = b.shape[0]
    M = A.copy()
    x = b.copy()
    for c in range(n):
        p = c
        for r in range(c + 1, n):
            if abs(M[r, c]) > abs(M[p, c]):
                p = r
        if p != c:
            for j in range(n):
                M[c, j], M[p, j] = M[p, j], M[c, j]
            x[c], x[p] = x[p], x[c]
        for r in range(c + 1, n):
            f = M[r, c] / M[c, c]
            for j in range(c, n):
                M[r, j] -= f * M[c, j]
            x[r] -= f * x[c]
    for c in range(n - 1, -1, -1):
        acc = x[c]
        for j in range(c + 1, n):
            acc -= M[c, j] * x[j]
        x[c] = acc / M[c, c]
    return x


@jitable
def spudcan_fluid_forces(pos, vel, t, ramp, a, omega, k, depth, psi, phase, rho, radius, height, mass3,
                         cd_heave, cd_lateral, u_current, dir_current, exp_current, power_current):
    """Drag and wave inertia on the spudcan (3,) [N] at its centre ``pos`` (3,) moving at
    ``vel`` (3,): ½ ρ C_D A |v_rel| v_rel (heave on π r², surge/sway on 2 r h) and
    (ρ V + m_a) a_w per translation, ``mass3`` the added masses (surge, sway, heave)."""
    cpsi, spsi, e2d, wa = wave_constants(a, omega, k, depth, psi)
    ux, uy, uz, ax, ay, az = point_kinematics(pos[0], pos[1], pos[2], t, omega, k, depth, phase, cpsi, spsi, e2d, wa)
    uw = np.array([ux, uy, uz]) * ramp
    aw = np.array([ax, ay, az]) * ramp
    if u_current != 0.0 and pos[2] <= depth:
        zc = min(max(pos[2], 0.0), depth)
        uc = ramp * (u_current * (zc / depth) ** exp_current if power_current else u_current)
        uw[0] += uc * math.cos(dir_current)
        uw[1] += uc * math.sin(dir_current)
    rel = uw - vel
    f = np.empty(3)
    lateral = math.sqrt(rel[0] * rel[0] + rel[1] * rel[1])
    a_side = 2.0 * radius * height
    f[0] = 0.5 * rho * cd_lateral * a_side * lateral * rel[0]
    f[1] = 0.5 * rho * cd_lateral * a_side * lateral * rel[1]
    f[2] = 0.5 * rho * cd_heave * math.pi * radius * radius * abs(rel[2]) * rel[2]
    v = math.pi * radius * radius * height
    for j in range(3):
        f[j] += (rho * v + mass3[j]) * aw[j]
    return f


def spudcan_added_mass_matrix(geometry, sh: SpudcanHydro) -> sp.csr_matrix:
    """(6n, 6n) sparse: the spudcan's added mass at the initial gap (``mass_ref``) on its
    surge, sway, heave, roll, pitch DOFs, plus the trapped water of a flooded spudcan
    (translations, and the rotary inertia of a water cylinder)."""
    n = geometry.n_dof
    s = 6 * geometry.spudcan_node
    diag = np.zeros(6)
    diag[:5] = sh.mass_ref
    if sh.trapped_water > 0.0:
        m, r, h = sh.trapped_water, sh.radius, sh.height
        i_xx = m * (3.0 * r * r + h * h) / 12.0
        diag += np.array([m, m, m, i_xx, i_xx, 0.5 * m * r * r])
    dofs = s + np.arange(6)
    return sp.coo_matrix((diag, (dofs, dofs)), shape=(n, n)).tocsr()
