"""Drivetrain losses: the machine's shaft loss torque that its data-sheet
fit assumes, and the gearbox's tooth friction (efficiency η_g)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from salacia.jackhouse import contacts as jacking
from salacia.drives import machine
from salacia.config import default_config
from salacia.geometrybuilder import build_model
from salacia.triton import Simulation


def test_the_default_machine_draws_its_data_sheet_efficiency_at_the_rated_point():
    """With the loss torque on the shaft (2 % of T_n) the equivalent circuit at the slip
    that delivers rated shaft torque has the data sheet's efficiency within 0.5 %."""
    cfg = default_config()
    mp = machine.MachineParameters.from_config(cfg)
    mc = cfg.machine
    t_n = mc.rated_power / (mc.rated_speed * math.pi / 30.0)
    assert mp.loss_torque == pytest.approx(mc.loss_torque_ratio * t_n, rel=1e-12)

    def shaft(s):
        ss = machine.steady_state(mp, mc.rated_voltage, mc.rated_frequency, s)
        return float(ss.torque) - mp.loss_torque

    s_n = brentq(lambda s: shaft(s) - t_n, 1e-4, 0.2)
    ss = machine.steady_state(mp, mc.rated_voltage, mc.rated_frequency, s_n)
    efficiency = t_n * float(ss.omega_m) / float(ss.input_power)
    assert efficiency == pytest.approx(mc.efficiency, rel=5e-3)
    # without the loss torque the same circuit would claim a higher efficiency
    assert float(ss.torque) * float(ss.omega_m) / float(ss.input_power) > efficiency
    # the shaft loss opposes the rotation and fades through standstill
    tau = machine.shaft_loss_torque(np.array([-90.0, 0.0, 90.0]), mp.loss_torque, machine.LOSS_SMOOTHING_SPEED)
    np.testing.assert_allclose(tau, [mp.loss_torque, 0.0, -mp.loss_torque], rtol=1e-9)


@pytest.mark.parametrize("eta", [0.9, 0.95])
def test_gear_friction_needs_eta_times_the_holding_torque_to_lower(eta):
    """At steady speed the pinion balance τ_g + τ_mesh + τ_friction = 0 gives the gearbox
    torque η_g τ_hold lowering (the load overhauls the drive) and (2 − η_g) τ_hold raising."""
    tau_mesh = np.array([1.4e5, 1.4e5])  # the rack holds the leg up through the pinion [N m]
    w = 100 * jacking.GEAR_FRICTION_SMOOTHING_SPEED
    for omega_p, factor in ((w, eta), (-w, 2.0 - eta)):
        fric = jacking.gear_friction_torque(tau_mesh, np.full(2, omega_p), eta,
                                            jacking.GEAR_FRICTION_SMOOTHING_SPEED)
        tau_g = -(tau_mesh + fric)
        np.testing.assert_allclose(np.abs(tau_g), factor * tau_mesh, rtol=1e-9)
    assert not np.any(jacking.gear_friction_torque(tau_mesh, np.zeros(2), eta, 1e-3))


@pytest.fixture(scope="module")
def still_water_lowering():
    """Mean machine torque over 7-10 s of steady lowering in still water, for η_g = 1 and 0.9."""
    base = {"simulation.allowWaveOscillations": False, "sea.waveHeight": 0.0, "simulation.duration": 10.0}
    out = {}
    for eta in (1.0, 0.9):
        cfg = default_config().with_overrides({**base, "jacking.gearEfficiency": eta})
        model = build_model(cfg)
        sim = Simulation(model.for_run(cfg))
        taus = []
        sim.run(10.0, lambda t, o: taus.append(np.mean(o["machine_torque"])) if t >= 7.0 else None)
        out[eta] = (float(np.mean(taus)), model)
    return out


def test_lowering_torque_carries_the_gear_friction_and_the_shaft_loss(still_water_lowering):
    """The coupled run: the machines' mean torque while lowering at 0.6 m/min is η_g τ_g0/n_g
    + T_loss (τ_g0 < 0 the hanging gearbox torque, T_loss the shaft loss, which helps the
    brake-like lowering), within 2 % of the holding torque (DTC ripple, the leg's vibration)."""
    tau_1, model = still_water_lowering[1.0]
    tau_09, _ = still_water_lowering[0.9]
    jp = model.jacking_params
    tau_hold = -jp.r_pinion * model.hanging.F_pinion / jp.n_gear
    t_loss = model.machine.loss_torque
    assert tau_1 == pytest.approx(tau_hold + t_loss, abs=0.02 * abs(tau_hold))
    assert tau_09 == pytest.approx(0.9 * tau_hold + t_loss, abs=0.02 * abs(tau_hold))
    assert abs(tau_09) < abs(tau_1)
