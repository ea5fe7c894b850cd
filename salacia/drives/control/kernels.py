"""Numerical kernels of the jacking drive control laws (docs/theory/control.md): plain arrays in, arrays out.

V/Hz (`vhz_amplitude`, `vhz_kernel`), the DTC pieces (flux estimator eq. 4.3, torque
estimate eq. 4.5, hysteresis comparators, sectors, the Takahashi & Noguchi switching
table), the speed PI with conditional integration, the setpoint ramp, and the
whole-sample kernels that run one complete controller sample for every machine on the
packed controller state (`dtc_sample_kernel`, `vhz_sample_kernel`; their column layouts
are the named constants below).  `compiled_sample_kernels` gives their numba-compiled
forms; `salacia.drives.control.controllers` wraps them in controller objects.

Every function is vectorised over machines (numpy arrays and floats in, arrays out, no
dataclasses, dicts or exceptions), so ``numba.njit`` compiles them unchanged
(tests/test_control.py does).  Space vectors are amplitude-invariant (eq. 4.2):
|u_s| = phase peak voltage.  SI units throughout.
"""

from __future__ import annotations

import cmath
import math
from collections import namedtuple

import numpy as np

try:  # the compiled whole-sample kernels need numba itself (`compiled_sample_kernels`)
    import numba
except ImportError:  # pragma: no cover - numba is a dependency; pure-Python fallback
    numba = None

from salacia.drives.inverter import sinusoidal_voltage_ab
from salacia.jit import jitable as register_jitable

__all__ = [
    "LevellingArgs",
    "DtcWork",
    "dtc_work",
    "dtc_sample_into",
    "averaging_rows",
    "filtered_attitude",
    "levelling_correction",
    "DTC_DESIGN_K_I",
    "DTC_DESIGN_K_P",
    "DTC_DESIGN_LAMBDA_BAND",
    "DTC_DESIGN_LAMBDA_REF",
    "DTC_DESIGN_OMEGA_C",
    "DTC_DESIGN_SIZE",
    "DTC_DESIGN_TAU_BAND",
    "DTC_DESIGN_TAU_LIMIT",
    "DTC_F_INTEGRAL",
    "DTC_F_I_PREV",
    "DTC_F_LAMBDA_R",
    "DTC_F_LAMBDA_S_HAT",
    "DTC_F_SIZE",
    "DTC_F_U_HELD",
    "DTC_I_BITS",
    "DTC_I_D_LAMBDA",
    "DTC_I_D_TAU",
    "DTC_I_SIZE",
    "DTC_OUT_F_SIZE",
    "DTC_OUT_I_SIZE",
    "DTC_OUT_N_SWITCHED",
    "DTC_OUT_OMEGA_E",
    "DTC_OUT_OMEGA_M_REF",
    "DTC_OUT_SECTOR",
    "DTC_OUT_TAU_HAT",
    "DTC_OUT_TAU_REF",
    "DtcLoopArgs",
    "LOOKUP_ACTIVE",
    "LOOKUP_SIZE",
    "LOOKUP_TABLE",
    "LOOKUP_ZERO_HIGH",
    "LOOKUP_ZERO_LOW",
    "MACHINE_L_M",
    "MACHINE_L_R",
    "MACHINE_L_S",
    "MACHINE_POLE_PAIRS",
    "MACHINE_R_R",
    "MACHINE_R_S",
    "MACHINE_SIZE",
    "VHZ_DESIGN_BOOST",
    "VHZ_DESIGN_K_I",
    "VHZ_DESIGN_K_P",
    "VHZ_DESIGN_K_SLIP",
    "VHZ_DESIGN_M_MAX",
    "VHZ_DESIGN_OMEGA_E_RATED",
    "VHZ_DESIGN_SIZE",
    "VHZ_DESIGN_U_RATED",
    "VHZ_DESIGN_Y_LIMIT",
    "VHZ_F_INTEGRAL",
    "VHZ_F_OMEGA_U",
    "VHZ_F_SIZE",
    "VHZ_F_THETA_U",
    "VHZ_OUT_F_SIZE",
    "VHZ_OUT_OMEGA_E",
    "VHZ_OUT_OMEGA_M_REF",
    "VHZ_OUT_OMEGA_U",
    "VHZ_OUT_TAU_REF",
    "VhzLoopArgs",
    "compiled_sample_kernels",
    "dtc_kernel",
    "dtc_sample_kernel",
    "flux_estimator_kernel",
    "flux_hysteresis",
    "group_mean",
    "linear_range_amplitude",
    "pi_kernel",
    "sector_of",
    "setpoint_ramp",
    "switching_kernel",
    "switching_tables",
    "takahashi_table",
    "torque_estimate",
    "torque_hysteresis",
    "vhz_amplitude",
    "vhz_kernel",
    "vhz_sample_kernel",
]


# =========================================================================== kernels
# Plain-array functions, vectorised over n machines, numba.njit-compilable unchanged
# (register_jitable: callable from Python as they are, and from compiled kernels).


@register_jitable
def filtered_attitude(attitude, hull_q, alpha):
    """One sample of the levelling loop's inclinometer filter, in place: the hull's roll
    and pitch ``hull_q[3:5]`` [rad] through a first-order low-pass, ``attitude += α
    (θ − attitude)`` with ``α = 1 − exp(−T_s/τ)`` (exact for a held input; α = 1: no
    filter).  Returns the filtered attitude as a hull displacement (6,) (heave and the
    rest 0: the levelling acts on the legs' differences only)."""
    attitude[0] += alpha * (hull_q[3] - attitude[0])
    attitude[1] += alpha * (hull_q[4] - attitude[1])
    q = np.zeros(6)
    q[3] = attitude[0]
    q[4] = attitude[1]
    return q


@register_jitable
def levelling_correction(hull_q, v_set, gain, leg_xy, machine_leg):
    """Per-machine leg-speed correction of the levelling loop [m/s].

    The hull's height at each leg, ``z_k = q_z + θ_x y_k − θ_y x_k`` (small rotations;
    ``hull_q`` (6,) [m, rad]), measured against its mean over the legs: a corner that
    stands high lowers its leg slower (positive speed lowers the leg, which on the
    seabed lifts that corner), ``Δv_k = −gain (z_k − z̄)``, limited to ``|v_set|`` (the
    correction never reverses the leg).  Returns (n,) with each machine's leg's
    ``Δv``; zeros when ``gain`` is 0.
    """
    n = machine_leg.shape[0]
    out = np.zeros(n)
    n_legs = leg_xy.shape[0]
    if gain <= 0.0 or n_legs < 2:
        return out
    z = hull_q[2] + hull_q[3] * leg_xy[:, 1] - hull_q[4] * leg_xy[:, 0]
    dv = -gain * (z - np.mean(z))
    lim = abs(v_set)
    dv = np.minimum(np.maximum(dv, -lim), lim)
    for m in range(n):
        out[m] = dv[machine_leg[m]]
    return out


@register_jitable
def setpoint_ramp(t, v_set, t_ramp):
    """Leg speed setpoint v*(t) = v_set · min(t / t_ramp, 1) for t ≥ 0, 0 before [m/s].

    ``t_ramp <= 0`` gives the step ``v_set`` from t = 0.  Positive lowers the leg.
    """
    if t <= 0.0:
        return 0.0 if t_ramp > 0.0 else v_set
    if t_ramp <= 0.0 or t >= t_ramp:
        return v_set
    return v_set * t / t_ramp


@register_jitable
def group_mean(x, averaging):
    """Group average of ``x`` (n,) broadcast back to every machine: ``averaging @ x``.

    ``averaging`` is the (n, n) matrix of `group_averaging_matrix`.
    """
    return np.dot(averaging, x)


@register_jitable
def pi_kernel(error, integral, k_p, k_i, dt, y_min, y_max):
    """Discrete PI with output limits and clamping anti-windup.

    ``y = clip(k_p e + I, y_min, y_max)`` with the integral advanced by forward Euler,
    ``I ← I + k_i dt e``, except while the output is saturated and the error drives it
    further into saturation (conditional integration, Åström & Hägglund 2006, §3.5);
    ``I`` itself is kept within ``[y_min, y_max]``.

    Parameters
    ----------
    error, integral : (n,) arrays
        Error e and integral state I (units of the output).
    k_p, k_i : floats or (n,) arrays
        Proportional [y/e] and integral [y/(e s)] gains.
    dt : float
        Time since the previous sample [s].
    y_min, y_max : floats or (n,) arrays
        Output limits.

    Returns
    -------
    y, integral_new : (n,) arrays
    """
    candidate = integral + k_i * dt * error
    y_unlimited = k_p * error + candidate
    winding = ((y_unlimited > y_max) & (error > 0.0)) | ((y_unlimited < y_min) & (error < 0.0))
    integral_new = np.where(winding, integral, candidate)
    integral_new = np.minimum(np.maximum(integral_new, y_min), y_max)
    y = np.minimum(np.maximum(k_p * error + integral_new, y_min), y_max)
    return y, integral_new


@register_jitable
def linear_range_amplitude(v_dc, modulation_index_max):
    """Largest sinusoidal space-vector amplitude of a two-level VSI [V] (phase peak).

    ``modulation_index_max`` = 1/√3 for space-vector (or third-harmonic) modulation, the
    circle inscribed in the voltage hexagon; 1/2 for sine-triangle PWM.
    """
    return modulation_index_max * v_dc


@register_jitable
def vhz_amplitude(omega_e, u_rated, omega_e_rated, boost_ratio, u_max):
    """V/Hz voltage law with low-speed boost, limited to the inverter's linear range.

    ``|u| = u_n [b + (1 − b) |ω_e|/ω_n]``, so ``u_n`` at rated frequency and the boost
    ``b u_n`` at standstill (compensates the stator resistance drop), then ``min(·, u_max)``.

    Parameters
    ----------
    omega_e : (n,) array
        Electrical (supply) angular frequency [rad/s].
    u_rated : float
        Rated space-vector amplitude √(2/3) V_ll,n [V].
    omega_e_rated : float
        Rated electrical angular frequency [rad/s].
    boost_ratio : float
        b [-].
    u_max : float
        Amplitude limit [V] (`linear_range_amplitude`).

    Returns
    -------
    (n,) array
        Voltage space-vector amplitude [V].
    """
    amp = u_rated * (boost_ratio + (1.0 - boost_ratio) * np.abs(omega_e) / omega_e_rated)
    return np.minimum(amp, u_max)


@register_jitable
def vhz_kernel(theta_u, omega_e, u_rated, omega_e_rated, boost_ratio, u_max):
    """Voltage command of the ideal sinusoidal V/Hz output at the sample instant.

    Parameters
    ----------
    theta_u : (n,) array
        Angle of the voltage vector at the sample instant [rad] (continued from the
        previous hold: the held voltage turned at its ω_u).
    omega_e : (n,) array
        New electrical frequency [rad/s], the rotation rate of the voltage over the hold.
    u_rated, omega_e_rated, boost_ratio, u_max : floats
        As in `vhz_amplitude`.

    Returns
    -------
    u0_s_ab : (n, 2) array
        Voltage at the sample instant [V]; over the hold u(t) = u0 e^{jω_e (t − t_k)}.
    """
    u0 = sinusoidal_voltage_ab(vhz_amplitude(omega_e, u_rated, omega_e_rated, boost_ratio, u_max), theta_u)
    return u0


@register_jitable
def flux_estimator_kernel(lambda_s_hat_ab, lambda_r_cm_ab, u_prev_ab, i_prev_ab, i_s_ab, omega_m,
                          dt, omega_c, R_s, R_r, L_s, L_r, L_m, pole_pairs):
    """Stator-flux estimator: voltage model with a low-frequency current-model correction.

    Voltage model (eq. 4.3a integrated over the held sample, trapezoidal current):
    ``λ_v = λ̂ + dt (u_prev − R_s (i_prev + i)/2)``.  Current model: the rotor flux from
    eq. 4.3b with ``i_r = (λ_r − L_m i_s)/L_r``, ``dλ_r/dt = (L_m i_s − λ_r)/τ_r + jω_r λ_r``
    (τ_r = L_r/R_r, ω_r = p/2 ω_m measured), advanced exactly for the mean current, and
    ``λ_s,cm = σL_s i_s + (L_m/L_r) λ_r``.  The estimate is pulled towards the current
    model with the first-order rate ω_c: ``λ̂ = λ_v + (1 − e^{−ω_c dt})(λ_s,cm − λ_v)``,
    i.e. λ̂ = s/(s+ω_c) · λ_vm + ω_c/(s+ω_c) · λ_cm (a Jansen–Lorenz type blend): the
    current model below ω_c (standstill, where the pure integrator drifts on any current
    or voltage offset), the voltage model above it.  A constant current offset Δi then
    gives a bounded error ≤ R_s|Δi|/ω_c + |λ_cm error| instead of a ramp R_s Δi t.

    Parameters
    ----------
    lambda_s_hat_ab : (n, 2) array
        Estimate at the previous sample [Wb].
    lambda_r_cm_ab : (n, 2) array
        Current-model rotor flux at the previous sample [Wb].
    u_prev_ab : (n, 2) array
        Voltage applied (held) since the previous sample [V].
    i_prev_ab, i_s_ab : (n, 2) arrays
        Measured stator currents at the previous and this sample [A].
    omega_m : (n,) array
        Measured rotor speed [rad/s].
    dt : float
        Time since the previous sample [s].
    omega_c : float
        Crossover angular frequency [rad/s] (0: pure voltage model).
    R_s, R_r, L_s, L_r, L_m, pole_pairs : (n,) arrays or floats
        Machine model of the controller (as `salacia.drives.machine.machine_rhs`).

    Returns
    -------
    lambda_s_hat_ab, lambda_r_cm_ab, lambda_s_cm_ab : (n, 2) arrays
        New estimate, new current-model rotor flux, current-model stator flux [Wb].
    """
    n = i_s_ab.shape[0]
    i_mean_a = 0.5 * (i_prev_ab[:, 0] + i_s_ab[:, 0])
    i_mean_b = 0.5 * (i_prev_ab[:, 1] + i_s_ab[:, 1])
    # voltage model, eq. 4.3a
    lv_a = lambda_s_hat_ab[:, 0] + dt * (u_prev_ab[:, 0] - R_s * i_mean_a)
    lv_b = lambda_s_hat_ab[:, 1] + dt * (u_prev_ab[:, 1] - R_s * i_mean_b)
    # current model, eq. 4.3b: dλ_r/dt = a λ_r + (R_r L_m / L_r) i_s, a = −R_r/L_r + jω_r
    a = -R_r / L_r + 1j * (pole_pairs * omega_m)
    e_a = np.exp(a * dt)
    psi_r = lambda_r_cm_ab[:, 0] + 1j * lambda_r_cm_ab[:, 1]
    i_mean = i_mean_a + 1j * i_mean_b
    psi_r = e_a * psi_r + (e_a - 1.0) / a * (R_r * L_m / L_r) * i_mean
    sigma_ls = L_s - L_m * L_m / L_r
    kr = L_m / L_r
    lc_a = sigma_ls * i_s_ab[:, 0] + kr * psi_r.real
    lc_b = sigma_ls * i_s_ab[:, 1] + kr * psi_r.imag
    g = 1.0 - np.exp(-omega_c * dt)
    lambda_new = np.empty((n, 2))
    lambda_new[:, 0] = lv_a + g * (lc_a - lv_a)
    lambda_new[:, 1] = lv_b + g * (lc_b - lv_b)
    lambda_r_new = np.empty((n, 2))
    lambda_r_new[:, 0] = psi_r.real
    lambda_r_new[:, 1] = psi_r.imag
    lambda_cm = np.empty((n, 2))
    lambda_cm[:, 0] = lc_a
    lambda_cm[:, 1] = lc_b
    return lambda_new, lambda_r_new, lambda_cm


@register_jitable
def torque_estimate(lambda_s_ab, i_s_ab, pole_pairs):
    """τ̂ = 3/2 · p/2 · (λ̂_s × i_s) [N m] (eq. 4.5 with the Krause sign of `salacia.drives.machine`)."""
    return 1.5 * pole_pairs * (lambda_s_ab[:, 0] * i_s_ab[:, 1] - lambda_s_ab[:, 1] * i_s_ab[:, 0])


@register_jitable
def flux_hysteresis(error, d_prev, band):
    """Two-level flux comparator: +1 (increase) / −1 (decrease) [-].

    ``error = λ* − |λ̂|``; switches to +1 when ``error > band/2``, to −1 when
    ``error < −band/2``, holds ``d_prev`` inside the band (``band`` = full width [Wb]).
    """
    half = 0.5 * band
    return np.where(error > half, 1, np.where(error < -half, -1, d_prev))


@register_jitable
def torque_hysteresis(error, d_prev, band):
    """Three-level torque comparator: +1 / 0 / −1 [-] (Takahashi & Noguchi 1986).

    ``error = τ* − τ̂``: +1 when ``error ≥ band/2``, −1 when ``error ≤ −band/2``; a +1
    demand is held until the error falls to 0 (then 0, the zero vector), a −1 demand until
    it rises to 0; otherwise ``d_prev`` is held.  Works for either direction of rotation:
    at positive speed the zero vector lowers the torque, at negative speed it raises it.
    """
    half = 0.5 * band
    d = np.where((d_prev == 1) & (error <= 0.0), 0, d_prev)
    d = np.where((d == -1) & (error >= 0.0), 0, d)
    d = np.where(error >= half, 1, d)
    d = np.where(error <= -half, -1, d)
    return d


@register_jitable
def sector_of(lambda_ab):
    """Sector 0..5 of the stator flux: sector k spans [(k − ½)·60°, (k + ½)·60°) around k·60°."""
    theta = np.arctan2(lambda_ab[:, 1], lambda_ab[:, 0])
    k = np.floor((theta + np.pi / 6.0) / (np.pi / 3.0)).astype(np.int64)
    return k % 6


@register_jitable
def switching_kernel(sector, d_lambda, d_tau, bits_prev, table_flat, active_state, state_bits,
                     zero_low, zero_high):
    """Switching-table lookup with the zero vector that switches the fewest inverter legs.

    Parameters
    ----------
    sector : (n,) int array
        Flux sector 0..5 (`sector_of`).
    d_lambda, d_tau : (n,) int arrays
        Flux (+1/−1) and torque (+1/0/−1) demands.
    bits_prev : (n, 3) int array
        Previous switching state (a, b, c) of each inverter.
    table_flat : (36,) int array
        `takahashi_table` flattened: active vector number 0..5 (vector k at k·60°) or −1
        for a zero vector, index ``(sector * 2 + (1 − d_λ)/2) * 3 + (1 − d_τ)``.
    active_state : (6,) int array
        Switching-state index (row of ``state_bits``) of active vector k.
    state_bits : (8, 3) int array
        Bits (a, b, c) of every switching state.
    zero_low, zero_high : int
        Indices of the zero states 000 and 111.

    Returns
    -------
    state : (n,) int array
        Chosen switching-state index.
    bits : (n, 3) int array
    n_switched : (n,) int array
        Inverter legs that change state at this sample.
    """
    col_lambda = (1 - d_lambda) // 2
    col_tau = 1 - d_tau
    vec = table_flat[(sector * 2 + col_lambda) * 3 + col_tau]
    ones_prev = bits_prev[:, 0] + bits_prev[:, 1] + bits_prev[:, 2]
    # 000 costs ones_prev leg transitions, 111 costs 3 − ones_prev: choose the cheaper
    zero = np.where(ones_prev <= 1, zero_low, zero_high)
    state = np.where(vec >= 0, active_state[np.maximum(vec, 0)], zero)
    bits = state_bits[state]
    n_switched = (np.abs(bits[:, 0] - bits_prev[:, 0]) + np.abs(bits[:, 1] - bits_prev[:, 1])
                  + np.abs(bits[:, 2] - bits_prev[:, 2]))
    return state, bits, n_switched


@register_jitable
def dtc_kernel(lambda_s_hat_ab, lambda_r_cm_ab, u_prev_ab, i_prev_ab, i_s_ab, omega_m, tau_ref,
               d_lambda_prev, d_tau_prev, bits_prev, lambda_ref, lambda_band, tau_band, dt, omega_c,
               v_dc, R_s, R_r, L_s, L_r, L_m, pole_pairs, table_flat, active_state, state_bits,
               state_u_unit_ab, zero_low, zero_high):
    """One DTC sample of n machines: estimate, compare, select (Takahashi & Noguchi 1986).

    Parameters
    ----------
    lambda_s_hat_ab, lambda_r_cm_ab, u_prev_ab, i_prev_ab, i_s_ab, omega_m : arrays
        As in `flux_estimator_kernel`.
    dt, omega_c, R_s, R_r, L_s, L_r, L_m, pole_pairs : floats or (n,) arrays
        As in `flux_estimator_kernel`.
    tau_ref : (n,) array
        Torque reference [N m].
    d_lambda_prev, d_tau_prev : (n,) int arrays
        Comparator outputs at the previous sample.
    bits_prev : (n, 3) int array
        Previous switching states.
    lambda_ref, lambda_band, tau_band : floats or (n,) arrays
        Flux reference [Wb], full flux band [Wb], full torque band [N m].
    v_dc : float
        DC-link voltage [V].
    table_flat, active_state, state_bits, zero_low, zero_high
        As in `switching_kernel`.
    state_u_unit_ab : (8, 2) array
        αβ voltage of every switching state for v_dc = 1 V.

    Returns
    -------
    lambda_s_hat_ab, lambda_r_cm_ab : (n, 2) arrays
        Updated estimates [Wb].
    tau_hat : (n,) array
        Estimated torque [N m].
    d_lambda, d_tau, sector, state : (n,) int arrays
    bits : (n, 3) int array
    u_ab : (n, 2) array
        Voltage to hold until the next sample [V].
    n_switched : (n,) int array
    """
    lam, lam_r, lam_cm = flux_estimator_kernel(lambda_s_hat_ab, lambda_r_cm_ab, u_prev_ab, i_prev_ab,
                                               i_s_ab, omega_m, dt, omega_c, R_s, R_r, L_s, L_r, L_m,
                                               pole_pairs)
    tau_hat = torque_estimate(lam, i_s_ab, pole_pairs)
    lam_mag = np.sqrt(lam[:, 0] ** 2 + lam[:, 1] ** 2)
    d_lambda = flux_hysteresis(lambda_ref - lam_mag, d_lambda_prev, lambda_band)
    d_tau = torque_hysteresis(tau_ref - tau_hat, d_tau_prev, tau_band)
    sector = sector_of(lam)
    state, bits, n_switched = switching_kernel(sector, d_lambda, d_tau, bits_prev, table_flat,
                                               active_state, state_bits, zero_low, zero_high)
    u_ab = v_dc * state_u_unit_ab[state]
    return lam, lam_r, tau_hat, d_lambda, d_tau, sector, state, bits, u_ab, n_switched


# Whole-sample kernels: one call per controller sample (compiled by `compiled_sample_kernels`).
# Controller state lives in packed arrays updated in place, so a sample allocates only
# its outputs; the parameters come as packed vectors too (numba-friendly: no objects).
# Every packed array is indexed through the constants below (module-level ints, which
# numba treats as compile-time constants); a field of k > 1 columns or entries spans
# ``[X, X + k)``.

# DTC ``state_f`` (n, DTC_F_SIZE) float: one row per machine
DTC_F_LAMBDA_S_HAT = 0  # estimated stator flux λ̂_s α, β [Wb] (2 columns)
DTC_F_LAMBDA_R = 2      # current-model rotor flux λ_r α, β [Wb] (2 columns)
DTC_F_U_HELD = 4        # voltage held since the previous sample α, β [V] (2 columns)
DTC_F_I_PREV = 6        # stator current at the previous sample α, β [A] (2 columns)
DTC_F_INTEGRAL = 8      # speed-PI integral [N m]
DTC_F_SIZE = 9

# DTC ``state_i`` (n, DTC_I_SIZE) int64: one row per machine
DTC_I_D_LAMBDA = 0      # flux comparator output +1/−1
DTC_I_D_TAU = 1         # torque comparator output +1/0/−1
DTC_I_BITS = 2          # inverter leg states a, b, c (3 columns)
DTC_I_SIZE = 5

# DTC ``design`` (DTC_DESIGN_SIZE,) float
DTC_DESIGN_LAMBDA_REF = 0   # flux reference λ* [Wb]
DTC_DESIGN_LAMBDA_BAND = 1  # full flux hysteresis band [Wb]
DTC_DESIGN_TAU_BAND = 2     # full torque hysteresis band [N m]
DTC_DESIGN_OMEGA_C = 3      # flux-estimator crossover ω_c [rad/s]
DTC_DESIGN_K_P = 4          # speed PI k_p [N m s/rad]
DTC_DESIGN_K_I = 5          # speed PI k_i [N m/rad]
DTC_DESIGN_TAU_LIMIT = 6    # torque limit (speed-PI output limit ±) [N m]
DTC_DESIGN_SIZE = 7

# DTC ``machine`` (MACHINE_SIZE, n) float: one row per parameter, one column per machine
MACHINE_R_S = 0         # R_s [Ω]
MACHINE_R_R = 1         # R_r [Ω]
MACHINE_L_S = 2         # L_s [H]
MACHINE_L_R = 3         # L_r [H]
MACHINE_L_M = 4         # L_m [H]
MACHINE_POLE_PAIRS = 5  # p/2 [-]
MACHINE_SIZE = 6

# DTC ``lookup`` (LOOKUP_SIZE,) int64: switching tables of `switching_kernel`
LOOKUP_TABLE = 0        # `takahashi_table` flattened, 36 entries [LOOKUP_TABLE, LOOKUP_ACTIVE)
LOOKUP_ACTIVE = 36      # switching state of active vector k = 0..5, 6 entries [LOOKUP_ACTIVE, LOOKUP_ZERO_LOW)
LOOKUP_ZERO_LOW = 42    # switching state 000
LOOKUP_ZERO_HIGH = 43   # switching state 111
LOOKUP_SIZE = 44

# DTC sample outputs (`dtc_sample_kernel`, `_dtc_sample_loop`): ``out_f`` (DTC_OUT_F_SIZE, n)
DTC_OUT_TAU_REF = 0     # torque reference τ* [N m]
DTC_OUT_TAU_HAT = 1     # estimated torque τ̂ [N m]
DTC_OUT_OMEGA_E = 2     # estimated rotor-flux speed ω_e [rad/s]
DTC_OUT_OMEGA_M_REF = 3  # rotor speed reference ω_m* [rad/s]
DTC_OUT_F_SIZE = 4
# ... and ``out_i`` (DTC_OUT_I_SIZE, n) int8
DTC_OUT_SECTOR = 0      # flux sector 0..5
DTC_OUT_N_SWITCHED = 1  # inverter legs switched at this sample
DTC_OUT_I_SIZE = 2

# V/Hz ``state_f`` (n, VHZ_F_SIZE) float: one row per machine
VHZ_F_THETA_U = 0       # voltage angle at the previous sample θ_u [rad]
VHZ_F_OMEGA_U = 1       # its rotation rate over the hold ω_u [rad/s]
VHZ_F_INTEGRAL = 2      # speed-PI integral [N m] (closed loop)
VHZ_F_SIZE = 3

# V/Hz ``design`` (VHZ_DESIGN_SIZE,) float
VHZ_DESIGN_U_RATED = 0        # rated voltage amplitude u_n [V]
VHZ_DESIGN_OMEGA_E_RATED = 1  # rated electrical frequency ω_e,n [rad/s]
VHZ_DESIGN_BOOST = 2          # boost ratio b [-]
VHZ_DESIGN_M_MAX = 3          # linear-range modulation index [-] (|u|_max = index · v_DC)
VHZ_DESIGN_K_P = 4            # speed PI k_p [N m s/rad]
VHZ_DESIGN_K_I = 5            # speed PI k_i [N m/rad]
VHZ_DESIGN_Y_LIMIT = 6        # PI output limit ± K_slip ω_sl,max [N m]
VHZ_DESIGN_K_SLIP = 7         # small-slip torque constant K_slip [N m s/rad]
VHZ_DESIGN_SIZE = 8

# V/Hz sample outputs (`vhz_sample_kernel`): ``out_f`` (VHZ_OUT_F_SIZE, n)
VHZ_OUT_OMEGA_U = 0     # rotation rate of the held voltage ω_u = ω_e [rad/s]
VHZ_OUT_OMEGA_E = 1     # electrical frequency ω_e [rad/s]
VHZ_OUT_TAU_REF = 2     # PI output K_slip ω_sl [N m] (NaN open loop)
VHZ_OUT_OMEGA_M_REF = 3  # rotor speed reference ω_m* [rad/s]
VHZ_OUT_F_SIZE = 4


@register_jitable
def dtc_sample_kernel(state_f, state_i, i_s_ab, omega_m, tau_ext, use_speed_loop, w_ref, dt, v_dc,
                      design, machine, averaging, lookup, state_bits, state_u_unit_ab):
    """One complete DTC sample: group speed PI, estimator, comparators, table (in place).

    Parameters
    ----------
    state_f : (n, DTC_F_SIZE) float array
        Controller state (``DTC_F_*`` layout above), updated in place.
    state_i : (n, DTC_I_SIZE) int array
        Comparator and switching states (``DTC_I_*`` layout above), updated in place.
    i_s_ab : (n, 2) array
        Measured stator currents [A].
    omega_m : (n,) array
        Measured rotor speeds [rad/s].
    tau_ext : (n,) array
        Torque reference [N m] used when ``use_speed_loop`` is False.
    use_speed_loop : bool
        True: τ* from the speed PI on the group-mean speed (``averaging`` @ ω_m).
    w_ref : float
        Rotor speed reference [rad/s].
    dt, v_dc : float
        Time since the previous sample [s], DC-link voltage [V].
    design : (DTC_DESIGN_SIZE,) array
        λ* [Wb], flux band [Wb], torque band [N m], ω_c [rad/s], k_p [N m s/rad],
        k_i [N m/rad], torque limit [N m] (``DTC_DESIGN_*``).
    machine : (MACHINE_SIZE, n) array
        Rows R_s, R_r, L_s, L_r, L_m, p/2 (``MACHINE_*``).
    averaging : (n, n) array
        `group_averaging_matrix`.
    lookup : (LOOKUP_SIZE,) int array
        `takahashi_table` flattened (36), active-vector states (6), zero states 000, 111
        (``LOOKUP_*``).
    state_bits, state_u_unit_ab
        As in `dtc_kernel`.

    Returns
    -------
    u_ab : (n, 2) array
        Voltage to hold [V].
    lambda_s_hat_ab : (n, 2) array
        Estimated stator flux [Wb].
    out_f : (DTC_OUT_F_SIZE, n) array
        Rows τ* [N m], τ̂ [N m], estimated rotor-flux speed ω_e [rad/s], ω_m* [rad/s]
        (``DTC_OUT_TAU_REF``, ``DTC_OUT_TAU_HAT``, ``DTC_OUT_OMEGA_E``, ``DTC_OUT_OMEGA_M_REF``).
    out_i : (DTC_OUT_I_SIZE, n) int8 array
        Rows flux sector, inverter legs switched (``DTC_OUT_SECTOR``, ``DTC_OUT_N_SWITCHED``).
    bits : (n, 3) int8 array
        Switching states (a, b, c).
    """
    n = i_s_ab.shape[0]
    R_r = machine[MACHINE_R_R]
    L_r = machine[MACHINE_L_R]
    L_m = machine[MACHINE_L_M]
    pole_pairs = machine[MACHINE_POLE_PAIRS]
    if use_speed_loop:
        w_avg = group_mean(omega_m, averaging)
        tau_ref, integral = pi_kernel(w_ref - w_avg, state_f[:, DTC_F_INTEGRAL].copy(), design[DTC_DESIGN_K_P],
                                      design[DTC_DESIGN_K_I], dt, -design[DTC_DESIGN_TAU_LIMIT],
                                      design[DTC_DESIGN_TAU_LIMIT])
        state_f[:, DTC_F_INTEGRAL] = integral
    else:
        tau_ref = tau_ext.copy()
    (lam, lam_r, tau_hat, d_lambda, d_tau, sector, state, bits, u_ab,
     n_switched) = dtc_kernel(state_f[:, DTC_F_LAMBDA_S_HAT:DTC_F_LAMBDA_S_HAT + 2],
                              state_f[:, DTC_F_LAMBDA_R:DTC_F_LAMBDA_R + 2],
                              state_f[:, DTC_F_U_HELD:DTC_F_U_HELD + 2],
                              state_f[:, DTC_F_I_PREV:DTC_F_I_PREV + 2], i_s_ab, omega_m, tau_ref,
                              state_i[:, DTC_I_D_LAMBDA], state_i[:, DTC_I_D_TAU],
                              state_i[:, DTC_I_BITS:DTC_I_BITS + 3], design[DTC_DESIGN_LAMBDA_REF],
                              design[DTC_DESIGN_LAMBDA_BAND], design[DTC_DESIGN_TAU_BAND], dt,
                              design[DTC_DESIGN_OMEGA_C], v_dc, machine[MACHINE_R_S], R_r, machine[MACHINE_L_S],
                              L_r, L_m, pole_pairs, lookup[LOOKUP_TABLE:LOOKUP_ACTIVE],
                              lookup[LOOKUP_ACTIVE:LOOKUP_ZERO_LOW], state_bits, state_u_unit_ab,
                              lookup[LOOKUP_ZERO_LOW], lookup[LOOKUP_ZERO_HIGH])
    state_f[:, DTC_F_LAMBDA_S_HAT:DTC_F_LAMBDA_S_HAT + 2] = lam
    state_f[:, DTC_F_LAMBDA_R:DTC_F_LAMBDA_R + 2] = lam_r
    state_f[:, DTC_F_U_HELD:DTC_F_U_HELD + 2] = u_ab
    state_f[:, DTC_F_I_PREV:DTC_F_I_PREV + 2] = i_s_ab
    state_i[:, DTC_I_D_LAMBDA] = d_lambda
    state_i[:, DTC_I_D_TAU] = d_tau
    state_i[:, DTC_I_BITS:DTC_I_BITS + 3] = bits
    out_f = np.empty((DTC_OUT_F_SIZE, n))
    out_f[DTC_OUT_TAU_REF] = tau_ref
    out_f[DTC_OUT_TAU_HAT] = tau_hat
    # rotor-flux speed of the current model: ω_r + R_r L_m (λ_r × i_s)/(L_r |λ_r|²)
    lr2 = lam_r[:, 0] ** 2 + lam_r[:, 1] ** 2 + 1e-30
    out_f[DTC_OUT_OMEGA_E] = pole_pairs * omega_m + R_r * L_m / L_r * (lam_r[:, 0] * i_s_ab[:, 1]
                                                                       - lam_r[:, 1] * i_s_ab[:, 0]) / lr2
    out_f[DTC_OUT_OMEGA_M_REF] = w_ref
    out_i = np.empty((DTC_OUT_I_SIZE, n), dtype=np.int8)
    out_i[DTC_OUT_SECTOR] = sector.astype(np.int8)
    out_i[DTC_OUT_N_SWITCHED] = n_switched.astype(np.int8)
    return u_ab, lam, out_f, out_i, bits.astype(np.int8)


@register_jitable
def vhz_sample_kernel(state_f, omega_m, closed_loop, w_ref, dt, v_dc, design, pole_pairs, averaging):
    """One complete V/Hz sample (open or slip-regulated closed loop), state in place.

    Parameters
    ----------
    state_f : (n, VHZ_F_SIZE) float array
        Voltage angle at the previous sample [rad], its rotation rate ω_u [rad/s],
        speed-PI integral [N m] (``VHZ_F_*`` layout above); updated in place.
    omega_m : (n,) array
        Measured rotor speeds [rad/s] (closed loop only).
    closed_loop : bool
    w_ref : float
        Rotor speed reference [rad/s].
    dt, v_dc : float
        Time since the previous sample [s], DC-link voltage [V].
    design : (VHZ_DESIGN_SIZE,) array
        u_n [V], ω_e,n [rad/s], boost ratio [-], linear-range modulation index [-]
        (|u|_max = index · v_DC), k_p, k_i, PI output limit [N m], K_slip [N m s/rad]
        (``VHZ_DESIGN_*``).
    pole_pairs : (n,) array
    averaging : (n, n) array

    Returns
    -------
    u0_s_ab : (n, 2) array
        Voltage at t_k [V]; over the hold u0 e^{jω_e (t − t_k)}.
    out_f : (VHZ_OUT_F_SIZE, n) array
        Rows ω_u = ω_e [rad/s], ω_e [rad/s], PI output K_slip ω_sl (NaN open loop) [N m],
        ω_m* [rad/s] (``VHZ_OUT_OMEGA_U``, ``VHZ_OUT_OMEGA_E``, ``VHZ_OUT_TAU_REF``,
        ``VHZ_OUT_OMEGA_M_REF``).
    """
    n = omega_m.shape[0]
    # the held voltage kept turning at its ω_u since the previous sample
    theta = np.mod(state_f[:, VHZ_F_THETA_U] + state_f[:, VHZ_F_OMEGA_U] * dt, 2.0 * np.pi)
    if closed_loop:
        w_avg = group_mean(omega_m, averaging)
        y, integral = pi_kernel(w_ref - w_avg, state_f[:, VHZ_F_INTEGRAL].copy(), design[VHZ_DESIGN_K_P],
                                design[VHZ_DESIGN_K_I], dt, -design[VHZ_DESIGN_Y_LIMIT],
                                design[VHZ_DESIGN_Y_LIMIT])
        state_f[:, VHZ_F_INTEGRAL] = integral
        omega_e = pole_pairs * w_avg + y / design[VHZ_DESIGN_K_SLIP]
        tau_ref = y
    else:
        omega_e = pole_pairs * w_ref
        tau_ref = np.full(n, np.nan)
    u0 = vhz_kernel(theta, omega_e, design[VHZ_DESIGN_U_RATED], design[VHZ_DESIGN_OMEGA_E_RATED],
                    design[VHZ_DESIGN_BOOST], design[VHZ_DESIGN_M_MAX] * v_dc)
    state_f[:, VHZ_F_THETA_U] = theta
    state_f[:, VHZ_F_OMEGA_U] = omega_e
    out_f = np.empty((VHZ_OUT_F_SIZE, n))
    out_f[VHZ_OUT_OMEGA_U] = omega_e
    out_f[VHZ_OUT_OMEGA_E] = omega_e
    out_f[VHZ_OUT_TAU_REF] = tau_ref
    out_f[VHZ_OUT_OMEGA_M_REF] = w_ref
    return u0, out_f


def _dtc_sample_loop(state_f, state_i, i_s_ab, omega_m, tau_ext, use_speed_loop, w_ref, dt, v_dc,
                     design, machine, averaging, lookup, state_bits, state_u_unit_ab):
    """`dtc_sample_kernel` written machine by machine for numba (same arguments and results):
    `dtc_sample_into` with new output arrays.

    The vectorised kernels above are the reference; this scalar form avoids their ~150
    temporary arrays per sample (~10 µs for 18 machines), which dominate the 25 kHz cost.
    Compiled only (a Python loop over machines otherwise); tests/test_control.py checks
    that it reproduces `dtc_sample_kernel` to rounding.
    """
    n = i_s_ab.shape[0]
    avg_start, avg_index, avg_weight = averaging_rows(averaging)
    u_ab = np.empty((n, 2))
    lam_out = np.empty((n, 2))
    out_f = np.empty((DTC_OUT_F_SIZE, n))
    out_i = np.empty((DTC_OUT_I_SIZE, n), dtype=np.int8)
    bits_out = np.empty((n, 3), dtype=np.int8)
    dtc_sample_into(state_f, state_i, i_s_ab, omega_m, tau_ext, use_speed_loop, w_ref, dt, v_dc, design, machine,
                    avg_start, avg_index, avg_weight, lookup, state_bits, state_u_unit_ab,
                    u_ab, lam_out, out_f, out_i, bits_out)
    return u_ab, lam_out, out_f, out_i, bits_out


@register_jitable
def averaging_rows(averaging):
    """The non-zero entries of a `group_averaging_matrix` (n, n) by rows, in ascending column
    order: ``(start (n+1,), index, weight)``, row m's entries at ``start[m]:start[m+1]``.  A
    group mean over them adds the same products in the same order as the dense row (the
    zeros add nothing), at the cost of the group's size instead of n."""
    n = averaging.shape[0]
    start = np.zeros(n + 1, dtype=np.int64)
    for m in range(n):
        count = 0
        for j in range(n):
            if averaging[m, j] != 0.0:
                count += 1
        start[m + 1] = start[m] + count
    index = np.empty(start[n], dtype=np.int64)
    weight = np.empty(start[n])
    q = 0
    for m in range(n):
        for j in range(n):
            if averaging[m, j] != 0.0:
                index[q] = j
                weight[q] = averaging[m, j]
                q += 1
    return start, index, weight


@register_jitable
def dtc_sample_into(state_f, state_i, i_s_ab, omega_m, tau_ext, use_speed_loop, w_ref, dt, v_dc,
                    design, machine, avg_start, avg_index, avg_weight, lookup, state_bits, state_u_unit_ab,
                    u_ab, lam_out, out_f, out_i, bits_out):
    """One DTC sample of every machine (`dtc_sample_kernel`'s arguments and results), into the
    given output arrays and with the group means over `averaging_rows`: no allocation, for
    the compiled fast path at every controller sample."""
    n = i_s_ab.shape[0]
    lambda_ref, lambda_band = design[DTC_DESIGN_LAMBDA_REF], design[DTC_DESIGN_LAMBDA_BAND]
    tau_band, omega_c = design[DTC_DESIGN_TAU_BAND], design[DTC_DESIGN_OMEGA_C]
    k_p, k_i, tau_limit = design[DTC_DESIGN_K_P], design[DTC_DESIGN_K_I], design[DTC_DESIGN_TAU_LIMIT]
    g = 1.0 - math.exp(-omega_c * dt)
    for m in range(n):
        R_s, R_r, L_s, L_r, L_m, pp = (machine[MACHINE_R_S, m], machine[MACHINE_R_R, m], machine[MACHINE_L_S, m],
                                       machine[MACHINE_L_R, m], machine[MACHINE_L_M, m],
                                       machine[MACHINE_POLE_PAIRS, m])
        w_m = omega_m[m]
        # speed PI on the group mean (pi_kernel: conditional integration)
        if use_speed_loop:
            w_avg = 0.0
            for q in range(avg_start[m], avg_start[m + 1]):
                w_avg += avg_weight[q] * omega_m[avg_index[q]]
            e = w_ref[m] - w_avg
            candidate = state_f[m, DTC_F_INTEGRAL] + k_i * dt * e
            y_unlimited = k_p * e + candidate
            winding = (y_unlimited > tau_limit and e > 0.0) or (y_unlimited < -tau_limit and e < 0.0)
            integral = state_f[m, DTC_F_INTEGRAL] if winding else candidate
            integral = min(max(integral, -tau_limit), tau_limit)
            state_f[m, DTC_F_INTEGRAL] = integral
            tau_ref = min(max(k_p * e + integral, -tau_limit), tau_limit)
        else:
            tau_ref = tau_ext[m]
        # estimator (flux_estimator_kernel)
        i_a, i_b = i_s_ab[m, 0], i_s_ab[m, 1]
        im_a = 0.5 * (state_f[m, DTC_F_I_PREV] + i_a)
        im_b = 0.5 * (state_f[m, DTC_F_I_PREV + 1] + i_b)
        lv_a = state_f[m, DTC_F_LAMBDA_S_HAT] + dt * (state_f[m, DTC_F_U_HELD] - R_s * im_a)
        lv_b = state_f[m, DTC_F_LAMBDA_S_HAT + 1] + dt * (state_f[m, DTC_F_U_HELD + 1] - R_s * im_b)
        a = complex(-R_r / L_r, pp * w_m)
        e_a = cmath.exp(a * dt)
        psi_r = (e_a * complex(state_f[m, DTC_F_LAMBDA_R], state_f[m, DTC_F_LAMBDA_R + 1])
                 + (e_a - 1.0) / a * (R_r * L_m / L_r) * complex(im_a, im_b))
        sigma_ls = L_s - L_m * L_m / L_r
        kr = L_m / L_r
        lc_a = sigma_ls * i_a + kr * psi_r.real
        lc_b = sigma_ls * i_b + kr * psi_r.imag
        lam_a = lv_a + g * (lc_a - lv_a)
        lam_b = lv_b + g * (lc_b - lv_b)
        tau_hat = 1.5 * pp * (lam_a * i_b - lam_b * i_a)
        # comparators (flux_hysteresis, torque_hysteresis)
        err = lambda_ref - math.sqrt(lam_a * lam_a + lam_b * lam_b)
        d_lambda = state_i[m, DTC_I_D_LAMBDA]
        if err > 0.5 * lambda_band:
            d_lambda = 1
        elif err < -0.5 * lambda_band:
            d_lambda = -1
        err = tau_ref - tau_hat
        d_tau = state_i[m, DTC_I_D_TAU]
        if d_tau == 1 and err <= 0.0:
            d_tau = 0
        if d_tau == -1 and err >= 0.0:
            d_tau = 0
        if err >= 0.5 * tau_band:
            d_tau = 1
        if err <= -0.5 * tau_band:
            d_tau = -1
        # sector and table (sector_of, switching_kernel)
        sector = int(math.floor((math.atan2(lam_b, lam_a) + math.pi / 6.0) / (math.pi / 3.0))) % 6
        vec = lookup[LOOKUP_TABLE + (sector * 2 + (1 - d_lambda) // 2) * 3 + (1 - d_tau)]
        ones_prev = state_i[m, DTC_I_BITS] + state_i[m, DTC_I_BITS + 1] + state_i[m, DTC_I_BITS + 2]
        if vec >= 0:
            state = lookup[LOOKUP_ACTIVE + vec]
        elif ones_prev <= 1:
            state = lookup[LOOKUP_ZERO_LOW]
        else:
            state = lookup[LOOKUP_ZERO_HIGH]
        n_switched = 0
        for leg in range(3):
            bit = state_bits[state, leg]
            n_switched += abs(bit - state_i[m, DTC_I_BITS + leg])
            state_i[m, DTC_I_BITS + leg] = bit
            bits_out[m, leg] = bit
        state_i[m, DTC_I_D_LAMBDA] = d_lambda
        state_i[m, DTC_I_D_TAU] = d_tau
        u_a = v_dc * state_u_unit_ab[state, 0]
        u_b = v_dc * state_u_unit_ab[state, 1]
        state_f[m, DTC_F_LAMBDA_S_HAT] = lam_a
        state_f[m, DTC_F_LAMBDA_S_HAT + 1] = lam_b
        state_f[m, DTC_F_LAMBDA_R] = psi_r.real
        state_f[m, DTC_F_LAMBDA_R + 1] = psi_r.imag
        state_f[m, DTC_F_U_HELD] = u_a
        state_f[m, DTC_F_U_HELD + 1] = u_b
        state_f[m, DTC_F_I_PREV] = i_a
        state_f[m, DTC_F_I_PREV + 1] = i_b
        u_ab[m, 0] = u_a
        u_ab[m, 1] = u_b
        lam_out[m, 0] = lam_a
        lam_out[m, 1] = lam_b
        out_f[DTC_OUT_TAU_REF, m] = tau_ref
        out_f[DTC_OUT_TAU_HAT, m] = tau_hat
        lr2 = psi_r.real * psi_r.real + psi_r.imag * psi_r.imag + 1e-30
        out_f[DTC_OUT_OMEGA_E, m] = pp * w_m + R_r * L_m / L_r * (psi_r.real * i_b - psi_r.imag * i_a) / lr2
        out_f[DTC_OUT_OMEGA_M_REF, m] = w_ref[m]
        out_i[DTC_OUT_SECTOR, m] = sector
        out_i[DTC_OUT_N_SWITCHED, m] = n_switched


#: what a compiled simulation loop needs of a controller (`loop_arguments`): the state
#: arrays (updated in place), the design and machine arrays of the whole-sample kernel, and
#: the setpoint ramp ``v*(t)`` (`setpoint_ramp`: ``v_set`` [m/s], ``t_ramp`` [s]) with
#: ``w_per_v`` the rotor speed per leg speed [rad/m]
VhzLoopArgs = namedtuple("VhzLoopArgs", ["state_f", "closed_loop", "design", "pole_pairs", "averaging",
                                         "v_set", "t_ramp", "w_per_v", "levelling"])
DtcLoopArgs = namedtuple("DtcLoopArgs", ["state_f", "state_i", "design", "machine", "averaging", "lookup",
                                         "state_bits", "state_u_unit_ab", "v_set", "t_ramp", "w_per_v",
                                         "levelling", "work"])
DtcWork = namedtuple("DtcWork", ["avg_start", "avg_index", "avg_weight", "u_ab", "lambda_s_hat_ab", "out_f",
                                 "out_i", "bits", "tau_ext", "omega_u", "n_switched"])
DtcWork.__doc__ = """The compiled DTC sample's work arrays (`dtc_work`): the group averaging as
`averaging_rows`, the outputs of `dtc_sample_into`, zero torque references and voltage
rotations, and the legs switched as floats; overwritten at every sample."""
LevellingArgs = namedtuple("LevellingArgs", ["gain", "leg_xy", "machine_leg", "alpha", "attitude"])
LevellingArgs.__doc__ = """The levelling loop of `levelling_correction`: ``gain`` [1/s] (0: off),
``leg_xy`` (n_legs, 2) the legs' axes on the hull [m], ``machine_leg`` (n,) each machine's leg;
its inclinometer filter (`filtered_attitude`): ``alpha`` = 1 − exp(−T_s/τ) per controller
sample and ``attitude`` (2,) the filtered roll and pitch [rad], updated in place."""

_COMPILED = {}


def dtc_work(averaging) -> DtcWork:
    """`DtcWork` for the machines of a `group_averaging_matrix` ``averaging`` (n, n)."""
    n = averaging.shape[0]
    start, index, weight = averaging_rows(np.ascontiguousarray(averaging, dtype=np.float64))
    return DtcWork(start, index, weight, np.empty((n, 2)), np.empty((n, 2)), np.empty((DTC_OUT_F_SIZE, n)),
                   np.empty((DTC_OUT_I_SIZE, n), dtype=np.int8), np.empty((n, 3), dtype=np.int8), np.zeros(n),
                   np.zeros(n), np.zeros(n))


def compiled_sample_kernels():
    """``{"dtc": ..., "vhz": ...}`` whole-sample kernels, numba-compiled once (disk cache).

    Falls back to the Python kernels when numba is missing or ``SALACIA_NO_JIT`` is set.
    """
    if not _COMPILED:
        import os

        if numba is None or os.environ.get("SALACIA_NO_JIT"):
            _COMPILED.update(dtc=dtc_sample_kernel, vhz=vhz_sample_kernel)
        else:
            _COMPILED.update(dtc=numba.njit(cache=True, nogil=True)(_dtc_sample_loop),
                             vhz=numba.njit(cache=True, nogil=True)(vhz_sample_kernel))
    return _COMPILED


# =========================================================================== tables


def takahashi_table():
    """DTC switching table (6 sectors, 2 flux demands, 3 torque demands) → active vector.

    Entry ``[k, f, t]``: sector k (flux around k·60°), flux demand ``f`` (0: increase,
    1: decrease), torque demand ``t`` (0: increase, 1: hold, 2: decrease); value: the
    active vector number j (vector at j·60°) or −1 for a zero vector.  Takahashi &
    Noguchi (1986), Table I; Buja & Kazmierkowski (2004), Table 1: with the vectors
    V1..V6 at 0°, 60°, … and sector N, (↑λ,↑τ) V_{N+1}, (↑λ,↓τ) V_{N−1}, (↓λ,↑τ) V_{N+2},
    (↓λ,↓τ) V_{N−2}, zero vector to hold the torque.
    """
    offsets = np.array([[1, 0, -1], [2, 0, -2]])
    table = np.empty((6, 2, 3), dtype=np.int64)
    for k in range(6):
        table[k] = (k + offsets) % 6
    table[:, :, 1] = -1
    return table


def switching_tables(state_bits, state_u_ab):
    """Lookup arrays of `switching_kernel` from an inverter's states and voltages.

    Parameters
    ----------
    state_bits : (8, 3) int array
        Bits (a, b, c) of the eight switching states (`salacia.drives.inverter.SWITCHING_STATES`).
    state_u_ab : (8, 2) array
        Their αβ voltages for some v_DC > 0 (`salacia.drives.inverter.switching_voltages_ab`).

    Returns
    -------
    active_state : (6,) int array
        State index of the active vector at k·60°, k = 0..5.
    zero_low, zero_high : int
        State indices of 000 and 111.
    state_u_unit_ab : (8, 2) array
        Voltages scaled to v_DC = 1 V.
    """
    state_bits = np.asarray(state_bits, dtype=np.int64)
    state_u_ab = np.asarray(state_u_ab, dtype=float)
    if state_bits.shape != (8, 3) or state_u_ab.shape != (8, 2):
        raise ValueError(f"switching states shaped {state_bits.shape} and voltages {state_u_ab.shape}: "
                         "expected (8, 3) and (8, 2)")
    ones = state_bits.sum(axis=1)
    zero_low = int(np.flatnonzero(ones == 0)[0])
    zero_high = int(np.flatnonzero(ones == 3)[0])
    mags = np.hypot(state_u_ab[:, 0], state_u_ab[:, 1])
    u_active = mags.max()
    angles = np.degrees(np.arctan2(state_u_ab[:, 1], state_u_ab[:, 0])) % 360.0
    active_state = np.empty(6, dtype=np.int64)
    for k in range(6):
        hit = np.flatnonzero((np.abs((angles - 60.0 * k + 180.0) % 360.0 - 180.0) < 1e-6)
                             & (mags > 0.5 * u_active))
        if hit.size != 1:
            raise ValueError(f"no unique active switching state at {60 * k} degrees")
        active_state[k] = hit[0]
    return active_state, zero_low, zero_high, state_u_ab / (1.5 * u_active)
