"""Validation of the spudcan-seabed contact law (docs/theory/seabed.md; thesis 3.2.4, 6.1.3, 7.3).

References: the elastic footing stiffness K_V, K_H, K_R (SNAME 5-5A §5.5) on the
shipped curves (ISO 19905-1 A.9.3 / SNAME T&R 5-5A, tests/test_seabed_curves.py); the
power and energy balance of a purely dissipative contact (virgin law); the memory law's
elastic unload/reload and spring-slider; the numba-compiled kernels against Python.
"""

from pathlib import Path

import numpy as np
import pytest

from salacia.seabed import laws as sb
from salacia.seabed import curves as sbc
from salacia.config import InputError, load_config

ROOT = Path(__file__).resolve().parents[1]
CURVES = ROOT / "seabed_curves"


def _params(soil="medium_dense_sand", law="virgin", origin="touchdown", band=0.005):
    return sb.SeabedParams.from_curves(sbc.load_curves(CURVES / soil), law, origin, band)


def _reaction(params, z_tip, w_dot, x=0.0, y=0.0, u_dot=0.0, v_dot=0.0, rx=0.0, ry=0.0,
              rx_dot=0.0, ry_dot=0.0, history=None):
    h = sb.initial_history() if history is None else history
    return sb.seabed_reaction(z_tip, w_dot, x, y, u_dot, v_dot, rx, ry, rx_dot, ry_dot, h,
                              params.arrays())


def _update(params, history, z_tip, x=0.0, y=0.0, rx=0.0, ry=0.0):
    return sb.update_history(history, z_tip, x, y, rx, ry, params.arrays())


# --------------------------------------------------------------------------- config


def test_params_from_default_config():
    # Reference: config.ini defaults (virgin, touchdown, 5 mm/s band, G 20 MPa, ν 0.3) and
    # K_V = 2GB/(1−ν) with B = 16 m once the base is in contact (SNAME 5-5A eq. 5.5)
    cfg = load_config(ROOT / "config.ini")
    params = sb.SeabedParams.from_config(cfg)
    assert (params.law, params.origin) == (sb.LAW_VIRGIN, sb.ORIGIN_TOUCHDOWN)
    assert params.v_band == 0.005 and params.arm == 1.25
    assert params.z_tip_reference == cfg.leg.spudcan_clearance
    assert params.k_v[-1] == pytest.approx(2.0 * 20.0e6 * 16.0 / 0.7, rel=1e-14)
    arrays = params.arrays()
    assert (arrays.law, arrays.origin, arrays.v_band, arrays.arm) == (sb.LAW_VIRGIN, sb.ORIGIN_TOUCHDOWN,
                                                                       0.005, 1.25)
    assert arrays.k_v is params.k_v and arrays.p_v is params.curves.p_vertical
    # a soil mismatch between config and curve header is refused, naming the key
    bad = load_config(ROOT / "config.ini", overrides={"seabed.shearModulus": 3.0e7})
    with pytest.raises(InputError, match="shearModulus"):
        sb.SeabedParams.from_config(bad)


# --------------------------------------------------------------------------- virgin law


def test_virgin_no_force_above_seabed_or_moving_out():
    # Reference: thesis 3.2.4 — force only while the spudcan moves into the soil
    params = _params()
    touched = _update(params, sb.initial_history(), -2.0)
    rng = np.random.default_rng(4)
    for _ in range(300):
        x, y, rx, ry = rng.normal(0.0, [0.3, 0.3, 0.01, 0.01])
        xd, yd, rxd, ryd = rng.normal(0.0, [0.1, 0.1, 0.01, 0.01])
        # above the seabed: nothing, whatever the velocity
        f, m, p = _reaction(params, rng.uniform(1e-6, 3.0), rng.normal(0, 0.3), x, y, xd, yd,
                            rx, ry, rxd, ryd, touched)
        assert p == 0.0 and not f.any() and not m.any()
        # in the soil and moving up: no vertical force
        f, m, p = _reaction(params, -rng.uniform(1e-3, 10.0), rng.uniform(0.0, 0.5), x, y, xd, yd,
                            rx, ry, rxd, ryd, touched)
        assert p > 0.0 and f[2] == 0.0
    # lateral: moving back towards the touchdown point gives nothing, away gives H(u, p)
    x0 = touched[1]
    f, _, _ = _reaction(params, -2.0, -0.1, x0 + 0.01, 0.0, -0.05, 0.0, history=touched)
    assert f[0] == 0.0
    f, _, _ = _reaction(params, -2.0, -0.1, x0 + 0.01, 0.0, +0.05, 0.0, history=touched)
    assert f[0] < 0.0


def test_virgin_reaction_never_does_positive_work():
    # Reference: a purely dissipative contact — instantaneous power F·v + M·ω <= 0 at the
    # node for any state (the base lever arm included); 1e-9 relative = rounding
    params = _params()
    rng = np.random.default_rng(7)
    for _ in range(500):
        hist = _update(params, sb.initial_history(), -rng.uniform(0.01, 8.0),
                       *rng.normal(0.0, [0.2, 0.2, 0.005, 0.005]))
        state = dict(x=rng.normal(0, 0.3), y=rng.normal(0, 0.3), rx=rng.normal(0, 0.01),
                     ry=rng.normal(0, 0.01), u_dot=rng.normal(0, 0.2), v_dot=rng.normal(0, 0.2),
                     rx_dot=rng.normal(0, 0.01), ry_dot=rng.normal(0, 0.01))
        w_dot = rng.normal(0, 0.2)
        f, m, _ = _reaction(params, -rng.uniform(0.01, 8.0), w_dot, history=hist, **state)
        power = (f[0] * state["u_dot"] + f[1] * state["v_dot"] + f[2] * w_dot
                 + m[0] * state["rx_dot"] + m[1] * state["ry_dot"])
        scale = np.abs(f).sum() * 0.5 + np.abs(m).sum() * 0.02
        assert power <= 1e-9 * scale, power


def _integrate_work(params, t, z, x=None, rx=None, law_update=True, hist=None):
    """Work of the seabed on the spudcan ∫(F_z ż + F_x ẋ + M_x θ̇x) dt along a prescribed path."""
    x = np.zeros_like(t) if x is None else x
    rx = np.zeros_like(t) if rx is None else rx
    zd, xd, rxd = (np.gradient(a, t) for a in (z, x, rx))
    hist = sb.initial_history() if hist is None else hist
    power = np.empty_like(t)
    fz = np.empty_like(t)
    for k in range(t.size):
        f, m, _ = _reaction(params, z[k], zd[k], x[k], 0.0, xd[k], 0.0, rx[k], 0.0, rxd[k], 0.0, hist)
        power[k] = f[2] * zd[k] + f[0] * xd[k] + m[0] * rxd[k]
        fz[k] = f[2]
        if law_update:
            hist = _update(params, hist, z[k], x[k], 0.0, rx[k], 0.0)
    return np.trapezoid(power, t), power, fz


def test_virgin_closed_cycle_only_removes_energy():
    # Reference: energy balance — over a closed path (three heave strokes into the sand
    # with sway and roll, back to the start) the seabed work is negative and equals
    # −Σ∫V(p)dp of the downward strokes (no rebound); measured 3e-6 relative, 1e-4 covers
    # the velocity band (5 mm/s of a 1.2 m/s peak) and the sampled path
    params = _params()
    t = np.linspace(0.0, 24.0, 24001)
    z = 0.5 - 1.5 * (1.0 - np.cos(2 * np.pi * t / 8.0)) * (1.0 + 0.2 * t / 24.0) * (t < 24.0)
    z[-1] = z[0]
    x = 0.05 * np.sin(2 * np.pi * t / 6.0)
    rx = 0.002 * np.sin(2 * np.pi * t / 12.0)
    work, power, _ = _integrate_work(params, t, z, x, rx)
    assert power.max() <= 1e-6 * np.abs(power).max()
    assert work < 0.0
    # vertical reference: −∫ V(p) dp over the downward parts, by direct quadrature
    p = np.maximum(-z, 0.0)
    dp = np.diff(p)
    v_mid = np.interp(0.5 * (p[1:] + p[:-1]), params.curves.p_vertical, params.curves.v_vertical)
    w_vertical = -np.sum(np.where(dp > 0.0, v_mid * dp, 0.0))
    work_z, _, _ = _integrate_work(params, t, z)
    assert work_z == pytest.approx(w_vertical, rel=1e-4)
    assert work <= work_z  # the lateral components add dissipation, never energy


def test_velocity_band_effect_is_small_on_a_prescribed_history():
    # Reference: the unregularised virgin law (band → 0: F = V(p) while ż < 0) on the
    # thesis' kinematics — tip lowered at 0.6 m/min through 8 s, 0.5 m heave for 120 s.
    # Measured: the default 5 mm/s band changes the dissipated energy by 6.8e-5 relative
    # and the vertical impulse by 0.77 %; the impulse change halves with the band (first
    # order: lost force ∝ band / deceleration at each reversal), the energy change quarters
    params = _params()
    t = np.linspace(0.0, 120.0, 240001)
    z = 0.8 - 0.01 * t + 0.5 * np.cos(2 * np.pi * t / 8.0)
    zd = -0.01 - 0.5 * 2 * np.pi / 8.0 * np.sin(2 * np.pi * t / 8.0)
    p = np.maximum(-z, 0.0)
    f_limit = np.where(zd < 0.0, np.interp(p, params.curves.p_vertical, params.curves.v_vertical), 0.0)

    def run(band):
        prm = _params(band=band)
        arrays = prm.arrays()
        h = sb.initial_history()
        return np.array([sb.seabed_reaction(z[k], zd[k], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, h,
                                            arrays)[0][2] for k in range(t.size)])

    results = {}
    for band in (0.005, 0.0025, 1e-9):
        f = run(band)
        d_energy = abs(np.trapezoid((f - f_limit) * zd, t)) / abs(np.trapezoid(f_limit * zd, t))
        d_impulse = abs(np.trapezoid(f - f_limit, t)) / np.trapezoid(f_limit, t)
        results[band] = (d_energy, d_impulse)
    assert results[1e-9][1] < 1e-5  # the kernel's band → 0 limit is the unregularised law
    d_energy, d_impulse = results[0.005]
    assert d_energy < 1e-4 and d_impulse < 1e-2, results
    assert results[0.0025][1] == pytest.approx(0.5 * d_impulse, rel=0.1), results
    assert results[0.0025][0] == pytest.approx(0.25 * d_energy, rel=0.1), results


def test_velocity_band_turns_sustained_load_into_creep():
    # Reference: quasi-static balance of the regularised switch, V(p) s(v/band) = W, so a
    # spudcan under a sustained load W < V(p) keeps sinking at v = band s⁻¹(W/V(p)) where
    # the band → 0 law would stop.  This is the documented side effect of the band (a 2000 t
    # mass landing at 0.3 m/s under 30 MN on the default sand: measured 1.6 → 1.4 mm/s at the
    # default band, +0.12 m in 80 s after landing; ten times less with a 0.5 mm/s band)
    from scipy.integrate import solve_ivp
    from scipy.optimize import brentq

    mass, weight = 2.0e6, 30.0e6
    creep = {}
    for band in (0.005, 0.0005):
        params = _params(band=band)
        arrays, hist = params.arrays(), sb.initial_history()

        def rhs(t, y):
            f, _, _ = sb.seabed_reaction(y[0], y[1], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, hist, arrays)
            return [y[1], (f[2] - weight) / mass]

        sol = solve_ivp(rhs, (0.0, 100.0), [0.0, -0.3], method="LSODA", rtol=1e-8, atol=1e-10,
                        t_eval=[20.0, 100.0])
        p, v = -sol.y[0], -sol.y[1]
        v_cap = np.interp(p[-1], params.curves.p_vertical, params.curves.v_vertical)
        v_qs = band * brentq(lambda s: s * s * (3.0 - 2.0 * s) - weight / v_cap, 0.0, 1.0)
        assert v[-1] == pytest.approx(v_qs, rel=1e-4)  # quasi-static: inertia of a 1e-6 m/s² drift
        creep[band] = p[-1] - p[0]
    assert 0.05 < creep[0.005] < 0.2, creep
    assert creep[0.0005] == pytest.approx(0.1 * creep[0.005], rel=0.15), creep  # ∝ band


# --------------------------------------------------------------------------- memory law


def test_memory_unloads_with_elastic_stiffness_and_reloads_to_virgin_curve():
    # Reference: docs/theory/seabed.md — below p_max, F = max(0, V(p_max) − K_V (p_max − p)) with
    # K_V = 2GB/(1−ν) (SNAME 5-5A eq. 5.5, B = 16 m); at p_max back on V(p)
    params = _params(law="memory")
    c = params.curves
    p_max = 6.0
    hist = sb.initial_history()
    for p in np.linspace(0.0, p_max, 121):  # load along the virgin curve
        f, _, _ = _reaction(params, -p, -0.01, history=hist)
        assert f[2] == pytest.approx(np.interp(p, c.p_vertical, c.v_vertical), rel=1e-12)
        hist = _update(params, hist, -p)
    assert hist[sb.H_P_MAX] == pytest.approx(p_max, rel=1e-15)
    v_peak = float(np.interp(p_max, c.p_vertical, c.v_vertical))
    k_v = 2.0 * 20.0e6 * 16.0 / (1.0 - 0.3)
    p_zero = p_max - v_peak / k_v  # elastic rebound V/K_V measured 0.52 m
    for p in np.linspace(p_max, p_max - 0.8, 81):
        expected = max(0.0, v_peak - k_v * (p_max - p))
        for w_dot in (+0.02, -0.02, 0.0):  # unload and reload follow one line, no switch
            f, _, _ = _reaction(params, -p, w_dot, history=hist)
            assert f[2] == pytest.approx(expected, rel=1e-12, abs=1e-6 * v_peak)
            if p < p_zero:
                assert f[2] == 0.0  # never pulls
        hist = _update(params, hist, -p)
    assert hist[sb.H_P_MAX] == p_max  # unloading leaves the plastic penetration
    # reload: continuous at p_max, then the virgin curve beyond it
    f, _, _ = _reaction(params, -p_max, -0.01, history=hist)
    assert f[2] == pytest.approx(v_peak, rel=1e-12)
    for p in (p_max + 0.01, p_max + 0.2):
        f, _, _ = _reaction(params, -p, -0.01, history=hist)
        assert f[2] == pytest.approx(np.interp(p, c.p_vertical, c.v_vertical), rel=1e-12)


def test_memory_elastic_cycle_returns_all_energy_and_plastic_cycle_dissipates():
    # Reference: an elastic unload-reload loop below p_max is conservative (work 0 to
    # quadrature error, 1e-6 of the stored energy); a loop that penetrates further
    # dissipates exactly the plastic work
    params = _params(law="memory")
    hist = sb.initial_history()
    for p in np.linspace(0.0, 6.0, 121):
        hist = _update(params, hist, -p)
    t = np.linspace(0.0, 8.0, 8001)
    z = -6.0 + 0.05 * (1.0 - np.cos(2 * np.pi * t / 8.0)) / 2.0
    zd = np.gradient(z, t)
    fz = np.array([_reaction(params, z[k], zd[k], history=hist)[0][2] for k in range(t.size)])
    stored = 0.5 * 0.05 * (fz[0] + fz[np.argmax(z)])
    assert abs(np.trapezoid(fz * zd, t)) < 1e-6 * stored
    # the same loop ending 0.1 m deeper: the elastic part returns what it stored, the
    # plastic part dissipates −∫_6^6.1 V dp; measured 3.5e-10 relative, 1e-6 = quadrature margin
    z_deep = z - 0.1 * t / 8.0
    work, _, _ = _integrate_work(params, t, z_deep, hist=hist)
    p_plastic = np.linspace(6.0, 6.1, 1001)
    w_plastic = -np.trapezoid(np.interp(p_plastic, params.curves.p_vertical, params.curves.v_vertical),
                              p_plastic)
    assert work == pytest.approx(w_plastic, rel=1e-6)


def test_memory_horizontal_spring_slider_slips_and_unloads_elastically():
    # Reference: elastic-perfectly-plastic spring-slider on the tabulated backbone,
    # K_H = 16GB(1−ν)/(7−8ν) and H_max = V tanδ (SNAME 5-5A §5.5, §6.3.4).  The table's
    # yield is the first column at H_max (`row_yield`), u_col >= H_max/K_H: the shared
    # geometric column axis (ratio 1.34) puts a secant between the last elastic column and
    # u_col, so the test unloads to an elastic column, where K_H is exact
    params = _params(law="memory")
    p = 5.0
    c = params.curves
    k_h = 16.0 * 20.0e6 * 16.0 * 0.7 / (7.0 - 2.4)
    h_max = float(np.interp(p, c.p_horizontal, c.h_horizontal[:, -1]))
    u_y = h_max / k_h  # measured 0.246 m
    u_col = float(np.interp(p, c.p_horizontal, params.u_yield))
    assert u_y <= u_col < 1.35 * u_y
    u_el = c.u_horizontal[c.u_horizontal <= u_y][-1]  # last column on the elastic branch
    hist = _update(params, sb.initial_history(), -p)
    x0 = hist[sb.H_X0]
    f, _, _ = _reaction(params, -p, 0.0, x0 + 3.0 * u_y, history=hist)
    assert f[0] == pytest.approx(-h_max, rel=1e-12)  # sliding at the capacity
    hist = _update(params, hist, -p, x0 + 3.0 * u_y)
    assert hist[sb.H_X0] == pytest.approx(x0 + 3.0 * u_y - u_col, rel=1e-12)  # origin slipped
    f, _, _ = _reaction(params, -p, 0.0, x0 + 3.0 * u_y, history=hist)
    assert f[0] == pytest.approx(-h_max, rel=1e-12)  # slip does not change the force
    # back until the offset is an elastic column: H = K_H u (rounding only)
    f, _, _ = _reaction(params, -p, 0.0, hist[sb.H_X0] + u_el, history=hist)
    assert f[0] == pytest.approx(-k_h * u_el, rel=1e-9)
    # reverse through the origin: the force changes sign, spring on both sides
    f, _, _ = _reaction(params, -p, 0.0, hist[sb.H_X0] - u_el, history=hist)
    assert f[0] == pytest.approx(k_h * u_el, rel=1e-9)


# --------------------------------------------------------------------------- origin


def test_lateral_reaction_from_touchdown_point_versus_global_origin():
    # Reference: docs/theory/seabed.md — offsets from the base position at touchdown (default) or
    # from (0, 0) (thesis, `seabedOrigin = global`); elastic branch K_H u, K_R θ at
    # B = 16 m; the base moves by (−a θy, a θx) and the node moment adds (a F_y, −a F_x)
    g, nu, b, arm = 20.0e6, 0.3, 16.0, 1.25
    k_h = 16.0 * g * b * (1.0 - nu) / (7.0 - 8.0 * nu)
    k_r = g * b**3 / (3.0 * (1.0 - nu))
    x_td, ry_td, p = 0.05, 0.001, 3.0  # global offset 0.05 m < yield 0.17 m: elastic
    x_base_td = x_td - arm * ry_td
    du, dth = 0.004, 2e-5  # small moves on the elastic branch
    for origin in ("touchdown", "global"):
        params = _params(origin=origin)
        hist = _update(params, sb.initial_history(), -p, x_td, 0.0, 0.0, ry_td)
        assert hist[sb.H_TOUCHED] == 1.0
        x, ry = x_td + du, ry_td - dth  # base moves +x by du + a dth
        # rates well above the virgin switch's bands (5 mm/s, 0.6 mrad/s): switch fully on
        f, m, _ = _reaction(params, -p, -0.01, x, 0.0, 0.02, 0.0, 0.0, ry, 0.0, -1e-2, hist)
        x_base = x - arm * ry
        e = x_base - (x_base_td if origin == "touchdown" else 0.0)
        e_th = ry - (ry_td if origin == "touchdown" else 0.0)
        # bilinear interpolation on the geometric displacement axis of a linear branch: exact
        # up to rounding, 1e-9
        assert f[0] == pytest.approx(-k_h * e, rel=1e-9)
        my_soil = -k_r * abs(e_th) * np.sign(e_th)
        if origin == "global" and e_th > 0:  # moving towards the origin: virgin switch off
            my_soil = 0.0
        assert m[1] == pytest.approx(my_soil - arm * f[0], rel=1e-9)
        assert f[1] == 0.0 and m[0] == 0.0
    # virgin law: lifting clear forgets the touchdown point, the next impact has its own
    params = _params()
    hist = _update(params, hist, +0.1)
    assert hist[sb.H_TOUCHED] == 0.0
    hist = _update(params, hist, -0.5, 0.7)
    assert hist[sb.H_X0] == 0.7


# --------------------------------------------------------------------------- compiled kernels


def test_numba_compiled_kernels_equal_python():
    # Reference: the Python kernels themselves; numba may reorder floating point, so 1e-12
    numba = pytest.importorskip("numba")
    reaction = numba.njit(cache=False)(sb.seabed_reaction)
    update = numba.njit(cache=False)(sb.update_history)
    rng = np.random.default_rng(11)
    for law in ("virgin", "memory"):
        for origin in ("touchdown", "global"):
            params = _params("sand_over_soft_clay", law, origin)
            hist = sb.initial_history()
            for _ in range(60):
                z = rng.uniform(-9.0, 0.5)
                st = rng.normal(0.0, [0.2, 0.2, 0.005, 0.005])
                dyn = rng.normal(0.0, [0.1, 0.1, 0.1, 0.01, 0.01])
                args = (z, dyn[0], st[0], st[1], dyn[1], dyn[2], st[2], st[3], dyn[3], dyn[4], hist)
                f_py, m_py, p_py = sb.seabed_reaction(*args, params.arrays())
                f_nb, m_nb, p_nb = reaction(*args, params.arrays())
                np.testing.assert_allclose(f_nb, f_py, rtol=1e-12, atol=1e-9)
                np.testing.assert_allclose(m_nb, m_py, rtol=1e-12, atol=1e-9)
                assert p_nb == p_py
                h_py = sb.update_history(hist, z, *st, params.arrays())
                np.testing.assert_allclose(update(hist, z, *st, params.arrays()), h_py, rtol=1e-14)
                hist = h_py
