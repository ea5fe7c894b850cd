"""Static equilibrium of the coupled vessel under an external hull load.

The same equations as the time integration (`salacia.plant.mechanics_rhs`), solved for
rest: every velocity zero, rotors held by their brakes, and the accelerations of the
hull, the legs' coordinates and the pinions zero.  Unknowns are the positions
``hull_q``, ``leg_x`` and ``pinion_angle`` of every leg; Newton's method on the
right-hand side with a central-difference Jacobian (the contact laws are piecewise
smooth, so no analytic tangent is kept next to them), full steps.

What an engineer asks of it: the leg loads of a preloaded vessel standing on the
seabed, and how an environmental moment on the hull redistributes them (the thesis'
Figure 7.1: opposing chord loads on one leg, non-opposing leg loads on several).
The seabed's history is held as given (``memory`` law: the virgin curve beyond the
largest penetration so far, so a first static solve follows the penetration curves).
SI units throughout.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from salacia.plant import (initial_history, leg_interface_at, mechanics_rhs, observed_leg_state, spudcan_reaction,
                           updated_histories)

__all__ = ["StaticSolution", "static_equilibrium"]


@dataclass(frozen=True)
class StaticSolution:
    """A static equilibrium (`static_equilibrium`).

    y : full state at rest [SI]; hull_load : (6,) the external hull load it carries
    [N, N m]; leg_load : (n_legs,) each leg's sum of pinion forces on its racks, +z up
    [N]; seabed_force : (n_legs, 3) each spudcan's seabed reaction [N]; penetration :
    (n_legs,) [m]; residual : largest |acceleration| left, relative to gravity [-];
    iterations : Newton iterations; history : (n_legs, 6) the seabed histories with
    this state accepted (`plant.updated_histories`: the penetration it reached is
    remembered), for a following load step.
    """

    y: np.ndarray
    hull_load: np.ndarray
    leg_load: np.ndarray
    seabed_force: np.ndarray
    penetration: np.ndarray
    residual: float
    iterations: int
    history: np.ndarray


def _unknowns(layout) -> np.ndarray:
    b = layout.blocks
    return np.concatenate([np.arange(b[n].start, b[n].stop) for n in ("hull_q", "leg_x", "pinion_angle")])


def _equations(layout) -> np.ndarray:
    b = layout.blocks
    return np.concatenate([np.arange(b[n].start, b[n].stop) for n in ("hull_v", "leg_v", "pinion_speed")])


def _newton(residual, u, scale, tol_acc, max_iter):
    """Newton on ``residual(u) = 0`` with a central-difference Jacobian (steps 1e-7 ×
    ``scale``) and full steps (the contact laws are piecewise smooth: a kink where a
    spudcan touches or a pinion enters its backlash, where a norm-decreasing line search
    stalls).  Returns ``(u, max |r|, iterations, converged)``."""
    r = residual(u)
    it = 0
    while np.max(np.abs(r)) > tol_acc and it < max_iter:
        it += 1
        J = np.empty((r.size, u.size))
        for j in range(u.size):
            h = 1e-7 * scale[j]
            up, um = u.copy(), u.copy()
            up[j] += h
            um[j] -= h
            J[:, j] = (residual(up) - residual(um)) / (2.0 * h)
        try:
            du = np.linalg.solve(J, -r)
        except np.linalg.LinAlgError:
            du = np.linalg.lstsq(J, -r, rcond=None)[0]
        r_new = residual(u + du)
        if not np.all(np.isfinite(r_new)) or np.max(np.abs(r_new)) > 1e6 * max(np.max(np.abs(r)), tol_acc):
            return u, float(np.max(np.abs(r))), it, False  # diverging: a smaller load step
        u, r = u + du, r_new
    return u, float(np.max(np.abs(r))), it, bool(np.max(np.abs(r)) <= tol_acc)


def static_equilibrium(sim, hull_load=None, y_start=None, history=None, start_load=None, tol: float = 1e-8,
                       max_iter: int = 25, min_increment: float = 1e-3) -> StaticSolution:
    """The vessel of ``sim`` (a `salacia.triton.Simulation`, built with ``RunOptions(brake=True)``)
    at rest under the extra hull load ``hull_load`` (6,) [N, N m] about the hull's node.

    ``y_start``: the state to start from (default the simulation's initial state, the
    legs hanging), which carries ``start_load`` (default 0); ``history`` (n_legs, 6) the
    seabed histories (default: before any contact; held during the solve).  The load
    goes from ``start_load`` to ``hull_load`` in increments that halve when Newton does
    not converge (down to ``min_increment`` of the whole).  Converged when the largest
    acceleration is below ``tol`` × g; raises RuntimeError with the residual otherwise.
    """
    if not sim.brake:
        raise ValueError("static_equilibrium needs a braked simulation (RunOptions(brake=True)): "
                         "the rotors are held, there is no controller at rest")
    lay, P0 = sim.layout, sim.P
    g = sim.cfg.sea.gravity
    load = np.zeros(6) if hull_load is None else np.asarray(hull_load, dtype=float).reshape(6)
    load0 = np.zeros(6) if start_load is None else np.asarray(start_load, dtype=float).reshape(6)
    hist = np.ascontiguousarray(initial_history(lay.n_legs) if history is None else history, dtype=float)
    y = (sim.y0 if y_start is None else np.asarray(y_start, dtype=float)).copy()
    n_mech = lay.n_mech
    for name in ("hull_v", "leg_v", "pinion_speed", "rotor_speed"):
        y[lay.blocks[name]] = 0.0
    unk, eqs = _unknowns(lay), _equations(lay)
    tau0 = np.zeros(P0.machines.R_s.size)

    def plant_at(lam):
        f = P0.hull.f_static + load0 + lam * (load - load0)
        return P0._replace(hull=P0.hull._replace(f_static=np.ascontiguousarray(f)))

    # Newton's unknowns in their own scales: metres/radians for the hull and pinions, the
    # leg coordinates (mass-normalised, √kg m) by their rigid heave's scale
    u = y[unk].copy()
    scale = np.ones(u.size)
    b = lay.blocks
    n_legx = b["leg_x"].stop - b["leg_x"].start
    scale[6:6 + n_legx] = np.sqrt(sum(lm.m_leg for lm in sim.model.legs) / lay.n_legs)
    lam, d_lam, it_total, res = 0.0, 1.0, 0, math.inf
    P = plant_at(0.0)
    while lam < 1.0:
        lam_try = min(1.0, lam + d_lam)
        P_try = plant_at(lam_try)

        def residual(uu, P_try=P_try):
            yy = y[:n_mech].copy()
            yy[unk] = uu
            return mechanics_rhs(0.0, yy, tau0, hist, P_try)[eqs]

        u_try, r_max, it, ok = _newton(residual, u.copy(), scale, tol * g, max_iter)
        it_total += it
        if ok:
            u, lam, P, res = u_try, lam_try, P_try, r_max / g
            d_lam = min(2.0 * d_lam, 1.0 - lam) if lam < 1.0 else d_lam
        else:
            d_lam *= 0.5
            if d_lam < min_increment:
                raise RuntimeError(f"static equilibrium not reached: Newton fails at {100 * lam_try:.3g} % of the "
                                   f"load (largest acceleration {r_max / g:.3g} g, tolerance {tol:g} g) even "
                                   f"with increments of {100 * min_increment:g} %")
    it = it_total
    y[unk] = u
    n_legs = lay.n_legs
    leg_load = np.zeros(n_legs)
    seabed_force = np.zeros((n_legs, 3))
    penetration = np.zeros(n_legs)
    for k in range(n_legs):
        lb, la = lay.leg_blocks(k), P.legs[k]
        leg_load[k] = float(np.sum(leg_interface_at(y, lay, P, k)[2]))
        q, v = observed_leg_state(y[lb["leg_x"]], y[lb["leg_v"]], la)
        F, _, pen = spudcan_reaction(q, v, hist[k], la)
        seabed_force[k] = F
        penetration[k] = pen
    return StaticSolution(y=y, hull_load=load, leg_load=leg_load, seabed_force=seabed_force,
                          penetration=penetration, residual=res, iterations=it,
                          history=updated_histories(y[:n_mech], hist, P))
