"""Induction-machine model against Krause et al. (2013), closed forms and conservation.

References: Krause, Wasynczuk, Sudhoff & Pekarek, *Analysis of Electric Machinery and
Drive Systems* (3rd ed., 2013) §6 (2250 hp machine, thesis Table C.2); Fitzgerald &
Kingsley, *Electric Machinery* §6.5-6.6 (Thévenin torque formula).
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, minimize_scalar

from salacia.drives import machine as m
from salacia.config import MachineConfig, load_config

V_LL, F_E = m.KRAUSE_V_LL, m.KRAUSE_F
OMEGA_E = 2 * np.pi * F_E


def _default_datasheet() -> m.DataSheet:
    """The default jacking machine: 55 kW, 4-pole, 400 V, 50 Hz (the ``[machine]`` defaults).

    Source: a typical IE3 catalogue machine of this rating (frame size 250, totally
    enclosed fan cooled, design N per IEC 60034-12; the manufacturers' catalogues list
    1475-1485 rpm, 96-100 A at 400 V, cos φ 0.84-0.87, η 94.2-95.0 %, T_max/T_n 2.5-3.0,
    T_st/T_n 2.2-2.8, I_st/I_n 6.8-7.5 for it).  Chosen values: P_n 55 kW, V_n 400 V
    (star), I_n 98 A, cos φ_n 0.86, η_n 94.4 % (the IE3 minimum for 55 kW, 4 poles, 50 Hz
    is 94.2 %, IEC 60034-30-1), n_n 1480 rpm (s_n = 1.33 %), T_max/T_n 2.8, T_st/T_n 2.3,
    I_st/I_n 7.2.  Rated torque T_n = P_n/ω_n = 354.9 N m.  Consistency: √3 V I cos φ η =
    55.1 kW = P_n.
    """
    return m.DataSheet.from_config(MachineConfig())


def _datasheet_from_parameters(params: m.MachineParameters, v_ll_rms: float, f_e: float, rated_slip: float,
                               loss_torque: float = 0.0) -> m.DataSheet:
    """Synthetic data sheet of a circuit (the forward model that `m.estimate_parameters` inverts).

    Requires ``L_ls == L_lr`` (the estimation's leakage split).  ``loss_torque`` [N m]: the
    lumped additional losses (see `m._sheet_model`).
    """
    if not math.isclose(params.L_ls, params.L_lr, rel_tol=1e-12):
        raise ValueError(f"L_ls = {params.L_ls!r}, L_lr = {params.L_lr!r}: the data-sheet model assumes L_ls = L_lr")
    if not 0.0 < rated_slip < 1.0:
        raise ValueError(f"rated_slip = {rated_slip!r}: must be in (0, 1)")
    omega_e = 2 * np.pi * f_e
    pp = params.pole_pairs
    q = m._sheet_model(params.R_s, params.R_r, params.L_ls, params.L_m, loss_torque, v_ll_rms / np.sqrt(3.0),
                       omega_e, pp, rated_slip)
    if q["torque"] <= 0:
        raise ValueError(f"loss_torque = {loss_torque!r}: exceeds the electromagnetic torque at rated slip")
    return m.DataSheet(rated_power=float(q["power"]), rated_voltage=float(v_ll_rms), rated_current=float(q["current"]),
                       power_factor=q["power_factor"], efficiency=float(q["efficiency"]),
                       rated_speed_rpm=float((1.0 - rated_slip) * 120.0 * f_e / params.poles),
                       rated_frequency=float(f_e), poles=int(params.poles),
                       breakdown_torque_ratio=float(q["breakdown_ratio"]),
                       starting_torque_ratio=float(q["starting_torque_ratio"]),
                       starting_current_ratio=float(q["starting_current_ratio"]))


@pytest.fixture(scope="module")
def krause():
    return m.krause_2250hp()


@pytest.fixture(scope="module")
def krause_run():
    """Free acceleration to 3.0 s, then the T_B step, settled at 4.5 s (≈ 3 s wall time)."""
    return m.krause_load_step(t_step=3.0, t_end=4.5, load=m.KRAUSE_T_B)


def _thevenin_torque(p, v_ll, f_e, s):
    """Fitzgerald eq. 6.33, written independently of salacia/drives/machine.py's circuit code."""
    w = 2 * np.pi * f_e
    x_ls, x_lr, x_m = w * p.L_ls, w * p.L_lr, w * p.L_m
    v1 = v_ll / np.sqrt(3.0)
    v_th = v1 * x_m / np.sqrt(p.R_s ** 2 + (x_ls + x_m) ** 2)
    z_th = (1j * x_m) * (p.R_s + 1j * x_ls) / (p.R_s + 1j * (x_ls + x_m))
    w_sync = w / (p.poles / 2)
    return 3 * v_th ** 2 * (p.R_r / s) / (w_sync * ((z_th.real + p.R_r / s) ** 2 + (z_th.imag + x_lr) ** 2))


# --------------------------------------------------------------------------- Krause 2250 hp


def test_krause_direct_on_line_start_reaches_synchronous_speed(krause_run):
    free = krause_run.sel(time=slice(None, 3.0))
    n_end = float(free["rotor_speed_rpm"][-1])
    # no load and no friction: the speed tends to n_sync = 120 f/p = 1800 rpm; at 3.0 s the
    # run-up (≈ 2.4 s) is over and the residual oscillation is < 0.3 rpm (measured 1799.71)
    assert n_end > 0.0
    assert abs(n_end / 1800.0 - 1.0) < 5e-4
    # the start accelerates positively: mean torque over the run-up is positive and the
    # speed passes 900 rpm (half speed) on the way up, never reverses below −1 % of n_sync
    run_up = free.sel(time=slice(0.0, 2.3))
    assert float(run_up["torque"].mean()) > 0.0
    assert float(free["rotor_speed_rpm"].min()) > -18.0
    assert float(free.sel(time=2.0, method="nearest")["rotor_speed_rpm"]) > 900.0


def test_krause_load_step_settles_to_equivalent_circuit(krause, krause_run):
    # equivalent-circuit operating point at T = T_B by root finding on the slip
    s_ss = brentq(lambda s: float(m.steady_state(krause, V_LL, F_E, s).torque) - m.KRAUSE_T_B,
                  1e-6, 0.04, xtol=1e-15)
    ss = m.steady_state(krause, V_LL, F_E, s_ss)
    end = krause_run.isel(time=-1)
    # Tolerance 0.1 %; measured after 1.5 s: slip 1e-6, current 1e-6 relative
    assert abs(float(end["slip"]) / s_ss - 1.0) < 1e-3
    assert abs(float(end["stator_current_rms"]) / float(ss.stator_current) - 1.0) < 1e-3
    assert abs(float(end["torque"]) / m.KRAUSE_T_B - 1.0) < 1e-3
    # Krause's published operating point ≈ 1786 rpm, ≈ 456 A rms (rounded values)
    assert abs(float(end["rotor_speed_rpm"]) - 1786.0) < 1.0
    assert abs(float(end["stator_current_rms"]) - 456.0) < 1.0


def test_krause_breakdown_matches_quasi_static_sweep_peak(krause):
    s_max, t_max = m.breakdown(krause, V_LL, F_E)
    slips = np.linspace(0.5 * s_max, 1.5 * s_max, 21)
    omega_m = (1.0 - slips) * OMEGA_E / 2.0
    tau = m.torque_speed_quasi_static(krause, V_LL, F_E, omega_m, t_settle=0.6)
    # Tolerance 1 %; the grid step (5 % of s_max) bounds the peak error to ≈ 0.1 %, measured 3e-6
    assert abs(tau.max() / t_max - 1.0) < 1e-2
    assert abs(slips[np.argmax(tau)] / s_max - 1.0) <= 0.05 + 1e-12
    # each held-speed point is the steady state: flux transients decay as e^{−18 t}, so
    # after 0.6 s they are 2e-5 of the initial; measured 3.5e-5 worst (period averaging)
    assert np.allclose(tau, m.steady_state(krause, V_LL, F_E, slips).torque, rtol=2e-4)


# --------------------------------------------------------------------------- equivalent circuit


def test_steady_state_matches_thevenin_hand_formula(krause):
    slips = np.array([-0.05, -0.01, 0.002, 0.0075, 0.049, 0.2, 1.0])
    ss = m.steady_state(krause, V_LL, F_E, slips)
    # two algebraically equivalent forms of the same circuit: round-off only
    assert np.allclose(ss.torque, _thevenin_torque(krause, V_LL, F_E, slips), rtol=1e-10)
    assert float(m.steady_state(krause, V_LL, F_E, 0.0).torque) == 0.0


def test_steady_state_power_balance(krause):
    # P_in = stator copper loss + air-gap power, P_ag = T ω_sync (Krause §6.9)
    slips = np.array([-0.03, 0.005, 0.03, 0.3, 1.0])
    ss = m.steady_state(krause, V_LL, F_E, slips)
    w_sync = OMEGA_E / 2.0
    p_ag = ss.torque * w_sync
    assert np.allclose(ss.input_power, 3 * krause.R_s * ss.stator_current ** 2 + p_ag, rtol=1e-10)
    # rotor copper loss = s P_ag
    assert np.allclose(3 * krause.R_r * ss.rotor_current ** 2, slips * p_ag, rtol=1e-10)
    # cos φ = P / S
    assert np.allclose(ss.power_factor, ss.input_power / (np.sqrt(3) * V_LL * ss.stator_current), rtol=1e-10)


def test_breakdown_is_maximum_of_circuit_torque(krause):
    s_max, t_max = m.breakdown(krause, V_LL, F_E)
    res = minimize_scalar(lambda s: -float(m.steady_state(krause, V_LL, F_E, s).torque),
                          bounds=(1e-3, 0.5), method="bounded", options={"xatol": 1e-10})
    # the maximum is flat (quadratic): torque to 1e-10, slip to ~1e-5
    assert abs(-res.fun / t_max - 1.0) < 1e-10
    assert abs(res.x / s_max - 1.0) < 1e-4


# --------------------------------------------------------------------------- estimation


@pytest.mark.parametrize("loss_ratio", [0.0, 0.02])
@pytest.mark.parametrize("case", ["lv_55kw", "krause"])
def test_estimation_round_trip(case, loss_ratio):
    if case == "lv_55kw":
        true = m.MachineParameters(R_s=0.052, R_r=0.035, L_ls=7.1e-4, L_lr=7.1e-4, L_m=0.0195, poles=4, J=1.0)
        v_ll, f_e, s_n = 400.0, 50.0, 0.014
    else:
        k = m.krause_2250hp()
        true = m.MachineParameters(R_s=k.R_s, R_r=k.R_r, L_ls=k.L_ls, L_lr=k.L_ls, L_m=k.L_m, poles=4, J=k.J)
        v_ll, f_e, s_n = V_LL, F_E, 0.0075
    # shaft loss torque as a share of the shaft torque (the estimation's convention)
    t_em = float(m.steady_state(true, v_ll, f_e, s_n).torque)
    loss = loss_ratio / (1.0 + loss_ratio) * t_em
    sheet = _datasheet_from_parameters(true, v_ll, f_e, s_n, loss_torque=loss)
    est = m.estimate_parameters(sheet, J=true.J, loss_torque_ratio=loss_ratio)
    for name in ("R_s", "R_r", "L_ls", "L_lr", "L_m"):
        # Tolerance 1e-6; a consistent sheet has zero residual, the solver stops near 1e-12
        assert abs(getattr(est.params, name) / getattr(true, name) - 1.0) < 1e-6, name
    assert est.params.poles == true.poles
    assert abs(est.loss_torque / loss - 1.0) < 1e-9 if loss else est.loss_torque == 0.0


def test_default_55kw_machine_estimate_is_sensible():
    cfg = load_config("config.ini")
    params = m.MachineParameters.from_config(cfg)
    sheet = _default_datasheet()
    assert params.J == cfg.jacking.rotor_inertia
    # T_n = P_n / ω_n: 55 kW at 1480 rpm
    assert abs(sheet.rated_torque - 55e3 / (1480 * np.pi / 30)) < 1e-9
    assert abs(sheet.rated_torque - 355.0) < 1.0
    est = m.estimate_parameters(sheet, J=params.J)
    assert est.params == params
    ss = m.steady_state(params, sheet.rated_voltage, sheet.rated_frequency, sheet.rated_slip)
    # 5 rated equations, 4 unknowns: the least squares leaves < 0.5 % residuals (measured
    # current 3e-4, cos φ 9e-4, η 3.6e-3, torque 2.3e-4, T_max/T_n 1.4e-3)
    assert abs((float(ss.torque) - est.loss_torque) / sheet.rated_torque - 1.0) < 5e-3
    assert abs(float(ss.stator_current) / 98.0 - 1.0) < 5e-3
    assert abs(float(ss.power_factor) / 0.86 - 1.0) < 5e-3
    _, t_max = m.breakdown(params, sheet.rated_voltage, sheet.rated_frequency)
    assert abs((t_max - est.loss_torque) / sheet.rated_torque / 2.8 - 1.0) < 5e-3
    # per-unit ranges of low-voltage cage machines of this size (base V_ph/I_n)
    z_b = sheet.rated_voltage / np.sqrt(3) / sheet.rated_current
    w = 2 * np.pi * sheet.rated_frequency
    assert 0.005 < params.R_s / z_b < 0.05
    assert 0.005 < params.R_r / z_b < 0.05
    assert 0.03 < w * params.L_ls / z_b < 0.2
    assert 1.5 < w * params.L_m / z_b < 5.0


# --------------------------------------------------------------------------- kernels


def _three_machines():
    a = m.krause_2250hp()
    b = m.MachineParameters(R_s=0.056, R_r=0.0326, L_ls=6.8e-4, L_lr=6.8e-4, L_m=0.019, poles=4, J=1.0)
    c = m.MachineParameters(R_s=0.4, R_r=0.3, L_ls=4e-3, L_lr=5e-3, L_m=0.1, poles=6, J=0.1)
    ps = [a, b, c]
    args = tuple(np.array(v) for v in zip(*(p.kernel_args() for p in ps)))
    return ps, args


def test_flux_zoh_step_matches_rk45_at_held_and_rotating_voltage():
    _, (R_s, R_r, L_s, L_r, L_m, pp) = _three_machines()
    rng = np.random.default_rng(5)
    ls0 = rng.normal(size=(3, 2))
    lr0 = rng.normal(size=(3, 2))
    u0 = np.array([[1800.0, -300.0], [300.0, 120.0], [-50.0, 200.0]])
    omega_m = np.array([180.0, 150.0, -20.0])
    for omega_u, dt in [(np.zeros(3), 4e-5), (np.zeros(3), 2e-3), (np.array([377.0, 314.0, 60.0]), 0.05)]:
        new_s, new_r = m.flux_zoh_step(ls0, lr0, u0, omega_u, omega_m, dt, R_s, R_r, L_s, L_r, L_m, pp)

        def rhs(t, y):
            th = omega_u * t
            u = np.stack((u0[:, 0] * np.cos(th) - u0[:, 1] * np.sin(th),
                          u0[:, 0] * np.sin(th) + u0[:, 1] * np.cos(th)), axis=1)
            dls, dlr, _, _, _ = m.machine_rhs(y[:6].reshape(3, 2), y[6:].reshape(3, 2), u, omega_m,
                                              R_s, R_r, L_s, L_r, L_m, pp)
            return np.concatenate((dls.ravel(), dlr.ravel()))

        sol = solve_ivp(rhs, (0.0, dt), np.concatenate((ls0.ravel(), lr0.ravel())), method="RK45",
                        rtol=1e-12, atol=1e-13)
        ref = sol.y[:, -1]
        got = np.concatenate((new_s.ravel(), new_r.ravel()))
        # RK45 at rtol 1e-12 is accurate to ~1e-11 of the flux scale (≈ 1-10 Wb)
        assert np.max(np.abs(got - ref)) < 1e-9 * max(1.0, np.max(np.abs(ref))), (omega_u, dt)


def test_flux_zoh_step_composes():
    # exact propagator: two steps of dt/2 equal one of dt (the rotating voltage continues)
    _, (R_s, R_r, L_s, L_r, L_m, pp) = _three_machines()
    ls0 = np.array([[1.0, 0.5], [0.2, -0.3], [0.0, 0.0]])
    lr0 = np.array([[0.9, 0.4], [0.1, -0.2], [0.0, 0.0]])
    u0 = np.array([[1500.0, 0.0], [0.0, 300.0], [100.0, 100.0]])
    w_u, w_m, dt = np.array([377.0, 0.0, 100.0]), np.array([185.0, 100.0, 3.0]), 0.013
    one = m.flux_zoh_step(ls0, lr0, u0, w_u, w_m, dt, R_s, R_r, L_s, L_r, L_m, pp)
    half = m.flux_zoh_step(ls0, lr0, u0, w_u, w_m, dt / 2, R_s, R_r, L_s, L_r, L_m, pp)
    th = w_u * dt / 2
    u_half = np.stack((u0[:, 0] * np.cos(th) - u0[:, 1] * np.sin(th),
                       u0[:, 0] * np.sin(th) + u0[:, 1] * np.cos(th)), axis=1)
    two = m.flux_zoh_step(half[0], half[1], u_half, w_u, w_m, dt / 2, R_s, R_r, L_s, L_r, L_m, pp)
    assert np.allclose(one[0], two[0], rtol=0, atol=1e-12) and np.allclose(one[1], two[1], rtol=0, atol=1e-12)


def test_machine_rhs_conserves_energy_and_vectorises():
    # 3/2 u·i_s = copper losses + dW/dt + τ ω_m with dW/dt = 3/2 (i_s·λ̇_s + i_r·λ̇_r)
    # (linear magnetics, amplitude-invariant αβ): checks the torque and its sign
    ps, (R_s, R_r, L_s, L_r, L_m, pp) = _three_machines()
    rng = np.random.default_rng(1)
    ls, lr, u = rng.normal(size=(3, 2)), rng.normal(size=(3, 2)), 300 * rng.normal(size=(3, 2))
    w_m = np.array([150.0, -60.0, 10.0])
    dls, dlr, i_s, i_r, tau = m.machine_rhs(ls, lr, u, w_m, R_s, R_r, L_s, L_r, L_m, pp)
    p_in = 1.5 * np.sum(u * i_s, axis=1)
    p_cu = 1.5 * (R_s * np.sum(i_s ** 2, axis=1) + R_r * np.sum(i_r ** 2, axis=1))
    dW = 1.5 * (np.sum(i_s * dls, axis=1) + np.sum(i_r * dlr, axis=1))
    assert np.allclose(p_in, p_cu + dW + tau * w_m, rtol=1e-12, atol=1e-9 * np.max(np.abs(p_in)))
    # per-machine parameter arrays give the same rows as one machine at a time
    for k, p in enumerate(ps):
        one = m.machine_rhs(ls[k:k + 1], lr[k:k + 1], u[k:k + 1], w_m[k], *p.kernel_args())
        for a, b in zip(one, (dls, dlr, i_s, i_r, tau)):
            assert np.allclose(a[0], b[k], rtol=1e-14, atol=0)
    # currents() and torque() agree with machine_rhs
    i_s2, i_r2 = m.currents(ls, lr, L_s, L_r, L_m)
    assert np.array_equal(i_s2, i_s) and np.array_equal(i_r2, i_r)
    assert np.allclose(m.torque(ls, i_s, pp), tau, rtol=1e-14)


def test_kernels_compile_with_numba():
    numba = pytest.importorskip("numba")
    _, (R_s, R_r, L_s, L_r, L_m, pp) = _three_machines()
    rng = np.random.default_rng(2)
    ls, lr, u = rng.normal(size=(3, 2)), rng.normal(size=(3, 2)), rng.normal(size=(3, 2))
    w_m, w_u = np.array([1.0, 2.0, 3.0]), np.array([0.0, 314.0, 0.0])
    ref = m.machine_rhs(ls, lr, u, w_m, R_s, R_r, L_s, L_r, L_m, pp)
    got = numba.njit(m.machine_rhs)(ls, lr, u, w_m, R_s, R_r, L_s, L_r, L_m, pp)
    for a, b in zip(ref, got):
        assert np.allclose(a, b, rtol=1e-13)
    ref = m.flux_zoh_step(ls, lr, u, w_u, w_m, 4e-5, R_s, R_r, L_s, L_r, L_m, pp)
    got = numba.njit(m.flux_zoh_step)(ls, lr, u, w_u, w_m, 4e-5, R_s, R_r, L_s, L_r, L_m, pp)
    for a, b in zip(ref, got):
        assert np.allclose(a, b, rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize("compiled", [False, True])
def test_held_sample_is_the_flux_step_currents_torque_and_energy_books(compiled):
    # Reference: the vectorised kernels it fuses (flux_zoh_step, currents, torque,
    # sample_energies at a held rotor speed), on 18 machines with held (ω_u = 0) and rotating
    # voltages; equal to rounding (1e-13 relative; ΔW is a difference of stored energies,
    # 1e-12 of the larger one)
    numba = pytest.importorskip("numba") if compiled else None
    rng = np.random.default_rng(7)
    n = 18
    R_s, R_r, L_m = np.full(n, 0.08), np.full(n, 0.06), np.linspace(0.03, 0.04, n)
    L_s, L_r, pp = L_m + 0.0012, L_m + 0.0015, np.full(n, 2.0)
    ls, lr, u0 = rng.normal(size=(n, 2)), rng.normal(size=(n, 2)), 300.0 * rng.normal(size=(n, 2))
    om_u = np.where(np.arange(n) % 2 == 0, 0.0, 310.0)
    om = 100.0 * rng.normal(size=n)
    dt = 4e-5
    s_ref, r_ref = m.flux_zoh_step(ls, lr, u0, om_u, om, dt, R_s, R_r, L_s, L_r, L_m, pp)
    i_ref, _ = m.currents(s_ref, r_ref, L_s, L_r, L_m)
    books_ref = m.sample_energies(ls, lr, s_ref, r_ref, u0, om_u, om, om, dt, R_s, R_r, L_s, L_r, L_m, pp)
    kernel = numba.njit(m.held_sample) if compiled else m.held_sample
    s, r, i_s, tau = ls.copy(), lr.copy(), np.empty((n, 2)), np.empty(n)
    books = tuple(np.empty(n) for _ in range(4))
    kernel(s, r, u0, om_u, om, dt, R_s, R_r, L_s, L_r, L_m, pp, i_s, tau, *books)
    for got, ref in ((s, s_ref), (r, r_ref), (i_s, i_ref), (tau, m.torque(s_ref, i_ref, pp))):
        np.testing.assert_allclose(got, ref, rtol=1e-13, atol=1e-13 * np.max(np.abs(ref)))
    for got, ref in zip(books[:3], books_ref[:3]):
        np.testing.assert_allclose(got, ref, rtol=1e-13, atol=1e-13 * np.max(np.abs(ref)))
    w_mag = m.magnetic_energy(s_ref, r_ref, L_s, L_r, L_m)
    np.testing.assert_allclose(books[3], books_ref[3], rtol=0, atol=1e-12 * np.max(np.abs(w_mag)))
