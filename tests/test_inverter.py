"""Two-level VSI: switching states, Clarke transform, sine-triangle PWM, machine mapping.

References: the space-vector definition u = 2/3 (u_a + a u_b + a² u_c), a = e^{j2π/3}
(Holmes & Lipo, *Pulse Width Modulation for Power Converters*, 2003, §6.2), which for
the amplitude-invariant Clarke transform (thesis eq. 4.2) gives the hexagon of six
active vectors of length 2/3 v_DC; and the volt-second balance of carrier PWM.
"""

import numpy as np
import pytest

from salacia.drives import inverter as inv
from salacia.drives import machine as m

V_DC = 560.0
A_OP = np.exp(2j * np.pi / 3)


def test_switching_states_are_v0_to_v7_in_order():
    assert inv.SWITCHING_STATES == ((0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0),
                                    (0, 1, 1), (0, 0, 1), (1, 0, 1), (1, 1, 1))
    assert inv.SWITCHING_STATE_BITS.shape == (8, 3) and inv.SWITCHING_STATE_BITS.dtype == np.int64


def test_eight_states_give_six_active_vectors_and_two_zeros():
    u = inv.switching_voltages_ab(V_DC)
    assert u.shape == (8, 2)
    # reference: space vector of the pole voltages v_DC S_x (common mode drops out)
    s = np.array(inv.SWITCHING_STATES, dtype=float)
    ref = 2.0 / 3.0 * V_DC * (s[:, 0] + A_OP * s[:, 1] + A_OP ** 2 * s[:, 2])
    assert np.allclose(u[:, 0] + 1j * u[:, 1], ref, rtol=0, atol=1e-12 * V_DC)
    mag = np.hypot(u[:, 0], u[:, 1])
    ang = np.degrees(np.arctan2(u[:, 1], u[:, 0]))
    # exact up to round-off
    assert np.allclose(mag[1:7], 2.0 / 3.0 * V_DC, rtol=1e-14)
    assert np.allclose((ang[1:7] - 60.0 * np.arange(6) + 180.0) % 360.0 - 180.0, 0.0, atol=1e-12)
    assert np.all(mag[[0, 7]] == 0.0)
    # linear in v_DC
    assert np.allclose(inv.switching_voltages_ab(2 * V_DC), 2 * u, rtol=1e-15)


def test_state_voltage_matches_star_phase_voltages():
    # phase voltages of a star load with isolated neutral: v_xn = v_DC (2 S_x − S_y − S_z)/3
    s = inv.SWITCHING_STATE_BITS
    v_an = V_DC * (2 * s[:, 0] - s[:, 1] - s[:, 2]) / 3.0
    v_bn = V_DC * (2 * s[:, 1] - s[:, 2] - s[:, 0]) / 3.0
    v_cn = V_DC * (2 * s[:, 2] - s[:, 0] - s[:, 1]) / 3.0
    v_abc = np.stack((v_an, v_bn, v_cn), axis=1)
    assert np.allclose(inv.state_voltage_ab(s, V_DC), inv.clarke(v_abc), rtol=0, atol=1e-12)
    # and back: the star phase voltages have no zero sequence
    assert np.allclose(inv.inverse_clarke(inv.state_voltage_ab(s, V_DC)), v_abc, rtol=0, atol=1e-12)


def test_clarke_round_trip_and_zero_sequence():
    rng = np.random.default_rng(3)
    ab = rng.normal(size=(50, 2))
    assert np.allclose(inv.clarke(inv.inverse_clarke(ab)), ab, rtol=0, atol=1e-15)
    abc = rng.normal(size=(4, 50, 3))  # any leading shape
    x0 = abc.mean(axis=-1, keepdims=True)
    # abc → αβ → abc restores the set less its zero sequence (which Clarke drops)
    assert np.allclose(inv.inverse_clarke(inv.clarke(abc)), abc - x0, rtol=0, atol=1e-14)
    assert np.allclose(inv.clarke(x0 * np.ones(3)), 0.0, atol=1e-15)


def test_balanced_three_phase_maps_onto_a_circle():
    x_peak, omega = 325.0, 2 * np.pi * 50
    t = np.linspace(0.0, 0.02, 401)
    th = omega * t
    abc = x_peak * np.cos(th[:, None] - np.array([0.0, 2 * np.pi / 3, 4 * np.pi / 3]))
    ab = inv.clarke(abc)
    # amplitude-invariant: radius = phase peak; positive sequence turns counter-clockwise at ω
    assert np.allclose(np.hypot(ab[:, 0], ab[:, 1]), x_peak, rtol=1e-14)
    assert np.allclose(ab, inv.sinusoidal_voltage_ab(x_peak, th), rtol=0, atol=1e-12)
    # power: Σ v_x i_x = 3/2 u·i for zero-sequence-free sets
    i_abc = 90.0 * np.cos(th[:, None] - 0.5 - np.array([0.0, 2 * np.pi / 3, 4 * np.pi / 3]))
    p_abc = np.sum(abc * i_abc, axis=1)
    assert np.allclose(inv.electrical_power(ab, inv.clarke(i_abc)), p_abc, rtol=1e-12)
    assert np.allclose(p_abc, 1.5 * x_peak * 90.0 * np.cos(0.5), rtol=1e-12)


# --------------------------------------------------------------------------- PWM


def _references(amplitude, n=12):
    th = np.linspace(0.0, 2 * np.pi, n, endpoint=False) + 0.1
    return inv.sinusoidal_voltage_ab(amplitude * np.ones(n), th)


def test_triangle_carrier_shape():
    f_c = 5000.0
    t = np.array([0.0, 0.25, 0.5, 0.75, 1.0, 3.5]) / f_c
    assert np.allclose(inv.triangle_carrier(t, f_c), [-1.0, 0.0, 1.0, 0.0, -1.0, 1.0], atol=1e-12)


def test_carrier_pwm_time_average_equals_reference_in_linear_range():
    f_c = 5000.0
    u_ref = _references(0.95 * V_DC / 2)  # modulation index 0.95
    n_t = 20000
    t = (np.arange(n_t) + 0.5) / (n_t * f_c)  # midpoints over one carrier period
    u_sum = np.zeros_like(u_ref)
    for tk in t:  # loop over time samples, not machines
        u_sum += inv.state_voltage_ab(inv.carrier_states(u_ref, V_DC, tk, f_c), V_DC)
    u_mean = u_sum / n_t
    # volt-second balance: each edge is resolved to T_c/n_t → error ≤ 2 v_DC/n_t
    assert np.allclose(u_mean, u_ref, rtol=0, atol=2 * V_DC / n_t)
    assert np.allclose(inv.pwm_average_ab(u_ref, V_DC), u_ref, rtol=0, atol=1e-12)


def test_pwm_segments_are_exact_carrier_intervals():
    f_c = 5000.0
    T_c = 1.0 / f_c
    u_ref = _references(0.8 * V_DC / 2)
    dur, u_seg = inv.pwm_segments(u_ref, V_DC, T_c)
    assert dur.shape == (12, 7) and u_seg.shape == (12, 7, 2)
    assert np.all(dur >= 0.0) and np.allclose(dur.sum(axis=1), T_c, rtol=1e-14)
    # volt-second balance: the duration-weighted mean is the reference (exact in linear range)
    u_mean = np.einsum("nk,nkd->nd", dur, u_seg) / T_c
    assert np.allclose(u_mean, u_ref, rtol=0, atol=1e-10)
    # each interval carries the carrier-comparison state at its midpoint
    mid = np.cumsum(dur, axis=1) - 0.5 * dur
    for k in range(7):
        for n in range(12):
            s = inv.carrier_states(u_ref[n:n + 1], V_DC, mid[n, k], f_c)
            assert np.allclose(inv.state_voltage_ab(s, V_DC)[0], u_seg[n, k], atol=1e-9)
    # valleys: all upper switches on (V7); peak: all off (V0); symmetric about T_c/2
    assert np.allclose(u_seg[:, [0, 3, 6]], 0.0, atol=1e-12)
    assert np.allclose(dur, dur[:, ::-1], rtol=0, atol=1e-18)
    assert np.allclose(u_seg, u_seg[:, ::-1], atol=1e-12)


def test_pwm_overmodulation_saturates_phase_voltages():
    u_ref = _references(1.3 * V_DC / 2)
    u_avg = inv.pwm_average_ab(u_ref, V_DC)
    v_ref = inv.inverse_clarke(u_ref)
    # each pole saturates at ±v_DC/2; the output's phase voltages are those, less common mode
    v_pole = np.clip(v_ref, -V_DC / 2, V_DC / 2)
    assert np.allclose(inv.inverse_clarke(u_avg), v_pole - v_pole.mean(axis=1, keepdims=True), atol=1e-10)
    assert np.all(np.hypot(u_avg[:, 0], u_avg[:, 1]) <= 2.0 / 3.0 * V_DC + 1e-9)
    dur, u_seg = inv.pwm_segments(u_ref, V_DC, 2e-4)
    assert np.allclose(np.einsum("nk,nkd->nd", dur, u_seg) / 2e-4, u_avg, atol=1e-10)


def test_linear_limits():
    assert inv.linear_limit_amplitude(V_DC, "pwm") == V_DC / 2
    assert np.isclose(inv.linear_limit_amplitude(V_DC, "sinusoidal"), V_DC / np.sqrt(3))
    # the inscribed circle of the hexagon: the apothem of side 2/3 v_DC is 2/3 v_DC cos 30°
    assert np.isclose(inv.linear_limit_amplitude(V_DC, "sinusoidal"), 2 / 3 * V_DC * np.cos(np.pi / 6))
    with pytest.raises(ValueError):
        inv.linear_limit_amplitude(V_DC, "svm")


def test_pwm_fed_flux_follows_sine_fed_flux():
    # one fundamental period of the default machine at 50 Hz, held speed: carrier PWM
    # advanced exactly interval by interval vs the ideal sine (both exact, flux_zoh_step)
    p = m.MachineParameters(R_s=0.056, R_r=0.0326, L_ls=6.8e-4, L_lr=6.8e-4, L_m=0.019, poles=4, J=1.0)
    R_s, R_r, L_s, L_r, L_m, pp = p.kernel_args()
    w_e, f_c, amp = 2 * np.pi * 50, 5000.0, 0.9 * V_DC / 2
    T_c = 1.0 / f_c
    w_m = np.array([0.98 * w_e / pp])
    ls_sine = np.array([[amp / w_e * 0.0, -amp / w_e]])  # steady-state-like start: λ_s ≈ u/(jω)
    lr_sine = ls_sine * L_r / L_m * 0.97
    ls_pwm, lr_pwm = ls_sine.copy(), lr_sine.copy()
    for k in range(100):  # 100 carrier periods = 20 ms
        t_mid = (k + 0.5) * T_c
        # regular sampling at the period midpoint: the held reference's volt-seconds equal
        # the sine's to second order in ω T_c
        u_ref = inv.sinusoidal_voltage_ab(np.array([amp]), np.array([w_e * t_mid]))
        dur, u_seg = inv.pwm_segments(u_ref, V_DC, T_c)
        for j in range(7):
            ls_pwm, lr_pwm = m.flux_zoh_step(ls_pwm, lr_pwm, np.ascontiguousarray(u_seg[:, j]), 0.0, w_m,
                                             dur[0, j], R_s, R_r, L_s, L_r, L_m, pp)
        u0 = inv.sinusoidal_voltage_ab(np.array([amp]), np.array([w_e * k * T_c]))
        ls_sine, lr_sine = m.flux_zoh_step(ls_sine, lr_sine, u0, w_e, w_m, T_c, R_s, R_r, L_s, L_r, L_m, pp)
    lam = np.hypot(*ls_sine[0])
    # at the end of each carrier period the PWM flux ripple returns near zero: residual
    # from the sampled reference, O((ω T_c)²/24 · |λ|) plus the current-dependent R_s drop
    # difference; 0.2 % is well above that (measured 9.5e-5 stator, 5.4e-5 rotor)
    assert np.hypot(*(ls_pwm - ls_sine)[0]) < 2e-3 * lam
    assert np.hypot(*(lr_pwm - lr_sine)[0]) < 2e-3 * lam


# --------------------------------------------------------------------------- machines and inverters


def test_inverter_map_shared_and_individual():
    shared = inv.inverter_map(18, shared=True)
    own = inv.inverter_map(18, shared=False)
    assert np.array_equal(shared, np.zeros(18)) and np.array_equal(own, np.arange(18))
    rng = np.random.default_rng(4)
    u_inv = rng.normal(size=(18, 2))
    assert np.array_equal(inv.machine_voltages_ab(u_inv, own), u_inv)
    u_all = inv.machine_voltages_ab(u_inv[:1], shared)
    assert np.array_equal(u_all, np.repeat(u_inv[:1], 18, axis=0))
    # a group mapping (e.g. one inverter per chord, 6 machines each): currents sum per group
    group = np.repeat(np.arange(3), 6)
    i_s = rng.normal(size=(18, 2))
    i_inv = inv.inverter_currents_ab(i_s, group, 3)
    assert np.allclose(i_inv, i_s.reshape(3, 6, 2).sum(axis=1), rtol=1e-14)
    # power drawn by the shared inverter is the sum of its machines' powers
    u_m = inv.machine_voltages_ab(u_inv[:3], group)
    p_inv = inv.electrical_power(u_inv[:3], i_inv)
    assert np.allclose(p_inv, inv.electrical_power(u_m, i_s).reshape(3, 6).sum(axis=1), rtol=1e-12)
    with pytest.raises(ValueError):
        inv.inverter_map(0, shared=False)


def test_kernels_compile_with_numba():
    numba = pytest.importorskip("numba")
    rng = np.random.default_rng(6)
    ab, abc = 100 * rng.normal(size=(5, 2)), rng.normal(size=(5, 3))
    v_dc = np.full(5, V_DC)
    idx = np.array([0, 0, 1, 1, 2])
    cases = [
        (inv.clarke, (abc,)), (inv.inverse_clarke, (ab,)), (inv.state_voltage_ab, (inv.SWITCHING_STATE_BITS, V_DC)),
        (inv.sinusoidal_voltage_ab, (np.ones(5), rng.normal(size=5))),
        (inv.carrier_states, (ab, V_DC, 3.3e-5, 5000.0)), (inv.pwm_average_ab, (ab, v_dc)),
        (inv.pwm_segments, (ab, v_dc, 2e-4)), (inv.machine_voltages_ab, (ab, idx)),
        (inv.inverter_currents_ab, (ab, idx, 3)), (inv.electrical_power, (ab, ab)),
    ]
    for f, args in cases:
        ref, got = f(*args), numba.njit(f)(*args)
        ref, got = (ref, got) if isinstance(ref, tuple) else ((ref,), (got,))
        for a, b in zip(ref, got):
            assert np.allclose(a, b, rtol=1e-13, atol=1e-12), f.__name__
