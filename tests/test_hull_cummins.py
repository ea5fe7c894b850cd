"""The hull through the Cummins equation (salacia.hull.model + salacia.hull.radiation).

References: the frequency-domain RAO of the same BEM coefficients (a regular wave's
steady state must not depend on how the radiation force is written), the heave free
decay against the added mass and damping at the natural frequency, and the buoyancy of
the wetted box, rho g A_wp (T - q_3), while the hull is lifted out of the water.

The BEM uses 2 m panels (the comparisons are between two formulations of one set of
coefficients, so the mesh only needs to be the same); the sweep is cached in the
project's BEM cache so the five wave periods share it.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from salacia.hull import model as hull
from salacia.leg import truss as leg
from salacia.config import InputError, default_config
from salacia.geometrybuilder import check_inputs

# the default leg's mass (725.97 t): the draught (4.655 m) and BEM cache entries of a
# default run with [hull] hydrodynamics = cummins, so one sweep serves tests and runs
M_LEG = leg.leg_mass(leg.LegParameters.from_config(default_config()))
COARSE = {"hull.hydrodynamics": "cummins"}


def _model(period=8.0, **extra):
    cfg = default_config().with_overrides({**COARSE, "sea.wavePeriod": period, **extra})
    return hull.build_hull_model(cfg, M_LEG)


@pytest.fixture(scope="module")
def model():
    return _model()


# the band's ends and middle in the fast set, the periods between them with -m slow (CI time)
@pytest.mark.parametrize("period", [5.0, pytest.param(7.5, marks=pytest.mark.slow), 10.0,
                                    pytest.param(12.5, marks=pytest.mark.slow), 15.0])
def test_regular_wave_rao_through_cummins_matches_frequency_domain(period):
    """Hull alone in a regular wave: the steady motion of (M + A_inf) a + mu + K q = f
    equals the frequency-domain RAO with A(omega), B(omega) on every DOF that moves (> 1 %
    of the largest translation or rotation; the others are round-off of the two symmetry
    planes) within 1 %.  Measured: at most 0.85 % (heave at T = 7.5 s, near
    its resonance), 0.5 % elsewhere.  The excitation is ramped over 300 s: the Cummins model
    damps the 25 s mooring modes only by the small B(0.25 rad/s), so a sudden start leaves
    a transient that takes thousands of seconds to decay (up to 5 % on surge after 60
    periods)."""
    m = _model(period)
    res = hull.hull_time_domain_check(m, n_periods=math.ceil(700.0 / period), n_fit_periods=5, ramp_time=300.0)
    amp_fd = res.amplitude_frequency_domain
    for dofs in ((0, 1, 2), (3, 4, 5)):
        dofs = np.array(dofs)
        moving = dofs[amp_fd[dofs] > 0.01 * amp_fd[dofs].max()]
        assert moving.size, "no DOF moves"
        np.testing.assert_allclose(res.amplitude_time_domain[moving], amp_fd[moving], rtol=0.01,
                                   err_msg=f"T = {period} s, DOFs {moving.tolist()}")


def _reference(m, dof):
    """Natural frequency omega_n^2 = K / (M + A(omega_n)) by fixed point on the sweep, and
    zeta = B(omega_n) / (2 omega_n (M + A(omega_n))), of one DOF alone."""
    sw = m.sweep
    w = sw["omega"].values
    a, b = sw["added_mass"].values[:, dof, dof], sw["radiation_damping"].values[:, dof, dof]
    k, mass = m.total_stiffness[dof, dof], m.mass_matrix[dof, dof]
    wn = math.sqrt(k / (mass + m.added_mass_inf[dof, dof]))
    for _ in range(50):
        wn = math.sqrt(k / (mass + np.interp(wn, w, a)))
    total = mass + np.interp(wn, w, a)
    return wn, float(np.interp(wn, w, b)) / (2.0 * wn * total)


def _free_decay(m, dof, q0, n_periods=6):
    """Damped frequency [rad/s] and log decrement of the first two peaks after release."""
    rhs, n = hull.hull_alone_rhs(m)
    y0 = np.zeros(n)
    y0[dof] = q0
    wn, _ = _reference(m, dof)
    t_end = n_periods * 2 * math.pi / wn
    t = np.linspace(0.0, t_end, 20001)
    sol = solve_ivp(lambda tt, y: rhs(tt, y, np.zeros(6)), (0.0, t_end), y0, t_eval=t, rtol=1e-10, atol=1e-12)
    assert sol.success
    z = sol.y[dof]
    i = np.flatnonzero((z[1:-1] > z[:-2]) & (z[1:-1] >= z[2:])) + 1
    assert i.size >= 2, "fewer than two peaks"
    peaks_t, peaks_z = [], []
    for j in i[:2]:  # parabolic refinement of the sampled maxima
        y_m, y_0, y_p = z[j - 1], z[j], z[j + 1]
        d = 0.5 * (y_m - y_p) / (y_m - 2 * y_0 + y_p)
        peaks_t.append(t[j] + d * (t[1] - t[0]))
        peaks_z.append(y_0 - 0.25 * (y_m - y_p) * d)
    return 2 * math.pi / (peaks_t[1] - peaks_t[0]), math.log(peaks_z[0] / peaks_z[1])


def test_heave_free_decay_is_the_memory_models_own_dynamics(model):
    """Heave released from 0.2 m in still water, every DOF free: the integrated decay equals
    the linear Cummins system's exact solution e^{S t} y0 (hull and radiation states) to
    1e-6 of the release, and its first peak after release lies between the system's two
    heave poles' damped periods.

    On this barge the decay's frequency and log decrement are not those of A33, B33 at the
    natural frequency (the issue's 3 % check holds on a deep-draught box, the next test),
    and that is not a defect of the memory model (the regular-wave RAO through it is within
    1 % of the frequency domain, the test above).  Measured: frequency
    0.997 against omega_n sqrt(1 - zeta^2) = 0.949 rad/s, decrement 0.98 against 0.87:
    with the memory, heave decays in two modes (poles 1.003 rad/s, zeta 0.13, and 0.73
    rad/s, zeta 0.41), because A33 falls by 13 % across 0.75-1.0 rad/s at zeta = 0.14.
    Roll, lightly damped, is no better reference: its sway-roll damping block is nearly
    singular (det/(B22 B44) = 0.008 at 0.95 rad/s), so a real-axis modal damping v'Bv
    moves by 25 % with the mode shape."""
    from scipy.linalg import expm

    r = model.radiation
    n = 12 + r.n_states
    minv = np.linalg.inv(model.total_mass)
    s = np.zeros((n, n))
    s[:6, 6:12] = np.eye(6)
    s[6:12, :6] = -minv @ model.total_stiffness
    s[6:12, 12:] = -minv @ r.c
    s[12:, 6:12], s[12:, 12:] = r.b, r.a
    rhs, _ = hull.hull_alone_rhs(model)
    y0 = np.zeros(n)
    y0[2] = 0.2
    t = np.linspace(0.0, 40.0, 81)
    sol = solve_ivp(lambda tt, y: rhs(tt, y, np.zeros(6)), (0.0, t[-1]), y0, t_eval=t, rtol=1e-11, atol=1e-13)
    exact = np.array([(expm(s * tk) @ y0)[2] for tk in t])
    np.testing.assert_allclose(sol.y[2], exact, rtol=0.0, atol=1e-6 * 0.2)
    lam = np.linalg.eigvals(s)
    share_periods = sorted(2 * math.pi / lam.imag[(lam.imag > 0.5) & (lam.imag < 1.2) & (-lam.real > 0.1)])
    omega_d, _ = _free_decay(model, 2, 0.2)
    assert 2 * math.pi / omega_d == pytest.approx(np.clip(2 * math.pi / omega_d, share_periods[0], share_periods[-1]))


#: a deep-draught box (40 m x 20 m, draught 12 m in 40 m of water): heave resonance at
#: 0.72 rad/s where A33 is flat (within 2 % over +-20 %) and the damping light (zeta 0.054)
DEEP_BOX = {"hull.length": 40.0, "hull.width": 20.0, "hull.height": 20.0,
            "hull.mass": 1025.0 * 40.0 * 20.0 * 12.0 - M_LEG, "hull.panelSize": 2.5, "hull.radiationOmegaMax": 1.5}


def test_heave_free_decay_of_a_deep_draught_box_matches_a33_b33_at_its_natural_frequency():
    """Heave released from 0.2 m in still water, every DOF free, through the memory: the
    damped frequency and the log decrement of the first two peaks against the one-DOF
    oscillator with A33 and B33 at the natural frequency (omega_n^2 = C33 / (M + A33(omega_n))
    by fixed point on the sweep, omega_d = omega_n sqrt(1 - zeta^2), delta = 2 pi zeta /
    sqrt(1 - zeta^2)), within 3 %.  The one-DOF reference holds where A33 and
    B33 vary slowly across the resonance: on this deep-draught box, not on the default
    barge (the test above).  Measured: frequency +0.56 %, decrement +0.42 % (2.5 m panels,
    0.05 rad/s step); 2 m panels: +0.53 %, +1.07 %."""
    m = hull.build_hull_model(default_config().with_overrides({**COARSE, **DEEP_BOX}), M_LEG)
    wn, zeta = _reference(m, 2)
    assert 0.6 < wn < 0.85 and zeta < 0.1
    omega_d, decrement = _free_decay(m, 2, 0.2)
    assert omega_d == pytest.approx(wn * math.sqrt(1.0 - zeta ** 2), rel=0.03)
    assert decrement == pytest.approx(2.0 * math.pi * zeta / math.sqrt(1.0 - zeta ** 2), rel=0.03)


def test_cummins_model_terms(model):
    """A_inf below A(omega) in heave at the low frequencies (the memory adds mass there),
    the inertia of the time-domain equation is M_s + A_inf, no constant damping."""
    assert model.hydrodynamics == "cummins"
    np.testing.assert_array_equal(model.total_mass, model.mass_matrix + model.added_mass_inf)
    np.testing.assert_array_equal(model.time_domain_damping, np.zeros((6, 6)))
    assert model.added_mass_inf[2, 2] < model.sweep["added_mass"].values[0, 2, 2]
    assert np.all(np.linalg.eigvals(model.radiation.a).real < 0.0)


def test_wetted_box_buoyancy_while_the_hull_is_lifted_out_of_the_water():
    """A hull pushed up quasi-statically (a stiff lifting spring whose end rises at
    0.1 m/s, the hull damped by its radiation) loses buoyancy rho g A_wp Δd exactly until
    the keel leaves the water, then none: the net hydrostatic heave force
    -K33 q3 + `wetted_box_restoring` equals rho g A (clip(T - q3, 0, h) - T) at every
    step to round-off, the run has no NaN, and at the end the spring carries all of the
    static buoyancy (the weight the hull's water carried) once the hull has come to rest.
    (The damping stays that of the initial draught: draught-dependent radiation is not
    modelled, so the hull out of the water is still damped while it moves.)"""
    # the frequency-domain hull's constant damping B(omega) brings the lifted hull to rest
    # within the 100 s; the hydrostatics checked here are the same for either hull model
    m = hull.build_hull_model(default_config().with_overrides({"hull.hydrostatics": "wetted_box",
                                                              "hull.hydrodynamics": "frequency"}), M_LEG)
    rhs, n = hull.hull_alone_rhs(m)
    L, B, H, _ = m.box
    rho_g = 1025.0 * 9.81
    area, T = L * B, m.draught
    k_lift = 50.0 * rho_g * area  # 50x the hydrostatic heave stiffness
    v_lift, t_lift, t_end = 0.1, 60.0, 100.0

    def lift(t, y):
        z_end = v_lift * min(t, t_lift)  # unstretched at t = 0; held from t_lift on
        f = np.zeros(6)
        f[2] = k_lift * (z_end - y[2])
        return rhs(t, y, f)

    sol = solve_ivp(lift, (0.0, t_end), np.zeros(n), method="LSODA", rtol=1e-8, atol=1e-10, max_step=0.05)
    assert sol.success and np.all(np.isfinite(sol.y))
    q3 = sol.y[2]
    assert q3.max() > T + 0.5, "the keel must leave the water"
    f_hydro = np.array([-m.total_stiffness[2, 2] * q + hull.wetted_box_restoring(
        np.array([0, 0, q, 0, 0, 0.0]), np.array(m.box), T, rho_g)[2] for q in q3])
    expected = rho_g * area * (np.clip(T - q3, 0.0, H) - T)
    # K33 includes the mooring's heave term (zero) and Capytaine's ρ g A_wp, equal to the
    # analytic one to the mesh's round-off
    np.testing.assert_allclose(f_hydro, expected, rtol=0, atol=1e-6 * rho_g * area * T)
    out = q3 > T
    np.testing.assert_allclose(f_hydro[out], -rho_g * area * T, rtol=1e-9)  # buoyancy gone
    spring = k_lift * (v_lift * t_lift - q3[-1])  # at rest again: no damping force left
    assert spring == pytest.approx(rho_g * area * T, rel=1e-3)


def test_irregular_sea_needs_cummins_and_the_bem_grid():
    """Bad input names the key: an irregular sea with frequency-domain hydrodynamics, a
    band starting below the BEM grid, a JONSWAP peak outside the band."""
    base = {"sea.model": "jonswap", "simulation.duration": 100.0}
    with pytest.raises(InputError, match=r"\[sea\] model.*cummins"):
        check_inputs(default_config().with_overrides({**base, "hull.hydrodynamics": "frequency"}))
    with pytest.raises(InputError, match=r"omegaMin"):
        check_inputs(default_config().with_overrides({**base, "hull.hydrodynamics": "cummins", "sea.omegaMin": 0.05}))
    with pytest.raises(InputError, match=r"peakPeriod"):
        check_inputs(default_config().with_overrides({**base, "hull.hydrodynamics": "cummins", "sea.peakPeriod": 40.0}))
    check_inputs(default_config().with_overrides({**base, "hull.hydrodynamics": "cummins"}))  # valid
    with pytest.raises(InputError, match=r"\[sea\] model.*cummins"):  # the default hull is the thesis' one
        check_inputs(default_config().with_overrides(base))


def test_irregular_excitation_table_interpolates_the_bem(model):
    """At a grid frequency the table returns the BEM excitation exactly; between two it is
    linear in the real and imaginary parts; above the grid zero (waves too short for the
    mesh), below it refuses."""
    tab = model.excitation_table
    w = tab.omega
    f = tab.at(w[10:12], np.full(2, tab.heading[0]))
    np.testing.assert_array_equal(f, tab.f_hat[10:12, 0, :])
    mid = tab.at([0.5 * (w[10] + w[11])], [tab.heading[0]])[0]
    np.testing.assert_allclose(mid, 0.5 * (tab.f_hat[10, 0] + tab.f_hat[11, 0]), rtol=1e-12)
    np.testing.assert_array_equal(tab.at([w[-1] + 0.1], [tab.heading[0]]), np.zeros((1, 6)))
    with pytest.raises(ValueError, match="BEM grid"):
        tab.at([0.5 * w[0]], [tab.heading[0]])


def test_coupled_run_in_an_irregular_sea_records_the_sea(tmp_path):
    """A short coupled run (legs, drives, Cummins hull) in a JONSWAP sea: results.nc's
    wave_elevation is the sea's elevation at the hull centre at every output sample (the
    IrregularSea of the run's config, to round-off), summary.json describes the sea, and
    the radiation fit is recorded (BEM and fitted K(t), B(w), R² >= the fit's bound)."""
    import json

    from salacia import runner
    from salacia.io.results import open_results
    from salacia.sea.waves import IrregularSea

    cfg = default_config().with_overrides({"hull.hydrodynamics": "cummins", "sea.model": "jonswap",
                                           "sea.significantWaveHeight": 1.5, "sea.peakPeriod": 8.0,
                                           "simulation.duration": 1.0, "control.law": "vhz_closed",
                                           "control.samplingFrequency": 2000.0})
    res = runner.run_simulation(cfg, run_id="jonswap", output_dir=tmp_path, progress=False)
    assert res.complete
    with open_results(tmp_path / "jonswap" / "results.nc") as ds:
        t = ds["time"].values
        np.testing.assert_allclose(ds["wave_elevation"].values, IrregularSea.from_config(cfg).elevation([0.0, 0.0], t),
                                   rtol=0, atol=1e-9)
        assert ds["radiation_fit_r2"].values.min() >= hull.RADIATION_R2_MIN
        assert ds["radiation_kernel_bem"].shape == ds["radiation_kernel_fit"].shape
    sea = json.loads((tmp_path / "jonswap" / "summary.json").read_text())["sea"]
    assert sea["model"] == "jonswap" and sea["significant_wave_height_m"] == 1.5 and sea["seed"] == cfg.sea.seed
    assert sea["discretised_hs_m"] == pytest.approx(IrregularSea.from_config(cfg).significant_wave_height)
    assert sea["realised_hs_m"] is None  # 1 s: shorter than two peak periods
    # its figures: the realised against the target spectrum, the hull's response spectra
    # and the radiation fit are drawn (the frequency-hull figures are tested elsewhere)
    from salacia.post import neptunus

    figures, skipped = neptunus.build_figures([neptunus.load_run("jonswap", tmp_path)],
                                              ["sea_spectrum", "hull_response_spectra", "radiation_fit"])
    assert {name for name, _ in figures} == {"sea_spectrum", "hull_response_spectra", "radiation_fit"}, skipped
