"""Hydrodynamic loads on the leg and spudcan, gravity's geometric stiffness.

References, each independent of the code under test:
- Morison: the closed-form depth integrals of the Airy kinematics on a fixed vertical
  cylinder (∫ cosh kz dz, ∫ cosh² kz dz), finite and deep water; the drag and added-mass
  force of a cylinder moving in still water, written out here;
- the sea model's own kernels (`salacia.sea.waves`) for the compiled kinematics;
- spudcan: the thin-disc limits (8/3) ρ r³ and (16/45) ρ r⁵ (Lamb 1932 §108, DNV-RP-C205
  Table A-2), DNV-RP-C205 Table A-2's C_A = 0.62 of a vertical cylinder (b/2a = 1.2) moving
  across its axis, the squeeze-flow (lubrication) limits π ρ r⁴/(8 g) in heave and
  π ρ r⁶/(96 g) in rotation (derived in the module docstring of leg_hydro / here), the
  image-dipole far field ρ p²/(16 π h³), a spring-mass frequency √(k/(m + m_a));
- gravity: the metacentric heel of hull + hanging leg by hand, ρ g V GM with G the true
  centre of gravity; Euler's clamped-free column π² E I/(4 L²).
"""

import json
import math
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as sla
from scipy.integrate import solve_ivp

from salacia import plant, triton
from salacia.jackhouse import contacts as jacking
from salacia.leg import truss as leg
from salacia.sea import waves as sea
from salacia.jackhouse import linear as jack_house_linear
from salacia.leg import hydro as lh
from salacia.config import load_config
from salacia.geometrybuilder import build_model

ROOT = Path(__file__).resolve().parents[1]
RHO = 1025.0


def _column(depth, n, D=1.0, cd=0.0, cm=2.0, ng=2, x0=0.0):
    """A vertical cylinder of n elements from the seabed to the still-water level."""
    z = np.linspace(0.0, depth, n + 1)
    pos = np.column_stack((np.full(n + 1, x0), np.zeros(n + 1), z))
    a, b = np.arange(n), np.arange(1, n + 1)
    inc_a, inc_b = np.zeros((n + 1, n)), np.zeros((n + 1, n))
    inc_a[a, a] = 1.0
    inc_b[b, a] = 1.0
    s, w = lh.gauss_legendre(ng)
    return dict(pos=pos, end_a=a, end_b=b, axis=np.tile([0.0, 0.0, 1.0], (n, 1)), length=np.full(n, depth / n),
                diameter=np.full(n, D), cd=np.full(n, cd), cm=np.full(n, cm), s_gauss=s, w_gauss=w,
                inc_a=inc_a, inc_b=inc_b)


def _forces(el, vel, t, wc, z_top, current=(0.0, 0.0, 1 / 7, False), loop=False):
    args = (el["pos"], vel, t, 1.0, wc.amplitude, wc.omega, wc.k, wc.depth, wc.direction, wc.phase, RHO,
            el["end_a"], el["end_b"], el["axis"], el["length"], el["diameter"], el["cd"], el["cm"], el["s_gauss"],
            el["w_gauss"], z_top)
    if loop:  # the right-hand side's form: reference positions + [translations, velocities]
        ref = el.get("ref", el["pos"])
        qv = np.ascontiguousarray(np.column_stack(((el["pos"] - ref).ravel(), vel.ravel())))
        return lh.morison_forces_loop(ref, qv, *args[2:], *current).reshape(-1, 3)
    return lh.morison_nodal_forces(*args, el["inc_a"], el["inc_b"], *current)


# =========================================================================== kinematics


def test_compiled_kinematics_equal_the_sea_models_kernels():
    """`point_kinematics` (the compiled loop's form) and `wave_kinematics_kernel` equal the
    regular-wave kernels of `salacia.sea.waves` and the irregular-sea kernels, to round-off."""
    s = sea.SeaState(water_depth=40.0, wave_height=2.5, wave_period=8.0, wave_phase=0.7,
                     wave_direction=math.radians(30.0))
    wc = lh.WaveComponents.from_sea_state(s)
    rng = np.random.default_rng(3)
    p = np.column_stack((rng.uniform(-20, 20, 30), rng.uniform(-20, 20, 30), rng.uniform(0.0, 40.0, 30)))
    t = 3.3
    u_ref = s.velocity(p, t)
    a_ref = s.acceleration(p, t)
    u, du = lh.wave_kinematics_kernel(p[:, 0], p[:, 1], p[:, 2], t, wc.amplitude, wc.omega, wc.k, wc.depth,
                                      wc.direction, wc.phase)
    const = lh.wave_constants(wc.amplitude, wc.omega, wc.k, wc.depth, wc.direction)
    pk = np.array([lh.point_kinematics(*pp, t, wc.omega, wc.k, wc.depth, wc.phase, *const) for pp in p])
    for got in (np.column_stack((u, du)), pk):
        assert np.allclose(got[:, :3], u_ref, rtol=1e-12, atol=1e-14)
        assert np.allclose(got[:, 3:], a_ref, rtol=1e-12, atol=1e-14)
    irr = sea.IrregularSea.from_jonswap(2.5, 8.0, n_components=40, seed=2, water_depth=40.0)
    wi = lh.WaveComponents.from_irregular(irr)
    for pp in p[:5]:
        got = lh.point_kinematics(*pp, t, wi.omega, wi.k, wi.depth, wi.phase,
                                  *lh.wave_constants(wi.amplitude, wi.omega, wi.k, wi.depth, wi.direction))
        args = (*pp, t, *irr.kernel_args())
        assert np.allclose(got[:3], sea.irregular_velocity_kernel(*args), rtol=1e-11, atol=1e-14)
        assert np.allclose(got[3:], sea.irregular_acceleration_kernel(*args), rtol=1e-11, atol=1e-14)


def test_compiled_morison_loop_equals_the_vectorised_reference():
    """The right-hand side's loop form equals `morison_nodal_forces` (inclined, partly wetted
    and dry elements, relative velocity, power-law current)."""
    rng = np.random.default_rng(5)
    n_nodes, m = 12, 20
    pos = np.column_stack((rng.uniform(-5, 5, n_nodes), rng.uniform(-5, 5, n_nodes), rng.uniform(20, 45, n_nodes)))
    a = rng.integers(0, n_nodes, m)
    b = (a + 1 + rng.integers(0, n_nodes - 1, m)) % n_nodes
    d = pos[b] - pos[a]
    length = np.linalg.norm(d, axis=1)
    inc_a, inc_b = np.zeros((n_nodes, m)), np.zeros((n_nodes, m))
    inc_a[a, np.arange(m)] = 1.0
    inc_b[b, np.arange(m)] = 1.0
    s, w = lh.gauss_legendre(3)
    el = dict(pos=pos, end_a=a, end_b=b, axis=d / length[:, None], length=length, diameter=rng.uniform(0.3, 0.6, m),
              cd=rng.uniform(0.6, 1.2, m), cm=np.full(m, 2.0), s_gauss=s, w_gauss=w, inc_a=inc_a, inc_b=inc_b)
    vel = rng.normal(0.0, 0.5, (n_nodes, 3))
    el["ref"] = pos - rng.normal(0.0, 0.3, pos.shape)  # the loop adds the translations to the reference
    wc = lh.WaveComponents.from_sea_state(sea.SeaState(water_depth=40.0, wave_direction=0.4))
    cur = (0.8, 0.3, 1 / 7, True)
    ref = _forces(el, vel, 2.1, wc, 35.7, cur)
    got = _forces(el, vel, 2.1, wc, 35.7, cur, loop=True)
    assert np.abs(ref).max() > 1e3
    assert np.allclose(got, ref, rtol=1e-12, atol=1e-9 * np.abs(ref).max())


# =========================================================================== Morison


@pytest.mark.parametrize("depth", [40.0, 300.0])  # k d = 2.5 (finite depth), 18.9 (deep water)
def test_fixed_vertical_cylinder_inline_force_matches_the_closed_form(depth):
    """Fixed vertical cylinder from the seabed to the surface in an oblique Airy wave: the
    inline force is F_I cos θ + F_D |sin θ| sin θ with F_I = ρ C_M (π D²/4) ω² A / k and
    F_D = ½ ρ C_D D ω² A² (sinh 2kd/(4k) + d/2)/sinh² kd (the depth integrals in closed
    form), θ = ω t − k x·e + α, along the wave direction.  Amplitude and phase within 1 %
    (tolerance for the 2-point Gauss rule on 60 elements: ~1e-4 measured)."""
    s = sea.SeaState(water_depth=depth, wave_height=2.5, wave_period=8.0, wave_phase=0.3,
                     wave_direction=math.radians(30.0))
    wc = lh.WaveComponents.from_sea_state(s)
    k, om, A, D = s.wave_number, s.omega, s.wave_amplitude, 1.2
    ts = np.linspace(0.0, s.wave_period, 801)
    theta = om * ts + s.wave_phase
    e = np.array([math.cos(s.wave_direction), math.sin(s.wave_direction), 0.0])
    F_I = RHO * 2.0 * math.pi * D * D / 4.0 * om * om * A / k
    # ∫0^d cosh² kz dz / sinh² kd = (sinh 2kd/(4k) + d/2)/sinh² kd (→ 1/(2k) in deep water)
    drag_integral = (math.sinh(2 * k * depth) / (4 * k) + depth / 2) / math.sinh(k * depth) ** 2
    F_D = 0.5 * RHO * 1.0 * D * om * om * A * A * drag_integral
    el_i = _column(depth, 60, D=D, cd=0.0)
    el_d = _column(depth, 60, D=D, cd=1.0, cm=0.0)  # drag alone
    zero = np.zeros_like(el_i["pos"])
    fi = np.array([_forces(el_i, zero, t, wc, depth).sum(axis=0) for t in ts])
    fd = np.array([_forces(el_d, zero, t, wc, depth).sum(axis=0) for t in ts])
    for f, ref, amp in ((fi, F_I * np.cos(theta), F_I), (fd, F_D * np.abs(np.sin(theta)) * np.sin(theta), F_D)):
        inline = f @ e
        assert np.max(np.abs(f - np.outer(inline, e))) < 1e-9 * amp       # along the wave direction
        assert abs(np.max(np.abs(inline)) / amp - 1.0) < 0.01              # amplitude
        assert np.max(np.abs(inline - ref)) < 0.01 * amp                   # phase (whole history)
    # the inertia force's phase from its first harmonic
    c1 = np.trapezoid(fi @ e * np.exp(-1j * theta), theta) / math.pi
    assert abs(np.angle(c1)) < 0.01


def test_cylinder_moving_in_still_water_feels_drag_and_added_mass():
    """A cylinder (inclined 30° from vertical, half wetted) moving as a rigid body at
    v(t) = V sin ωt in still water: the Morison kernel gives the drag −½ ρ C_D D l_w |v_n| v_n
    on the normal velocity and nothing along the axis, and the members' added-mass matrix
    gives −ρ (C_M − 1) (π D²/4) l_w a_n: together the closed-form force, to round-off."""
    D, cd, cm, L = 0.8, 1.1, 1.9, 20.0
    tilt = math.radians(30.0)
    e = np.array([math.sin(tilt), 0.0, math.cos(tilt)])
    p0 = np.array([0.0, 0.0, 30.0])
    n = 4
    nodes = p0 + np.outer(np.linspace(0.0, L, n + 1), e)
    z_top = 30.0 + 0.5 * L * math.cos(tilt)  # half the length wetted
    el = _column(1.0, n, D=D, cd=cd, cm=cm)
    el.update(pos=nodes, axis=np.tile(e, (n, 1)), length=np.full(n, L / n))
    still = lh.WaveComponents.from_sea_state(sea.SeaState(wave_height=0.0))
    V, om = 0.7, 1.3
    direction = np.array([1.0, 0.5, -0.3])
    v_n_unit = direction - (direction @ e) * e
    l_wet = 0.5 * L
    # added mass matrix of these members (a geometry with these nodes and elements)
    geom = type("G", (), {"nodes": nodes, "elements": np.column_stack((np.arange(n), np.arange(1, n + 1))),
                          "n_dof": 6 * (n + 1)})()
    me = lh.MorisonElements(nodes=np.arange(n + 1), end_a=el["end_a"], end_b=el["end_b"], element=np.arange(n),
                            axis=el["axis"], length=el["length"], diameter=el["diameter"], cd=el["cd"], cm=el["cm"],
                            s_gauss=el["s_gauss"], w_gauss=el["w_gauss"], z_top=z_top, incidence_a=el["inc_a"],
                            incidence_b=el["inc_b"])
    Ma = lh.member_added_mass_matrix(geom, me, RHO)
    rigid = np.zeros(6 * (n + 1))
    for t in np.linspace(0.0, 4.0, 9):
        v = V * math.sin(om * t) * direction
        acc = V * om * math.cos(om * t) * direction
        f_drag = _forces(el, np.tile(v, (n + 1, 1)), t, still, z_top).sum(axis=0)
        vn = V * math.sin(om * t) * v_n_unit
        ref_drag = -0.5 * RHO * cd * D * l_wet * np.linalg.norm(vn) * vn
        assert np.allclose(f_drag, ref_drag, rtol=1e-10, atol=1e-9)
        rigid[:] = 0.0
        for d in range(3):
            rigid[d::6] = acc[d]
        f_mass = -(Ma @ rigid).reshape(-1, 6)[:, :3].sum(axis=0)
        an = V * om * math.cos(om * t) * v_n_unit
        assert np.allclose(f_mass, -RHO * (cm - 1.0) * math.pi * D * D / 4.0 * l_wet * an, rtol=1e-10, atol=1e-9)


def test_current_profiles_and_steady_drag():
    """Uniform and 1/7 power-law currents (DNV-RP-C205 §4.1.4): U(z) = U₀ (z/d)^(1/7), zero
    above the still-water level; a fixed vertical cylinder in a uniform current carries the
    steady drag ½ ρ C_D D d U₀² (closed form), in the current's direction."""
    z = np.array([-1.0, 0.0, 10.0, 20.0, 40.0, 41.0])
    u = lh.current_speed_kernel(z, 1.5, 40.0, 1 / 7, True)
    assert np.allclose(u, [0.0, 0.0, 1.5 * 0.25 ** (1 / 7), 1.5 * 0.5 ** (1 / 7), 1.5, 0.0])
    assert np.allclose(lh.current_speed_kernel(z, 1.5, 40.0, 1 / 7, False), [1.5, 1.5, 1.5, 1.5, 1.5, 0.0])
    el = _column(40.0, 20, D=0.6, cd=1.05)
    still = lh.WaveComponents.from_sea_state(sea.SeaState(wave_height=0.0))
    f = _forces(el, np.zeros_like(el["pos"]), 0.0, still, 40.0, (1.5, math.radians(60.0), 1 / 7, False)).sum(0)
    ref = 0.5 * RHO * 1.05 * 0.6 * 40.0 * 1.5 ** 2
    assert np.allclose(f, ref * np.array([0.5, math.sqrt(3) / 2, 0.0]), rtol=1e-12)
    # power law: ∫ (z/d)^(2/7) dz = d 7/9
    fp = _forces(el, np.zeros_like(el["pos"]), 0.0, still, 40.0, (1.5, 0.0, 1 / 7, True)).sum(0)
    assert fp[0] == pytest.approx(ref * 7 / 9, rel=2e-3)  # Gauss rule on the z^(2/7) cusp at the seabed


# =========================================================================== spudcan


def test_spudcan_far_field_table_meets_its_analytic_limits():
    """Capytaine's far-field table (benchmarks/spudcan_added_mass.py): extrapolated to zero
    thickness it gives the thin disc's (8/3) ρ r³ in heave (within 2 %) and (16/45) ρ r⁵ in
    rotation (within 3 %); at h/2r = 1.2 its surge is DNV-RP-C205 Table A-2's vertical
    cylinder, C_A = 0.62 on π r² h (within 2 %)."""
    t = lh.SPUDCAN_FAR_FIELD
    heave0 = t[0, 1] - t[0, 0] * (t[1, 1] - t[0, 1]) / (t[1, 0] - t[0, 0])
    roll0 = t[0, 3] - t[0, 0] * (t[1, 3] - t[0, 3]) / (t[1, 0] - t[0, 0])
    assert heave0 == pytest.approx(8.0 / 3.0, rel=0.02)
    assert roll0 == pytest.approx(16.0 / 45.0, rel=0.03)
    assert t[-1, 2] == pytest.approx(0.62 * math.pi * 2.4, rel=0.02)
    # the default spudcan: 1.19 × the thin disc's heave added mass
    c = lh.spudcan_far_field_coefficients(2.5 / 16.0)
    assert c[0] / (8.0 / 3.0) == pytest.approx(1.19, abs=0.005)


def _kernel(gap, sh):
    return lh.spudcan_added_mass_kernel(gap, sh.radius, sh.height, sh.table_x, sh.table_c, sh.tail,
                                        sh.mass_far[[2, 0, 3]], sh.x_min)


def test_seabed_table_is_monotone_and_matches_its_source():
    """The near-seabed table equals its source (benchmarks/spudcan_added_mass.json, the
    Capytaine method-of-images computation) at every tabulated gap, through the run-time
    interpolation; it is monotone (added mass falls with the gap, dm/dgap ≤ 0), continuous
    into the image-dipole tail and held below the minimum gap (also when penetrating)."""
    src = json.loads((ROOT / "benchmarks" / "spudcan_added_mass.json").read_text())
    table = lh.SPUDCAN_SEABED_TABLE
    assert len(src["seabed"]) == table.shape[0]
    for row, (g, v) in zip(table, src["seabed"].items()):
        assert row[0] == pytest.approx(float(g))
        assert np.allclose(row[1:], [v["heave"], v["surge"], v["roll"]], rtol=0.0, atol=5e-6)  # 5 decimals
    far = src["far_field"]
    assert np.allclose(lh.SPUDCAN_FAR_FIELD[:, 1:], [[v["heave"], v["surge"], v["roll"]] for v in far.values()],
                       rtol=0.0, atol=5e-6)
    p = leg.LegParameters()
    sh = lh.spudcan_hydro(p, lh.LegHydroParameters(model="morison", spudcan_min_gap=0.0))
    r = p.spudcan_radius
    scale = np.array([RHO * r ** 3, RHO * r ** 3, RHO * r ** 5])
    for row in table:
        m, _ = _kernel(row[0] * r, sh)
        assert np.allclose(m, row[1:] * scale, rtol=1e-10)
    gaps = np.geomspace(table[0, 0] * r, 50.0 * r, 2000)
    ms = np.array([_kernel(g, sh)[0] for g in gaps])
    dms = np.array([_kernel(g, sh)[1] for g in gaps])
    assert np.all(np.diff(ms, axis=0) <= 1e-9 * ms[:-1])
    assert np.all(dms <= 1e-9)
    g_end = table[-1, 0] * r
    assert np.allclose(_kernel(g_end * (1 + 1e-9), sh)[0], _kernel(g_end * (1 - 1e-9), sh)[0], rtol=1e-7)
    assert np.allclose(_kernel(1e4, sh)[0], sh.mass_far[[2, 0, 3]], rtol=1e-6)
    capped = lh.spudcan_hydro(p, lh.LegHydroParameters(model="morison", spudcan_min_gap=0.1))
    m_cap, dm_cap = _kernel(0.1, capped)
    for g in (0.05, 0.0, -0.3):
        m, dm = _kernel(g, capped)
        assert np.array_equal(m, m_cap) and np.all(dm == 0.0)


def test_seabed_table_approaches_the_squeeze_flow_and_image_dipole_limits():
    """Independent limits of a disc near a wall: squeeze flow (lubrication) m → π ρ r⁴/(8 g)
    in heave and π ρ r⁶/(96 g) in rotation as g → 0 (the 1/g coefficient from the two
    smallest gaps within 2 % and 5 %); far away m → m∞ + ρ p²/(16 π h³), p = m∞/ρ + V, h the
    centre's distance from the wall (the image dipole; the excess within 10 % at gap = 3 r)."""
    t = lh.SPUDCAN_SEABED_TABLE
    c_heave = (t[0, 1] - t[1, 1]) / (1 / t[0, 0] - 1 / t[1, 0])
    c_roll = (t[0, 3] - t[1, 3]) / (1 / t[0, 0] - 1 / t[1, 0])
    assert c_heave == pytest.approx(math.pi / 8, rel=0.02)
    assert c_roll == pytest.approx(math.pi / 96, rel=0.05)
    far = lh.spudcan_far_field_coefficients(lh.SPUDCAN_SEABED_THICKNESS)[0]
    thickness = 2 * lh.SPUDCAN_SEABED_THICKNESS
    p = far + math.pi * thickness
    h = t[-1, 0] + 0.5 * thickness
    assert t[-1, 1] - far == pytest.approx(p * p / (16 * math.pi * h ** 3), rel=0.10)


def _spring_mass(sh, m_s, k, z_eq, with_gap_forces=True):
    """Spudcan heave on a spring (centre height z, rest at z_eq), in the mass-normalised
    coordinate of a 1-DOF 'basis' U = 1/√M0 whose mass M0 holds the added mass at the
    initial gap; the gap-dependent part by `spudcan_mass_update`, as in the plant."""
    M0 = m_s + sh.mass_ref[2]
    U = np.zeros((1, 5))
    U[0, 2] = 1.0 / math.sqrt(M0)
    G = U.T @ U
    z_tip0 = sh.gap_ref  # tip height where q = 0

    def rhs(t, y):
        x, xd = y
        q, v = x * U[0, 2], xd * U[0, 2]  # the spudcan's heave displacement and velocity
        m3, dm3 = _kernel(z_tip0 + q, sh)
        dm5 = np.array([0.0, 0.0, m3[0] - sh.mass_ref[2], 0.0, 0.0])
        f_dof = np.zeros(5)
        f_dof[2] = -k * (q - (z_eq - z_tip0))
        if with_gap_forces:
            f_dof += lh.spudcan_gap_forces(np.array([0.0, 0.0, v, 0.0, 0.0]), np.array([0.0, 0.0, dm3[0], 0, 0]))
        f = np.array([U[0] @ f_dof])
        acc = lh.spudcan_mass_update(f, U, G, dm5)
        return [xd, acc[0]]

    def energy(y):
        q, v = y[0] * U[0, 2], y[1] * U[0, 2]
        m3, _ = _kernel(z_tip0 + q, sh)
        return 0.5 * (m_s + m3[0]) * v * v + 0.5 * k * (q - (z_eq - z_tip0)) ** 2

    return rhs, energy, U[0, 2]


def test_spudcan_heave_oscillation_far_from_the_seabed_has_the_added_mass_frequency():
    """A spudcan (0.3e6 kg) on a spring (k = 2e7 N/m) oscillating 160 m (20 r) above the
    seabed, with the mass matrix holding the added mass of its 1.4 m initial gap and the
    difference by the Woodbury update: the free oscillation's frequency (zero crossings over
    10 periods) equals √(k/(m + m_a∞)) within 1 %, m_a∞ = 1.19 (8/3) ρ r³ (and differs from
    √(k/m) by a factor 2.6)."""
    p = leg.LegParameters()
    sh = lh.spudcan_hydro(p, lh.LegHydroParameters(model="morison"))
    m_s, k = p.spudcan_mass, 2.0e7
    z_eq = 160.0
    rhs, energy, u = _spring_mass(sh, m_s, k, z_eq)
    x_eq = (z_eq - sh.gap_ref) / u
    sol = solve_ivp(rhs, (0.0, 30.0), [x_eq + 0.5 / u, 0.0], rtol=1e-10, atol=1e-12, max_step=0.01,
                    dense_output=True)
    t = np.linspace(0.0, 30.0, 300001)
    dx = sol.sol(t)[0] - x_eq
    up = np.flatnonzero((dx[:-1] < 0) & (dx[1:] >= 0))
    tz = t[up] - dx[up] * (t[up + 1] - t[up]) / (dx[up + 1] - dx[up])
    period = np.mean(np.diff(tz))
    m_far = lh.spudcan_far_field_coefficients(p.spudcan_height / (2 * p.spudcan_radius))[0] * RHO * p.spudcan_radius ** 3
    omega_ref = math.sqrt(k / (m_s + m_far))
    assert 2 * math.pi / period == pytest.approx(omega_ref, rel=0.01)
    assert math.sqrt(k / m_s) / omega_ref > 2.5


def test_gap_dependent_mass_conserves_energy_with_its_velocity_terms():
    """The spudcan on a spring swinging from 1.4 m down to ≈ 0.3 m above the seabed and back:
    with Lagrange's velocity terms (½ ż² dm/dz, `spudcan_gap_forces`) the energy ½ (m +
    m_a(z)) ż² + ½ k Δz² is conserved to the integrator's tolerance (< 1e-7 relative); without
    them it is not (> 1e-3)."""
    p = leg.LegParameters()
    sh = lh.spudcan_hydro(p, lh.LegHydroParameters(model="morison", spudcan_min_gap=0.0))
    drift = {}
    for with_terms in (True, False):
        rhs, energy, u = _spring_mass(sh, p.spudcan_mass, 2.0e7, 0.85, with_gap_forces=with_terms)
        y0 = [0.0, 0.0]  # at the initial gap 1.4 m, at rest; the spring pulls it to 0.3 m
        sol = solve_ivp(rhs, (0.0, 8.0), y0, rtol=1e-11, atol=1e-13, max_step=0.005)
        gaps = sh.gap_ref + sol.y[0] * u
        assert gaps.min() < 0.4
        e = np.array([energy(y) for y in sol.y.T])
        drift[with_terms] = np.max(np.abs(e - e[0])) / np.max(e)
    assert drift[True] < 1e-7
    assert drift[False] > 1e-3


# =========================================================================== gravity


@pytest.fixture(scope="module")
def heel_models():
    out = {}
    for kind in ("none", "pendulum", "axial_preload"):
        cfg = load_config(ROOT / "config.ini", {"leg.geometricStiffness": kind, "sea.waveHeight": "0"})
        out[kind] = (cfg, build_model(cfg, bem_cache_dir=str(ROOT / ".cache/bem")))
    return out


_STATICS = {}


def _static_heel(cfg, model, moment, axis):
    """Static equilibrium of the coupled plant (rotors braked) under a moment on the hull:
    Newton on the accelerations with a finite-difference Jacobian (one per model: the
    contacts stay in their linear range, the moment only shifts the constant term);
    returns the hull's heel [rad]."""
    key = id(model)
    if key not in _STATICS:
        sim = triton.Simulation(model.for_run(cfg), plant.RunOptions(integrator="fast", brake=True))
        b = sim.layout.blocks
        rng = lambda name: np.arange(b[name].start, b[name].stop)  # noqa: E731
        pos = np.r_[rng("hull_q"), rng("leg_x"), rng("pinion_angle")]
        acc = np.r_[rng("hull_v"), rng("leg_v"), rng("pinion_speed")]
        y0 = sim.y0[:sim.layout.n_mech].copy()
        tau, hist = np.zeros(sim.layout.n_p[0]), plant.initial_history(1)
        r0 = plant.mechanics_rhs(0.0, y0, tau, hist, sim.P)[acc]
        J = np.empty((acc.size, pos.size))
        for j, i in enumerate(pos):
            h = 1e-7 * max(1.0, abs(y0[i]))
            yp = y0.copy()
            yp[i] += h
            J[:, j] = (plant.mechanics_rhs(0.0, yp, tau, hist, sim.P)[acc] - r0) / h
        _STATICS[key] = (sim, pos, acc, y0, tau, hist, np.linalg.inv(J))
    sim, pos, acc, y0, tau, hist, J_inv = _STATICS[key]
    f_static = sim.P.hull.f_static.copy()
    f_static[axis] += moment
    P = sim.P._replace(hull=sim.P.hull._replace(f_static=f_static))
    y = y0.copy()
    for _ in range(4):
        y[pos] -= J_inv @ plant.mechanics_rhs(0.0, y, tau, hist, P)[acc]
    assert np.max(np.abs(plant.mechanics_rhs(0.0, y, tau, hist, P)[acc])) < 1e-8
    return y[sim.layout.blocks["hull_q"]][axis]


def _hand_heel(cfg, model, moment, axis):
    """θ = M / (ρ g V GM): KB = T/2, BM = I_wp/V, KG of hull (h/2) and the leg's own centre
    of gravity (from its nodal weights), V the displacement of hull + leg."""
    hc, s = cfg.hull, cfg.sea
    m_tot = hc.mass + model.m_leg
    V = m_tot / s.water_density
    T = V / (hc.length * hc.width)
    I_wp = hc.length * hc.width ** 3 / 12 if axis == 3 else hc.width * hc.length ** 3 / 12
    fz = model.f_leg_static.reshape(-1, 6)[:, 2]
    z_G = float(np.sum(fz * model.geometry.nodes[:, 2]) / np.sum(fz))
    KG = (hc.mass * hc.height / 2 + model.m_leg * (z_G - model.house.z_keel)) / m_tot
    return moment / (s.gravity * m_tot * (T / 2 + I_wp / V - KG))


@pytest.mark.parametrize("axis", [3, 4])
def test_static_heel_matches_the_metacentric_hand_calculation(heel_models, axis):
    """A static moment (1e6 N m roll, 1e7 N m pitch) on the hull of the coupled plant (leg in
    its pinions and guides, rotors braked): with ``geometricStiffness = pendulum`` or
    ``axial_preload`` the heel equals M/(ρ g V GM), G the true centre of gravity of hull +
    hanging leg, within 1 %.  The thesis' model (``none``) misses the hanging leg's pendulum
    (W (z_c − z_G) ≈ 1e8 N m/rad): its roll is the hull's K_h alone, 33 % more heel — the
    coupled dynamics do not produce it (dead loads at fixed lever arms, linear FE)."""
    moment = 1.0e6 if axis == 3 else 1.0e7
    for kind, (cfg, model) in heel_models.items():
        theta = _static_heel(cfg, model, moment, axis)
        hand = _hand_heel(cfg, model, moment, axis)
        if kind == "none":
            k_bem = model.hull.hydrostatic_stiffness[axis, axis]
            assert theta == pytest.approx(moment / k_bem, rel=0.01)
            if axis == 3:
                assert theta / hand > 1.3
        else:
            assert theta == pytest.approx(hand, rel=0.01), kind


def test_geometric_stiffness_of_the_hanging_leg_is_its_pendulum(heel_models):
    """K_G of the hanging state's axial forces: rigid translations store no energy; a rigid
    rotation about a horizontal axis stores W (z_P − z_G) (the tension below the pinions,
    virial theorem of the truss) within 2 % (the rest is carried by frame shear)."""
    _, model = heel_models["axial_preload"]
    R = jack_house_linear.rigid_body_modes(model.geometry.nodes)
    E = R.T @ (model.K_geometric @ R)
    fz = model.f_leg_static.reshape(-1, 6)[:, 2]
    W, z_G = -fz.sum(), float(np.sum(fz * model.geometry.nodes[:, 2]) / np.sum(fz))
    z_P = float(np.mean(model.house.pinion_z0))
    assert np.max(np.abs(E[:3, :3])) < 1e-6 * W
    for i in (3, 4):
        assert E[i, i] == pytest.approx(W * (z_P - z_G), rel=0.02)
    assert heel_models["none"][1].K_geometric is None


def test_clamped_free_column_buckles_at_euler_load():
    """A clamped-free chord tube column (10 m, 20 Euler-Bernoulli elements) under a unit
    compression: the lowest load factor of (K + λ K_G) φ = 0 is π² E I/(4 L²) within 1 %
    (measured 2e-6), in both bending planes; the eigen-analysis of K + K_G(P) with the
    column's mass has its first frequency going to zero at that load (ω₁² < 5 % of the
    unloaded value at 0.97 P_cr, a negative eigenvalue at 1.03 P_cr)."""
    E_, nu, L, n = 210e9, 0.3, 10.0, 20
    s = leg.section_properties(0.3, 0.225, nu)
    nodes = np.column_stack((np.zeros(n + 1), np.zeros(n + 1), np.linspace(0.0, L, n + 1)))
    el = np.column_stack((np.arange(n), np.arange(1, n + 1)))
    G_ = E_ / (2 * (1 + nu))
    K, M = leg.frame_matrices(nodes, el, E_, G_, 7900.0, s.A, s.A_s, s.I_y, s.I_z, s.J, shear=False)
    KG = leg.geometric_stiffness_matrix(nodes, el, np.full(n, -1.0), s.A, s.I_y + s.I_z)
    free = np.arange(6, 6 * (n + 1))
    lam = leg.buckling_load_factors(K, KG, free, n=2)
    p_euler = math.pi ** 2 * E_ * s.I_y / (4 * L * L)
    assert lam == pytest.approx([p_euler, p_euler], rel=0.01)
    Kf = lambda P: (K + P * KG)[free][:, free]  # noqa: E731
    Mf = M[free][:, free]
    w0 = leg.eigen_analysis(Kf(0.0), Mf, n_modes=1).omega[0]
    w97 = leg.eigen_analysis(Kf(0.97 * lam[0]), Mf, n_modes=1).omega[0]
    assert (w97 / w0) ** 2 < 0.05
    assert sla.eigh(Kf(1.03 * lam[0]).toarray(), Mf.toarray(), eigvals_only=True)[0] < 0.0


# =========================================================================== coupled model


@pytest.fixture(scope="module")
def hydro_model():
    cfg = load_config(ROOT / "config.ini", {"leg.hydrodynamics": "morison"})
    return cfg, build_model(cfg, bem_cache_dir=str(ROOT / ".cache/bem"))


def test_defaults_leave_the_thesis_model_untouched(hydro_model):
    """With every new option off (the default config) the model carries no added mass, no
    K_G, no hull correction, and the plant no hydrodynamics; the Rayleigh damping keeps a0 on
    the rigid-body coordinates."""
    cfg = load_config(ROOT / "config.ini")
    m = build_model(cfg, bem_cache_dir=str(ROOT / ".cache/bem"))
    assert m.M_added is None and m.K_geometric is None and m.morison is None
    assert not np.any(m.hull.leg_restoring)
    K_s, M_s = leg.leg_matrices(m.leg_params, m.geometry)
    assert (abs(m.M_leg - M_s)).max() == 0.0 and (abs(m.K_leg - K_s)).max() == 0.0
    sim = triton.Simulation(m.for_run(cfg), plant.RunOptions(integrator="fast"))
    la = sim.P.legs[0]
    assert la.hydro_on is False
    assert np.allclose(la.damp[la.omega2 == 0.0], m.a0)
    # with hydrodynamics on, the mass matrix holds the added mass but the weight is the steel's
    _, mh = hydro_model
    assert np.array_equal(mh.f_leg_static, m.f_leg_static) and mh.m_leg == m.m_leg
    ez = np.zeros(m.geometry.n_dof)
    ez[2::6] = 1.0
    heave_added = ez @ (mh.M_added @ ez)
    assert heave_added > 4.0 * mh.leg_params.spudcan_mass


def test_hydro_added_mass_in_the_leg_mass_matrix(hydro_model):
    """Rigid heave and surge of the leg: the added mass in M_leg is the spudcan's at its
    initial gap (heave 2.95e6 kg = 5.6 ρ r³, surge 1.29e5 kg) plus the wetted members' ρ (C_M
    − 1) (π D²/4) l_w (1 − e_z²) (e_x for surge: by hand from the geometry below the keel)."""
    _, m = hydro_model
    g = m.geometry
    z_top = min(m.hydro.depth, m.house.z_keel)
    el = g.elements
    zz = g.nodes[el, 2]
    d = g.nodes[el[:, 1]] - g.nodes[el[:, 0]]
    ln = np.linalg.norm(d, axis=1)
    e = d / ln[:, None]
    lo, hi = zz.min(axis=1), zz.max(axis=1)
    wet = np.where(hi - lo < 1e-9, np.where(lo < z_top, 1.0, 0.0),
                   np.clip((z_top - lo) / np.maximum(hi - lo, 1e-12), 0.0, 1.0)) * ln
    member = g.element_type != leg.LINK
    chord = g.element_type == leg.CHORD
    D = np.where(chord, 2 * m.leg_params.chord_outer_radius, 2 * m.leg_params.brace_outer_radius)
    per_m = RHO * (2.0 - 1.0) * math.pi * D ** 2 / 4
    for dof, comp in ((2, 2), (0, 0)):
        u = np.zeros(g.n_dof)
        u[dof::6] = 1.0
        members = np.sum((per_m * wet * (1 - e[:, comp] ** 2))[member])
        spud = m.spudcan_hydro.mass_ref[dof]
        assert u @ (m.M_added @ u) == pytest.approx(members + spud, rel=1e-9)
    assert m.spudcan_hydro.mass_ref[2] == pytest.approx(2.947e6, rel=1e-3)


def test_rigid_body_damping_off_leaves_the_deformation_damped():
    """``rigidBodyRayleighDamping = false``: the six rigid-body coordinates (share 1) get no
    damping, every other coordinate (share 0) a0 + a1 ω² as before."""
    cfg = load_config(ROOT / "config.ini", {"leg.rigidBodyRayleighDamping": "false"})
    m = build_model(cfg, bem_cache_dir=str(ROOT / ".cache/bem"))
    sim = triton.Simulation(m.for_run(cfg), plant.RunOptions(integrator="fast"))
    la, basis = sim.P.legs[0], sim.basis
    share = plant.rigid_body_share(m, basis)
    rigid = basis.omega2 == 0.0
    assert rigid.sum() == 6
    assert np.allclose(share[rigid], 1.0, atol=1e-9) and np.allclose(share[~rigid], 0.0, atol=1e-9)
    assert np.all(la.damp[rigid] == 0.0)
    ref = plant.modal_damping(m.a0, m.a1, basis.omega2, cfg.simulation.max_modal_damping_ratio)
    assert np.allclose(la.damp[~rigid], ref[~rigid])


def _hydro_energy_run(drag: bool, duration: float = 0.5):
    """Undamped, unforced (no waves, no current), rotors braked, hydrodynamics on, the leg
    released from its equilibrium with a rigid velocity (0.05 m/s down, 0.2 m/s along x):
    (initial kinetic energy, energy at every output sample)."""
    z = "0"
    over = {"leg.hydrodynamics": "morison", "sea.waveHeight": "0", "control.samplingFrequency": "50",
            "simulation.rtol": "1e-11", "simulation.atol": "1e-12", "simulation.minStep": "1e-14",
            "simulation.structuralDampingRatio": z, "jacking.meshDampingRatio": z, "jacking.gearboxDampingRatio": z,
            "guides.dampingRatio": z, "output.rate": "10"}
    if not drag:
        over.update({"leg.chordDragCoefficient": z, "leg.braceDragCoefficient": z,
                     "leg.spudcanHeaveDragCoefficient": z, "leg.spudcanLateralDragCoefficient": z})
    cfg = load_config(ROOT / "config.ini", over)
    m = build_model(cfg, bem_cache_dir=str(ROOT / ".cache/bem"))
    sim = triton.Simulation(m.for_run(cfg), plant.RunOptions(integrator="fast", brake=True, radiation_damping=False))
    v = np.zeros(m.geometry.n_dof)
    v[2::6], v[0::6] = -0.05, 0.2
    kick = sim.basis.T.T @ (m.M_leg @ v)
    reset = sim.reset

    def kicked_reset():  # every run starts from reset(): add the velocity there
        reset()
        sim.y0[sim.layout.blocks["leg_v"]] += kick

    sim.reset = kicked_reset
    energies = []
    sim.run(duration, lambda t, o: energies.append(plant.mechanical_energy(o["_state"], m, sim.basis, sim.P)))
    return 0.5 * v @ (m.M_leg @ v), np.array(energies)


def test_coupled_leg_with_hydrodynamics_conserves_energy_without_drag_and_loses_it_with():
    """The coupled plant with Morison members and the gap-dependent spudcan: without drag
    (C_D = 0) and without waves the mechanical energy (incl. the spudcan's ½ Δm v²) is
    conserved to 1e-6 of the initial kinetic energy; with drag it only falls."""
    scale, e = _hydro_energy_run(drag=False)
    assert np.max(np.abs(e - e[0])) < 1e-6 * scale, (scale, e - e[0])
    scale, ed = _hydro_energy_run(drag=True)
    assert np.all(np.diff(ed) < 1e-6 * scale) and ed[-1] < ed[0] - 1e-3 * scale, (scale, ed - ed[0])


def test_results_hydrodynamic_loads_in_a_uniform_current_match_the_drag_formula(tmp_path):
    """results.nc's hydrodynamic loads of the leg (``[leg] hydrodynamics = morison``): a leg
    at rest in still water with a uniform 1 m/s current along x feels, on its members,
    Σ ½ ρ C_D D l_w |u_n| u_n with u_n = U − (U·e) e the velocity normal to each member and
    l_w its wetted length (DNV-RP-C205 6.7.2), and on its spudcan ½ ρ C_D,lat (2 r h) U²
    (Hoerner's cylinder across the flow); the spudcan's heave added mass is the one in the
    leg's mass matrix at its initial gap.  Tolerance 1e-3: the reference is the undeformed
    geometry, the run's the static equilibrium (deflections of millimetres on 75 m)."""
    from salacia import runner
    from salacia.io.results import LEG_HYDRO_SERIES, open_results

    u_c, rho = 1.0, 1025.0
    cfg = load_config(ROOT / "config.ini", {"leg.hydrodynamics": "morison", "leg.currentSpeed": u_c,
                                            "sea.waveHeight": 0.0, "simulation.duration": 0.01,
                                            "output.rate": 100.0})
    model = build_model(cfg, bem_cache_dir=str(ROOT / ".cache/bem"))
    res = runner.run_simulation(cfg, run_id="current", output_dir=tmp_path, progress=False, model=model)
    assert res.complete, res.stop_reason
    me, g = model.morison, model.geometry
    nodes = g.nodes[me.nodes]
    za, zb = nodes[me.end_a, 2], nodes[me.end_b, 2]
    ta, tb = lh._wetted_interval(za, zb, me.z_top)
    u = np.array([u_c, 0.0, 0.0])
    u_n = u - (me.axis @ u)[:, None] * me.axis
    speed = np.linalg.norm(u_n, axis=1)
    members = (0.5 * rho * me.cd * me.diameter * me.length * (tb - ta) * speed)[:, None] * u_n
    lp = model.leg_params
    spud = 0.5 * rho * cfg.leg.spudcan_lateral_drag_coefficient * 2.0 * lp.spudcan_radius * lp.spudcan_height * u_c ** 2
    with open_results(tmp_path / "current" / "results.nc") as ds:
        for name, s in LEG_HYDRO_SERIES.items():
            assert ds[name].attrs["units"] == s.units
        f_members = ds["leg_morison_force"].values[0]
        f_spud = ds["spudcan_fluid_force"].values[0]
        m_spud = ds["spudcan_added_mass"].values[0]
        assert np.all(ds["spudcan_added_mass_force"].values[0] == 0.0)  # at rest: no velocity terms
    np.testing.assert_allclose(f_members, members.sum(axis=0), rtol=1e-3, atol=1e-3 * abs(members[:, 0].sum()))
    np.testing.assert_allclose(f_spud, [spud, 0.0, 0.0], rtol=1e-3, atol=1e-3 * spud)
    assert m_spud[2] == pytest.approx(model.spudcan_hydro.mass_ref[2], rel=1e-3)  # the gap moved by the sag
