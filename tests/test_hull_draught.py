"""The draught-dependent Cummins hull (``[hull] draughtSets``).

BEM sets at the initial draught, at ``minimumDraught`` and between, plus an empty set at
zero draught; A_inf, the radiation memory and the wave excitation interpolated linearly in
the current draught T - q_3 (`salacia.hull.model.draught_interval`); buoyancy and restoring of the
instantaneous wetted box.

References: at a set's draught the interpolated terms are that set's exactly (the weights
are 0 or 1); the steady response of the hull held at a reduced draught to a small regular
wave equals the frequency-domain RAO with that draught's BEM A(w), B(w), excitation and
wetted-box restoring (the same check as the initial draught's, tests/test_hull_cummins.py);
the interpolated memory is passive (a convex combination of passive kernels); a hull lifted
quasi-statically out of the water has buoyancy rho g A_wp (T - q_3) to zero and the bare
structural inertia once out, without NaN.

2.5 m panels up to 1.5 rad/s keep the three sweeps to about 45 s on this machine (the
comparisons are between formulations of the same coefficients, so the mesh need only be
the same; at 2.5 m the heave fit to 2.0 rad/s misses R2 0.995, a mesh artefact).
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from salacia.hull import model as hull
from salacia.leg import truss as leg
from salacia.hull import radiation
from salacia.config import InputError, default_config, load_config
from salacia.geometrybuilder import check_inputs

M_LEG = leg.leg_mass(leg.LegParameters.from_config(default_config()))
SETS = {"hull.hydrodynamics": "cummins", "hull.hydrostatics": "wetted_box", "hull.draughtSets": 3,
        "hull.minimumDraught": 1.0, "hull.panelSize": 2.5, "hull.radiationOmegaMax": 1.5}


@pytest.fixture(scope="module")
def model():
    return hull.build_hull_model(default_config().with_overrides(SETS), M_LEG)


def test_sets_span_the_initial_to_the_minimum_draught_and_the_last_is_the_single_draught_model(model):
    t0 = model.draught
    draughts = [st.draught for st in model.draught_sets]
    np.testing.assert_allclose(draughts, [0.0, 1.0, 0.5 * (1.0 + t0), t0], rtol=1e-12)
    empty = model.draught_sets[0]
    assert empty.radiation is None and not np.any(empty.added_mass_inf)
    single = hull.build_hull_model(default_config().with_overrides({**SETS, "hull.draughtSets": 1}), M_LEG)
    last = model.draught_sets[-1]
    np.testing.assert_array_equal(last.added_mass_inf, single.added_mass_inf)
    np.testing.assert_array_equal(last.radiation.c, single.radiation.c)
    # the stacked states: every set's realisation in turn, the blocks inside each set
    d, a_inf, rad_a, block, rad_b, rad_ct, start = model.radiation_arrays()
    assert list(start) == [0, 0] + list(np.cumsum([st.radiation.n_states for st in model.draught_sets[1:]]))
    assert np.all(block[:, 0] <= np.arange(start[-1])) and np.all(np.arange(start[-1]) < block[:, 1])
    outside = np.ones_like(rad_a, dtype=bool)
    for i, (b0, b1) in enumerate(block):
        outside[i, b0:b1] = False
    assert not np.any(rad_a[outside]), "a is block diagonal"
    assert len(model.sets()) == 4 and len(single.sets()) == 1
    # the compiled right-hand side's block product is the dense one
    rng = np.random.default_rng(7)
    x, v = rng.standard_normal(start[-1]), rng.standard_normal(6)
    np.testing.assert_allclose(radiation.realisation_derivative(rad_a, block, rad_b, x, v), rad_a @ x + rad_b @ v,
                               rtol=1e-12, atol=1e-12 * np.abs(rad_a @ x).max())


def test_interpolated_terms_are_each_sets_at_its_draught_and_linear_between(model):
    d, a_inf, rad_a, block, rad_b, rad_ct, start = model.radiation_arrays()
    rng = np.random.default_rng(3)
    x = rng.standard_normal(start[-1])
    m_s = model.mass_matrix

    def terms(draught):
        k, w = hull.draught_interval(draught, d)
        return (hull.interpolated_inertia(m_s, a_inf, k, w),
                hull.radiation_memory_force(x, rad_ct, start, k, w))

    own = []
    for s, st in enumerate(model.draught_sets):
        inertia, mu = terms(st.draught)
        np.testing.assert_allclose(inertia, m_s + a_inf[s], rtol=1e-14, atol=0.0)
        sl = slice(start[s], start[s + 1])
        mu_s = st.radiation.c @ x[sl] if st.radiation is not None else np.zeros(6)
        np.testing.assert_allclose(mu, mu_s, rtol=1e-12, atol=1e-12 * np.abs(mu_s).max(initial=1.0))
        own.append((inertia, mu))
    for s in range(len(d) - 1):  # a quarter of the way from set s to s + 1
        inertia, mu = terms(0.75 * d[s] + 0.25 * d[s + 1])
        np.testing.assert_allclose(inertia, 0.75 * own[s][0] + 0.25 * own[s + 1][0], rtol=1e-13)
        np.testing.assert_allclose(mu, 0.75 * own[s][1] + 0.25 * own[s + 1][1], rtol=1e-12,
                                   atol=1e-12 * np.abs(mu).max())
    # outside the sets: clipped (deeper than the initial draught: its terms; above water: none)
    np.testing.assert_array_equal(terms(d[-1] + 0.3)[0], own[-1][0])
    np.testing.assert_array_equal(terms(-0.2)[0], m_s)


def test_interpolated_memory_is_passive(model):
    """Re K(iw) at a draught between two sets is the weights' combination of the sets'
    (one linear output map of both realisations' states), positive semi-definite on
    0-20 rad/s to the fit's own tolerance (the scaled minimum eigenvalue of a set, -1e-4)."""
    w = np.linspace(0.01, 20.0, 400)
    sets = model.draught_sets
    for s in (1, 2):
        b_mix = 0.5 * sets[s].radiation.damping(w) + 0.5 * sets[s + 1].radiation.damping(w)
        scale = np.sqrt(np.abs(np.diagonal(b_mix, axis1=1, axis2=2)).max(axis=0)) + 1e-30
        eig = np.linalg.eigvalsh(0.5 * (b_mix + b_mix.transpose(0, 2, 1)) / np.outer(scale, scale))
        assert eig.min() > -1e-3, (s, eig.min())


def _held_reference(model, s, omega):
    """The hull held at draught set ``s`` (heave q0 = T - T_s) by a static force: q0, that
    force (6,), and the frequency-domain response (6,) complex per metre of wave amplitude
    at ``omega`` [rad/s] from 30 deg with set s's A(w), B(w), excitation and the wetted
    box's restoring at that draught (its Jacobian there)."""
    st = model.draught_sets[s]
    q0 = np.zeros(6)
    q0[2] = model.draught - st.draught
    k_lin = np.array(model.total_stiffness)
    box = np.array(model.box, dtype=float)

    def restoring(q):
        return -k_lin @ q + hull.wetted_box_restoring(q, box, model.draught, model.rho_g)

    f_static = -restoring(q0)
    k_eff = np.zeros((6, 6))
    for j in range(6):
        dq = np.zeros(6)
        dq[j] = 1e-4
        k_eff[:, j] = -(restoring(q0 + dq) - restoring(q0 - dq)) / 2e-4
    f_hat = st.excitation_table.at(np.array([omega]), np.radians([30.0]))[0]
    sw = st.sweep
    i_w = int(np.argmin(np.abs(sw["omega"].values - omega)))
    assert abs(sw["omega"].values[i_w] - omega) < 1e-12, "omega on the BEM grid"
    a_w, b_w = sw["added_mass"].values[i_w], sw["radiation_damping"].values[i_w]
    x_fd = hull.frequency_domain_response(omega, model.mass_matrix + 0.5 * (a_w + a_w.T), 0.5 * (b_w + b_w.T),
                                          k_eff, f_hat)
    return q0, f_static, f_hat, x_fd


def _held_response(model, s, omega, amplitude=1e-3, ramp=300.0):
    """Time-domain steady amplitudes (6,), the frequency-domain ones (`_held_reference`) and
    the mean position (6,) of the held hull in a wave of ``amplitude`` [m]."""
    q0, f_static, f_hat, x_fd = _held_reference(model, s, omega)
    rhs, n = hull.hull_alone_rhs(model)
    period = 2 * math.pi / omega
    t_end = math.ceil(700.0 / period) * period
    t_fit = np.linspace(t_end - 5 * period, t_end, 201)

    def f_wave(t):
        r = 0.5 * (1 - math.cos(math.pi * min(t, ramp) / ramp))
        return f_static + r * amplitude * (f_hat * np.exp(1j * omega * t)).real

    y0 = np.zeros(n)
    y0[:6] = q0
    sol = solve_ivp(lambda t, y: rhs(t, y, f_wave(t)), (0.0, t_end), y0, t_eval=t_fit, rtol=1e-9, atol=1e-13)
    assert sol.success, sol.message
    basis = np.column_stack([np.cos(omega * t_fit), np.sin(omega * t_fit), np.ones_like(t_fit)])
    coef, *_ = np.linalg.lstsq(basis, sol.y[:6].T, rcond=None)
    return np.hypot(coef[0], coef[1]), np.abs(x_fd) * amplitude, coef[2]


def test_hull_held_at_a_reduced_draught_has_that_draughts_rao(model):
    """At the middle set (2.83 m, 1.83 m above the initial draught) in a 1 mm wave at
    0.8 rad/s (so that the draught stays within 1 mm of the set's and the interpolation
    weights at 0 or 1 +- 6e-4): the steady amplitudes within 1 % of the frequency-domain
    RAO at that draught on every DOF that moves (as at the initial draught), and the mean
    position is the held one.  Measured: heave 0.21 %, at most 0.47 % (sway)."""
    s = 2
    amp_td, amp_fd, mean = _held_response(model, s, 0.8)
    np.testing.assert_allclose(mean[2], model.draught - model.draught_sets[s].draught, rtol=1e-6)
    for dofs in ((0, 1, 2), (3, 4, 5)):
        dofs = np.array(dofs)
        moving = dofs[amp_fd[dofs] > 0.01 * amp_fd[dofs].max()]
        np.testing.assert_allclose(amp_td[moving], amp_fd[moving], rtol=0.01, err_msg=f"DOFs {moving.tolist()}")
    # and it differs from the initial draught's: the sets matter (surge -26 %, yaw -27 %,
    # roll +20 % at 0.8 rad/s; heave only +3 %)
    x_fd0 = _held_reference(model, 3, 0.8)[3]
    assert np.max(np.abs(amp_fd / (1e-3 * np.abs(x_fd0)) - 1.0)) > 0.15


def test_hull_lifted_out_of_the_water_keeps_finite_motion_and_loses_its_added_mass(model):
    """Pushed up quasi-statically by a force that rises from zero to 1.2 x the buoyancy
    over 600 s: the heave follows the wetted box's rho g A_wp (T - q_3) while wet (to 0.5 %
    of the buoyancy: the slow push leaves a small dynamic part), the keel leaves the water,
    no NaN, and once out the inertia is the structure's alone."""
    rhs, n = hull.hull_alone_rhs(model)
    buoy = model.rho_g * model.box[0] * model.box[1] * model.draught
    t_end = 600.0

    def push(t):
        f = np.zeros(6)
        f[2] = 1.2 * buoy * 0.5 * (1 - math.cos(math.pi * min(t, t_end) / t_end))
        return f

    t = np.linspace(0.0, t_end, 601)
    sol = solve_ivp(lambda tt, y: rhs(tt, y, push(tt)), (0.0, t_end), np.zeros(n), t_eval=t, rtol=1e-8, atol=1e-10,
                    max_step=1.0)
    assert sol.success and np.all(np.isfinite(sol.y))
    q3 = sol.y[2]
    wet = q3 < model.draught - 0.05
    f_push = np.array([push(tt)[2] for tt in t])
    k33_moor = model.mooring_stiffness[2, 2]
    buoyancy_loss = model.rho_g * model.box[0] * model.box[1] * q3 + k33_moor * q3
    early = wet & (t > 100.0)
    np.testing.assert_allclose(buoyancy_loss[early], f_push[early], rtol=0.0, atol=0.005 * buoy)
    assert q3[-1] > model.draught, "the keel is out of the water"
    d, a_inf, *_ = model.radiation_arrays()
    k, w = hull.draught_interval(model.draught - q3[-1], d)
    np.testing.assert_array_equal(hull.interpolated_inertia(model.mass_matrix, a_inf, k, w), model.mass_matrix)


def test_draught_sets_need_the_cummins_wetted_box_hull_and_a_smaller_minimum():
    with pytest.raises(InputError, match=r"draughtSets.*cummins"):
        load_config("config.ini", {"hull.draughtSets": "3", "hull.hydrodynamics": "cummins"})  # the schema's rule
    with pytest.raises(InputError, match=r"minimumDraught.*below the initial draught"):
        check_inputs(load_config("config.ini", {**{k: str(v) for k, v in SETS.items()}, "hull.minimumDraught": "6"}))


@pytest.fixture(scope="module")
def coupled(tmp_path_factory):
    from salacia.geometrybuilder import build_model

    cfg = load_config("config.ini", {**{k: str(v) for k, v in SETS.items()}, "simulation.duration": "1.0",
                                     "control.law": "vhz_closed", "control.samplingFrequency": "2000"})
    return cfg, build_model(cfg, bem_cache_dir=".cache/bem")


def test_coupled_right_hand_side_uses_the_hull_alone_terms_at_the_current_draught(coupled):
    """The plant's hull equation at a lifted state (draught between two sets, random
    memory states) equals `hull.hull_alone_rhs` (the same interpolation, another code
    path: Python, the dense memory product) loaded by the leg's interface force, the
    static load and the excitation interpolated by hand between the two sets."""
    from salacia import plant, triton

    cfg, model = coupled
    sim = triton.Simulation(model.for_run(cfg), plant.RunOptions(integrator="fast"))
    lay, P = sim.layout, sim.P
    h = P.hull
    assert h.draughts.size == 4 and lay.n_rad == model.hull.n_radiation_states == model.hull.radiation_arrays()[-1][-1]
    rng = np.random.default_rng(5)
    y = sim.y0.copy()
    b = lay.blocks
    y[b["hull_q"].start + 2] = 1.3                              # draught 3.36 m: between sets 2 and 3
    y[b["hull_v"]] = 0.05 * rng.standard_normal(6)
    y[b["hull_radiation"]] = 1e-3 * rng.standard_normal(lay.n_rad)
    tau = np.zeros(sum(lay.n_p))
    t = 7.3
    dy = plant.mechanics_rhs(t, y[:lay.n_mech], tau, plant.initial_history(1), P)
    k, w = hull.draught_interval(h.draught - 1.3, h.draughts)
    assert k == 2 and 0.0 < w < 1.0
    f_wave = sum(weight * hull.hull_excitation_at(t, h.f_re_sets[s], h.f_im_sets[s], h.amplitude, h.omega, h.alpha,
                                                   h.ramp) for s, weight in ((k, 1 - w), (k + 1, w)))
    f_leg = plant.leg_interface_at(y, lay, P, 0)[1]
    rhs, n = hull.hull_alone_rhs(model.hull)
    y_h = np.concatenate([y[b["hull_q"]], y[b["hull_v"]], y[b["hull_radiation"]]])
    d_h = rhs(t, y_h, f_wave + f_leg + h.f_static)
    a = dy[b["hull_v"]]
    np.testing.assert_allclose(a, d_h[6:12], rtol=1e-9, atol=1e-12 * np.abs(a).max())
    np.testing.assert_allclose(dy[b["hull_radiation"]], d_h[12:], rtol=1e-10, atol=1e-12 * np.abs(d_h[12:]).max())


def test_coupled_run_with_draught_sets_completes(coupled, tmp_path):
    from salacia import runner

    cfg, model = coupled
    res = runner.run_simulation(cfg, run_id="sets", output_dir=tmp_path, progress=False, model=model)
    assert res.complete, res.stop_reason
