"""Validation of the sea models (thesis 3.5.2.2, eqs. 3.9-3.11; docs/theory/sea.md).

References are closed forms (deep- and shallow-water limits of the dispersion
relation) and the boundary-value problem the potential must satisfy, checked by
finite differences: Laplace's equation, the linear free-surface conditions and the
impermeable seabed.  The irregular sea is checked against DNV-RP-C205 §3.5.5 written
out again here, against the regular wave (one component), against the same boundary
-value problem, and by the statistics of a realised 3 h record.
"""

import dataclasses
import math
import time
import warnings

import numpy as np
import pytest
from scipy.integrate import quad

from salacia.config import InputError, default_config
from salacia.geometrybuilder import check_inputs
from salacia.sea.waves import (
    IrregularSea,
    SeaDiscretisationWarning,
    SeaState,
    cos2s_spreading,
    dnv_peak_enhancement,
    irregular_acceleration_kernel,
    irregular_dynamic_pressure_kernel,
    irregular_elevation_kernel,
    irregular_potential_kernel,
    irregular_velocity_kernel,
    jonswap,
    pierson_moskowitz,
    read_spectrum_file,
    realised_spectrum,
    significant_wave_height,
    airy_acceleration_kernel,
    airy_dynamic_pressure_kernel,
    airy_elevation_kernel,
    airy_potential_kernel,
    airy_velocity_kernel,
    group_velocity,
    wave_number,
    wave_number_kernel,
)

G = 9.81


# --------------------------------------------------------------------------- dispersion


def test_dispersion_relative_residual_below_1e12_for_any_depth():
    # Reference: eq. 3.10 itself; residual |w^2 - gK tanh Kd| / w^2 over Kd from 1e-4 to 1e5
    omega = np.logspace(-3, 2, 120)
    for depth in (1e-3, 0.1, 1.0, 40.0, 1e3, 1e5):
        k = wave_number(omega, depth, G)
        residual = np.abs(omega**2 - G * k * np.tanh(k * depth)) / omega**2
        assert residual.max() < 1e-12, (depth, residual.max())


def test_dispersion_deep_water_limit_is_omega_squared_over_g():
    # Reference: Kd -> inf gives K = w^2/g; tanh(Kd) == 1 in double precision for Kd > 19
    omega = np.linspace(0.5, 5.0, 10)
    k = wave_number(omega, 1e4, G)
    assert np.allclose(k, omega**2 / G, rtol=1e-14, atol=0)


def test_dispersion_shallow_water_limit_is_nondispersive():
    # Reference: x tanh x = y, x = Kd, y = w^2 d/g has the series x = sqrt(y)(1 + y/6 + O(y^2));
    # the O(y^2) coefficient is 11/360, so the error bound y^2 is conservative
    depth = 1.0
    y = np.logspace(-8, -2, 7)
    omega = np.sqrt(y * G / depth)
    x = wave_number(omega, depth, G) * depth
    series = np.sqrt(y) * (1.0 + y / 6.0)
    assert np.all(np.abs(x - series) / x < y**2 + 1e-15)
    # leading order: phase speed sqrt(g d)
    assert omega[0] / (x[0] / depth) == pytest.approx(math.sqrt(G * depth), rel=1e-7)


def test_dispersion_scalar_in_scalar_out_and_thesis_wavelength():
    # Reference: T = 8 s, d = 40 m: K d = 2.546 (iterated by hand from eq. 3.10 with the
    # deep-water start K0 = w^2/g = 0.06288 1/m); wavelength 98.7 m
    k = wave_number(2 * math.pi / 8.0, 40.0)
    assert isinstance(k, float)
    assert 2 * math.pi / k == pytest.approx(98.704, abs=1e-3)


def test_group_velocity_limits():
    # Reference: C_g = c/2 in deep water, C_g = sqrt(g d) in shallow water
    assert group_velocity(1.0, 1e4) == pytest.approx(G / 2.0, rel=1e-12)
    assert group_velocity(1e-4, 1.0) == pytest.approx(math.sqrt(G), rel=1e-6)


@pytest.mark.parametrize("omega, depth", [(0.0, 40.0), (-1.0, 40.0), (1.0, 0.0), (1.0, float("nan"))])
def test_dispersion_rejects_bad_input_with_the_value(omega, depth):
    with pytest.raises(ValueError, match="allowed"):
        wave_number(omega, depth)


# --------------------------------------------------------------------------- kinematics

SEA = SeaState(water_depth=40.0, wave_height=2.5, wave_period=8.0,
               wave_phase=math.radians(20.0), wave_direction=math.radians(30.0))


def _random_points(n, rng, z_lo=0.0, z_hi=40.0):
    return np.column_stack([rng.uniform(-50, 50, n), rng.uniform(-50, 50, n), rng.uniform(z_lo, z_hi, n)])


def test_potential_satisfies_laplace_by_finite_differences():
    # Reference: div grad phi = 0 in the fluid. Central second differences with
    # h = 0.05 m (K h = 3e-3): truncation ~(Kh)^2/12 ~ 1e-6 of K^2 |phi|, round-off ~1e-11
    rng = np.random.default_rng(1)
    p = _random_points(50, rng, 1.0, 39.0)
    t = rng.uniform(0, 8, 50)
    h = 0.05
    lap = -6.0 * SEA.potential(p, t)
    for axis in range(3):
        e = np.zeros(3)
        e[axis] = h
        lap = lap + SEA.potential(p + e, t) + SEA.potential(p - e, t)
    lap /= h * h
    scale = SEA.wave_number**2 * np.abs(SEA.potential(p, t)).max()
    assert np.abs(lap).max() < 1e-5 * scale


def test_velocity_is_gradient_and_acceleration_is_time_derivative():
    # Reference: eq. 3.11 u = grad phi and a = du/dt, central differences, O(h^2) ~1e-7
    rng = np.random.default_rng(2)
    p = _random_points(40, rng)
    t = rng.uniform(0, 8, 40)
    h, dt = 0.01, 1e-4
    grad = np.stack([(SEA.potential(p + h * e, t) - SEA.potential(p - h * e, t)) / (2 * h)
                     for e in np.eye(3)], axis=-1)
    u = SEA.velocity(p, t)
    u_scale = SEA.omega * SEA.wave_amplitude / math.tanh(SEA.wave_number * SEA.water_depth)
    assert np.abs(grad - u).max() < 1e-7 * u_scale
    dudt = (SEA.velocity(p, t + dt) - SEA.velocity(p, t - dt)) / (2 * dt)
    assert np.abs(dudt - SEA.acceleration(p, t)).max() < 1e-7 * SEA.omega * u_scale


def test_linear_free_surface_conditions_at_still_water_level():
    # Reference: at z = d the combined condition phi_tt + g phi_z = 0, the dynamic
    # condition eta = -(1/g) phi_t and the kinematic condition eta_t = u_z (finite differences)
    rng = np.random.default_rng(3)
    xy = rng.uniform(-60, 60, (30, 2))
    p = np.column_stack([xy, np.full(30, SEA.water_depth)])
    t = rng.uniform(0, 8, 30)
    dt, dz = 1e-3, 1e-3
    phi = SEA.potential
    phi_tt = (phi(p, t + dt) - 2 * phi(p, t) + phi(p, t - dt)) / dt**2
    e_z = np.array([0.0, 0.0, dz])
    phi_z = (phi(p + e_z, t) - phi(p - e_z, t)) / (2 * dz)
    scale = G * SEA.wave_number * np.abs(phi(p, t)).max()
    assert np.abs(phi_tt + G * phi_z).max() < 1e-5 * scale
    phi_t = (phi(p, t + dt) - phi(p, t - dt)) / (2 * dt)
    eta = SEA.elevation(xy, t)
    assert np.abs(eta + phi_t / G).max() < 1e-6 * SEA.wave_amplitude
    eta_t = (SEA.elevation(xy, t + dt) - SEA.elevation(xy, t - dt)) / (2 * dt)
    assert np.abs(eta_t - SEA.velocity(p, t)[:, 2]).max() < 1e-6 * SEA.omega * SEA.wave_amplitude
    # the dynamic pressure at the still-water level is the hydrostatic head of the crest
    assert np.allclose(SEA.dynamic_pressure(p, t), SEA.water_density * G * eta, rtol=0, atol=1e-9)


def test_seabed_is_impermeable():
    # Reference: u_z = 0 at z = 0; exact from sinh(0) = 0, and by a one-sided difference of phi
    rng = np.random.default_rng(4)
    xy = rng.uniform(-60, 60, (20, 2))
    p = np.column_stack([xy, np.zeros(20)])
    t = rng.uniform(0, 8, 20)
    assert np.abs(SEA.velocity(p, t)[:, 2]).max() == 0.0
    dz = 1e-3
    e_z = np.array([0, 0, dz])
    phi_z = (-3 * SEA.potential(p, t) + 4 * SEA.potential(p + e_z, t) - SEA.potential(p + 2 * e_z, t)) / (2 * dz)
    assert np.abs(phi_z).max() < 1e-6 * SEA.omega * SEA.wave_amplitude


def test_dynamic_pressure_is_minus_rho_dphi_dt():
    # Reference: linear Bernoulli p = -rho phi_t (central difference in time)
    rng = np.random.default_rng(5)
    p = _random_points(30, rng)
    t = rng.uniform(0, 8, 30)
    dt = 1e-4
    p_fd = -SEA.water_density * (SEA.potential(p, t + dt) - SEA.potential(p, t - dt)) / (2 * dt)
    scale = SEA.water_density * G * SEA.wave_amplitude
    assert np.abs(p_fd - SEA.dynamic_pressure(p, t)).max() < 1e-6 * scale


def test_phase_and_direction_follow_eq_3_9():
    # Reference: eq. 3.9 gives eta = A sin(w t - K x.e_psi + alpha); the crest travels
    # along e_psi = (cos psi, sin psi) at the phase speed w/K and is unchanged across it
    t = np.linspace(0, 8, 17)
    eta0 = SEA.elevation(np.zeros(2), t)
    assert np.allclose(eta0, SEA.wave_amplitude * np.sin(SEA.omega * t + SEA.wave_phase), atol=1e-14)
    e_psi = np.array([math.cos(SEA.wave_direction), math.sin(SEA.wave_direction)])
    c = SEA.omega / SEA.wave_number
    moved = SEA.elevation(e_psi[None, :] * (c * t)[:, None], t)
    assert np.allclose(moved, SEA.elevation(np.zeros(2), 0.0), atol=1e-12)
    across = np.array([-e_psi[1], e_psi[0]]) * 37.0
    assert np.allclose(SEA.elevation(across, t), eta0, atol=1e-12)


def test_broadcasting_all_points_at_all_times():
    p = np.array([[0.0, 0.0, 10.0], [5.0, 1.0, 20.0], [-3.0, 2.0, 39.0]])
    t = np.linspace(0.0, 1.0, 4)
    u = SEA.velocity(p[None, :, :], t[:, None])
    assert u.shape == (4, 3, 3)
    assert np.allclose(u[2, 1], SEA.velocity(p[1], t[2]))


def test_deep_water_has_no_overflow_and_decays_exponentially():
    # Reference: for K d >> 1, cosh(Kz)/sinh(Kd) -> exp(K (z - d)); d = 1e4 m, T = 8 s (Kd = 629)
    deep = SeaState(water_depth=1e4, wave_height=2.0, wave_period=8.0, wave_phase=0.0, wave_direction=0.0)
    z = deep.water_depth - np.array([0.0, 10.0, 50.0])
    p = np.column_stack([np.zeros(3), np.zeros(3), z])
    t = np.full(3, 2.0)  # theta = w t: u_x = w A e^{K(z-d)} sin(w t)
    expected = deep.omega * deep.wave_amplitude * np.exp(deep.wave_number * (z - deep.water_depth)) \
        * math.sin(deep.omega * 2.0)
    assert np.allclose(deep.velocity(p, t)[:, 0], expected, rtol=1e-12)
    assert np.all(np.isfinite(deep.potential(p, t)))


def test_kernels_compile_with_numba_unchanged():
    numba = pytest.importorskip("numba")
    rng = np.random.default_rng(6)
    x, y, z, t = rng.uniform(-50, 50, 8), rng.uniform(-50, 50, 8), rng.uniform(0, 40, 8), rng.uniform(0, 8, 8)
    args = (1.25, 0.785, 0.0637, 40.0, 0.5, 0.3)
    for kernel in (airy_potential_kernel, airy_velocity_kernel, airy_acceleration_kernel):
        jit = numba.njit(kernel)
        assert np.allclose(np.asarray(jit(x, y, z, t, *args)), np.asarray(kernel(x, y, z, t, *args)), rtol=1e-13)
    jit = numba.njit(airy_dynamic_pressure_kernel)
    assert np.allclose(jit(x, y, z, t, *args, 1025.0, 9.81), airy_dynamic_pressure_kernel(x, y, z, t, *args, 1025.0, 9.81))
    jit = numba.njit(airy_elevation_kernel)
    assert np.allclose(jit(x, y, t, 1.25, 0.785, 0.0637, 0.5, 0.3), airy_elevation_kernel(x, y, t, 1.25, 0.785, 0.0637, 0.5, 0.3))
    omega = np.linspace(0.1, 3.0, 9)
    assert np.allclose(numba.njit(wave_number_kernel)(omega, 40.0, 9.81), wave_number_kernel(omega, 40.0, 9.81), rtol=1e-14)


def test_from_config_converts_degrees_and_still_water_switch():
    cfg = default_config()
    sea = SeaState.from_config(cfg)
    assert sea.wave_direction == pytest.approx(math.radians(30.0))
    assert sea.wave_amplitude == pytest.approx(1.25)
    assert sea.omega == pytest.approx(2 * math.pi / 8.0)
    still = SeaState.from_config(cfg.with_overrides({"simulation.allowWaveOscillations": False}))
    assert still.wave_height == 0.0
    assert np.all(still.velocity(np.array([0.0, 0.0, 30.0]), np.linspace(0, 8, 5)) == 0.0)


@pytest.mark.parametrize("kwargs", [dict(water_depth=-1.0), dict(wave_height=-0.1), dict(wave_period=0.0),
                                    dict(wave_direction=float("inf"))])
def test_sea_state_rejects_bad_values_naming_them(kwargs):
    name = next(iter(kwargs))
    with pytest.raises(ValueError, match=name):
        SeaState(**kwargs)


# =========================================================================== irregular sea

HS, TP = 2.5, 8.0
OMEGA_P = 2.0 * math.pi / TP


def _dnv_jonswap_written_here(omega, hs, tp, gamma):
    # DNV-RP-C205 §3.5.5.1-3.5.5.4 typed from the standard, independently of salacia.sea.waves:
    # S_PM = 5/16 Hs^2 wp^4 w^-5 exp(-5/4 (w/wp)^-4), S_J = A_g S_PM g^exp(-0.5((w-wp)/(s wp))^2),
    # A_g = 1 - 0.287 ln g, s = 0.07 (w <= wp), 0.09 (w > wp)
    w = np.asarray(omega, dtype=float)
    wp = 2 * np.pi / tp
    s_pm = 5.0 / 16.0 * hs**2 * wp**4 * w**-5 * np.exp(-5.0 / 4.0 * (w / wp) ** -4)
    sigma = np.where(w <= wp, 0.07, 0.09)
    return (1 - 0.287 * np.log(gamma)) * s_pm * gamma ** np.exp(-0.5 * ((w - wp) / (sigma * wp)) ** 2)


def _m0_over_hs2_16(density, tp):
    """int_0^inf S domega / (Hs^2/16) by adaptive quadrature, split at the peak (kink of sigma);
    below 0.1 omega_p the integrand is < exp(-12500)."""
    wp = 2 * np.pi / tp
    total = quad(density, 0.1 * wp, wp, epsabs=0, epsrel=1e-12, limit=200)[0] \
        + quad(density, wp, np.inf, epsabs=0, epsrel=1e-12, limit=200)[0]
    return total / (HS**2 / 16.0)


OMEGAS = np.array([0.3, 0.5, 0.7, OMEGA_P, 0.85, 1.0, 1.4, 2.2, 3.5])


@pytest.mark.parametrize("gamma", [1.0, 2.0, 3.3, 5.0, 7.0])
def test_jonswap_has_the_dnv_rp_c205_shape(gamma):
    # Reference: the formula above. normalisation="dnv" is it to rounding; the default
    # ("exact") is the same shape times one constant, 1/m0 of DNV's A_gamma form
    ref = _dnv_jonswap_written_here(OMEGAS, HS, TP, gamma)
    assert np.allclose(jonswap(OMEGAS, HS, TP, gamma, normalisation="dnv"), ref, rtol=1e-12, atol=0)
    ratio = jonswap(OMEGAS, HS, TP, gamma) / ref
    assert np.ptp(ratio) < 1e-12 * ratio.mean()
    m0_dnv = _m0_over_hs2_16(lambda w: _dnv_jonswap_written_here(w, HS, TP, gamma), TP)
    assert ratio.mean() == pytest.approx(1.0 / m0_dnv, rel=1e-9)


def test_pierson_moskowitz_is_jonswap_with_gamma_1():
    # Reference: DNV-RP-C205 §3.5.5.1 (the formula above with gamma = 1, A_1 = 1)
    ref = _dnv_jonswap_written_here(OMEGAS, HS, TP, 1.0)
    assert np.allclose(pierson_moskowitz(OMEGAS, HS, TP), ref, rtol=1e-13, atol=0)
    assert np.array_equal(jonswap(OMEGAS, HS, TP, 1.0), pierson_moskowitz(OMEGAS, HS, TP))
    assert isinstance(jonswap(0.8, HS, TP), float)
    assert jonswap(0.0, HS, TP) == 0.0 and pierson_moskowitz(1e-9, HS, TP) == 0.0  # the omega -> 0 limit


@pytest.mark.parametrize("gamma", [1.0, 1.5, 2.0, 3.3, 5.0, 6.0, 7.0])
def test_jonswap_integrates_to_hs_squared_over_16(gamma):
    # Reference: m0 = Hs^2/16 (DNV-RP-C205 §3.5.5). We renormalise exactly: within 0.3 %
    # for every gamma up to 7 (in fact to 1e-9). DNV's own A_gamma = 1 - 0.287 ln gamma is
    # within 0.33 % for gamma <= 5 (largest error -0.33 % at gamma = 1.5, +0.28 % at 4,
    # so "0.3 %" is nearly but not quite met) and 1.75 % low at gamma = 7
    m0 = _m0_over_hs2_16(lambda w: jonswap(w, HS, TP, gamma), TP)
    assert abs(m0 - 1.0) < 3e-3
    assert abs(m0 - 1.0) < 1e-9
    m0_dnv = _m0_over_hs2_16(lambda w: jonswap(w, HS, TP, gamma, normalisation="dnv"), TP)
    if gamma <= 5.0:
        assert abs(m0_dnv - 1.0) < 3.5e-3
    if gamma == 7.0:
        assert m0_dnv - 1.0 == pytest.approx(-0.0175, abs=5e-4)


@pytest.mark.parametrize("gamma", [1.0, 3.3, 7.0])
def test_jonswap_peaks_at_2pi_over_tp(gamma):
    # Reference: dS_PM/domega = 0 at omega_p and gamma^r is stationary there
    omega = np.linspace(0.5 * OMEGA_P, 2.0 * OMEGA_P, 300_001)
    step = omega[1] - omega[0]
    assert abs(omega[np.argmax(jonswap(omega, HS, TP, gamma))] - OMEGA_P) <= step


def test_dnv_peak_enhancement_rule():
    # Reference: DNV-RP-C205 §3.5.5.5 with Tp/sqrt(Hs) = 3, 3.6, 4.3, 5, 6 (Hs = 4 m)
    hs = 4.0
    for ratio, gamma in [(3.0, 5.0), (3.6, 5.0), (4.3, math.exp(5.75 - 1.15 * 4.3)), (5.0, 1.0), (6.0, 1.0)]:
        assert dnv_peak_enhancement(hs, ratio * 2.0) == pytest.approx(gamma, rel=1e-14)
    tp = 4.3 * 2.0
    assert jonswap(0.7, hs, tp) == jonswap(0.7, hs, tp, math.exp(5.75 - 1.15 * 4.3))
    with pytest.raises(ValueError, match="gamma"):
        jonswap(0.7, hs, tp, 0.5)
    with pytest.raises(ValueError, match="hs"):
        jonswap(0.7, -1.0, tp)


# --------------------------------------------------------------------------- realised records


def test_realised_spectrum_of_a_sinusoid_obeys_parseval():
    # Reference: var(A sin w0 t) = A^2/2 = int S domega (one-sided density, m^2 s/rad);
    # Hs = 4 sigma = 4 A/sqrt(2); the Welch peak lies in the bin of w0
    dt, amp, w0 = 0.5, 1.3, 0.9
    t = np.arange(0.0, 4096.0, dt)
    eta = amp * np.sin(w0 * t + 0.4)
    omega, s = realised_spectrum(eta, dt, nperseg=512)
    d_omega = omega[1] - omega[0]
    assert d_omega == pytest.approx(2 * np.pi / (512 * dt))
    assert np.sum(s) * d_omega == pytest.approx(amp**2 / 2, rel=1e-2)
    assert abs(omega[np.argmax(s)] - w0) <= d_omega
    assert significant_wave_height(eta) == pytest.approx(4 * amp / math.sqrt(2), rel=1e-3)


def test_realised_3h_jonswap_record_has_hs_and_peak():
    # Reference: Hs = 4 sigma and the spectral peak at omega_p = 2 pi/Tp (DNV-RP-C205 §3.5.5).
    # 3 h at 2 Hz at one point; 5000 components over 0.2-3.0 rad/s, so the repeat period
    # 2 pi/domega = 11220 s exceeds the record. Welch: 256-sample Hann segments, resolution
    # domega = 2 pi/(256 * 0.5 s) = 0.049 rad/s, 168 averages. gamma = 3.3 so that the peak
    # stands out of the estimate's ~8 % scatter by more than one bin.
    # A finite record's 4 sigma scatters: over seeds 0-59 (this configuration) 4 sigma/Hs - 1
    # was -0.6 % +- 1.0 % (mean +- std), 5 of 60 outside 2 % (seed 1: -2.3 %); the
    # discretised sea itself is 0.19 % low (energy above 3 rad/s). This test uses seed 0.
    # The peak fell in omega_p's bin for all 60 seeds.
    sea = IrregularSea.from_jonswap(HS, TP, 3.3, omega_min=0.2, omega_max=3.0, n_components=5000,
                                    seed=0, water_depth=40.0)
    duration = 3 * 3600.0
    assert sea.repeat_period > duration
    assert sea.significant_wave_height == pytest.approx(HS, rel=3e-3)
    dt = 0.5
    t = np.arange(0.0, duration, dt)
    start = time.perf_counter()
    eta = sea.elevation(np.zeros(2), t)  # 21600 samples x 5000 components, chunked NumPy: ~2 s
    elapsed = time.perf_counter() - start
    assert significant_wave_height(eta) == pytest.approx(HS, rel=0.02)
    omega, s = realised_spectrum(eta, dt, nperseg=256)
    d_omega = omega[1] - omega[0]
    assert d_omega == pytest.approx(0.0491, abs=1e-4)
    assert abs(omega[np.argmax(s)] - OMEGA_P) <= d_omega
    print(f"3 h record: 4 sigma/Hs - 1 = {significant_wave_height(eta) / HS - 1:+.4f}, "
          f"peak {omega[np.argmax(s)]:.4f} rad/s (omega_p {OMEGA_P:.4f}), eta in {elapsed:.2f} s")


# --------------------------------------------------------------------------- one component = regular


def _one_component(reg: SeaState) -> IrregularSea:
    return IrregularSea(amplitude=[reg.wave_amplitude], omega=[reg.omega], direction=[reg.wave_direction],
                        phase=[reg.wave_phase], water_depth=reg.water_depth, gravity=reg.gravity,
                        water_density=reg.water_density)


def test_one_component_reproduces_the_regular_wave_kernels():
    # Reference: the regular-wave kernels (eq. 3.9-3.11): same conventions, so one component
    # with phi = alpha_h is the regular wave; to 1e-12 of each quantity's scale
    one = _one_component(SEA)
    a, w, k, d, psi, phase = one.kernel_args()
    args = (SEA.wave_amplitude, SEA.omega, SEA.wave_number, SEA.water_depth, SEA.wave_direction, SEA.wave_phase)
    rho = SEA.water_density
    u_scale = SEA.omega * SEA.wave_amplitude / math.tanh(SEA.wave_number * SEA.water_depth)
    rng = np.random.default_rng(11)
    for _ in range(25):
        x, y, z, t = rng.uniform(-80, 80), rng.uniform(-80, 80), rng.uniform(0, 40), rng.uniform(0, 600)
        assert abs(irregular_elevation_kernel(x, y, t, a, w, k, psi, phase)
                   - airy_elevation_kernel(x, y, t, args[0], args[1], args[2], args[4], args[5])) <= 1e-12 * SEA.wave_amplitude
        assert abs(irregular_potential_kernel(x, y, z, t, a, w, k, d, psi, phase)
                   - airy_potential_kernel(x, y, z, t, *args)) <= 1e-12 * u_scale / SEA.wave_number
        assert np.abs(irregular_velocity_kernel(x, y, z, t, a, w, k, d, psi, phase)
                      - np.array(airy_velocity_kernel(x, y, z, t, *args))).max() <= 1e-12 * u_scale
        assert np.abs(irregular_acceleration_kernel(x, y, z, t, a, w, k, d, psi, phase)
                      - np.array(airy_acceleration_kernel(x, y, z, t, *args))).max() <= 1e-12 * SEA.omega * u_scale
        assert abs(irregular_dynamic_pressure_kernel(x, y, z, t, a, w, k, d, psi, phase, rho, G)
                   - airy_dynamic_pressure_kernel(x, y, z, t, *args, rho, G)) <= 1e-12 * rho * G * SEA.wave_amplitude
    # the wrappers, broadcasting all points at all times
    p = _random_points(7, rng)
    t = np.linspace(0.0, 900.0, 5)
    for name in ("potential", "velocity", "acceleration", "dynamic_pressure"):
        got, ref = getattr(one, name)(p[None], t[:, None]), getattr(SEA, name)(p[None], t[:, None])
        assert got.shape == ref.shape
        assert np.abs(got - ref).max() <= 1e-12 * np.abs(ref).max()
    assert np.abs(one.elevation(p[None, :, :2], t[:, None]) - SEA.elevation(p[None, :, :2], t[:, None])).max() \
        <= 1e-12 * SEA.wave_amplitude


def test_from_config_regular_is_the_thesis_wave():
    cfg = default_config()
    one, reg = IrregularSea.from_config(cfg), SeaState.from_config(cfg)
    assert one.n_components == 1 and one.repeat_period == math.inf
    p = np.array([[3.0, -4.0, 20.0], [0.0, 0.0, 40.0]])
    t = np.linspace(0, 16, 9)[:, None]
    assert np.abs(one.velocity(p[None], t) - reg.velocity(p[None], t)).max() < 1e-12
    still = IrregularSea.from_config(cfg.with_overrides({"simulation.allowWaveOscillations": False}))
    assert np.all(still.amplitude == 0.0)


# --------------------------------------------------------------------------- linear theory


SPREAD = IrregularSea.from_jonswap(HS, TP, 3.3, omega_min=0.2, omega_max=2.5, n_components=40, seed=5,
                                   water_depth=40.0, mean_direction=math.radians(30.0), spreading="cos2s",
                                   spreading_exponent=4.0)
U_SCALE = float(np.sum(SPREAD.omega * SPREAD.amplitude / np.tanh(SPREAD.wave_number * SPREAD.water_depth)))
K_MAX = float(SPREAD.wave_number.max())  # 0.64 rad/m: finite-difference steps are taken << 1/K_MAX


def test_irregular_velocity_is_gradient_of_potential_and_divergence_free():
    # Reference: u = grad phi (eq. 3.11) and continuity div u = 0 (Laplace), central differences
    # with h = 1e-3 m: truncation (K_max h)^2/6 ~ 7e-8, round-off ~ 1e-16 |phi|/h ~ 1e-12
    rng = np.random.default_rng(21)
    p = _random_points(30, rng, 1.0, 39.0)
    t = rng.uniform(0, 600, 30)
    h = 1e-3
    grad = np.stack([(SPREAD.potential(p + h * e, t) - SPREAD.potential(p - h * e, t)) / (2 * h)
                     for e in np.eye(3)], axis=-1)
    u = SPREAD.velocity(p, t)
    assert np.abs(grad - u).max() < 1e-6 * U_SCALE
    div = sum((SPREAD.velocity(p + h * e, t)[:, i] - SPREAD.velocity(p - h * e, t)[:, i]) / (2 * h)
              for i, e in enumerate(np.eye(3)))
    assert np.abs(div).max() < 1e-6 * K_MAX * U_SCALE
    assert np.abs(u).max() > 0.05 * U_SCALE  # the samples are not trivially quiet


def test_irregular_free_surface_seabed_and_pressure_conditions():
    # Reference: at z = d the kinematic condition eta_t = u_z and the dynamic condition
    # eta = -(1/g) phi_t; at z = 0 u_z = 0; p = -rho phi_t everywhere; du/dt = a.
    # Central differences in time, dt = 1e-4 s: truncation (w_max dt)^2/6 ~ 1e-8
    rng = np.random.default_rng(22)
    xy = rng.uniform(-60, 60, (30, 2))
    t = rng.uniform(0, 600, 30)
    surface = np.column_stack([xy, np.full(30, SPREAD.water_depth)])
    dt = 1e-4
    eta_t = (SPREAD.elevation(xy, t + dt) - SPREAD.elevation(xy, t - dt)) / (2 * dt)
    w_scale = float(np.sum(SPREAD.omega * SPREAD.amplitude))
    assert np.abs(eta_t - SPREAD.velocity(surface, t)[:, 2]).max() < 1e-6 * w_scale
    phi_t = (SPREAD.potential(surface, t + dt) - SPREAD.potential(surface, t - dt)) / (2 * dt)
    assert np.abs(SPREAD.elevation(xy, t) + phi_t / G).max() < 1e-6 * HS
    bed = np.column_stack([xy, np.zeros(30)])
    assert np.abs(SPREAD.velocity(bed, t)[:, 2]).max() == 0.0
    p = _random_points(30, rng)
    rho = SPREAD.water_density
    p_fd = -rho * (SPREAD.potential(p, t + dt) - SPREAD.potential(p, t - dt)) / (2 * dt)
    assert np.abs(p_fd - SPREAD.dynamic_pressure(p, t)).max() < 1e-6 * rho * G * HS
    dudt = (SPREAD.velocity(p, t + dt) - SPREAD.velocity(p, t - dt)) / (2 * dt)
    assert np.abs(dudt - SPREAD.acceleration(p, t)).max() < 1e-6 * float(SPREAD.omega.max()) * U_SCALE


def test_irregular_deep_water_kinematics_decay_as_exp_kz():
    # Reference: for k d >> 1, cosh(k z)/sinh(k d) -> exp(k (z - d)) and k = w^2/g:
    # u_x = sum w a e^{k(z-d)} sin(w t + phi) cos psi at x = y = 0 (d = 1e4 m)
    deep = IrregularSea(amplitude=[0.5, 0.8, 0.3], omega=[0.5, 0.8, 1.6], direction=[0.0, 0.4, -1.0],
                        phase=[0.1, 2.0, 4.0], water_depth=1e4)
    assert np.allclose(deep.wave_number, deep.omega**2 / G, rtol=1e-14)
    t = 3.7
    for depth_below in (0.0, 5.0, 20.0, 60.0):
        z = deep.water_depth - depth_below
        decay = np.exp(-deep.wave_number * depth_below)
        u = deep.velocity(np.array([0.0, 0.0, z]), t)
        theta = deep.omega * t + deep.phase
        expected = np.array([np.sum(deep.omega * deep.amplitude * decay * np.sin(theta) * np.cos(deep.direction)),
                             np.sum(deep.omega * deep.amplitude * decay * np.sin(theta) * np.sin(deep.direction)),
                             np.sum(deep.omega * deep.amplitude * decay * np.cos(theta))])
        assert np.allclose(u, expected, rtol=1e-12, atol=1e-15)


def test_irregular_kernels_compile_with_numba_unchanged():
    numba = pytest.importorskip("numba")
    a, w, k, d, psi, phase = SPREAD.kernel_args()
    x, y, z, t = 12.0, -7.0, 31.0, 123.4
    assert numba.njit(irregular_elevation_kernel)(x, y, t, a, w, k, psi, phase) == pytest.approx(
        irregular_elevation_kernel(x, y, t, a, w, k, psi, phase), rel=1e-13)
    assert numba.njit(irregular_potential_kernel)(x, y, z, t, a, w, k, d, psi, phase) == pytest.approx(
        irregular_potential_kernel(x, y, z, t, a, w, k, d, psi, phase), rel=1e-13)
    for kernel in (irregular_velocity_kernel, irregular_acceleration_kernel):
        assert np.allclose(numba.njit(kernel)(x, y, z, t, a, w, k, d, psi, phase),
                           kernel(x, y, z, t, a, w, k, d, psi, phase), rtol=1e-13, atol=1e-15)
    assert numba.njit(irregular_dynamic_pressure_kernel)(x, y, z, t, a, w, k, d, psi, phase, 1025.0, G) == \
        pytest.approx(irregular_dynamic_pressure_kernel(x, y, z, t, a, w, k, d, psi, phase, 1025.0, G), rel=1e-13)
    # a compiled caller (as a Morison load will be) loops over nodes and calls the kernel
    @numba.njit
    def velocities_at_nodes(nodes, t, a, w, k, d, psi, phase):
        out = np.empty((nodes.shape[0], 3))
        for i in range(nodes.shape[0]):
            out[i] = irregular_velocity_kernel(nodes[i, 0], nodes[i, 1], nodes[i, 2], t, a, w, k, d, psi, phase)
        return out

    nodes = np.array([[0.0, 0.0, 5.0], [4.5, 2.6, 20.0], [-4.5, 2.6, 39.0]])
    assert np.allclose(velocities_at_nodes(nodes, t, a, w, k, d, psi, phase), SPREAD.velocity(nodes, t),
                       rtol=1e-12, atol=1e-15)
    # and the wrapper is the kernel at each sample
    p = np.array([[x, y, z], [0.0, 5.0, 12.0]])
    tt = np.array([t, 7.0])
    for i in range(2):
        assert np.allclose(SPREAD.velocity(p, tt)[i], irregular_velocity_kernel(*p[i], tt[i], a, w, k, d, psi, phase),
                           rtol=1e-12, atol=1e-15)


# --------------------------------------------------------------------------- discretisation, spreading


@pytest.mark.parametrize("s", [0.5, 1.0, 2.0, 5.0, 10.0, 30.0, 100.0, 300.0])
def test_cos2s_spreading_integrates_to_one(s):
    # Reference: int_-pi^pi D dtheta = 1 (adaptive quadrature) and the first moment
    # E[cos theta] = s/(s + 1) (cos theta = 2 cos^2(theta/2) - 1 and the Beta integral)
    total = quad(lambda th: cos2s_spreading(th, s), -np.pi, np.pi, epsabs=0, epsrel=1e-12, limit=200)[0]
    assert total == pytest.approx(1.0, abs=1e-10)
    first = quad(lambda th: np.cos(th) * cos2s_spreading(th, s), -np.pi, np.pi, epsabs=0, epsrel=1e-12, limit=200)[0]
    assert first == pytest.approx(s / (s + 1.0), abs=1e-10)
    assert cos2s_spreading(2 * np.pi + 0.3, s) == pytest.approx(cos2s_spreading(0.3, s), rel=1e-12)


def test_component_directions_follow_the_spreading_or_the_mean():
    mean = math.radians(30.0)
    kw = dict(omega_min=0.2, omega_max=3.0, n_components=4000, seed=3, mean_direction=mean)
    long_crested = IrregularSea.from_jonswap(HS, TP, 3.3, spreading="none", **kw)
    assert np.all(long_crested.direction == mean)
    spread = IrregularSea.from_jonswap(HS, TP, 3.3, spreading="cos2s", spreading_exponent=10.0, **kw)
    # stratified samples of D: the first moment s/(s+1) = 0.909 to 1e-3, symmetric about the mean
    assert np.mean(np.cos(spread.direction - mean)) == pytest.approx(10.0 / 11.0, abs=1e-3)
    assert abs(np.mean(np.sin(spread.direction - mean))) < 5e-3
    # the spreading draws from its own stream: frequencies, amplitudes and phases are unchanged
    assert np.array_equal(spread.omega, long_crested.omega) and np.array_equal(spread.phase, long_crested.phase)
    assert np.array_equal(spread.amplitude, long_crested.amplitude)


def test_frequencies_one_random_draw_per_equal_bin_and_seeded():
    # Reference: a_i = sqrt(2 S(w_i) dw), one w_i in each of n bins of width dw = (w_max - w_min)/n
    sea = IrregularSea.from_jonswap(HS, TP, 3.3, omega_min=0.2, omega_max=3.0, n_components=300, seed=7)
    d_omega = 2.8 / 300
    assert sea.bin_width == pytest.approx(d_omega)
    assert sea.repeat_period == pytest.approx(2 * np.pi / d_omega)
    assert np.array_equal(np.floor((sea.omega - 0.2) / d_omega).astype(int), np.arange(300))
    assert np.allclose(sea.amplitude, np.sqrt(2 * jonswap(sea.omega, HS, TP, 3.3) * d_omega), rtol=1e-14)
    assert np.all((sea.phase >= 0) & (sea.phase < 2 * np.pi))
    assert np.allclose(sea.wave_number, wave_number(sea.omega, 40.0), rtol=0, atol=0)
    # m0 of the discretised sea: a stratified estimate of int_0.2^3 S dw (0.5 % below Hs^2/16)
    assert sea.variance == pytest.approx(HS**2 / 16, rel=1e-2)
    again = IrregularSea.from_jonswap(HS, TP, 3.3, omega_min=0.2, omega_max=3.0, n_components=300, seed=7)
    other = IrregularSea.from_jonswap(HS, TP, 3.3, omega_min=0.2, omega_max=3.0, n_components=300, seed=8)
    assert np.array_equal(again.phase, sea.phase) and np.array_equal(again.omega, sea.omega)
    assert not np.array_equal(other.phase, sea.phase)
    with pytest.raises(ValueError, match="seed"):
        IrregularSea.from_jonswap(HS, TP, seed=1.5)


def _jonswap_cfg(**sea_fields):
    """A Config with [sea] model = jonswap, built without the config checks (which refuse an
    irregular sea for a run until the hull is coupled) to test IrregularSea.from_config."""
    cfg = default_config()
    sea = dataclasses.replace(cfg.sea, **{"model": "jonswap", **sea_fields})
    return dataclasses.replace(cfg, sea=sea)


def test_from_config_jonswap_uses_the_sea_keys():
    cfg = _jonswap_cfg(significant_wave_height=3.0, peak_period=7.0, peak_enhancement=0.0, n_components=64,
                       seed=4, omega_min=0.3, omega_max=2.5, spreading="cos2s", spreading_exponent=6.0)
    sea = IrregularSea.from_config(cfg)
    gamma = dnv_peak_enhancement(3.0, 7.0)  # Tp/sqrt(Hs) = 4.04: gamma = 3.0
    ref = IrregularSea.from_jonswap(3.0, 7.0, gamma, omega_min=0.3, omega_max=2.5, n_components=64, seed=4,
                                    water_depth=40.0, mean_direction=math.radians(30.0), spreading="cos2s",
                                    spreading_exponent=6.0)
    for name in ("amplitude", "omega", "direction", "phase", "wave_number"):
        assert np.array_equal(getattr(sea, name), getattr(ref, name)), name
    still = IrregularSea.from_config(dataclasses.replace(
        cfg, simulation=dataclasses.replace(cfg.simulation, allow_wave_oscillations=False)))
    assert np.all(still.amplitude == 0.0) and np.array_equal(still.omega, sea.omega)


def _write_spectrum(tmp_path, text, name="spectrum.csv"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_spectrum_file_gives_the_tabulated_sea(tmp_path):
    omega = np.linspace(0.1, 4.0, 2000)
    s = jonswap(omega, HS, TP, 3.3)
    path = _write_spectrum(tmp_path, "omega_rad_s,S_m2s_rad\n" + "".join(f"{a!r},{b!r}\n" for a, b in zip(omega.tolist(), s.tolist())))
    w, dens = read_spectrum_file(path)
    assert np.array_equal(w, omega) and np.array_equal(dens, s)
    sea = IrregularSea.from_config(_jonswap_cfg(model="spectrum", spectrum_file=str(path), n_components=128))
    ref = IrregularSea.from_jonswap(HS, TP, 3.3, omega_min=0.2, omega_max=3.0, n_components=128, seed=1)
    assert np.array_equal(sea.omega, ref.omega)
    assert np.allclose(sea.amplitude, ref.amplitude, rtol=2e-3, atol=1e-6)  # linear interpolation of the table


# --------------------------------------------------------------------------- config


def _checked(overrides):
    """The default config with ``overrides``, through the schema and the sub-models' checks
    (`geometrybuilder.check_inputs`, as solver.py does before a run)."""
    cfg = default_config().with_overrides(overrides)
    check_inputs(cfg)
    return cfg


def _problems(overrides):
    with pytest.raises(InputError) as exc_info:
        _checked(overrides)
    return exc_info.value, {(section, key) for section, key, _, _ in exc_info.value.problems}


NEEDS_CUMMINS = "an irregular sea needs [hull] hydrodynamics = cummins"
CUMMINS = {"hull.hydrodynamics": "cummins"}  # an irregular sea's hull (the default is the thesis' one)


def test_irregular_sea_needs_the_cummins_hull():
    """The frequency-domain hull (added mass and damping at one frequency) holds for one
    regular wave only: an irregular sea with it (the default hull) is refused, with cummins
    accepted."""
    frequency = {"hull.hydrodynamics": "frequency"}
    exc, found = _problems({**frequency, "sea.model": "jonswap"})
    assert found == {("sea", "model")}
    assert NEEDS_CUMMINS in str(exc)
    exc, found = _problems({**frequency, "sea.model": "spectrum"})
    assert ("sea", "model") in found and ("sea", "spectrumFile") in found  # and the file is required
    assert default_config().with_overrides({"sea.model": "regular"}) == default_config()
    thesis = default_config().with_overrides(frequency)
    assert thesis.with_overrides({"sea.model": "regular"}).hull.hydrodynamics == "frequency"
    exc, found = _problems({"sea.model": "jonswap"})  # the default hull is the thesis' one
    assert found == {("sea", "model")}
    cfg = _checked({"sea.model": "jonswap", "hull.hydrodynamics": "cummins"})
    assert cfg.sea.model == "jonswap" and cfg.hull.hydrodynamics == "cummins"


@pytest.mark.parametrize("key, value", [
    ("significantWaveHeight", -1.0),   # negative Hs
    ("peakPeriod", 0.0),               # Tp <= 0
    ("peakPeriod", -8.0),
    ("omegaMin", 3.0),                 # omegaMin >= omegaMax (= 3.0)
    ("omegaMin", 4.0),
    ("seed", "1.5"),                   # not an integer
    ("seed", "one"),
    ("seed", -1),
    ("peakEnhancement", 0.5),          # neither 0 (DNV rule) nor >= 1
    ("nComponents", 0),
    ("spreading", "cos4"),
    ("spreadingExponent", 0.0),
])
def test_bad_irregular_sea_keys_are_config_errors_naming_the_key(key, value):
    exc, found = _problems({"sea.model": "jonswap", f"sea.{key}": value})
    assert ("sea", key) in found
    assert f"[sea] {key}" in str(exc)


def test_bad_model_name_is_a_config_error():
    exc, found = _problems({"sea.model": "pm"})
    assert found == {("sea", "model")} and "regular, jonswap, spectrum" in str(exc)


@pytest.mark.parametrize("text, line, what", [
    ("omega,S\n0.5,1.0,2.0\n0.6,1.0\n", 2, "two"),         # three columns
    ("omega,S\n0.5\n0.6,1.0\n", 2, "two"),                 # one column
    ("0.5,1.0\n0.7,1.0\n0.6,1.0\n", 3, "increasing"),      # omega not increasing
    ("0.5,1.0\n0.5,1.0\n", 2, "increasing"),               # repeated omega
    ("0.5,1.0\n0.6,-0.1\n", 2, "S = -0.1"),                # negative S
    ("0.5,1.0\n0.6,nan\n", 2, "finite"),                   # non-finite S
    ("omega,S\n0.5,1.0\nx,1.0\n", 3, "not two numbers"),   # text in a data row
])
def test_bad_spectrum_file_is_a_config_error_naming_key_file_and_line(tmp_path, text, line, what):
    path = _write_spectrum(tmp_path, text)
    exc, found = _problems({"sea.model": "spectrum", "sea.spectrumFile": str(path)})
    assert ("sea", "spectrumFile") in found
    message = str(exc)
    assert "[sea] spectrumFile" in message and f"{path}, line {line}" in message and what in message


@pytest.mark.parametrize("text", ["omega,S\n0.5,1.0\n", "omega,S\n", ""])
def test_spectrum_file_needs_two_rows(tmp_path, text):
    path = _write_spectrum(tmp_path, text)
    exc, found = _problems({"sea.model": "spectrum", "sea.spectrumFile": str(path)})
    assert ("sea", "spectrumFile") in found and "at least 2" in str(exc)


def test_missing_or_empty_band_spectrum_file_is_a_config_error(tmp_path):
    exc, found = _problems({"sea.model": "spectrum", "sea.spectrumFile": str(tmp_path / "nope.csv")})
    assert ("sea", "spectrumFile") in found and "nope.csv" in str(exc)
    path = _write_spectrum(tmp_path, "5.0,1.0\n6.0,1.0\n")  # no energy in 0.2-3.0 rad/s
    exc, found = _problems({"sea.model": "spectrum", "sea.spectrumFile": str(path)})
    assert ("sea", "spectrumFile") in found and "no energy" in str(exc)
    good = _write_spectrum(tmp_path, "# a comment\nomega [rad/s], S [m^2 s/rad]\n\n0.5, 0.0\n0.8, 1.0\n1.5, 0.0\n", "ok.csv")
    cfg = _checked({**CUMMINS, "sea.model": "spectrum", "sea.spectrumFile": str(good)})
    assert cfg.sea.spectrum_file == str(good)  # a valid file loads on the Cummins hull
    exc, found = _problems({"sea.model": "spectrum", "sea.spectrumFile": str(good), "hull.hydrodynamics": "frequency"})
    assert found == {("sea", "model")}  # on the frequency-domain hull: only the coupling refusal


def test_load_time_warnings_repeat_period_and_band():
    # 2 pi n/(w_max - w_min) = 22 s < duration 300 s: warned (a warning, the config loads)
    with pytest.warns(SeaDiscretisationWarning, match="repeats after"):
        _checked({**CUMMINS, "sea.model": "jonswap", "sea.nComponents": 10})
    # 0.2-1.0 rad/s holds 62 % of m0 for Tp = 8 s: warned
    with pytest.warns(SeaDiscretisationWarning, match="of the spectrum's m0"):
        _checked({**CUMMINS, "sea.model": "jonswap", "sea.omegaMax": 1.0})
    # ... also where the config is refused (here: the frequency-domain hull)
    with pytest.warns(SeaDiscretisationWarning, match="repeats after"):
        _problems({"sea.model": "jonswap", "sea.nComponents": 10, "hull.hydrodynamics": "frequency"})
    with warnings.catch_warnings():  # the defaults: 2 pi/dw = 449 s > 300 s, band holds > 99 %
        warnings.simplefilter("error")
        _checked({**CUMMINS, "sea.model": "jonswap"})


def test_sea_state_description_reports_the_configured_and_realised_sea():
    """summary.json's ``sea``: the configured JONSWAP (γ from the DNV rule when the key is
    0), the discretised Hs = 4 sqrt(m0) of the components, and the realised 4 std of the
    record after the ramp — equal to the components' Hs within 3 % on a 1 h record of the
    test seed (one record's spread, as the 3 h 2 % check above), None for a record under
    two peak periods; a regular sea gives H and T."""
    from dataclasses import replace

    from salacia.sea.waves import dnv_peak_enhancement, sea_state_description

    cfg = replace(default_config(), sea=replace(default_config().sea, model="jonswap", significant_wave_height=1.5,
                                                peak_period=8.0, n_components=2000))
    irregular = IrregularSea.from_config(cfg)
    t = np.arange(0.0, 3600.0, 0.5)
    out = sea_state_description(cfg, t, irregular.elevation([0.0, 0.0], t))
    assert out["model"] == "jonswap" and out["seed"] == cfg.sea.seed and out["n_components"] == 2000
    assert out["peak_enhancement"] == dnv_peak_enhancement(1.5, 8.0)
    assert out["discretised_hs_m"] == pytest.approx(irregular.significant_wave_height, rel=1e-12)
    assert out["realised_hs_m"] == pytest.approx(out["discretised_hs_m"], rel=0.03)
    assert sea_state_description(cfg, t[:10], np.zeros(10))["realised_hs_m"] is None
    regular = sea_state_description(default_config())
    assert regular == {"model": "regular", "mean_direction_deg": 30.0, "wave_height_m": 2.5, "wave_period_s": 8.0}
