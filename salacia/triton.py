"""Time integration of the coupled model (thesis B.1, B.3): drivers, outputs, controller sampling.

The equations live in `salacia.plant` (state layout, plant arrays, the compiled
right-hand side calling the sub-models' kernels); here they are integrated by one of two
drivers:

* ``rk45`` — the reference: SciPy's ``RK45`` on the full state (mechanics and machine
  fluxes), restarted at every controller sample instant with the controller's output
  held (zero-order hold, the voltage rotating at ``omega_u`` for an ideal sine).  The
  leg is the full FE model (all of its free-leg modes, an exact change of basis).
* ``fast`` — multi-rate (docs/theory/integration.md): the machine fluxes advance exactly over each
  controller sample (`salacia.drives.machine.flux_zoh_step`, the linear electrical equations
  at the held voltage) with the rotor speed extrapolated over a short mechanical window
  (≤ 2 ms, `FAST_WINDOW`); the mechanics then advance over the window with a compiled, adaptive
  Dormand–Prince 5(4) (the RK45 scheme) driven by the machines' torque interpolated
  between the samples; the leg in a truncated Ritz basis: the six rigid-body modes,
  the modes of the leg held by the jack house up to ``modalCutoffFrequency`` and the
  static hanging shape (so that the t = 0 equilibrium and rigid lowering by many metres
  are exact).  `tests/test_triton.py` checks it against the reference.

The seabed's history (plastic penetration, touchdown point) is updated after each
accepted step, never inside the right-hand side.  Units SI throughout.
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import time
from collections import namedtuple
from dataclasses import dataclass

import numba as nb
import numpy as np
from numba.extending import overload
from scipy.integrate import RK45

from salacia.drives.control import controllers as control
from salacia.drives.control import kernels as control_kernels
from salacia.drives import dclink
from salacia.drives import energy as drive_energy
from salacia.jackhouse import contacts as jacking
from salacia.leg import truss as leg
from salacia.drives import machine
from salacia.drives import protection
from salacia.config import Config
from salacia.drives.control.kernels import filtered_attitude, levelling_correction
from salacia.extremes import leg_monitor, new_extremes, track_dc_link, track_machines, track_step
from salacia.io.interrupts import Interrupted
from salacia.plant import (LegBasis, Plant, RunOptions, StateLayout, build_plant, excitation_at_knots_nb,
                           excitation_window_nb, full_rhs, initial_history, initial_state, leg_basis,
                           leg_hydro_loads, leg_interface_at, leg_interface_forces, mechanics_rhs,
                           mechanics_rhs_excited, observed_leg_state, spudcan_reaction, contact_range, contact_rows,
                           state_layout, updated_histories)

log = logging.getLogger(__name__)

__all__ = ["Simulation", "SimulationError", "DriveTrip", "StopRequested", "derived_outputs", "advance_mechanics",
           "electrical_sample", "FAST_WINDOW", "STOP_POLL_SPAN"]

#: longest mechanical window of the fast path [s]: the electrical sub-steps extrapolate the
#: rotor speed linearly over it, so the coupling error grows with its square.  Measured
#: against the RK45 reference (V/Hz, 1 s with waves, all leg modes): 1 / 2 / 4 ms windows
#: differ by 1.0e-5 / 4.6e-5 / 1.9e-4 of the peak machine torque and 1.4e-5 / 5.5e-5 /
#: 2.2e-4 rad/s in rotor speed; 2 ms keeps the torque within a fifth of the test's 1e-3 at
#: the default modal cutoff (3.3e-4), where the chord loads' error is the basis
#: truncation's (8.8e-4 of their range for every window), and takes 25 % fewer mechanical
#: steps than 1 ms (the steps, ≈ 0.6–0.8 ms, no longer split every 1 ms window in two).
FAST_WINDOW = 2.0e-3

#: longest simulated span [s] of one driver call of `Simulation.run` (a compiled
#: `_run_windows`, or the RK45 steps): the run polls ``should_stop`` between calls, so a
#: signal stops it within this span whatever the output rate (≈ 0.15 s wall for the default
#: model, integrated at ≈ 0.4 simulated s per wall s).  The default output interval (20 Hz),
#: so that a default run makes the same calls as without the cap; 25 windows of `FAST_WINDOW`.
STOP_POLL_SPAN = 0.05

# compiled copies of the sub-models' plain-array kernels (they stay callable from Python)
_flux_zoh_nb = nb.njit(cache=True)(machine.flux_zoh_step)
_vhz_sample_nb = control_kernels.compiled_sample_kernels()["vhz"]
_ramp_nb = nb.njit(cache=True)(control_kernels.setpoint_ramp)


@nb.njit(cache=True)
def book_electrics(books, dc, bus, ls0, lr0, ls1, lr1, u0, omega_u, om0, om1, dt, P, ext, t):
    """One sample's energy books and the shared bus (`drive_energy.book_sample`); the bus
    voltage's peak into the run's extremes at the sample's end ``t`` [s]."""
    mp = P.machines
    drive_energy.book_sample(books, dc, bus, ls0, lr0, ls1, lr1, u0, omega_u, om0, om1, dt, mp.R_s, mp.R_r,
                             mp.L_s, mp.L_r, mp.L_m, mp.pole_pairs)
    track_dc_link(t, dc[0], ext)


def kernels_cached() -> bool:
    """True when the fast path's compiled loop (`_run_windows`) is compiled in this process
    or found in numba's disk cache for these sources; False on the first run of a version,
    when the first call compiles the model's kernels for minutes."""
    if _run_windows.signatures:
        return True
    try:
        index = _run_windows._cache._cache_file._index_path  # numba's cache index file
    except AttributeError:  # another numba's internals: nothing to say
        return True
    return os.path.exists(index)


class SimulationError(RuntimeError):
    """The integration cannot go on (non-finite state, step-size collapse)."""


class DriveTrip(SimulationError):
    """A drive protection or the jack-house check stopped the run (at the tripping controller
    sample, or the end of the mechanical window of the tripping step; `salacia.drives.protection`);
    ``trip`` the `salacia.drives.protection.Trip`."""

    def __init__(self, trip):
        super().__init__(str(trip))
        self.trip = trip


class StopRequested(Exception):
    """A stop asked for from outside (signal): ``reason`` says which."""

    def __init__(self, reason: str):
        super().__init__(reason)
        self.reason = reason


# =========================================================================== fast path kernels

# Dormand–Prince 5(4) tableau (the RK45 scheme of SciPy)
_C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0])
_A = np.array([
    [0, 0, 0, 0, 0, 0],
    [1 / 5, 0, 0, 0, 0, 0],
    [3 / 40, 9 / 40, 0, 0, 0, 0],
    [44 / 45, -56 / 15, 32 / 9, 0, 0, 0],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0, 0],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656, 0],
    [35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84]])
_B = np.array([35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0])
_E = np.array([-71 / 57600, 0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40])


@nb.njit(cache=True)
def _tau_interp(t, t0, dt_s, tau_samples):
    """Machine torque at t from samples at t0 + k dt_s (linear, clamped)."""
    n = tau_samples.shape[0]
    u = (t - t0) / dt_s
    k = int(math.floor(u))
    if k < 0:
        return tau_samples[0].copy()
    if k >= n - 1:
        return tau_samples[n - 1].copy()
    w = u - k
    return (1.0 - w) * tau_samples[k] + w * tau_samples[k + 1]


@nb.njit(cache=True, nogil=True)
def advance_mechanics(y, t0, t1, tau_samples, dt_s, history, h, rtol, atol, h_min, P, monitors, ext, trip_args,
                      trip, f0):
    """Compiled adaptive Dormand–Prince 5(4) of the mechanics from t0 to t1.

    Torque from ``tau_samples`` (k, n_p) at t0 + j dt_s; ``f0`` the derivative at
    (t0, ``y``) with the torque ``tau_samples[0]`` (`mechanics_rhs`, or a previous step's
    last stage, `_retorqued`).  Seabed history and the run's
    extremes (``ext``, `extremes.track_step` with the legs' ``monitors``) updated after
    every accepted step, and the first overspeed or jack-house exceedance recorded in
    ``trip`` (`protection.trip_at_step` with ``trip_args``; the caller stops the run).
    The wave excitation is summed over its components once per piece of the window, not
    per stage (`hull.excitation_window`: cubic Hermite pieces of at most `FAST_WINDOW`,
    exact at their knots, within 3e-11 of the force between them).  Error norm and step
    control as SciPy's RK45 (rms norm, safety 0.9, factor in [0.2, 10]).  Returns
    ``(y, history, h, status, n_steps, n_rejected, f1)``, ``f1`` the
    derivative at the end with the torque ``tau_samples[-1]`` (the last accepted step's
    FSAL stage); status 0 ok, 1 step below ``h_min``, 2 non-finite state.
    """
    n = y.shape[0]
    K = np.empty((7, n))
    t = t0
    n_steps = n_rejected = 0
    f0 = f0.copy()
    hp = P.hull  # the wave excitation over the window: cubic pieces, exact at their knots
    wave_t, wave_f, wave_df = excitation_window_nb(t0, t1, hp.f_re_sets, hp.f_im_sets, hp.amplitude, hp.omega,
                                                   hp.alpha, hp.ramp, FAST_WINDOW)
    f_wave = np.empty((wave_f.shape[1], 6))
    while t < t1:
        if t + h >= t1 or t1 - (t + h) < 1e-3 * h:
            h_try = t1 - t
        else:
            h_try = h
        ys = np.empty(n)
        y_new = np.empty(n)
        rejected = False
        while True:
            K[0] = f0
            for s in range(1, 7):
                # explicit loops: no temporaries in the stage sums
                for i in range(n):
                    acc = y[i]
                    for j in range(s):
                        acc += h_try * _A[s, j] * K[j, i]
                    ys[i] = acc
                ts = t + _C[s] * h_try
                K[s] = mechanics_rhs_excited(ts, ys, _tau_interp(ts, t0, dt_s, tau_samples), history, P,
                                             excitation_at_knots_nb(ts, wave_t, wave_f, wave_df, f_wave))
            # K[6] was evaluated at y + h Σ A[6] K = the 5th-order solution (FSAL)
            y_new[:] = ys
            # error of the embedded 4th-order solution, rms norm as SciPy's RK45
            e2 = 0.0
            for i in range(n):
                err = 0.0
                for j in range(7):
                    err += _E[j] * K[j, i]
                sc = atol + rtol * max(abs(y[i]), abs(y_new[i]))
                e2 += (h_try * err / sc) ** 2
            e = math.sqrt(e2 / n)
            if not np.isfinite(e):
                return y, history, h, 2, n_steps, n_rejected, f0
            if e <= 1.0:
                fac = 10.0 if e == 0.0 else min(10.0, 0.9 * e ** -0.2)
                if rejected:  # SciPy's RK45: no growth right after a rejection
                    fac = min(1.0, fac)
                t = t + h_try
                y = y_new.copy()
                f0 = K[6].copy()
                history = updated_histories(y, history, P)
                track_step(t, y, history, P, monitors, ext)
                protection.trip_at_step(t, y, trip_args, trip)
                n_steps += 1
                if h_try >= h or t < t1:
                    h = h_try * fac
                break
            h_try = h_try * max(0.2, 0.9 * e ** -0.2)
            h = h_try
            n_rejected += 1
            rejected = True
            if h_try < h_min:
                return y, history, h_try, 1, n_steps, n_rejected, f0
    return y, history, h, 0, n_steps, n_rejected, f0



@nb.njit(cache=True)
def electrical_sample(lam_s, lam_r, u0, omega_u, omega_m, dt, P):
    """Exact flux update over one held sample; currents and torque at its end."""
    mp = P.machines
    ls, lr = _flux_zoh_nb(lam_s, lam_r, u0, omega_u, omega_m, dt, mp.R_s, mp.R_r, mp.L_s, mp.L_r, mp.L_m,
                          mp.pole_pairs)
    i_s, _ = machine.currents(ls, lr, mp.L_s, mp.L_r, mp.L_m)
    return ls, lr, i_s, machine.torque(ls, i_s, mp.pole_pairs)


@nb.njit(cache=True)
def _dtc_step(ctl, i_s, om_m, w_ref, T_s, v_dc):
    """One DTC sample (`control_kernels.dtc_sample_kernel`, compiled): held voltage, its rotation
    (0), ω_e, inverter legs switched; ``ctl`` `control.DtcLoopArgs`.  The results are views of
    its work arrays (`control_kernels.DtcWork`), overwritten by the next sample."""
    wk = ctl.work
    control_kernels.dtc_sample_into(ctl.state_f, ctl.state_i, i_s, om_m, wk.tau_ext, True, w_ref, T_s, v_dc,
                                    ctl.design, ctl.machine, wk.avg_start, wk.avg_index, wk.avg_weight, ctl.lookup,
                                    ctl.state_bits, ctl.state_u_unit_ab, wk.u_ab, wk.lambda_s_hat_ab, wk.out_f,
                                    wk.out_i, wk.bits)
    for k in range(i_s.shape[0]):
        wk.n_switched[k] = wk.out_i[control_kernels.DTC_OUT_N_SWITCHED, k]
    return wk.u_ab, wk.omega_u, wk.out_f[control_kernels.DTC_OUT_OMEGA_E], wk.n_switched


@nb.njit(cache=True)
def _vhz_step(ctl, i_s, om_m, w_ref, T_s, v_dc):
    """One V/Hz sample (`control_kernels.vhz_sample_kernel`): voltage at t_k, its rotation ω_e, ω_e,
    0; ``ctl`` `control.VhzLoopArgs`."""
    u0, out_f = _vhz_sample_nb(ctl.state_f, om_m, ctl.closed_loop, w_ref, T_s, v_dc, ctl.design, ctl.pole_pairs,
                               ctl.averaging)
    return (u0, out_f[control_kernels.VHZ_OUT_OMEGA_U].copy(), out_f[control_kernels.VHZ_OUT_OMEGA_E].copy(),
            np.zeros(i_s.shape[0]))


def sample_step(ctl, i_s, om_m, w_ref, T_s, v_dc):
    """One controller sample of the law whose `loop_arguments` ``ctl`` is: `_dtc_step` for
    `control_kernels.DtcLoopArgs`, `_vhz_step` for `VhzLoopArgs`.  Compiled code resolves
    the law from the argument's type at compile time (the overload below), so the fast
    path's window is one cacheable function for both laws."""
    step = _dtc_step if isinstance(ctl, control_kernels.DtcLoopArgs) else _vhz_step
    return step(ctl, i_s, om_m, w_ref, T_s, v_dc)


@overload(sample_step)
def _sample_step_compiled(ctl, i_s, om_m, w_ref, T_s, v_dc):
    if getattr(ctl, "instance_class", None) is control_kernels.DtcLoopArgs:
        return lambda ctl, i_s, om_m, w_ref, T_s, v_dc: _dtc_step(ctl, i_s, om_m, w_ref, T_s, v_dc)
    if getattr(ctl, "instance_class", None) is control_kernels.VhzLoopArgs:
        return lambda ctl, i_s, om_m, w_ref, T_s, v_dc: _vhz_step(ctl, i_s, om_m, w_ref, T_s, v_dc)
    return None


@nb.njit(cache=True)
def _retorqued(f, tau_from, tau_to, P):
    """The mechanics' derivative ``f`` (`mechanics_rhs`) evaluated with the machine torques
    ``tau_from`` (n_p,) [N m], moved to the torques ``tau_to`` at the same time and state:
    the torque enters only the rotor accelerations, linearly (J_r θ̈_r = τ_m + τ_loss − τ_g/n_g,
    `jacking.drivetrain_accelerations`), so one stage carries from one window into the
    next without a new right-hand side (none with the rotors braked)."""
    out = f.copy()
    if P.brake:
        return out
    rs = P.offset.rotor_speed
    for k in range(len(P.legs)):
        lg = P.legs[k]
        for i in range(lg.p0, lg.p0 + lg.n_p):
            out[rs + i] += (tau_to[i] - tau_from[i]) / lg.J_rotor
    return out


@nb.njit(cache=True)
def _torque_line(tau, m):
    """(2, n) torque at the window's start and end from samples ``tau`` (m+1, n) at its
    sample instants: least-squares line through the per-sample means (trapezoid) at the
    sample midpoints; the line keeps the window's mean torque exactly."""
    n = tau.shape[1]
    line = np.empty((2, n))
    for i in range(n):
        if m == 1:
            line[0, i] = line[1, i] = 0.5 * (tau[0, i] + tau[1, i])
            continue
        avg = 0.0
        for j in range(m):
            avg += 0.5 * (tau[j, i] + tau[j + 1, i])
        avg /= m
        s_mean, s_s = 0.0, 0.0
        for j in range(m):
            s = (j + 0.5) / m - 0.5  # midpoints on [-1/2, 1/2]
            s_mean += s * (0.5 * (tau[j, i] + tau[j + 1, i]) - avg)
            s_s += s * s
        slope = s_mean / s_s
        line[0, i] = avg - 0.5 * slope
        line[1, i] = avg + 0.5 * slope
    return line


@nb.njit(cache=True)
def _window_electrics(y_m, lam_s, lam_r, t0, m, T_s, f_start, tau_start, P, ctl, dc, bus,
                      switch_count, books, held, u_held, om_u_held, omega_e_held, n_sw_held, ext, trip_args, trip):
    """Controller samples and exact electrical steps over one fast-path window (compiled).

    ``f_start`` is the mechanics' derivative at the window start (t0, ``y_m``) evaluated
    with the machine torque ``tau_start`` (`_retorqued` moves it to the fluxes' torque).

    ``ctl`` the controller's `loop_arguments` (its type picks the law, `sample_step`).
    ``dc`` the shared bus (voltage, chopper switch; `salacia.drives.dclink`), advanced with the
    energy ``books`` at every sample (`machine.held_sample`, `drive_energy.book_energies`); the
    controller sees the bus voltage at the sample's start.
    ``held``: the first sample applies the given command (``u_held`` (n_p, 2), its rotation
    ``om_u_held``, ``omega_e_held``, legs switched ``n_sw_held``) instead of sampling the
    controller — the command of `initial_command` at t = 0.  The rotor speed is
    extrapolated linearly from the window start (module docstring).  Every sample's
    currents and torque go to the run's extremes ``ext`` (`extremes.track_machines`) and to the
    overcurrent and overtorque checks (`protection.trip_at_sample`, recorded in ``trip``), the
    bus to the DC overvoltage check (`protection.trip_at_bus`): the window ends at the first
    sample over a limit.  Returns the torque samples (m'+1, n_p) of
    the m' <= m samples done, the new fluxes, and the last sample's ω_e and v*.
    """
    n_p = P.machines.R_s.shape[0]
    mp = P.machines
    rs = P.offset.rotor_speed
    om_r0 = y_m[rs:rs + n_p].copy()
    hull_q = y_m[P.offset.hull_q:P.offset.hull_q + 6].copy()
    lv = ctl.levelling
    lam_s, lam_r = lam_s.copy(), lam_r.copy()  # advanced in place, sample by sample
    i_s, _ = machine.currents(lam_s, lam_r, mp.L_s, mp.L_r, mp.L_m)  # then overwritten sample by sample
    tau_j = np.empty(n_p)
    tau0 = machine.torque(lam_s, i_s, mp.pole_pairs)
    alpha_r = _retorqued(f_start, tau_start, tau0, P)[rs:rs + n_p]
    tau = np.empty((m + 1, n_p))
    tau[0] = tau0
    # the window's work arrays: no allocation per sample
    om_j, om_mid, w_ref = np.empty(n_p), np.empty(n_p), np.empty(n_p)
    e_t, e_cu, e_ag, dW = np.empty(n_p), np.empty(n_p), np.empty(n_p), np.empty(n_p)
    omega_e = np.zeros(n_p)
    v_leg = 0.0
    for j in range(m):
        tj = t0 + j * T_s
        for k in range(n_p):
            om_j[k] = om_r0[k] + alpha_r[k] * (j * T_s)
            om_mid[k] = om_r0[k] + alpha_r[k] * ((j + 0.5) * T_s)
        v_leg = _ramp_nb(tj, ctl.v_set, ctl.t_ramp)
        # every machine's speed reference: v* and its leg's levelling correction (hull
        # attitude at the window start through the inclinometer filter; the loop is slow)
        if lv.gain > 0.0:
            q_f = filtered_attitude(lv.attitude, hull_q, lv.alpha)
            w_ref[:] = ctl.w_per_v * (v_leg + levelling_correction(q_f, v_leg, lv.gain, lv.leg_xy, lv.machine_leg))
        else:
            w_ref[:] = ctl.w_per_v * v_leg
        if held and j == 0:
            u0, om_u, omega_e, n_sw = u_held, om_u_held, omega_e_held, n_sw_held
        else:
            u0, om_u, omega_e, n_sw = sample_step(ctl, i_s, om_j, w_ref, T_s, dc[0])
        switch_count += n_sw
        machine.held_sample(lam_s, lam_r, u0, om_u, om_mid, T_s, mp.R_s, mp.R_r, mp.L_s, mp.L_r, mp.L_m,
                            mp.pole_pairs, i_s, tau_j, e_t, e_cu, e_ag, dW)
        drive_energy.book_energies(books, dc, bus, e_t, e_cu, e_ag, dW, T_s)
        track_dc_link(tj + T_s, dc[0], ext)
        track_machines(tj + T_s, i_s, tau_j, ext)
        tau[j + 1] = tau_j
        if (protection.trip_at_sample(tj + T_s, i_s, tau_j, trip_args, trip)
                or protection.trip_at_bus(tj + T_s, dc[0], trip_args, trip)):
            return tau[:j + 2].copy(), lam_s, lam_r, omega_e.copy(), v_leg
    return tau, lam_s, lam_r, omega_e.copy(), v_leg


@nb.njit(cache=True)
def _elapsed(prof, slot, t_start):
    """Profiling (``prof`` non-empty, `benchmarks/run_benchmarks.py`): add the wall time since
    ``t_start`` to ``prof[slot]``; returns the time now.  Nothing, and no clock read, when
    ``prof`` is empty (a run)."""
    if prof.shape[0] == 0:
        return 0.0
    with nb.objmode(t_now="f8"):
        t_now = time.perf_counter()
    if slot >= 0:
        prof[slot] += t_now - t_start
    return t_now


#: ``prof`` slots of `_run_windows`: wall time in the electrics and in the mechanics [s],
#: accepted and rejected mechanical steps, windows
PROF_ELECTRICS, PROF_MECHANICS, PROF_STEPS, PROF_REJECTED, PROF_WINDOWS = range(5)
N_PROF = 5


@nb.njit(cache=True, nogil=True)
def _run_windows(y, k0, n_samples, n_win, T_s, history, h, rtol, atol, h_min, P, ctl, dc, bus, switch_count,
                 books, held, u_held, om_u_held, omega_e_held, n_sw_held, monitors, ext, trip_args, trip, prof):
    """The fast path over ``n_samples`` controller samples from sample ``k0`` (compiled; module
    docstring): windows of ``n_win`` samples, each the controller samples and exact electrical
    steps (`_window_electrics`), then the mechanics over the window (`advance_mechanics`)
    driven by the window's torque as a straight line (`_torque_line`: least squares through
    the per-sample means at the sample midpoints; the inverter's switching ripple (≥ f_s/2)
    is filtered by the rotor inertia anyway, and resolving its kinks would force the
    mechanical step down to the sample period).  The mechanics' last stage carries into the
    next window (`_retorqued`).  ``held``: the first window's first sample applies the given
    command (t = 0).  Stops early at a trip (the tripping sample, or the end of the window of
    a tripping step) or a failed window.

    Returns ``(y, history, h, status, samples done, t0 and samples of the last window, its
    last ω_e, v*)``; status as `advance_mechanics` (2 also for non-finite fluxes).
    """
    o = P.offset
    n_mech = o.n_mech
    n_p = P.machines.R_s.shape[0]
    y_m = y[:n_mech].copy()
    lam_s = y[o.flux_s_ab:o.flux_s_ab + 2 * n_p].copy().reshape((n_p, 2))
    lam_r = y[o.flux_r_ab:o.flux_r_ab + 2 * n_p].copy().reshape((n_p, 2))
    zero = np.zeros(n_p)
    _, _, _, tau_prev = electrical_sample(lam_s, lam_r, np.zeros((n_p, 2)), zero, y_m[o.rotor_speed:o.rotor_speed + n_p],
                                          0.0, P)
    f_prev = mechanics_rhs(k0 * T_s, y_m, tau_prev, history, P)
    done, status, m, t_w = 0, 0, 0, k0 * T_s
    omega_e = zero
    v_leg = 0.0
    while done < n_samples:
        m = min(n_win, n_samples - done)
        t_w = (k0 + done) * T_s
        first = held and done == 0
        t_clock = _elapsed(prof, -1, 0.0)
        tau, lam_s, lam_r, omega_e, v_leg = _window_electrics(
            y_m, lam_s, lam_r, t_w, m, T_s, f_prev, tau_prev, P, ctl, dc, bus, switch_count, books, first,
            u_held, om_u_held, omega_e_held, n_sw_held, ext, trip_args, trip)
        t_clock = _elapsed(prof, PROF_ELECTRICS, t_clock)
        m = tau.shape[0] - 1  # the samples done (a machine trip ends the window at its sample)
        line = _torque_line(tau, m)
        y_m, history, h, status, n_steps, n_rejected, f_prev = advance_mechanics(
            y_m, t_w, t_w + m * T_s, line, m * T_s, history, min(h, m * T_s) if h > 0 else m * T_s, rtol, atol,
            h_min, P, monitors, ext, trip_args, trip, _retorqued(f_prev, tau_prev, line[0], P))
        _elapsed(prof, PROF_MECHANICS, t_clock)
        if prof.shape[0] > 0:
            prof[PROF_STEPS] += n_steps
            prof[PROF_REJECTED] += n_rejected
            prof[PROF_WINDOWS] += 1
        tau_prev = line[1]
        done += m
        if status == 0 and not (np.all(np.isfinite(lam_s)) and np.all(np.isfinite(lam_r))):
            status = 2
        if status != 0 or trip[protection.REC_KIND] >= 0:
            break
    y_new = np.concatenate((y_m, lam_s.ravel(), lam_r.ravel()))
    return y_new, history, h, status, done, t_w, m, omega_e, v_leg


# =========================================================================== outputs

@dataclass
class _OutputContext:
    leg: object  # the `geometrybuilder.LegInstance` the results describe in full
    basis: LegBasis
    layout: StateLayout
    chord_element: np.ndarray  # (3, n_cn-1) element index of chord segment j..j+1
    sections_ea: np.ndarray
    p_cr: float
    k: int = 0  # its index among the vessel's legs
    legs: tuple = ()  # every leg (`geometrybuilder.LegInstance`), for the vessel series


def _output_context(leg_model, basis, layout, k: int = 0, legs: tuple = ()) -> _OutputContext:
    g = leg_model.geometry
    el = g.elements
    pair = {(int(min(a, b)), int(max(a, b))): k for k, (a, b) in enumerate(el)}
    cn = g.chord_nodes
    chord_element = np.array([[pair.get((int(min(cn[c, j], cn[c, j + 1])), int(max(cn[c, j], cn[c, j + 1]))), -1)
                               for j in range(cn.shape[1] - 1)] for c in range(3)])
    return _OutputContext(leg_model, basis, layout, chord_element, leg_model.ea_element,
                          leg.chord_buckling_load(leg_model.leg_params), k, tuple(legs) or (leg_model,))


def _lowest_rack_displacement(lm, qn, th_p, hq):
    """Rack vertical displacement of each chord at its lowest pinion level relative to
    the hull there [m] (3,), with the lowest pinions' chords and lower chord-node indices
    (where `derived_outputs` takes the chord force)."""
    jp, house, g = lm.jacking_params, lm.house, lm.geometry
    lowest = np.flatnonzero(house.pinion_level == 0)
    s_low = house.pinion_z0[lowest] + jp.r_pinion * th_p[lowest]
    chords = house.pinion_chord[lowest]
    lo, hi, w_hi, _ = jacking.locate(lm.chord_node_z, chords, s_low)
    cn = g.chord_nodes
    w_low = (1 - w_hi) * qn[cn[chords, lo], 2] + w_hi * qn[cn[chords, hi], 2]
    rack_w = np.array([np.mean(w_low[chords == c]) for c in range(3)])
    # relative to the hull at the pinions (the hull's roll and pitch are no phase difference)
    xy = house.chord_xy
    rack_w -= hq[2] + hq[3] * xy[:, 1] - hq[4] * xy[:, 0]
    return rack_w, chords, lo


def vessel_outputs(ctx: _OutputContext, P: Plant, y: np.ndarray, history: np.ndarray) -> dict:
    """The per-leg series of results.nc (dimension ``leg``) at one instant: every leg's
    load on its pinions, seabed reaction and penetration, rack phase difference, and the
    hull's height at the leg."""
    lay = ctx.layout
    b = lay.blocks
    hq = y[b["hull_q"]]
    n = len(ctx.legs)
    out = {name: np.zeros(n) for name in ("leg_load", "leg_seabed_force", "leg_penetration", "leg_rack_phase",
                                          "hull_height_at_leg")}
    for k, lm in enumerate(ctx.legs):
        lb, la = lay.leg_blocks(k), P.legs[k]
        x, xd = y[lb["leg_x"]], y[lb["leg_v"]]
        qo, vo = observed_leg_state(x, xd, la)
        qn, th_p = qo.reshape(-1, 6), y[lb["pinion_angle"]]
        _, _, F_rack, _, _ = leg_interface_forces(qn, vo.reshape(-1, 6), hq, y[b["hull_v"]], th_p,
                                                  y[lb["pinion_speed"]], la.interface)
        F_sb, _, pen = spudcan_reaction(qo, vo, history[k], la)
        rack_w, _, _ = _lowest_rack_displacement(lm, qn, th_p, hq)
        ax, ay = lm.axis_xy
        out["leg_load"][k] = float(np.sum(F_rack))
        out["leg_seabed_force"][k] = float(F_sb[2])
        out["leg_penetration"][k] = float(pen)
        out["leg_rack_phase"][k] = float(np.max(rack_w) - np.min(rack_w))
        out["hull_height_at_leg"][k] = float(hq[2] + hq[3] * ay - hq[4] * ax)
    return out


def derived_outputs(ctx: _OutputContext, P: Plant, t: float, y: np.ndarray, history: np.ndarray, command,
                    switch_count: np.ndarray, interval: float) -> dict:
    """Every results.nc time series at one instant, from the state (docs/architecture.md).

    results.nc describes one leg in full (``ctx.leg``, ``[vessel] detailLeg``) and every
    leg by the series of `vessel_outputs`; ``history`` (n_legs, 6)."""
    lm, lay = ctx.leg, ctx.layout
    k_leg = ctx.k
    b, lb = lay.blocks, lay.leg_blocks(k_leg)
    la = P.legs[k_leg]
    g = lm.geometry
    n_p = lm.n_pinions
    jp = lm.jacking_params
    x, xd = y[lb["leg_x"]], y[lb["leg_v"]]
    q = ctx.basis.T @ x
    qn = q.reshape(-1, 6)
    qo, vo = observed_leg_state(x, xd, la)
    hq = y[b["hull_q"]]
    th_p, om_p = y[lb["pinion_angle"]], y[lb["pinion_speed"]]
    om_r, th_r = y[lb["rotor_speed"]], y[lb["rotor_angle"]]
    _, _, F_rack, F_guide, cs = leg_interface_at(y, lay, P, k_leg)
    F_sb, M_sb, pen = spudcan_reaction(qo, vo, history[k_leg], la)
    n_el = leg.axial_force_kernel(q, g.nodes, g.elements, ctx.sections_ea)
    # chord force and rack displacement at the lowest pinion level of each chord
    house = lm.house
    rack_w, chords, lo = _lowest_rack_displacement(lm, qn, th_p, hq)
    chord_force = np.array([np.mean(n_el[ctx.chord_element[c, lo[chords == c]]]) for c in range(3)])
    m_j, m_g = jacking.leg_moments(F_rack, F_guide, house)
    mp = P.machines
    pm = slice(la.p0, la.p0 + n_p)
    lam_s = y[b["flux_s_ab"]].reshape(-1, 2)[pm]
    lam_r = y[b["flux_r_ab"]].reshape(-1, 2)[pm]
    i_s, _ = machine.currents(lam_s, lam_r, mp.L_s[pm], mp.L_r[pm], mp.L_m[pm])
    tau = machine.torque(lam_s, i_s, mp.pole_pairs[pm])
    if command is not None:
        omega_e = np.asarray(command.omega_e, dtype=float)[pm]
        with np.errstate(divide="ignore", invalid="ignore"):
            slip = np.where(np.abs(omega_e) > 1e-9, 1.0 - mp.pole_pairs[pm] * om_r / omega_e, np.nan)
        v_set = float(command.leg_speed_setpoint)
    else:
        slip = np.full(n_p, np.nan)
        v_set = 0.0
    shape3 = (3, jp.n_levels, 2)
    h = P.hull
    hydro = leg_hydro_loads(t, x, xd, la) if la.hydro_on else {}
    return vessel_outputs(ctx, P, y, history) | hydro | {
        "hull_translation": hq[:3].copy(),
        "hull_rotation": hq[3:].copy(),
        # the incident wave at the hull centre, eta = sum a sin(w t + phi) (salacia.sea.waves)
        "wave_elevation": float(np.sum(h.amplitude * np.sin(h.omega * t + h.alpha))),
        "node_displacement": qn[:, :3].copy(),
        "element_axial_force": n_el,
        "chord_axial_force": chord_force,
        "spudcan_displacement": qn[g.spudcan_node, :3].copy(),
        "spudcan_rotation": qn[g.spudcan_node, 3:5].copy(),
        "penetration": np.array(pen),
        "seabed_force": F_sb,
        "seabed_moment": M_sb,
        "pinion_force": F_rack.reshape(shape3),
        "pinion_in_contact": (cs != 0).astype(float).reshape(shape3),
        "pinion_speed": om_p.reshape(shape3).copy(),
        "guide_force": F_guide,
        "leg_moment_jacking": m_j,
        "leg_moment_guides": m_g,
        "leg_extension": np.array(jp.r_pinion * np.mean(th_r - lm.hanging.theta_rotor) / jp.n_gear),
        "leg_speed_setpoint": np.array(v_set),
        "rotor_speed": om_r.copy(),
        "machine_torque": tau,
        "stator_current_ab": i_s,
        "stator_flux_ab": lam_s.copy(),
        "slip": slip,
        "switching_rate": switch_count[pm] / interval if interval > 0 else np.zeros(n_p),
        "_contact_state": cs.copy(),
        "rack_displacement": rack_w,
    }


# =========================================================================== simulation


class Simulation:
    """One coupled run: the static model, the plant arrays, the controller and a driver.

    Parameters
    ----------
    model : the built `geometrybuilder.Model` of the run; its ``cfg`` is the run's
        configuration (`geometrybuilder.Model.for_run` gives it for another config that
        differs only in what the static model does not depend on).
    options : `RunOptions` (integrator, brake, radiation damping).
    """

    def __init__(self, model, options: RunOptions = RunOptions()):
        if isinstance(model, Config):
            raise TypeError("Simulation(model, options): the model carries its config; for another "
                            "config use Simulation(model.for_run(cfg), options)")
        cfg = model.cfg
        self.cfg = cfg
        self.model = model
        self.options = options
        self.integrator = options.integrator or cfg.simulation.integrator
        if self.integrator not in ("rk45", "fast"):
            raise ValueError(f"integrator = {self.integrator!r}: allowed rk45 | fast")
        cutoff = 0.0 if self.integrator == "rk45" else cfg.simulation.modal_cutoff_frequency
        self.bases = tuple(leg_basis(lm, cutoff) for lm in model.legs)
        self.layout = state_layout(model, self.bases)
        self.brake = options.brake
        self.P = build_plant(model, self.bases, cfg, options)
        self.v_dc = float(cfg.inverter.dc_voltage)  # the bus at t = 0 (its no-load voltage)
        self.dc_link = model.dc_link
        self.bus = dclink.bus_arrays(self.dc_link)
        self.f_s = float(cfg.control.sampling_frequency)
        self.T_s = 1.0 / self.f_s
        k_detail = cfg.vessel.detail_leg
        self.ctx = _output_context(model.legs[k_detail], self.bases[k_detail], self.layout, k_detail, model.legs)
        self.monitors = tuple(leg_monitor(lm, b) for lm, b in zip(model.legs, self.bases))
        self.extremes = new_extremes(self.layout.n_legs, max(self.layout.n_p))
        # fast path's wall-time profile (`_run_windows`' PROF_* slots); empty: not profiled
        self.profile = np.zeros(0)
        self.reset()
        for k, b in enumerate(self.bases):
            log.info("leg %d basis %s: %d coordinates, highest %.1f Hz", k, b.kind, b.n_x, b.f_max_hz)
        log.info("state %d (mechanical %d)", self.layout.n, self.layout.n_mech)

    @property
    def basis(self) -> LegBasis:
        """The first leg's basis (the one of a one-leg vessel)."""
        return self.bases[0]

    def reset(self):
        """Fresh controller and initial state (every `run` starts from t = 0)."""
        self.controller = None if self.brake else control.build_controller(self.model.control, self.model.drives)
        self.y0, self.command0 = initial_state(self.model, self.bases, self.layout, self.controller,
                                               self.cfg, self.v_dc, brake=self.brake)
        self.dc = np.array([self.v_dc, 0.0])  # the shared bus: voltage [V], chopper switch
        self._observe(self.y0)
        if self.cfg.simulation.initial_state == "equilibrium":
            # the hull's static position q = 0 is its equilibrium with the hanging leg: the
            # static load balances the interface at t = 0 exactly (the weight W in heave,
            # and the tiny guide moments of the chords' radial pinch when the guides touch)
            y_still = self.y0.copy()
            for name in ("hull_v", "leg_v", "pinion_speed"):
                y_still[self.layout.blocks[name]] = 0.0
            f_hull = sum(leg_interface_at(y_still, self.layout, self.P, k)[1] for k in range(self.layout.n_legs))
            self.P = self.P._replace(hull=self.P.hull._replace(f_static=np.ascontiguousarray(-f_hull)))
        # the fast path samples the controller in compiled code, on its packed state
        self._loop_args = self.controller.loop_arguments() if self.controller is not None else None

    # ------------------------------------------------------------------ observed rows
    def _pinion_angles(self, y, k: int):
        return y[self.layout.leg_blocks(k)["pinion_angle"]]

    def _observe(self, y, legs=None):
        """Let the right-hand side see only the chord nodes near the contacts (and the
        spudcan), `plant.contact_rows`; `_maybe_observe` moves the set with the leg."""
        arrays = list(self.P.legs)
        if legs is None:
            legs = range(self.layout.n_legs)
            self._observed = [None] * self.layout.n_legs
        for k in legs:
            rows, self._observed[k] = contact_rows(self.model.legs[k], self.bases[k], self._pinion_angles(y, k))
            arrays[k] = arrays[k]._replace(**rows)
        self.P = self.P._replace(legs=tuple(arrays))

    def _maybe_observe(self, y):
        """Move a leg's observed set when a contact comes within one element of its edge."""
        moved = []
        for k, (lo, hi) in enumerate(self._observed):
            s_lo, s_hi = contact_range(self.model.legs[k], self._pinion_angles(y, k))
            if s_lo < lo or s_hi > hi:
                moved.append(k)
        if moved:
            self._observe(y, moved)

    # ------------------------------------------------------------------ helpers
    def _track(self, t, y, history):
        """The run's extremes and trip checks at a state outside the compiled loop (t = 0,
        the rk45 steps)."""
        track_step(t, y[:self.layout.n_mech], history, self.P, self.monitors, self.extremes)
        protection.trip_at_step(t, y, self.trip_args, self.trip_record)
        if self.controller is not None:
            b, mp = self.layout.blocks, self.P.machines
            i_s = self._stator_currents(y)
            tau = machine.torque(y[b["flux_s_ab"]].reshape(-1, 2), i_s, mp.pole_pairs)
            track_machines(t, i_s, tau, self.extremes)
            protection.trip_at_sample(t, np.ascontiguousarray(i_s), np.ascontiguousarray(tau), self.trip_args,
                                      self.trip_record)

    def _stator_currents(self, y):
        b, mp = self.layout.blocks, self.P.machines
        lam_s = y[b["flux_s_ab"]].reshape(-1, 2)
        lam_r = y[b["flux_r_ab"]].reshape(-1, 2)
        return machine.currents(lam_s, lam_r, mp.L_s, mp.L_r, mp.L_m)[0]

    def _measure(self, y, omega_m=None):
        om = y[self.layout.blocks["rotor_speed"]] if omega_m is None else omega_m
        return control.Measurement(omega_m=np.ascontiguousarray(om),
                                   i_s_ab=np.ascontiguousarray(self._stator_currents(y)), v_dc=float(self.dc[0]),
                                   hull_q=y[self.layout.blocks["hull_q"]].copy())

    #: the likely cause named by `diagnose` for a block
    _CAUSES = {
        "hull_q": "hull motion: check the wave height/period and the BEM coefficients",
        "hull_v": "hull motion: check the wave height/period and the BEM coefficients",
        "hull_radiation": "hull motion: check the wave height/period and the BEM coefficients",
        "leg_x": "leg structure: a contact spring too stiff for the tolerances, or the seabed curves",
        "leg_v": "leg structure: a contact spring too stiff for the tolerances, or the seabed curves",
        "pinion_angle": "rack-pinion mesh or gearbox (meshStiffness, gearboxStiffness, backlash)",
        "pinion_speed": "rack-pinion mesh or gearbox (meshStiffness, gearboxStiffness, backlash)",
        "rotor_angle": "drive: machine torque or control gains (speedKp/Ki, torqueLimitRatio)",
        "rotor_speed": "drive: machine torque or control gains (speedKp/Ki, torqueLimitRatio)",
        "flux_s_ab": "machine electrics: voltage/flux control (law, samplingFrequency, fluxBandRatio)",
        "flux_r_ab": "machine electrics: voltage/flux control (law, samplingFrequency, fluxBandRatio)",
    }

    def state_scales(self, t: float) -> tuple[np.ndarray, np.ndarray, dict]:
        """Physical scale of every state entry at time ``t`` [s], for `diagnose`.

        Returns ``(reference (n,), scale (n,), text)``: the entry's size is
        ``|y - reference| / scale`` (≲ 1 in a sane run), ``text`` says each block's scale.
        Hull: translations by the hull length L, rotations by 1 rad, speeds by √(g L) and
        √(g/L).  Leg coordinates by the largest node translation (over the leg length L_leg)
        or rotation (over 1 rad) that the coordinate alone makes (its basis column), speeds
        by √(g L_leg), √(g/L_leg).  Rotor speeds by the synchronous speed ω_s = 4π f_n/p,
        pinion speeds by ω_s/n_g; angles from their initial value by ω_s t + 1 rad (and /n_g):
        a rotor turns without bound in normal operation, but not faster than that.  Fluxes by
        the rated flux √(2/3) U_n/(2π f_n).  A block without a scale here (scale inf) is
        named only when non-finite.
        """
        lay, cfg = self.layout, self.cfg
        g = float(cfg.sea.gravity)
        ref, scale = np.zeros(lay.n), np.full(lay.n, np.inf)
        text = {}
        b = lay.blocks
        length = float(cfg.hull.length)
        scale[b["hull_q"]] = [length] * 3 + [1.0] * 3
        scale[b["hull_v"]] = [math.sqrt(g * length)] * 3 + [math.sqrt(g / length)] * 3
        text["hull_q"] = f"hull length {length:.4g} m, 1 rad"
        text["hull_v"] = (f"√(g L_hull) = {math.sqrt(g * length):.3g} m/s, "
                          f"√(g/L_hull) = {math.sqrt(g / length):.3g} rad/s")
        mc = cfg.machine
        w_sync = 4.0 * math.pi * mc.rated_frequency / mc.poles
        psi_n = math.sqrt(2.0 / 3.0) * mc.rated_voltage / (2.0 * math.pi * mc.rated_frequency)
        for k, (lm, basis) in enumerate(zip(self.model.legs, self.bases)):
            lb = lay.leg_blocks(k)
            z = lm.geometry.nodes[:, 2]
            l_leg = float(z.max() - z.min())
            T = np.abs(basis.T).reshape(-1, 6, basis.T.shape[1])  # (node, dof, coordinate)
            per_m = T[:, :3].max(axis=(0, 1))  # largest node translation per unit coordinate
            per_rad = T[:, 3:].max(axis=(0, 1))
            with np.errstate(divide="ignore"):
                scale[lb["leg_x"]] = 1.0 / np.maximum(per_m / l_leg, per_rad)
                scale[lb["leg_v"]] = 1.0 / np.maximum(per_m / math.sqrt(g * l_leg), per_rad / math.sqrt(g / l_leg))
            text["leg_x"] = f"its node translation over the leg length {l_leg:.4g} m, rotation over 1 rad"
            text["leg_v"] = (f"its node speed over √(g L_leg) = {math.sqrt(g * l_leg):.3g} m/s, "
                             f"over √(g/L_leg) = {math.sqrt(g / l_leg):.3g} rad/s")
            n_g = float(lm.jacking_params.n_gear)
            for name, w in (("rotor", w_sync), ("pinion", w_sync / n_g)):
                ref[lb[f"{name}_angle"]] = self.y0[lb[f"{name}_angle"]]
                scale[lb[f"{name}_angle"]] = w * max(float(t), 0.0) + 1.0
                scale[lb[f"{name}_speed"]] = w
                text[f"{name}_angle"] = f"its change over {w:.4g} rad/s × t + 1 rad"
                text[f"{name}_speed"] = f"{w:.4g} rad/s" + (" = ω_sync" if name == "rotor" else " = ω_sync/n_g")
        for name in ("flux_s_ab", "flux_r_ab"):
            scale[b[name]] = psi_n
            text[name] = f"rated flux {psi_n:.3g} Wb"
        return ref, scale, text

    def diagnose(self, t: float, y: np.ndarray) -> str:
        """Where the state went non-finite, or the entry furthest beyond its physical scale
        (`state_scales`), and the likely cause."""
        y = np.asarray(y, dtype=float)
        bad = np.flatnonzero(~np.isfinite(y))
        size_text = ""
        if bad.size:
            idx = int(bad[0])
            what = "non-finite"
        else:
            ref, scale, text = self.state_scales(t)
            ratio = np.abs(y - ref) / scale
            idx = int(np.argmax(ratio))
            what = "largest"
            size_text = f"; {ratio[idx]:.3g} × its scale: {text.get(self.layout.locate(idx)[0], '')}"
        name, k = self.layout.locate(idx)
        where = f"{name}[{k}]"
        leg_k = self.layout.leg_of(name, k)
        if self.layout.n_legs > 1 and leg_k is not None:
            where += f" (leg {leg_k})"
        n_levels = self.model.jacking_params.n_levels
        if name in ("pinion_angle", "pinion_speed", "rotor_angle", "rotor_speed"):
            where += f" ({_machine_label(k, n_levels)}{size_text})"
        elif name in ("flux_s_ab", "flux_r_ab"):
            where += f" ({_machine_label(k // 2, n_levels)}{size_text})"
        elif size_text:
            where += f" ({size_text[2:]})"
        cause = self._CAUSES.get(name, "see the model of this block")
        return f"{what} state at t = {t:.6f} s in {where}; likely cause: {cause}"

    # ------------------------------------------------------------------ drivers
    def _sample_command(self, t_k, y, omega_m=None):
        if self.controller is None:
            return None
        return self.controller.sample(t_k, self._measure(y, omega_m))

    def _zero_u(self):
        n_m = self.P.machines.R_s.size
        return np.zeros((n_m, 2)), np.zeros(n_m)

    def step_rk45(self, t_k, y, command, history, h):
        """Reference: SciPy RK45 over one controller sample [t_k, t_k + T_s)."""
        t1 = t_k + self.T_s
        u0, om_u = (np.ascontiguousarray(command.u0_s_ab, dtype=float),
                    np.ascontiguousarray(command.omega_u, dtype=float)) if command is not None else self._zero_u()
        P, n_mech = self.P, self.layout.n_mech
        hist = history

        def fun(t, yy):
            return full_rhs(t, yy, u0, om_u, t_k, hist, P)

        sol = RK45(fun, t_k, y, t1, rtol=self.cfg.simulation.rtol, atol=self.cfg.simulation.atol,
                   first_step=min(h, t1 - t_k) if h > 0 else None)
        n_steps = 0
        h_max = 0.0  # largest step of this sample (the last one is clipped to t1)
        min_step = self.cfg.simulation.min_step
        while sol.status == "running":
            t_before = sol.t
            msg = sol.step()
            if sol.status == "failed":
                raise SimulationError(f"RK45 failed at t = {sol.t:.6f} s: {msg}; {self.diagnose(sol.t, sol.y)}")
            if not np.all(np.isfinite(sol.y)):
                raise SimulationError(self.diagnose(sol.t, sol.y))
            step = sol.t - t_before
            if step < min_step and t1 - sol.t > min_step:
                raise SimulationError(f"step size collapsed to {step:.3e} s "
                                      f"(minStep {min_step:g} s); {self.diagnose(sol.t, sol.y)}")
            h_max = max(h_max, step)
            hist[:] = updated_histories(sol.y[:n_mech], hist.copy(), P)
            self._track(sol.t, sol.y, hist)
            n_steps += 1
        return sol.y.copy(), hist, (h_max or h), n_steps

    def _book_rk45(self, books, y0, y1, command, t1):
        """The energy books and the bus over one rk45 sample from ``y0`` to ``y1``
        (`book_electrics`, with the rotor speeds at both ends)."""
        b = self.layout.blocks
        f64 = lambda a: np.ascontiguousarray(a, dtype=float)  # noqa: E731
        book_electrics(books, self.dc, self.bus, f64(y0[b["flux_s_ab"]].reshape(-1, 2)),
                       f64(y0[b["flux_r_ab"]].reshape(-1, 2)), f64(y1[b["flux_s_ab"]].reshape(-1, 2)),
                       f64(y1[b["flux_r_ab"]].reshape(-1, 2)), f64(command.u0_s_ab), f64(command.omega_u),
                       f64(y0[b["rotor_speed"]]), f64(y1[b["rotor_speed"]]), self.T_s, self.P, self.extremes, t1)

    def run(self, t_end: float, on_output, should_stop=lambda: None, progress=None,
            interruptible=contextlib.nullcontext):
        """Integrate from 0 to ``t_end`` [s]; ``on_output(t, outputs)`` at the output rate.

        ``should_stop()`` is polled before every driver call, at most `STOP_POLL_SPAN` of
        simulated time apart: a true value (the reason) raises `StopRequested`, after one
        last ``on_output`` at the stop instant if that falls between output samples (so
        that the outputs end where the run did).  ``progress(t)`` after every call.
        ``interruptible()``: a context in which a signal raises `Interrupted` at once
        (`salacia.io.interrupts.SignalGuard.raising_now`); the t = 0 sample and the first
        driver call run in it, since on a cold numba cache they compile the kernels for
        minutes without a poll (a signal then: `StopRequested` at t = 0).
        """
        cfg = self.cfg
        self.reset()
        n_out = max(1, int(round(self.f_s / cfg.output.rate)))
        n_win = max(1, int(round(FAST_WINDOW * self.f_s)))
        # samples of one driver call at most: whole windows, at least one
        n_poll = max(n_win, int(round(STOP_POLL_SPAN * self.f_s)) // n_win * n_win)
        windows = cfg.output.full_rate_windows
        n_samples = int(round(t_end * self.f_s))
        y = self.y0.copy()
        history = initial_history(self.layout.n_legs)
        command = self.command0
        n_m = self.P.machines.R_s.size
        switch_count = np.zeros(n_m)
        energy = drive_energy.new_books()  # [J], `salacia.drives.energy`
        h = self.T_s
        k = 0
        last_out = -1

        def in_window(t):
            return any(a <= t <= b_ for a, b_ in windows)

        # drive protection and the jack-house check at every controller sample and accepted step
        # (`protection.trip_at_sample`, `trip_at_step`, into `trip_record`) and at every
        # output sample (`protection.check_output`); the run stops after emitting the sample
        limits = protection.limits_from_config(cfg, self.model, self.layout)
        o = self.P.offset
        self.trip_args = protection.trip_args(limits, o.rotor_speed, o.pinion_angle, n_m)
        self.trip_record = protection.new_trip_record()

        def sample(kk, yy, cmd):
            t = kk * self.T_s
            interval = (kk - last_out) * self.T_s if last_out >= 0 else n_out * self.T_s
            out = derived_outputs(self.ctx, self.P, t, yy, history, cmd, switch_count, interval)
            out["_energy"] = energy.copy()
            out["dc_link_voltage"] = float(self.dc[0])
            out["_state"] = yy.copy()
            out["_history"] = history.copy()
            return t, out

        def emit(kk, yy, cmd, sampled=None):
            nonlocal switch_count, last_out
            t, out = sampled or sample(kk, yy, cmd)
            on_output(t, out)
            switch_count = np.zeros(n_m)
            last_out = kk
            trip = (protection.trip_from_record(self.trip_record, limits, self.layout.n_p)
                    or protection.check_output(t, out, limits))
            if trip is not None:
                raise DriveTrip(trip)

        try:
            with interruptible():  # the first calls compile their kernels on a cold numba cache
                if command is None and self.controller is not None:
                    command = self._sample_command(0.0, y)
                self.extremes = new_extremes(self.layout.n_legs, max(self.layout.n_p))
                self._track(0.0, y, history)
                first = sample(0, y, command)
        except Interrupted:  # before the first output sample
            raise StopRequested(should_stop() or "interrupted") from None
        emit(0, y, command, first)
        while k < n_samples:
            reason = should_stop()
            if reason:
                if k > last_out:  # between output samples: the state the run stopped at
                    emit(k, y, command)
                raise StopRequested(reason)
            t_k = k * self.T_s
            full_rate = bool(windows) and in_window(t_k)
            # samples until the next output instant, of which this call does n_call
            n_next = (n_out - k % n_out) if not full_rate else 1
            n_next = min(n_next, n_samples - k)
            n_call = min(n_next, n_poll)
            try:
                with interruptible() if k == 0 else contextlib.nullcontext():
                    y, history, h, command, done = self._drive(k, n_call, y, history, h, command, switch_count,
                                                               energy)
            except Interrupted:  # a signal during the first call (its compile)
                raise StopRequested(should_stop() or "interrupted") from None
            k += done
            if not np.all(np.isfinite(y)):
                raise SimulationError(self.diagnose(k * self.T_s, y))
            if done == n_next or self.trip_record[protection.REC_KIND] >= 0:  # an output instant, or a trip
                emit(k, y, command)
            self._maybe_observe(y)
            if progress is not None:
                progress(k * self.T_s)
        return y

    def _drive(self, k0, n, y, history, h, command, switch_count, energy):
        """One driver call of `run`: n samples from sample k0 (fewer at a trip), by the RK45
        reference or the fast path (`_fast_windows`); returns as `_fast_windows`."""
        if self.integrator != "rk45":
            return self._fast_windows(k0, n, y, history, h, command, switch_count, energy)
        for j in range(n):
            tj = (k0 + j) * self.T_s
            if j > 0 or k0 > 0:
                command = self._sample_command(tj, y)
            y_before = y
            if command is not None:
                switch_count += np.asarray(command.n_switched, dtype=float)
            y, history, h, _ = self.step_rk45(tj, y, command, history, h)
            if command is not None:
                self._book_rk45(energy, y_before, y, command, tj + self.T_s)
                protection.trip_at_bus(tj + self.T_s, self.dc[0], self.trip_args, self.trip_record)
            if self.trip_record[protection.REC_KIND] >= 0:
                return y, history, h, command, j + 1  # stop at the end of the tripping sample
        return y, history, h, command, n

    def _fast_windows(self, k0, n, y, history, h, command, switch_count, energy):
        """Fast path over n samples from sample k0 in windows of ``FAST_WINDOW`` (module
        docstring; compiled `_run_windows`); fewer when a machine trips (at its sample) or a
        step trips (at its window's end).  Returns the state, history, step, last command
        and the samples done."""
        P, T_s = self.P, self.T_s
        n_win = max(1, min(n, int(round(FAST_WINDOW * self.f_s))))
        sim = self.cfg.simulation
        if self.controller is None:
            y, history, h, status, done, t_w, m = self._braked_windows(k0, n, n_win, y, history, h)
        else:
            # the first window at t = 0 holds the command of `initial_command`
            held = k0 == 0
            n_p = P.machines.R_s.size
            f64 = lambda a: np.ascontiguousarray(a, dtype=float)  # noqa: E731
            y, history, h, status, done, t_w, m, omega_e, v_leg = _run_windows(
                y, k0, n, n_win, T_s, history, h, sim.rtol, sim.atol, sim.min_step, P, self._loop_args, self.dc,
                self.bus, switch_count, energy, held,
                f64(command.u0_s_ab) if held else np.zeros((n_p, 2)), f64(command.omega_u) if held else np.zeros(n_p),
                f64(command.omega_e) if held else np.zeros(n_p), f64(command.n_switched) if held else np.zeros(n_p),
                self.monitors, self.extremes, self.trip_args, self.trip_record, self.profile)
            self.controller.advance_clock(t_w + (m - 1) * T_s)
            command = _LastCommand(omega_e=omega_e, leg_speed_setpoint=v_leg)
        if status == 1:
            raise SimulationError(f"step size collapsed below minStep {sim.min_step:g} s "
                                  f"in [{t_w:.6f}, {t_w + m * T_s:.6f}] s; {self.diagnose(t_w, y)}")
        if status == 2 or not np.all(np.isfinite(y)):
            raise SimulationError(self.diagnose(t_w, y))
        return y, history, h, command, done

    def _braked_windows(self, k0, n, n_win, y, history, h):
        """The rotors braked, no drives (`RunOptions.brake`): the mechanics alone over the same
        windows with zero machine torque."""
        P, T_s, n_mech, sim = self.P, self.T_s, self.layout.n_mech, self.cfg.simulation
        y_m, rest = y[:n_mech].copy(), y[n_mech:]
        tau = np.zeros((2, P.machines.R_s.size))
        done, status, t_w, m = 0, 0, k0 * T_s, 0
        while done < n and status == 0:
            m = min(n_win, n - done)
            t_w = (k0 + done) * T_s
            f0 = mechanics_rhs(t_w, y_m, tau[0], history, P)
            y_m, history, h, status, _, _, _ = advance_mechanics(y_m, t_w, t_w + m * T_s, tau, m * T_s, history,
                                                              min(h, m * T_s) if h > 0 else m * T_s, sim.rtol,
                                                              sim.atol, sim.min_step, P, self.monitors,
                                                              self.extremes, self.trip_args, self.trip_record, f0)
            done += m
            if self.trip_record[protection.REC_KIND] >= 0:
                break
        return np.concatenate((y_m, rest)), history, h, status, done, t_w, m


_LastCommand = namedtuple("_LastCommand", ["omega_e", "leg_speed_setpoint"])
_LastCommand.__doc__ = "What the outputs need of the last command of a compiled window."


def _machine_label(m: int, n_levels: int) -> str:
    chord, rest = divmod(m, 2 * n_levels)
    level, side = divmod(rest, 2)
    return f"machine {m}: chord {'ABC'[chord % 3]}, level {level}, side {side}"
