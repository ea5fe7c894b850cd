"""Coupled simulation: statics, energy, fast path against the RK45 reference.

The model (BEM from the cache in .cache/bem, machine estimate) is built once per module.
"""

import numpy as np
import pytest

from salacia import plant, runner, triton
from salacia.io import results
from salacia.config import load_config
from salacia.geometrybuilder import build_model

QUIET = {"sea.waveHeight": "0", "simulation.setpointRampTime": "0"}


@pytest.fixture(scope="module")
def model():
    return build_model(load_config("config.ini"), bem_cache_dir=".cache/bem")


def _cfg(**overrides):
    return load_config("config.ini", {k.replace("__", "."): str(v) for k, v in overrides.items()})


def _collect(sim, t_end):
    out = []
    sim.run(t_end, lambda t, o: out.append((t, o)))
    t = np.array([a for a, _ in out])
    return t, {k: np.array([o[k] for _, o in out]) for k in out[0][1]}


def test_state_layout_blocks_are_contiguous_and_named():
    lay = plant.StateLayout(n_x=10, n_p=18)
    b = lay.blocks
    stops = [s.stop for s in b.values()]
    starts = [s.start for s in b.values()]
    assert starts[0] == 0 and starts[1:] == stops[:-1] and stops[-1] == lay.n
    assert b["rotor_speed"].stop == lay.n_mech
    assert lay.locate(b["flux_r_ab"].start + 3) == ("flux_r_ab", 3)


def test_full_basis_is_an_exact_change_of_coordinates(model):
    """All free-leg modes: Tᵀ M T = I, Tᵀ K T = diag(ω²), six rigid-body zeros."""
    basis = plant.leg_basis(model, 0.0)
    M, K = model.M_leg.toarray(), model.K_leg.toarray()
    T = basis.T
    assert np.allclose(T.T @ M @ T, np.eye(basis.n_x), atol=1e-9)
    kt = T.T @ K @ T
    assert np.allclose(kt, np.diag(basis.omega2), atol=1e-6 * basis.omega2.max())
    assert np.sum(basis.omega2 == 0.0) == 6


def test_ritz_basis_holds_rigid_motion_and_hanging_shape(model):
    """Truncated basis: a rigid lowering and the static hanging shape are represented exactly
    (relative residual < 1e-9), so lowering by metres costs no strain energy."""
    basis = plant.leg_basis(model, 200.0)
    M = model.M_leg.toarray()
    T = basis.T
    for v in (np.tile([0, 0, 1.0, 0, 0, 0], model.geometry.n_nodes), model.hanging.leg_q.ravel()):
        v_rec = T @ (T.T @ (M @ v))
        assert np.linalg.norm(v_rec - v) < 1e-9 * np.linalg.norm(v)
    assert basis.f_max_hz < 2.0 * 200.0


@pytest.mark.parametrize("integrator", ["fast", "rk45"])
def test_static_hanging_leg_stays_still(model, integrator):
    """No waves, rotors braked, seabed clear: pinion forces stay at W/18, the hull at its
    draught, nothing drifts.  Tolerances: 1e-6 W on the pinion forces (mesh stiffness ×
    integrator tolerance), 1e-7 m on the hull and the spudcan."""
    duration = 20.0 if integrator == "fast" else 0.5
    cfg = _cfg(sea__waveHeight=0, control__samplingFrequency=100)
    sim = triton.Simulation(model.for_run(cfg), plant.RunOptions(integrator=integrator, brake=True))
    t, d = _collect(sim, duration)
    W = model.hanging.weight
    F = d["pinion_force"].reshape(len(t), -1)
    assert np.max(np.abs(F - W / 18)) < 1e-6 * W
    assert np.max(np.abs(results.hull_displacement(d))) < 1e-7
    assert np.max(np.abs(d["spudcan_displacement"])) < 1e-7
    assert np.all(d["penetration"] == 0.0)


def _energy_run(model, integrator, duration, damping, rtol="1e-9"):
    """Energy at t = 0 and t = duration, rotors braked, no waves, the thesis' trivial start."""
    z = "0"
    over = {"sea.waveHeight": "0", "simulation.initialState": "trivial", "control.samplingFrequency": "50",
            "simulation.rtol": rtol, "simulation.atol": "1e-12",
            # rtol 1e-11 resolves the contact kinks with steps below the default minStep
            "simulation.minStep": "1e-14"}
    if not damping:
        over.update({"simulation.structuralDampingRatio": z, "jacking.meshDampingRatio": z,
                     "jacking.gearboxDampingRatio": z, "guides.dampingRatio": z})
    cfg = load_config("config.ini", over)
    m = build_model(cfg, bem_cache_dir=".cache/bem") if not damping else model
    sim = triton.Simulation(m.for_run(cfg), plant.RunOptions(integrator=integrator, brake=True, radiation_damping=damping))
    e0 = plant.mechanical_energy(sim.y0, sim.model, sim.basis, sim.P)
    y_end = sim.run(duration, lambda t, o: None)
    e1 = plant.mechanical_energy(y_end, sim.model, sim.basis, sim.P)
    return e0, e1, sim


def test_energy_conserved_without_damping_and_lost_with_it(model):
    """Undamped, unforced, rotors braked, the leg released from its undeformed shape (the
    thesis' trivial start: it drops through the backlash into the pinions and rings):
    the total mechanical energy (kinetic + FE strain + gravity + mesh, gearbox and guide
    springs + hull hydrostatics) is conserved to the integrator tolerance.  Scale: the
    energy of the fall through half the backlash, W b/2 ≈ 7 kJ.  The drift is integrator
    error (it falls ~100x from rtol 1e-9 to 1e-11); bounds 1e-6 of the scale at rtol 1e-11
    (fast) and 1e-7 at 1e-9 (reference).  With the default damping energy is lost."""
    e0, e1, sim = _energy_run(model, "fast", 1.0, damping=False, rtol="1e-11")
    scale = sim.model.hanging.weight * 0.5 * sim.model.jacking_params.backlash
    assert abs(e1 - e0) < 1e-6 * scale, (e0, e1)
    e0, e1, _ = _energy_run(model, "rk45", 0.3, damping=False, rtol="1e-9")
    assert abs(e1 - e0) < 1e-7 * scale, (e0, e1)
    e0d, e1d, _ = _energy_run(model, "fast", 1.0, damping=True)
    assert e1d < e0d - 0.05 * scale, (e0d, e1d)


def test_fast_path_matches_rk45_reference_vhz(model):
    """vhz_closed at 2 kHz with waves, 1 s: the fast path (Ritz leg, exact electrical ZOH,
    multi-rate mechanics) against the SciPy RK45 reference on the full FE leg.

    With all leg modes kept the fast path's multi-rate coupling alone differs from the
    reference by < 1e-4 of the chord-load range (measured 4 N of 714 kN); the default
    200 Hz truncation costs 1.4 % of the range in chord load (local strain of the
    mesh-pinion dynamics at 250-400 Hz), 400 Hz brings it to 0.03 %.  Tolerances: hull
    heave 0.1 % of its range; chord loads 2 % (200 Hz) and 0.1 % (400 Hz) of their range;
    machine torque 0.1 % of its peak; rotor speed 0.01 rad/s."""
    base = {"control.law": "vhz_closed", "control.samplingFrequency": "2000", "output.rate": "50"}
    cfg = load_config("config.ini", base)
    ref_t, ref = _collect(triton.Simulation(model.for_run(cfg), plant.RunOptions(integrator="rk45")), 1.0)
    heave_r = ref["hull_translation"][:, 2]
    chord_range = np.ptp(ref["chord_axial_force"])
    tau_peak = np.max(np.abs(ref["machine_torque"]))
    for cutoff, chord_tol in ((0.0, 1e-4), (200.0, 0.02), (400.0, 1e-3)):
        c = load_config("config.ini", {**base, "simulation.modalCutoffFrequency": str(cutoff)})
        fast_t, fast = _collect(triton.Simulation(model.for_run(c), plant.RunOptions(integrator="fast")), 1.0 if cutoff else 0.2)
        n = len(fast_t)
        assert np.allclose(ref_t[:n], fast_t)
        heave_f = fast["hull_translation"][:, 2]
        assert np.max(np.abs(heave_f - heave_r[:n])) < 1e-3 * np.ptp(heave_r) + 1e-7
        assert np.max(np.abs(fast["chord_axial_force"] - ref["chord_axial_force"][:n])) < chord_tol * chord_range
        assert np.max(np.abs(fast["machine_torque"] - ref["machine_torque"][:n])) < 1e-3 * tau_peak
        assert np.max(np.abs(fast["rotor_speed"] - ref["rotor_speed"][:n])) < 0.01


def test_fast_path_matches_rk45_reference_dtc(model):
    """DTC at 25 kHz, 0.1 s: the switching waveforms differ sample by sample once the
    hysteresis decisions diverge, so compare means: torque within 5 % of the hanging
    torque, pinion forces within 0.5 % of W/18, rotor speed within 0.05 rad/s."""
    cfg = _cfg(control__law="dtc", output__rate=100)
    ref_t, ref = _collect(triton.Simulation(model.for_run(cfg), plant.RunOptions(integrator="rk45")), 0.1)
    fast_t, fast = _collect(triton.Simulation(model.for_run(cfg), plant.RunOptions(integrator="fast")), 0.1)
    tau_h = abs(model.hanging.tau_machine[0])
    assert abs(np.mean(fast["machine_torque"]) - np.mean(ref["machine_torque"])) < 0.05 * tau_h
    F = model.hanging.F_pinion
    assert np.max(np.abs(fast["pinion_force"] - ref["pinion_force"])) < 0.005 * F
    assert np.max(np.abs(fast["rotor_speed"] - ref["rotor_speed"])) < 0.05


def test_machine_torque_enters_the_mechanics_only_through_the_rotors_linearly(model):
    """The fast path carries a window's last Dormand–Prince stage into the next window with
    the new torque (`triton._retorqued`) instead of a new right-hand side: at a state of a
    run with waves and the leg moving, the carried derivative equals `mechanics_rhs` at the
    other torque to round-off (1e-12 of the largest entry)."""
    cfg = _cfg(control__law="vhz_closed", control__samplingFrequency=2000)
    sim = triton.Simulation(model.for_run(cfg), plant.RunOptions(integrator="fast"))
    y = sim.run(0.05, lambda t, o: None)[:sim.layout.n_mech].copy()
    rng = np.random.default_rng(3)
    tau_1, tau_2 = rng.normal(3000.0, 500.0, 18), rng.normal(-2000.0, 800.0, 18)
    history = plant.initial_history(1)
    f_1 = plant.mechanics_rhs(0.05, y, tau_1, history, sim.P)
    f_2 = plant.mechanics_rhs(0.05, y, tau_2, history, sim.P)
    carried = triton._retorqued(f_1, tau_1, tau_2, sim.P)
    assert np.max(np.abs(carried - f_2)) < 1e-12 * np.max(np.abs(f_2))
    assert not np.allclose(f_1, f_2)


def test_window_torque_line_is_the_least_squares_line_through_the_sample_means():
    """`triton._torque_line` against NumPy's least-squares fit (np.polyfit, degree 1) of the
    per-sample trapezoid means at the sample midpoints, evaluated at the window's ends."""
    rng = np.random.default_rng(7)
    for m in (1, 2, 25, 50):
        tau = rng.normal(size=(m + 1, 4))
        line = triton._torque_line(tau, m)
        mean = 0.5 * (tau[:-1] + tau[1:])
        if m == 1:
            assert np.allclose(line, np.vstack((mean[0], mean[0])), rtol=0, atol=1e-14)
            continue
        mid = (np.arange(m) + 0.5) / m
        for i in range(4):
            slope, icpt = np.polyfit(mid, mean[:, i], 1)
            assert line[0, i] == pytest.approx(icpt, abs=1e-12)
            assert line[1, i] == pytest.approx(icpt + slope, abs=1e-12)
        assert np.allclose(line.mean(axis=0), mean.mean(axis=0), atol=1e-14)  # the mean kept


def test_diverging_run_stops_with_a_diagnosis(model, tmp_path):
    """A step-size collapse stops the run, names the time and the sub-model, keeps the
    file readable and marks summary.json incomplete."""
    import json

    # minStep at the check's bound (1 % of the 1 ms controller period); tolerances that
    # the drivetrain's 250-360 Hz modes cannot meet with steps that long
    cfg = _cfg(simulation__minStep=1e-5, simulation__rtol=1e-12, simulation__atol=1e-15,
               simulation__duration=0.05, control__samplingFrequency=1000, control__law="vhz_closed",
               output__rate=1000)
    res = runner.run_simulation(cfg, run_id="diverge", output_dir=tmp_path, progress=False, model=model)
    assert not res.complete
    assert "step size collapsed" in res.stop_reason and "likely cause" in res.stop_reason
    summary = json.loads((tmp_path / "diverge" / "summary.json").read_text())
    assert summary["complete"] is False and "collapsed" in summary["stop_reason"]
    with results.open_results(tmp_path / "diverge" / "results.nc") as ds:
        assert ds.attrs["complete"] == 0
        assert ds.sizes["time"] >= 1


def test_observed_rows_follow_the_contacts(model):
    """The right-hand side reads only the chord nodes near the contacts; after the leg has
    been lowered 12 m (rigidly, contacts 12 m further up the chords) the observed set
    moves with it and the right-hand side equals the one that observes every chord node."""
    cfg = _cfg(sea__waveHeight=0, control__samplingFrequency=100)
    sim = triton.Simulation(model.for_run(cfg), plant.RunOptions(integrator="fast", brake=True))
    P_all = sim.P._replace(legs=(sim.P.legs[0]._replace(**{k: v for k, v in zip(
        ("obs_dof", "T_obs", "T_obs_t", "spud_obs"),
        _all_rows(sim))}),))
    b = sim.layout.blocks
    y = sim.y0[:sim.layout.n_mech].copy()
    d = 12.0
    lower = np.zeros(model.geometry.n_dof)
    lower[2::6] = -d
    y[b["leg_x"]] += sim.basis.T.T @ (model.M_leg @ lower)
    y[b["pinion_angle"]] += d / model.jacking_params.r_pinion
    y[b["rotor_angle"]] += model.jacking_params.n_gear * d / model.jacking_params.r_pinion
    before = sim.P.legs[0].obs_dof.copy()
    yy = np.concatenate((y, sim.y0[sim.layout.n_mech:]))
    sim._maybe_observe(yy)
    assert not np.array_equal(before, sim.P.legs[0].obs_dof)
    args = (0.0, y, np.zeros(18), np.zeros((1, 6)))
    assert np.allclose(plant.mechanics_rhs(*args, sim.P), plant.mechanics_rhs(*args, P_all), rtol=1e-12, atol=1e-9)


def _all_rows(sim):
    """The basis' rows at every chord node and the spudcan (`plant.leg_basis`)."""
    g = sim.model.geometry
    dofs, T = sim.basis.obs_dof, sim.basis.T_obs
    pos = {int(v): i for i, v in enumerate(dofs)}
    return dofs, T, np.ascontiguousarray(T.T), np.array([pos[6 * g.spudcan_node + k] for k in range(6)])


def test_full_rate_window_writes_every_controller_sample(model):
    """Output at the output rate, and at every controller sample inside a full-rate window."""
    cfg = _cfg(control__law="vhz_closed", control__samplingFrequency=2000, output__rate=20,
               output__fullRateWindows="0.1-0.11")
    t, _ = _collect(triton.Simulation(model.for_run(cfg), plant.RunOptions(integrator="fast")), 0.2)
    dt = np.diff(t)
    inside = (t[1:] > 0.1 + 1e-9) & (t[1:] <= 0.11 + 1e-9)
    assert np.allclose(dt[inside], 1 / 2000)
    assert np.allclose(dt[t[1:] <= 0.1 - 1e-9], 1 / 20)
    assert t[-1] == pytest.approx(0.2)


def test_state_layout_gives_each_leg_its_part_of_every_block():
    """Two legs: every per-leg block is leg 0's part then leg 1's, the hull's blocks are the
    vessel's; `leg_of` names the leg of any entry."""
    lay = plant.StateLayout(n_x=(10, 12), n_p=(18, 6))
    b, l0, l1 = lay.blocks, lay.leg_blocks(0), lay.leg_blocks(1)
    assert b["hull_q"] == slice(0, 6) and b["leg_x"] == slice(6, 28) and "hull_q" not in l0
    for name in l0:
        assert l0[name].start == b[name].start and l0[name].stop == l1[name].start and l1[name].stop == b[name].stop
    assert l1["flux_s_ab"].stop - l1["flux_s_ab"].start == 12
    assert lay.leg_of("leg_v", 9) == 0 and lay.leg_of("leg_v", 10) == 1
    assert lay.leg_of("flux_r_ab", 35) == 0 and lay.leg_of("flux_r_ab", 36) == 1
    assert lay.leg_of("hull_v", 3) is None
    assert lay.offsets().n_mech == lay.n_mech and lay.offsets().rotor_speed == b["rotor_speed"].start


def test_two_identical_legs_give_each_its_own_equations_and_the_hull_both_loads():
    """"How many legs" is data: a plant with the one leg twice (both at the centroid, each
    with its own state block, machines and seabed history) gives each leg exactly the
    one-leg derivatives, and the hull the sum of both interface loads (eq. 3.12 by hand:
    the thesis' frequency-domain hull, whose state has no radiation block to duplicate)."""
    from salacia.hull import model as hull

    cfg = _cfg(control__law="vhz_closed", control__samplingFrequency=2000, hull__hydrodynamics="frequency")
    model = build_model(cfg, bem_cache_dir=".cache/bem")
    sim = triton.Simulation(model.for_run(cfg), plant.RunOptions(integrator="fast"))
    lay1, P1 = sim.layout, sim.P
    n_x, n_p = lay1.n_x[0], lay1.n_p[0]
    lay2 = plant.StateLayout((n_x, n_x), (n_p, n_p))
    leg0 = P1.legs[0]
    P2 = P1._replace(offset=lay2.offsets(), legs=(leg0, leg0._replace(x0=n_x, p0=n_p)),
                     machines=plant.MachineArrays(*(np.tile(a, 2) for a in P1.machines)))
    rng = np.random.default_rng(1)
    y1 = sim.y0[:lay1.n_mech] + 1e-4 * rng.standard_normal(lay1.n_mech)
    y2 = np.zeros(lay2.n_mech)
    b1 = lay1.blocks
    for name in ("hull_q", "hull_v"):
        y2[lay2.blocks[name]] = y1[b1[name]]
    for k in range(2):
        for name, s in lay2.leg_blocks(k).items():
            if not name.startswith("flux"):
                y2[s] = y1[b1[name]]
    tau1 = 50.0 * rng.standard_normal(n_p)
    hist1 = plant.initial_history(1)
    d1 = plant.mechanics_rhs(0.3, y1, tau1, hist1, P1)
    d2 = plant.mechanics_rhs(0.3, y2, np.tile(tau1, 2), plant.initial_history(2), P2)
    for k in range(2):
        for name, s in lay2.leg_blocks(k).items():
            if not name.startswith("flux"):
                assert np.array_equal(d2[s], d1[b1[name]]), name
    y_full = np.concatenate((y1, sim.y0[lay1.n_mech:]))
    f_leg = plant.leg_interface_at(y_full, lay1, P1, 0)[1]
    h = P1.hull
    f = hull.hull_excitation_at(0.3, h.f_re, h.f_im, h.amplitude, h.omega, h.alpha, h.ramp) + 2 * f_leg + h.f_static
    a_hull = h.m_inv @ (f - h.c_h @ y1[b1["hull_v"]] - h.k_h @ y1[b1["hull_q"]])
    assert np.allclose(d2[lay2.blocks["hull_v"]], a_hull, rtol=1e-10, atol=1e-12 * np.max(np.abs(a_hull)))


def test_the_model_carries_the_run_and_for_run_shares_the_static_part(model):
    """`Simulation(model)` takes its config from the model.  `Model.for_run` of a config that
    differs in the run's sections only (control law, wave height) shares the static part
    (the same hull and leg objects: no new BEM or eigen-analysis) and rebuilds the run's
    part; one that differs in a static section is refused.  The controller is designed from
    `Model.drives`: its inertia J_eq is the rotor's plus the pinion's and the legs' mass
    reflected through the gear, J + J_p/n_g² + (m_legs/n) r_p²/n_g² (closed form, rtol 1e-12)."""
    with pytest.raises(TypeError, match="for_run"):
        triton.Simulation(model.cfg, model)
    cfg = model.cfg.with_overrides({"control.law": "vhz_closed", "control.samplingFrequency": 2000,
                                    "sea.waveHeight": 1.0})
    run_model = model.for_run(cfg)
    assert run_model.cfg is cfg and run_model.hull is model.hull and run_model.K_leg is model.K_leg
    assert run_model.control.law == "vhz_closed" and model.control.law == "dtc"
    assert model.for_run(model.cfg) is model
    with pytest.raises(ValueError, match="static model depends on"):
        model.for_run(model.cfg.with_overrides({"jacking.backlash": 0.003}))
    with pytest.raises(ValueError, match="static model depends on"):  # the legs' layout is static too
        model.for_run(model.cfg.with_overrides({"vessel.legX": "5.0"}))
    assert run_model.drives is model.drives  # what the controller drives is static
    sim = triton.Simulation(run_model, plant.RunOptions(integrator="fast"))
    assert type(sim.controller).__name__ == "VhzController" and sim.T_s == pytest.approx(1 / 2000)
    d, jk = model.drives, model.cfg.jacking
    n = 2 * 3 * jk.n_levels
    J_eq = (d.machine.J + jk.pinion_inertia / jk.gear_ratio ** 2
            + model.m_leg / n * jk.pitch_radius ** 2 / jk.gear_ratio ** 2)
    assert d.n_machines == n and sim.controller.design.J_eq == pytest.approx(J_eq, rel=1e-12)
