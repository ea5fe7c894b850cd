"""Validation of the leg-and-hull interface (salacia.jackhouse.contacts, docs/theory/jack-house.md).

References: static equilibrium of the hanging leg (weight, symmetry, Newton's third law
with lever arms), the closed-form gap law, the rigid-leg moment share of docs/theory/jack-house.md as
the limit of a stiff FE leg, the virtual-work identity of a conservative interface, and
closed-form drivetrain stiffnesses.  The default leg of config.ini is built once.
"""

from dataclasses import replace

import numpy as np
import pytest

from salacia.jackhouse import contacts as jk
from salacia.jackhouse import linear as jack_house_linear
from salacia.leg import truss as leg
from salacia.post import metrics
from salacia.config import load_config

RNG_SEED = 20240604


# --------------------------------------------------------------------------- fixtures


def _z_hull(cfg, m_leg):
    """Hull centroid height from Archimedes (eq. 5.2): d + h/2 − (m_hull + m_leg)/(ρ l b)."""
    hc, sea = cfg.hull, cfg.sea
    return sea.water_depth + hc.height / 2 - (hc.mass + m_leg) / (sea.water_density * hc.length * hc.width)


class Setup:
    """Default leg, jack house and hanging state (config.ini)."""

    def __init__(self, cfg, leg_params=None, jp=None, gp=None):
        self.cfg = cfg
        self.lp = leg_params or leg.LegParameters.from_config(cfg)
        self.geo = leg.build_leg_geometry(self.lp)
        self.K, self.M = leg.leg_matrices(self.lp, self.geo)
        self.m_leg = leg.leg_mass(self.lp)
        self.f_g = leg.gravity_load(self.M, cfg.sea.gravity)
        self.jp = jp or jk.JackingParameters.from_config(cfg)
        self.gp = gp or jk.GuideParameters.from_config(cfg, self.jp, self.m_leg)
        self.z_hull = _z_hull(cfg, self.m_leg)
        self.house = jk.build_jack_house(self.jp, self.gp, self.z_hull, cfg.hull.height,
                                         chord_xy=self.geo.nodes[self.geo.chord_nodes[:, 0], :2])
        self.cn = self.geo.chord_nodes
        self.czn = self.geo.nodes[self.cn, 2]
        self.n = self.geo.n_nodes

    def args(self, jp=None, gp=None):
        return jk.interface_arrays(jp or self.jp, gp or self.gp, self.house, self.cn, self.czn)

    def hanging(self, jp=None, **kw):
        return jack_house_linear.static_hanging_state(self.K, self.f_g, self.geo.nodes, jp or self.jp, self.house,
                                       self.cn, self.czn, reference_node=self.geo.spudcan_node, **kw)

    def forces(self, leg_q, theta_p, leg_v=None, hull_q=None, hull_v=None, omega_p=None, args=None):
        z6 = np.zeros(6)
        return jk.interface_forces(leg_q, np.zeros_like(leg_q) if leg_v is None else leg_v,
                                   z6 if hull_q is None else hull_q, z6 if hull_v is None else hull_v,
                                   theta_p, np.zeros_like(theta_p) if omega_p is None else omega_p,
                                   args or self.args())


@pytest.fixture(scope="module")
def cfg():
    # the design's 10 mm guide clearance: the hanging leg then hangs clear of the guides
    # (the default 0 clearance puts the guide springs into the hanging equilibrium, which
    # geometrybuilder does and tests/test_triton.py checks)
    return load_config("config.ini", {"guides.clearance": "0.01"})


@pytest.fixture(scope="module")
def s(cfg):
    return Setup(cfg)


@pytest.fixture(scope="module")
def hs(s):
    return s.hanging()


# --------------------------------------------------------------------------- static hanging leg


def test_hanging_leg_pinions_carry_weight_equally(s, hs):
    W = s.m_leg * s.cfg.sea.gravity
    # gravity_load is -g M e_z: its total is the mass times g to roundoff
    assert hs.weight == pytest.approx(W, rel=1e-12)
    f_leg, f_hull, F, F_guide, state = s.forces(hs.leg_q, hs.theta_pinion)
    assert F.shape == (18,)
    # the tolerance; the kernel re-evaluates the contact law at the solved state
    assert abs(F.sum() / W - 1.0) < 1e-6
    # three-fold symmetric leg, jack house and equal torques: all 18 equal
    assert np.ptp(F) / np.mean(F) < 1e-6
    assert np.all(state == 1)                       # tension flank, no pinion in backlash
    assert np.all(F_guide == 0.0)                   # hanging straight, guides in clearance
    # FE equilibrium K q = f_g + f_interface at the state (residual of the linear solve)
    r = s.K @ hs.leg_q.ravel() - s.f_g - f_leg.ravel()
    assert np.max(np.abs(r)) < 1e-9 * W
    # the interface forces on the leg are only the pinion forces, on the chords
    assert f_leg[:, 2].sum() == pytest.approx(F.sum(), rel=1e-14)
    assert np.all(f_leg[:, [0, 1, 3, 4, 5]] == 0.0)


def test_hanging_leg_hull_force_and_moment_balance(s, hs):
    f_leg, f_hull, F, F_guide, _ = s.forces(hs.leg_q, hs.theta_pinion)
    W = hs.weight
    # hull carries the leg's weight at the leg's centre of gravity (static, guides idle)
    ez = np.zeros(6 * s.n)
    ez[2::6] = 1.0
    m_z = (s.M @ ez)[2::6]                          # nodal vertical masses incl. spudcan
    x_cg = np.array([m_z @ s.geo.nodes[:, 0], m_z @ s.geo.nodes[:, 1]]) / m_z.sum()
    expected = np.array([0.0, 0.0, -W, -x_cg[1] * W, x_cg[0] * W, 0.0])
    r_c = s.geo.chord_radius
    # 1e-6 of the weight (moments: of the weight times the chord radius)
    assert np.allclose(f_hull[:3], expected[:3], atol=1e-6 * W)
    assert np.allclose(f_hull[3:], expected[3:], atol=1e-6 * W * r_c)
    # Newton's third law with lever arms: f_hull = −(resultant of f_leg about the centroid)
    arm = s.geo.nodes - np.array([0.0, 0.0, s.z_hull])
    resultant = np.concatenate((f_leg[:, :3].sum(0), np.cross(arm, f_leg[:, :3]).sum(0)))
    assert np.allclose(f_hull, -resultant, rtol=0, atol=1e-9 * W * r_c)


def test_hanging_state_independent_of_hull_heave(s, hs):
    # a rigid hull heave only re-gauges the pinion angles (spudcan held at its clearance)
    heave = np.array([0.0, 0.0, 0.37, 0.0, 0.0, 0.0])
    h2 = s.hanging(hull_q=heave)
    _, f_hull, F, _, _ = s.forces(h2.leg_q, h2.theta_pinion, hull_q=heave)
    assert np.allclose(F, hs.F_pinion, rtol=1e-6)   # same law, same tolerance as above
    assert np.allclose(f_hull, s.forces(hs.leg_q, hs.theta_pinion)[1], rtol=0, atol=1e-6 * hs.weight)
    # the contacts move 0.37 m along the chords: the elastic field changes by the chord
    # strain (~1e-4) over that length, ~4e-5 m ≈ 1e-4 rad of pinion angle
    dth = h2.theta_pinion - hs.theta_pinion - 0.37 / s.jp.r_pinion
    assert np.max(np.abs(dth)) < 2e-4
    assert np.max(np.abs(h2.leg_q[:, :3] - hs.leg_q[:, :3])) < 1e-4


def test_hanging_drivetrain_balance_and_torque_sign(s, hs):
    jp = s.jp
    tau_g = jk.drivetrain_torques(hs.theta_pinion, 0.0, hs.theta_rotor, 0.0, jp.k_gear, jp.c_gear, jp.n_gear)
    # J_p θ̈_p = τ_g + r_p F_rack (F_rack on the rack, +z up): the rack load drives +θ (lowering)
    assert np.allclose(tau_g, -jp.r_pinion * hs.F_pinion, rtol=1e-9)
    a_p, a_r = jk.drivetrain_accelerations(tau_g, hs.F_pinion, hs.tau_machine, jp.r_pinion,
                                           jp.J_pinion, jp.J_rotor, jp.n_gear)
    # rest: accelerations vanish to roundoff of τ_g ~ 1.4e5 N m over J_p = 100 kg m²
    assert np.max(np.abs(a_p)) < 1e-6 and np.max(np.abs(a_r)) < 1e-6
    # machines hold the hanging leg with a braking torque: W r_p / (18 n_g) ≈ 42.6 N m
    assert np.allclose(hs.tau_machine, -hs.weight * jp.r_pinion / (18 * jp.n_gear), rtol=1e-12)


def test_drivetrain_linearisation_is_restoring(s, hs):
    """Closed-form pinion/rotor stiffnesses (signs of docs/theory/jack-house.md as implemented)."""
    jp, eps = s.jp, 1e-7
    th_r = hs.theta_rotor

    def alphas(theta_p, theta_r, heave=0.0):
        hull_q = np.array([0, 0, heave, 0, 0, 0.0])
        _, f_hull, F, _, _ = s.forces(hs.leg_q, theta_p, hull_q=hull_q)
        tau_g = jk.drivetrain_torques(theta_p, 0.0, theta_r, 0.0, jp.k_gear, 0.0, jp.n_gear)
        a_p, a_r = jk.drivetrain_accelerations(tau_g, F, hs.tau_machine, jp.r_pinion, jp.J_pinion,
                                               jp.J_rotor, jp.n_gear)
        return a_p, a_r, f_hull

    th = hs.theta_pinion.copy()
    th[0] += eps
    a_p1, _, _ = alphas(th, th_r)
    th[0] -= 2 * eps
    a_p0, _, _ = alphas(th, th_r)
    # pinion on mesh (k_m r_p², rack held) and gearbox (k_g, rotor held) in parallel;
    # 1e-4: turning the pinion also moves its contact along the strained chord, which
    # adds k_m r_p² ∂w/∂s with ∂w/∂s ~ 1e-5 (measured 6.6e-6 relative)
    expected = -(jp.k_gear + jp.k_mesh * jp.r_pinion**2) / jp.J_pinion
    assert (a_p1[0] - a_p0[0]) / (2 * eps) == pytest.approx(expected, rel=1e-4)
    thr = th_r.copy()
    thr[0] += 1e-3
    _, a_r1, _ = alphas(hs.theta_pinion, thr)
    thr[0] -= 2e-3
    _, a_r0, _ = alphas(hs.theta_pinion, thr)
    assert (a_r1[0] - a_r0[0]) / 2e-3 == pytest.approx(-jp.k_gear / (jp.n_gear**2 * jp.J_rotor), rel=1e-6)
    # hull heave up stretches all 18 meshes: restoring force −18 k_m on the hull
    _, _, fh1 = alphas(hs.theta_pinion, th_r, heave=1e-6)
    _, _, fh0 = alphas(hs.theta_pinion, th_r, heave=-1e-6)
    assert (fh1[2] - fh0[2]) / 2e-6 == pytest.approx(-18 * jp.k_mesh, rel=1e-6)


# --------------------------------------------------------------------------- moving contacts


def test_contact_crossing_chord_node_is_continuous(s, hs):
    """Sweep all contacts across chord nodes: displacement and forces continuous."""
    rng = np.random.default_rng(RNG_SEED)
    jp, gp = s.jp, s.gp
    pert = np.zeros_like(hs.leg_q)
    pert[:, 2] = 1e-4 * rng.standard_normal(s.n)                 # rack waviness [m]
    pert[:, 0:2] = gp.clearance + 2e-3 + 1e-4 * rng.standard_normal((s.n, 2))   # guides in contact
    base = hs.leg_q + pert
    ds = np.arange(1.0, 5.0, 1e-3)                               # every contact crosses a node
    F_all, Fg_all, fl_all, fh_all = [], [], [], []
    for d in ds:
        q = base.copy()
        q[:, 2] -= d                                             # rigid lowering by d
        f_leg, f_hull, F, Fg, _ = s.forces(q, hs.theta_pinion + d / jp.r_pinion)
        F_all.append(F), Fg_all.append(Fg.ravel()), fl_all.append(f_leg), fh_all.append(f_hull)
    F_all, Fg_all, fl_all, fh_all = map(np.array, (F_all, Fg_all, fl_all, fh_all))
    h = ds[1] - ds[0]
    # Lipschitz bounds of a C0 linear interpolation: k × (largest nodal slope of the waviness)
    # (waviness plus the hanging leg's own strain)
    slope_w = np.max(np.abs(np.diff(base[s.cn, 2], axis=1))) / s.lp.h_bay
    slope_u = np.max(np.abs(np.diff(base[s.cn, 0:2], axis=1))) / s.lp.h_bay
    assert np.max(np.abs(np.diff(F_all, axis=0))) <= 1.01 * jp.k_mesh * slope_w * h
    assert np.max(np.abs(np.diff(Fg_all, axis=0))) <= 1.01 * gp.k_guide * slope_u * h
    # nodal force Σ w_p F_p of the ≤ 6 pinions of a chord: d(w F)/ds ≤ |F|/l + |dF/ds|
    bound = 6 * (np.max(np.abs(F_all)) / s.lp.h_bay + jp.k_mesh * slope_w) * h
    assert np.max(np.abs(np.diff(fl_all[:, :, 2], axis=0))) <= 1.01 * bound
    assert np.max(np.abs(np.diff(fh_all[:, 2]))) <= 1.01 * 18 * jp.k_mesh * slope_w * h
    # sanity of the sweep: every pinion contact crossed a chord node
    s_lo = s.house.pinion_z0 + ds[0] + jp.r_pinion * hs.theta_pinion
    s_hi = s.house.pinion_z0 + ds[-1] + jp.r_pinion * hs.theta_pinion
    assert np.all(np.floor((s_lo - s.czn[0, 0]) / s.lp.h_bay) < np.floor((s_hi - s.czn[0, 0]) / s.lp.h_bay))

    # exactly at a node: left and right limits agree with the nodal value
    p = 0                                                        # chord A, level 0, side 0
    z_node = s.czn[0, np.searchsorted(s.czn[0], s.house.pinion_z0[p] + 2.0)]
    for quantity in ("w", "F"):
        vals = []
        for e in (-1e-9, 0.0, 1e-9):
            d = z_node - s.house.pinion_z0[p] - jp.r_pinion * hs.theta_pinion[p] + e
            th = hs.theta_pinion + d / jp.r_pinion
            lo, hi, w, _ = jk.locate(s.czn, s.house.pinion_chord[:1], np.array([s.house.pinion_z0[p] + jp.r_pinion * th[p]]))
            q = base.copy()
            q[:, 2] -= d
            if quantity == "w":
                vals.append((1 - w[0]) * q[s.cn[0, lo[0]], 2] + w[0] * q[s.cn[0, hi[0]], 2] + d)
            else:
                vals.append(s.forces(q, th)[2][p])
        # w: interpolation error 2e-9 m × slope; F: that × k_m plus roundoff of δ (~1e-6 N)
        tol = 1e-12 if quantity == "w" else 1e-3
        assert abs(vals[0] - vals[1]) < tol and abs(vals[2] - vals[1]) < tol
        if quantity == "w":   # at the node the rack displacement is the nodal one
            i_node = s.cn[0, np.searchsorted(s.czn[0], z_node)]
            assert vals[1] == pytest.approx(base[i_node, 2], abs=1e-12)


def test_contact_force_maps_to_bracketing_nodes(s, hs):
    # a contact at 30 % of an element gives 70 % / 30 % of its force to the nodes (eq. 2.16)
    jp = s.jp
    z0 = s.czn[0, 9]
    th = hs.theta_pinion.copy()
    th[0] = (z0 + 0.3 * s.lp.h_bay - s.house.pinion_z0[0]) / jp.r_pinion
    q = np.zeros_like(hs.leg_q)
    q[:, 2] = -jp.r_pinion * th[0] - 0.01                       # all pinion 0 flank loaded by 1 cm
    f_leg, _, F, _, _ = s.forces(q, th)
    n_lo, n_hi = s.cn[0, 9], s.cn[0, 10]
    own = np.zeros(s.n)                                          # pinion 0's share only
    assert F[0] == pytest.approx(jp.k_mesh * (0.01 - jp.backlash / 2), rel=1e-12)
    single = s.args()._replace(pinion_chord=s.house.pinion_chord[:1], pinion_r=s.house.pinion_r[:1],
                               pinion_z0=s.house.pinion_z0[:1], eps_mesh=0.0, n_teeth=7.0, c_mesh=0.0,
                               c_guide=0.0)
    f_single = jk.interface_forces(q, 0 * q, np.zeros(6), np.zeros(6), th[:1], np.zeros(1), single)[0]
    own[n_lo], own[n_hi] = 0.7 * F[0], 0.3 * F[0]
    assert np.allclose(f_single[:, 2], own, rtol=0, atol=1e-9 * F[0])


# --------------------------------------------------------------------------- contact laws


def _heave_probe(s, delta, delta_dot, theta=0.0, jp=None, gp=None):
    """Mesh δ and δ̇ set through the hull heave (leg and pinions at rest at θ)."""
    jp = jp or s.jp
    theta_p = np.full(18, theta)
    q = np.zeros((s.n, 6))
    q[:, 2] = -jp.r_pinion * theta                               # leg lowered rigidly with θ
    out = []
    for d, dd in zip(np.atleast_1d(delta), np.atleast_1d(delta_dot)):
        hull_q = np.array([0, 0, d, 0, 0, 0.0])
        hull_v = np.array([0, 0, dd, 0, 0, 0.0])
        _, _, F, _, st = s.forces(q, theta_p, hull_q=hull_q, hull_v=hull_v, args=s.args(jp, gp))
        out.append((F[0], st[0]))
    F, st = np.array(out).T
    return F, st.astype(int)


def test_backlash_gap_law(s):
    jp, rng = s.jp, np.random.default_rng(RNG_SEED)
    b2, k, c = jp.backlash / 2, jp.k_mesh, jp.c_mesh
    # inside the gap: exactly zero whatever the rate
    d_in = rng.uniform(-b2, b2, 200)
    F, st = _heave_probe(s, d_in, rng.normal(0, 1.0, 200))
    assert np.all(F == 0.0) and np.all(st == 0)
    # damping never makes the teeth pull: sign of F follows the branch for any rate
    d_out = np.concatenate((rng.uniform(b2, 3 * b2, 200), -rng.uniform(b2, 3 * b2, 200)))
    rates = rng.normal(0, 10.0, 400)                             # |c δ̇| often ≫ k(δ − b/2)
    F, st = _heave_probe(s, d_out, rates)
    assert np.all(F[:200] >= 0.0) and np.all(F[200:] <= 0.0)
    assert np.all(st[:200] == 1) and np.all(st[200:] == -1)
    # formula at sample points (both branches, damping included where it does not clip)
    d = np.array([1.2e-3, 2.5e-3, 1e-2, -1.1e-3, -4e-3, 1.5e-3, -1.5e-3])
    dd = np.array([0.0, 1e-3, -2e-3, 0.0, 3e-3, -20.0, 20.0])
    expected = np.where(d > 0, np.maximum(k * (d - b2) + c * dd, 0.0),
                        np.minimum(k * (d + b2) + c * dd, 0.0))
    F, _ = _heave_probe(s, d, dd)
    assert np.allclose(F, expected, rtol=1e-12, atol=1e-6)      # roundoff of k δ ~ 1e7 N
    assert expected[5] == 0.0 and expected[6] == 0.0            # the two clipped samples
    # same law in the stand-alone gap element
    Fz, stz = jk.deadzone_force(d, dd, k, c, b2)
    assert np.allclose(Fz, expected, rtol=1e-12, atol=1e-6)


def test_guide_clearance_law(s):
    gp = s.gp
    u = np.array([0.0, 0.009, 0.011, 0.02, -0.015])
    q = np.zeros((s.n, 6))
    out = []
    for ui in u:
        q[:, 0] = ui
        out.append(s.forces(q, np.zeros(18))[3][0, 0, 0])       # lower guide, chord A, x
    expected = -gp.k_guide * np.sign(u) * np.maximum(np.abs(u) - gp.clearance, 0.0)
    assert np.allclose(out, expected, rtol=1e-12, atol=1e-6)    # restoring, zero in clearance


def test_angle_dependent_mesh_stiffness(s, cfg):
    jp = replace(s.jp, eps_mesh=0.3)
    theta = np.array([0.0, 0.1, 0.45, 1.0, 2.0])
    F = np.array([_heave_probe(s, 5e-3, 0.0, theta=t, jp=jp)[0][0] for t in theta])
    # k_m(θ) = k̄ (1 + ε cos(z θ_p)), z = 7 teeth (docs/theory/jack-house.md)
    expected = jp.k_mesh * (1 + 0.3 * np.cos(jp.n_teeth * theta)) * (5e-3 - jp.backlash / 2)
    assert np.allclose(F, expected, rtol=1e-9)                   # δ rebuilt from ~1 m terms
    # the hanging state still shares the weight equally with the varying stiffness
    h = s.hanging(jp=jp)
    _, _, Fh, _, _ = s.forces(h.leg_q, h.theta_pinion, args=s.args(jp))
    assert abs(Fh.sum() / h.weight - 1) < 1e-6 and np.ptp(Fh) / Fh.mean() < 1e-6


def test_contact_loss_and_regain_counters(s):
    # δ(t) = A sin ωt with A > b/2 crosses the gap twice per period each way:
    # per period +1→0 (loss), 0→−1 (regain), −1→0 (loss), 0→+1 (regain)
    n_periods, n_per = 5, 200
    t = np.arange(n_periods * n_per + 1) / n_per + 0.25 / n_per   # avoid sampling δ = 0
    _, st = _heave_probe(s, 4e-3 * np.sin(2 * np.pi * t), 4e-3 * 2 * np.pi * np.cos(2 * np.pi * t))
    losses, regains = jk.count_contact_transitions(st[:-1], st[1:])
    assert losses.sum() == 2 * n_periods and regains.sum() == 2 * n_periods
    # a direct flip +1 → −1 between samples counts as one loss and one regain
    l, r = jk.count_contact_transitions(np.array([1, 0, -1, 1]), np.array([-1, 0, -1, 0]))
    assert list(l) == [1, 0, 0, 1] and list(r) == [1, 0, 0, 0]


def test_interface_is_conservative_virtual_work(s, hs):
    """Undamped: power of f_leg, f_hull and the pinion torques r_p F equals −dV/dt.

    Checks the lever arms on the hull for arbitrary hull rotations and the scatter to
    the leg nodes against the contact kinematics.
    """
    rng = np.random.default_rng(RNG_SEED)
    jp, gp = replace(s.jp, zeta_mesh=0.0), replace(s.gp, zeta=0.0)
    args = s.args(jp, gp)
    q = hs.leg_q.copy()
    q[:, 0:2] += gp.clearance + 3e-3 + 1e-3 * rng.standard_normal((s.n, 2))   # guides in contact
    hull_q = 1e-4 * rng.standard_normal(6)
    theta = hs.theta_pinion + 1e-4 * rng.standard_normal(18)
    v_leg, v_hull, w_p = rng.standard_normal((s.n, 6)), rng.standard_normal(6), rng.standard_normal(18)
    v_hull[3:] *= 0.05                                           # rad/s vs m/s

    def energy(tau):
        f_leg, f_hull, F, Fg, _ = s.forces(q + tau * v_leg, theta + tau * w_p,
                                           hull_q=hull_q + tau * v_hull, args=args)
        return np.sum(F**2) / (2 * jp.k_mesh) + np.sum(Fg**2) / (2 * gp.k_guide)

    f_leg, f_hull, F, Fg, _ = s.forces(q, theta, hull_q=hull_q, args=args)
    assert np.count_nonzero(Fg) == 12                            # every guide contact active
    power = np.sum(f_leg * v_leg) + f_hull @ v_hull + jp.r_pinion * F @ w_p
    dt = 1e-7
    dV = (energy(dt) - energy(-dt)) / (2 * dt)                  # exact for quadratic V
    # 1e-5: the contacts slide along the strained chords (∂w/∂s ~ 1e-5, the convective
    # term the kernel drops by design); measured 3.0e-6
    assert power == pytest.approx(-dV, rel=1e-5)


def test_interface_stiffness_matrix_is_kernel_tangent(s, hs):
    # K_interface (rotors held) with a rigid gearbox equals −∂f_leg/∂q of the kernel
    jp, gp = replace(s.jp, k_gear=1e30), replace(s.gp, clearance=0.0)
    K_int = jack_house_linear.interface_stiffness_matrix(jp, gp, s.house, s.cn, s.czn, s.n, hs.theta_pinion).toarray()
    args = s.args(jp, gp)
    q0 = hs.leg_q.copy()
    q0[:, 0:2] += 1e-3                                           # guides on one side
    J = np.zeros((6 * s.n, 6 * s.n))
    for i in np.flatnonzero(np.any(K_int != 0, axis=0)):        # FD on the contact DOFs only
        dq = np.zeros(6 * s.n)
        dq[i] = 1e-7
        f1 = s.forces(q0 + dq.reshape(-1, 6), hs.theta_pinion, args=args)[0].ravel()
        f0 = s.forces(q0 - dq.reshape(-1, 6), hs.theta_pinion, args=args)[0].ravel()
        J[:, i] = -(f1 - f0) / 2e-7
    assert np.allclose(J, K_int, rtol=0, atol=1e-6 * np.max(K_int))
    # with the real gearbox: mesh and gearbox in series per pinion (docs/theory/jack-house.md)
    assert s.jp.k_pinion == pytest.approx(1 / (1 / s.jp.k_mesh + s.jp.r_pinion**2 / s.jp.k_gear), rel=1e-15)


# --------------------------------------------------------------------------- compiled kernels


def test_kernels_compile_with_numba_and_match_python(s, hs):
    numba = pytest.importorskip("numba")
    rng = np.random.default_rng(RNG_SEED)
    q = hs.leg_q + 1e-3 * rng.standard_normal(hs.leg_q.shape)
    q[:, 0] += 0.012
    v = rng.standard_normal(hs.leg_q.shape)
    hq, hv = 1e-3 * rng.standard_normal(6), rng.standard_normal(6)
    th = hs.theta_pinion + 1e-3 * rng.standard_normal(18)
    om = rng.standard_normal(18)
    args = s.args(replace(s.jp, eps_mesh=0.1))
    py = jk.interface_forces(q, v, hq, hv, th, om, args)
    jit = numba.njit(cache=False)(jk.interface_forces)(q, v, hq, hv, th, om, args)
    for a, b in zip(py, jit):
        assert a.shape == b.shape
        # same operations; summation order of bincount/sum may differ: 1e-12 relative
        assert np.allclose(a, b, rtol=1e-12, atol=1e-12 * np.max(np.abs(a)))
    assert np.any(py[3] != 0) and np.any(py[4] == 1)             # guides and contact active
    lo, hi, w, out = numba.njit(jk.locate)(s.czn, s.house.pinion_chord, s.house.pinion_z0 + 0.3)
    lo2, hi2, w2, out2 = jk.locate(s.czn, s.house.pinion_chord, s.house.pinion_z0 + 0.3)
    assert np.array_equal(lo, lo2) and np.array_equal(hi, hi2) and np.allclose(w, w2, rtol=1e-15)
    d, dd = rng.normal(0, 2e-3, 50), rng.normal(0, 1, 50)
    for a, b in zip(numba.njit(jk.deadzone_force)(d, dd, 2e9, 1e6, 1e-3), jk.deadzone_force(d, dd, 2e9, 1e6, 1e-3)):
        assert np.allclose(a, b, rtol=1e-15)
    tg = numba.njit(jk.drivetrain_torques)(th, om, th * 3250, om * 3250, 2e8, 1e5, 3250.0)
    assert np.allclose(tg, jk.drivetrain_torques(th, om, th * 3250, om * 3250, 2e8, 1e5, 3250.0), rtol=1e-15)
    ap = numba.njit(jk.drivetrain_accelerations)(tg, py[2], np.zeros(18), 0.35, 100.0, 1.0, 3250.0)
    assert np.allclose(ap[0], jk.drivetrain_accelerations(tg, py[2], np.zeros(18), 0.35, 100.0, 1.0, 3250.0)[0])


# --------------------------------------------------------------------------- moment share β


def test_moment_share_rigid_leg_recovers_design_beta(cfg, s):
    """rigid_leg basis: the FE leg made 1e3× stiffer gives docs/theory/jack-house.md's β = 0.6.

    The estimate β = K_θ,jack/(K_θ,jack + K_θ,guide) assumes a rigid leg; the FE
    response converges to it as 1/E (measured: β − 0.6 = 4.0e-3 at E×100, 4.0e-4 at E×1000).
    """
    betas = []
    for fac in (100.0, 1000.0):
        st = Setup(cfg, leg_params=replace(s.lp, youngs_modulus=s.lp.youngs_modulus * fac), jp=s.jp, gp=s.gp)
        r = jack_house_linear.linear_moment_share(st.K, st.jp, st.gp, st.house, st.cn, st.czn, st.n, moment=(1e6, 0.0))
        # interface reactions balance the applied moment (statics, to solver roundoff)
        assert np.allclose(r.m_jacking + r.m_guides, [-1e6, 0.0], rtol=0, atol=1e-3)
        # no net force applied: the reactions sum to zero (roundoff of ~1e4 N forces)
        assert abs(np.sum(r.F_guide)) < 1e-8 * 1e6 and abs(np.sum(r.F_rack)) < 1e-8 * 1e6
        betas.append(r.beta)
    assert jk.design_beta(s.jp, s.gp, s.lp.b_bay) == pytest.approx(0.6, rel=1e-12)
    assert betas[1] == pytest.approx(0.6, rel=0.05)             # the 5 %
    assert betas[1] == pytest.approx(0.6, rel=2e-3)             # measured 6.7e-4
    # first-order convergence in the leg compliance 1/E
    assert (betas[0] - 0.6) / (betas[1] - 0.6) == pytest.approx(10.0, rel=0.1)


def test_moment_share_symmetric_in_direction(s):
    # three-fold symmetry: the share along the moment is the same for any direction
    b = [jack_house_linear.linear_moment_share(s.K, s.jp, s.gp, s.house, s.cn, s.czn, s.n,
                                moment=(np.cos(a) * 1e6, np.sin(a) * 1e6)).beta for a in (0.0, 1.0, np.pi / 2)]
    assert np.allclose(b, b[0], rtol=1e-9)
    # rigid-leg k_guide on the real FE leg: the truss is compliant inside the jack house,
    # so the guides take less than designed (measured 0.759 against 0.6)
    assert 0.7 < b[0] < 0.8


def test_moment_share_fe_leg_calibration_recovered_by_full_kernel(s, hs):
    """fe_leg basis: k_guide calibrated on the linear FE leg; the full contact kernel
    (gap laws, pinion DOFs and gearboxes, rotors held) applied to the hanging leg with a
    static moment at the lower guide recovers that β."""
    beta_target = 0.8               # DNV upper end; 0.6 is not reachable on this leg (below)
    k_cal = jack_house_linear.calibrate_guide_stiffness(beta_target, s.K, s.jp, s.gp, s.house, s.cn, s.czn, s.n)
    gp = replace(s.gp, k_guide=k_cal, clearance=0.0, zeta=0.0, beta_basis="fe_leg")
    lin = jack_house_linear.linear_moment_share(s.K, s.jp, gp, s.house, s.cn, s.czn, s.n, moment=(0.0, 1e6))
    assert lin.beta == pytest.approx(beta_target, rel=1e-8)     # Brent tolerance

    # nonlinear statics: unknowns leg q and pinion angles, rotors held at the hanging angles
    jp, args = s.jp, s.args(s.jp, gp)
    M_y = 1e6
    f_M = np.zeros(6 * s.n)
    xy = s.house.chord_xy
    lo, hi, w, _ = jk.locate(s.czn, np.arange(3), np.full(3, s.house.z_moment_reference))
    F_c = -M_y * xy[:, 0] / np.sum(xy[:, 0] ** 2)
    np.add.at(f_M, 6 * s.cn[np.arange(3), lo] + 2, (1 - w) * F_c)
    np.add.at(f_M, 6 * s.cn[np.arange(3), hi] + 2, w * F_c)

    def residual(x):
        q, th = x[:6 * s.n].reshape(-1, 6), x[6 * s.n:]
        f_leg, _, F, _, _ = s.forces(q, th, args=args)
        tau_g = jk.drivetrain_torques(th, 0.0, hs.theta_rotor, 0.0, jp.k_gear, 0.0, jp.n_gear)
        return np.concatenate((s.K @ x[:6 * s.n] - s.f_g - f_M - f_leg.ravel(), tau_g + jp.r_pinion * F))

    x = np.concatenate((hs.leg_q.ravel(), hs.theta_pinion))
    n_x = x.size
    for _ in range(3):                                          # piecewise linear: Newton is exact
        r0 = residual(x)
        J = np.empty((n_x, n_x))
        for i in range(n_x):
            dx = np.zeros(n_x)
            dx[i] = 1e-6
            J[:, i] = (residual(x + dx) - r0) / 1e-6
        x = x - np.linalg.solve(J, r0)
    assert np.max(np.abs(residual(x)[:6 * s.n])) < 1e-6 * hs.weight
    q, th = x[:6 * s.n].reshape(-1, 6), x[6 * s.n:]
    _, _, F, Fg, state = s.forces(q, th, args=args)
    _, _, F0, Fg0, _ = s.forces(hs.leg_q, hs.theta_pinion, args=args)
    assert np.all(state == 1)                                   # no pinion lost contact
    m_j, m_g = jk.leg_moments(F - F0, Fg - Fg0, s.house)
    beta = metrics.beta_observed(m_j, m_g)
    assert beta == pytest.approx(beta_target, rel=0.05)         # the 5 %
    # the remaining difference is the contact positions moved by the hanging angles
    lin_h = jack_house_linear.linear_moment_share(s.K, s.jp, gp, s.house, s.cn, s.czn, s.n, moment=(0.0, 1e6),
                                   theta_p=hs.theta_pinion)
    assert beta == pytest.approx(lin_h.beta, rel=1e-5)         # contacts shift with Δθ_p (2nd order), FD Jacobian
    assert m_j + m_g == pytest.approx([0.0, -M_y], abs=1e-3 * M_y)


def test_design_beta_unreachable_on_fe_leg_is_reported(s):
    # even rigid guides leave the jacking ≈ 0.68 of the moment on the default FE leg
    with pytest.raises(ValueError, match="not reachable"):
        jack_house_linear.calibrate_guide_stiffness(0.6, s.K, s.jp, s.gp, s.house, s.cn, s.czn, s.n)
