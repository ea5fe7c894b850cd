"""Validation of the finite-element leg (thesis 2.3-2.7, 5.2.3, App. A; docs/theory/leg.md).

References, each independent of `salacia.leg.truss`:
- element algebra: symmetry, the six rigid-body fields of a free body (built here), the
  exact mass and rotational inertia of straight members (integrals done here);
- single chord tube cantilever: the exact Timoshenko frequency equation (the 4×4
  boundary determinant of the Timoshenko equations, derived and solved here with brentq),
  Euler-Bernoulli β_n l, (2n−1)c/4L axial and torsional waves, the exact discrete
  dispersion of linear bar elements, PL³/3EI + PL/κGA static tip deflection;
- the leg: member counts and lengths from the thesis' geometry (Tables 5.3-5.5),
  Rayleigh ζ(ω) (eq. 2.14), C3 symmetry of the truss (degenerate surge/sway pairs).
"""

import math

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse as sp
from scipy.optimize import brentq

from salacia import geometrybuilder
from salacia.hull import model as hull
from salacia.jackhouse import contacts as jacking
from salacia.leg import truss as leg
from salacia.jackhouse import linear as jack_house_linear
from salacia.config import load_config

E, NU, RHO = 210e9, 0.3, 7900.0            # steel, thesis Table 5.4
G = E / (2.0 * (1.0 + NU))                  # eq. 5.5
R_OUT, R_IN, L_TUBE = 0.300, 0.225, 5.0     # chord tube, Table 5.5; one bay high
SEC = leg.section_properties(R_OUT, R_IN, NU)


def _translations(modes, n_nodes):
    """Nodal translations (k, n_nodes, 3) of the mode shapes, each scaled to max |.| = 1."""
    t = modes.shapes.T.reshape(-1, n_nodes, leg.N_DOF_NODE)[:, :, :3]
    scale = np.max(np.abs(t.reshape(t.shape[0], -1)), axis=1)
    return t / np.where(scale > 0, scale, 1.0)[:, None, None]


def _rayleigh_damping(M, K, a0, a1):
    """C_s = a0 M_s + a1 K_s (eq. 2.12), csr [N s/m]."""
    return (a0 * sp.csr_matrix(M) + a1 * sp.csr_matrix(K)).tocsr()


@pytest.fixture(scope="module")
def cfg():
    return load_config("config.ini")


@pytest.fixture(scope="module")
def default_leg(cfg):
    params = leg.LegParameters.from_config(cfg)
    geometry = leg.build_leg_geometry(params)
    K, M = leg.leg_matrices(params, geometry)
    return params, geometry, K, M


def rigid_fields(nodes):
    """(6n, 6) rigid-body fields: x, y, z translations; rotations about x, y, z through the origin."""
    n = len(nodes)
    R = np.zeros((n, 6, 6))
    for a in range(3):
        e = np.zeros(3)
        e[a] = 1.0
        R[:, a, a] = 1.0
        R[:, :3, 3 + a] = np.cross(e, nodes)       # u = e × x
        R[:, 3 + a, 3 + a] = 1.0
    return R.reshape(6 * n, 6)


def tube_beam(n_el, direction=(1.0, 0.0, 0.0), mass="consistent", shear=True, rotary=True,
              length=L_TUBE):
    """K, M (dense) of a straight chord tube of n_el elements from the origin along ``direction``."""
    d = np.asarray(direction, float) / np.linalg.norm(direction)
    nodes = np.outer(np.linspace(0.0, length, n_el + 1), d)
    elements = np.column_stack([np.arange(n_el), np.arange(1, n_el + 1)])
    K, M = leg.frame_matrices(nodes, elements, E, G, RHO, SEC.A, SEC.A_s, SEC.I_y, SEC.I_z, SEC.J,
                              mass=mass, rotary_inertia=rotary, shear=shear)
    return nodes, K.toarray(), M.toarray()


def cantilever_frequencies(n_el, dofs, **kw):
    """Natural frequencies [Hz] of the tube along x clamped at node 0, on the local DOFs ``dofs``.

    A straight beam along x decouples exactly: (u) axial, (θx) torsion, (v, θz) and (w, θy)
    bending, so each family is its own eigenproblem (no mode-sorting by shape needed).
    """
    _, K, M = tube_beam(n_el, **kw)
    idx = np.array([6 * i + d for i in range(1, n_el + 1) for d in dofs])
    w2 = sla.eigh(K[np.ix_(idx, idx)], M[np.ix_(idx, idx)], eigvals_only=True)
    return np.sqrt(w2) / (2.0 * np.pi)


# --------------------------------------------------------------------------- exact Timoshenko


def timoshenko_cantilever_det(omega, EI, kGA, rhoA, rhoI, length):
    """Boundary determinant of the clamped-free Timoshenko beam at ω [rad/s] (below cut-off).

    κGA(w'' − ψ') + ρAω² w = 0, EIψ'' + κGA(w' − ψ) + ρIω² ψ = 0.  With e^{λx}:
    κGA·EI λ⁴ + ω²(κGA ρI + ρA EI) λ² + ρAω²(ρIω² − κGA) = 0 → λ² = p² > 0, −q² < 0;
    w = C1 ch px + C2 sh px + C3 cos qx + C4 sin qx, ψ = α_p(C1 sh + C2 ch) + α_q(C3 sin − C4 cos),
    α_p = (κGA p² + ρAω²)/(κGA p), α_q = (ρAω² − κGA q²)/(κGA q).
    Clamped x = 0: w = ψ = 0; free x = l: EIψ' = 0, κGA(w' − ψ) = 0.
    """
    a = kGA * EI
    b = omega**2 * (kGA * rhoI + rhoA * EI)
    c = rhoA * omega**2 * (rhoI * omega**2 - kGA)
    root = math.sqrt(b * b - 4.0 * a * c)
    p = math.sqrt((-b + root) / (2.0 * a))
    q = math.sqrt((b + root) / (2.0 * a))
    ap = (kGA * p * p + rhoA * omega**2) / (kGA * p)
    aq = (rhoA * omega**2 - kGA * q * q) / (kGA * q)
    ch, sh = math.cosh(p * length), math.sinh(p * length)
    co, si = math.cos(q * length), math.sin(q * length)
    A = np.array([[1.0, 0.0, 1.0, 0.0],
                  [0.0, ap, 0.0, -aq],
                  [ap * p * ch, ap * p * sh, aq * q * co, aq * q * si],
                  [(p - ap) * sh, (p - ap) * ch, -(q + aq) * si, (q + aq) * co]])
    return np.linalg.det(A) / ch                       # /ch: keeps the scale O(1)


def timoshenko_cantilever_frequencies(EI, kGA, rhoA, rhoI, length, n_modes=3, f_max=1500.0):
    """First ``n_modes`` roots [Hz] of `timoshenko_cantilever_det`, bracketed on a grid, brentq."""
    omega = np.linspace(1.0, 2.0 * np.pi * f_max, 6000)
    det = np.array([timoshenko_cantilever_det(w, EI, kGA, rhoA, rhoI, length) for w in omega])
    brackets = np.flatnonzero(np.sign(det[:-1]) != np.sign(det[1:]))[:n_modes]
    roots = [brentq(timoshenko_cantilever_det, omega[i], omega[i + 1],
                    args=(EI, kGA, rhoA, rhoI, length), xtol=1e-12, rtol=1e-15) for i in brackets]
    return np.array(roots) / (2.0 * np.pi)


BETA_L = np.array([1.87510407, 4.69409113, 7.85475744])     # clamped-free Euler-Bernoulli roots


def test_timoshenko_reference_reduces_to_euler_bernoulli():
    # Check of the reference itself: κGA → ∞, ρI → 0 must give β_n l; 1e-6 covers the
    # 1e-7 residual shear/rotary terms left at these factors
    EI, rhoA = E * SEC.I_y, RHO * SEC.A
    f = timoshenko_cantilever_frequencies(EI, G * SEC.A_s * 1e7, rhoA, RHO * SEC.I_y * 1e-7, L_TUBE)
    f_eb = BETA_L**2 / L_TUBE**2 * math.sqrt(EI / rhoA) / (2.0 * np.pi)
    np.testing.assert_allclose(f, f_eb, rtol=1e-6)


# --------------------------------------------------------------------------- element algebra


@pytest.mark.parametrize("mass", ["consistent", "lumped"])
@pytest.mark.parametrize("shear, rotary", [(True, True), (False, False), (True, False)])
def test_element_matrices_symmetric(mass, shear, rotary):
    # Local kernel and its rotation R^T Y R (eq. 2.17) before frame_matrices symmetrises;
    # 1e-13 relative: einsum round-off on O(1e11) entries
    l = np.array([5.0, 9.0, math.hypot(5.0, 9.0), 0.7])
    one = np.ones(4)
    K, M = leg.local_element_matrices(l, E * one, G * one, RHO * one, SEC.A * one, SEC.A_s * one,
                                      SEC.I_y * one, 0.5 * SEC.I_z * one, SEC.J * one,
                                      mass == "consistent", rotary, shear)
    for Y in (K, M):
        assert np.max(np.abs(Y - Y.transpose(0, 2, 1))) <= 1e-13 * np.max(np.abs(Y))
    nodes = np.array([[0.0, 0.0, 0.0], [1.0, 2.0, 3.0], [0.0, 0.0, 5.0]])
    lam, _ = leg.element_rotations(nodes, np.array([[0, 1], [0, 2]]))
    R = np.zeros((2, 12, 12))
    for b in range(4):
        R[:, 3 * b:3 * b + 3, 3 * b:3 * b + 3] = lam
    np.testing.assert_allclose(np.einsum("eij,ekj->eik", lam, lam), np.broadcast_to(np.eye(3), (2, 3, 3)),
                               atol=1e-15)                       # Λ orthonormal (eq. 2.19)
    Kg = np.einsum("eji,ejk,ekl->eil", R, K[:2], R)
    assert np.max(np.abs(Kg - Kg.transpose(0, 2, 1))) <= 1e-13 * np.max(np.abs(Kg))


@pytest.mark.parametrize("shear", [True, False])
def test_free_element_has_exactly_six_rigid_body_zero_modes(shear):
    # An oblique element (exercises Λ): K annihilates the six rigid fields built here, and
    # its spectrum has six zeros and six clearly positive values.  1e-12: round-off of
    # K (entries ~1e11) times a field of O(1)
    nodes, K, M = tube_beam(1, direction=(1.0, -2.0, 3.0), shear=shear)
    Rf = rigid_fields(nodes)
    assert np.max(np.abs(K @ Rf)) <= 1e-12 * np.max(np.abs(K)) * np.max(np.abs(Rf))
    ev = np.linalg.eigvalsh(K)
    scale = ev.max()
    assert np.sum(np.abs(ev) < 1e-12 * scale) == 6
    assert np.sort(ev)[6] > 1e-6 * scale         # smallest deformation mode: torsion GJ/l ~ 1e-5 of max


def test_assembled_free_leg_has_exactly_six_rigid_body_zero_modes(default_leg):
    # Dense generalised eigenproblem of the free leg (294 DOF): six frequencies at 0 (round-off,
    # < 1e-3 Hz) and the seventh, the first flexible mode, at Hz level
    _, geometry, K, M = default_leg
    Rf = rigid_fields(geometry.nodes)
    Kd = K.toarray()
    assert np.max(np.abs(Kd @ Rf)) <= 1e-11 * np.max(np.abs(Kd)) * np.max(np.abs(Rf))
    w2 = sla.eigh(Kd, M.toarray(), eigvals_only=True)
    f = np.sqrt(np.abs(w2)) / (2.0 * np.pi)
    assert np.all(f[:6] < 1e-3) and f[6] > 1.0, f[:8]


def exact_member_mass(params):
    """Σ ρ A l of the thesis leg from Tables 5.3-5.5 directly (no leg geometry used)."""
    a_c = math.pi * (params.chord_outer_radius**2 - params.chord_inner_radius**2)
    a_b = math.pi * (params.brace_outer_radius**2 - params.brace_inner_radius**2)
    n, h, b = params.n_bay, params.h_bay, params.b_bay
    return params.density * (a_c * 3 * n * h + a_b * (3 * (n + 1) * b + 3 * n * math.hypot(h, b)))


@pytest.mark.parametrize("mass", ["consistent", "lumped"])
@pytest.mark.parametrize("n_sub", [1, 3])
def test_translational_mass_equals_sum_rho_a_l_plus_spudcan(cfg, mass, n_sub):
    # r^T M r for a unit rigid translation is the total mass, any mass matrix that reproduces
    # rigid translation exactly (consistent: cubic/linear shape functions; lumped: ρAl/2 per
    # node).  1e-12 relative: summation round-off over ~10³ entries
    params = leg.LegParameters.from_config(cfg.with_overrides({
        "simulation.useConsistentMassMethod": mass == "consistent",
        "leg.chordSubdivisions": n_sub}))
    geometry = leg.build_leg_geometry(params)
    _, M = leg.leg_matrices(params, geometry)
    Rf = rigid_fields(geometry.nodes)
    m_exact = exact_member_mass(params) + params.spudcan_mass
    for a in range(3):
        assert abs(Rf[:, a] @ (M @ Rf[:, a]) / m_exact - 1.0) < 1e-12
        # cross terms between translations vanish (no mass coupling x-y-z)
        b = (a + 1) % 3
        assert abs(Rf[:, a] @ (M @ Rf[:, b])) < 1e-12 * m_exact
    assert abs(leg.leg_mass(params) / m_exact - 1.0) < 1e-12


@pytest.mark.parametrize("shear", [True, False])
@pytest.mark.parametrize("rotary", [True, False])
def test_consistent_mass_gives_exact_rigid_rotation_inertia_of_a_member(shear, rotary):
    # A rigid rotation is a linear transverse displacement plus a constant section rotation,
    # which the Timoshenko interpolation reproduces exactly (no shear strain), so Ω^T M Ω is
    # the exact ∫ρA|ω×x|² dl + ρl[I_p (e·ω)² + (rotary) I (1 − (e·ω)²)].  Oblique member;
    # 1e-12: round-off
    nodes, _, M = tube_beam(3, direction=(2.0, -1.0, 3.0), shear=shear, rotary=rotary, length=7.0)
    a, b = nodes[0], nodes[-1]
    e = (b - a) / np.linalg.norm(b - a)
    Rf = rigid_fields(nodes)
    rA, rI, l = RHO * SEC.A, RHO * SEC.I_y, 7.0
    for k in range(3):
        w = np.zeros(3)
        w[k] = 1.0
        # ∫_0^1 |ω × (a + t(b − a))|² dt with ω × a = 0 here (a = origin): |ω × (b−a)|²/3
        exact = rA * l * np.dot(np.cross(w, b - a), np.cross(w, b - a)) / 3.0
        exact += RHO * l * (2.0 * SEC.I_y) * np.dot(e, w) ** 2
        if rotary:
            exact += rI * l * (1.0 - np.dot(e, w) ** 2)
        got = Rf[:, 3 + k] @ M @ Rf[:, 3 + k]
        assert abs(got / exact - 1.0) < 1e-12, (k, got, exact)


# --------------------------------------------------------------------------- cantilever tube


def test_cantilever_tip_deflection_exact_for_any_mesh():
    # Static tip load P: PL³/3EI + PL/(G A_s) is exact for the interdependent Timoshenko
    # element (A.26) with any number of elements; 1e-10: solve round-off
    P = 1.0e5
    for n_el in (1, 4, 10):
        _, K, _ = tube_beam(n_el)
        f = np.zeros(K.shape[0])
        f[6 * n_el + 1] = P                          # v at the tip
        q = np.linalg.solve(K[6:, 6:], f[6:])
        exact = P * L_TUBE**3 / (3.0 * E * SEC.I_z) + P * L_TUBE / (G * SEC.A_s)
        assert abs(q[6 * n_el - 5] / exact - 1.0) < 1e-10


def test_cantilever_bending_matches_exact_timoshenko():
    # 40 elements: O(h²) shear-strain convergence of the Timoshenko element leaves 2e-6,
    # 7e-5, 4e-4 on modes 1-3 (measured); tolerance 1e-3.  Both bending planes.
    f_exact = timoshenko_cantilever_frequencies(E * SEC.I_y, G * SEC.A_s, RHO * SEC.A,
                                                RHO * SEC.I_y, L_TUBE)
    assert np.all(np.diff(f_exact) > 0) and 21.0 < f_exact[0] < 21.5   # 21.23 Hz: sanity of the root scan
    for dofs in ((1, 5), (2, 4)):
        f = cantilever_frequencies(40, dofs)[:3]
        np.testing.assert_allclose(f, f_exact, rtol=1e-3)
        assert np.all(f >= f_exact * (1 - 1e-12))    # consistent mass: Rayleigh-Ritz upper bound


def test_cantilever_bending_matches_euler_bernoulli_without_shear_and_rotary_inertia():
    # β_n l = 1.87510, 4.69409, 7.85476; 10 elements suffice (cubic Hermite, O(h⁴): 2e-4 on mode 3)
    EI, rhoA = E * SEC.I_y, RHO * SEC.A
    f_eb = BETA_L**2 / L_TUBE**2 * math.sqrt(EI / rhoA) / (2.0 * np.pi)
    for n_el in (10, 40):
        f = cantilever_frequencies(n_el, (1, 5), shear=False, rotary=False)[:3]
        np.testing.assert_allclose(f, f_eb, rtol=1e-3)


def test_shear_and_rotary_inertia_lower_the_bending_frequencies():
    # Timoshenko < Euler-Bernoulli for every mode, more for higher modes (shorter waves):
    # the physics the switches control; checked on the exact references too
    f_t = cantilever_frequencies(20, (1, 5))[:3]
    f_eb = cantilever_frequencies(20, (1, 5), shear=False, rotary=False)[:3]
    ratio = f_t / f_eb
    assert np.all(ratio < 1.0) and np.all(np.diff(ratio) < 0.0)


@pytest.mark.parametrize("kind, dofs", [("axial", (0,)), ("torsion", (3,))])
def test_cantilever_axial_and_torsion_quarter_wave_frequencies(kind, dofs):
    # (2n−1)c/4L with c = √(E/ρ) (axial) or c_t = √(G/ρ) (torsion: GJ over ρ I_p, J = I_p for
    # a tube).  80 linear elements: error ≈ (kh)²/24 = 4e-4 on mode 3 → tolerance 1e-3.
    c = math.sqrt((E if kind == "axial" else G) / RHO)
    n = np.arange(1, 4)
    f_exact = (2 * n - 1) * c / (4.0 * L_TUBE)
    np.testing.assert_allclose(cantilever_frequencies(80, dofs)[:3], f_exact, rtol=1e-3)
    # and to round-off: the discrete dispersion of linear elements, k_n = (2n−1)π/2L, h = L/N:
    # consistent ω² = 6c²(1 − cos kh)/(h²(2 + cos kh)), lumped ω² = 2c²(1 − cos kh)/h²
    N = 10
    h, k = L_TUBE / N, (2 * n - 1) * np.pi / (2.0 * L_TUBE)
    w_c = np.sqrt(6.0 * c**2 * (1 - np.cos(k * h)) / (h**2 * (2 + np.cos(k * h))))
    w_l = np.sqrt(2.0 * c**2 * (1 - np.cos(k * h)) / h**2)
    np.testing.assert_allclose(cantilever_frequencies(N, dofs)[:3], w_c / (2 * np.pi), rtol=1e-10)
    np.testing.assert_allclose(cantilever_frequencies(N, dofs, mass="lumped")[:3], w_l / (2 * np.pi),
                               rtol=1e-10)


def test_oblique_cantilever_has_the_spectrum_of_the_aligned_one():
    # Frame invariance of the transformation (2.17-2.21): the same tube along (1, -2, 3) and
    # along x, clamped at node 0, same 12 lowest frequencies; 1e-9: eigen-solver round-off
    def spectrum(direction):
        _, K, M = tube_beam(10, direction=direction)
        return np.sqrt(sla.eigh(K[6:, 6:], M[6:, 6:], eigvals_only=True))[:12]
    np.testing.assert_allclose(spectrum((1.0, -2.0, 3.0)), spectrum((1.0, 0.0, 0.0)), rtol=1e-9)
    np.testing.assert_allclose(spectrum((0.0, 0.0, 1.0)), spectrum((1.0, 0.0, 0.0)), rtol=1e-9)


def test_consistent_and_lumped_converge_to_the_same_frequencies():
    # Bending modes 1-3, axial and torsion mode 1.  The gap |f_c − f_l|/f must fall like h²
    # (ratio ≈ 4 per halving; > 3 asserted) and be below 1e-3 at 80 elements; the
    # consistent values bound from above, the lumped ones from below (measured, both plan
    # families) — the limit lies between them.
    f_exact = timoshenko_cantilever_frequencies(E * SEC.I_y, G * SEC.A_s, RHO * SEC.A,
                                                RHO * SEC.I_y, L_TUBE)
    gaps = []
    for n_el in (10, 20, 40, 80):
        fc = np.concatenate([cantilever_frequencies(n_el, (1, 5))[:3],
                             cantilever_frequencies(n_el, (0,))[:1], cantilever_frequencies(n_el, (3,))[:1]])
        fl = np.concatenate([cantilever_frequencies(n_el, (1, 5), mass="lumped")[:3],
                             cantilever_frequencies(n_el, (0,), mass="lumped")[:1],
                             cantilever_frequencies(n_el, (3,), mass="lumped")[:1]])
        gaps.append(np.abs(fc - fl) / fc)
        assert np.all(fl[:3] < f_exact) and np.all(fc[:3] > f_exact)
    gaps = np.array(gaps)
    assert np.all(gaps[:-1] / gaps[1:] > 3.0), gaps
    assert np.all(gaps[-1] < 1e-3), gaps[-1]


# --------------------------------------------------------------------------- leg geometry


@pytest.mark.parametrize("n_sub", [1, 2])
def test_leg_geometry_tables(cfg, n_sub):
    # Design §5 / thesis Fig. 5.5: counts, member lengths, chord positions, levels, the
    # alternating diagonals, the spudcan node (eq. 5.4) and its three links.  Geometry
    # tolerance 1e-12 m: coordinates are sums of a few O(10 m) numbers.
    params = leg.LegParameters.from_config(cfg.with_overrides({"leg.chordSubdivisions": n_sub}))
    g = leg.build_leg_geometry(params)
    n, h, b = params.n_bay, params.h_bay, params.b_bay
    n_cn = n * n_sub + 1
    assert g.n_nodes == 3 * n_cn + 1
    counts = {t: int(np.sum(g.element_type == t)) for t in (leg.CHORD, leg.HORIZONTAL, leg.DIAGONAL, leg.LINK)}
    assert counts == {leg.CHORD: 3 * n * n_sub, leg.HORIZONTAL: 3 * (n + 1),
                      leg.DIAGONAL: 3 * n, leg.LINK: 3}
    lengths = g.element_length
    tol = 1e-12 * max(1.0, h * n)
    assert np.allclose(lengths[g.element_type == leg.CHORD], h / n_sub, atol=tol)
    assert np.allclose(lengths[g.element_type == leg.HORIZONTAL], b, atol=tol)
    assert np.allclose(lengths[g.element_type == leg.DIAGONAL], math.hypot(h, b), atol=tol)
    # chords: A on +y, B at 210°, C at 330°, radius b/√3, each chord's nodes sorted by z
    r = b / math.sqrt(3.0)
    for c, ang in enumerate((90.0, 210.0, 330.0)):
        xy = g.nodes[g.chord_nodes[c], :2]
        assert np.allclose(xy, r * np.array([math.cos(math.radians(ang)), math.sin(math.radians(ang))]), atol=tol)
        assert np.all(np.diff(g.nodes[g.chord_nodes[c], 2]) > 0)
        assert np.all(g.node_chord[g.chord_nodes[c]] == c)
        assert np.array_equal(g.node_level[g.chord_nodes[c]], np.arange(n_cn))
        el = np.flatnonzero(g.element_chord == c)
        assert len(el) == n * n_sub and np.all(g.element_type[el] == leg.CHORD)
        assert np.all(g.node_chord[g.elements[el]] == c)
    assert np.all(g.element_chord[g.element_type != leg.CHORD] == -1)
    # chord length and total height do not change with subdivision
    assert abs(g.nodes[g.chord_nodes[0, -1], 2] - g.z_chord_bottom - n * h) < tol
    # levels: braces only join level nodes; every level node has 2 horizontals
    np.testing.assert_allclose(g.z_levels, g.z_chord_bottom + h * np.arange(n + 1), atol=tol)
    np.testing.assert_allclose(g.nodes[g.level_nodes, 2], np.repeat(g.z_levels[:, None], 3, 1), atol=tol)
    braces = g.elements[(g.element_type == leg.HORIZONTAL) | (g.element_type == leg.DIAGONAL)]
    assert set(np.unique(braces)) <= set(g.level_nodes.ravel())
    horiz = g.elements[g.element_type == leg.HORIZONTAL]
    assert np.all(np.bincount(horiz.ravel(), minlength=g.n_nodes)[g.level_nodes.ravel()] == 2)
    # diagonals: one per face per bay, spanning adjacent levels, direction alternating bay by
    # bay (sideways K): consecutive diagonals of a face meet at a common level node
    diag = g.elements[g.element_type == leg.DIAGONAL]
    lvl = g.node_level[diag] // n_sub
    assert np.all(np.abs(lvl[:, 1] - lvl[:, 0]) == 1)
    chords = g.node_chord[diag]
    for face in range(3):
        pair = {face, (face + 1) % 3}
        in_face = np.flatnonzero([set(cc) == pair for cc in chords])
        assert len(in_face) == n
        bays = np.minimum(lvl[in_face, 0], lvl[in_face, 1])
        assert np.array_equal(np.sort(bays), np.arange(n))
        order = in_face[np.argsort(bays)]
        top_of = [diag[k][np.argmax(lvl[k])] for k in order]
        bottom_of = [diag[k][np.argmin(lvl[k])] for k in order]
        assert all(top_of[k] == bottom_of[k + 1] for k in range(n - 1))     # zig-zag, not parallel
    # spudcan: on the axis at spudcan_height/2 + clearance (eq. 5.4), tied to the 3 bottom chord nodes
    s = g.spudcan_node
    np.testing.assert_allclose(g.nodes[s], [0.0, 0.0, 0.5 * params.spudcan_height + params.spudcan_clearance],
                               atol=tol)
    assert abs(g.z_spudcan_tip - params.spudcan_clearance) < tol
    links = g.elements[g.element_type == leg.LINK]
    assert np.all(links[:, 0] == s)
    assert sorted(links[:, 1].tolist()) == sorted(g.level_nodes[0].tolist())
    assert np.sum(g.elements == s) == 3 and g.node_chord[s] == -1 and g.node_level[s] == -1


def test_subdivided_leg_converges_to_the_same_frequencies(cfg):
    # Free leg: the Timoshenko chord members are statically exact between joints, so chord
    # subdivision only refines their inertia: modes 7-12 move by 2e-4 from 1 to 2
    # subdivisions and by 2e-5 from 4 to 8 (measured); tolerances 1e-3 and 1e-4.
    def free(n_sub):
        m, _, _ = geometrybuilder.leg_modes(cfg.with_overrides({"leg.chordSubdivisions": n_sub}),
                                            n_modes=12, held=False)
        return m.frequency_hz[6:]
    f1, f2, f4, f8 = (free(n) for n in (1, 2, 4, 8))
    np.testing.assert_allclose(f2, f1, rtol=1e-3)
    np.testing.assert_allclose(f8, f4, rtol=1e-4)


def test_held_leg_converges_under_subdivision(cfg):
    # Held leg: the jack-house springs act between chord nodes through the linear mapping
    # (eq. 2.16), which over-constrains a coarse chord: with 5 m members (default, 1
    # subdivision) the first six modes sit 2.7 %, 2.1 %, 5.7 % (pair, twist, 2nd pair) above
    # the 8-subdivision values (measured).  The sequence must converge: successive changes
    # shrink, and 4 → 8 subdivisions changes < 0.5 %.
    def held(n_sub):
        m, _, _ = geometrybuilder.leg_modes(cfg.with_overrides({"leg.chordSubdivisions": n_sub}), n_modes=6)
        return m.frequency_hz
    f = [held(n) for n in (1, 2, 4, 8)]
    d = [np.max(np.abs(f[k + 1] / f[k] - 1)) for k in range(3)]
    assert d[0] > d[1] > d[2] and d[2] < 5e-3, d
    assert np.all(f[0] > f[-1]) and np.max(f[0] / f[-1] - 1) < 0.07


# --------------------------------------------------------------------------- leg in the jack house


@pytest.fixture(scope="module")
def held_modes(cfg):
    return geometrybuilder.leg_modes(cfg, n_modes=8)


@pytest.fixture(scope="module")
def held_system(cfg, default_leg):
    """K, M of the default leg and the jack-house springs built here from salacia.jackhouse.contacts."""
    params, geometry, K, M = default_leg
    jp = jacking.JackingParameters.from_config(cfg)
    gp = jacking.GuideParameters.from_config(cfg, jp, m_leg=leg.leg_mass(params))
    z_hull = hull.z_hull(cfg.sea.water_depth, cfg.hull.height, cfg.hull.mass,
                         leg.leg_mass(params), cfg.sea.water_density,
                         cfg.hull.length, cfg.hull.width)
    # eq. 5.2 by hand: 40 + 4 − (5e6 + 0.726e6)/(1025·60·20) = 39.345 m
    assert abs(z_hull - (40.0 + 4.0 - (5.0e6 + leg.leg_mass(params)) / (1025.0 * 1200.0))) < 1e-12
    house = jacking.build_jack_house(jp, gp, z_hull, cfg.hull.height,
                                     chord_xy=geometry.nodes[geometry.chord_nodes[:, 0], :2])
    Ki = jack_house_linear.interface_stiffness_matrix(jp, gp, house, geometry.chord_nodes,
                                            geometry.nodes[geometry.chord_nodes, 2], geometry.n_nodes)
    return K, M, Ki


def test_held_leg_modes_match_a_dense_reference_solve(held_modes, held_system):
    # eigsh shift-invert against scipy.linalg.eigh on the dense matrices (an independent
    # solver, springs from salacia.jackhouse.contacts built in the fixture); 1e-9 relative: round-off
    modes, _, _ = held_modes
    K, M, Ki = held_system
    w2 = sla.eigh((K + Ki).toarray(), M.toarray(), eigvals_only=True)[:8]
    np.testing.assert_allclose(modes.omega, np.sqrt(w2), rtol=1e-9)
    S = modes.shapes                                  # M-orthonormal shapes
    np.testing.assert_allclose(S.T @ (M @ S), np.eye(8), atol=1e-9)
    np.testing.assert_allclose(S.T @ ((K + Ki) @ S), np.diag(modes.omega**2),
                               atol=1e-8 * modes.omega[-1] ** 2)


def test_held_leg_surge_sway_pairs_are_degenerate_and_twist_is_single(held_modes):
    # C3 symmetry of the truss and of the jack house: lateral modes come in pairs of equal
    # frequency (1e-8 relative: eigen-solver round-off), twist modes are single.
    # Measured (default config): 1.4486 Hz surge/sway, 1.8668 Hz twist, 4.5631 Hz pair,
    # 5.6214 Hz twist.  NOTE: this is NOT the thesis' order (mode 1 twist, 2-3 surge/sway,
    # Fig. 5.6); with our jack house the surge/sway pair comes first — see docs/leg-modes.md.
    modes, _, _ = held_modes
    f, kinds = modes.frequency_hz, modes.kinds
    assert kinds[:6] == ("surge", "sway", "twist", "surge", "sway", "twist"), kinds
    for i in (0, 3):
        assert abs(f[i + 1] / f[i] - 1.0) < 1e-8
    assert abs(f[2] / f[1] - 1.0) > 0.1 and abs(f[5] / f[4] - 1.0) > 0.1
    assert np.all(f > 1.0) and f[0] < 2.0           # Hz range of a 75 m truss leg with a 300 t spudcan
    # the aligned pair really is along x and along y (> 99 % of the lateral translation)
    t = _translations(modes, len(modes.shapes) // 6)
    for i, axis in ((0, 0), (1, 1)):
        ex, ey = np.sum(t[i, :, 0] ** 2), np.sum(t[i, :, 1] ** 2)
        share = (ex if axis == 0 else ey) / (ex + ey)
        assert share > 0.99, (i, share)


def test_free_leg_first_modes_are_twist_then_surge_sway_pair(cfg):
    # The free leg (no jack house): six rigid-body modes, then mode 1 twist and modes 2-3
    # surge/sway at equal frequency (measured 2.7167 Hz, 4.7439 Hz) — the order and
    # degeneracy the thesis describes for Figure 5.6.  Pair: 1e-8 (round-off).
    modes, _, _ = geometrybuilder.leg_modes(cfg, n_modes=9, held=False)
    f, kinds = modes.frequency_hz, modes.kinds
    assert kinds[:6] == ("rigid",) * 6 and np.all(f[:6] < 1e-3)
    assert kinds[6] == "twist" and set(kinds[7:9]) == {"surge", "sway"}, kinds
    assert abs(f[8] / f[7] - 1.0) < 1e-8 and f[7] > 1.1 * f[6]


def test_rayleigh_coefficients_reproduce_zeta_at_both_frequencies(cfg, held_modes, held_system):
    # eq. 2.14 with the first two distinct non-zero frequencies of the held leg (the surge/
    # sway pair counts once): ζ(ω) = a0/2ω + a1ω/2 = ζ at ω1 and ω2 (1e-12: algebra
    # round-off) and below ζ between them.  Modal check of eq. 2.12 on the held system:
    # C = a0 M + a1 (K + K_support) gives φᵢᵀCφᵢ/(2ωᵢ) = ζ at both modes (1e-8: the
    # round-off of φᵀ(K+Ks)φ = ω²).
    modes, _, _ = held_modes
    K, M, Ki = held_system
    zeta = cfg.simulation.structural_damping_ratio
    w1, w2 = leg.first_two_distinct_frequencies(modes.omega)
    assert abs(w1 - modes.omega[0]) < 1e-12 * w1 and abs(w2 - modes.omega[2]) < 1e-12 * w2
    a0, a1 = leg.rayleigh_coefficients(w1, w2, zeta)
    z = lambda w: a0 / (2.0 * w) + a1 * w / 2.0
    assert abs(z(w1) / zeta - 1) < 1e-12 and abs(z(w2) / zeta - 1) < 1e-12
    assert z(math.sqrt(w1 * w2)) < zeta and z(2 * w2) > zeta
    S = modes.shapes
    C = _rayleigh_damping(M, K + Ki, a0, a1)
    zeta_modal = np.einsum("ik,ik->k", S, C @ S) / (2.0 * modes.omega)
    np.testing.assert_allclose(zeta_modal[:3], zeta, rtol=1e-8)
    np.testing.assert_allclose(zeta_modal, z(modes.omega), rtol=1e-8)


def test_rayleigh_rejects_bad_input():
    with pytest.raises(ValueError, match="omega"):
        leg.rayleigh_coefficients(0.0, 1.0, 0.02)
    with pytest.raises(ValueError, match="zeta"):
        leg.rayleigh_coefficients(1.0, 2.0, -0.1)
    with pytest.raises(ValueError, match="distinct"):
        leg.first_two_distinct_frequencies([0.0, 5.0, 5.0 * (1 + 1e-9)])


def test_axial_force_kernel_compiles_with_numba_and_gives_ea_strain(default_leg):
    # Right-hand-side kernel (architecture.md): numba.njit unchanged, equal to the NumPy
    # result to round-off; physics: a uniform vertical stretch ε of the leg gives N = EA ε in
    # every chord and the vertical projection EA ε (h/l)² in a diagonal, 0 in horizontals
    numba = pytest.importorskip("numba")
    params, geometry, _, _ = default_leg
    s = leg.element_sections(params, geometry)
    ea = s.E * s.A
    eps = 1e-4
    q = np.zeros(geometry.n_dof)
    q[2::6] = eps * geometry.nodes[:, 2]
    kernel = numba.njit(leg.axial_force_kernel)
    N = kernel(q, geometry.nodes, geometry.elements, ea)
    np.testing.assert_allclose(N, leg.axial_force_kernel(q, geometry.nodes, geometry.elements, ea),
                               rtol=1e-14, atol=1e-6)
    d = geometry.nodes[geometry.elements[:, 1]] - geometry.nodes[geometry.elements[:, 0]]
    cos2 = d[:, 2] ** 2 / np.sum(d * d, axis=1)
    np.testing.assert_allclose(N, ea * eps * cos2, rtol=1e-12, atol=1e-9 * ea.max() * eps)
    assert np.all(np.abs(N[geometry.element_type == leg.HORIZONTAL]) < 1e-9 * ea.max() * eps)
