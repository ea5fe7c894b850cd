"""Hull statics and hydrodynamics (salacia.hull.model; docs/theory/hull.md, thesis 3.5.3, 5.2.2).

References: closed-form box hydrostatics (eqs. 5.1-5.3, metacentric formulas), BEM
consistency relations (reciprocity, positive damping, Haskind), the barge's two
symmetry planes, an independent Gauss-Legendre integration of the Airy pressure of
`salacia.sea.waves` over the hull (sign and phase of f_h), the long-wave hydrostatic limit,
mesh refinement, and an RK45 integration of the hull alone against its RAO.

BEM runs are shared through session fixtures and a temporary cache folder: one
default-mesh (1 m panels) solve for the model, one for seven headings (Haskind), and a
few coarse ones.  The first Capytaine solve in a process also pays ~15 s of start-up.
"""

import math
import os
import time

import numpy as np
import pytest

from salacia.hull import model as hull
from salacia.config import default_config
from salacia.sea.waves import SeaState

RHO, G = 1025.0, 9.81
L_HULL, B_HULL, H_HULL = 60.0, 20.0, 8.0   # thesis Table 5.2 (config defaults)
DEPTH = 40.0
M_LEG = 1.0e6    # kg: draught (5e6 + 1e6)/(rho l b) = 4.878 m, the docs/theory/hull.md reference case
HEADINGS_DEG = np.arange(0.0, 90.1, 15.0)   # quarter circle incl. both ends (Haskind), holds 30°
COUPLED_PAIRS = {(0, 4), (4, 0), (1, 3), (3, 1)}   # surge-pitch, sway-roll: all the two planes allow


@pytest.fixture(scope="session")
def cache_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("bem_cache")


@pytest.fixture(scope="session")
def cfg():
    # the thesis' frequency-domain hull (eq. 3.12: M_h, C_h, f_hat at the wave frequency),
    # which these tests check; the default Cummins hull would also solve its 39-frequency
    # sweep in this fresh cache (tests/test_hull_cummins.py, test_radiation.py check that)
    return default_config().with_overrides({"hull.hydrodynamics": "frequency"})


@pytest.fixture(scope="session")
def model(cfg, cache_dir):
    """Default hull model: T = 8 s, psi_h = 30°, d = 40 m, 1 m panels."""
    return hull.build_hull_model(cfg, M_LEG, cache_dir=cache_dir)


@pytest.fixture(scope="session")
def headings_ds(model, cache_dir):
    """Default mesh at T = 8 s for 7 headings 0..90° (diffraction only adds back-substitutions)."""
    return hull.box_hydrodynamics(L_HULL, B_HULL, model.draught, DEPTH, model.omega, HEADINGS_DEG, RHO, G,
                                  height=H_HULL, cache_dir=cache_dir)


def _normalised(a, ref=None):
    """|a_ij| / sqrt(r_ii r_jj), r = ref or a: terms relative to the diagonal terms they join."""
    r = np.diag(a if ref is None else ref)
    return np.abs(a) / np.sqrt(np.abs(np.outer(r, r)))


def _forbid_solver(monkeypatch):
    def fail(*args, **kwargs):
        raise AssertionError("BEM solver called although the cache holds the result")
    monkeypatch.setattr(hull, "_solve_bem", fail)


def _count_solver(monkeypatch):
    calls = []
    real = hull._solve_bem

    def counting(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)
    monkeypatch.setattr(hull, "_solve_bem", counting)
    return calls


# --------------------------------------------------------------------------- statics


def test_statics_match_eqs_5_1_to_5_3(model, cfg):
    m, l, b, h = cfg.hull.mass, L_HULL, B_HULL, H_HULL
    t = (m + M_LEG) / (RHO * l * b)
    # closed forms, exact up to rounding
    assert model.draught == pytest.approx(t, rel=1e-14)
    assert model.z_hull == pytest.approx(DEPTH + h / 2 - t, rel=1e-14)
    assert model.rotation_centre[2] == pytest.approx(model.z_hull, rel=1e-14)
    expected = m * np.array([1, 1, 1, (b**2 + h**2) / 12, (h**2 + l**2) / 12, (l**2 + b**2) / 12])
    np.testing.assert_allclose(model.mass_matrix, np.diag(expected), rtol=1e-14)
    # static balance at q = 0: buoyancy + hull weight = the leg weight the jacks carry
    assert (model.buoyancy_static + model.gravity)[2] == pytest.approx(M_LEG * G, rel=1e-12)
    # eq. 5.3: the dry hull on its moorings oscillates with T_moor in surge, sway and yaw
    k_moor = np.diag(model.mooring_stiffness)
    for i in (0, 1, 5):
        assert 2 * math.pi / math.sqrt(k_moor[i] / expected[i]) == pytest.approx(cfg.hull.mooring_period, rel=1e-13)
    assert np.all(k_moor[2:5] == 0.0)
    with pytest.raises(ValueError, match="sinks"):
        hull.z_hull(DEPTH, h, m, 1e8, RHO, l, b)


def test_hydrostatic_stiffness_matches_box_metacentric_formulas(model):
    k = model.hydrostatic_stiffness
    t = model.draught
    v = L_HULL * B_HULL * t
    z_g, z_b = H_HULL / 2, t / 2           # above the keel; mass = displaced mass rho V
    k33 = RHO * G * L_HULL * B_HULL
    k44 = RHO * G * L_HULL * B_HULL**3 / 12 - RHO * v * G * (z_g - z_b)
    k55 = RHO * G * B_HULL * L_HULL**3 / 12 - RHO * v * G * (z_g - z_b)
    # Tolerance 1 %.  Heave is exact for a box mesh; roll and pitch carry Capytaine's
    # one-point-per-panel waterplane quadrature error (checked exactly below), 0.32 % here.
    assert k[2, 2] == pytest.approx(k33, rel=1e-10)
    assert k[3, 3] == pytest.approx(k44, rel=0.01)
    assert k[4, 4] == pytest.approx(k55, rel=0.01)
    # the deficit is the midpoint rule's rho g A_wp dy^2/12 (dx^2/12), to rounding
    n_x, n_y, _ = hull.box_resolution(L_HULL, B_HULL, t, 1.0)
    a_wp = L_HULL * B_HULL
    assert k44 - k[3, 3] == pytest.approx(RHO * G * a_wp * (B_HULL / n_y) ** 2 / 12, rel=1e-6)
    assert k55 - k[4, 4] == pytest.approx(RHO * G * a_wp * (L_HULL / n_x) ** 2 / 12, rel=1e-6)
    # symmetric; no restoring in surge, sway, yaw (rows and columns); no heave-roll/pitch
    # coupling with the centre of flotation on the node's vertical
    np.testing.assert_allclose(k, k.T, rtol=0, atol=1e-12 * k[4, 4])
    for i in (0, 1, 5):
        assert np.all(np.abs(k[i]) <= 1e-12 * k[4, 4]) and np.all(np.abs(k[:, i]) <= 1e-12 * k[4, 4])
    off = k - np.diag(np.diag(k))
    assert np.all(np.abs(off) <= 1e-12 * k[4, 4])


@pytest.mark.parametrize("cog_z", [1.0, 6.0, 10.0])
def test_hydrostatic_stiffness_follows_centre_of_gravity(cog_z):
    """-m g (z_G - z_B): raising the centre of gravity lowers roll/pitch restoring one for one."""
    t = 4.878
    k = hull.box_hydrostatic_stiffness(L_HULL, B_HULL, t, RHO, G, cog_z=cog_z, panel_size=1.0).values
    k_ref = hull.box_hydrostatic_stiffness(L_HULL, B_HULL, t, RHO, G, cog_z=t / 2, panel_size=1.0).values
    m_g = RHO * G * L_HULL * B_HULL * t
    # exact linear dependence on z_G (the waterplane term does not depend on it)
    assert k_ref[3, 3] - k[3, 3] == pytest.approx(m_g * (cog_z - t / 2), rel=1e-9)
    assert k_ref[4, 4] - k[4, 4] == pytest.approx(m_g * (cog_z - t / 2), rel=1e-9)
    assert k[2, 2] == pytest.approx(RHO * G * L_HULL * B_HULL, rel=1e-12)


# --------------------------------------------------------------------------- radiation


def test_added_mass_and_damping_are_symmetric_and_damping_is_psd(model):
    m_h, c_h = model.added_mass, model.radiation_damping
    # Reciprocity holds for the exact solution; the collocation BEM breaks it by its
    # discretisation error, so the tolerance is the BEM accuracy of the mesh study
    # (< 2 %, docs/hull-bem.md).  Measured: 0.24 % (M_h), 0.92 % (C_h, sway-roll).
    assert np.max(_normalised(m_h - m_h.T, m_h)) < 0.02
    assert np.max(_normalised(c_h - c_h.T, c_h)) < 0.02
    # energy radiated to infinity is >= 0 for any motion: C_h positive semi-definite
    eig = np.linalg.eigvalsh(0.5 * (c_h + c_h.T))
    assert eig.min() >= -1e-9 * eig.max()
    assert np.all(np.diag(m_h) > 0) and np.all(np.diag(c_h) > 0)
    # the real diagonal: M_h positive definite (kinetic energy of the fluid)
    assert np.linalg.eigvalsh(0.5 * (m_h + m_h.T)).min() > 0


def test_reciprocity_error_shrinks_with_the_mesh(model, cache_dir):
    """The asymmetry is discretisation error: halving the panel size reduces it."""
    coarse = hull.box_hydrodynamics(L_HULL, B_HULL, model.draught, DEPTH, model.omega, 30.0, RHO, G,
                                    panel_size=2.0, height=H_HULL, cache_dir=cache_dir)
    for fine, rough in ((model.added_mass, coarse["added_mass"].values),
                        (model.radiation_damping, coarse["radiation_damping"].values)):
        assert np.max(_normalised(fine - fine.T, fine)) < 0.5 * np.max(_normalised(rough - rough.T, rough))


def test_symmetry_planes_decouple_dofs(model, headings_ds):
    """xOz (port-starboard) and yOz (fore-aft) symmetry leave only surge-pitch and sway-roll."""
    for name, a in (("added_mass", model.added_mass), ("radiation_damping", model.radiation_damping),
                    ("hydrostatic_stiffness", model.hydrostatic_stiffness)):
        n = _normalised(a + np.diag(np.diag(a) == 0))   # guard the zero K_h diagonal
        for i in range(6):
            for j in range(6):
                if i != j and (i, j) not in COUPLED_PAIRS:
                    # Capytaine solves symmetric and antisymmetric parts apart: zero to rounding
                    assert n[i, j] < 1e-9, (name, hull.DOF_NAMES[i], hull.DOF_NAMES[j], n[i, j])
    x = np.abs(headings_ds["excitation_force"].values)     # (heading, dof)
    scale = x.max(axis=0)
    # head sea (0°): no sway, roll, yaw; beam sea (90°): no surge, pitch, yaw
    assert np.all(x[0, [1, 3, 5]] <= 1e-9 * scale[[1, 3, 5]])
    assert np.all(x[-1, [0, 4, 5]] <= 1e-9 * scale[[0, 4, 5]])


def test_symmetric_mesh_solve_matches_full_mesh_solve(model):
    """An independent Capytaine body without reflection symmetry (2 m panels) gives the
    same coefficients, and its couplings vanish by themselves (not by construction)."""
    import capytaine as cpt

    t, cog = model.draught, H_HULL / 2
    res = hull.box_resolution(L_HULL, B_HULL, t, 2.0)
    mesh = cpt.mesh_parallelepiped(size=(L_HULL, B_HULL, t), center=(0, 0, -t / 2), resolution=res,
                                   missing_sides={"top"}, reflection_symmetry=False)
    centre = (0.0, 0.0, cog - t)
    body = cpt.FloatingBody(mesh=mesh, dofs=cpt.rigid_body_dofs(rotation_center=centre), center_of_mass=centre)
    full = hull._solve_bem(body, [model.omega], [math.radians(30.0)], DEPTH, RHO, G)
    sym = hull.box_hydrodynamics(L_HULL, B_HULL, t, DEPTH, model.omega, 30.0, RHO, G, panel_size=2.0,
                                 height=H_HULL)
    dofs = list(hull.DOF_NAMES)
    for name in ("added_mass", "radiation_damping"):
        a_full = full[name].isel(omega=0).sel(influenced_dof=dofs, radiating_dof=dofs) \
            .transpose("influenced_dof", "radiating_dof").values
        # same panels, same equations, another linear-algebra path: agree to solver precision
        np.testing.assert_allclose(a_full, sym[name].values, rtol=0, atol=1e-6 * np.abs(a_full).max())
        n = _normalised(a_full)
        for i in range(6):
            for j in range(6):
                if i != j and (i, j) not in COUPLED_PAIRS:
                    assert n[i, j] < 1e-6, (name, dofs[i], dofs[j], n[i, j])
    x_full = (full["Froude_Krylov_force"] + full["diffraction_force"]).isel(omega=0, wave_direction=0) \
        .sel(influenced_dof=dofs).values
    np.testing.assert_allclose(x_full, sym["excitation_force"].values, rtol=0, atol=1e-6 * np.abs(x_full).max())


# --------------------------------------------------------------------------- excitation


def test_haskind_relation_links_damping_and_excitation(headings_ds):
    """B_jj = K/(8 pi rho g C_g) int |X_j|^2 dbeta (Newman 1977 §6.18) on the default mesh.

    Tolerance 2.5 %: the two sides come from different BEM solutions (radiation
    pressure vs diffraction forces), each with the O(panel) discretisation error of the
    mesh study; measured 0.6-1.6 % at 1 m panels (roll worst), up to 2.8 % at 2 m.
    Seven headings are enough: the periodic trapezoidal rule is spectral (13 headings
    change the integral by 1e-16).
    """
    ds = headings_ds
    b_haskind = hull.haskind_damping(ds["excitation_force"].values, ds["wave_direction"].values,
                                     float(ds["omega"]), DEPTH, RHO, G)
    b_direct = np.diag(ds["radiation_damping"].values)
    np.testing.assert_allclose(b_haskind, b_direct, rtol=0.025)


def _box_surface_quadrature(draught, n_gauss=24):
    """Points (n, 3), weights (n,) [m^2] and outward normals (n, 3) of the wetted box,
    Capytaine-independent: Gauss-Legendre on each face, global frame (keel at d - T)."""
    xg, wg = np.polynomial.legendre.leggauss(n_gauss)
    u, v = (a.ravel() for a in np.meshgrid(xg, xg, indexing="ij"))
    w = np.outer(wg, wg).ravel()
    z_mid = DEPTH - draught / 2
    faces = [  # centre, half-edge 1, half-edge 2, outward normal
        ((0, 0, DEPTH - draught), (L_HULL / 2, 0, 0), (0, B_HULL / 2, 0), (0, 0, -1)),
        ((L_HULL / 2, 0, z_mid), (0, B_HULL / 2, 0), (0, 0, draught / 2), (1, 0, 0)),
        ((-L_HULL / 2, 0, z_mid), (0, B_HULL / 2, 0), (0, 0, draught / 2), (-1, 0, 0)),
        ((0, B_HULL / 2, z_mid), (L_HULL / 2, 0, 0), (0, 0, draught / 2), (0, 1, 0)),
        ((0, -B_HULL / 2, z_mid), (L_HULL / 2, 0, 0), (0, 0, draught / 2), (0, -1, 0)),
    ]
    pts, wts, nrm = [], [], []
    for c, e1, e2, n in faces:
        c, e1, e2 = np.array(c, float), np.array(e1, float), np.array(e2, float)
        pts.append(c + u[:, None] * e1 + v[:, None] * e2)
        wts.append(w * np.linalg.norm(e1) * np.linalg.norm(e2))
        nrm.append(np.broadcast_to(np.array(n, float), (w.size, 3)))
    return np.concatenate(pts), np.concatenate(wts), np.concatenate(nrm)


def test_excitation_convention_matches_time_domain_pressure_integration(cfg, cache_dir, monkeypatch):
    """f_h(t) = Re(f_hat H/2 e^{i(w t + alpha_h)}): its Froude-Krylov part equals the force
    and moment of the incident pressure p = -rho dphi/dt of `salacia.sea.waves` integrated over
    the hull, -int p n dS and -int p (r - r_c) x n dS, at every time, for a nonzero phase
    alpha_h = 40° and oblique heading 30°.  A wrong conjugation or a 90° shift gives
    errors of 140-200 % of the amplitude."""
    _forbid_solver(monkeypatch)   # alpha_h and H do not enter the BEM: the cached solve serves
    cfg40 = cfg.with_overrides({"sea.wavePhase": 40.0})
    model = hull.build_hull_model(cfg40, M_LEG, cache_dir=cache_dir)
    sea = SeaState.from_config(cfg40)
    assert model.wave_phase == pytest.approx(math.radians(40.0)) and model.wave_amplitude == 1.25
    pts, wts, nrm = _box_surface_quadrature(model.draught)
    generalised_normal = np.concatenate([nrm, np.cross(pts - model.rotation_centre, nrm)], axis=1)
    t = np.linspace(0.0, 2 * math.pi / model.omega, 17)
    p = sea.dynamic_pressure(pts[None], t[:, None])           # (n_t, n_points) [Pa]
    f_pressure = -(p * wts) @ generalised_normal              # (n_t, 6) [N, N m]
    f_fk = hull.thesis_excitation(model.bem["Froude_Krylov_force"].values)
    f_model = hull.hull_excitation_kernel(t, f_fk.real, f_fk.imag, model.wave_amplitude, model.omega,
                                          model.wave_phase, 0.0)
    err = np.abs(f_model - f_pressure).max(axis=0) / np.abs(f_pressure).max(axis=0)
    # Capytaine integrates with one point per 1 m panel: O((K dx)^2) ~ 2e-4 error
    # (measured <= 1.7e-4); its roll moment converges as dx^2 from 4.2e-3 (0.5 m panels:
    # 1.1e-3), so roll gets 1 %.
    assert np.all(err[[0, 1, 2, 4, 5]] < 1e-3), err
    assert err[3] < 1e-2, err
    # the model's total excitation uses the same mapping as its FK part
    np.testing.assert_allclose(model.f_hat, hull.thesis_excitation(model.bem["excitation_force"].values))
    np.testing.assert_allclose(model.excitation_force(t),
                               hull.hull_excitation_kernel(t, model.f_hat.real, model.f_hat.imag, 1.25,
                                                           model.omega, model.wave_phase, 0.0))


def test_long_wave_heave_force_is_hydrostatic_and_peaks_under_the_crest(cache_dir):
    """T = 60 s (lambda ~ 1.2 km >> 60 m): f_3(t) -> rho g A_wp eta(centroid, t), diffraction
    included.  Tolerance 5 % / 2°: the next terms are O((K l)^2) and
    w^2 (m + A_33)/K_33 ~ 2-3 % (measured: ratio 0.972, phase lead 0.5°)."""
    omega = 2 * math.pi / 60.0
    draught = 4.878
    ds = hull.box_hydrodynamics(L_HULL, B_HULL, draught, DEPTH, omega, 30.0, RHO, G, panel_size=2.0,
                                height=H_HULL, cache_dir=cache_dir)
    f3 = hull.thesis_excitation(ds["excitation_force"].values)[2]
    # eta = A sin(w t + alpha) at the centroid = Re(-i A e^{i(w t + alpha)}): complex amplitude -i
    ratio = f3 / (RHO * G * L_HULL * B_HULL * -1j)
    assert abs(ratio) == pytest.approx(1.0, abs=0.05)
    assert abs(math.degrees(np.angle(ratio))) < 2.0


def test_unsolvable_frequency_raises_instead_of_returning_nan(tmp_path):
    """Capytaine's finite-depth Green function fails below K d ~ 0.15 and fills NaN."""
    with pytest.raises(ValueError, match="non-finite"):
        hull.box_hydrodynamics(L_HULL, B_HULL, 4.878, DEPTH, 2 * math.pi / 120.0, 30.0, panel_size=4.0,
                               height=H_HULL, cache_dir=tmp_path)
    assert not list(tmp_path.glob("*.nc"))    # nothing cached


# --------------------------------------------------------------------------- equation of motion


def test_time_domain_amplitudes_match_frequency_domain_rao(model):
    """RK45 of (M_s + M_h) a + C_h v + (K_h + K_moor) q = f_h(t) from rest; steady
    amplitudes vs |Z^-1 f_hat| A.  Tolerance 1 %; measured <= 6e-4 (roll, the
    least damped mode, decays with e^-10 over the 60 periods)."""
    res = hull.hull_time_domain_check(model)
    # the reference, built here from the model's matrices
    z = (-model.omega**2 * (model.mass_matrix + model.added_mass) + 1j * model.omega * model.radiation_damping
         + model.hydrostatic_stiffness + model.mooring_stiffness)
    rao = np.abs(np.linalg.solve(z, model.f_hat)) * model.wave_amplitude
    np.testing.assert_allclose(res.amplitude_frequency_domain, rao, rtol=1e-12)
    np.testing.assert_allclose(res.amplitude_time_domain, rao, rtol=0.01)
    # heave is decoupled: the one-DOF RAO |f_3| A / |K_33 - w^2 (m + A_33) + i w C_33|
    w = model.omega
    z33 = (model.hydrostatic_stiffness[2, 2] - w**2 * (model.mass_matrix[2, 2] + model.added_mass[2, 2])
           + 1j * w * model.radiation_damping[2, 2])
    assert res.amplitude_time_domain[2] == pytest.approx(abs(model.f_hat[2]) * model.wave_amplitude / abs(z33),
                                                         rel=0.01)


def test_kernels_compile_with_numba_and_match_numpy(model):
    import numba

    m_inv, c, k, f_re, f_im, amp, omega, alpha, ramp = model.kernel_arrays()
    t = np.linspace(-1.0, 20.0, 23)
    for ramp_time in (0.0, 8.0):
        ref = hull.hull_excitation_kernel(t, f_re, f_im, amp, omega, alpha, ramp_time)
        at_nb = numba.njit(hull.hull_excitation_at)
        np.testing.assert_allclose(np.array([at_nb(ti, f_re, f_im, amp, omega, alpha, ramp_time) for ti in t]),
                                   ref, rtol=1e-13, atol=1e-9)
        at = np.array([hull.hull_excitation_at(ti, f_re, f_im, amp, omega, alpha, ramp_time) for ti in t])
        np.testing.assert_allclose(at, ref, rtol=1e-13, atol=1e-9)
    # ramp: (1 - cos(pi t/T_r))/2, half at T_r/2, full from T_r
    full = hull.hull_excitation_kernel(np.array([4.0, 9.0]), f_re, f_im, amp, omega, alpha, 0.0)
    ramped = hull.hull_excitation_kernel(np.array([4.0, 9.0]), f_re, f_im, amp, omega, alpha, 8.0)
    np.testing.assert_allclose(ramped, full * np.array([[0.5], [1.0]]), rtol=1e-13)
    rng = np.random.default_rng(3)
    q, v, f = rng.standard_normal((3, 6)) * np.array([[1], [0.1], [1e6]])
    a = hull.hull_acceleration_kernel(q, v, f, m_inv, c, k)
    np.testing.assert_allclose(numba.njit(hull.hull_acceleration_kernel)(q, v, f, m_inv, c, k), a, rtol=1e-12)
    # it solves eq. 3.12 for the acceleration
    np.testing.assert_allclose(model.total_mass @ a + c @ v + k @ q, f, rtol=1e-10, atol=1e-6)


def test_excitation_window_interpolates_every_set_within_the_hermite_bound():
    """The integrator's windows interpolate the irregular-sea excitation (`excitation_window`,
    `excitation_at_knots`) instead of summing its components at every stage.  Reference:
    `hull_excitation_at` per set, summed exactly.  Tolerance: the cubic Hermite remainder
    h⁴ max|f⁽⁴⁾|/384 with |f⁽⁴⁾| ≤ Σ a ω⁴ |f̂| (here ≤ 3e-11 of Σ a |f̂|), with a factor 10 and
    1e-12 of Σ a |f̂| for rounding; a piece across the ramp's end, where r'' jumps by
    (π/T_r)²/2, adds h² Δr'' Σ a |f̂| / 8 (measured: 8e-11 of Σ a |f̂|); at the knots and for the derivative the sums are exact (rtol 1e-12, and a
    central difference's O(h²) error for df/dt)."""
    import numba

    rng = np.random.default_rng(7)
    n, n_d = 200, 3
    omega = np.linspace(0.2, 3.0, n)
    amplitude = 0.05 * rng.random(n)
    alpha = rng.uniform(0.0, 2.0 * np.pi, n)
    f_re, f_im = 1e6 * rng.standard_normal((2, n_d, n, 6))
    scale = np.sum(amplitude[:, None] * np.hypot(f_re, f_im), axis=1)  # (n_d, 6) bound of |f|
    window = numba.njit(hull.excitation_window)
    at_knots = numba.njit(hull.excitation_at_knots)
    for ramp_time, t0 in ((0.0, 37.3), (8.0, 0.0), (8.0, 7.999)):
        t1 = t0 + 2.0e-3
        t_knots, f, df = window(t0, t1, f_re, f_im, amplitude, omega, alpha, ramp_time, 2.0e-3)
        piece = np.diff(t_knots)
        assert omega.max() * piece.max() <= hull.EXCITATION_PIECE_PHASE * (1 + 1e-12)
        assert t_knots[0] == t0 and t_knots[-1] == t1
        for t in np.linspace(t0, t1, 17):
            exact = np.array([hull.hull_excitation_at(t, f_re[d], f_im[d], amplitude, omega, alpha, ramp_time)
                              for d in range(n_d)])
            bound = 10 * piece.max() ** 4 / 384 * np.sum(amplitude[:, None] * omega[:, None] ** 4
                                                         * np.hypot(f_re, f_im), axis=1)
            kink = piece.max() ** 2 * 0.5 * (np.pi / ramp_time) ** 2 / 8 if t0 < ramp_time < t1 else 0.0
            got = at_knots(t, t_knots, f, df, np.empty((n_d, 6)))
            assert np.all(np.abs(got - exact) <= bound + (1e-12 + kink) * scale)
        # at the knots: the exact sums, and df/dt against a central difference
        exact_0 = np.array([hull.hull_excitation_at(t0, f_re[d], f_im[d], amplitude, omega, alpha, ramp_time)
                            for d in range(n_d)])
        np.testing.assert_allclose(f[0], exact_0, rtol=1e-12, atol=1e-12 * scale.max())
        dt = 1e-5
        t_c = t0 + 1e-3
        f_sets, df_sets = hull.hull_excitation_sets_at(t_c, f_re, f_im, amplitude, omega, alpha, ramp_time)
        diff = (hull.hull_excitation_sets_at(t_c + dt, f_re, f_im, amplitude, omega, alpha, ramp_time)[0]
                - hull.hull_excitation_sets_at(t_c - dt, f_re, f_im, amplitude, omega, alpha, ramp_time)[0]) / (2 * dt)
        np.testing.assert_allclose(df_sets, diff, rtol=1e-6, atol=1e-7 * scale.max())


# --------------------------------------------------------------------------- cache


def test_second_build_loads_the_cache_without_solving(model, cfg, cache_dir, monkeypatch):
    _forbid_solver(monkeypatch)
    again = hull.build_hull_model(cfg, M_LEG, cache_dir=cache_dir)
    for name in ("added_mass", "radiation_damping", "hydrostatic_stiffness", "f_hat"):
        np.testing.assert_array_equal(getattr(again, name), getattr(model, name))
    assert again.bem.attrs["salacia_cache_key"] == model.bem.attrs["salacia_cache_key"]


def _coarse(cache_dir, heading=30.0, depth=DEPTH):
    return hull.box_hydrodynamics(L_HULL, B_HULL, 4.878, depth, 2 * math.pi / 8, heading, RHO, G, panel_size=4.0,
                                  height=H_HULL, cache_dir=cache_dir)


def test_tampered_cache_file_is_recomputed(tmp_path, monkeypatch):
    import netCDF4

    calls = _count_solver(monkeypatch)
    first = _coarse(tmp_path)
    (path,) = tmp_path.glob("*.nc")
    with netCDF4.Dataset(path, "r+") as nc:     # a 1 % edit of one added-mass value
        nc["added_mass"][0, 2, 2] = nc["added_mass"][0, 2, 2] * 1.01
    again = _coarse(tmp_path)
    assert len(calls) == 2                       # detected (checksum) and solved again
    np.testing.assert_allclose(again["added_mass"].values, first["added_mass"].values, rtol=1e-12)
    _coarse(tmp_path)                            # the rewritten file is valid again
    assert len(calls) == 2


def test_corrupted_or_foreign_cache_files_are_recomputed(tmp_path, monkeypatch):
    calls = _count_solver(monkeypatch)
    first = _coarse(tmp_path)
    (path,) = tmp_path.glob("*.nc")
    size = path.stat().st_size
    with open(path, "r+b") as fh:                # truncated file (crash of a foreign writer)
        fh.truncate(size // 2)
    _coarse(tmp_path)
    assert len(calls) == 2
    # another input set's (valid) file under this key's name: key mismatch, recomputed
    other = _coarse(tmp_path, heading=60.0)
    assert len(calls) == 3
    other_path = next(p for p in tmp_path.glob("*.nc") if p != path)
    os.replace(other_path, path)
    again = _coarse(tmp_path)
    assert len(calls) == 4
    np.testing.assert_allclose(again["excitation_force"].values, first["excitation_force"].values, rtol=1e-12)
    assert not np.allclose(other["excitation_force"].values, first["excitation_force"].values)


def test_inputs_that_change_the_results_change_the_cache_key(tmp_path):
    base = _coarse(tmp_path)
    keys = {base.attrs["salacia_cache_key"]}
    for ds in (_coarse(tmp_path, heading=45.0), _coarse(tmp_path, depth=60.0),
               hull.box_hydrodynamics(L_HULL, B_HULL, 4.878, DEPTH, 2 * math.pi / 8, 30.0, 1000.0, G,
                                      panel_size=4.0, height=H_HULL, cache_dir=tmp_path),
               hull.box_hydrodynamics(L_HULL, B_HULL, 4.878, DEPTH, 2 * math.pi / 8, 30.0, RHO, G,
                                      panel_size=4.0, cog_z=5.0, cache_dir=tmp_path),
               hull.box_hydrodynamics(L_HULL, B_HULL, 4.878, DEPTH, 2 * math.pi / 8, 30.0, RHO, G,
                                      panel_size=3.0, height=H_HULL, cache_dir=tmp_path)):
        keys.add(ds.attrs["salacia_cache_key"])
    assert len(keys) == 6 and len(list(tmp_path.glob("*.nc"))) == 6


# --------------------------------------------------------------------------- sweep


def test_frequency_sweep_matches_single_frequency_solves(tmp_path):
    omegas = np.array([0.5, 2 * math.pi / 8, 1.1])
    sweep = hull.box_frequency_sweep(L_HULL, B_HULL, 4.878, DEPTH, omegas, 30.0, RHO, G, panel_size=4.0,
                                     height=H_HULL, cache_dir=tmp_path)
    single = _coarse(tmp_path)
    # same mesh, same seeded solver, no lid below 0.8 x the first irregular frequency
    for name in ("added_mass", "radiation_damping", "excitation_force"):
        np.testing.assert_allclose(sweep[name].sel(omega=omegas[1]).values, single[name].values,
                                   rtol=1e-10, atol=1e-10 * np.abs(single[name].values).max())
    assert np.all(sweep["radiation_damping"].values.diagonal(axis1=1, axis2=2) > 0)


def test_sweep_past_the_irregular_frequency_gets_a_lid(tmp_path):
    import json

    omegas = np.array([0.6, 2.0])    # first irregular frequency of the box ~1.56 rad/s (docs/theory/hull.md)
    sweep = hull.box_frequency_sweep(L_HULL, B_HULL, 4.878, DEPTH, omegas, 30.0, RHO, G, panel_size=4.0,
                                     height=H_HULL, cache_dir=tmp_path)
    lid_z = json.loads(sweep.attrs["salacia_inputs"])["lid_z"]
    assert lid_z is not None and -4.878 < lid_z < 0.0
    # the lid changes nothing physical away from the irregular frequency (0.6 rad/s)
    no_lid = hull.box_hydrodynamics(L_HULL, B_HULL, 4.878, DEPTH, 0.6, 30.0, RHO, G, panel_size=4.0,
                                    height=H_HULL, lid=False)
    a, a0 = sweep["added_mass"].sel(omega=0.6).values, no_lid["added_mass"].values
    # a lid is a discretisation change: agree to the coarse mesh's accuracy (~5 %)
    assert np.all(np.abs(np.diag(a) - np.diag(a0)) < 0.05 * np.abs(np.diag(a0)))


# --------------------------------------------------------------------------- mesh convergence


@pytest.mark.slow
def test_mesh_convergence_default_vs_twice_finer(model, cache_dir):
    """Diagonal M_h, C_h and |f_hat| change < 2 % from 1 m to 0.5 m panels.
    Measured (docs/hull-bem.md): <= 0.95 % (roll excitation), 0.5 m solve ~40 s."""
    t0 = time.perf_counter()
    fine = hull.box_hydrodynamics(L_HULL, B_HULL, model.draught, DEPTH, model.omega, 30.0, RHO, G,
                                  panel_size=0.5, height=H_HULL, cache_dir=cache_dir)
    print(f"0.5 m panels: {time.perf_counter() - t0:.1f} s")
    np.testing.assert_allclose(np.diag(model.added_mass), np.diag(fine["added_mass"].values), rtol=0.02)
    np.testing.assert_allclose(np.diag(model.radiation_damping), np.diag(fine["radiation_damping"].values),
                               rtol=0.02)
    np.testing.assert_allclose(np.abs(model.f_hat), np.abs(fine["excitation_force"].values), rtol=0.02)
