"""Squirrel-cage induction machines in the stationary αβ frame (thesis 4.2, C.2).

State of machine ``k``: stator and rotor flux linkages ``lambda_s_ab[k]``,
``lambda_r_ab[k]`` [Wb] in the stationary αβ frame (amplitude-invariant Clarke
transform, eq. 4.2), rotor quantities referred to the stator, per-phase T-equivalent
circuit with ``L_s = L_ls + L_m`` and ``L_r = L_lr + L_m`` [H].

Kernels (``machine_rhs``, ``currents``, ``torque``, ``flux_zoh_step``) take plain
arrays and floats only, are vectorised over ``n`` machines (fluxes and voltages shaped
``(n, 2)``, speeds and parameters shaped ``(n,)`` or scalars) and compile unchanged
with ``numba.njit``.

Torque sign (checked against Krause et al. 2013, and by a direct-on-line start in the
tests): with a positive-sequence supply the αβ voltage vector rotates counter-clockwise
(``+ω_e``), and the rotor equation (4.3b) carries ``+ω_r J λ_r``, so the field and the
rotor turn in the positive sense.  The torque driving the rotor that way is

    τ = 3/2 · p/2 · (λ_s × i_s) = 3/2 · p/2 · L_m (i_βs i_αr − i_αs i_βr),

Krause's ``T_e = 3/2 · P/2 · L_M (i_qs i'_dr − i_ds i'_qr)`` with his stationary frame
``q = α``, ``d = −β``.  The thesis' eq. 4.5 is the same expression with the opposite
sign (it would decelerate a positive-sequence start); we use the Krause sign.
"""

from __future__ import annotations

import cmath
import functools
import logging
import math
from dataclasses import dataclass, replace

import numpy as np
import xarray as xr
from scipy.integrate import solve_ivp
from scipy.optimize import least_squares

from salacia.jit import jitable as _jitable

logger = logging.getLogger(__name__)

__all__ = [
    "machine_rhs",
    "currents",
    "torque",
    "flux_zoh_step",
    "held_sample",
    "zoh_step_one",
    "sample_energy_one",
    "sample_energies",
    "magnetic_energy",
    "rotated_voltage",
    "shaft_loss_torque",
    "MachineParameters",
    "SteadyState",
    "steady_state",
    "breakdown",
    "simulate_direct_on_line",
    "torque_speed_quasi_static",
    "DataSheet",
    "DataSheetError",
    "Estimate",
    "estimate_parameters",
    "efficiency_limit",
    "STATOR_RESISTANCE_MIN_PU",
    "INPUT_POWER_TOLERANCE",
    "FIT_RESIDUAL_MAX",
    "krause_2250hp",
    "krause_load_step",
]


# --------------------------------------------------------------------------- kernels


@_jitable
def currents(lambda_s_ab, lambda_r_ab, L_s, L_r, L_m):
    """Stator and rotor currents from the flux linkages (eq. 4.4).

    Parameters
    ----------
    lambda_s_ab, lambda_r_ab : (n, 2) arrays
        Stator and rotor flux linkages [Wb], αβ frame.
    L_s, L_r, L_m : (n,) arrays or floats
        Stator, rotor (``L_l + L_m``) and magnetising inductances [H].

    Returns
    -------
    i_s_ab, i_r_ab : (n, 2) arrays
        Stator and rotor currents [A] (space-vector amplitude = phase peak).
    """
    inv_d = 1.0 / (L_s * L_r - L_m * L_m)
    i_s_ab = np.empty_like(lambda_s_ab)
    i_r_ab = np.empty_like(lambda_r_ab)
    # eq. 4.4a/b, component by component so that (n,) parameters broadcast over rows
    i_s_ab[:, 0] = (L_r * lambda_s_ab[:, 0] - L_m * lambda_r_ab[:, 0]) * inv_d
    i_s_ab[:, 1] = (L_r * lambda_s_ab[:, 1] - L_m * lambda_r_ab[:, 1]) * inv_d
    i_r_ab[:, 0] = (L_s * lambda_r_ab[:, 0] - L_m * lambda_s_ab[:, 0]) * inv_d
    i_r_ab[:, 1] = (L_s * lambda_r_ab[:, 1] - L_m * lambda_s_ab[:, 1]) * inv_d
    return i_s_ab, i_r_ab


@_jitable
def torque(lambda_s_ab, i_s_ab, pole_pairs):
    """Electromagnetic torque τ = 3/2 · p/2 · (λ_s × i_s) [N m] (eq. 4.5, Krause sign).

    Parameters
    ----------
    lambda_s_ab, i_s_ab : (n, 2) arrays
        Stator flux linkage [Wb] and stator current [A], αβ frame.
    pole_pairs : (n,) array or float
        p/2.

    Returns
    -------
    tau_m : (n,) array
        Torque on the rotor [N m], positive in the sense of a positive-sequence field.
    """
    return 1.5 * pole_pairs * (lambda_s_ab[:, 0] * i_s_ab[:, 1] - lambda_s_ab[:, 1] * i_s_ab[:, 0])


@_jitable
def machine_rhs(lambda_s_ab, lambda_r_ab, u_s_ab, omega_m, R_s, R_r, L_s, L_r, L_m, pole_pairs):
    """Flux derivatives, currents and torque of ``n`` machines (eqs. 4.3-4.5).

    Parameters
    ----------
    lambda_s_ab, lambda_r_ab : (n, 2) arrays
        Stator and rotor flux linkages [Wb].
    u_s_ab : (n, 2) array
        Stator voltage space vector [V] (phase peak), αβ frame.
    omega_m : (n,) array or float
        Rotor mechanical speed [rad/s]; electrical speed is ``pole_pairs * omega_m``.
    R_s, R_r : (n,) arrays or floats
        Stator and referred rotor resistances [Ω].
    L_s, L_r, L_m : (n,) arrays or floats
        Stator, rotor and magnetising inductances [H].
    pole_pairs : (n,) array or float
        p/2.

    Returns
    -------
    dlambda_s_ab, dlambda_r_ab : (n, 2) arrays
        Flux derivatives [V].
    i_s_ab, i_r_ab : (n, 2) arrays
        Currents [A].
    tau_m : (n,) array
        Electromagnetic torque [N m].
    """
    # numba.njit compiles it: `currents` and `torque` are register_jitable
    i_s_ab, i_r_ab = currents(lambda_s_ab, lambda_r_ab, L_s, L_r, L_m)  # eq. 4.4
    omega_r = pole_pairs * omega_m
    dlambda_s_ab = np.empty_like(lambda_s_ab)
    dlambda_r_ab = np.empty_like(lambda_r_ab)
    # eq. 4.3a
    dlambda_s_ab[:, 0] = u_s_ab[:, 0] - R_s * i_s_ab[:, 0]
    dlambda_s_ab[:, 1] = u_s_ab[:, 1] - R_s * i_s_ab[:, 1]
    # eq. 4.3b: -R_r i_r + ω_r J λ_r with J the +90° rotation
    dlambda_r_ab[:, 0] = -R_r * i_r_ab[:, 0] - omega_r * lambda_r_ab[:, 1]
    dlambda_r_ab[:, 1] = -R_r * i_r_ab[:, 1] + omega_r * lambda_r_ab[:, 0]
    return dlambda_s_ab, dlambda_r_ab, i_s_ab, i_r_ab, torque(lambda_s_ab, i_s_ab, pole_pairs)  # eq. 4.5


def flux_zoh_step(lambda_s_ab, lambda_r_ab, u0_s_ab, omega_u, omega_m, dt,
                  R_s, R_r, L_s, L_r, L_m, pole_pairs):
    """Exact flux update over ``dt`` for constant speed and a rotating-or-held voltage.

    Solves eq. 4.3 exactly in complex-vector form, ``ψ = ψ_α + jψ_β``,
    ``x = (ψ_s, ψ_r)``, ``dx/dt = A x + (1, 0)ᵀ u0 e^{jω_u τ}`` with

        A = [[-R_s L_r/D,  R_s L_m/D], [R_r L_m/D,  -R_r L_s/D + jω_r]],  D = L_s L_r − L_m²,

    as ``x(dt) = e^{A dt}(x0 − X) + X e^{jω_u dt}``, ``X = (jω_u I − A)⁻¹ (u0, 0)ᵀ`` (the
    forced response; A is Hurwitz for R_s, R_r > 0, so jω_u is never an eigenvalue).
    ``e^{A dt}`` in closed form from the eigenvalues ``s ± δ`` of ``A dt``:
    ``e^{s} [cosh δ · I + sinh δ / δ · (A dt − s I)]``, written with ``e^{s±δ}``.

    Parameters
    ----------
    lambda_s_ab, lambda_r_ab : (n, 2) arrays
        Flux linkages at the start of the step [Wb].
    u0_s_ab : (n, 2) array
        Stator voltage at the start of the step [V].
    omega_u : (n,) array or float
        Rotation speed of the voltage vector [rad/s] (0: zero-order hold, as a DTC or
        PWM state; ω_e: ideal sinusoidal supply).
    omega_m : (n,) array or float
        Rotor mechanical speed [rad/s], constant over the step.
    dt : float
        Step [s].
    R_s, R_r, L_s, L_r, L_m, pole_pairs : (n,) arrays or floats
        As in `machine_rhs`.

    Returns
    -------
    lambda_s_ab, lambda_r_ab : (n, 2) arrays
        Flux linkages at the end of the step [Wb].
    """
    n = lambda_s_ab.shape[0]
    z = np.zeros(n)  # floats or (n,) arrays → (n,) arrays
    om_u, om_r = omega_u + z, pole_pairs * omega_m + z
    r_s, r_r, l_s, l_r, l_m = R_s + z, R_r + z, L_s + z, L_r + z, L_m + z
    out_s = np.empty_like(lambda_s_ab)
    out_r = np.empty_like(lambda_r_ab)
    for k in range(n):
        new_s, new_r = zoh_step_one(lambda_s_ab[k, 0] + 1j * lambda_s_ab[k, 1],
                                    lambda_r_ab[k, 0] + 1j * lambda_r_ab[k, 1], u0_s_ab[k, 0] + 1j * u0_s_ab[k, 1],
                                    om_u[k], om_r[k], dt, r_s[k], r_r[k], l_s[k], l_r[k], l_m[k])
        out_s[k, 0], out_s[k, 1] = new_s.real, new_s.imag
        out_r[k, 0], out_r[k, 1] = new_r.real, new_r.imag
    return out_s, out_r


@_jitable
def zoh_step_one(psi_s, psi_r, u0, omega_u, omega_r, dt, R_s, R_r, L_s, L_r, L_m):
    """`flux_zoh_step` of one machine in complex-vector form: the stator and rotor fluxes
    ``psi_s``, ``psi_r`` [Wb] after ``dt`` [s] under the voltage ``u0`` [V] rotating at
    ``omega_u`` [rad/s], the rotor at the electrical speed ``omega_r`` = p/2 ω_m [rad/s]."""
    inv_d = 1.0 / (L_s * L_r - L_m * L_m)
    a11 = -R_s * L_r * inv_d + 0j
    a12 = R_s * L_m * inv_d + 0j
    a21 = R_r * L_m * inv_d + 0j
    a22 = -R_r * L_s * inv_d + 1j * omega_r
    # forced (particular) response X = (jω_u I − A)^-1 (u0, 0)^T
    n11 = 1j * omega_u - a11
    n22 = 1j * omega_u - a22
    det_n = n11 * n22 - a12 * a21
    x_s = n22 * u0 / det_n
    x_r = a21 * u0 / det_n
    # e^{A dt} from the eigenvalues s ± δ of A dt (Cayley-Hamilton / Sylvester)
    s = 0.5 * (a11 + a22) * dt
    delta = cmath.sqrt((0.5 * (a11 - a22) * dt) ** 2 + a12 * a21 * dt * dt)
    # e^{s±δ} are the exponentials of the (stable) eigenvalues: no overflow for any dt
    e_p = cmath.exp(s + delta)
    e_m = cmath.exp(s - delta)
    d2 = delta * delta
    c0 = 0.5 * (e_p + e_m)
    if abs(delta) < 1e-3:  # sinh(δ)/δ by its series (truncation δ^6/5040 < 1e-21)
        c1 = cmath.exp(s) * (1.0 + d2 / 6.0 + d2 * d2 / 120.0)
    else:
        c1 = 0.5 * (e_p - e_m) / delta
    e11 = c0 + c1 * (a11 * dt - s)
    e22 = c0 + c1 * (a22 * dt - s)
    e12 = c1 * a12 * dt
    e21 = c1 * a21 * dt
    y_s = psi_s - x_s
    y_r = psi_r - x_r
    rot = cmath.exp(1j * omega_u * dt)
    return e11 * y_s + e12 * y_r + x_s * rot, e21 * y_s + e22 * y_r + x_r * rot


@_jitable
def rotated_voltage(u0_s_ab, omega_u, tau):
    """The held voltage ``u0`` (n, 2) [V] rotated by ω_u τ [rad] (a switching state or PWM
    interval: ω_u = 0; an ideal sine: ω_u = ω_e)."""
    c = np.cos(omega_u * tau)
    s = np.sin(omega_u * tau)
    u = np.empty_like(u0_s_ab)
    u[:, 0] = c * u0_s_ab[:, 0] - s * u0_s_ab[:, 1]
    u[:, 1] = s * u0_s_ab[:, 0] + c * u0_s_ab[:, 1]
    return u


@_jitable
def _point_powers(psa, psb, pra, prb, ua, ub, omega_u, omega_m, alpha_m, R_s, R_r, L_s, L_r, L_m, pp):
    """One machine at one instant: terminal, copper and air-gap power [W] and their time
    derivatives [W/s] (eqs. 4.3-4.5 in scalars, the fluxes' derivatives from the flux
    equations; ``alpha_m`` the rotor's acceleration [rad/s²]), and the magnetic energy [J]."""
    inv_d = 1.0 / (L_s * L_r - L_m * L_m)
    isa, isb = (L_r * psa - L_m * pra) * inv_d, (L_r * psb - L_m * prb) * inv_d  # eq. 4.4
    ira, irb = (L_s * pra - L_m * psa) * inv_d, (L_s * prb - L_m * psb) * inv_d
    w_r = pp * omega_m
    dsa, dsb = ua - R_s * isa, ub - R_s * isb  # eq. 4.3a
    dra, drb = -R_r * ira - w_r * prb, -R_r * irb + w_r * pra  # eq. 4.3b
    disa, disb = (L_r * dsa - L_m * dra) * inv_d, (L_r * dsb - L_m * drb) * inv_d
    dira, dirb = (L_s * dra - L_m * dsa) * inv_d, (L_s * drb - L_m * dsb) * inv_d
    p_t = 1.5 * (ua * isa + ub * isb)
    dp_t = 1.5 * (-omega_u * ub * isa + omega_u * ua * isb + ua * disa + ub * disb)
    p_cu = 1.5 * (R_s * (isa * isa + isb * isb) + R_r * (ira * ira + irb * irb))
    dp_cu = 3.0 * (R_s * (isa * disa + isb * disb) + R_r * (ira * dira + irb * dirb))
    tau = 1.5 * pp * (psa * isb - psb * isa)  # eq. 4.5 (Krause sign)
    dtau = 1.5 * pp * (dsa * isb - dsb * isa + psa * disb - psb * disa)
    w_mag = 0.75 * (psa * isa + psb * isb + pra * ira + prb * irb)
    return p_t, dp_t, p_cu, dp_cu, tau * omega_m, dtau * omega_m + tau * alpha_m, w_mag


@_jitable
def magnetic_energy(lambda_s_ab, lambda_r_ab, L_s, L_r, L_m):
    """Magnetic energy stored in every machine, 3/4 (λ_s·i_s + λ_r·i_r) [J] (amplitude-invariant
    αβ quantities: the power is 3/2 u·i)."""
    i_s, i_r = currents(lambda_s_ab, lambda_r_ab, L_s, L_r, L_m)
    return 0.75 * (lambda_s_ab[:, 0] * i_s[:, 0] + lambda_s_ab[:, 1] * i_s[:, 1]
                   + lambda_r_ab[:, 0] * i_r[:, 0] + lambda_r_ab[:, 1] * i_r[:, 1])


@_jitable
def sample_energies(lambda_s0_ab, lambda_r0_ab, lambda_s1_ab, lambda_r1_ab, u0_s_ab, omega_u, omega_m0, omega_m1,
                    dt, R_s, R_r, L_s, L_r, L_m, pole_pairs):
    """Energy books of every machine over one held sample of ``dt`` [s].

    Fluxes (n, 2) at the sample's start (``*0``) and end (``*1``), the held voltage ``u0``
    (n, 2) rotating at ``omega_u`` (n,) (0 for a switching state), the rotor speed (n,) from
    ``omega_m0`` to ``omega_m1`` (equal on the fast path, which holds it over the electrical
    step); parameters (n,) arrays.  The power balance of eqs. 4.3-4.5, p_terminal =
    p_copper + dW/dt + τ ω_m, is integrated by the corrected trapezoid
    ∫f = dt/2 (f_0 + f_1) + dt²/12 (f'_0 − f'_1) (Euler–Maclaurin, error ≈ dt⁵ f⁽⁴⁾/720,
    below 1e-8 of the energy at 25 kHz, where the fastest machine mode is ≈ 1 ms), with the
    exact derivatives from the flux equations; W exactly.  One pass over the machines in
    scalars (`_point_powers`): it runs at every controller sample.

    Returns (n,) arrays [J]: ``e_terminal`` (3/2 ∫u·i_s, drawn from the inverter),
    ``e_copper`` (stator and rotor resistances), ``e_airgap`` (∫τ ω_m: to the shaft) and
    ``dW`` (change of the stored magnetic energy).
    """
    n = lambda_s0_ab.shape[0]
    e_terminal, e_copper, e_airgap, dW = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    for k in range(n):
        e_terminal[k], e_copper[k], e_airgap[k], dW[k] = sample_energy_one(
            lambda_s0_ab[k, 0], lambda_s0_ab[k, 1], lambda_r0_ab[k, 0], lambda_r0_ab[k, 1], lambda_s1_ab[k, 0],
            lambda_s1_ab[k, 1], lambda_r1_ab[k, 0], lambda_r1_ab[k, 1], u0_s_ab[k, 0], u0_s_ab[k, 1], omega_u[k],
            omega_m0[k], omega_m1[k], dt, R_s[k], R_r[k], L_s[k], L_r[k], L_m[k], pole_pairs[k])
    return e_terminal, e_copper, e_airgap, dW


@_jitable
def sample_energy_one(psa0, psb0, pra0, prb0, psa1, psb1, pra1, prb1, ua, ub, omega_u, omega_m0, omega_m1, dt,
                      R_s, R_r, L_s, L_r, L_m, pp):
    """`sample_energies` of one machine, in scalars: the fluxes (α, β) at the sample's start
    (``*0``) and end (``*1``) [Wb], the held voltage (``ua``, ``ub``) [V] rotating at
    ``omega_u``, the rotor speed from ``omega_m0`` to ``omega_m1`` [rad/s] over ``dt`` [s].
    Returns the terminal, copper and air-gap energies and the magnetic energy's change [J]."""
    w = dt * dt / 12.0
    alpha = (omega_m1 - omega_m0) / dt
    c, s = (math.cos(omega_u * dt), math.sin(omega_u * dt)) if omega_u != 0.0 else (1.0, 0.0)
    a0, da0, c0, dc0, g0, dg0, w0 = _point_powers(psa0, psb0, pra0, prb0, ua, ub, omega_u, omega_m0, alpha,
                                                  R_s, R_r, L_s, L_r, L_m, pp)
    a1, da1, c1, dc1, g1, dg1, w1 = _point_powers(psa1, psb1, pra1, prb1, c * ua - s * ub, s * ua + c * ub,
                                                  omega_u, omega_m1, alpha, R_s, R_r, L_s, L_r, L_m, pp)
    return (0.5 * dt * (a0 + a1) + w * (da0 - da1), 0.5 * dt * (c0 + c1) + w * (dc0 - dc1),
            0.5 * dt * (g0 + g1) + w * (dg0 - dg1), w1 - w0)


@_jitable
def held_sample(lambda_s_ab, lambda_r_ab, u0_s_ab, omega_u, omega_m, dt, R_s, R_r, L_s, L_r, L_m, pole_pairs,
                i_s_ab, tau, e_terminal, e_copper, e_airgap, dW):
    """One held sample of every machine at a constant rotor speed, in one pass over the
    machines with no temporary arrays (the fast path's controller sample).

    The fluxes ``lambda_s_ab``, ``lambda_r_ab`` (n, 2) [Wb] are advanced in place by the
    exact step of `flux_zoh_step` (the held voltage ``u0_s_ab`` (n, 2) [V] rotating at
    ``omega_u`` (n,) [rad/s], the rotor at ``omega_m`` (n,) [rad/s] over ``dt`` [s]); the
    stator currents and torque at the sample's end go to ``i_s_ab`` (n, 2) [A] and ``tau``
    (n,) [N m] (`currents`, `torque`); the sample's energy books to ``e_terminal``,
    ``e_copper``, ``e_airgap``, ``dW`` (n,) [J] (`sample_energies` with ω_m0 = ω_m1).  The
    same per-machine kernels as those functions (`zoh_step_one`, `sample_energy_one`):
    tests/test_machine.py checks them equal to rounding.
    """
    for k in range(lambda_s_ab.shape[0]):
        r_s, r_r, l_s, l_r, l_m, pp = R_s[k], R_r[k], L_s[k], L_r[k], L_m[k], pole_pairs[k]
        psa, psb, pra, prb = lambda_s_ab[k, 0], lambda_s_ab[k, 1], lambda_r_ab[k, 0], lambda_r_ab[k, 1]
        ua, ub = u0_s_ab[k, 0], u0_s_ab[k, 1]
        new_s, new_r = zoh_step_one(psa + 1j * psb, pra + 1j * prb, ua + 1j * ub, omega_u[k], pp * omega_m[k], dt,
                                    r_s, r_r, l_s, l_r, l_m)
        lambda_s_ab[k, 0], lambda_s_ab[k, 1] = new_s.real, new_s.imag
        lambda_r_ab[k, 0], lambda_r_ab[k, 1] = new_r.real, new_r.imag
        # currents and torque at the end (eqs. 4.4, 4.5)
        inv_d = 1.0 / (l_s * l_r - l_m * l_m)
        isa = (l_r * new_s.real - l_m * new_r.real) * inv_d
        isb = (l_r * new_s.imag - l_m * new_r.imag) * inv_d
        i_s_ab[k, 0], i_s_ab[k, 1] = isa, isb
        tau[k] = 1.5 * pp * (new_s.real * isb - new_s.imag * isa)
        e_terminal[k], e_copper[k], e_airgap[k], dW[k] = sample_energy_one(
            psa, psb, pra, prb, new_s.real, new_s.imag, new_r.real, new_r.imag, ua, ub, omega_u[k], omega_m[k],
            omega_m[k], dt, r_s, r_r, l_s, l_r, l_m, pp)


# --------------------------------------------------------------------------- parameters


def _check_positive(name: str, value: float) -> None:
    if not (isinstance(value, (int, float, np.floating, np.integer)) and math.isfinite(value) and value > 0):
        raise ValueError(f"{name} = {value!r}: must be a finite number in (0, inf)")


@dataclass(frozen=True)
class MachineParameters:
    """Per-phase T-equivalent circuit of a squirrel-cage induction machine (SI).

    Parameters
    ----------
    R_s, R_r : float
        Stator and referred rotor resistance [Ω].
    L_ls, L_lr : float
        Stator and referred rotor leakage inductance [H].
    L_m : float
        Magnetising inductance [H].
    poles : int
        Number of poles p (even).
    J : float
        Rotor moment of inertia [kg m²].
    loss_torque : float
        Iron, friction and windage losses as a shaft torque [N m] opposing the rotation
        (`shaft_loss_torque`), the one the data-sheet fit assumed (`estimate_parameters`).
    """

    R_s: float
    R_r: float
    L_ls: float
    L_lr: float
    L_m: float
    poles: int
    J: float
    loss_torque: float = 0.0

    def __post_init__(self):
        for name in ("R_s", "R_r", "L_ls", "L_lr", "L_m", "J"):
            _check_positive(name, getattr(self, name))
        if int(self.poles) != self.poles or self.poles < 2 or self.poles % 2:
            raise ValueError(f"poles = {self.poles!r}: must be an even integer >= 2")

    @property
    def L_s(self) -> float:
        """Stator self-inductance L_ls + L_m [H]."""
        return self.L_ls + self.L_m

    @property
    def L_r(self) -> float:
        """Rotor self-inductance L_lr + L_m [H]."""
        return self.L_lr + self.L_m

    @property
    def pole_pairs(self) -> float:
        """p/2 [-] (a float, as the kernels take it)."""
        return 0.5 * self.poles

    def kernel_args(self):
        """``(R_s, R_r, L_s, L_r, L_m, pole_pairs)`` as the kernels take them."""
        return self.R_s, self.R_r, self.L_s, self.L_r, self.L_m, self.pole_pairs

    @classmethod
    def from_config(cls, cfg) -> "MachineParameters":
        """Estimated from the ``[machine]`` data sheet (`estimate_parameters`), cached.

        J is ``[jacking] rotorInertia`` (machine rotor + brake + gearbox input stage): it is
        the one rotor inertia of the drivetrain and must not be added a second time.
        """
        return _parameters_from_config(cfg.machine, float(cfg.jacking.rotor_inertia))


@functools.lru_cache(maxsize=32)
def _parameters_from_config(machine_cfg, J: float) -> MachineParameters:
    ratio = float(getattr(machine_cfg, "loss_torque_ratio", DEFAULT_LOSS_TORQUE_RATIO))
    return estimate_parameters(DataSheet.from_config(machine_cfg), J=J, loss_torque_ratio=ratio).params


#: speed below which the shaft loss torque fades to zero [rad/s] (`shaft_loss_torque`): 1 %
#: of the rated speed of a 4-pole 50 Hz machine, far below the jacking speeds (≈ 90 rad/s)
LOSS_SMOOTHING_SPEED = 1.5


@_jitable
def shaft_loss_torque(omega_m, loss_torque, omega_smooth):
    """Shaft loss torque on the rotor [N m], opposing its rotation:
    ``−T_loss tanh(ω_m / ω_ε)`` (constant while turning, as the data-sheet fit assumes;
    smoothed through zero speed so that the standstill holds no stick-slip)."""
    return -loss_torque * np.tanh(omega_m / omega_smooth)


def _as_arrays(params: MachineParameters):
    return (float(params.R_s), float(params.R_r), float(params.L_ls), float(params.L_lr),
            float(params.L_m), float(params.pole_pairs))


# --------------------------------------------------------------------------- steady state


@dataclass(frozen=True)
class SteadyState:
    """Equivalent-circuit operating point(s), arrays shaped like ``slip``.

    Attributes
    ----------
    slip : array
        s = (ω_e − ω_r)/ω_e (eq. 4.1) [-].
    torque : array
        Electromagnetic torque [N m].
    stator_current, rotor_current : array
        Stator and referred rotor phase current [A rms].
    power_factor : array
        cos φ of the stator input (negative when generating) [-].
    input_power : array
        Electrical input power of the three phases [W].
    omega_m : array
        Rotor mechanical speed [rad/s].
    """

    slip: np.ndarray
    torque: np.ndarray
    stator_current: np.ndarray
    rotor_current: np.ndarray
    power_factor: np.ndarray
    input_power: np.ndarray
    omega_m: np.ndarray


def _circuit(R_s, R_r, L_ls, L_lr, L_m, pole_pairs, v_ph, omega_e, slip):
    """Phasors of the T-circuit; the rotor branch as an admittance so that s = 0 is regular."""
    z_s = R_s + 1j * omega_e * L_ls
    y_m = 1.0 / (1j * omega_e * L_m)
    # rotor branch admittance 1/(R_r/s + jX_lr) = s/(R_r + j s X_lr)
    y_r = slip / (R_r + 1j * slip * omega_e * L_lr)
    z_in = z_s + 1.0 / (y_m + y_r)
    i_s = v_ph / z_in
    e_m = v_ph - i_s * z_s
    i_r = e_m * y_r
    # T = 3 |I_r|² R_r / s / ω_sync, ω_sync = ω_e / (p/2); |I_r|² R_r/s = |E|² s R_r / |R_r + jsX_lr|²
    torque = 3.0 * pole_pairs / omega_e * np.abs(e_m) ** 2 * slip * R_r / np.abs(R_r + 1j * slip * omega_e * L_lr) ** 2
    return i_s, i_r, torque, z_in


def _check_supply(v_ll_rms, f_e):
    _check_positive("v_ll_rms", float(v_ll_rms))
    _check_positive("f_e", float(f_e))


def steady_state(params: MachineParameters, v_ll_rms: float, f_e: float, slip) -> SteadyState:
    """Equivalent-circuit torque, currents and power factor (T-circuit of eq. 4.3-4.5).

    Parameters
    ----------
    params : MachineParameters
    v_ll_rms : float
        Line-to-line rms supply voltage [V] (star connection, V_ph = V_ll/√3).
    f_e : float
        Supply frequency [Hz].
    slip : float or array
        Slip [-] (1: standstill, 0: synchronous, < 0: generating).
    """
    _check_supply(v_ll_rms, f_e)
    slip = np.asarray(slip, dtype=float)
    omega_e = 2 * np.pi * f_e
    v_ph = v_ll_rms / np.sqrt(3.0)
    R_s, R_r, L_ls, L_lr, L_m, pp = _as_arrays(params)
    i_s, i_r, tau, z_in = _circuit(R_s, R_r, L_ls, L_lr, L_m, pp, v_ph, omega_e, slip)
    return SteadyState(slip=slip, torque=tau, stator_current=np.abs(i_s), rotor_current=np.abs(i_r),
                       power_factor=np.cos(np.angle(z_in)), input_power=3.0 * v_ph * np.real(i_s),
                       omega_m=(1.0 - slip) * omega_e / pp)


def breakdown(params: MachineParameters, v_ll_rms: float, f_e: float) -> tuple[float, float]:
    """Motoring breakdown (pull-out) slip and torque from the Thévenin equivalent.

    With V_th = V Z_m/(Z_s + Z_m), Z_th = R_th + jX_th = Z_s ∥ Z_m (Krause et al. 2013 §6.9;
    Fitzgerald eq. 6.36-6.37): s_max = R_r / √(R_th² + (X_th + X_lr)²) and
    T_max = 3 (p/2)/ω_e · |V_th|² / (2 (R_th + √(R_th² + (X_th + X_lr)²))).

    Returns
    -------
    slip_max : float
        [-]
    torque_max : float
        [N m]
    """
    _check_supply(v_ll_rms, f_e)
    omega_e = 2 * np.pi * f_e
    v_ph = v_ll_rms / np.sqrt(3.0)
    R_s, R_r, L_ls, L_lr, L_m, pp = _as_arrays(params)
    z_s = R_s + 1j * omega_e * L_ls
    z_m = 1j * omega_e * L_m
    v_th = v_ph * z_m / (z_s + z_m)
    z_th = z_s * z_m / (z_s + z_m)
    root = np.hypot(z_th.real, z_th.imag + omega_e * L_lr)
    slip_max = R_r / root
    torque_max = 3.0 * pp / omega_e * abs(v_th) ** 2 / (2.0 * (z_th.real + root))
    return float(slip_max), float(torque_max)


# --------------------------------------------------------------------------- dynamic model


def _supply_ab(v_ph_peak, omega_e, t):
    # balanced positive-sequence supply: Clarke (eq. 4.2) of V cos(ωt − k 2π/3) is V e^{jωt}
    return v_ph_peak * np.cos(omega_e * t), v_ph_peak * np.sin(omega_e * t)


def _load_function(load_torque):
    if callable(load_torque):
        return load_torque
    value = float(load_torque)
    if not math.isfinite(value):
        raise ValueError(f"load_torque = {load_torque!r}: must be finite or a callable f(t, omega_m)")
    return lambda t, omega_m: value


def _dol_dataset(params, sol_t, y, v_ph_peak, omega_e, load, attrs):
    R_s, R_r, L_s, L_r, L_m, pp = params.kernel_args()
    lambda_s_ab = np.ascontiguousarray(y[0:2].T)
    lambda_r_ab = np.ascontiguousarray(y[2:4].T)
    omega_m = y[4]
    i_s_ab, i_r_ab = currents(lambda_s_ab, lambda_r_ab, L_s, L_r, L_m)
    tau_m = torque(lambda_s_ab, i_s_ab, pp)
    tau_l = np.array([load(t, w) for t, w in zip(sol_t, omega_m)])
    ab = ["alpha", "beta"]

    def var(data, dims, units, long_name):
        return xr.Variable(dims, data, {"units": units, "long_name": long_name})

    ds = xr.Dataset(
        {
            "rotor_speed": var(omega_m, ("time",), "rad/s", "rotor mechanical speed"),
            "rotor_speed_rpm": var(omega_m * 30 / np.pi, ("time",), "rpm", "rotor mechanical speed"),
            "slip": var(1.0 - pp * omega_m / omega_e, ("time",), "-", "slip (eq. 4.1)"),
            "torque": var(tau_m, ("time",), "N m", "electromagnetic torque"),
            "load_torque": var(tau_l, ("time",), "N m", "load torque"),
            "stator_current_ab": var(i_s_ab, ("time", "ab"), "A", "stator current space vector (phase peak)"),
            "rotor_current_ab": var(i_r_ab, ("time", "ab"), "A", "referred rotor current space vector"),
            "stator_flux_ab": var(lambda_s_ab, ("time", "ab"), "Wb", "stator flux linkage"),
            "rotor_flux_ab": var(lambda_r_ab, ("time", "ab"), "Wb", "referred rotor flux linkage"),
            "stator_current_rms": var(np.hypot(i_s_ab[:, 0], i_s_ab[:, 1]) / np.sqrt(2.0), ("time",), "A",
                                      "stator phase current, rms of the instantaneous space vector"),
            "rotor_current_rms": var(np.hypot(i_r_ab[:, 0], i_r_ab[:, 1]) / np.sqrt(2.0), ("time",), "A",
                                     "referred rotor phase current, rms of the instantaneous space vector"),
            "stator_current_a": var(i_s_ab[:, 0], ("time",), "A", "stator phase a current"),
        },
        coords={"time": var(sol_t, ("time",), "s", "time"), "ab": ("ab", ab)},
        attrs=attrs,
    )
    return ds


def simulate_direct_on_line(params: MachineParameters, v_ll_rms: float, f_e: float, load_torque,
                            t_end: float, *, omega_m0: float = 0.0, initial_flux=None,
                            samples_per_period: int = 64, rtol: float = 1e-9, atol: float = 1e-9,
                            t_start: float = 0.0) -> xr.Dataset:
    """Direct-on-line run of the dynamic αβ model (eqs. 4.2-4.6) on a balanced sine supply.

    Integrates ``machine_rhs`` with ``J dω_m/dt = τ − τ_L`` (eq. 4.6) by SciPy RK45.

    Parameters
    ----------
    params : MachineParameters
    v_ll_rms, f_e : float
        Supply line-to-line rms voltage [V] and frequency [Hz]; the stator voltage space
        vector is √2 V_ll/√3 · e^{j 2π f_e t} (amplitude-invariant Clarke, eq. 4.2).
    load_torque : float or callable
        Load torque [N m], or ``f(t, omega_m)`` returning it (smooth in t; integrate a step
        as two runs, as `krause_load_step` does).
    t_end : float
        End time [s].
    omega_m0 : float
        Initial rotor speed [rad/s].
    initial_flux : (lambda_s_ab, lambda_r_ab) or None
        Initial flux linkages [Wb], each shape (2,); None: de-energised machine.
    samples_per_period : int
        Output samples per supply period.
    rtol, atol : float
        Solver tolerances (atol on fluxes [Wb] and speed [rad/s]).
    t_start : float
        Start time [s] (the supply phase is ``2π f_e t``).

    Returns
    -------
    xarray.Dataset
        ``time`` [s]; ``rotor_speed`` [rad/s], ``torque`` [N m], ``stator_current_ab`` [A]
        (time, ab) and the other variables listed in its ``long_name`` attributes.
    """
    _check_supply(v_ll_rms, f_e)
    if not (t_end > t_start):
        raise ValueError(f"t_end = {t_end!r}: must be greater than t_start = {t_start!r}")
    if int(samples_per_period) < 2:
        raise ValueError(f"samples_per_period = {samples_per_period!r}: must be an integer >= 2")
    load = _load_function(load_torque)
    omega_e = 2 * np.pi * f_e
    v_ph_peak = np.sqrt(2.0 / 3.0) * v_ll_rms
    R_s, R_r, L_s, L_r, L_m, pp = params.kernel_args()
    J = params.J
    buf_u = np.empty((1, 2))

    def rhs(t, y):
        u_a, u_b = _supply_ab(v_ph_peak, omega_e, t)
        buf_u[0, 0] = u_a
        buf_u[0, 1] = u_b
        dls, dlr, _, _, tau = machine_rhs(y[0:2].reshape(1, 2), y[2:4].reshape(1, 2), buf_u, y[4],
                                          R_s, R_r, L_s, L_r, L_m, pp)
        return np.array([dls[0, 0], dls[0, 1], dlr[0, 0], dlr[0, 1], (tau[0] - load(t, y[4])) / J])

    y0 = np.zeros(5)
    if initial_flux is not None:
        y0[0:2] = np.asarray(initial_flux[0], dtype=float).reshape(2)
        y0[2:4] = np.asarray(initial_flux[1], dtype=float).reshape(2)
    y0[4] = omega_m0
    n_out = int(np.ceil((t_end - t_start) * f_e * samples_per_period)) + 1
    t_eval = np.linspace(t_start, t_end, n_out)
    sol = solve_ivp(rhs, (t_start, t_end), y0, method="RK45", t_eval=t_eval, rtol=rtol, atol=atol)
    if not sol.success:
        raise RuntimeError(f"direct-on-line integration failed: {sol.message}")
    attrs = {"v_ll_rms_V": float(v_ll_rms), "f_e_Hz": float(f_e), "R_s_ohm": R_s, "R_r_ohm": R_r,
             "L_ls_H": params.L_ls, "L_lr_H": params.L_lr, "L_m_H": L_m, "poles": int(params.poles),
             "J_kg_m2": J, "rtol": rtol, "atol": atol, "solver": "scipy RK45", "n_rhs": int(sol.nfev)}
    return _dol_dataset(params, sol.t, sol.y, v_ph_peak, omega_e, load, attrs)


def torque_speed_quasi_static(params: MachineParameters, v_ll_rms: float, f_e: float, omega_m,
                              t_settle: float = 0.6, rtol: float = 1e-8, atol: float = 1e-8) -> np.ndarray:
    """Torque–speed curve of the dynamic model, each point at a held rotor speed.

    All speeds are integrated at once as independent machines (``machine_rhs`` vectorised)
    from a de-energised state over ``t_settle``; the torque is averaged over the last supply
    period.  The flux transients decay as e^{Re(λ)t} with the eigenvalues of eq. 4.3 at
    that speed (≈ −18 1/s for Krause's machine above 10 % speed, −0.36 1/s at standstill):
    choose ``t_settle`` accordingly.

    Returns
    -------
    (n,) array
        Mean electromagnetic torque [N m] at each ``omega_m`` [rad/s].
    """
    _check_supply(v_ll_rms, f_e)
    omega_m = np.atleast_1d(np.asarray(omega_m, dtype=float))
    n = omega_m.size
    omega_e = 2 * np.pi * f_e
    v_ph_peak = np.sqrt(2.0 / 3.0) * v_ll_rms
    R_s, R_r, L_s, L_r, L_m, pp = params.kernel_args()
    u = np.empty((n, 2))

    def rhs(t, y):
        flux = y.reshape(2, n, 2)
        u[:, 0], u[:, 1] = _supply_ab(v_ph_peak, omega_e, t)
        dls, dlr, _, _, _ = machine_rhs(flux[0], flux[1], u, omega_m, R_s, R_r, L_s, L_r, L_m, pp)
        return np.concatenate((dls.ravel(), dlr.ravel()))

    period = 1.0 / f_e
    t_eval = np.linspace(t_settle - period, t_settle, 65)
    sol = solve_ivp(rhs, (0.0, t_settle), np.zeros(4 * n), t_eval=t_eval, rtol=rtol, atol=atol)
    if not sol.success:
        raise RuntimeError(f"torque-speed integration failed: {sol.message}")
    flux = sol.y.reshape(2, n, 2, -1)
    tau = np.empty((n, sol.t.size))
    for k in range(sol.t.size):  # loop over output samples, not machines
        i_s, _ = currents(flux[0, :, :, k], flux[1, :, :, k], L_s, L_r, L_m)
        tau[:, k] = torque(np.ascontiguousarray(flux[0, :, :, k]), i_s, pp)
    # trapezoidal mean over exactly one period
    return np.trapezoid(tau, sol.t, axis=1) / period


# --------------------------------------------------------------------------- data sheet


@dataclass(frozen=True)
class DataSheet:
    """Catalogue data of an induction machine at rated supply (star, per IEC 60034-1).

    Ratios ``starting_torque_ratio`` and ``starting_current_ratio`` are 0 when not given.
    """

    rated_power: float            # W, shaft
    rated_voltage: float          # V, line-to-line rms
    rated_current: float          # A, line rms
    power_factor: float           # -
    efficiency: float             # -
    rated_speed_rpm: float        # rpm
    rated_frequency: float        # Hz
    poles: int                    # -
    breakdown_torque_ratio: float  # T_max / T_n
    starting_torque_ratio: float = 0.0  # T_st / T_n (0: not given)
    starting_current_ratio: float = 0.0  # I_st / I_n (0: not given)

    def __post_init__(self):
        for name in ("rated_power", "rated_voltage", "rated_current", "rated_speed_rpm", "rated_frequency"):
            _check_positive(name, getattr(self, name))
        for name in ("power_factor", "efficiency"):
            v = getattr(self, name)
            if not (0.0 < v <= 1.0):
                raise ValueError(f"{name} = {v!r}: must be in (0, 1]")
        if int(self.poles) != self.poles or self.poles < 2 or self.poles % 2:
            raise ValueError(f"poles = {self.poles!r}: must be an even integer >= 2")
        if not self.breakdown_torque_ratio > 1.0:
            raise ValueError(f"breakdown_torque_ratio = {self.breakdown_torque_ratio!r}: must be in (1, inf)")
        for name in ("starting_torque_ratio", "starting_current_ratio"):
            if getattr(self, name) < 0.0:
                raise ValueError(f"{name} = {getattr(self, name)!r}: must be in [0, inf) (0: not given)")
        s = self.rated_slip
        if not (0.0 < s < 1.0):
            raise ValueError(f"rated_speed_rpm = {self.rated_speed_rpm!r}: must be below the synchronous "
                             f"speed {self.synchronous_speed_rpm:g} rpm (rated slip {s:g} not in (0, 1))")

    @property
    def synchronous_speed_rpm(self) -> float:
        return 120.0 * self.rated_frequency / self.poles

    @property
    def rated_slip(self) -> float:
        """s_n = 1 − n_n/n_sync (eq. 4.1) [-]."""
        return 1.0 - self.rated_speed_rpm / self.synchronous_speed_rpm

    @property
    def rated_torque(self) -> float:
        """T_n = P_n / ω_n [N m] (shaft)."""
        return self.rated_power / (self.rated_speed_rpm * np.pi / 30.0)

    @classmethod
    def from_config(cls, machine_cfg) -> "DataSheet":
        """From a ``[machine]`` section (`salacia.config.MachineConfig`)."""
        m = machine_cfg
        return cls(rated_power=m.rated_power, rated_voltage=m.rated_voltage, rated_current=m.rated_current,
                   power_factor=m.power_factor, efficiency=m.efficiency, rated_speed_rpm=m.rated_speed,
                   rated_frequency=m.rated_frequency, poles=int(m.poles),
                   breakdown_torque_ratio=m.breakdown_torque_ratio,
                   starting_torque_ratio=m.starting_torque_ratio,
                   starting_current_ratio=m.starting_current_ratio)


#: lumped additional losses (iron, friction and windage) as a share of rated torque: a
#: 55 kW 4-pole IE3 machine loses ≈ 3.3 kW at rated load, of which iron ≈ 0.8 kW and
#: friction/windage ≈ 0.3 kW (≈ 2 % of P_n).  The rated data do not determine it (the
#: efficiency is redundant with I_n·cos φ_n), so it is an assumption, not a fit.
DEFAULT_LOSS_TORQUE_RATIO = 0.02

#: smallest stator resistance of a fitted machine, per unit of the rated impedance
#: z_b = V_ph/I_n [-]: its copper loss is then at least 0.1 % of the rated apparent power
#: √3 V_n I_n.  Real cage machines have 0.5-3 % (MW machines ≈ 0.5-1 %, Krause's 2250 hp
#: 1.1 %, the default 55 kW 2.4 %): a fit below it ran to its R_s → 0 boundary.
STATOR_RESISTANCE_MIN_PU = 1.0e-3
#: smallest leakage reactance of a fitted machine, per unit of z_b [-] (cage machines
#: 0.05-0.2 per side): below it the fit ran to its L_l → 0 boundary.
LEAKAGE_REACTANCE_MIN_PU = 1.0e-3
#: largest magnetising reactance of a fitted machine, per unit of z_b [-]: the magnetising
#: current is then at least 1 % of I_n (cage machines 1.5-6 per unit, i.e. 15-60 %); above
#: it the fit ran to its L_m → ∞ boundary (a power factor no cage machine reaches).
MAGNETISING_REACTANCE_MAX_PU = 100.0
#: the rated input power from the electrical data, √3 V_n I_n cos φ_n, and from the shaft
#: power, P_n/η_n, must agree within this relative tolerance [-].  The IEC 60034-1 (Table
#: 20) tolerances of a declared η (−15 % of 1 − η, P_n <= 150 kW) and cos φ (−(1 − cos φ)/6,
#: 0.02 to 0.07) add to 3.6 % for the default sheet and stay below 5 % for η >= 0.9 and
#: cos φ >= 0.85.
INPUT_POWER_TOLERANCE = 0.05
#: largest relative residual of a rated quantity (current, cos φ, η, T_n, T_max/T_n) the
#: single-cage fit may leave [-]: sheets within `INPUT_POWER_TOLERANCE` left <= 1.5 % here
#: (the default sheet 0.4 %); more means the sheet contradicts itself.
FIT_RESIDUAL_MAX = 0.05


class DataSheetError(ValueError):
    """A data sheet that fits no single-cage machine.

    ``field``: the `DataSheet` field to blame (``rated_speed_rpm``, ``efficiency``, ...),
    ``value`` its value, ``message`` what is wrong and what would fit.
    """

    def __init__(self, field: str, value, message: str):
        self.field, self.value, self.message = field, value, message
        super().__init__(f"{field} = {value!r}: {message}")


def efficiency_limit(rated_slip: float, loss_torque_ratio: float, stator_loss_ratio: float = 0.0) -> float:
    """Highest rated efficiency [-] of the data-sheet model (`_sheet_model`).

    The circuit's input is the stator copper loss plus the air-gap power, and the air gap
    carries the electromagnetic torque T_em = T_n (1 + ρ) (ρ = ``loss_torque_ratio``, the
    shaft loss torque / T_n) at the synchronous speed: P_ag = (1 + ρ) P_n / (1 − s_n), of
    which the rotor copper loss is s_n P_ag.  So

        η_n = P_n / (P_cu,s + P_ag) < 1 / ((1 + ρ)/(1 − s_n) + P_cu,s,min / P_n)

    = 1/(1 + s/(1−s) + ρ/(1−s) + ...): the losses cover at least the rotor copper loss of the
    rated slip and the shaft losses.  ``stator_loss_ratio`` = P_cu,s,min / P_n [-], the
    least stator copper loss a machine has (`STATOR_RESISTANCE_MIN_PU`).
    """
    if not 0.0 < rated_slip < 1.0:
        return 0.0
    return 1.0 / ((1.0 + loss_torque_ratio) / (1.0 - rated_slip) + stator_loss_ratio)


#: weight of the starting data (T_st/T_n, I_st/I_n) in the least squares: a single-cage
#: circuit cannot reproduce the deep-bar starting torque of catalogue machines, and an
#: inverter-fed jacking drive never runs at high slip, so the rated point and breakdown
#: torque dominate.
DEFAULT_STARTING_WEIGHT = 0.05


def _sheet_model(R_s, R_r, L_l, L_m, loss_torque, v_ph, omega_e, pp, s_n):
    """Data-sheet quantities of the circuit (the forward model of the estimation).

    Loss model: the T-circuit of eq. 4.3 has no iron-loss branch, so iron, friction, windage
    and stray-load losses are lumped into a constant loss torque ``loss_torque`` on the shaft
    while turning: T_shaft = T_em − T_loss at the rated and breakdown points; at standstill
    (starting torque) T_shaft = T_em.  Leakage split L_ls = L_lr = L_l (IEEE 112 / NEMA
    design A-B: 50/50).
    """
    slips = np.array([s_n, 1.0])
    i_s, _, tau, z_in = _circuit(R_s, R_r, L_l, L_l, L_m, pp, v_ph, omega_e, slips)
    z_s = R_s + 1j * omega_e * L_l
    z_m = 1j * omega_e * L_m
    v_th = v_ph * z_m / (z_s + z_m)
    z_th = z_s * z_m / (z_s + z_m)
    root = np.hypot(z_th.real, z_th.imag + omega_e * L_l)
    tau_max = 3.0 * pp / omega_e * abs(v_th) ** 2 / (2.0 * (z_th.real + root))
    omega_n = (1.0 - s_n) * omega_e / pp
    t_shaft = tau[0] - loss_torque
    p_in = 3.0 * v_ph * np.real(i_s[0])
    return dict(current=abs(i_s[0]), power_factor=float(np.cos(np.angle(z_in[0]))),
                power=t_shaft * omega_n, efficiency=t_shaft * omega_n / p_in, torque=t_shaft,
                breakdown_ratio=(tau_max - loss_torque) / t_shaft, starting_torque_ratio=tau[1] / t_shaft,
                starting_current_ratio=abs(i_s[1]) / abs(i_s[0]))


@dataclass(frozen=True)
class Estimate:
    """Result of `estimate_parameters`.

    Attributes
    ----------
    params : MachineParameters
    loss_torque : float
        Lumped additional-loss torque [N m] assumed; ``params.loss_torque`` carries it to
        the dynamic model (`shaft_loss_torque` on the rotor).
    residuals : dict
        Relative residual (model/sheet − 1) of each data-sheet quantity used.
    """

    params: MachineParameters
    loss_torque: float
    residuals: dict


def estimate_parameters(sheet: DataSheet, J: float, loss_torque_ratio: float = DEFAULT_LOSS_TORQUE_RATIO,
                        starting_weight: float = DEFAULT_STARTING_WEIGHT) -> Estimate:
    """R_s, R_r, L_ls = L_lr, L_m from a data sheet by weighted least squares.

    Residuals (model/sheet − 1) at the rated slip of the stator current, power factor,
    efficiency (shaft power / circuit input power) and rated torque, and of T_max/T_n, all
    with weight 1; T_st/T_n and I_st/I_n where given (non-zero) with ``starting_weight``.
    Unknowns: log R_s, log R_r, log L_l, log L_m.  Assumptions: star connection; rated
    voltage and frequency; single cage, linear magnetics; leakage split L_ls = L_lr (IEEE
    Std 112 for NEMA design A/B); iron, friction and windage losses lumped as a constant
    shaft loss torque ``loss_torque_ratio`` · T_n while turning (not at standstill).  Solved
    first on the rated and breakdown data alone (5 equations, 4 unknowns), then with the
    starting data from that solution.

    Parameters
    ----------
    sheet : DataSheet
    J : float
        Rotor inertia [kg m²] (not on the data sheet; passed through).
    loss_torque_ratio : float
        Loss torque / T_n [-], in [0, 0.5).
    starting_weight : float
        Weight of the starting residuals [-], in [0, inf).

    Returns
    -------
    Estimate

    Raises
    ------
    DataSheetError
        The sheet fits no single-cage machine: an efficiency at or above `efficiency_limit`,
        or a fit that runs to a boundary of its parameters or misses a rated quantity by
        more than `FIT_RESIDUAL_MAX` (`_check_fit`).
    """
    _check_positive("J", float(J))
    if not 0.0 <= loss_torque_ratio < 0.5:
        raise ValueError(f"loss_torque_ratio = {loss_torque_ratio!r}: must be in [0, 0.5)")
    if not (starting_weight >= 0.0 and math.isfinite(starting_weight)):
        raise ValueError(f"starting_weight = {starting_weight!r}: must be in [0, inf)")
    v_ph = sheet.rated_voltage / np.sqrt(3.0)
    omega_e = 2 * np.pi * sheet.rated_frequency
    pp = 0.5 * sheet.poles
    s_n = sheet.rated_slip
    t_n = sheet.rated_torque
    loss = loss_torque_ratio * t_n
    z_b = v_ph / sheet.rated_current
    stator_loss_ratio = STATOR_RESISTANCE_MIN_PU * 3.0 * v_ph * sheet.rated_current / sheet.rated_power
    eta_max = efficiency_limit(s_n, loss_torque_ratio, stator_loss_ratio)
    if not sheet.efficiency < eta_max:
        raise DataSheetError("efficiency", sheet.efficiency,
                             f"no machine with the rated slip {s_n:.4g} and the shaft loss torque "
                             f"{loss_torque_ratio:g} T_n has it: allowed below {eta_max:.4f} "
                             f"(salacia.drives.machine.efficiency_limit)")
    targets = {"current": (sheet.rated_current, 1.0), "power_factor": (sheet.power_factor, 1.0),
               "efficiency": (sheet.efficiency, 1.0), "torque": (t_n, 1.0),
               "breakdown_ratio": (sheet.breakdown_torque_ratio, 1.0)}
    rated_keys = list(targets)
    if sheet.starting_torque_ratio > 0:
        targets["starting_torque_ratio"] = (sheet.starting_torque_ratio, starting_weight)
    if sheet.starting_current_ratio > 0:
        targets["starting_current_ratio"] = (sheet.starting_current_ratio, starting_weight)

    def make_residuals(keys):
        target = np.array([targets[k][0] for k in keys])
        weight = np.array([targets[k][1] for k in keys])

        def residuals(x):
            R_s, R_r, L_l, L_m = np.exp(x)
            q = _sheet_model(R_s, R_r, L_l, L_m, loss, v_ph, omega_e, pp, s_n)
            return weight * (np.array([q[k] for k in keys]) / target - 1.0)
        return residuals

    # start: per-unit guesses of a low-voltage machine (R_s ≈ 1.5 %, X_l ≈ 8 % of V/I per
    # side), R_r from the rated slip, X_m from the reactive rated current
    p_ag = t_n * (1.0 + loss_torque_ratio) * omega_e / pp
    r_r0 = s_n * 3.0 * v_ph ** 2 / p_ag
    x_m0 = v_ph / (0.8 * sheet.rated_current * np.sqrt(max(1.0 - sheet.power_factor ** 2, 0.05)))
    x0 = np.log([0.015 * z_b, r_r0, 0.08 * z_b / omega_e, x_m0 / omega_e])
    tol = dict(xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=4000, method="lm")
    keys = list(targets)
    # a sheet no circuit fits drives the log-parameters to ±inf: overflows there are
    # expected, the result is judged below (`_check_fit`)
    with np.errstate(all="ignore"):
        try:
            sol = least_squares(make_residuals(rated_keys), x0, **tol)
            if len(keys) > len(rated_keys) and starting_weight > 0:
                sol = least_squares(make_residuals(keys), sol.x, **tol)
        except (ValueError, ArithmeticError) as exc:  # non-finite residuals at the start
            raise DataSheetError("rated_current", sheet.rated_current,
                                 f"the single-cage circuit cannot be fitted to this data sheet ({exc})") from None
        values = np.exp(sol.x)
        q = _sheet_model(*values, loss, v_ph, omega_e, pp, s_n) if np.all(np.isfinite(values)) else None
    R_s, R_r, L_l, L_m = (float(v) for v in values)
    res = {k: float(q[k] / targets[k][0] - 1.0) if q is not None else math.nan for k in keys}
    _check_fit(sheet, R_s, R_r, L_l, L_m, res, rated_keys, z_b, omega_e)
    logger.info("machine estimation: %s; relative residuals %s", sol.message, res)
    params = MachineParameters(R_s=R_s, R_r=R_r, L_ls=L_l, L_lr=L_l, L_m=L_m, poles=int(sheet.poles), J=float(J))
    return Estimate(params=replace(params, loss_torque=float(loss)), loss_torque=float(loss), residuals=res)


#: the data-sheet field to blame for a rated quantity the fit misses
_RESIDUAL_FIELDS = {"current": "rated_current", "power_factor": "power_factor", "efficiency": "efficiency",
                    "torque": "rated_speed_rpm", "breakdown_ratio": "breakdown_torque_ratio"}


def _check_fit(sheet: DataSheet, R_s, R_r, L_l, L_m, residuals, rated_keys, z_b, omega_e) -> None:
    """Raise `DataSheetError` unless the fitted circuit is a physical machine that reproduces
    the sheet: R_s, R_r, L_l, L_m finite and positive, R_s >= `STATOR_RESISTANCE_MIN_PU`,
    X_l >= `LEAKAGE_REACTANCE_MIN_PU`, X_m <= `MAGNETISING_REACTANCE_MAX_PU` (per unit of
    z_b = V_ph/I_n [Ω]: beyond them the least squares ran to a boundary of its
    log-parameters), and every rated residual within `FIT_RESIDUAL_MAX`."""
    pu = {"R_s": R_s / z_b, "R_r": R_r / z_b, "X_l": omega_e * L_l / z_b, "X_m": omega_e * L_m / z_b}
    rated = {k: residuals[k] for k in rated_keys}
    shown = (", ".join(f"{k} {v:.3g}" for k, v in pu.items()) + " per unit of V_ph/I_n; residuals "
             + ", ".join(f"{k} {100.0 * v:+.1f} %" for k, v in rated.items()))
    finite = all(math.isfinite(v) and v > 0.0 for v in pu.values()) and all(math.isfinite(v) for v in rated.values())
    if not finite:
        field, why = "rated_current", "the fit gives no finite circuit"
    elif pu["R_s"] < STATOR_RESISTANCE_MIN_PU:
        field, why = "efficiency", (f"the fit runs to R_s -> 0 (below {STATOR_RESISTANCE_MIN_PU:g} per unit): the "
                                    "efficiency, power factor and breakdown torque leave no stator copper loss")
    elif pu["X_m"] > MAGNETISING_REACTANCE_MAX_PU:
        field, why = "power_factor", (f"the fit runs to L_m -> inf (X_m above {MAGNETISING_REACTANCE_MAX_PU:g} per "
                                      "unit): no magnetising current is left for this power factor and breakdown torque")
    elif pu["X_l"] < LEAKAGE_REACTANCE_MIN_PU:
        field, why = "breakdown_torque_ratio", (f"the fit runs to L_l -> 0 (below {LEAKAGE_REACTANCE_MIN_PU:g} per "
                                                "unit): the breakdown torque is too high for the other data")
    else:
        worst = max(rated, key=lambda k: abs(rated[k]))
        if abs(rated[worst]) <= FIT_RESIDUAL_MAX:
            return
        field = _RESIDUAL_FIELDS[worst]
        why = (f"the best single-cage circuit misses the rated {worst.replace('_', ' ')} by "
               f"{100.0 * rated[worst]:+.1f} % (at most ±{100.0 * FIT_RESIDUAL_MAX:g} %)")
    raise DataSheetError(field, getattr(sheet, field), f"{why} ({shown})")


# --------------------------------------------------------------------------- validation (thesis C.2)


def krause_2250hp() -> MachineParameters:
    """Krause et al. (2013) 2250 hp, 2300 V, 60 Hz, 4-pole machine (thesis Table C.2, unrounded).

    r_s 0.029 Ω, X_ls = X'_lr 0.226 Ω, X_M 13.04 Ω at 60 Hz, r'_r 0.022 Ω, J 63.87 kg m².
    """
    omega_b = 2 * np.pi * 60.0
    return MachineParameters(R_s=0.029, R_r=0.022, L_ls=0.226 / omega_b, L_lr=0.226 / omega_b,
                             L_m=13.04 / omega_b, poles=4, J=63.87)


KRAUSE_V_LL = 2300.0  #: V rms line-to-line
KRAUSE_F = 60.0  #: Hz
KRAUSE_T_B = 8.9e3  #: N m, base torque of the 2250 hp machine (Krause Table 6.10-1)


def _with_static_curve(ds, params):
    ss = steady_state(params, KRAUSE_V_LL, KRAUSE_F, ds["slip"].values)
    ds["steady_state_torque"] = xr.Variable(("time",), ss.torque, {
        "units": "N m", "long_name": "equivalent-circuit torque at the instantaneous speed"})
    ds["steady_state_current_rms"] = xr.Variable(("time",), ss.stator_current, {
        "units": "A", "long_name": "equivalent-circuit stator current at the instantaneous speed"})
    return ds


def krause_load_step(t_step: float = 3.0, t_end: float = 4.5, load: float = KRAUSE_T_B,
                     rtol: float = 1e-9, atol: float = 1e-9) -> xr.Dataset:
    """Krause's 2250 hp machine: free acceleration, then a step of load torque at ``t_step``.

    Two runs joined at ``t_step`` (the step is a discontinuity of the right-hand side).
    ``t_step`` must come after the run-up (≈ 2.4 s): a step of T_B before it stalls the
    machine (T_B exceeds its torque below ≈ 1000 rpm).  After the step the slip settles
    within 1e-4 in 1.0 s and 1e-6 in 1.5 s.
    The settled state should be the equivalent-circuit point at ``load`` (≈ 1786 rpm,
    ≈ 456 A rms for T_B = 8.9 kN m).
    """
    if not (0.0 < t_step < t_end):
        raise ValueError(f"t_step = {t_step!r}: must be in (0, t_end = {t_end!r})")
    params = krause_2250hp()
    first = simulate_direct_on_line(params, KRAUSE_V_LL, KRAUSE_F, 0.0, t_step, rtol=rtol, atol=atol)
    end = first.isel(time=-1)
    second = simulate_direct_on_line(
        params, KRAUSE_V_LL, KRAUSE_F, float(load), t_end, t_start=t_step,
        omega_m0=float(end["rotor_speed"]),
        initial_flux=(end["stator_flux_ab"].values, end["rotor_flux_ab"].values), rtol=rtol, atol=atol)
    ds = xr.concat([first, second.isel(time=slice(1, None))], dim="time", data_vars="all",
                   coords="minimal", compat="override", combine_attrs="override")
    ds.attrs["t_step_s"] = float(t_step)
    ds.attrs["load_N_m"] = float(load)
    return _with_static_curve(ds, params)
