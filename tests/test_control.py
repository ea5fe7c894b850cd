"""Validation of the jacking drive control (docs/theory/control.md).

References: the Takahashi–Noguchi switching table as published (Takahashi & Noguchi
1986, Table I; Buja & Kazmierkowski 2004, Table 1), written out here independently of
the code; the geometry of the voltage hexagon (each chosen vector must move the stator
flux radially and tangentially as demanded, anywhere in its sector); the equivalent
circuit of `salacia.drives.machine.steady_state` for the open-loop V/Hz slip; the closed-loop
poles of the PI-on-inertia design; and exact discrete-time closed forms for the ramp and
the PI.  The plant in the closed-loop checks is the exact zero-order-hold flux step of
`salacia.drives.machine.flux_zoh_step` with the controller sampled at f_s.
"""

import math
from dataclasses import replace

import numpy as np
import pytest

from salacia.drives.control import controllers as control
from salacia.drives.control import kernels as control_kernels
from salacia.config import InputError, default_config
from salacia.drives.control.controllers import (
    ControlParameters,
    Measurement,
    SetpointRamp,
    build_controller,
    group_index,
)
from salacia.drives.control.kernels import (
    pi_kernel,
    sector_of,
    setpoint_ramp,
    switching_kernel,
    switching_tables,
    takahashi_table,
)
from salacia.drives.inverter import SWITCHING_STATES, switching_voltages_ab
from salacia.geometrybuilder import drive_plant
from salacia.drives.machine import MachineParameters, currents, flux_zoh_step, steady_state, torque

V_DC = 560.0


def _config(**overrides):
    base = {"simulation.setpointRampTime": 0.0}
    base.update(overrides)
    return default_config().with_overrides(base)


def _controller(cfg, n_chords=1, n_levels=1):
    plant = replace(drive_plant(cfg), n_chords=n_chords, n_levels=n_levels)
    ctl = build_controller(ControlParameters.from_config(cfg), plant)
    return ctl, plant.machine


def _tables():
    bits = np.asarray(SWITCHING_STATES, dtype=np.int64)
    active_state, zero_low, zero_high, unit = switching_tables(bits, switching_voltages_ab(V_DC))
    return bits, active_state, zero_low, zero_high, unit


# --------------------------------------------------------------------------- switching table

# Published table, sectors S1..S6 (S1 = -30°..30°), vectors V1..V6 at 0°, 60°, ..., 300°,
# 0 = zero vector.  Rows: (flux ↑, torque ↑), (↑, =), (↑, ↓), (↓, ↑), (↓, =), (↓, ↓).
_TAKAHASHI_PUBLISHED = {
    (+1, +1): (2, 3, 4, 5, 6, 1),
    (+1, 0): (0, 0, 0, 0, 0, 0),
    (+1, -1): (6, 1, 2, 3, 4, 5),
    (-1, +1): (3, 4, 5, 6, 1, 2),
    (-1, 0): (0, 0, 0, 0, 0, 0),
    (-1, -1): (5, 6, 1, 2, 3, 4),
}


def test_takahashi_table_matches_the_published_table_in_every_sector():
    # Reference: Takahashi & Noguchi (1986) Table I / Buja & Kazmierkowski (2004) Table 1
    table = takahashi_table()
    assert table.shape == (6, 2, 3)
    for (d_lambda, d_tau), row in _TAKAHASHI_PUBLISHED.items():
        for sector in range(6):
            got = table[sector, (1 - d_lambda) // 2, 1 - d_tau]
            expected = row[sector] - 1 if row[sector] else -1   # code: vector j at j·60°, -1 zero
            assert got == expected, (sector, d_lambda, d_tau, got, expected)


def test_switching_kernel_picks_the_published_states_with_the_inverter_bits():
    # Reference: the published table through the inverter's V0..V7 (V1 = 100 at 0°)
    bits, active_state, zero_low, zero_high, unit = _tables()
    table_flat = takahashi_table().reshape(-1)
    for (d_lambda, d_tau), row in _TAKAHASHI_PUBLISHED.items():
        for sector in range(6):
            prev = np.array([[1, 0, 0]])      # V1: one leg high, so the zero vector is V0
            state, _, _ = switching_kernel(np.array([sector]), np.array([d_lambda]), np.array([d_tau]), prev,
                                           table_flat, active_state, bits, zero_low, zero_high)
            assert state[0] == (row[sector] if row[sector] else 0)


def test_chosen_vector_moves_flux_as_demanded_anywhere_in_the_sector():
    # Reference: dλ_s/dt ≈ u_s (eq. 4.3a, R_s drop neglected): the radial component of u
    # must have the sign of the flux demand and λ × u the sign of the torque demand (the
    # stator flux advancing raises the load angle at positive speed), for flux angles
    # across the whole sector (±29° around its centre), and zero voltage for d_τ = 0.
    bits, active_state, zero_low, zero_high, unit = _tables()
    table_flat = takahashi_table().reshape(-1)
    angles = np.radians(np.concatenate([60.0 * k + np.linspace(-29.0, 29.0, 13) for k in range(6)]))
    lam = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    n = angles.size
    sector = sector_of(lam)
    np.testing.assert_array_equal(sector, np.repeat(np.arange(6), 13))
    for d_lambda in (+1, -1):
        for d_tau in (+1, 0, -1):
            state, _, _ = switching_kernel(sector, np.full(n, d_lambda), np.full(n, d_tau),
                                           np.zeros((n, 3), np.int64), table_flat, active_state, bits,
                                           zero_low, zero_high)
            u = unit[state]
            radial = lam[:, 0] * u[:, 0] + lam[:, 1] * u[:, 1]
            tangential = lam[:, 0] * u[:, 1] - lam[:, 1] * u[:, 0]
            if d_tau == 0:
                assert np.all(np.hypot(u[:, 0], u[:, 1]) == 0.0)
                continue
            # active vectors are 60° or 120° from the sector centre: |cos| ≥ cos(89°) at ±29°
            assert np.all(np.sign(radial) == d_lambda), (d_lambda, d_tau)
            assert np.all(np.sign(tangential) == d_tau), (d_lambda, d_tau)


def test_zero_vector_is_the_one_reached_with_fewest_leg_transitions():
    # Reference: from an active state with one (two) legs high, V0 = 000 (V7 = 111) is one
    # transition away and the other zero vector two; from a zero state, no transition
    bits, active_state, zero_low, zero_high, unit = _tables()
    table_flat = takahashi_table().reshape(-1)
    prev = bits.copy()
    n = prev.shape[0]
    state, new_bits, n_switched = switching_kernel(np.zeros(n, np.int64), np.ones(n, np.int64),
                                                   np.zeros(n, np.int64), prev, table_flat, active_state,
                                                   bits, zero_low, zero_high)
    assert np.all(new_bits.sum(axis=1) % 3 == 0)            # a zero vector each time
    expected = np.minimum(prev.sum(axis=1), 3 - prev.sum(axis=1))
    np.testing.assert_array_equal(n_switched, expected)
    assert n_switched.max() == 1


def test_sector_boundaries_at_odd_multiples_of_30_degrees():
    # Reference: sector k is centred on the active vector at k·60° (Takahashi's S_{k+1})
    eps = 1e-9
    for k in range(6):
        for offset, expected in ((-30.0 + 1e-6, k), (30.0 - 1e-6, k), (0.0, k), (30.0 + 1e-6, (k + 1) % 6)):
            a = math.radians(60.0 * k + offset)
            assert sector_of(np.array([[math.cos(a), math.sin(a)]]))[0] == expected, (k, offset)
    assert eps > 0.0


# --------------------------------------------------------------------------- DTC on one machine


def _dtc_torque_run(tau_1_ratio, tau_2_ratio, t_step, t_end, v_leg=0.01):
    """DTC inner loop at a held rotor speed (the speed reference), ZOH plant at f_s."""
    cfg = _config(**{"control.strategy": "individual", "simulation.legHandlingVelocity": v_leg})
    ctl, mp = _controller(cfg)
    d = ctl.design
    T_s = ctl.T_s
    tau_1, tau_2 = tau_1_ratio * d.tau_rated, tau_2_ratio * d.tau_rated
    init = ctl.initial_command(0.0, np.full(2, tau_1), V_DC)
    omega_m = init.omega_m.copy()
    lam_s, lam_r, cmd = init.lambda_s_ab, init.lambda_r_ab, init.command
    n_steps = int(round(t_end / T_s))
    t = np.arange(1, n_steps + 1) * T_s
    tau = np.empty(n_steps)
    lam_mag = np.empty(n_steps)
    i_mag = np.empty(n_steps)
    tau_ref = np.where(t < t_step, tau_1, tau_2)
    for k in range(n_steps):
        lam_s, lam_r = flux_zoh_step(lam_s, lam_r, cmd.u0_s_ab, cmd.omega_u, omega_m, T_s, *mp.kernel_args())
        i_s, _ = currents(lam_s, lam_r, mp.L_s, mp.L_r, mp.L_m)
        tau[k] = torque(lam_s, i_s, mp.pole_pairs)[0]
        lam_mag[k] = math.hypot(lam_s[0, 0], lam_s[0, 1])
        i_mag[k] = math.hypot(i_s[0, 0], i_s[0, 1])
        cmd = ctl.sample_torque(t[k], Measurement(omega_m, i_s, V_DC), tau_ref[k])
    return ctl, mp, t, tau, tau_ref, lam_mag, i_mag


@pytest.mark.parametrize("v_leg", [0.01, -0.01, 0.001])     # lowering, hoisting, creep (rotor 93, -93, 9 rad/s)
def test_dtc_mean_torque_tracks_a_torque_step_at_held_speed(v_leg):
    # Reference: the three-level comparator holds the torque estimate within ±band/2 of
    # the reference (plus the sampling overshoot), so the mean torque over a window must
    # be within band/2 of the setpoint.  Measured (default machine, 25 kHz, band 17.7 N m):
    # -7.9 N m at +93 rad/s, +7.4 at -93, -1.9 at +9: the ripple sits on one side of τ*
    # (zero vector between τ* and τ* ∓ band/2); the speed PI's integral absorbs the bias
    ctl, mp, t, tau, tau_ref, _, _ = _dtc_torque_run(0.5, 1.0, t_step=0.05, t_end=0.12, v_leg=v_leg)
    d = ctl.design
    before = (t > 0.02) & (t < 0.05)
    after = (t > 0.06) & (t <= 0.12)
    err_before = tau[before].mean() - 0.5 * d.tau_rated
    err_after = tau[after].mean() - d.tau_rated
    assert abs(err_before) < 0.5 * d.tau_band, err_before
    assert abs(err_after) < 0.5 * d.tau_band, err_after
    # DTC's torque response is a few samples: 0.5 τ_n → τ_n within 2 ms (measured 0.2-0.8 ms)
    reached = t[(t >= 0.05) & (tau >= d.tau_rated - 0.5 * d.tau_band)][0]
    assert reached - 0.05 < 2e-3, reached - 0.05


def test_dtc_flux_magnitude_stays_within_band_plus_one_sample():
    # Reference: the two-level comparator switches at λ* ± band/2; between two samples the
    # flux moves at most (|u_active| + R_s |i|) T_s (eq. 4.3a), |u_active| = 2/3 v_DC
    ctl, mp, t, tau, tau_ref, lam_mag, i_mag = _dtc_torque_run(0.5, 1.0, t_step=0.05, t_end=0.12)
    d = ctl.design
    one_sample = (2.0 / 3.0 * V_DC + mp.R_s * i_mag.max()) * ctl.T_s
    lo = d.lambda_ref - 0.5 * d.lambda_band - one_sample
    hi = d.lambda_ref + 0.5 * d.lambda_band + one_sample
    assert lam_mag.min() > lo and lam_mag.max() < hi, (lam_mag.min(), lam_mag.max(), lo, hi)
    # and the comparator is active: the flux visits both halves of the band
    assert lam_mag.min() < d.lambda_ref < lam_mag.max()


# --------------------------------------------------------------------------- V/Hz with mechanics


def _vhz_run(law, tau_load_0, tau_load_1, t_step, t_end, f_s=2000.0, substeps=4):
    """Machines on the controller's inertia J_eq with a load step; ZOH plant at f_s."""
    cfg = _config(**{"control.strategy": "individual", "control.law": law,
                     "control.samplingFrequency": f_s})
    ctl, mp = _controller(cfg)
    J = ctl.design.J_eq
    T_s = ctl.T_s
    h = T_s / substeps
    init = ctl.initial_command(0.0, np.full(2, tau_load_0), V_DC)
    omega_m = init.omega_m.copy()
    lam_s, lam_r, cmd = init.lambda_s_ab, init.lambda_r_ab, init.command
    n_steps = int(round(t_end / T_s))
    t = np.arange(1, n_steps + 1) * T_s
    speed = np.empty(n_steps)
    tau_m = np.empty(n_steps)
    for k in range(n_steps):
        tau_load = tau_load_0 if (k * T_s) < t_step else tau_load_1
        u0 = cmd.u0_s_ab
        rot = np.exp(1j * cmd.omega_u * h)
        for _ in range(substeps):
            i_s, _ = currents(lam_s, lam_r, mp.L_s, mp.L_r, mp.L_m)
            tau_e = torque(lam_s, i_s, mp.pole_pairs)
            lam_s, lam_r = flux_zoh_step(lam_s, lam_r, u0, cmd.omega_u, omega_m, h, *mp.kernel_args())
            z = (u0[:, 0] + 1j * u0[:, 1]) * rot
            u0 = np.stack([z.real, z.imag], axis=1)
            omega_m = omega_m + h * (tau_e - tau_load) / J
        i_s, _ = currents(lam_s, lam_r, mp.L_s, mp.L_r, mp.L_m)
        speed[k] = omega_m[0]
        tau_m[k] = torque(lam_s, i_s, mp.pole_pairs)[0]
        cmd = ctl.sample(t[k], Measurement(omega_m.copy(), i_s, V_DC))
    return ctl, mp, t, speed, tau_m, cmd


def test_vhz_closed_returns_to_speed_setpoint_after_load_step():
    # Reference: the speed PI has an integrator, so the steady-state speed error after a
    # load step is zero; 1e-5 relative allows the residual of the critically damped
    # double pole at -α_s (2 Hz) after 2.5 s (e^{-α t}(1 + α t) ~ 1e-12 of the dip)
    tau_load = 0.85 * 354.87
    ctl, mp, t, speed, tau_m, cmd = _vhz_run("vhz_closed", 0.0, tau_load, t_step=0.2, t_end=2.7)
    w_ref = ctl.omega_m_ref(ctl.params.setpoint(0.0))
    assert abs(speed[t < 0.2] - w_ref).max() < 1e-9 * w_ref          # steady initial state
    dip = w_ref - speed.min()
    assert dip > 0.05 * w_ref                                          # the load step is felt
    assert abs(speed[-1] - w_ref) < 1e-5 * w_ref, (speed[-1], w_ref)
    assert abs(tau_m[-1] - tau_load) < 1e-4 * tau_load, tau_m[-1]
    # the PI output is a slip frequency ω_sl = y/K_slip; at the commanded voltage and
    # frequency the equivalent circuit (salacia.drives.machine.steady_state) must give the load
    # torque at that slip (1e-4: the residual speed error above)
    omega_e = cmd.omega_e[0]
    slip = cmd.tau_ref[0] / ctl.design.K_slip / omega_e
    v_ll_rms = math.hypot(cmd.u0_s_ab[0, 0], cmd.u0_s_ab[0, 1]) * math.sqrt(1.5)
    tau_circuit = steady_state(mp, v_ll_rms, omega_e / (2.0 * math.pi), slip).torque
    assert abs(tau_circuit - tau_load) < 1e-4 * tau_load, tau_circuit


def test_vhz_open_settles_at_the_equivalent_circuit_slip():
    # Reference: salacia.drives.machine.steady_state at the commanded voltage and frequency; the
    # dynamic model must settle to the slip where the circuit torque equals the load.
    # 1e-4 relative: the light electromechanical damping leaves ~1e-6 after 1.5 s
    from scipy.optimize import brentq

    tau_load = 300.0
    ctl, mp, t, speed, tau_m, cmd = _vhz_run("vhz_open", 0.0, tau_load, t_step=0.1, t_end=1.6)
    omega_e = cmd.omega_e[0]
    amp = math.hypot(cmd.u0_s_ab[0, 0], cmd.u0_s_ab[0, 1])
    v_ll_rms = amp * math.sqrt(1.5)                   # amplitude-invariant: |u| = phase peak
    f_e = omega_e / (2.0 * math.pi)
    slip_circuit = brentq(lambda s: steady_state(mp, v_ll_rms, f_e, s).torque - tau_load, 1e-6, 0.2)
    slip_sim = 1.0 - mp.pole_pairs * speed[-1] / omega_e
    assert abs(slip_sim / slip_circuit - 1.0) < 1e-4, (slip_sim, slip_circuit)
    # frequency from the setpoint only: ω_e = p/2 n_g v*/r_p
    cfg = _config()
    assert omega_e == pytest.approx(mp.pole_pairs * cfg.jacking.gear_ratio * cfg.simulation.leg_handling_velocity
                                    / cfg.jacking.pitch_radius, rel=1e-12)


# --------------------------------------------------------------------------- initial state


@pytest.mark.parametrize("law", ["vhz_open", "vhz_closed", "dtc"])
@pytest.mark.parametrize("tau_ratio", [0.0, 0.6, -0.6])
def test_initial_command_is_a_steady_state_with_the_requested_torque(law, tau_ratio):
    # Reference: torque of the returned plant state (eq. 4.5 from eq. 4.4) equals the
    # request to 1e-9 of rated (bisection to machine precision); for V/Hz the held
    # sinusoidal voltage keeps it there (exact ZOH step over 5 ms)
    ctl, mp = _controller(_config(**{"control.strategy": "common_leg", "control.law": law}))
    tau_0 = tau_ratio * ctl.design.tau_rated
    init = ctl.initial_command(0.0, np.full(2, tau_0), V_DC)
    i_s, _ = currents(init.lambda_s_ab, init.lambda_r_ab, mp.L_s, mp.L_r, mp.L_m)
    np.testing.assert_allclose(torque(init.lambda_s_ab, i_s, mp.pole_pairs), tau_0, atol=1e-9 * ctl.design.tau_rated)
    np.testing.assert_allclose(init.i_s_ab, i_s, rtol=1e-9, atol=1e-9)
    if law != "dtc":
        ls, lr = flux_zoh_step(init.lambda_s_ab, init.lambda_r_ab, init.command.u0_s_ab, init.command.omega_u,
                               init.omega_m, 5e-3, *mp.kernel_args())
        i5, _ = currents(ls, lr, mp.L_s, mp.L_r, mp.L_m)
        np.testing.assert_allclose(torque(ls, i5, mp.pole_pairs), tau_0, atol=1e-9 * ctl.design.tau_rated)


def test_controller_phasors_agree_with_machine_steady_state():
    # Reference: salacia.drives.machine.steady_state (its own T-circuit code): torque and rms
    # current agree to 1e-10 relative
    ctl, mp = _controller(_config())
    ma = control.ControllerMachineModel.from_parameters(mp, 4)
    slip = np.array([0.002, 0.01, 0.05, 0.3])
    f_e = 37.0
    v_ll = 280.0
    w_e = np.full(4, 2.0 * math.pi * f_e)
    u = np.full(4, v_ll * math.sqrt(2.0 / 3.0) + 0j)
    i_s, _, _, _, tau = control._phasors(u, w_e, slip * w_e, ma)
    ss = steady_state(mp, v_ll, f_e, slip)
    np.testing.assert_allclose(tau, ss.torque, rtol=1e-10)
    np.testing.assert_allclose(np.abs(i_s) / math.sqrt(2.0), ss.stator_current, rtol=1e-10)


# --------------------------------------------------------------------------- strategies


def _group_setpoints(law, strategy, omega_m, tau_m0=0.0):
    cfg = _config(**{"control.law": law, "control.strategy": strategy})
    ctl, mp = _controller(cfg, n_chords=3, n_levels=3)
    init = ctl.initial_command(0.0, np.full(18, tau_m0), V_DC)
    cmd = ctl.sample(ctl.T_s, Measurement(omega_m, init.i_s_ab, V_DC))
    return ctl, cmd


@pytest.mark.parametrize("law", ["dtc", "vhz_closed"])
@pytest.mark.parametrize("strategy, n_distinct", [("common_leg", 1), ("common_chord", 3), ("individual", 18)])
def test_strategy_gives_one_setpoint_per_group(law, strategy, n_distinct):
    # Reference: docs/theory/control.md — one speed loop on the group-mean speed; machine
    # m = (chord·n_levels + level)·2 + side; the setpoint is the PI of (ω* − group mean),
    # computed here by an explicit loop over groups (tolerance: rounding, 1e-12 relative)
    rng = np.random.default_rng(5)
    w_ref = 3250.0 * 0.01 / 0.35
    omega_m = w_ref * (1.0 + 0.01 * rng.standard_normal(18))      # machines at different loads
    ctl, cmd = _group_setpoints(law, strategy, omega_m)
    y = cmd.tau_ref
    assert len(np.unique(np.round(y, 9))) == n_distinct
    d = ctl.design
    chord = np.arange(18) // 6
    for m in range(18):
        if strategy == "common_leg":
            members = np.arange(18)
        elif strategy == "common_chord":
            members = np.flatnonzero(chord == chord[m])
        else:
            members = np.array([m])
        e = w_ref - omega_m[members].mean()
        expected = d.k_p * e + d.k_i * ctl.T_s * e
        assert y[m] == pytest.approx(expected, rel=1e-12, abs=1e-12 * d.tau_rated), (m, y[m], expected)
    if law == "vhz_closed":
        # ω_e = p/2 ω̄_group + ω_sl: equal within a group
        assert len(np.unique(np.round(cmd.omega_e, 9))) == n_distinct


def test_group_index_layout():
    # Reference: architecture.md flattened pinion index, chord = m // (2 n_levels)
    np.testing.assert_array_equal(group_index("common_chord", 3, 2), np.repeat([0, 1, 2], 4))
    np.testing.assert_array_equal(group_index("individual", 3, 2), np.arange(12))
    np.testing.assert_array_equal(group_index("common_leg", 3, 2), np.zeros(12))
    np.testing.assert_array_equal(group_index("single_inverter", 3, 2), np.zeros(12))


def test_single_inverter_vhz_gives_identical_voltages():
    # Reference: one inverter in parallel on all machines (docs/theory/control.md): one voltage
    rng = np.random.default_rng(2)
    ctl, cmd = _group_setpoints("vhz_closed", "single_inverter", 92.857 * (1 + 0.01 * rng.standard_normal(18)))
    assert cmd.shared_inverter
    assert np.all(cmd.u0_s_ab == cmd.u0_s_ab[0]) and np.all(cmd.omega_u == cmd.omega_u[0])


def test_single_inverter_with_dtc_is_a_config_error():
    # Reference: docs/theory/control.md — single_inverter is V/Hz only
    with pytest.raises(InputError, match="single_inverter"):
        default_config().with_overrides({"control.strategy": "single_inverter", "control.law": "dtc"})
    with pytest.raises(ValueError, match="single_inverter"):
        ControlParameters(law="dtc", strategy="single_inverter")


# --------------------------------------------------------------------------- setpoint and PI


def test_setpoint_ramp_is_linear_then_constant():
    # Reference: v*(t) = v_set min(t/t_ramp, 1), exact
    ramp = SetpointRamp(0.01, 5.0)
    assert ramp(-1.0) == 0.0 and ramp(0.0) == 0.0
    assert ramp(2.5) == pytest.approx(0.005, rel=1e-15)
    assert ramp(5.0) == 0.01 and ramp(300.0) == 0.01
    assert setpoint_ramp(0.0, 0.01, 0.0) == 0.01 and setpoint_ramp(-1.0, -0.01, 0.0) == -0.01
    with pytest.raises(ValueError):
        SetpointRamp(0.01, -1.0)


def test_controller_follows_the_setpoint_ramp():
    # Reference: ω_m* = n_g v*(t)/r_p (gearbox and pinion kinematics), exact
    cfg = default_config()          # ramp 5 s
    ctl, mp = _controller(cfg)
    init = ctl.initial_command(0.0, np.zeros(2), V_DC)
    cmd = ctl.sample(2.5, Measurement(init.omega_m, init.i_s_ab, V_DC))
    assert cmd.leg_speed_setpoint == pytest.approx(0.005, rel=1e-15)
    assert cmd.omega_m_ref[0] == pytest.approx(3250.0 * 0.005 / 0.35, rel=1e-14)
    cmd = ctl.sample(2.5 + ctl.T_s, Measurement(init.omega_m, init.i_s_ab, V_DC, leg_speed_setpoint=-0.004))
    assert cmd.leg_speed_setpoint == -0.004          # an external setpoint overrides the ramp


def test_pi_unsaturated_is_the_forward_euler_integral():
    # Reference: y_k = k_p e_k + Σ_{j≤k} k_i dt e_j (exact in floating point to 1e-12)
    k_p, k_i, dt = 3.0, 40.0, 1e-3
    e = np.sin(np.arange(200) * 0.05)
    integral = np.zeros(1)
    for k in range(200):
        y, integral = pi_kernel(np.array([e[k]]), integral, k_p, k_i, dt, -1e9, 1e9)
        assert y[0] == pytest.approx(k_p * e[k] + k_i * dt * e[: k + 1].sum(), rel=1e-12, abs=1e-12)


def test_pi_anti_windup_leaves_saturation_as_soon_as_the_error_reverses():
    # Reference: conditional integration (Åström & Hägglund 2006 §3.5): while saturated
    # the integral does not grow, so after a long saturation the output leaves the limit
    # at the first sample where k_p e + I < y_max, instead of after unwinding the
    # accumulated integral as a plain PI would
    k_p, k_i, dt, y_max = 1.0, 100.0, 1e-3, 5.0
    integral = np.zeros(1)
    naive = 0.0
    for _ in range(1000):                              # 1 s at e = 10: saturated
        y, integral = pi_kernel(np.array([10.0]), integral, k_p, k_i, dt, -y_max, y_max)
        naive += k_i * dt * 10.0
        assert y[0] == y_max
    assert integral[0] <= y_max                         # wound at most to the limit
    assert naive == pytest.approx(1000.0)               # plain PI: 1000 of integral
    y, integral = pi_kernel(np.array([-1.0]), integral, k_p, k_i, dt, -y_max, y_max)
    assert y[0] < y_max                                 # out of saturation immediately
    assert k_p * -1.0 + naive > y_max                   # the plain PI would still saturate


def test_default_speed_gains_place_a_double_pole_at_the_bandwidth():
    # Reference: J_eq s² + k_p s + k_i = J_eq (s + α_s)² (the tuning method stated in the
    # module docstring); J_eq = J_r + J_p/n_g² + m_leg r_p²/(n_g² n_machines)
    from salacia.leg.truss import LegParameters, leg_mass

    cfg = default_config()
    ctl, mp = _controller(cfg, n_chords=3, n_levels=3)
    d = ctl.design
    jk = cfg.jacking
    J_eq = jk.rotor_inertia + jk.pinion_inertia / jk.gear_ratio**2 + (
        leg_mass(LegParameters.from_config(cfg)) / 18 * jk.pitch_radius**2 / jk.gear_ratio**2)
    assert d.J_eq == pytest.approx(J_eq, rel=1e-12)
    roots = np.roots([d.J_eq, d.k_p, d.k_i])
    alpha = 2.0 * math.pi * cfg.control.speed_bandwidth
    np.testing.assert_allclose(roots.real, -alpha, rtol=1e-6)       # double root: sqrt(eps) split
    assert abs(roots.imag).max() < 1e-6 * alpha
    assert "double closed-loop pole" in control.__doc__
    # the numbers the docstring quotes for the default drivetrain
    assert d.k_p == pytest.approx(25.1, abs=0.05) and d.k_i == pytest.approx(158.0, abs=0.5)


# --------------------------------------------------------------------------- estimator


def test_flux_estimator_bounds_the_drift_of_a_current_offset():
    # Reference: a pure integrator (ω_c = 0) turns a current-sensor offset Δi into a flux
    # error ramp R_s Δi t; the blended estimator keeps it below R_s|Δi|/ω_c plus the
    # current model's own error L_s|Δi| (docstring bound)
    cfg = _config(**{"control.strategy": "individual"})
    ctl, mp = _controller(cfg)
    init = ctl.initial_command(0.0, np.full(2, 200.0), V_DC)
    ma = ctl.machines
    w_e = init.command.omega_e[0]
    T_s, n_steps = 1e-4, 20000                        # 2 s
    lam_true = init.lambda_s_ab[0, 0] + 1j * init.lambda_s_ab[0, 1]
    i_true = init.i_s_ab[0, 0] + 1j * init.i_s_ab[0, 1]
    u_true = 1j * w_e * lam_true + mp.R_s * i_true   # steady state: u = R_s i + jω_e λ
    offset = 5.0                                      # A on the α sensor
    errors = {}
    for omega_c in (0.0, ctl.design.omega_c):
        lam = init.lambda_s_ab.copy()
        lam_r = init.lambda_r_ab.copy()
        i_prev = init.i_s_ab.copy()
        i_prev[:, 0] += offset
        for k in range(1, n_steps + 1):
            rot = np.exp(1j * w_e * k * T_s)
            rot_prev = np.exp(1j * w_e * (k - 1) * T_s)
            # voltage held as its interval mean (the estimator's trapezoid is exact for it)
            u_mean = u_true * (rot - rot_prev) / (1j * w_e * T_s)
            i_now = i_true * rot
            i_meas = np.array([[i_now.real + offset, i_now.imag]] * 2)
            u_prev = np.array([[u_mean.real, u_mean.imag]] * 2)
            lam, lam_r, _ = control_kernels.flux_estimator_kernel(lam, lam_r, u_prev, i_prev, i_meas, init.omega_m, T_s,
                                                          omega_c, *ma.kernel_args())
            i_prev = i_meas
        errors[omega_c] = abs(lam[0, 0] + 1j * lam[0, 1] - lam_true * np.exp(1j * w_e * n_steps * T_s))
    ramp = mp.R_s * offset * n_steps * T_s
    assert errors[0.0] > 0.3 * ramp                   # the pure integrator drifts (sinusoidal part
    #                                                   of the error averages out, the offset does not)
    bound = mp.R_s * offset / ctl.design.omega_c + mp.L_s * offset
    assert errors[ctl.design.omega_c] < bound, (errors, bound)


# --------------------------------------------------------------------------- compiled kernels


def test_kernels_compile_with_numba_and_match_python():
    # Reference: the Python kernels themselves (numba's result to 1e-12 relative)
    numba = pytest.importorskip("numba")
    rng = np.random.default_rng(0)
    n = 6
    ctl, mp = _controller(_config(**{"control.strategy": "individual"}), n_chords=3, n_levels=1)
    ma = ctl.machines
    args = (rng.normal(size=(n, 2)), rng.normal(size=(n, 2)), 300.0 * rng.normal(size=(n, 2)),
            10.0 * rng.normal(size=(n, 2)), 10.0 * rng.normal(size=(n, 2)), 90.0 + rng.normal(size=n),
            300.0 * rng.normal(size=n), np.ones(n, np.int64), np.zeros(n, np.int64), np.zeros((n, 3), np.int64),
            1.0, 0.02, 17.0, 4e-5, 12.5, V_DC, *ma.kernel_args(), ctl.table_flat, ctl.active_state,
            ctl.state_bits, ctl.state_u_unit_ab, ctl.zero_low, ctl.zero_high)
    ref = control_kernels.dtc_kernel(*args)
    got = numba.njit(control_kernels.dtc_kernel)(*args)
    for a, b in zip(ref, got):
        np.testing.assert_allclose(np.asarray(b, dtype=float), np.asarray(a, dtype=float), rtol=1e-12, atol=1e-15)


@pytest.mark.skipif(control_kernels.numba is None or bool(__import__("os").environ.get("SALACIA_NO_JIT")),
                    reason="the budget is for the compiled kernels")
@pytest.mark.parametrize("use_speed_loop", [True, False])
def test_compiled_dtc_sample_reproduces_the_vectorised_kernels(use_speed_loop):
    # Reference: dtc_sample_kernel (composed of the vectorised public kernels); the
    # compiled machine-by-machine form must give the same commands and states over 400
    # samples of a closed DTC loop (flux to 1e-12 relative: rounding only; integers exact)
    cfg = _config(**{"control.strategy": "common_chord"})
    ctl, mp = _controller(cfg, n_chords=3, n_levels=1)
    n = ctl.n_machines
    init = ctl.initial_command(0.0, np.linspace(-300.0, 300.0, n), V_DC)
    compiled = control_kernels.compiled_sample_kernels()["dtc"]
    states = [(ctl._state_f.copy(), ctl._state_i.copy()) for _ in range(2)]
    lam_s, lam_r = init.lambda_s_ab, init.lambda_r_ab
    omega_m = init.omega_m * np.linspace(0.98, 1.02, n)
    tau_ext = np.linspace(-200.0, 400.0, n)
    u = init.command.u0_s_ab
    w_ref = np.full(ctl.n_machines, ctl.omega_m_ref(0.01))  # one reference per machine (levelling)
    sectors = set()
    for k in range(400):
        lam_s, lam_r = flux_zoh_step(lam_s, lam_r, u, 0.0, omega_m, ctl.T_s, *mp.kernel_args())
        i_s, _ = currents(lam_s, lam_r, mp.L_s, mp.L_r, mp.L_m)
        out = []
        for kernel, (sf, si) in zip((control_kernels.dtc_sample_kernel, compiled), states):
            out.append(kernel(sf, si, i_s, omega_m, tau_ext, use_speed_loop, w_ref, ctl.T_s, V_DC, ctl._design_vec,
                              ctl._machine, ctl.averaging, ctl._lookup, ctl.state_bits, ctl.state_u_unit_ab))
        for a, b in zip(*out):
            if a.dtype.kind == "f":
                np.testing.assert_allclose(b, a, rtol=1e-12, atol=1e-9)
            else:
                np.testing.assert_array_equal(b, a)
        np.testing.assert_array_equal(states[0][1], states[1][1])
        np.testing.assert_allclose(states[1][0], states[0][0], rtol=1e-12, atol=1e-9)
        u = out[0][0]
        sectors.update(out[0][3][control_kernels.DTC_OUT_SECTOR].tolist())   # out_i of the reference kernel
    assert len(sectors) >= 3                       # several sectors and switchings visited


def test_flux_held_steady_state_matches_the_voltage_driven_equivalent_circuit():
    """`flux_held_steady_state` (stator flux and slip given) against `_phasors` (voltage and
    slip given) at the same operating point: the same current and torque to 1e-9."""
    cfg = _config()
    _, mp = _controller(cfg)
    ma = control.ControllerMachineModel.from_parameters(mp, 1)
    w_e, w_sl = np.array([2 * math.pi * 50.0]), np.array([3.7])
    i_s, _, lam_s, _, tau = control._phasors(np.array([325.0 + 0j]), w_e, w_sl, ma)
    i_mag, tau_fh = control.flux_held_steady_state(abs(lam_s[0]), w_sl, ma)
    assert i_mag[0] == pytest.approx(abs(i_s[0]), rel=1e-9)
    assert tau_fh[0] == pytest.approx(tau[0], rel=1e-9)


@pytest.mark.parametrize("limit_ratio", [1.0, 1.5])
def test_dtc_under_a_locked_rotor_holds_the_current_limit(limit_ratio):
    """Locked rotor (ω_m = 0) and a leg speed demand: the speed PI saturates, and DTC holds
    the torque at the current limit's torque (`current_limited_slip`), so the stator current
    stays at the limit over the last 50 ms: its mean within 5 % and its peak within 10 %
    (the switching ripple at zero frequency: measured peaks 7 % over at 1.0 × and 5 % at
    1.5 × rated, means within 2 %).  Without the limit (ratio 100) the same demand draws
    more than the limit: the limit is what holds it."""
    def locked_rotor_current(ratio):
        cfg = _config(**{"control.strategy": "individual", "control.currentLimitRatio": ratio})
        ctl, mp = _controller(cfg)
        init = ctl.initial_command(0.0, np.zeros(2), V_DC)
        omega_m = np.zeros(2)
        lam_s, lam_r, cmd = init.lambda_s_ab, init.lambda_r_ab, init.command
        n = int(round(0.15 / ctl.T_s))
        i_mag = np.empty(n)
        for k in range(n):
            lam_s, lam_r = flux_zoh_step(lam_s, lam_r, cmd.u0_s_ab, cmd.omega_u, omega_m, ctl.T_s, *mp.kernel_args())
            i_s, _ = currents(lam_s, lam_r, mp.L_s, mp.L_r, mp.L_m)
            i_mag[k] = math.hypot(i_s[0, 0], i_s[0, 1])
            cmd = ctl.sample((k + 1) * ctl.T_s, Measurement(omega_m, i_s, V_DC))
        return ctl.design, i_mag[-int(round(0.05 / ctl.T_s)):]

    d, i_end = locked_rotor_current(limit_ratio)
    assert d.i_limit == pytest.approx(limit_ratio * math.sqrt(2) * 98.0)
    assert np.max(i_end) < 1.10 * d.i_limit, (np.max(i_end), d.i_limit)
    assert abs(np.mean(i_end) / d.i_limit - 1.0) < 0.05, (np.mean(i_end), d.i_limit)
    _, i_free = locked_rotor_current(100.0)
    assert np.mean(i_free) > 1.1 * d.i_limit


def test_averaging_rows_give_the_dense_group_means_exactly():
    # Reference: the dense group-averaging product; the sparse rows add the same non-zero
    # products in the same order, so the means are equal to the last bit
    cfg = _config(**{"control.strategy": "common_chord"})
    ctl, _ = _controller(cfg, n_chords=3, n_levels=2)
    start, index, weight = control_kernels.averaging_rows(ctl.averaging)
    omega = np.random.default_rng(3).normal(size=ctl.n_machines) * 150.0
    dense = np.array([sum(ctl.averaging[m, j] * omega[j] for j in range(ctl.n_machines))
                      for m in range(ctl.n_machines)])
    sparse = np.array([sum(weight[q] * omega[index[q]] for q in range(start[m], start[m + 1]))
                       for m in range(ctl.n_machines)])
    assert np.array_equal(sparse, dense)
    assert start[-1] < ctl.n_machines ** 2  # the groups are smaller than the vessel
