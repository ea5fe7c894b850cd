"""The coupled equations of motion of hull, legs, jack houses, seabed and drives.

The state layout (`StateLayout`: named blocks, one part per leg instance), the leg bases
(`leg_basis`), the plant arrays (`Plant`: plain arrays and floats in numba namedtuples)
and the compiled right-hand side, which calls the sub-models' own kernels
(`hull.hull_excitation_sets_at`, `hull.hull_acceleration_kernel`, `jacking.interface_forces`,
`jacking.drivetrain_torques`, `jacking.drivetrain_accelerations`, `seabed.seabed_reaction`,
`machine.machine_rhs`) — no equation is written here a second time.  Also the initial
state and the mechanical energy.  `salacia.triton` integrates it.

Leg coordinates ``x``: ``q_leg = T x`` with ``Tᵀ M T = I`` and ``Tᵀ K T = diag(ω²)``
(K, M the free leg's), so Rayleigh damping ``C = a0 M + a1 K`` (eq. 2.12) is
``diag(a0 + a1 ω²)``; only the rows ``T_obs`` of the DOFs that contacts touch (chord
translations, spudcan) are needed at run time.  "How many" (legs, machines, contacts)
is data: the model's ``legs`` (`geometrybuilder.LegInstance`), each with its own basis,
state block, contacts and seabed history.  Units SI throughout.
"""

from __future__ import annotations

import math
from collections import namedtuple
from dataclasses import dataclass
from functools import cached_property

import numba as nb
import numpy as np
import scipy.linalg as sla

from salacia.hull import model as hull
from salacia.jackhouse import contacts as jacking
from salacia.leg import hydro as leg_hydro
from salacia.drives import machine
from salacia.hull import radiation
from salacia.seabed import laws as seabed
from salacia.seabed import yield_surface as seabed_yield
from salacia.jackhouse import linear as jack_house_linear
from salacia.config import Config
from salacia.sea.waves import IrregularSea, SeaState

__all__ = ["STATE_BLOCKS", "StateLayout", "state_layout", "StateOffsets", "LegBasis", "leg_basis", "Plant", "HullArrays",
           "LegArrays", "MachineArrays", "RunOptions", "build_plant", "modal_damping",
           "mechanics_rhs", "mechanics_rhs_excited", "excitation_window_nb", "excitation_at_knots_nb",
           "full_rhs", "updated_histories", "initial_history", "observed_leg_state",
           "leg_interface_forces", "leg_interface_at", "spudcan_reaction", "spudcan_positions",
           "contact_range", "contact_rows",
           "initial_state", "mechanical_energy", "leg_hydro_loads"]

# compiled copies of the sub-models' plain-array kernels (they stay callable from Python)
#: `jacking.interface_forces` compiled: (leg_q, leg_v, hull_q, hull_v, θ_p, ω_p, `jacking.InterfaceArrays`)
leg_interface_forces = nb.njit(cache=True)(jacking.interface_forces)
rack_slope_nb = nb.njit(cache=True)(jacking.rack_slope)
_guide_slope_nb = nb.njit(cache=True)(jacking.guide_slope)
_drive_torques_nb = nb.njit(cache=True)(jacking.drivetrain_torques)
_drive_accelerations_nb = nb.njit(cache=True)(jacking.drivetrain_accelerations)
gear_friction_nb = nb.njit(cache=True)(jacking.gear_friction_torque)
shaft_loss_nb = nb.njit(cache=True)(machine.shaft_loss_torque)
_excitation_sets_nb = nb.njit(cache=True)(hull.hull_excitation_sets_at)
excitation_window_nb = nb.njit(cache=True)(hull.excitation_window)
excitation_at_knots_nb = nb.njit(cache=True)(hull.excitation_at_knots)
_hull_acceleration_nb = nb.njit(cache=True)(hull.hull_acceleration_kernel)
_wetted_box_nb = nb.njit(cache=True)(hull.wetted_box_restoring)
_draught_interval_nb = nb.njit(cache=True)(hull.draught_interval)
_memory_force_nb = nb.njit(cache=True)(hull.radiation_memory_force)
_inertia_nb = nb.njit(cache=True)(hull.interpolated_inertia)
_realisation_derivative_nb = nb.njit(cache=True)(radiation.realisation_derivative)
_seabed_nb = nb.njit(cache=True)(seabed.seabed_reaction)
_history_nb = nb.njit(cache=True)(seabed.update_history)
_yield_nb = nb.njit(cache=True)(seabed_yield.yield_surface_reaction_damped)
_yield_history_nb = nb.njit(cache=True)(seabed_yield.update_yield_history)
_machine_rhs_nb = nb.njit(cache=True)(machine.machine_rhs)


@dataclass(frozen=True)
class RunOptions:
    """How a run is integrated beyond its config (one value for every layer).

    integrator : "rk45" | "fast", or None for ``[simulation] integrator``.
    brake : rotors held, no drives simulated (static and energy checks).
    radiation_damping : False zeroes the hull's radiation damping (energy check).
    """

    integrator: str | None = None
    brake: bool = False
    radiation_damping: bool = True


# =========================================================================== state layout

#: the state's blocks in order; the first two and the hull's are the vessel's, every other
#: block is the concatenation of one part per leg instance (legs in `Model.legs` order)
STATE_BLOCKS = ("hull_q", "leg_x", "hull_v", "leg_v", "pinion_angle", "pinion_speed", "rotor_angle",
                "rotor_speed", "hull_radiation", "flux_s_ab", "flux_r_ab")
_HULL_BLOCKS = ("hull_q", "hull_v", "hull_radiation")

StateOffsets = namedtuple("StateOffsets", STATE_BLOCKS + ("n_mech", "n"))
StateOffsets.__doc__ = """Start of every block of the flat state (`StateLayout.offsets`), and the
lengths ``n_mech`` (mechanical part) and ``n``; a numba namedtuple for the compiled kernels."""


@dataclass(frozen=True)
class StateLayout:
    """Named blocks of the flat state vector (the only place offsets are defined).

    Mechanical part first (``hull_q, leg_x, hull_v, leg_v, pinion_angle, pinion_speed,
    rotor_angle, rotor_speed, hull_radiation``), then the electrical part (``flux_s_ab,
    flux_r_ab``, (n_machines, 2) each, row-major).  Every block but the hull's holds one
    part per leg instance, leg 0 first; a one-leg vessel is the thesis' layout.

    ``n_x``: leg coordinates per leg; ``n_p``: pinions (= machines) per leg (an int for
    one leg or a sequence over the legs); ``n_rad``: the hull's radiation-memory states
    (Cummins, `salacia.hull.radiation`; 0 for the frequency-domain hull).
    """

    n_x: tuple
    n_p: tuple
    n_rad: int = 0

    def __post_init__(self):
        for name in ("n_x", "n_p"):
            v = getattr(self, name)
            object.__setattr__(self, name, tuple(int(a) for a in (v if np.iterable(v) else (v,))))
        if len(self.n_x) != len(self.n_p) or not self.n_x:
            raise ValueError(f"n_x {self.n_x} and n_p {self.n_p} must name the same legs (>= 1)")

    @property
    def n_legs(self) -> int:
        return len(self.n_x)

    def _size(self, name: str, per_leg: tuple) -> int:
        if name == "hull_radiation":
            return self.n_rad
        return 6 if name in _HULL_BLOCKS else (2 if name.startswith("flux") else 1) * sum(per_leg)

    @cached_property
    def blocks(self) -> dict:
        """Block name → slice of the flat state (all legs' parts of a per-leg block)."""
        out, i = {}, 0
        for name in STATE_BLOCKS:
            n = self._size(name, self.n_x if name.startswith("leg") else self.n_p)
            out[name] = slice(i, i + n)
            i += n
        return out

    def leg_blocks(self, k: int) -> dict:
        """Block name → slice of leg ``k``'s part of every per-leg block."""
        x0, p0 = sum(self.n_x[:k]), sum(self.n_p[:k])
        out = {}
        for name, s in self.blocks.items():
            if name in _HULL_BLOCKS:
                continue
            if name.startswith("leg"):
                a, n = x0, self.n_x[k]
            else:
                w = 2 if name.startswith("flux") else 1
                a, n = w * p0, w * self.n_p[k]
            out[name] = slice(s.start + a, s.start + a + n)
        return out

    @property
    def n_mech(self) -> int:
        return self.blocks["hull_radiation"].stop

    @property
    def n(self) -> int:
        return self.blocks["flux_r_ab"].stop

    def offsets(self) -> StateOffsets:
        """Block starts for the compiled kernels."""
        return StateOffsets(*(self.blocks[b].start for b in STATE_BLOCKS), self.n_mech, self.n)

    def view(self, y, name):
        return y[self.blocks[name]]

    def locate(self, index: int) -> tuple[str, int]:
        """(block name, index within the block) of a flat state index."""
        for name, s in self.blocks.items():
            if s.start <= index < s.stop:
                return name, index - s.start
        raise IndexError(index)

    def leg_of(self, name: str, k: int) -> int | None:
        """Leg instance of entry ``k`` of block ``name`` (None for the hull's blocks)."""
        if name in _HULL_BLOCKS:
            return None
        per_leg = np.array(self.n_x if name.startswith("leg") else self.n_p)
        w = 2 if name.startswith("flux") else 1
        return int(np.searchsorted(np.cumsum(w * per_leg), k, side="right"))


# =========================================================================== leg basis


@dataclass(frozen=True, eq=False)
class LegBasis:
    """Leg coordinates ``q_leg = T x`` (module docstring).

    Attributes
    ----------
    T : (n_dof, n_x) mass-normalised basis.
    omega2 : (n_x,) ω² [1/s²] (0 for the rigid-body coordinates).
    obs_dof : (n_obs,) full DOF indices the contacts touch.
    T_obs : (n_obs, n_x) rows of ``T`` at ``obs_dof``.
    kind : "full" (all free-leg modes) or "ritz" (truncated).
    f_max_hz : highest frequency kept [Hz].
    """

    T: np.ndarray
    omega2: np.ndarray
    obs_dof: np.ndarray
    T_obs: np.ndarray
    kind: str
    f_max_hz: float

    @property
    def n_x(self) -> int:
        return self.omega2.size


def _observed_dofs(geometry, chord_nodes=None) -> np.ndarray:
    """The DOFs the right-hand side reads, ascending: u, v, w of ``chord_nodes`` (default: every
    chord node) and the spudcan node's six."""
    nodes = geometry.chord_nodes.ravel() if chord_nodes is None else chord_nodes
    dofs = [6 * nodes + k for k in range(3)] + [6 * geometry.spudcan_node + np.arange(6)]
    return np.unique(np.concatenate(dofs)).astype(np.int64)


def leg_basis(leg_model, cutoff_hz: float) -> LegBasis:
    """Leg basis of one leg (a `geometrybuilder.LegInstance`, or a one-leg `Model`): all
    free-leg modes (``cutoff_hz = 0``) or the Ritz basis."""
    K = leg_model.K_leg.toarray()
    M = leg_model.M_leg.toarray()
    obs = _observed_dofs(leg_model.geometry)
    if cutoff_hz <= 0.0:
        w2, T = sla.eigh(K, M)
        kind = "full"
    else:
        Kh = K + leg_model.K_interface.toarray()
        w2h, Ph = sla.eigh(Kh, M, subset_by_value=(-np.inf, (2 * math.pi * cutoff_hz) ** 2))
        nodes = leg_model.geometry.nodes
        axis = nodes[leg_model.geometry.spudcan_node]  # rotations about the leg's own axis
        R = jack_house_linear.rigid_body_modes(nodes, centre=(float(axis[0]), float(axis[1]), float(np.mean(nodes[:, 2]))))
        V = np.column_stack((R, Ph, leg_model.hanging.leg_q.ravel()))
        V = V / np.sqrt(np.einsum("ij,ij->j", V, M @ V))  # unit M-norm columns
        # M-orthonormal span of V (drop dependent directions), then the Ritz problem on K
        m_r = V.T @ M @ V
        s, U = np.linalg.eigh(0.5 * (m_r + m_r.T))
        keep = s > 1e-12 * s.max()
        B = V @ (U[:, keep] / np.sqrt(s[keep]))
        k_r = B.T @ K @ B
        w2, P = np.linalg.eigh(0.5 * (k_r + k_r.T))
        T = B @ P
        kind = "ritz"
    # rigid-body coordinates: round-off ω² (|ω²| ≪ the first elastic one) set to 0
    w2 = np.where(np.abs(w2) < 1e-6 * max(1.0, np.max(np.abs(w2))) * 1e-3, 0.0, w2)
    w2 = np.maximum(w2, 0.0)
    T = np.ascontiguousarray(T)
    return LegBasis(T=T, omega2=np.ascontiguousarray(w2), obs_dof=obs.astype(np.int64),
                    T_obs=np.ascontiguousarray(T[obs]), kind=kind,
                    f_max_hz=float(np.sqrt(w2.max()) / (2 * math.pi)))


# =========================================================================== plant

HullArrays = namedtuple("HullArrays", ["m_inv", "c_h", "k_h", "f_re", "f_im", "amplitude", "omega", "alpha",
                                       "ramp", "f_static", "rad_a", "rad_b", "wetted", "box", "draught",
                                       "rho_g", "draughts", "m_s", "a_inf", "f_re_sets", "f_im_sets", "rad_block",
                                       "rad_ct", "rad_start"])
HullArrays.__doc__ = """The hull's terms of eq. 3.12 for the compiled right-hand side:
``m_inv`` (M_s + M_h)⁻¹ (frequency) or (M_s + A∞)⁻¹ (Cummins), ``c_h`` C_h (zero for
Cummins), ``k_h`` K_h + K_moor (6, 6, symmetrised); the wave excitation of
`hull.hull_excitation_at`, one row per wave component (``f_re``, ``f_im`` (n, 6) [N/m],
``amplitude`` [m], ``omega`` [rad/s], ``alpha`` [rad] (n,), ``ramp`` [s]); ``f_static``
(6,) the static load (buoyancy + weight) that balances the hanging legs at t = 0 [N, N m];
the radiation memory (Cummins, `salacia.hull.radiation`): x' = ``rad_a`` x + ``rad_b`` v,
μ = ``rad_ct``ᵀ x of the draught sets around the draught (`hull.radiation_memory_force`;
empty (0, 0), (0, 6), (0, 6) for the frequency model); ``wetted``
(``[hull] hydrostatics = wetted_box``) with ``box`` (length, width, height, cog_z) [m],
``draught`` [m] and ``rho_g`` [N/m³] of `hull.wetted_box_restoring`.  The draught sets
(`hull.HullModel.radiation_arrays`; one set unless ``[hull] draughtSets`` > 1):
``draughts`` (n_d,) ascending [m], ``m_s`` (6, 6) M_s and ``a_inf`` (n_d, 6, 6) A∞ per set,
``f_re_sets``, ``f_im_sets`` (n_d, n, 6) the excitation per set (row n_d − 1 = ``f_re``,
``f_im``), the states' blocks ``rad_block`` (n_r, 2) and ``rad_start`` (n_d + 1,) each
set's first state."""

LegArrays = namedtuple("LegArrays", [
    "x0", "n_x", "p0", "n_p", "n_nodes", "spud6", "obs_dof", "T_obs", "T_obs_t", "omega2", "damp", "g_x",
    "spud_obs", "z_tip_ref", "interface", "seabed", "k_gear", "c_gear", "n_gear", "r_pinion", "J_pinion",
    "J_rotor", "eta_gear", "tau_loss", "hydro_on", "hydro", "yield_on", "yield_surface"])
LegArrays.__doc__ = """One leg instance for the compiled right-hand side.

``x0``/``n_x``: its coordinates' offset and count within the ``leg_x``/``leg_v`` blocks;
``p0``/``n_p``: its pinions' (= machines') offset and count within the machine blocks;
``n_nodes``, ``spud6`` (first DOF of the spudcan node); ``obs_dof``, ``T_obs``, ``T_obs_t``
the observed DOFs and their basis rows; ``omega2`` ω² [1/s²], ``damp`` modal damping [1/s],
``g_x`` static load in leg coordinates; ``spud_obs`` (6,) the spudcan DOFs' positions in
``obs_dof``; ``z_tip_ref`` spudcan tip height at q = 0 [m]; ``interface`` `jacking.InterfaceArrays`,
``seabed`` the seabed law's `seabed.SeabedArrays` (its ``arm``: the node's height above the tip,
where the soil reaction acts [m]); drivetrain
(docs/theory/jack-house.md, `jacking.JackingParameters`' names): ``k_gear`` [N m/rad], ``c_gear``
[N m s/rad], ``n_gear`` [-], ``r_pinion`` [m], ``J_pinion``, ``J_rotor`` [kg m²];
losses: ``eta_gear`` the gearbox efficiency (`jacking.gear_friction_torque`), ``tau_loss``
[N m] the machines' shaft loss torque (`machine.shaft_loss_torque`);
``hydro_on`` (``[leg] hydrodynamics = morison``) and ``hydro`` its `HydroArrays` (empty
arrays when off); ``yield_on`` (``[seabed] model = yield_surface``) and ``yield_surface`` the
`seabed_yield.YieldSurfaceArrays` of `seabed_yield.yield_surface_reaction_damped` (built for
every law)."""

HydroArrays = namedtuple("HydroArrays", [
    "T_hyd", "cols", "ref", "end_a", "end_b", "axis", "length", "diameter", "cd", "cm", "s_gauss", "w_gauss",
    "z_top", "wave_a", "wave_omega", "wave_k", "wave_psi", "wave_phase", "depth", "rho", "ramp",
    "current_speed", "current_direction", "current_exponent", "current_power", "spud_on", "spud_seabed", "spud_U",
    "spud_G", "spud_ref", "spudcan_radius", "spudcan_height", "table_x", "table_c", "table_tail", "mass_far3", "x_min",
    "mass_ref5", "cd_heave", "cd_lateral"])
HydroArrays.__doc__ = """Leg and spudcan hydrodynamics of one leg for the compiled right-hand side
(`salacia.leg.hydro`; built by `_hydro_arrays`).

Members: ``T_hyd`` (3 n_h, n_c) the basis rows of the load nodes' translations (node-major)
in the coordinates ``cols`` (n_c,) below ``[leg] morisonCutoffFrequency`` (one copy, used
for both products), ``ref`` (n_h, 3) their reference positions [m]; the element arrays of
`leg_hydro.MorisonElements` (``end_a``, ``end_b``, ``axis``, ``length`` [m], ``diameter``
[m], ``cd``, ``cm``, ``s_gauss``, ``w_gauss``, ``z_top`` [m]).  Sea: Airy components
(``wave_a`` [m], ``wave_omega`` [rad/s], ``wave_k`` [1/m], ``wave_psi``, ``wave_phase``
[rad], `leg_hydro.WaveComponents`), ``depth`` [m], ``rho``
[kg/m³], ``ramp`` [s] (the hull excitation's ramp, also on the current); current
``current_speed`` [m/s], ``current_direction`` [rad], ``current_exponent``,
``current_power``.  Spudcan (``spud_on``): ``spud_seabed`` (gap-dependent added mass),
``spud_U`` (n_x, 5) basis rows of its surge, sway, heave, roll, pitch and ``spud_G`` = UᵀU,
``spud_ref`` (3,) its centre at q = 0 [m], ``spudcan_radius``, ``spudcan_height`` [m], the table
of `leg_hydro.spudcan_added_mass_kernel` (``table_x``, ``table_c``, ``table_tail``,
``mass_far3``, ``x_min``), ``mass_ref5`` (5,) the added masses in the mass matrix [kg,
kg m²], ``cd_heave``, ``cd_lateral``."""

MachineArrays = namedtuple("MachineArrays", ["R_s", "R_r", "L_s", "L_r", "L_m", "pole_pairs"])
MachineArrays.__doc__ = """Equivalent-circuit parameters of every machine of the vessel, (n_machines,)
each [Ω, H, -] (`machine.MachineParameters`)."""

Plant = namedtuple("Plant", ["offset", "hull", "legs", "machines", "brake"])
Plant.__doc__ = """Everything the compiled right-hand side reads: ``offset`` `StateOffsets`,
``hull`` `HullArrays`, ``legs`` a tuple of `LegArrays` (one per leg instance), ``machines``
`MachineArrays`, ``brake`` (rotors held)."""


def _sym(a):
    a = np.asarray(a, dtype=float)
    return 0.5 * (a + a.T)


def modal_damping(a0: float, a1: float, omega2, zeta_max: float, rigid_share=None) -> np.ndarray:
    """Modal damping c_i = a0 + a1 ω_i² (Rayleigh, eq. 2.12 in modal form), capped at
    2 ζ_max ω_i [1/s].

    ``rigid_share`` (n_x,), optional (``[leg] rigidBodyRayleighDamping = false``): the
    share s_i ∈ [0, 1] of coordinate i in the leg's rigid-body motion (`rigid_body_share`);
    the mass term then damps the deformation only, c_i = a0 (1 − s_i) + a1 ω_i²: the
    diagonal of a0 (M − M R (Rᵀ M R)⁻¹ Rᵀ M) + a1 K in the basis, exact where the rigid-body
    modes are coordinates (s_i = 0 or 1, every basis without geometric stiffness).  Without
    it (the thesis) a0 M is a dashpot to ground on the rigid heave and sway, a0 m ≈ 1.5e5
    N s/m for the default leg.

    Stiffness-proportional damping grows with ω: for the default leg (a0 = 0.205 1/s,
    a1 = 1.92e-3 s) every mode above ≈ 166 Hz is overdamped, up to ζ ≈ 14 at the FE leg's
    2.3 kHz — an artefact of the two-frequency fit, not of steel, and an eigenvalue
    ≈ −a1 ω² (−4e5 1/s) that holds any explicit integrator to steps of microseconds.  The
    cap (default ζ_max = 1, critical) leaves the modes below ≈ 166 Hz untouched (all the
    leg's global dynamics) and applies to the reference and the fast path alike.
    """
    w = np.sqrt(np.maximum(np.asarray(omega2, dtype=float), 0.0))
    mass_term = a0 if rigid_share is None else a0 * (1.0 - np.clip(np.asarray(rigid_share, dtype=float), 0.0, 1.0))
    c = mass_term + a1 * w * w
    return np.ascontiguousarray(np.where(w > 0.0, np.minimum(c, 2.0 * zeta_max * w), c))


def rigid_body_share(leg_model, basis: LegBasis) -> np.ndarray:
    """(n_x,) share of each leg coordinate in the rigid-body motion: s_i = Σ_k Φ_ik², Φ = Tᵀ M R
    with R the six rigid-body modes, M-orthonormalised (1 for a rigid-body coordinate, 0
    for a deformation, ``modal_damping``)."""
    M = leg_model.M_leg
    R = jack_house_linear.rigid_body_modes(leg_model.geometry.nodes)
    m_r = R.T @ (M @ R)
    s, U = np.linalg.eigh(0.5 * (m_r + m_r.T))
    Rn = R @ (U / np.sqrt(s))
    phi = basis.T.T @ (M @ Rn)
    share = np.sum(phi * phi, axis=1)
    # round-off (1e-15) snapped, so that rigid and elastic coordinates get exactly 0 and a0
    return np.ascontiguousarray(np.where(share > 1.0 - 1e-9, 1.0, np.where(share < 1e-9, 0.0, share)))


def spudcan_positions(obs_dof, spudcan_node: int) -> np.ndarray:
    pos = {int(d): i for i, d in enumerate(obs_dof)}
    return np.array([pos[6 * spudcan_node + k] for k in range(6)], dtype=np.int64)


def contact_range(leg_model, theta_p) -> tuple[float, float]:
    """Lowest and highest material coordinate [m] of the leg's pinion and guide contacts at
    pinion angles ``theta_p`` [rad] (s = z_P0 + r_p θ_p, guides at the mean angle, eq. 2.16)."""
    house, r_p = leg_model.house, leg_model.jacking_params.r_pinion
    s = np.concatenate((house.pinion_z0 + r_p * theta_p, house.guide_z0 + r_p * np.mean(theta_p)))
    return float(s.min()), float(s.max())


def contact_rows(leg_model, basis: LegBasis, theta_p) -> tuple[dict, tuple[float, float]]:
    """The rows of the leg's basis the right-hand side reads at pinion angles ``theta_p``:
    the chord nodes within two chord elements of the contacts (their u, v, w) and the spudcan
    node (6 DOF), as the `LegArrays` fields ``obs_dof``, ``T_obs``, ``T_obs_t``, ``spud_obs``.

    Also returns the band (lo, hi) [m] of material coordinate the contacts may reach before the
    set has to move (one element inside its edges): the interface forces act on the nodes
    bracketing each contact only, so rows outside the set carry no force."""
    g = leg_model.geometry
    z = g.nodes[g.chord_nodes, 2]
    h_el = float(np.max(np.diff(z, axis=1)))
    s_lo, s_hi = contact_range(leg_model, theta_p)
    lo, hi = s_lo - 2.0 * h_el, s_hi + 2.0 * h_el
    dofs = _observed_dofs(g, g.chord_nodes[(z >= lo) & (z <= hi)])
    T_obs = np.ascontiguousarray(basis.T[dofs])
    rows = dict(obs_dof=dofs, T_obs=T_obs, T_obs_t=np.ascontiguousarray(T_obs.T),
                spud_obs=spudcan_positions(dofs, g.spudcan_node))
    return rows, (lo + h_el, hi - h_el)


def _hydro_arrays(leg_model, basis: LegBasis, waves=None, ramp: float = 0.0) -> tuple[bool, HydroArrays]:
    """(``hydro_on``, `HydroArrays`) of one leg (`leg_hydro`); ``waves`` the run's
    `leg_hydro.WaveComponents` (None: still water), ``ramp`` [s] the excitation ramp."""
    c = np.ascontiguousarray
    hp = getattr(leg_model, "hydro", None)
    on = hp is not None and hp.on
    me = leg_model.morison if on else None
    sh = leg_model.spudcan_hydro if on else None
    n_x = basis.n_x
    if me is not None:
        dofs = (6 * me.nodes[:, None] + np.arange(3)).ravel()
        # the member loads act on the coordinates below the cutoff (all for 0): the wave and
        # current loads are slow, the drag of vibrations above it negligible (leg_hydro)
        cut = 2.0 * math.pi * hp.cutoff_hz
        cols = np.flatnonzero(basis.omega2 < cut * cut) if hp.cutoff_hz > 0.0 else np.arange(n_x)
        T_hyd = c(basis.T[dofs][:, cols])
        ref = c(leg_model.geometry.nodes[me.nodes])
        members = (me.end_a, me.end_b, me.axis, me.length, me.diameter, me.cd, me.cm, me.s_gauss, me.w_gauss,
                   float(me.z_top))
    else:
        T_hyd, ref, cols = np.zeros((0, 0)), np.zeros((0, 3)), np.zeros(0, np.int64)
        e = np.zeros(0)
        members = (np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, 3)), e, e, e, e, e, e, 0.0)
    if waves is None:
        e = np.zeros(0)
        wave = (e, e, e, e, e)
        depth = float(hp.depth) if hp is not None else 1.0
    else:
        wave = tuple(c(np.asarray(v, dtype=float)) for v in (waves.amplitude, waves.omega, waves.k,
                                                               waves.direction, waves.phase))
        depth = float(waves.depth)
    g = leg_model.geometry
    if sh is not None:
        U = c(basis.T[6 * g.spudcan_node + np.arange(5)].T)
        spud = (True, bool(sh.seabed), U, c(U.T @ U), c(g.nodes[g.spudcan_node].astype(float)), sh.radius, sh.height,
                sh.table_x, sh.table_c, sh.tail, c(sh.mass_far[[2, 0, 3]]), sh.x_min, c(sh.mass_ref),
                float(hp.cd_spudcan_heave), float(hp.cd_spudcan_lateral))
    else:
        spud = (False, False, np.zeros((n_x, 5)), np.zeros((5, 5)), np.zeros(3), 1.0, 1.0, np.zeros(2),
                np.zeros((4, 1, 3)), np.zeros(3), np.zeros(3), 0.0, np.zeros(5), 0.0, 0.0)
    current = (0.0, 0.0, 1.0 / 7.0, False) if hp is None else (
        float(hp.current_speed), float(hp.current_direction), float(hp.current_exponent),
        hp.current_profile == "power")
    rho = float(hp.rho) if hp is not None else 1025.0
    return on, HydroArrays(T_hyd, c(cols.astype(np.int64)), ref, *members, *wave, depth, rho, float(ramp), *current,
                           *spud)


def _leg_arrays(leg_model, basis: LegBasis, layout: StateLayout, k: int, a0: float, a1: float,
                zeta_max: float, waves=None, ramp: float = 0.0, loss_torque: float = 0.0) -> LegArrays:
    g = leg_model.geometry
    jp = leg_model.jacking_params
    lb = layout.leg_blocks(k)
    b = layout.blocks
    hydro_on, hydro = _hydro_arrays(leg_model, basis, waves, ramp)
    share = None if getattr(leg_model, "rigid_body_damping", True) else rigid_body_share(leg_model, basis)
    return LegArrays(
        x0=lb["leg_x"].start - b["leg_x"].start, n_x=basis.n_x,
        p0=lb["pinion_angle"].start - b["pinion_angle"].start, n_p=layout.n_p[k],
        n_nodes=g.n_nodes, spud6=6 * g.spudcan_node, obs_dof=basis.obs_dof, T_obs=basis.T_obs,
        T_obs_t=np.ascontiguousarray(basis.T_obs.T), omega2=basis.omega2,
        damp=modal_damping(a0, a1, basis.omega2, zeta_max, share),
        g_x=np.ascontiguousarray(basis.T.T @ leg_model.f_leg_static),
        spud_obs=spudcan_positions(basis.obs_dof, g.spudcan_node),
        z_tip_ref=float(leg_model.seabed_params.z_tip_reference),
        interface=leg_model.interface_arrays, seabed=leg_model.seabed_params.arrays(),
        k_gear=float(jp.k_gear), c_gear=float(jp.c_gear), n_gear=float(jp.n_gear),
        r_pinion=float(jp.r_pinion), J_pinion=float(jp.J_pinion), J_rotor=float(jp.J_rotor),
        eta_gear=float(jp.eta_gear), tau_loss=float(loss_torque), hydro_on=hydro_on, hydro=hydro,
        yield_on=leg_model.seabed_params.law == seabed.LAW_YIELD_SURFACE,
        yield_surface=leg_model.seabed_params.yield_arrays())


def state_layout(model, bases) -> StateLayout:
    """The `StateLayout` of ``model`` with one `LegBasis` per leg in ``bases``."""
    bases = (bases,) if isinstance(bases, LegBasis) else tuple(bases)
    h = model.hull
    n_rad = h.n_radiation_states
    return StateLayout(tuple(b.n_x for b in bases), tuple(lg.n_pinions for lg in model.legs), n_rad)


def build_plant(model, bases, cfg: Config | None = None, options: RunOptions = RunOptions()) -> Plant:
    """The right-hand side's arrays for ``model`` with one `LegBasis` per leg in ``bases``.

    ``cfg``: the run's config (default ``model.cfg``); the wave amplitude, phase and
    excitation ramp come from it, everything else from the model.  ``options``: brake
    and radiation damping (`RunOptions`).
    """
    cfg = cfg or model.cfg
    bases = (bases,) if isinstance(bases, LegBasis) else tuple(bases)
    legs = model.legs
    layout = state_layout(model, bases)
    h = model.hull
    # reciprocity makes M_h, C_h, K_h symmetric; their BEM asymmetry (< 1 %, mesh error,
    # docs/hull-bem.md) is removed so that the undamped hull conserves energy
    c_h = _sym(h.time_domain_damping) if options.radiation_damping else np.zeros((6, 6))
    regular = cfg.sea.model == "regular"
    sea = SeaState.from_config(cfg) if regular else IrregularSea.from_config(cfg)
    f_re_sets, f_im_sets, amplitude, omega, phase = h.excitation_component_sets(sea)
    draughts, a_inf, rad_a, rad_block, rad_b, rad_ct, rad_start = h.radiation_arrays()
    if not options.radiation_damping:  # (energy check) the memory states run but act on nothing
        rad_ct = np.zeros_like(rad_ct)
    c = np.ascontiguousarray
    hull_arrays = HullArrays(
        m_inv=c(np.linalg.inv(_sym(h.total_mass))), c_h=c(c_h),
        k_h=c(_sym(h.total_stiffness)), f_re=c(f_re_sets[-1]), f_im=c(f_im_sets[-1]), amplitude=amplitude,
        omega=omega, alpha=phase, ramp=float(cfg.simulation.excitation_ramp_time),
        f_static=c(h.buoyancy_static + h.gravity, dtype=float),
        rad_a=c(rad_a, dtype=float), rad_b=c(rad_b, dtype=float),
        wetted=h.hydrostatics == "wetted_box", box=c(h.box if h.box else np.zeros(4), dtype=float),
        draught=float(h.draught), rho_g=float(h.rho_g), draughts=c(draughts), m_s=c(_sym(h.mass_matrix)),
        a_inf=c(a_inf), f_re_sets=c(f_re_sets), f_im_sets=c(f_im_sets), rad_block=c(rad_block),
        rad_ct=c(rad_ct), rad_start=c(rad_start))
    zeta_max = cfg.simulation.max_modal_damping_ratio
    waves = (leg_hydro.WaveComponents.from_sea_state(sea) if regular
             else leg_hydro.WaveComponents.from_irregular(sea))
    loss = float(getattr(model.machine, "loss_torque", 0.0))
    leg_arrays = tuple(_leg_arrays(lg, b, layout, k, model.a0, model.a1, zeta_max, waves,
                                   cfg.simulation.excitation_ramp_time, loss)
                       for k, (lg, b) in enumerate(zip(legs, bases)))
    mp = model.machine
    n_m = sum(layout.n_p)
    per_machine = lambda v: np.full(n_m, float(v))  # noqa: E731
    machines = MachineArrays(R_s=per_machine(mp.R_s), R_r=per_machine(mp.R_r), L_s=per_machine(mp.L_s),
                             L_r=per_machine(mp.L_r), L_m=per_machine(mp.L_m),
                             pole_pairs=per_machine(mp.pole_pairs))
    return Plant(offset=layout.offsets(), hull=hull_arrays, legs=leg_arrays, machines=machines,
                 brake=bool(options.brake))


@nb.njit(cache=True)
def observed_leg_state(x, xd, lg):
    """Leg displacements and velocities (6 n_nodes,), filled at the observed DOFs."""
    # two matrix-vector products: a third of the time of one (n_obs, n_x) x (n_x, 2) product
    # at these sizes (benchmarks/rhs_cost.py)
    q_obs = lg.T_obs @ x
    v_obs = lg.T_obs @ xd
    q = np.zeros(6 * lg.n_nodes)
    v = np.zeros(6 * lg.n_nodes)
    for i in range(q_obs.shape[0]):
        q[lg.obs_dof[i]] = q_obs[i]
        v[lg.obs_dof[i]] = v_obs[i]
    return q, v


@nb.njit(cache=True)
def spudcan_reaction(q, v, history, lg):
    """The seabed's reaction on leg ``lg``'s spudcan from the leg's DOF vectors ``q``, ``v``
    (6 n_nodes,): force (3,) [N], moment (2,) [N m] at the node, penetration [m].

    `seabed.seabed_reaction` (laws virgin, memory), or `seabed_yield.yield_surface_reaction`
    at the tip (the load reference point, ``arm`` below the node; its moments moved to
    the node as `seabed.seabed_reaction` does).  The penetration is the tip's depth below
    the mudline for every law (results.nc ``penetration``; the impacts and settlement of
    `extremes` count it), also while the yield-surface spudcan hangs in its crater without
    bearing (V = 0): counting bearing instead gave that law 40 "impacts" where its tip left
    the mudline 19 times, as `virgin`'s (docs/seabed-yield-surface.md)."""
    s = lg.spud6
    if not lg.yield_on:
        return _seabed_nb(lg.z_tip_ref + q[s + 2], v[s + 2], q[s], q[s + 1], v[s], v[s + 1],
                          q[s + 3], q[s + 4], v[s + 3], v[s + 4], history, lg.seabed)
    arm = lg.seabed.arm
    w = -(lg.z_tip_ref + q[s + 2])
    V, Hx, Hy, Mx, My = _yield_nb(w, q[s] - arm * q[s + 4], q[s + 1] + arm * q[s + 3], q[s + 3], q[s + 4],
                                  -v[s + 2], history, lg.yield_surface)
    force = np.array([Hx, Hy, V])
    moment = np.array([Mx + arm * Hy, My - arm * Hx])
    return force, moment, max(w, 0.0)


@nb.njit(cache=True)
def _ramp_factor(t, ramp_time):
    """The hull excitation's ramp r(t) (`hull.hull_excitation_at`), for the leg's waves and current."""
    tc = max(t, 0.0)
    if tc < ramp_time:
        return 0.5 * (1.0 - math.cos(math.pi * tc / ramp_time))
    return 1.0


@nb.njit(cache=True)
def _leg_hydro_parts(t, x, xd, q, v, lg):
    """The hydrodynamic loads of `leg_hydro` on one leg, in physical form: the members'
    nodal forces flat (3 n_h,) [N] (`leg_hydro.morison_forces_loop`, node-major on the load
    nodes), the spudcan's gap-dependent-mass forces (5,) on (surge, sway, heave, roll,
    pitch) [N, N m] (`leg_hydro.spudcan_gap_forces`), its drag and wave inertia force (3,)
    [N] (`leg_hydro.spudcan_fluid_forces`), its added mass (5,) [kg, kg m²] and the change
    Δm (5,) from the reference mass in the leg's mass matrix."""
    h = lg.hydro
    r = _ramp_factor(t, h.ramp)
    n_h = h.ref.shape[0]
    F = np.zeros(3 * n_h)
    if n_h > 0:
        n_c = h.cols.shape[0]
        X = np.empty((n_c, 2))
        for i in range(n_c):
            X[i, 0] = x[h.cols[i]]
            X[i, 1] = xd[h.cols[i]]
        QV = h.T_hyd @ X  # one BLAS product for the load nodes' translations and velocities
        F = leg_hydro.morison_forces_loop(h.ref, QV, t, r, h.wave_a, h.wave_omega, h.wave_k, h.depth, h.wave_psi,
                                          h.wave_phase, h.rho, h.end_a, h.end_b, h.axis, h.length, h.diameter,
                                          h.cd, h.cm, h.s_gauss, h.w_gauss, h.z_top, h.current_speed,
                                          h.current_direction, h.current_exponent, h.current_power)
    f_gap = np.zeros(5)
    f_sp = np.zeros(3)
    m5 = h.mass_ref5.copy()
    dmass = np.zeros(5)
    if h.spud_on:
        s = lg.spud6
        if h.spud_seabed:
            m3, dm3 = leg_hydro.spudcan_added_mass_kernel(lg.z_tip_ref + q[s + 2], h.spudcan_radius, h.spudcan_height,
                                                          h.table_x, h.table_c, h.table_tail, h.mass_far3, h.x_min)
            m5 = np.array([m3[1], m3[1], m3[0], m3[2], m3[2]])
            dm5 = np.array([dm3[1], dm3[1], dm3[0], dm3[2], dm3[2]])
            dmass = m5 - h.mass_ref5
            f_gap = leg_hydro.spudcan_gap_forces(v[s:s + 5].copy(), dm5)
        f_sp = leg_hydro.spudcan_fluid_forces(h.spud_ref + q[s:s + 3], v[s:s + 3].copy(), t, r, h.wave_a,
                                              h.wave_omega, h.wave_k, h.depth, h.wave_psi, h.wave_phase, h.rho,
                                              h.spudcan_radius, h.spudcan_height, m5[:3].copy(), h.cd_heave,
                                              h.cd_lateral, h.current_speed, h.current_direction,
                                              h.current_exponent, h.current_power)
    return F, f_gap, f_sp, m5, dmass


@nb.njit(cache=True)
def _leg_hydro_forces(t, x, xd, q, v, f_obs, lg):
    """Hydrodynamic loads of `leg_hydro` on one leg (`_leg_hydro_parts`): returns the
    members' generalised force (n_x,) (through ``T_hyd``), adds the spudcan's drag, wave
    inertia and gap-dependent-mass forces to ``f_obs`` and returns the spudcan's added-mass
    change Δm (5,) on (surge, sway, heave, roll, pitch) for the mass update."""
    h = lg.hydro
    F, f_gap, f_sp, _, dmass = _leg_hydro_parts(t, x, xd, q, v, lg)
    gen = np.zeros(x.shape[0])
    if h.ref.shape[0] > 0:
        gen[h.cols] = F @ h.T_hyd  # = T_hydᵀ F on the coordinates below the cutoff
    if h.spud_on:
        if h.spud_seabed:
            for k in range(5):
                f_obs[lg.spud_obs[k]] += f_gap[k]
        for k in range(3):
            f_obs[lg.spud_obs[k]] += f_sp[k]
    return gen, dmass


def leg_hydro_loads(t: float, x, xd, lg) -> dict:
    """results.nc's hydrodynamic loads of one leg at time ``t`` [s] (``[leg] hydrodynamics =
    morison``): the members' total Morison force (3,) [N], the spudcan's drag and wave
    inertia force (3,) [N], its gap-dependent-mass force (3,) [N] and added mass (3,) [kg]
    on surge, sway, heave."""
    q, v = observed_leg_state(x, xd, lg)
    F, f_gap, f_sp, m5, _ = _leg_hydro_parts(t, x, xd, q, v, lg)
    return {"leg_morison_force": F.reshape(-1, 3).sum(axis=0), "spudcan_fluid_force": f_sp.copy(),
            "spudcan_added_mass_force": f_gap[:3].copy(), "spudcan_added_mass": m5[:3].copy()}


@nb.njit(cache=True)
def _leg_rhs(t, y, dy, tau_m, history, hq, hv, o, lg, brake):
    """One leg instance at time ``t`` [s]: writes its parts of ``dy`` (leg eq. 2.1 in the
    basis with the hydrodynamic loads of `leg_hydro` when on, drivetrain of docs/theory/jack-house.md) and
    returns its interface force on the hull (6,)."""
    xs, vs = o.leg_x + lg.x0, o.leg_v + lg.x0
    x = y[xs:xs + lg.n_x]
    xd = y[vs:vs + lg.n_x]
    pa, ps = o.pinion_angle + lg.p0, o.pinion_speed + lg.p0
    ra, rs = o.rotor_angle + lg.p0, o.rotor_speed + lg.p0
    n_p = lg.n_p
    th_p = y[pa:pa + n_p]
    om_p = y[ps:ps + n_p]
    th_r = y[ra:ra + n_p]
    om_r = y[rs:rs + n_p]
    q, v = observed_leg_state(x, xd, lg)
    qn = q.reshape((lg.n_nodes, 6))
    ia = lg.interface
    f_leg, f_hull, F_rack, F_guide, _ = leg_interface_forces(qn, v.reshape((lg.n_nodes, 6)), hq, hv, th_p, om_p, ia)
    F_sb, M_sb, _ = spudcan_reaction(q, v, history, lg)
    f_obs = f_leg.ravel()[lg.obs_dof]
    for k in range(3):
        f_obs[lg.spud_obs[k]] += F_sb[k]
    f_obs[lg.spud_obs[3]] += M_sb[0]
    f_obs[lg.spud_obs[4]] += M_sb[1]
    dy[xs:xs + lg.n_x] = xd
    if lg.hydro_on:
        gen, dmass = _leg_hydro_forces(t, x, xd, q, v, f_obs, lg)
        acc = lg.g_x + lg.T_obs_t @ f_obs + gen - lg.omega2 * x - lg.damp * xd
        if lg.hydro.spud_seabed:
            # the spudcan's added-mass change near the seabed: (I + U Δm Uᵀ)⁻¹ (Woodbury)
            acc = leg_hydro.spudcan_mass_update(acc, lg.hydro.spud_U, lg.hydro.spud_G, dmass)
        dy[vs:vs + lg.n_x] = acc
    else:
        f_x = lg.T_obs_t @ f_obs
        for i in range(lg.n_x):  # g + Tᵀ f − ω² x − c ẋ, no temporaries
            dy[vs + i] = lg.g_x[i] + f_x[i] - lg.omega2[i] * x[i] - lg.damp[i] * xd[i]
    tau_g = _drive_torques_nb(th_p, om_p, th_r, om_r, lg.k_gear, lg.c_gear, lg.n_gear)
    # exact mesh torque r_p (1 + ∂w_rack/∂s) F: the contact point moves with θ_p, and the
    # guides' contact points move with the mean pinion angle
    slope = rack_slope_nb(qn, th_p, ia)
    g_slope = _guide_slope_nb(qn, th_p, ia)
    tau_guides = lg.r_pinion / n_p * np.sum(F_guide.reshape((-1, 2)) * g_slope)
    # losses: gear-tooth friction on the pinions, the machines' shaft loss torque
    tau_fric = gear_friction_nb(lg.r_pinion * (1.0 + slope) * F_rack, om_p, lg.eta_gear,
                                 jacking.GEAR_FRICTION_SMOOTHING_SPEED)
    tau_loss = shaft_loss_nb(om_r, lg.tau_loss, machine.LOSS_SMOOTHING_SPEED)
    alpha_p, alpha_r = _drive_accelerations_nb(tau_g, F_rack, tau_m[lg.p0:lg.p0 + n_p], lg.r_pinion, lg.J_pinion,
                                               lg.J_rotor, lg.n_gear, slope, tau_guides, tau_fric, tau_loss)
    dy[pa:pa + n_p] = om_p
    dy[ps:ps + n_p] = alpha_p
    if brake:
        dy[ra:ra + n_p] = 0.0
        dy[rs:rs + n_p] = 0.0
    else:
        dy[ra:ra + n_p] = om_r
        dy[rs:rs + n_p] = alpha_r
    return f_hull


@nb.njit(cache=True)
def mechanics_rhs(t, y, tau_m, history, P):
    """Derivative of the mechanical state (first ``n_mech`` entries of `StateLayout`).

    ``tau_m`` (n_machines,) machine torques [N m] (positive drives lowering); ``history``
    (n_legs, 6) the seabed histories.  Hull eq. 3.12 (`hull.hull_acceleration_kernel`)
    with the wave excitation summed over its components at ``t``
    (`hull.hull_excitation_sets_at`) and every leg's interface force.  The integrator's
    windows use `mechanics_rhs_excited` with the excitation interpolated instead.
    """
    h = P.hull
    f_sets, _ = _excitation_sets_nb(t, h.f_re_sets, h.f_im_sets, h.amplitude, h.omega, h.alpha, h.ramp)
    return mechanics_rhs_excited(t, y, tau_m, history, P, f_sets)


@nb.njit(cache=True)
def mechanics_rhs_excited(t, y, tau_m, history, P, f_wave_sets):
    """`mechanics_rhs` with the wave excitation of every draught set given: ``f_wave_sets``
    (n_d, 6) [N, N m] at ``t`` (`hull.excitation_at_knots` over an integrator window)."""
    o = P.offset
    h = P.hull
    hq = y[o.hull_q:o.hull_q + 6]
    hv = y[o.hull_v:o.hull_v + 6]
    dy = np.empty_like(y)
    dy[o.hull_q:o.hull_q + 6] = hv
    varying = h.draughts.shape[0] > 1
    k_set, w_set = _draught_interval_nb(h.draught - hq[2], h.draughts)
    if varying:  # draught sets: excitation, memory and A∞ between the two around T − q_3
        f_h = (1.0 - w_set) * f_wave_sets[k_set]
        if w_set != 0.0:
            f_h = f_h + w_set * f_wave_sets[k_set + 1]
    else:
        f_h = f_wave_sets[0].copy()
    n_r = h.rad_a.shape[0]
    if n_r > 0:  # Cummins: the radiation memory μ = C x, x' = A x + B v
        x_r = y[o.hull_radiation:o.hull_radiation + n_r]
        dy[o.hull_radiation:o.hull_radiation + n_r] = _realisation_derivative_nb(h.rad_a, h.rad_block, h.rad_b,
                                                                                 x_r, hv)
        f_h = f_h - _memory_force_nb(x_r, h.rad_ct, h.rad_start, k_set, w_set)
    if h.wetted:
        f_h = f_h + _wetted_box_nb(hq, h.box, h.draught, h.rho_g)
    for k in range(len(P.legs)):
        f_h = f_h + _leg_rhs(t, y, dy, tau_m, history[k], hq, hv, o, P.legs[k], P.brake)
    if varying:
        m_inv = np.linalg.inv(_inertia_nb(h.m_s, h.a_inf, k_set, w_set))
        dy[o.hull_v:o.hull_v + 6] = _hull_acceleration_nb(hq, hv, f_h + h.f_static, m_inv, h.c_h, h.k_h)
    else:
        dy[o.hull_v:o.hull_v + 6] = _hull_acceleration_nb(hq, hv, f_h + h.f_static, h.m_inv, h.c_h, h.k_h)
    return dy


# held stator voltage rotated by ω_u τ (ZOH of a switching state: ω_u = 0)
_voltage_at = nb.njit(cache=True)(machine.rotated_voltage)


@nb.njit(cache=True)
def full_rhs(t, y, u0, omega_u, t_k, history, P):
    """Derivative of the whole state: mechanics plus machine fluxes (eqs. 4.3-4.5)."""
    o = P.offset
    mp = P.machines
    n_m = mp.R_s.shape[0]
    lam_s = y[o.flux_s_ab:o.flux_s_ab + 2 * n_m].reshape((n_m, 2))
    lam_r = y[o.flux_r_ab:o.flux_r_ab + 2 * n_m].reshape((n_m, 2))
    om_r = y[o.rotor_speed:o.rotor_speed + n_m]
    u = _voltage_at(u0, omega_u, t - t_k)
    d_s, d_r, i_s, i_r, tau = _machine_rhs_nb(lam_s, lam_r, u, om_r, mp.R_s, mp.R_r, mp.L_s, mp.L_r, mp.L_m,
                                              mp.pole_pairs)
    dy = np.empty_like(y)
    dy[:o.n_mech] = mechanics_rhs(t, y[:o.n_mech], tau, history, P)
    dy[o.flux_s_ab:o.flux_s_ab + 2 * n_m] = d_s.ravel()
    dy[o.flux_r_ab:o.flux_r_ab + 2 * n_m] = d_r.ravel()
    return dy


@nb.njit(cache=True)
def updated_histories(y, history, P):
    """Every leg's seabed history after an accepted step (`seabed.update_history`)."""
    o = P.offset
    out = np.empty_like(history)
    for k in range(len(P.legs)):
        lg = P.legs[k]
        x = y[o.leg_x + lg.x0:o.leg_x + lg.x0 + lg.n_x]
        # the spudcan node's (u, v, w, θx, θy): its five rows of the basis only
        u, v, w, th_x, th_y = [lg.T_obs[lg.spud_obs[i]] @ x for i in range(5)]
        if lg.yield_on:
            arm = lg.seabed.arm
            out[k] = _yield_history_nb(-(lg.z_tip_ref + w), u - arm * th_y, v + arm * th_x, th_x, th_y, history[k],
                                       lg.yield_surface)
        else:
            out[k] = _history_nb(history[k], lg.z_tip_ref + w, u, v, th_x, th_y, lg.seabed)
    return out


def initial_history(n_legs: int) -> np.ndarray:
    """(n_legs, 6) seabed histories before any contact (`seabed.initial_history`)."""
    return np.ascontiguousarray(np.tile(seabed.initial_history(), (n_legs, 1)))


# =========================================================================== energy, initial state


def _as_bases(bases) -> tuple:
    return (bases,) if isinstance(bases, LegBasis) else tuple(bases)


def mechanical_energy(y, model, bases, P: Plant) -> float:
    """Total mechanical energy [J]: kinetic + elastic + gravity/static-load potential +
    contact springs (mesh with ε = 0, gearbox, guides), every leg.  For the conservation
    test; ``bases`` one `LegBasis` per leg (or the one of a one-leg model).

    With `leg_hydro`: the kinetic energy ½ ẋᵀẋ of the mass-normalised coordinates holds the
    constant added mass; the spudcan's gap-dependent part adds ½ Σ_j Δm_j(gap) v_j² (its
    five DOFs).  Drag only dissipates; the wave and current forces do work from outside."""
    bases = _as_bases(bases)
    lay = state_layout(model, bases)
    b = lay.blocks
    hq, hv = y[b["hull_q"]], y[b["hull_v"]]
    e = 0.0
    for k, la in enumerate(P.legs):
        lb = lay.leg_blocks(k)
        x, xd = y[lb["leg_x"]], y[lb["leg_v"]]
        e += 0.5 * xd @ xd + 0.5 * np.sum(la.omega2 * x * x) - la.g_x @ x
        h = la.hydro
        if la.hydro_on and h.spud_on and h.spud_seabed:
            q5, v5 = h.spud_U.T @ x, h.spud_U.T @ xd
            m3, _ = leg_hydro.spudcan_added_mass_kernel(la.z_tip_ref + q5[2], h.spudcan_radius, h.spudcan_height,
                                                        h.table_x, h.table_c, h.table_tail, h.mass_far3, h.x_min)
            dm = np.array([m3[1], m3[1], m3[0], m3[2], m3[2]]) - h.mass_ref5
            e += 0.5 * float(np.sum(dm * v5 * v5))
    e += 0.5 * hv @ _sym(model.hull.total_mass) @ hv + 0.5 * hq @ P.hull.k_h @ hq - P.hull.f_static @ hq
    for k, (lm, basis) in enumerate(zip(model.legs, bases)):
        lb = lay.leg_blocks(k)
        th_p, om_p = y[lb["pinion_angle"]], y[lb["pinion_speed"]]
        th_r, om_r = y[lb["rotor_angle"]], y[lb["rotor_speed"]]
        jp = lm.jacking_params
        e += 0.5 * jp.J_pinion * om_p @ om_p + 0.5 * jp.J_rotor * om_r @ om_r
        e += 0.5 * jp.k_gear * np.sum((th_r / jp.n_gear - th_p) ** 2)
        q = (basis.T @ y[lb["leg_x"]]).reshape(-1, 6)
        ia = lm.interface_arrays
        delta, d_x, d_y = jacking.contact_gaps(q, hq, th_p, ia)
        e += 0.5 * ia.k_mesh * np.sum(np.maximum(np.abs(delta) - 0.5 * ia.backlash, 0.0) ** 2)
        e += 0.5 * ia.k_guide * np.sum(np.maximum(np.abs(d_x) - ia.clearance, 0.0) ** 2
                                       + np.maximum(np.abs(d_y) - ia.clearance, 0.0) ** 2)
    return float(e)


def initial_state(model, bases, layout: StateLayout, controller, cfg: Config, v_dc: float,
                  brake: bool = False):
    """Initial state vector and the command held from t = 0 (docs/architecture.md).

    ``equilibrium``: every leg hanging in its pinions (`jack_house_linear.static_hanging_state`), the
    hull at its draught, all moving rigidly at the initial setpoint v*(0) (0 with a
    ramp), machines at the steady state that gives the hanging torque.  ``trivial``
    (thesis): undeformed legs at rest, zero pinion and rotor angles; the machines still
    start at their steady state (a zero-flux start would need a magnetising phase).
    """
    y = np.zeros(layout.n)
    b = layout.blocks
    v0 = 0.0 if brake else float(controller.leg_speed_setpoint(0.0)) if controller is not None else 0.0
    tau_m0 = []
    for k, (lm, basis) in enumerate(zip(model.legs, _as_bases(bases))):
        lb = layout.leg_blocks(k)
        hang, jp, M = lm.hanging, lm.jacking_params, lm.M_leg
        tau_leg = hang.tau_machine
        if cfg.simulation.initial_state == "equilibrium":
            y[lb["leg_x"]] = basis.T.T @ (M @ hang.leg_q.ravel())
            y[lb["pinion_angle"]] = hang.theta_pinion
            # pinion balance with the exact mesh torque r_p (1 + ∂w/∂s) F (`jacking.rack_slope`)
            slope = jacking.rack_slope(hang.leg_q, hang.theta_pinion, lm.interface_arrays)
            tau_g = -jp.r_pinion * (1.0 + slope) * hang.F_pinion
            y[lb["rotor_angle"]] = jp.n_gear * (hang.theta_pinion + tau_g / jp.k_gear)
            tau_leg = tau_g / jp.n_gear
            # rigid lowering at v0: every translational z DOF at -v0
            v_leg = np.zeros(lm.geometry.n_dof)
            v_leg[2::6] = -v0
            y[lb["leg_v"]] = basis.T.T @ (M @ v_leg)
            y[lb["pinion_speed"]] = v0 / jp.r_pinion
            y[lb["rotor_speed"]] = jp.n_gear * v0 / jp.r_pinion
        tau_m0.append(np.broadcast_to(tau_leg, (lm.n_pinions,)))
    command = None
    if controller is not None:
        init = controller.initial_command(0.0, np.concatenate(tau_m0), v_dc)
        y[b["flux_s_ab"]] = np.asarray(init.lambda_s_ab).ravel()
        y[b["flux_r_ab"]] = np.asarray(init.lambda_r_ab).ravel()
        command = init.command
    return y, command


def leg_interface_at(y, layout: StateLayout, P: Plant, k: int):
    """`jacking.interface_forces` of leg ``k`` at state ``y`` (velocities as in ``y``)."""
    lb, b = layout.leg_blocks(k), layout.blocks
    la = P.legs[k]
    q, v = observed_leg_state(y[lb["leg_x"]], y[lb["leg_v"]], la)
    return leg_interface_forces(q.reshape(-1, 6), v.reshape(-1, 6), y[b["hull_q"]], y[b["hull_v"]],
                      y[lb["pinion_angle"]], y[lb["pinion_speed"]], la.interface)
