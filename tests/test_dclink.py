"""The shared DC link with its brake chopper and the drives' energy books.

References: the closed-form RC discharge of the bus through the brake resistor, the diode
front end's steady state v (V_0 − v)/R_0 = P, the exact energy identity of a DTC sample
(u held: ∫i_s dt = (u_0 dt − Δλ_s)/R_s), a fine quadrature of the copper loss along the
exact flux solution, and the books' closure on a coupled run."""

from __future__ import annotations

import math

import numpy as np
import pytest

from salacia.drives import dclink
from salacia.drives import energy as drive_energy
from salacia.drives import machine
from salacia.config import InputError, default_config
from salacia.geometrybuilder import build_model
from salacia.triton import Simulation

T_S = 4.0e-5  # the default controller sample [s]


def _params(**kw):
    base = dict(capacitance=0.036, supply_voltage=560.0, supply_resistance=0.0087, chopper_on_voltage=650.0,
                chopper_off_voltage=630.0, chopper_resistance=0.21)
    base.update(kw)
    return dclink.DcLinkParameters(**base)


def test_the_chopper_discharges_the_bus_as_an_rc_circuit():
    """No inverter load, bus above V_0 (the diodes block), chopper on: v = v_0 e^{-t/(R_b C)};
    RK4 in e over 200 samples (8 ms ≈ R_b C) within 1e-9, and the resistor takes the
    stored energy lost, to round-off."""
    p = _params(supply_voltage=200.0, chopper_off_voltage=100.0)  # diodes and chopper stay as they are
    args = p.arrays()
    v, s, e_ch = 649.0, 1.0, 0.0
    for _ in range(200):
        v, s, _, de_ch, de = dclink.dc_link_sample(v, s, 0.0, T_S, args)
        e_ch += de_ch
    tau = p.chopper_resistance * p.capacitance
    v_exact = 649.0 * math.exp(-200 * T_S / tau)
    assert v_exact > p.supply_voltage  # the diodes stayed off
    assert v == pytest.approx(v_exact, rel=1e-9)
    assert e_ch == pytest.approx(0.5 * p.capacitance * (649.0 ** 2 - v ** 2), rel=1e-12)
    assert s == 1.0


def test_the_front_end_settles_at_its_droop_and_the_books_close_to_round_off():
    """A constant inverter draw P: the bus settles where v (V_0 − v)/R_0 = P; with the
    parameters of `parameters_from_config` the droop at the machines' rated input power is
    supplyDroopRatio.  Every sample: Δe = e_supply − e_chopper − P dt to round-off."""
    cfg = default_config()
    n = 18
    mc = cfg.machine
    p = dclink.parameters_from_config(cfg.inverter, n, mc.rated_power, mc.efficiency)
    args = p.arrays()
    p_in = n * mc.rated_power / mc.efficiency
    v, s = p.supply_voltage, 0.0
    rng = np.random.default_rng(3)
    for k in range(2000):  # 80 ms ≈ 250 R_0 C
        p_k = p_in if k >= 1000 else rng.uniform(-2.0, 2.0) * p_in
        v0 = v
        v, s, e_sup, e_ch, de = dclink.dc_link_sample(v, s, p_k, T_S, args)
        assert de == pytest.approx(0.5 * p.capacitance * (v ** 2 - v0 ** 2), rel=1e-9, abs=1e-9)
        assert abs(de - (e_sup - e_ch - p_k * T_S)) <= 1e-12 * 0.5 * p.capacitance * v0 ** 2
        assert e_sup >= 0.0 and e_ch >= 0.0
    d = cfg.inverter.supply_droop_ratio
    assert v == pytest.approx((1.0 - d) * p.supply_voltage, rel=1e-9)
    # the brake resistor dissipates chopperPowerRatio x the machines' rated power at v_on
    assert p.chopper_on_voltage ** 2 / p.chopper_resistance == pytest.approx(
        cfg.inverter.chopper_power_ratio * n * mc.rated_power, rel=1e-12)


def test_the_chopper_hysteresis():
    assert dclink.chopper_switch(651.0, 0.0, 650.0, 630.0) == 1.0
    assert dclink.chopper_switch(640.0, 1.0, 650.0, 630.0) == 1.0
    assert dclink.chopper_switch(640.0, 0.0, 650.0, 630.0) == 0.0
    assert dclink.chopper_switch(629.0, 1.0, 650.0, 630.0) == 0.0


@pytest.fixture(scope="module")
def default_machine():
    mp = machine.MachineParameters.from_config(default_config())
    return mp.kernel_args()  # floats; the books take (n,) arrays


def _machine_state(rng, n=6):
    lam_s = rng.normal(size=(n, 2))
    lam_r = 0.95 * lam_s + 0.02 * rng.normal(size=(n, 2))
    return lam_s, lam_r, 370.0 * rng.normal(size=(n, 2))


@pytest.mark.parametrize("omega_u", [0.0, 314.0])
def test_the_sample_books_match_the_exact_solution(default_machine, omega_u):
    """One held sample through `machine.flux_zoh_step`: the terminal energy equals the DTC
    identity 3/2 u_0·(u_0 dt − Δλ_s)/R_s (ω_u = 0) within 1e-8; the copper loss and the
    terminal energy equal Simpson on 64 exact sub-steps within 1e-8; the balance
    terminal = copper + ΔW + air gap closes within 1e-7 of the terminal energy
    (transients far from steady state: random fluxes and voltages)."""
    rng = np.random.default_rng(11)
    ls, lr, u0 = _machine_state(rng)
    n = ls.shape[0]
    R_s, R_r, L_s, L_r, L_m, pp = (np.full(n, float(v)) for v in default_machine)
    om = np.full(n, 150.0)
    ls1, lr1 = machine.flux_zoh_step(ls, lr, u0, omega_u, om, T_S, R_s, R_r, L_s, L_r, L_m, pp)
    e_t, e_cu, e_ag, dW = machine.sample_energies(ls, lr, ls1, lr1, u0, np.full(n, omega_u), om, om, T_S,
                                                  R_s, R_r, L_s, L_r, L_m, pp)
    np.testing.assert_allclose(dW, machine.magnetic_energy(ls1, lr1, L_s, L_r, L_m)
                               - machine.magnetic_energy(ls, lr, L_s, L_r, L_m), rtol=1e-12, atol=1e-12)
    # reference: Simpson over 64 exact sub-steps
    n_sub = 64
    t = np.linspace(0.0, T_S, n_sub + 1)
    p_t, p_cu = np.empty((n_sub + 1, ls.shape[0])), np.empty((n_sub + 1, ls.shape[0]))
    for k, tk in enumerate(t):
        a, b = machine.flux_zoh_step(ls, lr, u0, omega_u, om, tk, R_s, R_r, L_s, L_r, L_m, pp)
        i_s, i_r = machine.currents(a, b, L_s, L_r, L_m)
        c, sn = math.cos(omega_u * tk), math.sin(omega_u * tk)
        u = np.column_stack((c * u0[:, 0] - sn * u0[:, 1], sn * u0[:, 0] + c * u0[:, 1]))
        p_t[k] = 1.5 * np.sum(u * i_s, axis=1)
        p_cu[k] = 1.5 * (R_s * np.sum(i_s ** 2, axis=1) + R_r * np.sum(i_r ** 2, axis=1))
    w = np.ones(n_sub + 1)
    w[1:-1:2], w[2:-1:2] = 4.0, 2.0
    h = T_S / n_sub
    simpson = lambda f: h / 3.0 * (w @ f)  # noqa: E731
    scale = np.abs(e_t) + np.abs(e_cu)
    assert np.all(np.abs(e_t - simpson(p_t)) <= 1e-8 * scale)
    assert np.all(np.abs(e_cu - simpson(p_cu)) <= 1e-8 * scale)
    if omega_u == 0.0:
        exact = 1.5 * np.sum(u0 * (u0 * T_S - (ls1 - ls)), axis=1) / R_s
        assert np.all(np.abs(e_t - exact) <= 1e-8 * scale)
    assert np.all(np.abs(e_t - e_cu - dW - e_ag) <= 1e-7 * scale)


def _lowering_run(dc_link: str, duration: float = 2.0):
    """Still-water lowering at the rated 0.6 m/min (ramped in 0.5 s): the machines brake the leg and
    regenerate.  Returns the simulation, its books and the output samples of the bus."""
    cfg = default_config().with_overrides({
        "simulation.allowWaveOscillations": False, "sea.waveHeight": 0.0, "simulation.duration": duration,
        "simulation.legHandlingVelocity": 0.01, "simulation.setpointRampTime": 0.5, "inverter.dcLink": dc_link,
        "hull.hydrodynamics": "frequency", "jacking.gearEfficiency": 0.95, "output.rate": 1000.0})
    sim = Simulation(build_model(cfg))
    v, last, series = [], {}, {"t": [], "omega_r": [], "F": [], "omega_p": []}

    def on_output(t, out):
        v.append(out["dc_link_voltage"])
        last["books"] = out["_energy"]
        for key, value in (("t", t), ("omega_r", out["rotor_speed"]), ("F", out["pinion_force"].ravel()),
                           ("omega_p", out["pinion_speed"].ravel())):
            series[key].append(np.array(value, dtype=float))

    sim.run(duration, on_output)
    sim.series = {k: np.array(a) for k, a in series.items()}
    return sim, last["books"], np.array(v)


@pytest.fixture(scope="module")
def chopper_run():
    return _lowering_run("chopper")


def test_the_chopper_holds_the_bus_below_its_threshold_while_the_leg_lowers(chopper_run):
    """The regenerated energy charges the bus to v_on, and the chopper then holds it there:
    its exact peak (every sample) exceeds v_on by at most one sample's charge at the drives'
    torque-limited regenerative power, 2 n P_n T_s / (C v_on); the resistor takes the rest."""
    sim, books, v = chopper_run
    p = sim.dc_link
    n = sim.P.machines.R_s.size
    v_peak = sim.extremes.machine_peak[2]
    assert v_peak > p.chopper_on_voltage  # the chopper worked
    one_sample = 2.0 * n * sim.cfg.machine.rated_power * sim.T_s / (p.capacitance * p.chopper_on_voltage)
    assert v_peak <= p.chopper_on_voltage + one_sample
    assert v.max() <= v_peak
    assert books[drive_energy.BOOK_CHOPPER] > 0.05 * books[drive_energy.BOOK_REGENERATED]


def test_the_energy_books_close_on_the_coupled_run(chopper_run):
    """supply = chopper + Δcapacitor + copper + Δmagnetic + air gap within 1e-6 of the energy
    moved (measured ≈ 2e-9); the capacitor's book is its ½ C v² change; the mechanical
    losses are positive."""
    sim, books, v = chopper_run
    w = sim.extremes.work.sum(axis=0)
    bal = drive_energy.balance(books, w[0], w[1])
    assert abs(bal["energy_balance_residual_J"]) <= 1e-6 * bal["energy_moved_J"]
    c = sim.dc_link.capacitance
    assert bal["energy_capacitor_change_J"] == pytest.approx(0.5 * c * (sim.dc[0] ** 2 - sim.v_dc ** 2), rel=1e-9)
    assert bal["energy_supplied_J"] > 0.0 and bal["energy_copper_loss_J"] > 0.0
    assert bal["energy_gear_friction_J"] > 0.0 and bal["energy_shaft_loss_J"] > 0.0


def test_the_mechanical_loss_books_match_the_output_series(chopper_run):
    """The shaft loss torque's work equals T_loss Σ∫|ω_r| dt and the gearbox friction's
    (1 − η_g) Σ∫|r_p F ω_p| dt, both from the 1 kHz output samples by the trapezoid, within
    1 % (the books integrate over every accepted step; the mesh's 250-360 Hz ripple is
    resolved only roughly at 1 kHz)."""
    sim, _, _ = chopper_run
    s = sim.series
    w = sim.extremes.work.sum(axis=0)
    t_loss = sim.model.machine.loss_torque
    shaft = t_loss * np.trapezoid(np.abs(s["omega_r"]).sum(axis=1), s["t"])
    assert w[1] == pytest.approx(shaft, rel=1e-2)
    jp = sim.model.jacking_params
    gear = (1.0 - jp.eta_gear) * jp.r_pinion * np.trapezoid(np.abs(s["F"] * s["omega_p"]).sum(axis=1), s["t"])
    assert w[0] == pytest.approx(gear, rel=1e-2)


def test_the_ideal_link_keeps_its_voltage_and_takes_the_regenerated_energy_back():
    sim, books, v = _lowering_run("ideal", duration=0.5)
    np.testing.assert_array_equal(v, sim.cfg.inverter.dc_voltage)
    assert books[drive_energy.BOOK_SUPPLY] == pytest.approx(books[drive_energy.BOOK_TERMINAL], rel=1e-12)
    assert books[drive_energy.BOOK_CHOPPER] == 0.0 and books[drive_energy.BOOK_CAPACITOR] == 0.0
    w = sim.extremes.work.sum(axis=0)
    bal = drive_energy.balance(books, w[0], w[1])
    assert abs(bal["energy_balance_residual_J"]) <= 1e-6 * bal["energy_moved_J"]


def test_chopper_voltages_out_of_order_are_a_config_error():
    with pytest.raises(InputError, match=r"\[inverter\] chopperOffVoltage.*dcVoltage 560 V"):
        default_config().with_overrides({"inverter.dcLink": "chopper", "inverter.chopperOffVoltage": 660.0})
    with pytest.raises(InputError, match=r"\[inverter\] dcLink"):
        default_config().with_overrides({"inverter.dcLink": "battery"})


def test_an_undersized_chopper_trips_the_drives_on_dc_overvoltage():
    """A brake resistor for 2 % of the machines' power cannot take the lowering leg's
    regenerated power: the bus runs past [protection] dcOvervoltage and the run stops at
    that controller sample (a drive trip, `salacia.drives.protection`), with the bus's exact peak as the value."""
    from salacia.triton import DriveTrip

    cfg = default_config().with_overrides({
        "simulation.allowWaveOscillations": False, "sea.waveHeight": 0.0, "simulation.duration": 2.0,
        "simulation.legHandlingVelocity": 0.01, "simulation.setpointRampTime": 0.5, "inverter.dcLink": "chopper",
        "inverter.chopperPowerRatio": 0.02, "hull.hydrodynamics": "frequency"})
    sim = Simulation(build_model(cfg))
    with pytest.raises(DriveTrip) as info:
        sim.run(2.0, lambda t, o: None)
    trip = info.value.trip
    assert trip.kind == "dc_overvoltage" and trip.machine is None and trip.limit == 800.0
    assert trip.value > 800.0 and trip.value == sim.extremes.machine_peak[2]
    assert trip.t == pytest.approx(sim.extremes.machine_peak_t[2], abs=1e-12)
    assert "chopperPowerRatio" in trip.message
    with pytest.raises(InputError, match=r"\[protection\] dcOvervoltage"):
        default_config().with_overrides({"inverter.dcLink": "chopper", "protection.dcOvervoltage": 600.0})


def test_a_chopper_run_writes_the_bus_voltage_and_its_figure(tmp_path):
    """The solver's results.nc carries ``dc_link_voltage`` (V), summary.json the books and
    the bus's peak, and neptunus draws the ``dc_link`` figure for it."""
    import json

    from salacia import runner
    from salacia.post import neptunus
    from salacia.io import results

    cfg = default_config().with_overrides({
        "simulation.allowWaveOscillations": False, "sea.waveHeight": 0.0, "simulation.duration": 1.0,
        "simulation.legHandlingVelocity": 0.01, "simulation.setpointRampTime": 0.2, "inverter.dcLink": "chopper",
        "hull.hydrodynamics": "frequency"})
    res = runner.run_simulation(cfg, run_id="bus", output_dir=tmp_path, progress=False)
    assert res.complete
    summary = json.loads((tmp_path / "bus" / "summary.json").read_text())
    with results.open_results(tmp_path / "bus" / "results.nc") as ds:
        v = ds["dc_link_voltage"].values
        assert ds["dc_link_voltage"].attrs["units"] == "V"
    assert summary["peak_dc_link_voltage_V"] >= v.max() > cfg.inverter.dc_voltage
    assert abs(summary["energy_balance_residual_J"]) <= 1e-6 * summary["energy_moved_J"]
    figures, skipped = neptunus.build_figures([neptunus.load_run("bus", tmp_path)], ["dc_link"])
    assert [name for name, _ in figures] == ["dc_link"] and not skipped


def test_the_books_close_on_the_rk45_reference_path():
    """The reference driver books each sample from its RK45 end states, the rotor speed
    varying over the sample: the electrical balance still closes within 1e-6 of the energy
    moved (measured ≈ 5e-8 over 0.02 s)."""
    cfg = default_config().with_overrides({
        "simulation.allowWaveOscillations": False, "sea.waveHeight": 0.0, "simulation.integrator": "rk45",
        "simulation.legHandlingVelocity": 0.01, "simulation.setpointRampTime": 0.005, "inverter.dcLink": "chopper",
        "hull.hydrodynamics": "frequency"})
    sim = Simulation(build_model(cfg))
    last = {}
    sim.run(0.01, lambda t, o: last.__setitem__("books", o["_energy"]))
    w = sim.extremes.work.sum(axis=0)
    bal = drive_energy.balance(last["books"], w[0], w[1])
    assert bal["energy_moved_J"] > 0.0
    assert abs(bal["energy_balance_residual_J"]) <= 1e-6 * bal["energy_moved_J"]
