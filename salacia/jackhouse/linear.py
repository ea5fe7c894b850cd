"""The jack house's linear model (docs/theory/jack-house.md): the contacts' kinematic rows on the leg DOFs,
the linearised interface stiffness (the eigen-analysis), the leg hanging in its pinions at
t = 0, the linear share β of the leg moment carried by the pinions, and the guide stiffness
calibrated to a design β on the FE leg.  The contact laws themselves and the drivetrain
are `salacia.jackhouse.contacts`'s; everything here is time-independent (the geometry builder calls
it once).  SI units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from salacia.checks import check_range as _check
from salacia.jackhouse.contacts import (N_CHORDS, GuideParameters, JackHouse, JackingParameters,
                             check_jack_house, guide_stiffness_from_beta, jacking_vertical_stiffness,
                             leg_moments, locate, log)

__all__ = ["beta_observed", "contact_rows", "interface_stiffness_matrix", "rigid_body_modes", "HangingState",
           "static_hanging_state", "MomentShare", "linear_moment_share", "calibrate_guide_stiffness"]



def contact_rows(jacking: JackingParameters, house: JackHouse, chord_nodes, chord_node_z,
                 n_nodes: int, theta_p=None):
    """Kinematic rows of the contacts on the leg DOFs (6 per node) at pinion angles ``theta_p``.

    Returns
    -------
    N_pinion : (n_p, 6 n_nodes) sparse CSR
        ``N_pinion @ q`` = w_rack(s_p) per pinion (linear mapping, eq. 2.16).
    N_guide : (2 n_gp, 6 n_nodes) sparse CSR
        Row ``2 g + d``: the leg's displacement in direction d (0 x, 1 y) at guide point g.

    Raises `JackHouseError` if a contact lies beyond a chord's end nodes.
    """
    chord_nodes = np.asarray(chord_nodes, dtype=np.int64)
    chord_node_z = np.asarray(chord_node_z, dtype=float)
    n_p = house.n_pinions
    theta_p = np.zeros(n_p) if theta_p is None else np.asarray(theta_p, dtype=float)
    check_jack_house(theta_p, house, jacking, chord_node_z)
    n_dof = 6 * n_nodes
    s_p = house.pinion_z0 + jacking.r_pinion * theta_p
    lo, hi, w, _ = locate(chord_node_z, house.pinion_chord, s_p)
    n_lo, n_hi = chord_nodes[house.pinion_chord, lo], chord_nodes[house.pinion_chord, hi]
    rows = np.concatenate((np.arange(n_p), np.arange(n_p)))
    N_pinion = sp.csr_matrix((np.concatenate((1.0 - w, w)),
                              (rows, np.concatenate((6 * n_lo + 2, 6 * n_hi + 2)))),
                             shape=(n_p, n_dof))
    n_gp = house.n_guide_points
    s_g = house.guide_z0 + jacking.r_pinion * np.mean(theta_p)
    lo, hi, w, _ = locate(chord_node_z, house.guide_chord, s_g)
    n_lo, n_hi = chord_nodes[house.guide_chord, lo], chord_nodes[house.guide_chord, hi]
    r = np.arange(2 * n_gp)
    g, d = r // 2, r % 2
    N_guide = sp.csr_matrix((np.concatenate((1.0 - w[g], w[g])),
                             (np.concatenate((r, r)), np.concatenate((6 * n_lo[g] + d, 6 * n_hi[g] + d)))),
                            shape=(2 * n_gp, n_dof))
    return N_pinion, N_guide


def interface_stiffness_matrix(jacking: JackingParameters, guides: GuideParameters,
                               house: JackHouse, chord_nodes, chord_node_z, n_nodes: int,
                               theta_p=None) -> sp.csr_matrix:
    """Linearised interface stiffness on the leg DOFs (6 n_nodes square, sparse CSR) [N/m].

    All pinions in contact with the mean mesh stiffness in series with the gearbox
    (rotor held), ``k_p = 1/(1/k̄ + r_p²/k_g)``; all guide springs in contact (no
    clearance); hull fixed; contacts at ``theta_p`` (default 0: the t = 0 positions).
    ``K = k_p N_pᵀ N_p + k_guide N_gᵀ N_g`` (`contact_rows`).  For the eigen-analysis of
    the leg held by the jack house (docs/theory/leg.md, Rayleigh damping).
    """
    N_p, N_g = contact_rows(jacking, house, chord_nodes, chord_node_z, n_nodes, theta_p)
    K = jacking.k_pinion * (N_p.T @ N_p) + guides.k_guide * (N_g.T @ N_g)
    return sp.csr_matrix(K)


def rigid_body_modes(nodes, centre=(0.0, 0.0, 0.0)) -> np.ndarray:
    """(6 n, 6) rigid-body modes of a 6-DOF-per-node frame: x, y, z translations, then
    small rotations about x, y, z through ``centre`` (u = θ × (x − centre), nodal θ = 1)."""
    x = np.asarray(nodes, dtype=float) - np.asarray(centre, dtype=float)
    n = x.shape[0]
    R = np.zeros((n, 6, 6))
    for j in range(3):  # three axes, not a loop over nodes
        R[:, j, j] = 1.0
        e = np.zeros(3)
        e[j] = 1.0
        R[:, 0:3, 3 + j] = np.cross(e, x)
        R[:, 3 + j, 3 + j] = 1.0
    return R.reshape(6 * n, 6)


@dataclass(frozen=True, eq=False)
class HangingState:
    """Static hanging equilibrium of the leg in the pinions (`static_hanging_state`).

    Attributes
    ----------
    leg_q : (n_nodes, 6) array
        Leg displacements from the reference geometry [m, rad].
    theta_pinion, theta_rotor : (n_p,) arrays
        Pinion and rotor angles [rad] (speeds are zero).
    F_pinion : float
        Force of every pinion on its rack [N] (= weight / n_p).
    tau_gear, tau_machine : (n_p,) arrays
        Gearbox torque on the pinions and machine torques [N m] (negative: holding).
    weight : float
        Weight carried [N].
    resultant : (6,) array
        Resultant of the total load (gravity + pinion forces) on the rigid-body modes
        (forces [N], moments about the origin [N m]); zero for a leg whose centre of
        gravity lies on its axis, else the part the guides would have to carry.
    iterations : int
        Fixed-point iterations on the contact positions.
    """

    leg_q: np.ndarray
    theta_pinion: np.ndarray
    theta_rotor: np.ndarray
    F_pinion: float
    tau_gear: np.ndarray
    tau_machine: np.ndarray
    weight: float
    resultant: np.ndarray
    iterations: int


def static_hanging_state(K_leg, f_gravity, nodes, jacking: JackingParameters, house: JackHouse,
                         chord_nodes, chord_node_z, hull_q=None, reference_node: int | None = None,
                         tol: float = 1e-14, max_iter: int = 50,
                         constrained_modes=(0, 1, 2, 3, 4, 5)) -> HangingState:
    """The leg hanging in the pinions, hull fixed, drives torque-controlled (equal torques).

    Equal machine torques τ_m give, at rest, τ_g = n_g τ_m and τ_g + r_p F = 0 for every
    pinion: each of the n_p pinions carries the same force F = W/n_p, W the leg's weight
    (−Σ z-components of ``f_gravity``).  The leg then solves ``K q = f_g + N_pᵀ F`` with its
    six rigid-body modes constrained (``Rᵀ q = 0``; the hanging leg has no horizontal
    stiffness while the guides are in clearance), plus a vertical rigid shift fixing the
    gauge.  Each pinion angle follows from the contact law,
    ``δ = b/2 + F/k_m(θ_p) = w_hull(P) − r_p θ_p − w_rack(z_P0 + r_p θ_p)``, iterated to a
    fixed point since the contact position depends on θ_p; rotor angles from the gearbox,
    ``θ_r = n_g (θ_p + τ_g/k_g)``.

    Parameters
    ----------
    K_leg : (6 n, 6 n) sparse or dense
        Free leg stiffness [N/m, ...].
    f_gravity : (6 n,) or (n, 6) array
        Gravity load on the leg [N, N m].
    nodes : (n, 3) array
        Reference node positions [m] (for the rigid-body modes).
    jacking, house, chord_nodes, chord_node_z :
        As in `interface_arrays`.
    hull_q : (6,) array, optional
        Hull displacement (default: reference position).
    reference_node : int, optional
        Gauge: this node's vertical displacement is zero (e.g. the spudcan, so that the
        configured clearance holds exactly at t = 0).  Default: mean pinion angle zero.
    constrained_modes : sequence of int
        Rigid-body modes (x, y, z, θx, θy, θz) held by the constraint; default all six (the
        free leg).  When ``K_leg`` includes guide springs in contact only the vertical
        translation (2,) is free of stiffness: pass ``(2,)`` so the guides, not the
        constraint, hold the rest.
    """
    nodes = np.asarray(nodes, dtype=float)
    n_nodes = nodes.shape[0]
    n_dof = 6 * n_nodes
    f_g = np.asarray(f_gravity, dtype=float).reshape(n_dof)
    K = sp.csc_matrix(K_leg)
    if K.shape != (n_dof, n_dof):
        raise ValueError(f"K_leg has shape {K.shape}; expected ({n_dof}, {n_dof}) for {n_nodes} nodes")
    hull_q = np.zeros(6) if hull_q is None else np.asarray(hull_q, dtype=float)
    weight = -float(np.sum(f_g[2::6]))
    if not weight > 0.0:
        raise ValueError(f"leg weight {weight!r} N from f_gravity must be positive (gravity along -z)")
    n_p = house.n_pinions
    F = weight / n_p
    r_p = jacking.r_pinion
    # rotations about the leg's axis (the reference node's x, y: a leg away from the hull
    # centroid gets the same, well-conditioned constraint as one at it)
    axis = (0.0, 0.0) if reference_node is None else (float(nodes[reference_node, 0]), float(nodes[reference_node, 1]))
    R_all = rigid_body_modes(nodes, centre=(axis[0], axis[1], float(np.mean(nodes[:, 2]))))
    R = R_all[:, list(constrained_modes)]
    scale = float(np.mean(np.abs(K.diagonal())))
    A = sp.bmat([[K, sp.csc_matrix(R * scale)], [sp.csc_matrix(R.T * scale), None]], format="csc")
    lu = spla.splu(A)
    n_c = R.shape[1]
    w_p = hull_q[2] + hull_q[3] * house.pinion_r[:, 1] - hull_q[4] * house.pinion_r[:, 0]
    r_z = R_all[:, 2]
    theta = np.zeros(n_p)
    for iteration in range(1, max_iter + 1):
        N_p, _ = contact_rows(jacking, house, chord_nodes, chord_node_z, n_nodes, theta)
        f = f_g + N_p.T @ np.full(n_p, F)
        sol = lu.solve(np.concatenate((f, np.zeros(n_c))))
        q0 = sol[:n_dof]
        k_m = jacking.k_mesh * (1.0 + jacking.eps_mesh * np.cos(jacking.n_teeth * theta))
        delta = 0.5 * jacking.backlash + F / k_m
        theta0 = (w_p - N_p @ q0 - delta) / r_p
        shift = -q0[6 * reference_node + 2] if reference_node is not None else r_p * np.mean(theta0)
        theta_new = theta0 - shift / r_p
        step = np.max(np.abs(theta_new - theta))
        theta = theta_new
        if step <= tol * max(1.0, np.max(np.abs(theta))):
            break
    else:
        raise RuntimeError(f"static_hanging_state: contact positions did not converge in {max_iter} "
                           f"iterations (last change {step:.3e} rad)")
    q = q0 + shift * r_z
    resultant = R_all.T @ f
    if np.max(np.abs(resultant[[0, 1, 3, 4, 5]])) > 1e-6 * weight * max(1.0, np.ptp(nodes[:, 2])):
        log.warning("hanging leg is not balanced on its axis: resultant %s (guides would carry it)",
                    resultant)
    tau_g = np.full(n_p, -r_p * F)
    theta_r = jacking.n_gear * (theta + tau_g / jacking.k_gear)
    return HangingState(leg_q=q.reshape(n_nodes, 6), theta_pinion=theta, theta_rotor=theta_r,
                        F_pinion=F, tau_gear=tau_g, tau_machine=tau_g / jacking.n_gear,
                        weight=weight, resultant=resultant, iterations=iteration)


def beta_observed(m_jacking, m_guides) -> float:
    """Observed jacking share β of the leg bending moment [-] (docs/theory/jack-house.md).

    β = Σ m_jack·m_tot / Σ |m_tot|², m_tot = m_jack + m_guides, the sums over every
    sample and both axes: the least-squares share of the jacking couple in the total,
    weighted by the moment, so that instants with tiny moments (the hanging phase, guides
    in clearance) do not dominate.  ``m_jacking``, ``m_guides`` (..., 2) N m (roll, pitch),
    e.g. (n_t, 2) over a run; for one instant, (2,), it is the share along that moment,
    ``m_j·m_t/|m_t|²``.  NaN when the total moment is zero throughout.
    """
    m_j = np.asarray(m_jacking, dtype=float)
    m_t = m_j + np.asarray(m_guides, dtype=float)
    norm2 = float(np.sum(m_t * m_t))
    return float(np.sum(m_j * m_t) / norm2) if norm2 > 0 else float("nan")


@dataclass(frozen=True, eq=False)
class MomentShare:
    """Static response of the linear leg in the jack house to an applied moment.

    Attributes
    ----------
    beta : float
        Jacking share along the applied moment, ``m_j·m_t/|m_t|²`` [-] (`beta_observed`).
    m_jacking, m_guides : (2,) arrays
        Couples of the pinion and guide forces on the leg (roll, pitch) [N m]
        (`leg_moments`); their sum is minus the applied moment.
    F_rack : (n_p,) array
        Change of the pinion forces on the racks [N], +z up.
    F_guide : (2, 3, 2) array
        Guide forces on the leg [N].
    leg_q : (n_nodes, 6) array
        Leg displacements [m, rad].
    """

    beta: float
    m_jacking: np.ndarray
    m_guides: np.ndarray
    F_rack: np.ndarray
    F_guide: np.ndarray
    leg_q: np.ndarray


def linear_moment_share(K_leg, jacking: JackingParameters, guides: GuideParameters,
                        house: JackHouse, chord_nodes, chord_node_z, n_nodes: int,
                        moment=(1.0e6, 0.0), z_load: float | None = None,
                        theta_p=None) -> MomentShare:
    """Jacking share β of a static moment on the linear FE leg held by the jack house.

    The leg (stiffness ``K_leg``) sits in `interface_stiffness_matrix` (every pinion in
    contact, mesh and gearbox in series with the rotor held; every guide in contact with
    ``guides.k_guide``; hull fixed).  The moment ``(M_x, M_y)`` [N m] is applied as a
    couple of vertical chord forces at reference height ``z_load`` [m] (default: the
    lower guide, where the bending moment of the leg below the hull enters the jack
    house), ``F_c = (M_x y_c − M_y x_c)/Σ y_c²`` on chord c (Σ x_c² = Σ y_c² = s_c²/2),
    mapped linearly to the two chord nodes bracketing ``z_load`` (eq. 2.16).  No net
    force is applied, so the guide couple does not depend on its reference height.

    On a rigid leg this gives the rigid-leg estimate of docs/theory/jack-house.md `design_beta`; on the FE leg the
    chords' axial and the truss' bending/shear compliance inside the jack house lower
    the share of the stiffer path (see `calibrate_guide_stiffness`).
    """
    chord_nodes = np.asarray(chord_nodes, dtype=np.int64)
    chord_node_z = np.asarray(chord_node_z, dtype=float)
    n_dof = 6 * n_nodes
    moment = np.asarray(moment, dtype=float)
    if moment.shape != (2,) or not np.all(np.isfinite(moment)) or not np.any(moment != 0.0):
        raise ValueError(f"moment = {moment!r}: expected a finite, non-zero (M_x, M_y) [N m]")
    N_p, N_g = contact_rows(jacking, house, chord_nodes, chord_node_z, n_nodes, theta_p)
    K = sp.csc_matrix(K_leg) + jacking.k_pinion * (N_p.T @ N_p) + guides.k_guide * (N_g.T @ N_g)
    if z_load is None:
        z_load = house.z_moment_reference
    xy = house.chord_xy
    sum_y2 = float(np.sum(xy[:, 1] ** 2))
    F_chord = (moment[0] * xy[:, 1] - moment[1] * xy[:, 0]) / sum_y2
    chords = np.arange(N_CHORDS)
    lo, hi, w, outside = locate(chord_node_z, chords, np.full(N_CHORDS, float(z_load)))
    if np.any(outside):
        raise ValueError(f"z_load = {z_load!r} m lies outside the chords' nodes")
    f = np.zeros(n_dof)
    np.add.at(f, 6 * chord_nodes[chords, lo] + 2, (1.0 - w) * F_chord)
    np.add.at(f, 6 * chord_nodes[chords, hi] + 2, w * F_chord)
    q = spla.spsolve(K, f)
    # linearised contact laws about the loaded state: δ changes by −w_rack (hull and rotors
    # held), the guide gap by the leg's horizontal displacement
    F_rack = -jacking.k_pinion * (N_p @ q)
    F_guide = (-guides.k_guide * (N_g @ q)).reshape(2, N_CHORDS, 2)
    m_j, m_g = leg_moments(F_rack, F_guide, house)
    beta = beta_observed(m_j, m_g)
    return MomentShare(beta=float(beta), m_jacking=m_j, m_guides=m_g, F_rack=F_rack,
                       F_guide=F_guide, leg_q=q.reshape(n_nodes, 6))


def calibrate_guide_stiffness(beta: float, K_leg, jacking: JackingParameters,
                              guides: GuideParameters, house: JackHouse, chord_nodes,
                              chord_node_z, n_nodes: int, z_load: float | None = None,
                              rtol: float = 1e-10) -> float:
    """k_guide [N/m] for which `linear_moment_share` on the FE leg equals ``beta`` (``fe_leg``).

    β(k_guide) falls monotonically from 1 (no guides) as the guides stiffen; the root is
    found in log k_guide by Brent's method, bracketed within 1e-4 … 1e4 × the rigid-leg
    value (`guide_stiffness_from_beta`).  Raises ValueError if ``beta`` is not reachable.

    On the default leg (config.ini, moment at the lower guide) the rigid-leg k_guide =
    3.79e8 N/m gives β = 0.759 on the FE leg, and even 1e3 × stiffer guides leave
    β ≈ 0.68: the truss' shear and bending compliance between the guides (0 and 16 m)
    and the pinion levels (9-12 m) keeps the jacking share up, so the design β = 0.6 is
    not reachable on this basis (tests/test_jacking.py); β = 0.8 gives k_guide = 2.05e8.
    """
    from dataclasses import replace

    from scipy.optimize import brentq

    _check("design_beta", beta, 0.0, 1.0, lo_open=True, hi_open=True)
    s_chord = float(np.sqrt(2.0 * np.sum(house.chord_xy[:, 1] ** 2)))
    k_rigid = guide_stiffness_from_beta(beta, jacking_vertical_stiffness(jacking), s_chord,
                                        guides.h_guide)

    def residual(log_k):
        g = replace(guides, k_guide=float(np.exp(log_k)))
        return linear_moment_share(K_leg, jacking, g, house, chord_nodes, chord_node_z,
                                   n_nodes, z_load=z_load).beta - beta

    a, b = math.log(k_rigid * 1e-4), math.log(k_rigid * 1e4)
    r_a, r_b = residual(a), residual(b)
    if not r_a > 0.0 > r_b:
        raise ValueError(f"design beta {beta:g} is not reachable on this leg: k_guide in "
                         f"[{math.exp(a):.3g}, {math.exp(b):.3g}] N/m gives beta in "
                         f"[{r_b + beta:.4g}, {r_a + beta:.4g}]")
    return float(np.exp(brentq(residual, a, b, xtol=rtol, rtol=rtol)))
