"""Combined V–H–M strain-hardening plasticity model of a spudcan.

One job: the reaction of the seabed on a spudcan under general loading (vertical V,
horizontal H = (Hx, Hy), moment M = (Mx, My)) from a yield surface in load space that
grows with the plastic penetration — the force-resultant ("macro-element") models of
ISO 19905-1 A.9.3 (combined foundation capacity), Martin & Houlsby (2001) "Model B" for
clay and Houlsby & Cassidy (2002) / Cassidy, Byrne & Houlsby (2002) "Model C" for sand.
docs/seabed-yield-surface.md has the equations, parameters and sources, and the
probing results of tests/test_seabed_yield.py.

Yield surface (Martin & Houlsby 2001; Houlsby & Cassidy 2002, their eq. for f), with
v = V/V0, h = |H|/(h0 V0), m = |M|/(D m0 V0), D = 2R the contact diameter:

    f = h² + m² + 2e (h_x m_y − h_y m_x) − β12² v^(2β1) (1 − v)^(2β2),
    β12 = (β1 + β2)^(β1+β2) / (β1^β1 β2^β2)

so that the section is widest at v* = β1/(β1 + β2) with |H|/V0 = h0 there when M = 0
(h0/√(1 − e²) at its widest, where m = −e h).  The coupling term
h_x m_y − h_y m_x = (h × m)·e_z is the vector form: it is invariant under a rotation
about the vertical, so the capacity is isotropic in plan.  For collinear loading (Hx
with My) it is Martin & Houlsby's −2e h m with their moment m = −M_y/(D m0 V0): their
axes (Butterfield, Houlsby & Gottardi 1997) have z down, ours z up.  With e < 0 the
surface is elongated where H and M act in the sense of a horizontal load applied above
the load reference point (H_x M_y > 0, a leg pushed over).

* Hardening: V0 = V_c(w_p), the vertical bearing capacity curve (``SeabedCurves``
  ``p_vertical``, ``v_vertical``, penetration [m], force [N]) at the plastic penetration
  w_p; linear interpolation, flat beyond both ends (`seabed.seabed_reaction` extrapolates
  linearly above the last point).
* Elasticity: K = diag(K_V, K_H, K_H, K_M, K_M) of a rigid circular footing on an
  elastic half-space with the equivalent diameter of the contact area D(w_p):
  K_V = 2G D(w_p)/(1−ν), K_H = 16G D(w_p)(1−ν)/(7−8ν), K_M = G D(w_p)³/(3(1−ν))
  (ISO 19905-1 A.9.3 foundation stiffness = SNAME T&R 5-5A §5.5 eq. 5.5–5.7,
  `salacia.seabed.curves.elastic_stiffness`).  D(w_p) = D min(max(w_p, p_floor), h_cone)
  /h_cone: the conical underside (height h_cone = R tanα) enters with the contact
  diameter 2 w_p/tanα (`seabed_curves.bearing_geometry`'s B), full D beyond; the floor
  p_floor (default: the curve's first step) keeps K > 0 at first touch.  V = K_V(w_p)
  (w − w_p) holds at the returned w_p (exact vertical return); K_H, K_M are those of the
  committed w_p inside a step and u_p, θ_p are re-expressed with the new ones on commit,
  so the reaction is unchanged by a commit.
* Flow: associated (Model B) with its vertical component truncated at zero:
  Δu_p = Δλ (max(∂f/∂V, 0), ∂f/∂H, ∂f/∂M).  On the dense side of the surface
  (v > v*) this is Model B's flow (penetration with sliding); on the loose side
  (v <= v*) the plastic flow is sliding/rotation only, where Models B and C would lift
  the spudcan (w_p decreasing, the surface shrinking).  So w_p never decreases and the
  plastic work V Δw_p + H·Δu_p + M·Δθ_p is >= 0 at every step.  Model C's
  non-associated potential (association factors) is not implemented.
* No tension: V_trial = K_V (w − w_p) <= 0 gives no reaction; the surface closes at
  V = 0 and V = V0, so H and M vanish with V.

Kernels (arrays, floats and a `YieldSurfaceArrays`; ``numba.njit(cache=True)`` compiles them
unchanged):
`yield_surface_reaction` is a pure function of the total displacements and the
history (call it inside the right-hand side); `update_yield_history` runs the same
return map and commits it (call it after each accepted step); `initial_yield_history`
is the untouched seabed.  Return map: elastic trial K (u − u_p); outside the surface,
backward-Euler closest-point projection in the elastic-compliance metric with the
hardening V0(w_p) — a one-dimensional bracketed root (Brent's method, <= 100
iterations, no derivatives) in the returned V (dense side) or in the plastic
multiplier (loose side), and an exact return to the tip of the surface for a trial in
the tip's normal cone.  The reaction is continuous in the displacements (and
non-expansive in the energy norm on the dense side, tests/test_seabed_yield.py).

Units SI.  w is the penetration of the load reference point (positive down, w < 0 above
the seabed), (u_x, u_y) its horizontal displacement, (θx, θy) the rotations about the
global x, y axes (right-handed, z up); moments about the load reference point.
"""

from __future__ import annotations

import logging
import math
from collections import namedtuple
from dataclasses import dataclass

import numpy as np

from salacia.checks import check_range as _check
from salacia.jit import jitable as _jitable
from salacia.seabed.curves import SeabedCurves, elastic_stiffness

logger = logging.getLogger(__name__)

__all__ = [
    "interp_clamped",
    "YieldSurfaceParams",
    "YieldSurfaceArrays",
    "SURFACES",
    "YIELD_HISTORY_SIZE",
    "YH_WP",
    "YH_UPX",
    "YH_UPY",
    "YH_THPX",
    "YH_THPY",
    "YH_WORK",
    "STATE_FREE",
    "STATE_ELASTIC",
    "STATE_SLIDE",
    "STATE_PLASTIC",
    "STATE_TIP",
    "yield_function",
    "return_map",
    "yield_surface_reaction",
    "update_yield_history",
    "initial_yield_history",
    "yield_surface_reaction_damped",
    "radiation_dashpot",
    "soil_density_from_curves",
]

# history array layout (float64, length YIELD_HISTORY_SIZE): plastic penetration w_p [m],
# plastic displacements u_px, u_py [m] and rotations θ_px, θ_py [rad], plastic work W_p [J]
YH_WP, YH_UPX, YH_UPY, YH_THPX, YH_THPY, YH_WORK = range(6)
YIELD_HISTORY_SIZE = 6

YieldSurfaceArrays = namedtuple("YieldSurfaceArrays", [
    "p_v", "v_v", "k_v", "k_h", "k_m", "diameter", "h0", "m0", "ecc", "beta1", "beta2",
    "h_cone", "p_floor", "c_v"])
YieldSurfaceArrays.__doc__ = """The compiled arguments of the yield-surface kernels (SI units; a numba
namedtuple, read by name), built by `YieldSurfaceParams.arrays`.

- ``p_v``, ``v_v``: (n,) penetration axis [m] and vertical capacity V_c [N] (hardening law)
- ``k_v``, ``k_h``, ``k_m``: elastic stiffnesses of the full diameter D [N/m, N/m, N m/rad]; the
  kernels scale them to the contact diameter D(w_p) (× D(w_p)/D, × D(w_p)/D, × (D(w_p)/D)³)
- ``diameter``: spudcan diameter D = 2R [m] (the surface's moment scale)
- ``h0``, ``m0``, ``ecc``, ``beta1``, ``beta2``: surface shape (`SURFACES`)
- ``h_cone``: height of the conical underside R tanα [m]; 0: flat, D(w_p) = D throughout
- ``p_floor``: penetration [m] of the floor diameter, D(w_p) = D max(w_p, p_floor)/h_cone
- ``c_v``: vertical radiation dashpot of the full diameter [N s/m] (`radiation_dashpot`;
  0: none), used by `yield_surface_reaction_damped` only
"""

# states of the return map (last item of `return_map`)
STATE_FREE = 0      # V_trial <= 0: out of contact, no reaction
STATE_ELASTIC = 1   # inside the surface
STATE_SLIDE = 2     # on the surface at v <= v*: sliding/rotation, w_p unchanged
STATE_PLASTIC = 3   # on the surface at v > v*: penetration with sliding
STATE_TIP = 4       # at the tip V = V0(w_p): vertical bearing, H = M = 0

# (h0, m0, e, β1, β2).  Clay: Martin & Houlsby (2001) Model B h0, m0, e; β1 = β2 = 1
# (the parabola of Martin 1994 / Houlsby & Martin 1992).  Sand: Houlsby & Cassidy (2002),
# Cassidy, Byrne & Houlsby (2002) Model C.  The equations are checked against Houlsby's
# lecture notebook, the values not against the papers' tables — see
# docs/seabed-yield-surface.md.
SURFACES = {
    "clay": (0.127, 0.083, -0.518, 1.0, 1.0),
    "sand": (0.116, 0.086, -0.2, 0.9, 0.99),
}

_MODE_SLIDE = 0   # root in the plastic multiplier μ, V fixed
_MODE_DENSE = 1   # root in δ = V − V_lo, μ from the vertical flow
_BRENT_MAXITER = 100
_BRENT_RTOL = 1.0e-14


# --------------------------------------------------------------------------- kernels
# Kernels: numpy arrays, floats and a `YieldSurfaceArrays` namedtuple in, no exceptions,
# so that numba.njit compiles them unchanged (the helpers are register_jitable).


@_jitable
def interp_clamped(p_axis, v_axis, p):
    """Linear interpolation of ``v_axis`` on ``p_axis`` at ``p``, constant beyond both ends
    of the axis (V_c(p) here; the memory law's yield rows in `salacia.seabed.laws`)."""
    n = p_axis.shape[0]
    if p <= p_axis[0]:
        return v_axis[0]
    if p >= p_axis[n - 1]:
        return v_axis[n - 1]
    k = np.searchsorted(p_axis, p) - 1
    t = (p - p_axis[k]) / (p_axis[k + 1] - p_axis[k])
    return v_axis[k] + t * (v_axis[k + 1] - v_axis[k])


@_jitable
def _d_ratio(w_p, h_cone, p_floor):
    """D(w_p)/D of the contact: min(max(w_p, p_floor), h_cone)/h_cone; 1 if h_cone <= 0.

    The conical underside (tip on the axis, height h_cone = R tanα) has the contact
    diameter D(w_p) = D w_p/h_cone while the cone enters, D beyond (`seabed_curves.
    bearing_geometry`'s B); ``p_floor`` is the penetration of the floor diameter.
    """
    if h_cone <= 0.0:
        return 1.0
    return min(max(w_p, p_floor), h_cone) / h_cone


@_jitable
def _kv_piece(p, k_v, h_cone, p_floor, right=False):
    """(a, b, start, end) of K_V(p) = a + b p on the piece holding p from the left
    (start < p <= end; ``right``: start <= p < end): the floor, the cone (K_V ∝ p) or
    the full diameter."""
    if h_cone <= 0.0:
        return k_v, 0.0, -math.inf, math.inf
    if p < p_floor or (p == p_floor and not right):
        return k_v * p_floor / h_cone, 0.0, -math.inf, p_floor
    if p < h_cone or (p == h_cone and not right):
        return 0.0, k_v / h_cone, p_floor, h_cone
    return k_v, 0.0, h_cone, math.inf


@_jitable
def _capacity_root(w, w_p, k_v, h_cone, p_floor, p_axis, v_axis, factor):
    """(V, p): the first p >= w_p with K_V(p) (w − p) = factor · V_c(p), V = K_V(p)(w − p).

    The vertical return: the elastic relation V = K_V(w_p') (w − w_p') at the returned
    plastic penetration w_p' (K_V of the contact diameter D(w_p'), `_d_ratio`) meets the
    hardening curve (factor 1: the tip V = V0) or the widest section (factor v*).
    φ(p) = K_V(p) (w − p) − factor V_c(p) is piecewise quadratic (linear where K_V is
    constant), exact on the curve; the root is its first zero beyond w_p (the spudcan
    follows the curve; where the curve softens faster than K_V, φ has several zeros and
    the first one disappears with a jump: a snap-through).  If φ(w_p) <= 0 (trial below
    factor V0) returns (factor V0(w_p), w_p).
    """
    n = p_axis.shape[0]
    v_w = factor * interp_clamped(p_axis, v_axis, w_p)
    a, b, _, k_end = _kv_piece(w_p, k_v, h_cone, p_floor)
    if (a + b * w_p) * (w - w_p) - v_w <= 0.0:
        return v_w, w_p
    p0 = w_p
    while True:
        # the piece (p0, p1] where K_V and V_c are both linear
        a, b, _, k_end = _kv_piece(p0, k_v, h_cone, p_floor, True)
        k = np.searchsorted(p_axis, p0, side="right") - 1   # p_axis[k] <= p0 < p_axis[k + 1]
        if k < 0:
            c_end, v_k, s, p_k = p_axis[0], factor * v_axis[0], 0.0, 0.0
        elif k >= n - 1:
            c_end, v_k, s, p_k = math.inf, factor * v_axis[n - 1], 0.0, 0.0
        else:
            c_end = p_axis[k + 1]
            s = factor * (v_axis[k + 1] - v_axis[k]) / (c_end - p_axis[k])
            v_k, p_k = factor * v_axis[k], p_axis[k]
        p1 = min(k_end, c_end)
        if p1 == math.inf or (a + b * p1) * (w - p1) - (v_k + s * (p1 - p_k)) <= 0.0:
            # first sign change in (p0, p1]: φ = −b p² + (b w − a − s) p + a w − v_k + s p_k,
            # concave, so the larger root (b = 0: the linear one)
            qa = -b
            qb = b * w - a - s
            qc = a * w - v_k + s * p_k
            if qa == 0.0:
                p = -qc / qb
            else:
                disc = math.sqrt(max(qb * qb - 4.0 * qa * qc, 0.0))
                qq = -0.5 * (qb + math.copysign(disc, qb))
                r1 = qq / qa
                r2 = qc / qq if qq != 0.0 else r1
                p = max(r1, r2)
            if p1 < math.inf:
                p = min(max(p, p0), p1)
            else:
                p = max(p, p0)
            return max((a + b * p) * (w - p), 0.0), p
        p0 = p1


@_jitable
def _block_solve(alpha, beta, c_h, c_m, a, s_h, s_m):
    """(αI + β C A)⁻¹ α s of one (H, M) pair, A = [[1, a], [a, 1]], C = diag(c_h, c_m)."""
    d_h = alpha + beta * c_h
    d_m = alpha + beta * c_m
    det = d_h * d_m - beta * beta * c_h * c_m * a * a
    return (alpha * (d_m * s_h - beta * c_h * a * s_m) / det,
            alpha * (d_h * s_m - beta * c_m * a * s_h) / det)


@_jitable
def _relax(mu, c_h, c_m, ecc, s1, s2, s3, s4):
    """Returned scaled loads s = (I + μ C A)⁻¹ s_trial (backward-Euler flow, μ = 2Δλ).

    Pairs (Hx, My) with coupling +e and (Hy, Mx) with −e (Q = sᵀ A s = `_q`).  Written as
    (I/μ + C A)⁻¹ s/μ for large μ: no overflow, μ = inf gives s = 0.
    """
    if mu * max(c_h, c_m) <= 1.0:
        alpha, beta = 1.0, mu
    else:
        alpha, beta = 1.0 / mu, 1.0
    x1, x4 = _block_solve(alpha, beta, c_h, c_m, ecc, s1, s4)
    x2, x3 = _block_solve(alpha, beta, c_h, c_m, -ecc, s2, s3)
    return x1, x2, x3, x4


@_jitable
def _q(s1, s2, s3, s4, ecc):
    """√Q, Q = s1² + s2² + s3² + s4² + 2e (s1 s4 − s2 s3), s = (Hx/h0, Hy/h0, Mx/(D m0), My/(D m0))."""
    val = s1 * s1 + s2 * s2 + s3 * s3 + s4 * s4 + 2.0 * ecc * (s1 * s4 - s2 * s3)
    return math.sqrt(max(val, 0.0))


@_jitable
def _rho(v_load, v0, beta1, beta2, b12):
    """Radius of the section at V [N]: ρ = β12 V0 v^β1 (1 − v)^β2 (0 outside 0 < V < V0)."""
    if v_load <= 0.0 or v_load >= v0:
        return 0.0
    v = v_load / v0
    return b12 * v0 * v ** beta1 * (1.0 - v) ** beta2


@_jitable
def _tip_norm(c_h, c_m, ecc, s1, s2, s3, s4):
    """‖s_trial‖* = √((C⁻¹s)ᵀ A⁻¹ (C⁻¹s)) [m]: the trial's lateral size in the tip's normal cone."""
    p = s1 / c_h
    r = s4 / c_m
    n1 = p * p + r * r - 2.0 * ecc * p * r
    p = s2 / c_h
    r = s3 / c_m
    n2 = p * p + r * r + 2.0 * ecc * p * r
    return math.sqrt(max(n1 + n2, 0.0) / (1.0 - ecc * ecc))


@_jitable
def _segment_left(p_axis, v_axis, p):
    """(start, slope) of the curve's linear piece just below p (flat pieces: slope 0)."""
    n = p_axis.shape[0]
    k = np.searchsorted(p_axis, p) - 1   # p_axis[k] < p <= p_axis[k + 1]
    if k < 0:
        return -math.inf, 0.0
    if k >= n - 1:
        return p_axis[n - 1], 0.0
    return p_axis[k], (v_axis[k + 1] - v_axis[k]) / (p_axis[k + 1] - p_axis[k])


@_jitable
def _dense_mu(x, e_lo, x_tr, p_lo, seg_p, num_a, num_b, p_v, v_v, k_v, h_cone, p_floor, beta1,
              beta2, b12):
    """Dense side at w_p = p_lo − x: (status, ρ, μ, V); status 0 inside (V_lo, V0), 1 at
    or above the tip, 2 at or below the widest section.

    V = K_V(w_p) (w − w_p) = K_V(w_p) (e_lo + x), e_lo = w − p_lo, V0 = V_c(w_p); vertical
    flow Δw_p = x_tr − x = μ ρ² κ (x_tr = p_lo − w_p of the committed history; x and the
    differences kept apart from p_lo, which would absorb a tiny x) with
    κ = β2/(V0 − V) − β1/V = (β1 + β2)(V − v* V0)/(V (V0 − V)) > 0.  On the piece of p_lo
    (from ``seg_p`` up) V − v* V0 = φ(p_lo − x) = x (num_a − num_b x) exactly (φ is
    quadratic there, φ(p_lo) = 0): no cancellation near the widest section, where x is tiny.
    """
    p = p_lo - x
    a, b, _, _ = _kv_piece(p, k_v, h_cone, p_floor)
    v_load = (a + b * p) * (e_lo + x)
    v0 = interp_clamped(p_v, v_v, p)
    if v_load >= v0:
        return 1, 0.0, 0.0, v_load
    v_star = beta1 / (beta1 + beta2)
    if p >= seg_p:
        num = x * (num_a - num_b * x)
    else:
        num = v_load - v_star * v0
    rho = _rho(v_load, v0, beta1, beta2, b12)
    if num <= 0.0 or rho <= 0.0:
        return 2, rho, math.inf, v_load
    kappa = (beta1 + beta2) * num / (v_load * (v0 - v_load))
    dw = x_tr - x
    mu = dw / (rho * rho * kappa) if dw > 0.0 else 0.0
    return 0, rho, mu, v_load


@_jitable
def _residual(mode, x, aux, e_lo, x_tr, p_lo, seg_p, num_a, num_b, s1, s2, s3, s4, p_v, v_v, k_v,
              h_cone, p_floor, c_h, c_m, ecc, beta1, beta2, b12):
    """Bounded residual (√Q − ρ)/(√Q + ρ) ∈ [−1, 1] of the return map at unknown ``x``.

    slide (mode 0): x = μ, ρ = ``aux`` fixed (V = V_trial).  dense (mode 1): x = p_lo − w_p,
    μ from `_dense_mu`; ``aux`` is the value at the tip (V -> V0), −1 at the widest
    section (x = 0: κ -> 0, μ -> inf).
    """
    if mode == _MODE_SLIDE:
        mu = x
        rho = aux
    else:
        status, rho, mu, _ = _dense_mu(x, e_lo, x_tr, p_lo, seg_p, num_a, num_b, p_v, v_v, k_v,
                                       h_cone, p_floor, beta1, beta2, b12)
        if status == 1:
            return aux
        if status == 2:
            return -1.0
    x1, x2, x3, x4 = _relax(mu, c_h, c_m, ecc, s1, s2, s3, s4)
    q = _q(x1, x2, x3, x4, ecc)
    return (q - rho) / (q + rho)


@_jitable
def _brent(mode, xa, xb, fa, fb, xtol, aux, e_lo, x_tr, p_lo, seg_p, num_a, num_b, s1, s2, s3, s4,
           p_v, v_v, k_v, h_cone, p_floor, c_h, c_m, ecc, beta1, beta2, b12):
    """Root of `_residual` in [xa, xb] (fa, fb of opposite signs): Brent's method as in
    SciPy's ``brentq`` (inverse quadratic interpolation, bisection fallback), tolerance
    ``xtol`` + 1e-14 |x|, at most 100 evaluations."""
    xpre = xa
    xcur = xb
    fpre = fa
    fcur = fb
    xblk = xa
    fblk = fa
    spre = 0.0
    scur = 0.0
    if fpre == 0.0:
        return xpre
    if fcur == 0.0:
        return xcur
    for _ in range(_BRENT_MAXITER):
        if fpre != 0.0 and fcur != 0.0 and ((fpre < 0.0) != (fcur < 0.0)):
            xblk = xpre
            fblk = fpre
            spre = xcur - xpre
            scur = spre
        if abs(fblk) < abs(fcur):
            xpre = xcur
            xcur = xblk
            xblk = xpre
            fpre = fcur
            fcur = fblk
            fblk = fpre
        delta = 0.5 * (xtol + _BRENT_RTOL * abs(xcur))
        sbis = 0.5 * (xblk - xcur)
        if fcur == 0.0 or abs(sbis) < delta:
            return xcur
        if abs(spre) > delta and abs(fcur) < abs(fpre):
            if xpre == xblk:
                stry = -fcur * (xcur - xpre) / (fcur - fpre)
            else:
                dpre = (fpre - fcur) / (xpre - xcur)
                dblk = (fblk - fcur) / (xblk - xcur)
                stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
            if 2.0 * abs(stry) < min(abs(spre), 3.0 * abs(sbis) - delta):
                spre = scur
                scur = stry
            else:
                spre = sbis
                scur = sbis
        else:
            spre = sbis
            scur = sbis
        xpre = xcur
        fpre = fcur
        if abs(scur) > delta:
            xcur += scur
        elif sbis > 0.0:
            xcur += delta
        else:
            xcur -= delta
        fcur = _residual(mode, xcur, aux, e_lo, x_tr, p_lo, seg_p, num_a, num_b, s1, s2, s3, s4, p_v,
                         v_v, k_v, h_cone, p_floor, c_h, c_m, ecc, beta1, beta2, b12)
    return xcur


@_jitable
def yield_function(v_load, h_x, h_y, m_x, m_y, v0, diameter, h0, m0, ecc, beta1, beta2):
    """Martin & Houlsby's f (dimensionless): < 0 inside, 0 on, > 0 outside the surface.

    f = (s·A s)/V0² − β12² v^(2β1) (1 − v)^(2β2), s = (H/h0, M/(D m0)), v = V/V0; for V
    outside [0, V0] the shape term is replaced by −(distance of v from [0, 1])² so that f
    stays > 0 there.  Even in (H, M): the same for loads on the footing and reactions.
    """
    l_m = diameter * m0
    q = _q(h_x / h0, h_y / h0, m_x / l_m, m_y / l_m, ecc)
    v = v_load / v0
    if 0.0 < v < 1.0:
        b12 = (beta1 + beta2) ** (beta1 + beta2) / (beta1 ** beta1 * beta2 ** beta2)
        shape = (b12 * v ** beta1 * (1.0 - v) ** beta2) ** 2
    else:
        shape = -(v * v if v <= 0.0 else (v - 1.0) ** 2)
    return (q / v0) ** 2 - shape


@_jitable
def return_map(w, u_x, u_y, th_x, th_y, history, arrays):
    """The return map shared by the reaction and the history update (kernel).

    Returns ``(V, Hx, Hy, Mx, My, w_p, u_px, u_py, θ_px, θ_py, state)``: the loads *on
    the footing* in Martin & Houlsby's sense (V >= 0 pressing down into the soil,
    H = K_H (u − u_p), M = K_M (θ − θ_p)), the plastic displacements after the step and
    the `STATE_*` code.  Out of contact (``STATE_FREE``) the loads are 0 and the lateral
    plastic displacements follow the spudcan (u_p = u, θ_p = θ: no lateral memory
    across a lift-off).  Arguments as `yield_surface_reaction` (``arrays.c_v`` unused).

    Stiffness of the contact diameter D(w_p) (`_d_ratio`): vertically at the returned
    w_p (V = K_V(w_p)(w − w_p) holds at every state, so the reaction is continuous
    across a commit); laterally the trial and the return use K_H, K_M at the committed
    w_p and the returned u_p, θ_p are expressed with those at the returned w_p (H, M
    continuous across the commit; K_H, K_M lag one step behind the growth of D).
    """
    p_v, v_v, k_v, diameter = arrays.p_v, arrays.v_v, arrays.k_v, arrays.diameter
    h0, m0, ecc, beta1, beta2 = arrays.h0, arrays.m0, arrays.ecc, arrays.beta1, arrays.beta2
    h_cone, p_floor = arrays.h_cone, arrays.p_floor
    w_p = history[YH_WP]
    r_0 = _d_ratio(w_p, h_cone, p_floor)
    k_h = arrays.k_h
    k_h = k_h * r_0
    k_m_full = arrays.k_m
    k_m = k_m_full * r_0 ** 3
    v_tr = k_v * r_0 * (w - w_p)
    if v_tr <= 0.0:   # (NaN falls through and propagates)
        return 0.0, 0.0, 0.0, 0.0, 0.0, w_p, u_x, u_y, th_x, th_y, STATE_FREE
    u_px, u_py, th_px, th_py = history[YH_UPX], history[YH_UPY], history[YH_THPX], history[YH_THPY]
    l_m = diameter * m0
    # scaled elastic trial s = (Hx/h0, Hy/h0, Mx/(D m0), My/(D m0)) [N]; C = S K S [N/m]
    s1 = k_h * (u_x - u_px) / h0
    s2 = k_h * (u_y - u_py) / h0
    s3 = k_m * (th_x - th_px) / l_m
    s4 = k_m * (th_y - th_py) / l_m
    c_h = k_h / (h0 * h0)
    c_m = k_m / (l_m * l_m)
    b12 = (beta1 + beta2) ** (beta1 + beta2) / (beta1 ** beta1 * beta2 ** beta2)
    v_star = beta1 / (beta1 + beta2)
    v0 = interp_clamped(p_v, v_v, w_p)
    q_tr = _q(s1, s2, s3, s4, ecc)
    rho_tr = _rho(v_tr, v0, beta1, beta2, b12)
    if v_tr < v0 and q_tr <= rho_tr:
        return (v_tr, h0 * s1, h0 * s2, l_m * s3, l_m * s4, w_p, u_px, u_py, th_px, th_py,
                STATE_ELASTIC)
    # V_lo: the widest section V = v* V0(p_lo), V = K_V(p_lo)(w − p_lo); V_trial <= V_lo <=>
    # V_trial <= v* V0 where K_V(p)(w − p) falls with p (w − p < p on the cone: always here)
    v_lo, p_lo = _capacity_root(w, w_p, k_v, h_cone, p_floor, p_v, v_v, v_star)
    if rho_tr > 0.0 and v_tr <= v_lo:
        # loose side: no vertical flow, V = V_trial, V0 fixed; secular equation in μ,
        # √Q(μ) <= √Q_trial/(1 + μ λ_min) brackets the root
        lam_max = 0.5 * (c_h + c_m) + math.sqrt(0.25 * (c_h - c_m) ** 2 + ecc * ecc * c_h * c_m)
        lam_min = c_h * c_m * (1.0 - ecc * ecc) / lam_max
        mu_hi = 2.0 * (q_tr / rho_tr - 1.0) / lam_min
        g_lo = (q_tr - rho_tr) / (q_tr + rho_tr)
        g_hi = _residual(_MODE_SLIDE, mu_hi, rho_tr, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, s1, s2, s3,
                         s4, p_v, v_v, k_v, h_cone, p_floor, c_h, c_m, ecc, beta1, beta2, b12)
        mu = _brent(_MODE_SLIDE, 0.0, mu_hi, g_lo, g_hi, 1e-16 * mu_hi, rho_tr, 0.0, 0.0, 0.0,
                    0.0, 0.0, 0.0, s1, s2, s3, s4, p_v, v_v, k_v, h_cone, p_floor, c_h, c_m, ecc,
                    beta1, beta2, b12)
        x1, x2, x3, x4 = _relax(mu, c_h, c_m, ecc, s1, s2, s3, s4)
        v_load = v_tr
        w_p_new = w_p
        state = STATE_SLIDE
    else:
        # dense side: w_p = p_lo − x in [p_hi, p_lo), p_hi the trial's w_p or the tip's
        # (p_top <= p_lo); x = 0 is the widest section
        v_top, p_top = _capacity_root(w, w_p, k_v, h_cone, p_floor, p_v, v_v, 1.0)
        # φ(p) = K_V(p)(w − p) − v* V_c(p) on the pieces just below p_lo (`_dense_mu`)
        seg_p, seg_s = _segment_left(p_v, v_v, p_lo)
        ka, kb, k_start, _ = _kv_piece(p_lo, k_v, h_cone, p_floor)
        seg_p = max(seg_p, k_start)
        e_lo = w - p_lo
        x_tr = p_lo - w_p
        num_a = ka + kb * p_lo + v_star * seg_s - kb * e_lo
        tip = False
        at_top = v_tr >= v0
        if at_top:
            v_hi = v_top
            p_hi = p_top
            # tip's normal cone (β2 = 1: a cone of slope β12; β2 < 1: smooth, only s = 0)
            dw_top = p_top - w_p
            n_star = _tip_norm(c_h, c_m, ecc, s1, s2, s3, s4)
            if beta2 >= 1.0:
                l_tip = b12 * beta2 * n_star
                tip = l_tip <= dw_top
                g_hi = (l_tip - dw_top) / (l_tip + dw_top) if not tip else 0.0
            else:
                tip = n_star == 0.0
                g_hi = 1.0
        else:
            v_hi = v_tr
            p_hi = w_p
            g_hi = (q_tr - rho_tr) / (q_tr + rho_tr)
        x_hi = p_lo - p_hi
        g_tip = g_hi   # the residual's value at the tip
        if not tip and at_top:
            # within 1e-12 V0 of the tip the section's radius is ~1e-12 V0: take the tip
            # (β2 < 1 puts the root there for small lateral trials, below rounding)
            ka, kb, _, _ = _kv_piece(p_top, k_v, h_cone, p_floor)
            x_tol = 1e-12 * v_top / (ka + kb * p_top)
            if x_hi > 2.0 * x_tol:
                x_near = x_hi - x_tol
                g_near = _residual(_MODE_DENSE, x_near, g_tip, e_lo, x_tr, p_lo, seg_p, num_a, kb,
                                   s1, s2, s3, s4, p_v, v_v, k_v, h_cone, p_floor, c_h, c_m, ecc,
                                   beta1, beta2, b12)
                if g_near <= 0.0:
                    tip = True
                else:
                    x_hi = x_near
                    g_hi = g_near
        if tip or not x_hi > 0.0:
            v_load = v_hi
            x1, x2, x3, x4 = 0.0, 0.0, 0.0, 0.0
            w_p_new = p_hi
            state = STATE_TIP
        else:
            x = _brent(_MODE_DENSE, 0.0, x_hi, -1.0, g_hi, 1e-15 * x_hi, g_tip, e_lo, x_tr, p_lo,
                       seg_p, num_a, kb, s1, s2, s3, s4, p_v, v_v, k_v, h_cone, p_floor, c_h, c_m,
                       ecc, beta1, beta2, b12)
            status, rho, mu, v_load = _dense_mu(x, e_lo, x_tr, p_lo, seg_p, num_a, kb, p_v, v_v, k_v,
                                                h_cone, p_floor, beta1, beta2, b12)
            if status == 1:
                mu = math.inf   # converged onto the tip
            x1, x2, x3, x4 = _relax(mu, c_h, c_m, ecc, s1, s2, s3, s4)
            w_p_new = p_lo - x
            state = STATE_PLASTIC
        w_p_new = max(w_p_new, w_p)   # Δw_p >= 0 (flow rule), exact to rounding
    h_x = h0 * x1
    h_y = h0 * x2
    m_x = l_m * x3
    m_y = l_m * x4
    # plastic displacements from the elastic relation at the returned w_p, so that
    # F = K(w_p) (u − u_p) exactly when the history is committed
    r_1 = _d_ratio(w_p_new, h_cone, p_floor)
    k_h = k_h * (r_1 / r_0)
    k_m = k_m_full * r_1 ** 3
    return (v_load, h_x, h_y, m_x, m_y, w_p_new, u_x - h_x / k_h, u_y - h_y / k_h,
            th_x - m_x / k_m, th_y - m_y / k_m, state)


def yield_surface_reaction(w, u_x, u_y, th_x, th_y, history, arrays):
    """Seabed reaction on the spudcan from the yield-surface model (pure; call in the RHS).

    Parameters
    ----------
    w : penetration of the load reference point [m], positive down (< 0 above the seabed)
    u_x, u_y : its horizontal displacements [m]; th_x, th_y : rotations about x, y [rad]
    history : (6,) ``w_p, u_px, u_py, θ_px, θ_py, W_p`` (`initial_yield_history`,
              `update_yield_history`, ``YH_*``); not modified
    arrays : `YieldSurfaceArrays` of the soil and the surface (its ``c_v`` unused here)

    Returns
    -------
    (V, Hx, Hy, Mx, My) : the force [N] and moment [N m] of the soil *on the spudcan*,
    global axes, z up: V >= 0 upward, (Hx, Hy) = −H opposing the elastic displacement,
    (Mx, My) = −M opposing the elastic rotation (seabed.py's sign convention); all zero
    out of contact.
    """
    v_load, h_x, h_y, m_x, m_y, _, _, _, _, _, _ = return_map(w, u_x, u_y, th_x, th_y, history, arrays)
    return v_load, -h_x, -h_y, -m_x, -m_y


@_jitable
def _dashpot_vertical(v_s, q, v0, v_target, beta1, beta2, b12):
    """The vertical load nearest ``v_target`` on the segment from ``v_s`` that keeps
    (V, s) inside the surface: ρ(V) >= √Q = ``q`` [N] (and 0 <= V <= V0).

    {V: ρ(V) >= q} is an interval holding v_s (ρ is unimodal), so the target is kept if
    ρ(target) >= q, else the boundary between v_s and the target is bisected (60 halvings:
    to 1e-18 of the step).  q = 0 (no lateral load): the interval is [0, V0] exactly.
    """
    lo = min(v_s, v_target)
    hi = max(v_s, v_target)
    if q <= 0.0:
        v = min(max(v_target, 0.0), v0)
    elif 0.0 < v_target < v0 and _rho(v_target, v0, beta1, beta2, b12) >= q:
        return v_target
    else:
        v = v_s          # inside (or on) the surface
        b = min(max(v_target, 0.0), v0)
        for _ in range(60):
            mid = 0.5 * (v + b)
            if _rho(mid, v0, beta1, beta2, b12) >= q:
                v = mid
            else:
                b = mid
    # on the segment from v_s to the target: a returned load on the surface (V_s at V0 or
    # on the section to rounding) keeps V_s, so the dashpot never works against ẇ
    return min(max(v, lo), hi)


def yield_surface_reaction_damped(w, u_x, u_y, th_x, th_y, w_dot, history, arrays):
    """`yield_surface_reaction` with the foundation's vertical radiation dashpot (pure; RHS).

    The dashpot c_V(w_p) = c_v (D(w_p)/D)² (Lysmer's analog of the contact disc,
    `radiation_dashpot`) acts beside the elastic spring K_V(w_p) while the spudcan bears
    on the soil: V = V_s + c_V ẇ, V_s the rate-independent reaction, bounded so that the
    load stays in the surface (0 <= V <= V0 at H = M = 0; with lateral loads the section
    at V must still hold them, `_dashpot_vertical`).  Out of contact (V_trial <= 0) and
    at the tip while loading the dashpot carries nothing: the far field cannot be loaded
    past the soil's bearing capacity.  Passive: (V − V_s) ẇ >= 0.  The history (plastic
    penetration from the spring's displacement) is that of `update_yield_history`,
    unchanged: the dashpot's dissipation is not in ``W_p``.

    Parameters as `yield_surface_reaction`, and ``w_dot`` the penetration rate [m/s]
    (positive down into the soil); ``arrays.c_v`` is the dashpot of the full diameter D
    [N s/m] (0: `yield_surface_reaction` exactly).  Returns (V, Hx, Hy, Mx, My) on the spudcan
    (`yield_surface_reaction`'s convention); H and M are those of the surface model.
    """
    v_load, h_x, h_y, m_x, m_y, w_p, _, _, _, _, state = return_map(w, u_x, u_y, th_x, th_y, history, arrays)
    c_v = arrays.c_v
    if c_v > 0.0 and state != STATE_FREE and w_dot != 0.0:
        h0, m0, beta1, beta2 = arrays.h0, arrays.m0, arrays.beta1, arrays.beta2
        r = _d_ratio(w_p, arrays.h_cone, arrays.p_floor)
        v0 = interp_clamped(arrays.p_v, arrays.v_v, w_p)
        l_m = arrays.diameter * m0
        q = _q(h_x / h0, h_y / h0, m_x / l_m, m_y / l_m, arrays.ecc)
        b12 = (beta1 + beta2) ** (beta1 + beta2) / (beta1 ** beta1 * beta2 ** beta2)
        v_load = _dashpot_vertical(v_load, q, v0, v_load + c_v * r * r * w_dot, beta1, beta2, b12)
    return v_load, -h_x, -h_y, -m_x, -m_y


def update_yield_history(w, u_x, u_y, th_x, th_y, history, arrays):
    """History after an accepted step (kernel; never inside the right-hand side).

    The return map of `yield_surface_reaction` committed: plastic displacements
    w_p, u_p, θ_p of the returned state (unchanged when elastic; out of contact the
    lateral ones follow the spudcan), and the plastic work
    W_p += V Δw_p + H·Δu_p + M·Δθ_p [J] (backward Euler, loads at the end of the step;
    >= 0 by the flow rule).  ``arrays``: the `YieldSurfaceArrays` (its ``c_v`` unused).
    Returns a new (6,) array.
    """
    (v_load, h_x, h_y, m_x, m_y, w_p, u_px, u_py, th_px, th_py, _) = return_map(
        w, u_x, u_y, th_x, th_y, history, arrays)
    new = history.copy()
    new[YH_WP] = w_p
    new[YH_UPX] = u_px
    new[YH_UPY] = u_py
    new[YH_THPX] = th_px
    new[YH_THPY] = th_py
    new[YH_WORK] = history[YH_WORK] + (v_load * (w_p - history[YH_WP])
                                       + h_x * (u_px - history[YH_UPX])
                                       + h_y * (u_py - history[YH_UPY])
                                       + m_x * (th_px - history[YH_THPX])
                                       + m_y * (th_py - history[YH_THPY]))
    return new


def initial_yield_history() -> np.ndarray:
    """History of an untouched seabed: no plastic displacement, no plastic work."""
    return np.zeros(YIELD_HISTORY_SIZE)


def radiation_dashpot(shear_modulus: float, poisson_ratio: float, density: float,
                      diameter: float) -> float:
    """Vertical radiation dashpot of a rigid circular footing on an elastic half-space [N s/m].

    Lysmer's analog (Lysmer & Richart 1966; Richart, Hall & Woods 1970 "Vibrations of soils
    and foundations"): c_V = 3.4 R² √(ρ G)/(1 − ν), R = D/2, beside the spring
    K_V = 4 G R/(1 − ν) (`seabed_curves.elastic_stiffness`'s 2 G D/(1 − ν)); equal to
    Gazetas (1991)'s ρ V_La A with V_La = 3.4 V_s/(π (1 − ν)) (Lysmer's analog wave
    velocity), A = π R², V_s = √(G/ρ), and to c_V = 0.85 K_V R/V_s.  ``density`` ρ is the
    soil's saturated bulk density [kg/m^3].
    """
    _check("shear_modulus", shear_modulus, 0.0, None, lo_open=True, unit="Pa")
    _check("poisson_ratio", poisson_ratio, 0.0, 0.5, hi_open=True)
    _check("density", density, 0.0, None, lo_open=True, unit="kg/m^3")
    _check("diameter", diameter, 0.0, None, lo_open=True, unit="m")
    r = 0.5 * diameter
    return 3.4 * r * r * math.sqrt(density * shear_modulus) / (1.0 - poisson_ratio)


# --------------------------------------------------------------------------- parameters


def _surface(soil: str, surface):
    if surface is not None:
        if len(surface) != 5:
            raise ValueError(f"surface = {surface!r}: expected (h0, m0, e, beta1, beta2)")
        return tuple(float(x) for x in surface)
    if soil not in SURFACES:
        raise ValueError(f"soil = {soil!r}: allowed {' | '.join(SURFACES)}")
    return SURFACES[soil]


@dataclass(frozen=True, eq=False)
class YieldSurfaceParams:
    """Everything the yield-surface kernels need, SI units (`arrays`).

    ``p_vertical``, ``v_vertical``: the hardening curve V_c(w_p) [m, N];
    ``h0, m0, ecc, beta1, beta2``: the surface (`SURFACES`); ``diameter`` D [m];
    ``k_v, k_h, k_m`` = 2GD/(1−ν), 16GD(1−ν)/(7−8ν), GD³/(3(1−ν)) (ISO 19905-1 A.9.3 /
    SNAME T&R 5-5A eq. 5.5–5.7) from ``shear_modulus`` G and ``poisson_ratio`` ν, of the
    full diameter; the kernels use those of the contact diameter
    D(w_p) = D min(max(w_p, p_floor), h_cone)/h_cone (`contact_diameter`, `stiffness`):
    ``cone_height`` h_cone = R tanα of the conical underside [m] (0: a flat footing,
    D(w_p) = D), ``p_floor`` [m] the penetration of the floor diameter (> 0 with a cone).
    ``c_v`` [N s/m]: the vertical radiation dashpot of the full diameter
    (`radiation_dashpot`; 0: none), scaled by (D(w_p)/D)² in
    `yield_surface_reaction_damped`.
    """

    p_vertical: np.ndarray
    v_vertical: np.ndarray
    soil: str
    h0: float
    m0: float
    ecc: float
    beta1: float
    beta2: float
    diameter: float
    shear_modulus: float
    poisson_ratio: float
    k_v: float
    k_h: float
    k_m: float
    cone_height: float = 0.0
    p_floor: float = 0.0
    c_v: float = 0.0

    def __post_init__(self):
        p, v = self.p_vertical, self.v_vertical
        if p.ndim != 1 or p.shape != v.shape or p.shape[0] < 2:
            raise ValueError(f"vertical curve: p {p.shape} and V {v.shape} must be equal 1-D, >= 2 points")
        if not (np.all(np.isfinite(p)) and np.all(np.isfinite(v))):
            raise ValueError("vertical curve: non-finite values")
        if np.any(np.diff(p) <= 0.0):
            raise ValueError("vertical curve: penetration axis must increase strictly")
        if np.any(v < 0.0):
            raise ValueError("vertical curve: negative capacity")
        _check("h0", self.h0, 0.0, None, lo_open=True)
        _check("m0", self.m0, 0.0, None, lo_open=True)
        _check("eccentricity e", self.ecc, -1.0, 1.0, lo_open=True, hi_open=True)
        _check("beta1", self.beta1, 0.0, 1.0, lo_open=True)   # <= 1: convex surface
        _check("beta2", self.beta2, 0.0, 1.0, lo_open=True)
        _check("diameter", self.diameter, 0.0, None, lo_open=True, unit="m")
        _check("shear_modulus", self.shear_modulus, 0.0, None, lo_open=True, unit="Pa")
        _check("poisson_ratio", self.poisson_ratio, 0.0, 0.5, hi_open=True)
        _check("cone_height", self.cone_height, 0.0, None, unit="m")
        if self.cone_height > 0.0:
            _check("p_floor", self.p_floor, 0.0, self.cone_height, lo_open=True, unit="m")
        _check("c_v", self.c_v, 0.0, None, unit="N s/m")
        # where the curve softens faster than K_V the vertical return snaps through
        slope = np.diff(v) / np.diff(p)
        steep = np.flatnonzero(slope <= -self.stiffness(p[1:])[0])
        if steep.size:
            logger.info("seabed yield surface: the vertical curve softens faster than K_V = %.4g N/m "
                        "at p = %s m; the reaction snaps through there (punch-through)",
                        self.k_v, ", ".join(f"{x:g}" for x in p[steep][:5]))

    @classmethod
    def from_vertical_curve(cls, p_vertical, v_vertical, soil: str, shear_modulus: float,
                            poisson_ratio: float, diameter: float, surface=None,
                            cone_height: float = 0.0, p_floor: float | None = None,
                            soil_density: float | None = None) -> "YieldSurfaceParams":
        """Parameters from a penetration curve V_c(p) [m, N] and the soil's G [Pa], ν, D [m].

        ``soil`` picks `SURFACES` (``sand`` Model C, ``clay`` Model B); ``surface``
        = (h0, m0, e, β1, β2) overrides it.  ``cone_height`` R tanα [m] of a conical
        underside (0: flat, full D from first contact); ``p_floor`` defaults to the
        curve's first positive penetration (capped at the cone height): the floor
        diameter D(p_floor) is the contact whose bearing the curve's first step is.
        ``soil_density`` ρ [kg/m^3]: the vertical radiation dashpot c_v =
        `radiation_dashpot` (G, ν, ρ, D) (None: no dashpot).
        """
        h0, m0, ecc, beta1, beta2 = _surface(soil, surface)
        _check("diameter", diameter, 0.0, None, lo_open=True, unit="m")
        _check("shear_modulus", shear_modulus, 0.0, None, lo_open=True, unit="Pa")
        _check("poisson_ratio", poisson_ratio, 0.0, 0.5, hi_open=True)
        k_v, k_h, k_m = (float(k) for k in elastic_stiffness(shear_modulus, poisson_ratio, diameter))
        p_axis = np.ascontiguousarray(p_vertical, dtype=float)
        cone_height = float(cone_height)
        if p_floor is None:
            positive = p_axis[p_axis > 0.0]
            p_floor = min(float(positive[0]), cone_height) if positive.size and cone_height > 0.0 else 0.0
        c_v = 0.0 if soil_density is None else radiation_dashpot(shear_modulus, poisson_ratio,
                                                                  soil_density, diameter)
        return cls(p_axis, np.ascontiguousarray(v_vertical, dtype=float), soil, h0, m0, ecc, beta1,
                   beta2, float(diameter), float(shear_modulus), float(poisson_ratio), k_v, k_h,
                   k_m, cone_height, float(p_floor), c_v)

    @classmethod
    def from_curves(cls, curves: SeabedCurves, soil: str | None = None,
                    shear_modulus: float | None = None, poisson_ratio: float | None = None,
                    diameter: float | None = None, surface=None,
                    cone_height: float | None = None,
                    soil_density: float | None = None) -> "YieldSurfaceParams":
        """Parameters from `SeabedCurves` (their V(p) is the hardening law).

        Defaults from the curves' header: G ``soil_shear_modulus``, ν
        ``soil_poisson_ratio``, D = 2 ``spudcan_radius_m``, soil from ``soil_kind``
        (clay → clay; sand and sand_over_clay → sand, the layer the spudcan meets first),
        cone height (D/2) tan ``spudcan_underside_angle_deg`` (the geometry the curves'
        bearing diameter B(p) was generated with, `seabed_curves.bearing_geometry`).
        ``soil_density`` [kg/m^3] adds the vertical radiation dashpot (None: none;
        `soil_density_from_curves` gives the header's).
        """
        meta = curves.metadata

        def head(key):
            try:
                return meta[key]
            except KeyError:
                raise ValueError(f"seabed curves header lacks {key!r}; pass it explicitly") from None

        if soil is None:
            soil = "clay" if head("soil_kind") == "clay" else "sand"
        g = float(head("soil_shear_modulus")) if shear_modulus is None else shear_modulus
        nu = float(head("soil_poisson_ratio")) if poisson_ratio is None else poisson_ratio
        d = 2.0 * float(head("spudcan_radius_m")) if diameter is None else diameter
        if cone_height is None:
            cone_height = 0.5 * d * math.tan(math.radians(float(head("spudcan_underside_angle_deg"))))
        return cls.from_vertical_curve(curves.p_vertical, curves.v_vertical, soil, g, nu, d, surface,
                                       cone_height, soil_density=soil_density)

    @property
    def beta12(self) -> float:
        """β12 = (β1 + β2)^(β1+β2) / (β1^β1 β2^β2)."""
        b1, b2 = self.beta1, self.beta2
        return (b1 + b2) ** (b1 + b2) / (b1 ** b1 * b2 ** b2)

    @property
    def v_star(self) -> float:
        """V/V0 of the widest section, β1/(β1 + β2)."""
        return self.beta1 / (self.beta1 + self.beta2)

    def contact_diameter(self, w_p):
        """D(w_p) [m]: the contact diameter at plastic penetration ``w_p`` [m] (array or float)."""
        if self.cone_height <= 0.0:
            return self.diameter * np.ones_like(np.asarray(w_p, dtype=float))
        p = np.clip(np.asarray(w_p, dtype=float), self.p_floor, self.cone_height)
        return self.diameter * p / self.cone_height

    def stiffness(self, w_p):
        """(K_V, K_H, K_M) of the contact diameter D(w_p) (SNAME 5-5A eq. 5.5–5.7)."""
        r = self.contact_diameter(w_p) / self.diameter
        return self.k_v * r, self.k_h * r, self.k_m * r ** 3

    def arrays(self) -> YieldSurfaceArrays:
        """The compiled arguments of the kernels (`YieldSurfaceArrays`)."""
        return YieldSurfaceArrays(
            p_v=self.p_vertical, v_v=self.v_vertical, k_v=float(self.k_v), k_h=float(self.k_h),
            k_m=float(self.k_m), diameter=float(self.diameter), h0=float(self.h0), m0=float(self.m0),
            ecc=float(self.ecc), beta1=float(self.beta1), beta2=float(self.beta2),
            h_cone=float(self.cone_height), p_floor=float(self.p_floor), c_v=float(self.c_v))

    def dashpot(self, w_p):
        """c_V(w_p) = c_v (D(w_p)/D)² [N s/m] of the contact diameter (array or float)."""
        return self.c_v * (self.contact_diameter(w_p) / self.diameter) ** 2


def soil_density_from_curves(curves: SeabedCurves, water_density: float = 1025.0,
                             gravity: float = 9.81) -> float:
    """Saturated bulk density ρ_sat = γ'/g + ρ_w [kg/m^3] of the soil the spudcan meets first,
    from the curve header's submerged unit weight γ' (``soil_unit_weight_sand``, or
    ``soil_unit_weight_clay`` for clay): 2044 kg/m^3 on the shipped sands (10 kN/m^3),
    1637 kg/m^3 on the soft clay (6 kN/m^3)."""
    meta = curves.metadata
    key = "soil_unit_weight_clay" if meta.get("soil_kind") == "clay" else "soil_unit_weight_sand"
    try:
        gamma = float(meta[key])
    except (KeyError, ValueError):
        raise ValueError(f"seabed curves header lacks {key!r}; give the soil density explicitly") from None
    return gamma / gravity + water_density
