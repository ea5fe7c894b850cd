"""Validation of the combined V–H–M yield-surface model of the spudcan.

References: the yield surfaces of Martin & Houlsby (2001) Model B (clay) and Houlsby &
Cassidy (2002) Model C (sand), salacia.seabed.yield_surface.SURFACES; the elastic footing
stiffness K_V, K_H, K_M (ISO 19905-1 A.9.3 / SNAME 5-5A eq. 5.5–5.7); the penetration
curves shipped in seabed_curves/ as the hardening law; plasticity theory for the
elastic, monotonic and dissipative properties; the Python kernels for the compiled ones.
docs/seabed-yield-surface.md quotes the numbers these tests measure.
"""

from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

from salacia.seabed import curves as sbc
from salacia.seabed import yield_surface as sy

ROOT = Path(__file__).resolve().parents[1]
CURVES = ROOT / "seabed_curves"

G, NU, D = 20.0e6, 0.3, 16.0          # the default spudcan and sand (config.ini)
V_REF = 50.0e6                        # flat hardening curve for probing: V0 fixed
P_FLAT = np.array([0.0, 1.0, 100.0])
V_FLAT = np.array([0.0, V_REF, V_REF])


def _flat(soil):
    """Params on a curve that is flat beyond 1 m, so V0 = 50 MN whatever w_p > 1 m."""
    return sy.YieldSurfaceParams.from_vertical_curve(P_FLAT, V_FLAT, soil, G, NU, D)


def _shipped(name, soil=None):
    return sy.YieldSurfaceParams.from_curves(sbc.load_curves(CURVES / name), soil)


def _map(params, hist, w, ux=0.0, uy=0.0, thx=0.0, thy=0.0):
    return sy.return_map(w, ux, uy, thx, thy, hist, params.arrays())


def _commit(params, hist, w, ux=0.0, uy=0.0, thx=0.0, thy=0.0):
    return sy.update_yield_history(w, ux, uy, thx, thy, hist, params.arrays())


def _preloaded(params, w=2.0):
    """History after a monotonic vertical penetration to w (on the flat curve: V0 = V_REF)."""
    hist = sy.initial_yield_history()
    for wi in np.linspace(0.05, w, 40):
        hist = _commit(params, hist, wi)
    return hist


def _capacity(params, v_load):
    """The analytic section radius ρ(v)/V0 = β12 v^β1 (1 − v)^β2 (Martin & Houlsby 2001)."""
    v = v_load / V_REF
    return params.beta12 * v ** params.beta1 * (1.0 - v) ** params.beta2


def _excess(params, out, v0):
    """√Q/ρ − 1 of a returned load: 0 on the surface (dimensionless radial distance)."""
    f = sy.yield_function(out[0], out[1], out[2], out[3], out[4], v0, params.diameter,
                          params.h0, params.m0, params.ecc, params.beta1, params.beta2)
    shape = _capacity(params, out[0]) ** 2
    return np.sqrt(max(f + shape, 0.0) / shape) - 1.0


def _w_for_v(params, hist, v_target, ux, uy, thx, thy):
    """Load control in V: the penetration w at which the returned V equals v_target."""
    w_p = hist[sy.YH_WP]
    k = params.k_v
    return brentq(lambda w: _map(params, hist, w, ux, uy, thx, thy)[0] - v_target,
                  w_p + 1e-3 * v_target / k, w_p + 50.0 * v_target / k, xtol=1e-15, rtol=1e-15)


def _radial_probe(params, hist, v_target, direction, n_steps=40):
    """Displacement probe u = t d (d in (u_x, u_y, θx, θy)) at constant V, committed each
    step, out to 40x the elastic limit (the load then sits on the point of the section
    whose normal is d, to ~1e-5): returns the final load (on the footing) and history."""
    d = np.asarray(direction, dtype=float)
    # elastic limit: the scaled trial s = (K_H u/h0, K_M θ/(D m0)) reaches the size V0
    rate = np.hypot(np.hypot(params.k_h * d[0], params.k_h * d[1]) / params.h0,
                    np.hypot(params.k_m * d[2], params.k_m * d[3]) / (params.m0 * params.diameter))
    t_max = 40.0 * V_REF / rate
    out = None
    for t in np.linspace(0.0, t_max, n_steps + 1)[1:]:
        u = t * d
        w = _w_for_v(params, hist, v_target, *u)
        out = _map(params, hist, w, *u)
        hist = _commit(params, hist, w, *u)
    return out, hist


# --------------------------------------------------------------------------- parameters


def test_params_from_shipped_curves():
    # Reference: ISO 19905-1 A.9.3 / SNAME 5-5A eq. 5.5-5.7 for a rigid circular footing of
    # diameter D (K_H has no extra 1/2: 16GD(1−ν)/(7−8ν) = 32GR(1−ν)/(7−8ν)); the curve
    # header gives G, ν, R and the soil kind (clay → Model B, sand → Model C)
    sand = _shipped("medium_dense_sand")
    clay = _shipped("soft_clay")
    layered = _shipped("sand_over_soft_clay")
    assert (sand.soil, clay.soil, layered.soil) == ("sand", "clay", "sand")
    assert sand.diameter == 16.0 and sand.shear_modulus == 20.0e6 and sand.poisson_ratio == 0.3
    assert sand.k_v == pytest.approx(2 * G * D / (1 - NU), rel=1e-15)
    assert sand.k_h == pytest.approx(16 * G * D * (1 - NU) / (7 - 8 * NU), rel=1e-15)
    assert sand.k_m == pytest.approx(G * D**3 / (3 * (1 - NU)), rel=1e-15)
    assert (sand.h0, sand.m0, sand.ecc, sand.beta1, sand.beta2) == sy.SURFACES["sand"]
    assert (clay.h0, clay.m0, clay.ecc, clay.beta1, clay.beta2) == sy.SURFACES["clay"]
    arrays = sand.arrays()
    assert (arrays.k_v, arrays.k_h, arrays.k_m, arrays.diameter) == (sand.k_v, sand.k_h, sand.k_m, 16.0)
    assert (arrays.h_cone, arrays.p_floor, arrays.c_v) == (sand.cone_height, sand.p_floor, 0.0)
    assert sand.cone_height == pytest.approx(8.0 * np.tan(np.radians(13.0)), rel=1e-15)
    assert sand.p_floor == 0.05   # the curves' first step
    # β12 normalises the shape: max of β12 v^β1 (1 − v)^β2 is 1, at v* = β1/(β1 + β2)
    for p in (sand, clay):
        v = np.linspace(1e-6, 1 - 1e-6, 200001)
        shape = p.beta12 * v ** p.beta1 * (1 - v) ** p.beta2
        assert shape.max() == pytest.approx(1.0, abs=1e-9)
        assert v[shape.argmax()] == pytest.approx(p.v_star, abs=1e-5)
    assert clay.beta12 == 4.0 and clay.v_star == 0.5
    assert sand.v_star == pytest.approx(0.9 / 1.89, rel=1e-15)
    # bad parameters are refused, naming the value
    with pytest.raises(ValueError, match="eccentricity"):
        sy.YieldSurfaceParams.from_vertical_curve(P_FLAT, V_FLAT, "sand", G, NU, D,
                                                  surface=(0.1, 0.1, 1.0, 1.0, 1.0))
    with pytest.raises(ValueError, match="beta2"):
        sy.YieldSurfaceParams.from_vertical_curve(P_FLAT, V_FLAT, "sand", G, NU, D,
                                                  surface=(0.1, 0.1, 0.0, 1.0, 1.2))
    with pytest.raises(ValueError, match="soil"):
        sy.YieldSurfaceParams.from_vertical_curve(P_FLAT, V_FLAT, "rock", G, NU, D)
    with pytest.raises(ValueError, match="increase"):
        sy.YieldSurfaceParams.from_vertical_curve([0.0, 1.0, 1.0], [0.0, 5e7, 1e6], "sand", G, NU, D)


# --------------------------------------------------------------------------- contact diameter


def test_stiffness_follows_contact_diameter_of_cone():
    # Reference: ISO 19905-1 A.9.3 / SNAME 5-5A eq. 5.5-5.7 with the equivalent diameter of
    # the contact area, D(w_p) = 2 w_p/tanα while the 13° cone enters (the bearing diameter
    # B(p) of seabed_curves.bearing_geometry), floored at D(p_floor), p_floor = 0.05 m (the
    # curves' first step), D = 16 m from h_cone = R tanα = 1.847 m on.  Closed-form values.
    params = _shipped("medium_dense_sand")
    tan_a = np.tan(np.radians(13.0))
    h_cone = 8.0 * tan_a
    for w_p, d_exact in ((0.0, 0.1 / tan_a), (0.03, 0.1 / tan_a), (0.5, 1.0 / tan_a),
                         (1.2, 2.4 / tan_a), (h_cone, 16.0), (3.0, 16.0)):
        assert params.contact_diameter(w_p) == pytest.approx(d_exact, rel=1e-14)
        k_v, k_h, k_m = params.stiffness(w_p)
        assert k_v == pytest.approx(2 * G * d_exact / (1 - NU), rel=1e-14)
        assert k_h == pytest.approx(16 * G * d_exact * (1 - NU) / (7 - 8 * NU), rel=1e-14)
        assert k_m == pytest.approx(G * d_exact**3 / (3 * (1 - NU)), rel=1e-14)
    assert params.contact_diameter(0.0) == pytest.approx(0.43315, rel=1e-4)   # 2.7 % of D
    # the kernel's elastic response after a vertical penetration to w_p: the tangent
    # stiffnesses are those of D(w_p) (central differences inside the surface)
    for w_end in (0.3, 1.0, 1.5, 2.5):
        hist = sy.initial_yield_history()
        for w in np.linspace(0.01, w_end, 60):
            hist = _commit(params, hist, w)
        w_p = hist[sy.YH_WP]
        k_v, k_h, k_m = params.stiffness(w_p)
        w0 = w_end - 0.3 * (w_end - w_p)      # unloaded to 70 % of V: inside the surface
        eps_w, eps_u, eps_t = 1e-7, 1e-8, 1e-10
        out = _map(params, hist, w0 + eps_w)
        assert out[-1] == sy.STATE_ELASTIC
        assert (out[0] - _map(params, hist, w0 - eps_w)[0]) / (2 * eps_w) == pytest.approx(k_v, rel=1e-6)
        assert _map(params, hist, w0, eps_u)[1] / eps_u == pytest.approx(k_h, rel=1e-9)
        assert _map(params, hist, w0, 0.0, eps_u)[2] / eps_u == pytest.approx(k_h, rel=1e-9)
        assert _map(params, hist, w0, 0.0, 0.0, eps_t)[3] / eps_t == pytest.approx(k_m, rel=1e-9)
        assert _map(params, hist, w0, 0.0, 0.0, 0.0, eps_t)[4] / eps_t == pytest.approx(k_m, rel=1e-9)
    # a flat footing (cone_height 0, the default of from_vertical_curve): D throughout
    flat = _flat("sand")
    assert flat.contact_diameter(0.0) == D and flat.stiffness(5.0) == (flat.k_v, flat.k_h, flat.k_m)


def test_stiffness_continuous_at_full_embedment():
    # Reference: D(w_p) is continuous at w_p = h_cone (the cone's rim reaches the seabed),
    # so are K_V, K_H, K_M and the virgin response w(V) = w_p + V/K_V(w_p), V = V_c(w_p):
    # penetrating across h_cone in 0.1 mm steps, V and w − w_p change by O(step) only.
    params = _shipped("medium_dense_sand")
    h_cone = params.cone_height
    below = np.array(params.stiffness(h_cone * (1 - 1e-12)))
    above = np.array(params.stiffness(h_cone * (1 + 1e-12)))
    np.testing.assert_allclose(below, above, rtol=3e-12)
    np.testing.assert_allclose(above, (params.k_v, params.k_h, params.k_m), rtol=1e-15)
    hist = sy.initial_yield_history()
    for w in np.linspace(0.05, h_cone - 0.05, 80):
        hist = _commit(params, hist, w)
    ws = np.arange(h_cone - 0.05, h_cone + 0.5, 1e-4)
    vs, wps = [], []
    for w in ws:
        out = _map(params, hist, w)
        hist = _commit(params, hist, w)
        assert out[-1] == sy.STATE_TIP
        vs.append(out[0])
        wps.append(hist[sy.YH_WP])
    vs, wps = np.array(vs), np.array(wps)
    assert wps[0] < h_cone < wps[-1]
    k_v = params.stiffness(wps)[0]
    np.testing.assert_allclose(ws - wps, vs / k_v, rtol=1e-9)   # the elastic relation holds
    # no jump: each 0.1 mm step of w moves w_p by less than it and V by less than K_V of it
    # (the curve's own kink at h_cone, where B stops growing, is all that is left)
    dv, dwp = np.diff(vs), np.diff(wps)
    assert dwp.min() > 0.0 and dwp.max() <= 1e-4 * (1 + 1e-9)
    assert dv.min() > 0.0 and np.all(dv < k_v[1:] * 1e-4)


def test_reaction_continuous_across_commit_on_cone():
    # Reference: the history is a function of the state only through the return map, so
    # the reaction at a state must not change when that state is committed (F = K(w_p)
    # (u − u_p) at the committed w_p; K_H, K_M lag one step inside the return).  Combined
    # loading on the cone (w_p ~ 0.6-1 m, D(w_p) ~ 5-9 m), plastic steps.
    params = _shipped("medium_dense_sand")
    args = params.arrays()
    hist = sy.initial_yield_history()
    for w in np.linspace(0.01, 0.6, 30):
        hist = _commit(params, hist, w)
    rng = np.random.default_rng(13)
    states = set()
    x = np.array([0.6, 0.0, 0.0, 0.0, 0.0])
    for _ in range(60):
        x = x + np.array([0.006, 2e-3, 2e-3, 2e-4, 2e-4]) * rng.uniform(-0.3, 1.0, 5)
        f_before = np.array(sy.yield_surface_reaction(*x, hist, args))
        states.add(_map(params, hist, *x)[-1])
        hist = _commit(params, hist, *x)
        f_after = np.array(sy.yield_surface_reaction(*x, hist, args))
        np.testing.assert_allclose(f_after, f_before, rtol=1e-9, atol=1e-6 * abs(f_before[0]))
    assert hist[sy.YH_WP] < params.cone_height
    assert sy.STATE_PLASTIC in states or sy.STATE_SLIDE in states


# --------------------------------------------------------------------------- vertical


@pytest.mark.parametrize("name", ["medium_dense_sand", "soft_clay", "sand_over_soft_clay"])
def test_vertical_penetration_follows_curve(name):
    # Reference: the hardening law V0 = V_c(w_p) with the elastic offset w = w_p + V/K_V
    # (exact on the piecewise-linear curve: 1e-9 relative is rounding); the layered soil's
    # punch-through drop is followed too (V falls, w_p still grows)
    params = _shipped(name)
    p_v, v_v = params.p_vertical, params.v_vertical
    hist = sy.initial_yield_history()
    for w in np.linspace(-0.5, 12.0, 251):
        out = _map(params, hist, w)
        hist = _commit(params, hist, w)
        w_p = hist[sy.YH_WP]
        if w <= 0.0:
            assert out[:5] == (0.0,) * 5 and out[-1] == sy.STATE_FREE
            continue
        assert out[-1] == sy.STATE_TIP and out[1:5] == (0.0,) * 4
        assert out[0] == pytest.approx(np.interp(w_p, p_v, v_v), rel=1e-9, abs=1e-3)
        # K_V of the contact diameter at w_p (the cone, then the full D)
        assert w - w_p == pytest.approx(out[0] / params.stiffness(w_p)[0], rel=1e-9, abs=1e-15)
    # the virgin curve is reached again only after the elastic reload: unload/reload is elastic
    v_top = out[0]
    for w in (w - 0.01, w - 0.02, w - 0.01, w):
        out = _map(params, hist, w)
        if w < 12.0:
            assert out[-1] == sy.STATE_ELASTIC
            assert out[0] == pytest.approx(v_top - params.k_v * (12.0 - w), rel=1e-12)
        hist = _commit(params, hist, w)
    assert out[0] == pytest.approx(v_top, rel=1e-12)


# --------------------------------------------------------------------------- surface shape


@pytest.mark.parametrize("soil", ["clay", "sand"])
def test_radial_probes_reproduce_section(soil):
    # Reference: Martin & Houlsby (2001) / Houlsby & Cassidy (2002) section at V/V0 = 0.5,
    # √Q = ρ(v) with Q = h² + m² + 2e h m (collinear Hx, My); radial displacement probes at
    # constant V (load control, flat curve: V0 fixed) end on the point of the section whose
    # normal is the probe direction.  2 % is the issue's tolerance (the probes' own error is
    # ~1e-5, the on-surface error ~1e-14); the M = 0 crossing interpolated between the
    # probes gets 5 %.
    params = _flat(soil)
    hist0 = _preloaded(params)
    v_target = 0.5 * V_REF
    rho = _capacity(params, v_target)          # ρ/V0
    e = params.ecc
    points = []
    for phi in np.linspace(0.0, np.pi, 24, endpoint=False):
        # directions (u_x, θy) ∝ (cos φ/K_H, D sin φ/K_M): evenly spread trial loads
        d = (np.cos(phi) / params.k_h, 0.0, 0.0, np.sin(phi) / params.k_m * params.diameter)
        out, _ = _radial_probe(params, hist0, v_target, d)
        assert out[0] == pytest.approx(v_target, rel=1e-12)
        assert abs(_excess(params, out, V_REF)) < 1e-9
        points.append((out[1] / V_REF, out[4] / (params.diameter * V_REF)))
    h, m = np.array(points).T
    hn, mn = h / params.h0, m / params.m0
    # every probe on the analytic ellipse h² + m² + 2e h m = ρ² (2 %)
    np.testing.assert_allclose(np.sqrt(hn**2 + mn**2 + 2 * e * hn * mn), rho, rtol=0.02)
    # the pure horizontal probe (θ held) ends at the widest H: h0 ρ/√(1 − e²), at m = −e h
    assert h[0] == pytest.approx(params.h0 * rho / np.sqrt(1 - e * e), rel=0.02)
    assert mn[0] == pytest.approx(-e * hn[0], rel=0.02)
    # H/V0 where M = 0 (moment-free horizontal capacity) = h0 ρ: the peak H/V0 at
    # V/V0 = 0.5 (clay: h0 = 0.127).  The probe along that point's normal,
    # (Δu, Δθ) ∝ (1/h0, e/(D m0)), ends on it
    out, _ = _radial_probe(params, hist0, v_target, (1 / params.h0, 0.0, 0.0,
                                                     e / (params.m0 * params.diameter)))
    assert abs(out[4]) < 1e-4 * params.m0 * params.diameter * V_REF   # probe converged ~1e-5
    assert out[1] / V_REF == pytest.approx(params.h0 * rho, rel=0.02)
    if soil == "clay":
        assert out[1] / V_REF == pytest.approx(0.127, rel=0.02)
    # and the M = 0 crossing interpolated between the probes (the section is even,
    # (H, M) -> (−H, −M), so half the directions and their mirror images cover it)
    h_all, m_all = np.concatenate([h, -h]), np.concatenate([m, -m])
    pos = h_all > 0
    order = np.argsort(m_all[pos])
    h_m0 = np.interp(0.0, m_all[pos][order], h_all[pos][order])
    assert h_m0 == pytest.approx(params.h0 * rho, rel=0.05)   # 12 chords of an ellipse: 5 %
    # orientation: e < 0 enlarges the section where H_x M_y > 0 (load applied above the
    # reference point, a leg pushed over): its widest point has M of the sign of H
    assert e < 0 and m[0] > 0 and h[0] > 0


@pytest.mark.parametrize("soil", ["clay", "sand"])
def test_swipe_tracks_surface_to_widest_section(soil):
    # Reference: swipe tests (Tan 1990; Martin & Houlsby 2000): from the tip V = V0, hold w
    # and drive u (or θ): the load travels on the surface (on-surface error ~1e-12, bound
    # 1e-9) down to the widest section v* = β1/(β1+β2) (clay 0.5), where the swipe's
    # H/V0 = h0/√(1 − e²) (M/(D V0) = m0/√(1 − e²)); 2 % as the tolerance
    params = _flat(soil)
    e = params.ecc
    for axis, peak in ((1, params.h0), (4, params.m0)):
        hist = _preloaded(params)
        w = 2.0
        v_prev = V_REF * (1 + 1e-12)
        for t in np.linspace(0.0, 1.0, 121)[1:]:
            # out to 0.6 m (0.6 m/D): V has then settled on v* to ~1e-5
            u = np.zeros(4)
            u[axis - 1] = t * (0.6 if axis == 1 else 0.6 / params.diameter)
            out = _map(params, hist, w, *u)
            hist = _commit(params, hist, w, *u)
            assert out[0] <= v_prev          # V falls monotonically along the swipe
            v_prev = out[0]
            if out[-1] == sy.STATE_PLASTIC:
                assert abs(_excess(params, out, V_REF)) < 1e-9
        load = out[axis] / (V_REF * (1.0 if axis == 1 else params.diameter))
        assert out[0] / V_REF == pytest.approx(params.v_star, rel=0.02)
        assert load == pytest.approx(peak / np.sqrt(1 - e * e), rel=0.02)


def test_isotropic_vector_interaction():
    # Reference: the vector surface depends on |H|, |M| and (h × m)·e_z only, so a
    # horizontal probe at 30° (or 45°, 77°) ends at the same |H| as at 0°, along the
    # probe (isotropy to rounding, 1e-9); the old per-axis law reached √2 H_max at 45°.
    # The moment that θ held builds up is about the axis perpendicular to H, in the
    # pushover sense: M ∥ e_z × H = (−Hy, Hx).
    params = _flat("sand")
    hist0 = _preloaded(params)
    v_target = 0.4 * V_REF
    ref = None
    for deg in (0.0, 30.0, 45.0, 77.0):
        a = np.radians(deg)
        out, _ = _radial_probe(params, hist0, v_target, (np.cos(a), np.sin(a), 0.0, 0.0))
        h = np.hypot(out[1], out[2])
        m = np.hypot(out[3], out[4])
        if ref is None:
            ref = (h, m)
            assert h / V_REF == pytest.approx(
                params.h0 * _capacity(params, v_target) / np.sqrt(1 - params.ecc**2), rel=1e-9)
        assert (h, m) == pytest.approx(ref, rel=1e-9)
        assert np.arctan2(out[2], out[1]) == pytest.approx(a, abs=1e-9)
        # (Mx, My) ∥ (−Hy, Hx) for e < 0: H_x M_y − H_y M_x = |H||M| > 0
        assert out[1] * out[4] - out[2] * out[3] == pytest.approx(h * m, rel=1e-9)


# --------------------------------------------------------------------------- plasticity


@pytest.mark.parametrize("soil", ["clay", "sand"])
def test_path_inside_surface_is_elastic_and_reversible(soil):
    # Reference: elasticity inside the yield surface: out-and-back excursions inside the
    # surface leave the history bit for bit unchanged and return the force to 1e-9
    params = _shipped("medium_dense_sand", soil)
    hist = sy.initial_yield_history()
    for w in np.linspace(0.1, 3.0, 30):
        hist = _commit(params, hist, w)
    assert _map(params, hist, 3.0, 0.004, 0.0, 0.0, 2e-5)[-1] == sy.STATE_PLASTIC
    hist = _commit(params, hist, 3.0, 0.004, 0.0, 0.0, 2e-5)   # onto the surface
    w0, u0 = 3.0 - 0.3 * _map(params, hist, 3.0)[0] / params.k_v, (0.002, 0.0, 0.0, 1e-5)
    hist = _commit(params, hist, w0, *u0)                       # unload: inside
    start = hist.copy()
    f0 = np.array(sy.yield_surface_reaction(w0, *u0, hist, params.arrays()))
    rng = np.random.default_rng(3)
    path = rng.normal(0.0, 1.0, (50, 5)) * [2e-3, 2e-4, 2e-4, 2e-6, 2e-6]
    path = np.concatenate([path, path[::-1], [np.zeros(5)]])    # out and back to the start
    for dw, dux, duy, dtx, dty in path:
        args = (w0 + dw, u0[0] + dux, u0[1] + duy, u0[2] + dtx, u0[3] + dty)
        assert _map(params, hist, *args)[-1] == sy.STATE_ELASTIC
        hist = _commit(params, hist, *args)
        assert np.array_equal(hist, start)
    f1 = np.array(sy.yield_surface_reaction(w0, *u0, hist, params.arrays()))
    np.testing.assert_allclose(f1, f0, rtol=1e-9, atol=1e-9 * abs(f0[0]))


@pytest.mark.parametrize("name,soil", [("medium_dense_sand", "sand"), ("soft_clay", "clay"),
                                       ("sand_over_soft_clay", "sand"),
                                       ("medium_dense_sand", "clay")])
def test_random_path_penetration_grows_and_work_is_dissipated(name, soil):
    # Reference: the flow rule Δw_p = Δλ max(∂f/∂V, 0) >= 0 and associated lateral flow:
    # w_p never decreases (exactly), the plastic work of every committed step
    # V Δw_p + H·Δu_p + M·Δθ_p >= 0 (to rounding: -1e-9 of Σ|F||Δu_p|), the committed load
    # is never outside the surface (f <= 1e-9), and the history's W_p sums the steps
    params = _shipped(name, soil)
    rng = np.random.default_rng(7)
    hist = sy.initial_yield_history()
    lat = np.zeros(4)
    states = set()
    total = 0.0
    for i in range(400):
        # lowering 4 mm/step through a 0.1 m heave with noise; random sway and rocking
        w = -0.2 + 0.004 * i + 0.1 * np.sin(2 * np.pi * i / 40) + 0.003 * rng.normal()
        lat = lat + rng.normal(0.0, 1.0, 4) * [0.003, 0.003, 2e-4, 2e-4]
        x = (w, *lat)
        out = _map(params, hist, *x)
        new = _commit(params, hist, *x)
        states.add(out[-1])
        assert new[sy.YH_WP] >= hist[sy.YH_WP]
        dp = new[:5] - hist[:5]
        work = float(np.dot(out[:5], dp))
        assert work >= -1e-9 * float(np.dot(np.abs(out[:5]), np.abs(dp))) - 1e-9
        assert new[sy.YH_WORK] - hist[sy.YH_WORK] == pytest.approx(work, rel=1e-12, abs=1e-6)
        total += work
        if out[-1] != sy.STATE_FREE:
            v0 = np.interp(new[sy.YH_WP], params.p_vertical, params.v_vertical)
            f = sy.yield_function(*out[:5], v0, params.diameter, params.h0, params.m0,
                                  params.ecc, params.beta1, params.beta2)
            assert f <= 1e-9
        hist = new
    assert hist[sy.YH_WORK] == pytest.approx(total, rel=1e-9)
    assert hist[sy.YH_WP] > 1.0
    # the path visits every branch of the return map
    assert states == {sy.STATE_FREE, sy.STATE_ELASTIC, sy.STATE_SLIDE, sy.STATE_PLASTIC,
                      sy.STATE_TIP}


def test_no_tension_and_lift_off():
    # Reference: no tension (ISO 19905-1 A.9.3: compression-only foundation): V_trial <= 0
    # gives no force or moment; above the seabed nothing; after a lift-off the lateral
    # plastic displacements follow the spudcan, so a re-landing at a new position starts
    # from zero lateral force (up to the elastic increment of the step)
    params = _shipped("medium_dense_sand")
    args = params.arrays()
    hist = sy.initial_yield_history()
    assert sy.yield_surface_reaction(-0.3, 0.1, 0.2, 0.01, 0.02, hist, args) == (0.0,) * 5
    for w in np.linspace(0.1, 2.0, 20):
        hist = _commit(params, hist, w)
    hist = _commit(params, hist, 2.0, 0.003, 0.0, 0.0, 0.0)
    w_p = hist[sy.YH_WP]
    for w in (w_p, w_p - 1e-6, w_p - 0.5, -1.0):
        assert sy.yield_surface_reaction(w, 0.3, -0.2, 0.02, -0.01, hist, args) == (0.0,) * 5
    lifted = _commit(params, hist, w_p - 0.1, 0.5, -0.2, 0.02, -0.01)
    assert lifted[sy.YH_WP] == w_p and lifted[sy.YH_WORK] == hist[sy.YH_WORK]
    assert tuple(lifted[1:5]) == (0.5, -0.2, 0.02, -0.01)
    v, hx, hy, mx, my = sy.yield_surface_reaction(w_p + 0.001, 0.5, -0.2, 0.02, -0.01, lifted, args)
    assert w_p < params.cone_height   # on the cone: K_V of D(w_p) = D w_p/h_cone
    assert v == pytest.approx(params.stiffness(w_p)[0] * 0.001, rel=1e-12)
    assert (hx, hy, mx, my) == (0.0,) * 4


@pytest.mark.parametrize("soil", ["clay", "sand"])
def test_reaction_is_continuous(soil):
    # Reference: continuity of the return map in the displacements.  Along fine lines
    # through every branch (lift-off, elastic, sliding, penetrating, tip) the largest
    # force increment between neighbouring points falls with the spacing: at 4x finer
    # spacing <= 0.35x (Lipschitz: 0.25; sand's section grows as V^0.9 at V -> 0, Hölder:
    # 0.29), so there is no jump.  Where the flow is associated (dense side, trial above
    # 0.8 V0) the map is non-expansive in the energy norm, ‖ΔF‖_K⁻¹ <= ‖Δu‖_K (1e-9:
    # rounding); the truncated vertical flow on the loose side lets the section grow with
    # V at fixed w_p (measured ‖ΔF‖_K⁻¹/‖Δu‖_K up to 1.4 clay, 1.9 sand at 2001 points)
    params = _shipped("medium_dense_sand", soil)
    args = params.arrays()
    hist = sy.initial_yield_history()
    for w in np.linspace(0.1, 2.0, 20):
        hist = _commit(params, hist, w)
    w_p = hist[sy.YH_WP]
    v0 = np.interp(w_p, params.p_vertical, params.v_vertical)
    k = np.array([params.k_v, params.k_h, params.k_h, params.k_m, params.k_m])
    lateral = v0 * np.array([params.h0 / params.k_h, params.h0 / params.k_h,
                             params.m0 * params.diameter / params.k_m,
                             params.m0 * params.diameter / params.k_m])
    rng = np.random.default_rng(5)
    states = set()
    for v_centre in (-0.2, 0.3, 0.6, 1.1):      # V_trial/V0 at the centre of the lines
        for _ in range(3):
            ends = [np.array([w_p + (v_centre + 0.3 * rng.normal()) * v0 / params.k_v,
                              *(rng.normal(0.0, 1.0, 4) * lateral)]) for _ in range(2)]
            jumps = []
            for n in (201, 801):
                ts = np.linspace(0.0, 1.0, n)
                res = [sy.return_map(*(ends[0] + t * (ends[1] - ends[0])), hist, args)
                       for t in ts]
                states.update(r[-1] for r in res)
                loads = np.array([r[:5] for r in res])
                du = np.sqrt(np.sum(k * ((ends[1] - ends[0]) * (ts[1] - ts[0])) ** 2))
                df = np.sqrt(np.sum(np.diff(loads, axis=0) ** 2 / k, axis=1))
                jumps.append(df.max())
                if v_centre > 1.0:
                    assert df.max() <= (1.0 + 1e-9) * du
            assert jumps[1] <= 0.35 * jumps[0] + 1e-12 * v0 / np.sqrt(params.k_v)
    assert len(states) == 5


@pytest.mark.parametrize("soil", ["clay", "sand"])
def test_tip_normal_cone(soil):
    # Reference: Model B's β2 = 1 makes the tip V = V0 a cone: a penetrating step whose
    # lateral trial is inside the tip's normal cone, β12 ‖s‖* <= Δw_p (‖s‖* = u h0/√(1−e²)
    # for a sway u), returns to the tip with H = M = 0 (the sway is all plastic); beyond,
    # H grows from 0 continuously.  Model C's β2 = 0.99 rounds the tip: H is nonzero but
    # tiny (below 1e-3 h0 V0) for a sway well inside the clay cone
    p_v = np.array([0.0, 10.0])
    v_v = np.array([0.0, 1.0e8])                  # V_c = c p, c = 1e7 N/m: hardening
    params = sy.YieldSurfaceParams.from_vertical_curve(p_v, v_v, soil, G, NU, D)
    hist = sy.initial_yield_history()
    for w in np.linspace(0.2, 2.0, 10):
        hist = _commit(params, hist, w)
    c, k_v, e = 1.0e7, params.k_v, params.ecc
    w = 2.01
    v_top = c * w / (1.0 + c / k_v)               # V = c (w − V/K_V)
    dw_top = (k_v * (w - hist[sy.YH_WP]) - v_top) / k_v
    u_cone = dw_top * np.sqrt(1.0 - e * e) / (4.0 * params.h0)   # β12 = 4 (clay)
    for ratio in (0.5, 0.999, 1.001, 2.0):
        out = _map(params, hist, w, ratio * u_cone)
        assert out[0] <= v_top * (1 + 1e-12)
        if soil == "clay":
            assert (out[-1] == sy.STATE_TIP) == (ratio < 1.0)
            if ratio < 1.0:
                assert out[0] == pytest.approx(v_top, rel=1e-12) and out[1:5] == (0.0,) * 4
            else:
                assert 0.0 < out[1] < (ratio - 1.0) * 50.0 * params.h0 * v_top
        elif ratio < 1.0:
            assert abs(out[1]) < 1e-3 * params.h0 * v_top


# --------------------------------------------------------------------------- compiled kernels


def test_numba_compiled_kernels_equal_python():
    # Reference: the Python kernels themselves; numba may reorder floating point and its
    # pow may differ in the last bit, so 1e-12 relative (the bound)
    numba = pytest.importorskip("numba")
    reaction = numba.njit(cache=True)(sy.yield_surface_reaction)
    update = numba.njit(cache=True)(sy.update_yield_history)
    rng = np.random.default_rng(11)
    for name, soil in (("sand_over_soft_clay", "sand"), ("soft_clay", "clay")):
        params = _shipped(name, soil)
        args = params.arrays()
        hist = sy.initial_yield_history()
        x = np.array([-0.1, 0.0, 0.0, 0.0, 0.0])
        for _ in range(120):
            x = x + [0.01, 0, 0, 0, 0] + rng.normal(0.0, 1.0, 5) * [0.03, 0.004, 0.004, 3e-4, 3e-4]
            f_py = np.array(sy.yield_surface_reaction(*x, hist, args))
            f_nb = np.array(reaction(*x, hist, args))
            np.testing.assert_allclose(f_nb, f_py, rtol=1e-12, atol=1e-12 * abs(f_py[0]))
            h_py = sy.update_yield_history(*x, hist, args)
            np.testing.assert_allclose(update(*x, hist, args), h_py, rtol=1e-12, atol=1e-15)
            hist = h_py


# --------------------------------------------------------------------------- radiation dashpot

RHO_S = 2000.0   # saturated soil density for the closed-form checks [kg/m^3]


def _flat_footing_damped(v_cap=5.0e9):
    """A flat footing (D(w_p) = D) on a flat hardening curve (V0 = v_cap beyond 1 m) with
    the radiation dashpot: a linear spring K_V beside the dashpot c_V inside the surface."""
    p = np.array([0.0, 1.0, 100.0])
    v = np.array([0.0, v_cap, v_cap])
    return sy.YieldSurfaceParams.from_vertical_curve(p, v, "sand", G, NU, D, soil_density=RHO_S)


def test_radiation_dashpot_is_lysmers_analog():
    # Reference: Lysmer & Richart (1966) / Richart, Hall & Woods (1970): c_V = 3.4 R² √(ρG)/(1−ν)
    # beside K_V = 4GR/(1−ν), i.e. c_V = 0.85 K_V R/V_s; Gazetas (1991): ρ V_La A with
    # V_La = 3.4 V_s/(π(1−ν)).  On the cone it scales with the contact area, (D(w_p)/D)².
    r, v_s = 0.5 * D, np.sqrt(G / RHO_S)
    c = sy.radiation_dashpot(G, NU, RHO_S, D)
    assert c == pytest.approx(3.4 * r * r * np.sqrt(RHO_S * G) / (1.0 - NU), rel=1e-14)
    assert c == pytest.approx(RHO_S * 3.4 * v_s / (np.pi * (1.0 - NU)) * np.pi * r * r, rel=1e-14)
    k_v = sbc.elastic_stiffness(G, NU, D)[0]
    assert c == pytest.approx(0.85 * k_v * r / v_s, rel=1e-14)
    curves = sbc.load_curves(CURVES / "medium_dense_sand")
    rho = sy.soil_density_from_curves(curves)
    assert rho == pytest.approx(10.0e3 / 9.81 + 1025.0, rel=1e-14)
    assert sy.soil_density_from_curves(sbc.load_curves(CURVES / "soft_clay")) == pytest.approx(
        6.0e3 / 9.81 + 1025.0, rel=1e-14)
    params = sy.YieldSurfaceParams.from_curves(curves, soil_density=rho)
    for w_p in (0.0, 0.5, params.cone_height, 3.0):
        ratio = params.contact_diameter(w_p) / params.diameter
        assert params.dashpot(w_p) == pytest.approx(params.c_v * ratio ** 2, rel=1e-14)
    assert params.arrays().c_v == params.c_v > 0.0
    assert sy.YieldSurfaceParams.from_curves(curves).c_v == 0.0


def test_mass_on_spring_and_dashpot_matches_damped_oscillator():
    # Reference: a rigid mass m on a linear spring K and dashpot c (the footing inside the
    # surface, preloaded to w_p): damped frequency ω_d = ω_n √(1−ζ²), ω_n = √(K/m),
    # ζ = c/(2√(Km)), logarithmic decrement δ = 2πζ/√(1−ζ²) (e.g. Chopra, Dynamics of
    # Structures, §2.2).  m is chosen for ζ = 0.1; the oscillation about the static
    # settlement mg/K stays in compression and inside the surface.
    from scipy.integrate import solve_ivp

    params = _flat_footing_damped()
    args = params.arrays()
    k, c = params.k_v, params.c_v
    zeta = 0.1
    m = (c / (2.0 * zeta)) ** 2 / k
    g = 9.81
    hist = sy.initial_yield_history()
    hist[sy.YH_WP] = 2.0                       # preloaded: V0 = 5e9 N > the weight
    w_eq = 2.0 + m * g / k
    assert m * g < 0.5 * 5.0e9

    def rhs(_, y):
        v = sy.yield_surface_reaction_damped(y[0], 0.0, 0.0, 0.0, 0.0, y[1], hist, args)[0]
        return [y[1], g - v / m]

    omega_n = np.sqrt(k / m)
    period = 2.0 * np.pi / (omega_n * np.sqrt(1.0 - zeta ** 2))
    peak = lambda _, y: y[1]
    sol = solve_ivp(rhs, (0.0, 4.5 * period), [w_eq + 0.3 * m * g / k, 0.0], method="DOP853",
                    rtol=1e-12, atol=1e-15, events=peak)
    t_ev, y_ev = sol.t_events[0], sol.y_events[0][:, 0]
    maxima = [(t, y - w_eq) for t, y in zip(t_ev, y_ev) if y > w_eq]
    assert len(maxima) >= 4
    ratios = [np.log(a0 / a1) for (_, a0), (_, a1) in zip(maxima[:-1], maxima[1:])]
    periods = np.diff([t for t, _ in maxima])
    np.testing.assert_allclose(ratios, 2.0 * np.pi * zeta / np.sqrt(1.0 - zeta ** 2), rtol=1e-7)
    np.testing.assert_allclose(periods, period, rtol=1e-7)
    # without the dashpot the same mass does not decay
    undamped = solve_ivp(lambda _, y: [y[1], g - sy.yield_surface_reaction(
        y[0], 0.0, 0.0, 0.0, 0.0, hist, params.arrays())[0] / m], (0.0, 4.5 * period),
        [w_eq + 0.3 * m * g / k, 0.0], method="DOP853", rtol=1e-12, atol=1e-15, events=peak)
    tops = [y - w_eq for y in undamped.y_events[0][:, 0] if y > w_eq]
    np.testing.assert_allclose(tops, tops[0], rtol=1e-7)


def test_impact_on_spring_and_dashpot_separates_when_the_force_vanishes():
    # Reference: the Kelvin–Voigt impact without tension (Schwager & Pöschel 2007, "Coefficient
    # of restitution and linear-dashpot model revisited", Granular Matter 9): a mass landing
    # at v0 on K ∥ c has x(t) = v0/ω e^(−βt) sin ωt (β = c/2m, ω = √(K/m − β²)) until the force
    # K x + c ẋ falls to zero, then leaves at the velocity of that instant; the force jumps
    # to c v0 at touchdown.  No gravity; the mass keeps its exit velocity after lift-off.
    from scipy.integrate import solve_ivp
    from scipy.optimize import brentq

    params = _flat_footing_damped()
    args = params.arrays()
    k, c = params.k_v, params.c_v
    m = (c / (2.0 * 0.3)) ** 2 / k            # ζ = 0.3
    w_p, v0 = 2.0, 0.5
    hist = sy.initial_yield_history()
    hist[sy.YH_WP] = w_p
    beta, omega = c / (2.0 * m), np.sqrt(k / m - (c / (2.0 * m)) ** 2)
    x = lambda t: v0 / omega * np.exp(-beta * t) * np.sin(omega * t)
    xd = lambda t: v0 * np.exp(-beta * t) * (np.cos(omega * t) - beta / omega * np.sin(omega * t))
    t_sep = brentq(lambda t: k * x(t) + c * xd(t), 0.5 * np.pi / omega, np.pi / omega, xtol=1e-15)
    # the kernel at touchdown: the dashpot's c v0 (the spring carries nothing yet)
    assert sy.yield_surface_reaction_damped(w_p + 1e-15, 0, 0, 0, 0, v0, hist, args)[0] == \
        pytest.approx(c * v0, rel=1e-6)

    def rhs(_, y):
        return [y[1], -sy.yield_surface_reaction_damped(y[0], 0.0, 0.0, 0.0, 0.0, y[1], hist, args)[0] / m]

    sol = solve_ivp(rhs, (0.0, 2.0 * np.pi / omega), [w_p + 1e-15, v0], method="DOP853",
                    rtol=1e-12, atol=1e-15, dense_output=True, max_step=t_sep / 200)
    assert sol.y[1, -1] == pytest.approx(xd(t_sep), rel=1e-6)     # the exit velocity
    # Schwager & Pöschel's coefficient of restitution (β < ω_0/√2): it exceeds the free
    # decay's e^(−βπ/ω) because the dashpot lets go before the spring is unloaded
    e_sp = np.exp(-beta / omega * (np.pi - np.arctan(2.0 * beta * omega / (omega ** 2 - beta ** 2))))
    assert -sol.y[1, -1] / v0 == pytest.approx(e_sp, rel=1e-6)
    assert e_sp > np.exp(-beta * np.pi / omega)
    np.testing.assert_allclose(sol.sol(0.5 * t_sep)[0] - w_p, x(0.5 * t_sep), rtol=1e-6)


@pytest.mark.parametrize("soil", ["clay", "sand"])
def test_dashpot_is_passive_and_keeps_the_load_in_the_surface(soil):
    # Reference: plasticity: the total load must lie in the surface of the returned w_p;
    # passivity of a dashpot, (V − V_s) ẇ >= 0; V = V_s + c_V(w_p) ẇ wherever that is
    # inside; no force out of contact; c_v = 0 is the rate-independent reaction exactly.
    curves = sbc.load_curves(CURVES / "medium_dense_sand")
    params = sy.YieldSurfaceParams.from_curves(curves, soil, soil_density=RHO_S)
    args = d_args = params.arrays()
    rng = np.random.default_rng(5)
    hist = sy.initial_yield_history()
    x = np.array([0.0, 0.0, 0.0, 0.0, 0.0])
    seen = {"free": 0, "uncapped": 0, "capped": 0}
    for _ in range(400):
        x = x + [0.004, 0, 0, 0, 0] + rng.normal(0.0, 1.0, 5) * [0.01, 0.002, 0.002, 2e-4, 2e-4]
        w_dot = rng.normal(0.0, 0.5)
        out = sy.return_map(*x, hist, args)
        v_s = out[0]
        tot = sy.yield_surface_reaction_damped(*x, w_dot, hist, d_args)
        assert tot[1:] == sy.yield_surface_reaction(*x, hist, args)[1:]
        assert sy.yield_surface_reaction_damped(*x, w_dot, hist, args._replace(c_v=0.0)) == \
            sy.yield_surface_reaction(*x, hist, args)
        v = tot[0]
        if out[10] == sy.STATE_FREE:
            assert v == 0.0
            seen["free"] += 1
        else:
            assert (v - v_s) * w_dot >= 0.0 and v >= 0.0
            v0 = np.interp(out[5], params.p_vertical, params.v_vertical)
            f = sy.yield_function(v, *out[1:5], v0, params.diameter, params.h0, params.m0,
                                  params.ecc, params.beta1, params.beta2)
            assert f <= 1e-9
            free = v_s + params.dashpot(out[5]) * w_dot
            if abs(v - free) <= 1e-9 * max(v0, 1.0):
                seen["uncapped"] += 1
            else:
                seen["capped"] += 1
                assert (f > -1e-9) or v == 0.0 or v == pytest.approx(v0, rel=1e-12)
        hist = sy.update_yield_history(*x, hist, args)
    assert min(seen.values()) > 10


def test_numba_compiled_damped_kernel_equals_python():
    numba = pytest.importorskip("numba")
    damped = numba.njit(cache=True)(sy.yield_surface_reaction_damped)
    rng = np.random.default_rng(12)
    params = sy.YieldSurfaceParams.from_curves(sbc.load_curves(CURVES / "medium_dense_sand"),
                                               soil_density=RHO_S)
    args = params.arrays()
    hist = sy.initial_yield_history()
    x = np.array([-0.1, 0.0, 0.0, 0.0, 0.0])
    for _ in range(120):
        x = x + [0.01, 0, 0, 0, 0] + rng.normal(0.0, 1.0, 5) * [0.03, 0.004, 0.004, 3e-4, 3e-4]
        w_dot = rng.normal(0.0, 0.5)
        f_py = np.array(sy.yield_surface_reaction_damped(*x, w_dot, hist, args))
        f_nb = np.array(damped(*x, w_dot, hist, args))
        np.testing.assert_allclose(f_nb, f_py, rtol=1e-12, atol=1e-12 * abs(f_py[0]))
        hist = sy.update_yield_history(*x, hist, params.arrays())
