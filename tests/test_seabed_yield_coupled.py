"""The yield-surface seabed (`salacia.seabed.yield_surface`) coupled into the vessel: the
plant's spudcan reaction is the kernel's at the tip, and a preloaded leg
standing on it follows the hardening law V = V_c(w_p), w = w_p + V/K_V(w_p) (K_V of the
contact diameter D(w_p) of the conical underside)."""

from __future__ import annotations

import numpy as np
import pytest

from salacia.config import default_config
from salacia.geometrybuilder import build_model
from salacia.plant import RunOptions, spudcan_reaction, observed_leg_state
from salacia.seabed.yield_surface import YH_WP, yield_surface_reaction
from salacia.statics import static_equilibrium
from salacia.triton import Simulation


@pytest.fixture(scope="module")
def standing_leg():
    cfg = default_config().with_overrides({
        "seabed.model": "yield_surface", "leg.spudcanClearance": 0.0, "sea.waveHeight": 0.0,
        "simulation.allowWaveOscillations": False})
    model = build_model(cfg)
    return cfg, model, Simulation(model.for_run(cfg), RunOptions(brake=True))


def test_plant_reaction_is_the_kernel_at_the_tip(standing_leg):
    _, model, sim = standing_leg
    la = sim.P.legs[0]
    assert la.yield_on
    lb = sim.layout.leg_blocks(0)
    q, v = observed_leg_state(sim.y0[lb["leg_x"]], sim.y0[lb["leg_v"]], la)
    s = la.spud6
    q[s + 2] -= 0.05  # 5 cm into the seabed, tilted and shifted
    q[s + 3], q[s + 4], q[s], q[s + 1] = 2e-4, -1e-4, 3e-3, -2e-3
    hist = np.zeros(6)
    F, M, pen = spudcan_reaction(q, v, hist, la)
    arm = 0.5 * model.leg_params.spudcan_height
    w = -(la.z_tip_ref + q[s + 2])
    V, Hx, Hy, Mx, My = yield_surface_reaction(w, q[s] - arm * q[s + 4], q[s + 1] + arm * q[s + 3], q[s + 3],
                                               q[s + 4], hist, model.seabed_params.yield_arrays())
    np.testing.assert_allclose(F, [Hx, Hy, V], rtol=1e-12)
    np.testing.assert_allclose(M, [Mx + arm * Hy, My - arm * Hx], rtol=1e-12)
    assert V > 0.0 and pen == pytest.approx(w)


def test_a_preloaded_leg_follows_the_hardening_law(standing_leg):
    """Push the hull down by 20 MN onto the standing leg: the seabed carries V with the
    spudcan at w = w_p + V/K_V(w_p) and V = V_c(w_p) (the virgin penetration curve) to 1e-6
    (the Newton tolerance on the accelerations); unloading to 15 MN is elastic: w_p stays."""
    _, model, sim = standing_leg
    ys = model.seabed_params.yield_surface
    pre = static_equilibrium(sim, [0, 0, -20e6, 0, 0, 0])
    V = pre.seabed_force[0, 2]
    w_p = pre.history[0, YH_WP]
    assert V > 5e6
    np.testing.assert_allclose(V, np.interp(w_p, ys.p_vertical, ys.v_vertical), rtol=1e-6)
    k_v = ys.stiffness(w_p)[0]   # K_V of the contact diameter D(w_p) (on the cone here)
    assert w_p < ys.cone_height and k_v < ys.k_v
    np.testing.assert_allclose(pre.penetration[0], w_p + V / k_v, rtol=1e-6)
    un = static_equilibrium(sim, [0, 0, -15e6, 0, 0, 0], y_start=pre.y, history=pre.history,
                            start_load=pre.hull_load)
    assert 0.0 < un.seabed_force[0, 2] < V
    assert un.history[0, YH_WP] == pytest.approx(w_p, rel=1e-12)
    np.testing.assert_allclose(un.penetration[0], w_p + un.seabed_force[0, 2] / k_v, rtol=1e-6)


def test_plant_reaction_includes_the_radiation_dashpot():
    """``[seabed] radiationDamping = lysmer``: the plant's vertical reaction is the damped
    kernel's, V_s + c_V(w_p) ẇ inside the surface (c_V of the contact diameter D(w_p)),
    with ẇ = −(the spudcan node's vertical velocity) (`seabed_yield.yield_surface_reaction_damped`,
    LegArrays ``yield_surface.c_v``)."""
    cfg = default_config().with_overrides({
        "seabed.model": "yield_surface", "seabed.radiationDamping": "lysmer",
        "leg.spudcanClearance": 0.0, "sea.waveHeight": 0.0, "simulation.allowWaveOscillations": False})
    model = build_model(cfg)
    sim = Simulation(model.for_run(cfg), RunOptions(brake=True))
    la = sim.P.legs[0]
    ys = model.seabed_params.yield_surface
    assert la.yield_surface.c_v == ys.c_v > 0.0
    lb = sim.layout.leg_blocks(0)
    q, v = observed_leg_state(sim.y0[lb["leg_x"]], sim.y0[lb["leg_v"]], la)
    s = la.spud6
    hist = np.zeros(6)
    hist[YH_WP] = 0.5                       # a crater 0.5 m deep, the spudcan 2 mm into it
    q[s + 2] = -(la.z_tip_ref + 0.502)
    v[s + 2] = 0.0
    F0, _, _ = spudcan_reaction(q, v, hist, la)
    v[s + 2] = -0.3                         # moving down into the soil at 0.3 m/s
    F1, _, pen = spudcan_reaction(q, v, hist, la)
    assert F0[2] == pytest.approx(ys.stiffness(0.5)[0] * 0.002, rel=1e-9)
    assert F1[2] - F0[2] == pytest.approx(ys.dashpot(0.5) * 0.3, rel=1e-9)
    assert pen == pytest.approx(0.502)
    v[s + 2] = 0.3                          # moving up faster than the spring unloads: no tension
    F2, _, _ = spudcan_reaction(q, v, hist, la)
    # (down to the surface's lower edge at the tiny lateral load of the hanging state)
    assert 0.0 <= F2[2] < 1e-9 * F0[2]
