"""Legs as data: the [vessel] section, several legs on one hull, vessel-level
strategies and levelling, and the statics of a four-legged vessel against hand
calculations (docs/four-leg-wtiv.md)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from salacia.drives.control import controllers as control
from salacia.jackhouse import contacts as jacking
from salacia.config import InputError, default_config
from salacia.drives.control.kernels import levelling_correction
from salacia.geometrybuilder import build_model
from salacia.plant import RunOptions, leg_interface_at
from salacia.statics import static_equilibrium
from salacia.triton import Simulation

#: a four-legged test vessel: 100 m x 40 m box, legs 70 m x 24 m apart (coarse BEM
#: panels and the frequency-domain hull: the statics in still water do not depend on the
#: hull's radiation, and a Cummins hull of its own would cost this new hull a BEM sweep)
FOUR_LEGS = {"hull.length": 100.0, "hull.width": 40.0, "hull.mass": 12.0e6, "hull.panelSize": 5.0,
             "hull.hydrodynamics": "frequency",
             "vessel.legX": "35, 35, -35, -35", "vessel.legY": "12, -12, 12, -12",
             "sea.waveHeight": 0.0, "simulation.allowWaveOscillations": False}
A_HALF, B_HALF = 35.0, 12.0


@pytest.fixture(scope="module")
def four_leg_model():
    cfg = default_config().with_overrides(FOUR_LEGS)
    return cfg, build_model(cfg)


def _problems(overrides):
    with pytest.raises(InputError) as err:
        default_config().with_overrides(overrides)
    return {(s, k) for s, k, _, _ in err.value.problems}, str(err.value)


def test_vessel_config_errors_name_the_key():
    bad, text = _problems({"vessel.legX": "0, 20", "vessel.legY": "0"})
    assert ("vessel", "legY") in bad and "one y per leg" in text
    bad, text = _problems({"vessel.legX": "40", "vessel.legY": "0"})
    assert ("vessel", "legX") in bad and "footprint" in text
    bad, text = _problems({**FOUR_LEGS, "vessel.legY": "4, -4, 4, -4"})
    assert ("vessel", "legX") in bad and "overlap" in text
    bad, _ = _problems({**FOUR_LEGS, "vessel.detailLeg": 4})
    assert ("vessel", "detailLeg") in bad
    bad, _ = _problems({**FOUR_LEGS, "vessel.legClearances": "1, 2"})
    assert ("vessel", "legClearances") in bad
    bad, _ = _problems({"control.levellingGain": 0.1})
    assert ("control", "levellingGain") in bad
    bad, _ = _problems({"vessel.legX": "", "vessel.legY": ""})
    assert ("vessel", "legX") in bad
    # the hull carries every leg: four legs sink the thesis' 5000 t barge deeper
    cfg = default_config().with_overrides(FOUR_LEGS)
    assert cfg.n_legs == 4


def test_strategy_groups_on_four_legs():
    n_chords, n_levels, n_legs = 12, 3, 4
    n = 2 * n_chords * n_levels
    assert np.all(control.group_index("common_vessel", n_chords, n_levels, n_legs) == 0)
    leg_groups = control.group_index("common_leg", n_chords, n_levels, n_legs)
    np.testing.assert_array_equal(leg_groups, np.arange(n) // (n // n_legs))
    chord_groups = control.group_index("common_chord", n_chords, n_levels, n_legs)
    assert chord_groups.max() == n_chords - 1 and np.all(np.diff(chord_groups) >= 0)
    assert np.array_equal(control.group_index("individual", n_chords, n_levels, n_legs), np.arange(n))
    # one leg: common_vessel and common_leg are the same loop (the thesis' "common leg")
    assert np.array_equal(control.group_index("common_vessel", 3, 3, 1), control.group_index("common_leg", 3, 3, 1))


def test_levelling_correction_lowers_the_low_corners_legs_faster():
    leg_xy = np.array([[35.0, 12.0], [35.0, -12.0], [-35.0, 12.0], [-35.0, -12.0]])
    machine_leg = np.repeat(np.arange(4), 18)
    hull_q = np.zeros(6)
    hull_q[4] = 1e-3  # pitch: bow (x > 0) down by 35 mm
    dv = levelling_correction(hull_q, 0.01, 0.1, leg_xy, machine_leg)
    z = hull_q[2] + hull_q[3] * leg_xy[:, 1] - hull_q[4] * leg_xy[:, 0]
    np.testing.assert_allclose(dv[::18], -0.1 * (z - z.mean()), rtol=1e-12)
    assert dv[0] > 0.0 > dv[-1]  # the bow's legs (low corner) lower faster: it rises
    # limited to the setpoint (never reverses a leg) and off with gain 0
    assert np.max(np.abs(levelling_correction(100 * hull_q, 0.01, 0.1, leg_xy, machine_leg))) == 0.01
    assert not np.any(levelling_correction(hull_q, 0.01, 0.0, leg_xy, machine_leg))


def test_four_identical_legs_share_the_load_and_the_hull_floats_level(four_leg_model):
    """Symmetric layout, still water: equal leg loads to 1e-9, and the hull's static
    balance buoyancy = hull weight + the legs' weight on the pinions to 1e-9."""
    cfg, model = four_leg_model
    assert model.n_legs == 4
    np.testing.assert_allclose([lg.axis_xy for lg in model.legs], [[35, 12], [35, -12], [-35, 12], [-35, -12]])
    sim = Simulation(model.for_run(cfg.with_overrides({"simulation.duration": 0.02})))
    loads0 = np.array([np.sum(leg_interface_at(sim.y0, sim.layout, sim.P, k)[2]) for k in range(4)])
    np.testing.assert_allclose(loads0, loads0[0], rtol=1e-9)
    h = model.hull
    buoyancy = h.buoyancy_static[2]
    weights = cfg.hull.mass * cfg.sea.gravity + loads0.sum()
    assert abs(buoyancy - weights) <= 1e-9 * buoyancy
    # the legs' weight is what the pinions carry: each leg's W = m_leg g
    np.testing.assert_allclose(loads0, model.m_leg * cfg.sea.gravity, rtol=1e-9)
    # a short controlled lowering keeps them equal (every leg the same operations) and the
    # hull level
    outs = []
    sim.run(0.02, lambda t, o: outs.append(o))
    last = outs[-1]
    np.testing.assert_allclose(last["leg_load"], last["leg_load"][0], rtol=1e-9)
    assert np.max(np.abs(last["hull_rotation"][:2])) < 1e-12  # roll, pitch


def test_a_hull_moment_gives_non_opposing_leg_loads_as_the_frame_calculation(four_leg_model):
    """Thesis Figure 7.1 on four legs: preloaded on the seabed, a pitch or roll moment on
    the hull changes the legs' loads by ±M y_k k/(K_hull + Σ k y²) (rigid hull on four
    vertical leg springs, pinned spudcans; docs/four-leg-wtiv.md) and every leg stays in
    compression (non-opposing loads)."""
    cfg, _ = four_leg_model
    cfg = cfg.with_overrides({"leg.spudcanClearance": 0.0, "seabed.model": "memory", "seabed.origin": "global"})
    model = build_model(cfg)
    sim = Simulation(model.for_run(cfg), RunOptions(brake=True))
    pre = static_equilibrium(sim, [0, 0, -150e6, 0, 0, 0])
    np.testing.assert_allclose(pre.seabed_force[:, 2], pre.seabed_force[0, 2], rtol=1e-8)
    work_load = np.array([0, 0, -60e6, 0, 0, 0.0])
    work = static_equilibrium(sim, work_load, y_start=pre.y, history=pre.history, start_load=pre.hull_load)
    p_max = float(pre.penetration[0])
    # the hand calculation's leg spring: soil unloading K_V at p_max (memory law), jack
    # house (18 pinions, mesh and gearbox in series) and the three chords between the
    # lowest pinion and the spudcan, in series
    lg = model.legs[0]
    k_soil = float(np.interp(p_max, lg.seabed_params.curves.p_vertical, lg.seabed_params.k_v))
    k_jack = jacking.N_CHORDS * jacking.jacking_vertical_stiffness(lg.jacking_params)
    lp = lg.leg_params
    ea = lp.youngs_modulus * math.pi * (lp.chord_outer_radius ** 2 - lp.chord_inner_radius ** 2)
    length = float(np.min(lg.house.pinion_z0) - lg.geometry.nodes[lg.geometry.spudcan_node, 2])
    k_leg = 1.0 / (1.0 / k_soil + 1.0 / k_jack + length / (jacking.N_CHORDS * ea))
    M = 1.0e8
    for axis, arm, sign in ((4, A_HALF, np.array([1, 1, -1, -1])), (3, B_HALF, np.array([-1, 1, -1, 1]))):
        K_hull = model.hull.total_stiffness[axis, axis]
        share = 4 * k_leg * arm ** 2 / (K_hull + 4 * k_leg * arm ** 2)
        dF_hand = sign * share * M / (4 * arm)
        load = work_load.copy()
        load[axis] = M
        s = static_equilibrium(sim, load, y_start=work.y, history=pre.history, start_load=work.hull_load)
        dF = s.seabed_force[:, 2] - work.seabed_force[:, 2]
        assert np.all(s.seabed_force[:, 2] > 0.0)  # non-opposing: every leg still pushes down
        assert np.all(np.sign(dF) == sign)
        # pitch (lever 35 m) within 5 %; roll (lever 12 m) 5-12 % below: the legs also
        # carry the roll as frames (their bending into the spudcans' rotational
        # restraint), which a pinned-base hand calculation leaves out
        tol = 0.05 if axis == 4 else 0.12
        np.testing.assert_allclose(dF, dF_hand, rtol=tol)
        assert np.all(np.abs(dF) <= np.abs(dF_hand) * 1.01)


def test_levelling_filter_is_a_first_order_lowpass_of_roll_and_pitch():
    """The inclinometer filter (`filtered_attitude`): a step of the hull's pitch reaches
    1 − exp(−t/τ) of it after t (exact for the held input), and α = 1 passes it through."""
    from salacia.drives.control.kernels import filtered_attitude

    T_s, tau = 1e-3, 2.0
    alpha = 1.0 - math.exp(-T_s / tau)
    att = np.zeros(2)
    hull_q = np.zeros(6)
    hull_q[4] = 0.01
    for _ in range(int(round(1.0 / T_s))):  # 1 s
        q_f = filtered_attitude(att, hull_q, alpha)
    np.testing.assert_allclose(q_f[4], 0.01 * (1.0 - math.exp(-1.0 / tau)), rtol=1e-9)
    assert q_f[3] == 0.0 and q_f[2] == 0.0
    np.testing.assert_allclose(filtered_attitude(np.zeros(2), hull_q, 1.0)[4], 0.01, rtol=0, atol=0)
