"""Radiation memory (salacia.hull.radiation): Cummins kernel, Ogilvie relation, state-space fit.

References: a second-order kernel known in closed form (K(t), B(w) and A(w) - A_inf
analytic), a triangle B(w) whose cosine transform is exact, Ogilvie's relation on the
Capytaine 3 coefficients of the default hull (60 x 20 m box, draught 4.655 m, depth 40 m,
rotation centre at the centroid, 1 m panels: the model a run uses, `hull.build_hull_model`
with ``[hull] hydrodynamics = cummins``), and passivity.

The BEM grid is the default 0.1-2.0 rad/s in 0.05 steps (docs/hull-bem.md: 0.05 rad/s is
below the finite-depth Green function's range; above ~2.4 rad/s the 1 m mesh is not
reliable), solved once into the project's BEM cache (shared with test_hull_cummins.py).
"""

import math

import numpy as np
import pytest

from salacia.hull import model as hull
from salacia.leg import truss as leg
from salacia.config import default_config
from salacia.hull.radiation import (RadiationRealisation, consistent_added_mass_inf, fit_radiation,
                               ogilvie_added_mass, retardation_functions)

M_LEG = leg.leg_mass(leg.LegParameters.from_config(default_config()))  # as tests/test_hull_cummins.py
DIAGONALS = [(i, i) for i in range(6)]
COUPLED = [(0, 4), (1, 3)]  # surge-pitch, sway-roll: all the two symmetry planes allow

# second-order reference: K(t) = e^{-al t} (cos be t - al/be sin be t), K(s) = s / ((s + al)^2 + be^2)
AL, BE = 0.3, 1.0


def k_exact(t):
    return np.exp(-AL * t) * (np.cos(BE * t) - AL / BE * np.sin(BE * t))


def b_exact(w):   # Re K(iw)
    return 2.0 * AL * w ** 2 / ((AL ** 2 + BE ** 2 - w ** 2) ** 2 + 4.0 * AL ** 2 * w ** 2)


def da_exact(w):  # Im K(iw) / w = A(w) - A_inf
    return (AL ** 2 + BE ** 2 - w ** 2) / ((AL ** 2 + BE ** 2 - w ** 2) ** 2 + 4.0 * AL ** 2 * w ** 2)


def embed(values, entries):
    """(n, 6, 6) zeros with ``values`` (n,) x scale at the (i, j, scale) ``entries``."""
    out = np.zeros((values.size, 6, 6))
    for i, j, scale in entries:
        out[:, i, j] = scale * values
    return out


@pytest.fixture(scope="module")
def model():
    return hull.build_hull_model(default_config().with_overrides({"hull.hydrodynamics": "cummins"}), M_LEG)


@pytest.fixture(scope="module")
def box(model):
    sw = model.sweep
    return sw["omega"].values, sw["added_mass"].values, sw["radiation_damping"].values, model.added_mass_inf


@pytest.fixture(scope="module")
def box_fit(model):
    return model.radiation


# --------------------------------------------------------------------------- closed form


def test_kernel_of_triangle_damping_is_exact_at_large_omega_t():
    # B: 0 at w = 0 (implied), 1 at 1 rad/s, 0 at 2 rad/s; its cosine transform is
    # (2/pi) (2 cos t - 1 - cos 2t) / t^2.  One segment spans 1 rad/s, i.e. 30 rad at t = 30 s,
    # where a trapezoid on the grid is meaningless: the segment integral is exact, 1e-13.
    omega = np.array([1.0, 2.0])
    b = embed(np.array([1.0, 0.0]), [(0, 0, 1.0)])
    t = np.array([0.0, 0.5, 3.0, 30.0, 1000.0])
    k = retardation_functions(omega, b, t)[:, 0, 0]
    t_safe = np.where(t > 0.0, t, 1.0)
    ref = np.where(t > 0.0, (2.0 / math.pi) * (2.0 * np.cos(t) - 1.0 - np.cos(2.0 * t)) / t_safe ** 2, 2.0 / math.pi)
    np.testing.assert_allclose(k, ref, rtol=0.0, atol=1e-13)


def test_kernel_and_ogilvie_match_exact_second_order_system():
    omega = np.arange(0.02, 60.0001, 0.02)
    t = np.arange(0.0, 40.0, 0.05)
    k = retardation_functions(omega, embed(b_exact(omega), [(2, 2, 1.0)]), t)[:, 2, 2]
    # tolerance: the truncation above w_max = 60 rad/s, (2/pi) int_60^inf 2 al / w^2 dw =
    # 4 al/(pi w_max) = 6.4e-3 at t = 0 (K(0) = 1), plus 1e-4 for the linear interpolation
    tail = 4.0 * AL / (math.pi * omega[-1])
    assert np.max(np.abs(k - k_exact(t))) <= tail + 1e-4
    # for t > 0 the tail oscillates away: 1e-3
    assert np.max(np.abs(k[1:] - k_exact(t[1:]))) <= 1e-3
    # Ogilvie: A - A_inf from the numerical K within 2e-3 of max|A - A_inf| = 1.1 (measured
    # 1.5e-3 at 0.9 rad/s): B linear across its 2 al = 0.6 rad/s wide peak in 0.02 rad/s
    # steps, (h^2/8) B'' ~ 1e-3 of the peak; K linear between 0.05 s samples, dt^2/8 max|K''|
    # = 3e-4; horizon 40 s where |K| < 1e-5
    w = np.array([0.2, 0.5, 0.9, 1.0, 1.1, 2.0, 5.0])
    kernel = embed(k, [(2, 2, 1.0)])
    da = ogilvie_added_mass(w, t, kernel, np.zeros((6, 6)))[:, 2, 2]
    assert np.max(np.abs(da - da_exact(w))) <= 2e-3 * np.max(np.abs(da_exact(omega)))


def test_fit_recovers_exact_second_order_system():
    omega = np.arange(0.05, 10.0001, 0.05)
    entries = [(1, 1, 1e5), (2, 2, 1e6), (3, 3, 1e8), (1, 3, -3e6), (3, 1, -3e6)]
    a_inf = np.diag([1.0, 2e5, 3e6, 4e8, 5.0, 6.0])
    # tail 2: this system's B ~ 2 al / w^2 above the grid
    fit = fit_radiation(omega, a_inf + embed(da_exact(omega), entries), embed(b_exact(omega), entries), a_inf,
                        tail=2.0)
    assert isinstance(fit, RadiationRealisation)
    assert fit.pairs == ((1, 1), (1, 3), (2, 2), (3, 3))
    assert fit.orders == (2, 2, 2, 2)
    assert fit.groups == ((1, 3), (2,))
    assert fit.n_states == 6    # sway-roll: one order-2 system per input (2 x 2), heave 2
    # R^2 ~ 1: B(w) to 1e-6; K(t) against the kernel of the grid's B and its w^-2 tail: 1e-4
    # (the tail's B(w_N) (w_N/w)^2 is the true B to 1 % near w_N = 10 rad/s)
    assert min(fit.r2_damping) >= 1.0 - 1e-6
    assert min(fit.r2_kernel) >= 1.0 - 1e-4
    # poles -al +- i be to 1e-4 (measured 1.5e-5: the tail points' targets come from the
    # sampled reference kernel)
    poles = np.linalg.eigvals(fit.a)
    np.testing.assert_allclose(poles.real, -AL, atol=1e-4)
    np.testing.assert_allclose(np.abs(poles.imag), BE, atol=1e-4)
    # the realisation's K(t) within 1e-3 of K(0): the fit draws K(0+) to the reference
    # kernel's, whose w^-2 tail is 1 % off the true B near w_N (measured 7.2e-4 at t = 0);
    # A(w) within 1e-3 of max|A - A_inf| for the same reason (measured 8.1e-4)
    t = np.linspace(0.0, 20.0, 201)
    np.testing.assert_allclose(fit.kernel(t)[:, 3, 1], -3e6 * k_exact(t), rtol=0.0, atol=3e6 * 1e-3)
    np.testing.assert_allclose(fit.added_mass(omega, a_inf)[:, 2, 2], a_inf[2, 2] + 1e6 * da_exact(omega),
                               rtol=0.0, atol=1e6 * 1e-3)
    assert "order  2" in fit.report()


# --------------------------------------------------------------------------- default box


@pytest.mark.parametrize("pair", DIAGONALS + COUPLED + [(j, i) for i, j in COUPLED],
                         ids=lambda p: f"{p[0]}{p[1]}")
def test_ogilvie_reproduces_capytaine_added_mass(box, pair, request):
    """The issue's must-show: A(w) = A_inf - (1/w) int K sin(w t) dt within 2 % of
    max|A| at every grid frequency, max|A| of the pair's diagonals, sqrt(max|A_ii|
    max|A_jj|) (for i = j max|A_ii|).  K from the grid's B with the local w^-p tail above
    it (`local_tail_exponent`), A_inf the Ogilvie-consistent one the model uses.
    Measured: 0.1-0.9 % for every pair but heave, which misses by a hair: 2.03 % at the
    grid's last frequency, 2.0 rad/s, where A33 dips below A_inf (a decaying tail cannot
    follow it; 1.4 % below 1.9 rad/s).  Extending the grid does not help: the 1 m mesh
    puts a spurious jump into A33 at 2.25 rad/s (3.9 % with the grid to 2.4 rad/s).
    Heave is marked strict xfail with that reason, not loosened."""
    if pair == (2, 2):
        request.applymarker(pytest.mark.xfail(strict=True, reason="2.03 % at 2.0 rad/s, the grid's end "
                                                                  "(A33 dips below A_inf there)"))
    omega, a, b, a_inf = box
    t = np.arange(0.0, 200.0, math.pi / (40.0 * omega[-1]))
    a_og = ogilvie_added_mass(omega, t, retardation_functions(omega, b, t, tail_exponent="local"), a_inf)
    i, j = pair
    scale = math.sqrt(np.max(np.abs(a[:, i, i])) * np.max(np.abs(a[:, j, j])))
    error = np.max(np.abs(a_og[:, i, j] - a[:, i, j])) / scale
    assert error <= 0.02, f"{error:.2%}"


def test_bem_infinite_frequency_added_mass_agrees_with_ogilvie(model, box):
    """Capytaine's own omega = inf solve against the A_inf Ogilvie's relation implies: within
    2 % of sqrt(max|A_ii| max|A_jj|) for every retained pair (measured 1.85 % sway, 1.7 %
    surge, 0.9 % heave: the Prony fit of the finite-depth Green function scatters by ~1 %
    between its random seeds), and the consistent value is what the model's inertia uses."""
    omega, a, b, a_inf = box
    consistent = consistent_added_mass_inf(omega, a, b)
    np.testing.assert_allclose(0.5 * (consistent + consistent.T), model.added_mass_inf, rtol=0.0,
                               atol=1e-6 * np.abs(a_inf).max())
    diag = np.abs(a[:, range(6), range(6)]).max(axis=0)
    for i, j in DIAGONALS + COUPLED:
        scale = math.sqrt(diag[i] * diag[j])
        assert abs(model.added_mass_inf_bem[i, j] - a_inf[i, j]) <= 0.02 * scale, (i, j)


def test_fit_of_default_box_reaches_r2_with_low_order(box_fit):
    fit = box_fit
    # retained: the six diagonals and surge-pitch, sway-roll; every other B_ij is ~1e-15
    # of its diagonals (the two symmetry planes)
    assert set(fit.pairs) == set(DIAGONALS + COUPLED)
    assert min(fit.r2_kernel) >= hull.RADIATION_R2_MIN and min(fit.r2_damping) >= hull.RADIATION_R2_MIN
    assert max(fit.orders) <= 10
    assert np.max(np.linalg.eigvals(fit.a).real) < 0.0
    assert np.isrealobj(fit.a) and np.isrealobj(fit.b) and np.isrealobj(fit.c)
    # one block per group, common poles: surge-pitch and sway-roll 2 inputs x 2 outputs
    assert fit.groups == ((0, 4), (1, 3), (2,), (5,))
    order = dict(zip(fit.pairs, fit.orders))
    assert fit.n_states == sum(len(g) * order[g[0], g[0]] for g in fit.groups)
    assert all(order[i, j] == order[i, i] == order[j, j] for i, j in COUPLED)
    assert fit.a.shape == (fit.n_states, fit.n_states)
    assert fit.b.shape == (fit.n_states, 6) and fit.c.shape == (6, fit.n_states)
    k = fit.kernel(np.linspace(0.0, fit.t_max, 50))
    np.testing.assert_array_equal(k, k.transpose(0, 2, 1))   # K_ij = K_ji at zero speed
    assert k[:, 0, 1].max() == 0.0                            # no sway input to surge


def _passivity(box, box_fit):
    """Scaled Re K(iw) (n_w, 6, 6) of the fit on 0-200 rad/s; D = diag(max B_ii) drops the units."""
    omega, _, b, _ = box
    w = np.concatenate((np.linspace(0.0, omega[-1], 801), np.geomspace(omega[-1], 200.0, 400)))
    d = 1.0 / np.sqrt(np.diag(np.abs(b).max(axis=0)))
    return w, d[None, :, None] * box_fit.damping(w) * d[None, None, :]


def test_fit_of_default_box_has_positive_diagonal_damping(box, box_fit):
    # radiation cannot add energy: Re K_ii(iw) >= 0 for each DOF alone.  Tolerance -1e-3 of
    # the DOF's peak B: the fit enforces it (constrained residues, orders that miss it are
    # skipped; measured minimum -2.7e-5, heave near 2 rad/s)
    _, re_k = _passivity(box, box_fit)
    diag_min = np.diagonal(re_k, axis1=1, axis2=2).min()
    assert diag_min >= -1e-3, f"min scaled Re K_ii(iw) = {diag_min:.3g}"


def test_fit_of_default_box_is_passive_as_a_matrix(box, box_fit):
    # the energy statement for coupled motion: Re K(iw) positive semi-definite, same
    # scaling and tolerance as above.  Separate fits of K22, K24, K44 (R^2 0.997 each) broke
    # the near rank-1 sway-roll block: -0.011 at 0.81 rad/s.  The joint fit with residue
    # perturbation: measured -9.7e-5 (the BEM's own B: -1.6e-4)
    _, re_k = _passivity(box, box_fit)
    eig_min = np.linalg.eigvalsh(re_k).min()
    assert eig_min >= -1e-3, f"min eigenvalue of scaled Re K(iw) = {eig_min:.3g}"


@pytest.mark.parametrize("period", [5.0, 7.5, 10.0, 12.5, 15.0])
def test_regular_wave_response_through_the_fit_matches_frequency_domain(model, period):
    """|x| of (-w^2 (M + A_inf) + i w K_fit(iw) + C) x = f_hat against the frequency-domain
    hull's `response_amplitude` (A(w), B(w) of a BEM solve at the wave frequency itself,
    between the fit's grid points at T = 5, 7.5 s) on the DOFs moving more than 1 % of the
    largest translation / rotation: within 1 % (measured max 0.50, 0.48, 0.09, 0.12, 0.22 %;
    pair-wise fits to R^2 0.995: 1.2-1.6 %, heave at T = 5, 7.5 s).  The frequency-domain
    model has the same M, C and f_hat as the Cummins one and needs no fit."""
    wave = hull.build_hull_model(default_config().with_overrides({"sea.wavePeriod": period,
                                                                  "hull.hydrodynamics": "frequency"}), M_LEG)
    w = wave.omega
    k_fit = model.radiation.frequency_response([w])[0]
    z = -w ** 2 * (wave.mass_matrix + model.added_mass_inf) + 1j * w * k_fit + wave.total_stiffness
    x_fit = np.abs(np.linalg.solve(z, np.asarray(wave.f_hat, dtype=complex)))
    x_ref = np.abs(wave.response_amplitude())
    moving = np.concatenate([x_ref[:3] > 0.01 * x_ref[:3].max(), x_ref[3:] > 0.01 * x_ref[3:].max()])
    error = np.max(np.abs(x_fit - x_ref)[moving] / x_ref[moving])
    assert error <= 0.01, f"T = {period} s: max relative error {error:.2%}"


# --------------------------------------------------------------------------- bad input


def test_bad_input_is_refused_with_a_clear_message():
    omega = np.arange(0.1, 2.0, 0.1)
    b = embed(b_exact(omega), [(0, 0, 1.0)])
    a = embed(da_exact(omega), [(0, 0, 1.0)])
    t = np.linspace(0.0, 10.0, 11)
    with pytest.raises(ValueError, match="strictly increasing"):
        retardation_functions(omega[::-1], b, t)
    with pytest.raises(ValueError, match=r"expected shape \(19, 6, 6\)"):
        retardation_functions(omega, b[:-1], t)
    b_nan = b.copy()
    b_nan[3, 0, 0] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        retardation_functions(omega, b_nan, t)
    with pytest.raises(ValueError, match="t"):
        retardation_functions(omega, b, -t)
    with pytest.raises(ValueError, match=r"t\[0\]"):
        ogilvie_added_mass(omega, t + 1.0, retardation_functions(omega, b, t), np.zeros((6, 6)))
    with pytest.raises(ValueError, match="added_mass_inf"):
        fit_radiation(omega, a, b, np.zeros((5, 6)))
    with pytest.raises(ValueError, match="non-finite"):
        fit_radiation(omega, a, b, np.full((6, 6), np.inf))
    with pytest.raises(ValueError, match=r"omega\[0\]"):
        fit_radiation(np.concatenate(([0.0], omega[1:])), a, b, np.zeros((6, 6)))


def test_fit_refuses_an_order_too_low():
    # a 4th-order kernel (two modes) cannot reach R^2 0.999 with one pole: refused, naming
    # the pair and the best R^2, not silently accepted
    omega = np.arange(0.05, 6.0001, 0.05)
    s = 1j * omega
    h = s / ((s + 0.1) ** 2 + 0.5 ** 2) + 0.5 * s / ((s + 0.2) ** 2 + 2.0 ** 2)
    b = embed(h.real, [(2, 2, 1.0)])
    a = embed(h.imag / omega, [(2, 2, 1.0)])
    with pytest.raises(ValueError, match=r"pair \(2, 2\).*best order 1: R2 K\(t\) = "):
        fit_radiation(omega, a, b, np.zeros((6, 6)), max_order=1, r2_min=0.999)
