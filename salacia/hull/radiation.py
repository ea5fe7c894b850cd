"""Radiation memory of the hull for the Cummins equation (state-space realisation).

Cummins (1962), Ogilvie (1964); Perez & Fossen (2008, 2009) for the identification of
parametric radiation models at zero speed; Gustavsen & Semlyen (1999) for vector fitting.

The hull at zero speed (DOF order and ``[influenced_dof, radiating_dof]`` layout of
`salacia.hull.model`)::

    (M + A_inf) a(t) + mu(t) + C q(t) = f_exc(t),   mu(t) = int_0^t K(t - tau) v(tau) dtau

    K_ij(t)  = (2/pi) int_0^inf B_ij(w) cos(w t) dw                       (Ogilvie 1964, eq. 19)
    A_ij(w)  = A_inf,ij - (1/w) int_0^inf K_ij(t) sin(w t) dt             (Ogilvie 1964, eq. 18)
    K_ij(iw) = int_0^inf K_ij(t) e^{-i w t} dt = B_ij(w) + i w (A_ij(w) - A_inf,ij)

The retained pairs (i, j) join the DOFs into groups (the box: surge-pitch, sway-roll,
heave, yaw).  Each group's m x m K(s) is replaced by a strictly proper system with one
pole set for all its elements (matrix vector fitting) whose impulse response
approximates K(t).  It is identified in the frequency domain from the BEM's ``K_ij(iw)``
(Perez & Fossen 2009, sec. 4) by vector fitting: relaxed Sanathanan-Koerner iterations
in a partial-fraction basis that relocate the poles (Gustavsen & Semlyen 1999; Gustavsen
2006), unstable poles reflected into the left half-plane at each iteration, then a
least-squares fit of the residues per element with the poles fixed, ``K(0) = 0`` imposed
(B(0) = 0: no radiation at zero frequency) and K(t = 0+) drawn to the reference's.
Radiation cannot feed energy into the hull: Re K(iw) must be positive semi-definite for
every w, which separate fits of K22, K24, K44 break (the sway-roll damping block is
nearly rank one, det/(B22 B44) ~ 0.008 at 0.95 rad/s: R^2 0.997 per element left an
eigenvalue of -1.1 % of the peak at 0.81 rad/s); the residues are perturbed minimally
until it holds (Gustavsen & Semlyen 2001).  The blocks are in real modal form (1x1 per
real pole, 2x2 ``[[s, w], [-w, s]]`` per complex pair, ``b = 1`` or ``[2, 0]``): stable by
construction, real, and the states are O(velocity x time) [m, rad] while ``c`` carries
the units of B.  A group of m DOFs is realised with m copies of its modal system, copy q
fed by the q-th DOF's velocity and read by every output of the group (the residue
matrices R_k are full rank: m states per pole is minimal).

At zero speed K is symmetric (K_ij = K_ji): the pair i < j is fitted once, to
``(K_ij + K_ji)/2`` of the BEM (whose off-diagonals differ by the mesh error), and read
twice: from copy j by output i and from copy i by output j, with the same ``c``.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from salacia.hull.dofs import DOF_NAMES
from salacia.jit import jitable as _jitable

__all__ = [
    "retardation_functions",
    "ogilvie_added_mass",
    "RadiationRealisation",
    "realisation_derivative",
    "fit_radiation",
    "local_tail_exponent",
    "consistent_added_mass_inf",
]

LOG = logging.getLogger(__name__)

T_MAX_CAP = 60.0         # s: cap of the default fit horizon
KERNEL_DECAY = 1.0e-3    # default t_max: |K| below this fraction of max|K| from there on
VF_ITERATIONS = 30       # pole relocations per order (converges in ~5-15 for smooth data)
VF_STARTS = (np.linspace, np.geomspace)  # starting poles' frequencies across the band; the better fit kept
TAIL_EXPONENT = 3.0      # B ~ w^-3 above the grid: deep-water wavemaker limit of a wall-sided body
TAIL_SLOPE_POINTS = 6    # "local" tail: the log-log slope of |B| over the grid's last 6 points ...
TAIL_EXPONENT_RANGE = (1.5, 6.0)  # ... clipped (integrable; no faster than the data can tell)
TAIL_RATIO = 1.02        # tail nodes w_N 1.02^k: linear interpolation of w^-3 within 6e-4
TAIL_END = 20.0          # tail to 20 w_N: the B(w_N)/8000 left there is negligible
TAIL_FIT_RATIO = 1.05    # fit points above the grid: w_N 1.05^k, k = 1..TAIL_FIT_POINTS (to 4.3 w_N)
TAIL_FIT_POINTS = 30
PASSIVITY_SPAN = 4.0     # Re K(iw) >= 0 (positive semi-definite) checked and enforced on 0-4 w_max ...
PASSIVITY_POINTS = 4000  # ... at 4000 points, 200 more to PASSIVITY_FAR w_max (Re K ~ -K'(0)/w^2) ...
PASSIVITY_FAR = 100.0
PASSIVITY_TOLERANCE = 1e-3  # ... to this fraction of D B D, D = diag(max B_ii)^-1/2 (orders missing it skipped)
PASSIVITY_ITERATIONS = 20   # residue perturbations (cutting planes) per order, ...
PASSIVITY_MARGIN = 0.1      # ... until min eig >= -0.1 x the tolerance
KERNEL0_WEIGHT = 1.0     # soft row pulling the fit's K(0+) to the reference kernel's (sway R² K 0.993 without)
R2_GOAL_FACTOR = 0.25    # orders rise until 1 - R² <= this x (1 - r2_min) on every element (0.99875 at 0.995)


# --------------------------------------------------------------------------- checks


def _check_grid(name, x, unit, allow_zero_start):
    x = np.asarray(x, dtype=float)
    if x.ndim != 1 or x.size < 2:
        raise ValueError(f"{name}: expected a 1-D array of at least 2 values [{unit}], got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"{name}: non-finite values at indices {np.flatnonzero(~np.isfinite(x)).tolist()}")
    if np.any(np.diff(x) <= 0.0):
        raise ValueError(f"{name}: must be strictly increasing [{unit}] (first bad index "
                         f"{int(np.flatnonzero(np.diff(x) <= 0.0)[0]) + 1})")
    if x[0] < 0.0 or (x[0] == 0.0 and not allow_zero_start):
        raise ValueError(f"{name}[0] = {x[0]!r} {unit}: allowed {'[0' if allow_zero_start else '(0'}, inf)")
    return x


def _check_matrices(name, m, n, unit):
    m = np.asarray(m, dtype=float)
    if m.shape != (n, 6, 6):
        raise ValueError(f"{name}: expected shape ({n}, 6, 6) [{unit}], got {m.shape}")
    if not np.all(np.isfinite(m)):
        raise ValueError(f"{name}: non-finite values at (index, i, j) {np.argwhere(~np.isfinite(m))[:3].tolist()}")
    return m


def _check_matrix(name, m, unit):
    m = np.asarray(m, dtype=float)
    if m.shape != (6, 6):
        raise ValueError(f"{name}: expected shape (6, 6) [{unit}], got {m.shape}")
    if not np.all(np.isfinite(m)):
        raise ValueError(f"{name}: non-finite values at (i, j) {np.argwhere(~np.isfinite(m))[:3].tolist()}")
    return m


# --------------------------------------------------------------------------- kernel


def _g(phi):
    """(sin phi - phi cos phi) / phi^3, with its series below phi = 0.1 (cancellation)."""
    phi = np.asarray(phi, dtype=float)
    small = np.abs(phi) < 0.1
    p = np.where(small, 1.0, phi)
    exact = (np.sin(p) - p * np.cos(p)) / p ** 3
    p2 = phi * phi
    return np.where(small, 1.0 / 3.0 - p2 / 30.0 + p2 * p2 / 840.0, exact)


def _filon_weights(x, s, kind):
    """Weights W (n_s, n_x) with ``W @ f = int_{x_0}^{x_end} f(x) cos(s x) dx`` (or sin) exactly
    for f linear between the nodes ``x`` (n_x,) (Filon 1928 with linear segments).

    Per segment about its midpoint c, half-width h/2 and phi = s h/2:
    ``int (f_c + m u) cos(s c + s u) du = h f_c cos(s c) sinc(phi) - m sin(s c) J``,
    ``J = int u sin(s u) du = (h^2/2) phi g(phi)``; the sine analogue swaps cos -> sin,
    -sin -> +cos.  Exact however many radians ``s h`` spans.
    """
    s = np.asarray(s, dtype=float)[:, None]
    h = np.diff(x)[None, :]
    c = 0.5 * (x[1:] + x[:-1])[None, :]
    phi = 0.5 * s * h
    mean_part = 0.5 * h * np.sinc(phi / math.pi)   # weight of f_c = (f_k + f_k+1)/2, per node
    slope_part = 0.5 * h * phi * _g(phi)           # (h^2/2) phi g(phi) x m, m = (f_k+1 - f_k)/h
    if kind == "cos":
        even, odd = np.cos(s * c), -np.sin(s * c)
    else:
        even, odd = np.sin(s * c), np.cos(s * c)
    w = np.zeros((s.shape[0], x.size))
    w[:, :-1] += mean_part * even - slope_part * odd
    w[:, 1:] += mean_part * even + slope_part * odd
    return w


def _with_tail(omega, b_columns, tail_exponent):
    """Grid and columns extended by B(w_N) (w_N/w)^p on TAIL_RATIO-spaced nodes to TAIL_END w_N
    (``tail_exponent``: one p for every column, or an array of one per column; the nodes do
    not depend on p)."""
    if tail_exponent is None:
        return omega, b_columns
    w_tail = omega[-1] * TAIL_RATIO ** np.arange(1, math.ceil(math.log(TAIL_END) / math.log(TAIL_RATIO)) + 1)
    b_tail = b_columns[-1][None, :] * (omega[-1] / w_tail[:, None]) ** tail_exponent
    return np.concatenate((omega, w_tail)), np.concatenate((b_columns, b_tail))


def _retardation(omega, b_columns, t, tail_exponent=None):
    """(2/pi) int B cos(w t) dw (n_t, m) of checked columns ``b_columns`` (n_w, m), B(0) = 0
    (``tail_exponent`` as `_with_tail`)."""
    omega, b_columns = _with_tail(omega, b_columns, tail_exponent)
    if omega[0] > 0.0:
        omega = np.concatenate(([0.0], omega))
        b_columns = np.concatenate((np.zeros((1, b_columns.shape[1])), b_columns))
    return (2.0 / math.pi) * (_filon_weights(omega, t, "cos") @ b_columns)


def retardation_functions(omega, damping, t, *, tail_exponent=None):
    """Retardation functions K(t) (n_t, 6, 6) [N/m, N, N m/rad per s] from B(w) (Ogilvie eq. 19).

    Parameters
    ----------
    omega : (n_w,) array
        Strictly increasing frequencies [rad/s], omega[0] >= 0.
    damping : (n_w, 6, 6) array
        Radiation damping B(w) [N s/m, N s, N m s], ``[influenced_dof, radiating_dof]``.
    t : (n_t,) array
        Times [s] >= 0, any order.

    ``K(t) = (2/pi) int B(w) cos(w t) dw`` with B linear between grid points, linear from
    B(0) = 0 to the first grid point, and zero above omega[-1]: the integral of each
    linear segment times cos(w t) is taken in closed form, exact at any w t.  The
    truncation drops ``(2/pi) int_{w_max}^inf B cos(w t) dw`` (at t = 0, (2/pi) x the
    damping's area above w_max) and leaves a ``B(w_max) sin(w_max t)/t`` ripple.
    ``tail_exponent`` p (optional): continue B as ``B(w_max) (w_max/w)^p`` up to 20 w_max
    instead (p = 3: a wall-sided body's deep-water wavemaker limit, B ~ rho g^2/(2 w^3)
    per metre of wall; Newman 1977, sec. 6.19), which removes the ripple; ``"local"``: p
    per entry from the slope of its last grid points (`local_tail_exponent`).
    """
    omega = _check_grid("omega", omega, "rad/s", allow_zero_start=True)
    damping = _check_matrices("damping", damping, omega.size, "N s/m")
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or not np.all(np.isfinite(t)) or np.any(t < 0.0):
        raise ValueError(f"t: expected a 1-D array of finite times >= 0 s, got shape {t.shape}")
    if tail_exponent not in (None, "local") and not (math.isfinite(tail_exponent) and tail_exponent > 1.0):
        raise ValueError(f"tail_exponent = {tail_exponent!r}: allowed (1, inf), 'local' or None (integrable tail)")
    b_cols = damping.reshape(omega.size, 36)
    return _retardation_columns(omega, b_cols, t, _pair_tails(omega, b_cols, tail_exponent)).reshape(t.size, 6, 6)


def local_tail_exponent(omega, b) -> float:
    """The "local" tail exponent p of one damping curve ``b`` (n_w,) on ``omega``: B ~ w^-p
    continued from the log-log slope of |B| over the grid's last `TAIL_SLOPE_POINTS`
    points, clipped to `TAIL_EXPONENT_RANGE` (p = 3 where |B| vanishes there)."""
    w, bb = np.asarray(omega, dtype=float)[-TAIL_SLOPE_POINTS:], np.abs(np.asarray(b, dtype=float))[-TAIL_SLOPE_POINTS:]
    if np.any(bb <= 0.0):
        return TAIL_EXPONENT
    slope = np.polyfit(np.log(w), np.log(bb), 1)[0]
    return float(np.clip(-slope, *TAIL_EXPONENT_RANGE))


def _pair_tails(omega, b_columns, tail):
    """Tail exponent per column: None (truncated), a number, or "local" (`local_tail_exponent`)."""
    if tail == "local":
        return [local_tail_exponent(omega, b_columns[:, p]) for p in range(b_columns.shape[1])]
    return [tail] * b_columns.shape[1]


def _retardation_columns(omega, b_columns, t, tails):
    """`_retardation` with one tail exponent per column (None: truncated).  The Filon
    weights depend on the grid only, so they are formed once for the truncated columns and
    once for those with a tail (the same nodes whatever p), not once per column."""
    out = np.empty((np.asarray(t).size, b_columns.shape[1]))
    plain = [p for p, p_tail in enumerate(tails) if p_tail is None]
    tailed = [p for p, p_tail in enumerate(tails) if p_tail is not None]
    if plain:
        out[:, plain] = _retardation(omega, b_columns[:, plain], t)
    if tailed:
        out[:, tailed] = _retardation(omega, b_columns[:, tailed], t,
                                      np.array([tails[p] for p in tailed], dtype=float))
    return out


def consistent_added_mass_inf(omega, added_mass, damping, *, t_max=200.0, dt=None, tail="local"):
    """A_inf (6, 6) [kg, kg m, kg m^2] consistent with the BEM's A(w) and B(w) by Ogilvie's
    relation: per entry the least-squares constant of A(w) + (1/w) int K(t) sin(w t) dt
    over the grid, K from B (`retardation_functions`, ``tail`` exponents per entry).

    Capytaine's finite-depth A_inf (`salacia.hull.model.box_added_mass_infinity`) comes from a
    Prony approximation of the Green function and scatters by ~1 % between its random
    seeds; this value is the one the Cummins model's inertia must have for its frequency
    response to equal the BEM's (docs/hull-bem.md compares the two).
    """
    omega = _check_grid("omega", omega, "rad/s", allow_zero_start=False)
    added_mass = _check_matrices("added_mass", added_mass, omega.size, "kg")
    damping = _check_matrices("damping", damping, omega.size, "N s/m")
    # K linear between samples in Ogilvie's integral: 40 samples per half period of w_max
    dt = math.pi / (40.0 * omega[-1]) if dt is None else dt
    t = np.arange(0.0, t_max + 0.5 * dt, dt)
    b_cols = damping.reshape(omega.size, 36)
    k = _retardation_columns(omega, b_cols, t, _pair_tails(omega, b_cols, tail))
    memory = ogilvie_added_mass(omega, t, k.reshape(t.size, 6, 6), np.zeros((6, 6)))
    return np.mean(added_mass - memory, axis=0)


def ogilvie_added_mass(omega, t, kernel, added_mass_inf):
    """Added mass A(w) (n_w, 6, 6) [kg, kg m, kg m^2] from K(t) by Ogilvie's relation (eq. 18).

    ``A(w) = A_inf - (1/w) int_0^t_max K(t) sin(w t) dt`` with K (n_t, 6, 6) linear
    between the samples ``t`` (n_t,) [s] (increasing, from 0; uniform or not) and zero
    after t_max: the segment integrals are exact (Filon), so only the samples and the
    horizon limit the result.  ``omega`` (n_w,) [rad/s] > 0; ``added_mass_inf`` (6, 6).
    """
    omega = np.asarray(omega, dtype=float)
    if omega.ndim != 1 or omega.size < 1 or not np.all(np.isfinite(omega)) or np.any(omega <= 0.0):
        raise ValueError(f"omega: expected a 1-D array of finite frequencies > 0 rad/s, got {omega!r}")
    t = _check_grid("t", t, "s", allow_zero_start=True)
    if t[0] != 0.0:
        raise ValueError(f"t[0] = {t[0]!r} s: the memory integral starts at t = 0")
    kernel = _check_matrices("kernel", kernel, t.size, "N/m/s")
    a_inf = _check_matrix("added_mass_inf", added_mass_inf, "kg")
    w = _filon_weights(t, omega, "sin")
    return a_inf[None] - ((w @ kernel.reshape(t.size, 36)) / omega[:, None]).reshape(omega.size, 6, 6)


# --------------------------------------------------------------------------- realisation


def _modal_block(poles, residues):
    """Real modal realisation (a, b, c) of sum_k r_k/(s - p_k) over ``poles`` given as the
    real ones and one of each complex pair (Im > 0); residues likewise."""
    n = sum(1 if p.imag == 0.0 else 2 for p in poles)
    a, b, c = np.zeros((n, n)), np.zeros(n), np.zeros(n)
    k = 0
    for p, r in zip(poles, residues):
        if p.imag == 0.0:
            a[k, k], b[k], c[k] = p.real, 1.0, r.real
            k += 1
        else:  # r/(s-p) + conj: c (sI - a)^-1 b = 2 (Re r (s - Re p) - Im r Im p) / |s - p|^2
            a[k:k + 2, k:k + 2] = [[p.real, p.imag], [-p.imag, p.real]]
            b[k] = 2.0
            c[k:k + 2] = r.real, r.imag
            k += 2
    return a, b, c


def _block_kernel(a, b, c, t):
    """Impulse response c e^{a t} b (n_t,) of one small block (distinct eigenvalues)."""
    lam, v = np.linalg.eig(a)
    left = c @ v
    right = np.linalg.solve(v, b)
    return np.real(np.exp(np.outer(t, lam)) @ (left * right))


def _block_response(a, b, c, omega):
    """c (iw I - a)^-1 b (n_w,) complex of one small block at ``omega`` (n_w,) [rad/s]."""
    rhs = np.broadcast_to(b, (omega.size, b.size))[..., None]
    return np.linalg.solve(1j * omega[:, None, None] * np.eye(a.shape[0]) - a, rhs)[..., 0] @ c


@dataclass(frozen=True)
class RadiationRealisation:
    """Stacked state-space radiation memory: ``x' = a x + b v``, ``mu = c x``.

    a (n_r, n_r) [1/s] block diagonal, b (n_r, 6) [-], c (6, n_r) [N/m/s, N/s, N m/s per
    state unit]; ``v`` the hull velocity (6,) [m/s, rad/s], ``mu`` the memory force (6,).
    One block per group of coupled DOFs (``groups``: a lone DOF, or e.g. sway-roll
    (1, 3)), in that order: the group's m x m K(s) with common poles, realised as m
    copies of one modal system of the group's order, copy q fed by v of the group's q-th
    DOF and read by every output of the group (``m x order`` states).
    ``pairs``: the retained elements (i, j), i <= j (K_ji = K_ij); ``orders`` per pair (its
    group's); ``r2_kernel``: R^2 of the element's K(t) against the BEM-derived K(t) on
    the fit's time grid [0, t_max]; ``r2_damping``: of Re K(iw) against the BEM B(w) on
    the BEM grid (symmetrised for i != j).
    """

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    pairs: tuple
    orders: tuple
    r2_kernel: tuple
    r2_damping: tuple
    t_max: float
    groups: tuple = ()

    @property
    def n_states(self) -> int:
        return int(self.a.shape[0])

    def _group_orders(self):
        order_of = {dof: n for (i, j), n in zip(self.pairs, self.orders) for dof in (i, j)}
        return [order_of[g[0]] for g in self.groups]

    def _blocks(self):
        """(state slice, radiating j, influenced DOFs) of every input copy of every group."""
        k = 0
        for group, n in zip(self.groups, self._group_orders()):
            for j in group:
                yield slice(k, k + n), j, group
                k += n

    @property
    def state_blocks(self) -> np.ndarray:
        """(n_r, 2) int64: ``[start, end)`` of the diagonal block of ``a`` each state belongs
        to (`realisation_derivative`)."""
        out = np.empty((self.n_states, 2), dtype=np.int64)
        for sl, _, _ in self._blocks():
            out[sl] = (sl.start, sl.stop)
        return out

    def kernel(self, t) -> np.ndarray:
        """Impulse responses K(t) (n_t, 6, 6) of the realisation at times ``t`` (n_t,) [s]."""
        t = np.asarray(t, dtype=float)
        out = np.zeros((t.size, 6, 6))
        for sl, j, outs in self._blocks():
            for i in outs:
                if np.any(self.c[i, sl]):
                    out[:, i, j] += _block_kernel(self.a[sl, sl], self.b[sl, j], self.c[i, sl], t)
        return out

    def frequency_response(self, omega) -> np.ndarray:
        """K(iw) = c (iw I - a)^-1 b, complex (n_w, 6, 6), at ``omega`` (n_w,) [rad/s]."""
        omega = np.asarray(omega, dtype=float)
        out = np.zeros((omega.size, 6, 6), dtype=complex)
        for sl, j, outs in self._blocks():
            for i in outs:
                if np.any(self.c[i, sl]):
                    out[:, i, j] += _block_response(self.a[sl, sl], self.b[sl, j], self.c[i, sl], omega)
        return out

    def damping(self, omega) -> np.ndarray:
        """Radiation damping Re K(iw) (n_w, 6, 6) [N s/m, N s, N m s] of the realisation."""
        return self.frequency_response(omega).real

    def added_mass(self, omega, added_mass_inf) -> np.ndarray:
        """Added mass A_inf + Im K(iw)/w (n_w, 6, 6) [kg, kg m, kg m^2]; ``omega`` > 0."""
        omega = np.asarray(omega, dtype=float)
        k_iw = self.frequency_response(omega)
        return np.asarray(added_mass_inf, dtype=float)[None] + k_iw.imag / omega[:, None, None]

    def report(self) -> str:
        lines = [f"radiation memory: {len(self.groups)} blocks, {len(self.pairs)} pairs, {self.n_states} states, "
                 f"t_max = {self.t_max:.1f} s"]
        for group, n in zip(self.groups, self._group_orders()):
            names = "-".join(DOF_NAMES[g] for g in group)
            lines.append(f"  block {names} {group}: order {n:2d}, {len(group)} input(s), {n * len(group)} states")
            for (i, j), rk, rb in zip(self.pairs, self.r2_kernel, self.r2_damping):
                if i in group:
                    name = DOF_NAMES[i] if i == j else f"{DOF_NAMES[i]}-{DOF_NAMES[j]}"
                    lines.append(f"    ({i}, {j}) {name:<16} order {n:2d}   R2 K(t) {rk:.5f}   R2 B(w) {rb:.5f}")
        return "\n".join(lines)


@_jitable
def realisation_derivative(a, block, b, x, v):
    """x' = a x + b v (n_r,) of a stacked realisation whose ``a`` is block diagonal: row i's
    entries lie in columns ``block[i, 0]:block[i, 1]`` (`RadiationRealisation.state_blocks`),
    so the product costs the blocks' size, not n_r^2; ``v`` (6,) hull velocity."""
    n = x.shape[0]
    out = b @ v
    for i in range(n):
        acc = 0.0
        for j in range(block[i, 0], block[i, 1]):
            acc += a[i, j] * x[j]
        out[i] += acc
    return out


# --------------------------------------------------------------------------- fit


def _r2(fit, ref):
    ss_tot = np.sum((ref - ref.mean()) ** 2)
    return float(1.0 - np.sum((fit - ref) ** 2) / ss_tot) if ss_tot > 0.0 else float("nan")


def _basis(s, poles):
    """Real partial-fraction basis (n_s, n): 1/(s-p) per real pole; 1/(s-p) + 1/(s-p*) and
    i/(s-p) - i/(s-p*) per complex pair (Gustavsen & Semlyen 1999, eq. A.3)."""
    cols = []
    for p in poles:
        if p.imag == 0.0:
            cols.append(1.0 / (s - p.real))
        else:
            cols += [1.0 / (s - p) + 1.0 / (s - p.conjugate()), 1j / (s - p) - 1j / (s - p.conjugate())]
    return np.stack(cols, axis=1)


def _split(poles):
    """Real poles and the Im > 0 member of each pair, stable (reflected: Re p -> -|Re p|)."""
    out = []
    tol = 1e-9 * max(1.0, float(np.max(np.abs(poles))))
    for p in poles:
        p = complex(-abs(p.real) if p.real != 0.0 else -tol, p.imag)
        if abs(p.imag) <= tol:
            out.append(complex(p.real, 0.0))
        elif p.imag > 0.0:
            out.append(p)
    return np.array(out)


def _residues(poles, coef):
    """Complex residues (one per real pole / complex pair) from real-basis coefficients."""
    residues, k = [], 0
    for p in poles:
        if p.imag == 0.0:
            residues.append(complex(coef[k], 0.0))
            k += 1
        else:
            residues.append(complex(coef[k], coef[k + 1]))
            k += 2
    return np.array(residues)


def _relocate_poles(s, f, weight, order, omega_band):
    """Common poles of all columns of ``f`` (n_s, n_e): matrix vector fitting, one sigma(s)
    for every element (Gustavsen & Semlyen 1999, sec. 3), relaxed (sigma's constant free,
    Gustavsen 2006) for noisy data, unstable zeros reflected; of the iterates the poles
    whose residue fit leaves the smallest weighted misfit."""
    n_pairs, n_real = divmod(order, 2)
    n_e = f.shape[1]
    best = (np.inf, None)
    for spacing in VF_STARTS:
        beta = spacing(omega_band[0], omega_band[1], n_pairs + 2)[1:-1] if n_pairs else np.array([])
        start = [complex(-0.01 * bk, bk) for bk in beta]
        start += [complex(-0.5 * (omega_band[0] + omega_band[1]), 0.0)] * n_real
        best = min(best, _relocate_from(s, f, weight, order, np.array(start)), key=lambda r: r[0])
    return best[1]


def _relocate_from(s, f, weight, order, poles):
    """`_relocate_poles` from the starting ``poles``: (weighted misfit, poles)."""
    n_e = f.shape[1]
    # each element's rows by its weighted norm: every element's R^2 counts alike
    weight = weight[:, None] / np.linalg.norm(f * weight[:, None], axis=0)[None, :]
    fw = f * weight
    best = (np.inf, poles)
    for _ in range(VF_ITERATIONS):
        phi = _basis(s, poles)
        # unknowns: residues per element (order each), then sigma's (order) and constant
        m = np.zeros((n_e, s.size, order * (n_e + 1) + 1), dtype=complex)
        for e in range(n_e):
            m[e, :, e * order:(e + 1) * order] = phi * weight[:, [e]]
            m[e, :, n_e * order:-1] = -fw[:, [e]] * phi
            m[e, :, -1] = -fw[:, e]
        m = m.reshape(n_e * s.size, -1)
        # relaxation: Re sum_s sigma(s) = n_s (Gustavsen 2006, eq. 8), scaled like the data rows
        relax = np.zeros(m.shape[1])
        relax[n_e * order:-1], relax[-1] = np.sum(phi.real, axis=0), s.size
        relax *= math.sqrt(n_e) / s.size
        x = np.linalg.lstsq(np.vstack([m.real, m.imag, relax]),
                            np.concatenate([np.zeros(2 * m.shape[0]), [math.sqrt(n_e)]]), rcond=None)[0]
        d_sigma = x[-1] if abs(x[-1]) > 1e-8 else 1.0
        a, bvec, _ = _modal_block(poles, np.zeros(poles.size, dtype=complex))
        new = _split(np.linalg.eigvals(a - np.outer(bvec, x[n_e * order:-1] / d_sigma)))  # zeros of sigma
        # the elements' weights differ by a factor only: one least squares for all of them
        phi = _basis(s, new) * weight[:, [0]]
        g = fw * (weight[:, [0]] / weight)
        res = np.linalg.lstsq(np.vstack([phi.real, phi.imag]), np.vstack([g.real, g.imag]), rcond=None)[1]
        misfit = float(np.sum(res * (weight[0] / weight[0, 0]) ** 2)) if res.size else 0.0
        if misfit < best[0]:
            best = (misfit, new)
        converged = (new.size == poles.size
                     and np.allclose(np.sort_complex(new), np.sort_complex(poles), rtol=1e-8, atol=1e-12))
        poles = new
        if converged:
            break
    return best


def _check_frequencies(poles, omega_max):
    """Passivity check grid [rad/s]: dense on 0-`PASSIVITY_SPAN` w_max, sparse to
    `PASSIVITY_FAR` w_max (Re K ~ -K'(0)/w^2 there), and the poles' frequencies (where
    a lightly damped pole would hide between grid points)."""
    w = np.concatenate((np.linspace(0.0, PASSIVITY_SPAN * omega_max, PASSIVITY_POINTS),
                        np.geomspace(PASSIVITY_SPAN * omega_max, PASSIVITY_FAR * omega_max, PASSIVITY_POINTS // 20)))
    return np.union1d(w, np.abs(poles.imag))


def _damping_matrices(re_basis, coef, elements, m):
    """Re K(iw) (n_w, m, m) of the group from the real parts of the basis (n_w, n) and the
    coefficients (n_e, n) of its ``elements`` (local (p, q), p <= q)."""
    out = np.zeros((re_basis.shape[0], m, m))
    for (p, q), x in zip(elements, coef):
        out[:, p, q] = out[:, q, p] = re_basis @ x
    return out


def _fit_group(s, f, weight, order, omega_band, elements, m, k0=None):
    """Common poles and coefficients (n_e, n) [scaled] of the group's elements, with K(0) = 0
    and Re K(iw) positive semi-definite on the check grid (to `PASSIVITY_TOLERANCE`).

    ``f`` (n_s, n_e): scaled K_pq(iw) of the ``elements`` (local (p, q), p <= q) of the
    m x m group, scaled by D = diag(max B_ii)^-1/2 on both sides.  The unconstrained
    least squares of the residues with the poles fixed breaks a near rank-1 damping block
    (sway-roll: det/(B22 B44) ~ 0.01) and leaves ~1 % of the peak negative where a
    diagonal B is small; then the residues are perturbed minimally in the fit's own
    weighted norm (Gustavsen & Semlyen 2001, "Enforcing passivity ... by residue
    perturbation"), linearised as cutting planes u' Re K(iw_k) u >= 0 at the violating
    frequencies w_k, u_k the eigenvector of the smallest eigenvalue there (exact for the
    Rayleigh quotient, so the constraint set only tightens), iterated.
    """
    poles = _relocate_poles(s, f, weight, order, omega_band)
    n_e = f.shape[1]
    phi = _basis(s, poles)
    phi0 = _basis(np.array([0.0 + 0.0j]), poles).real
    markov = _modal_block(poles, np.zeros(poles.size, dtype=complex))[1]  # K(t = 0+) = sum of coef x b
    n_rows = 2 * s.size + 2
    lhs = np.zeros((n_e * n_rows, n_e * order))
    rhs = np.zeros(n_e * n_rows)
    for e in range(n_e):
        w_e = weight / np.linalg.norm(f[:, e] * weight)  # every element's R^2 alike
        rows = slice(e * n_rows, (e + 1) * n_rows)
        # K(0) = 0 as a heavily weighted row; K(t = 0+) toward the reference's
        g0 = 0.0 if k0 is None else KERNEL0_WEIGHT / abs(k0[e])
        lhs[rows, e * order:(e + 1) * order] = np.vstack([(phi * w_e[:, None]).real, (phi * w_e[:, None]).imag,
                                                          phi0 * (1e3 * w_e.max()), markov * g0])
        rhs[rows] = np.concatenate([(f[:, e] * w_e).real, (f[:, e] * w_e).imag, [0.0],
                                    [0.0 if k0 is None else k0[e] * g0]])
    coef0 = np.linalg.lstsq(lhs, rhs, rcond=None)[0]
    w_check = _check_frequencies(poles, omega_band[1])
    re_basis = _basis(1j * w_check, poles).real
    coef, cuts = coef0, []
    for _ in range(PASSIVITY_ITERATIONS):
        lam, vec = np.linalg.eigh(_damping_matrices(re_basis, coef.reshape(n_e, order), elements, m))
        low = lam[:, 0]
        if low.min() >= -PASSIVITY_MARGIN * PASSIVITY_TOLERANCE:  # a margin below the order's acceptance
            break
        # cuts at the violating local minima of the smallest eigenvalue
        dip = (low < 0.0) & (low <= np.r_[np.inf, low[:-1]]) & (low <= np.r_[low[1:], np.inf])
        for k in np.flatnonzero(dip):
            u = vec[k, :, 0]
            row = np.zeros((n_e, order))
            for e, (p, q) in enumerate(elements):
                row[e] = (u[p] * u[p] if p == q else 2.0 * u[p] * u[q]) * re_basis[k]
            cuts.append(row.reshape(-1))
        g = np.array(cuts)
        from scipy.optimize import minimize

        # min |lhs (x - x0)|^2 = the fit's misfit less its (constant) optimum: minimal perturbation
        norm = float(np.sum((lhs @ coef0) ** 2))
        res = minimize(lambda x: float(np.sum((lhs @ (x - coef0)) ** 2)) / norm, coef,
                       jac=lambda x: 2.0 * lhs.T @ (lhs @ (x - coef0)) / norm, method="SLSQP",
                       constraints=[{"type": "ineq", "fun": lambda x: g @ x, "jac": lambda x: g}],
                       options={"maxiter": 300, "ftol": 1e-15})
        coef = res.x
    return poles, coef.reshape(n_e, order)


def _min_eigenvalue(blocks, omega_max, poles):
    """min over the check grid of the smallest eigenvalue of Re K(iw) (scaled) of a group
    given as the realisations (a, b, c) of its elements, a (n, n) [m, m] matrix of them."""
    w = _check_frequencies(poles, omega_max)
    m = len(blocks)
    re = np.zeros((w.size, m, m))
    for p in range(m):
        for q in range(m):
            if blocks[p][q] is not None:
                re[:, p, q] = _block_response(*blocks[p][q], w).real
    return float(np.linalg.eigvalsh(0.5 * (re + re.transpose(0, 2, 1))).min())


def _default_t_max(omega, b_pair, tails):
    """Where |K| stays below KERNEL_DECAY x max|K| (pairs (n_w, n_p) of B), capped."""
    dt = math.pi / (4.0 * omega[-1])
    t = np.arange(0.0, T_MAX_CAP + 0.5 * dt, dt)
    k = np.abs(_retardation_columns(omega, b_pair, t, tails))
    above = k > KERNEL_DECAY * k.max(axis=0)
    last = max(int(np.flatnonzero(above[:, p])[-1]) for p in range(b_pair.shape[1]))
    return float(min(T_MAX_CAP, t[min(last + 1, t.size - 1)]))


def _groups(pairs):
    """Connected components of the retained couplings: tuples of DOFs, by their first DOF."""
    parent = list(range(6))

    def root(k):
        while parent[k] != k:
            k = parent[k]
        return k

    for i, j in pairs:
        parent[root(j)] = root(i)
    dofs = sorted({i for i, _ in pairs})
    return tuple(tuple(d for d in dofs if root(d) == r) for r in sorted({root(d) for d in dofs}))


def fit_radiation(omega, added_mass, damping, added_mass_inf, *, max_order=10, r2_min=0.99,
                  t_max=None, dt=None, pair_threshold=0.01, tail="local", r2_goal=None) -> RadiationRealisation:
    """State-space radiation memory identified from BEM A(w), B(w) and A_inf (Perez & Fossen 2009).

    Parameters
    ----------
    omega : (n_w,) array
        Strictly increasing BEM frequencies [rad/s] > 0.
    added_mass, damping : (n_w, 6, 6) arrays
        A(w) [kg, kg m, kg m^2] and B(w) [N s/m, N s, N m s], ``[influenced, radiating]``.
    added_mass_inf : (6, 6) array
        A_inf [kg, kg m, kg m^2].
    max_order : int
        Highest order tried per group of coupled DOFs.
    r2_min : float
        Required R^2 of every element's K(t) on [0, t_max] and Re K(iw) on the BEM grid.
    t_max, dt : float, optional
        Time grid of the K(t) check [s]: default t_max where |K| stays below 1e-3 of its
        maximum (cap 60 s), dt = pi / (4 w_max).
    pair_threshold : float
        Pair (i, j) kept when max|B_ij| >= pair_threshold sqrt(max|B_ii| max|B_jj|).
    tail : "local", float or None
        The reference K(t) of the R^2 check continues B above the grid as
        ``B(w_max) (w_max/w)^p`` (`retardation_functions`): p per pair from the slope of
        its last points (`local_tail_exponent`, "local"), or the given p; None: truncated at
        w_max, whose ripple no low-order system follows where B(w_max) is not small.

    The retained pairs join the DOFs into groups (connected components: the box's
    surge-pitch and sway-roll, heave and yaw alone); each group is fitted jointly with
    one pole set (`_fit_group`), its Re K(iw) positive semi-definite, and takes the
    smallest order at which every element reaches ``r2_min``; orders whose fit misses
    passivity are skipped.  ValueError naming the worst pair and its best R^2 if none
    <= max_order does.
    """
    omega = _check_grid("omega", omega, "rad/s", allow_zero_start=False)
    n_w = omega.size
    added_mass = _check_matrices("added_mass", added_mass, n_w, "kg")
    damping = _check_matrices("damping", damping, n_w, "N s/m")
    a_inf = _check_matrix("added_mass_inf", added_mass_inf, "kg")
    if not (isinstance(max_order, (int, np.integer)) and max_order >= 1):
        raise ValueError(f"max_order = {max_order!r}: allowed integers >= 1")
    if not (0.0 < r2_min <= 1.0):
        raise ValueError(f"r2_min = {r2_min!r}: allowed (0, 1]")
    if tail not in (None, "local") and not (isinstance(tail, (int, float)) and math.isfinite(tail) and tail > 1.0):
        raise ValueError(f"tail = {tail!r}: allowed 'local', (1, inf) or None")
    if not (pair_threshold >= 0.0 and math.isfinite(pair_threshold)):
        raise ValueError(f"pair_threshold = {pair_threshold!r}: allowed [0, inf)")

    # symmetric parts: K_ij = K_ji at zero speed, the BEM's asymmetry is mesh error
    b_sym = 0.5 * (damping + damping.transpose(0, 2, 1))
    h_sym = b_sym + 1j * omega[:, None, None] * (0.5 * (added_mass + added_mass.transpose(0, 2, 1))
                                                 - 0.5 * (a_inf + a_inf.T)[None])
    b_max = np.abs(b_sym).max(axis=0)
    pairs = [(i, j) for i in range(6) for j in range(i, 6)
             if b_max[i, i] > 0.0 and b_max[j, j] > 0.0
             and b_max[i, j] >= pair_threshold * math.sqrt(b_max[i, i] * b_max[j, j])]
    if not pairs:
        raise ValueError("no radiation damping: every diagonal B_ii(w) is zero")
    b_pairs = np.stack([b_sym[:, i, j] for i, j in pairs], axis=1)
    tails = _pair_tails(omega, b_pairs, tail)

    if dt is None:
        dt = math.pi / (4.0 * omega[-1])
    if t_max is None:
        t_max = _default_t_max(omega, b_pairs, tails)
    if not (dt > 0.0 and t_max > dt and math.isfinite(t_max)):
        raise ValueError(f"t_max = {t_max!r} s, dt = {dt!r} s: need 0 < dt < t_max < inf")
    t = np.arange(0.0, t_max + 0.5 * dt, dt)
    k_pairs = _retardation_columns(omega, b_pairs, t, tails)

    # fit frequencies: the BEM grid (B and A: Perez & Fossen 2009) and, with a tail, points
    # above it whose target is the Fourier transform of the reference kernel
    # (Re: the tail B, Im: -int K_ref sin(w t) dt); weights sqrt(dw)/w: the error of
    # Im K(iw)/w = A(w) - A_inf counts alike at every frequency (unweighted, the fit's
    # added mass drifts by 5-7 % in sway below 0.5 rad/s, where the moored hull's
    # inertia sets its response: 3.7 % off the RAO at T = 12.5 s)
    if tail is None:
        w_fit = omega
    else:
        w_fit = np.concatenate((omega, omega[-1] * TAIL_FIT_RATIO ** np.arange(1, TAIL_FIT_POINTS + 1)))
    weight = np.sqrt(np.gradient(w_fit)) / w_fit
    s = 1j * w_fit
    band = (omega[0], omega[-1])
    targets = []
    if tail is not None:
        w_tail = w_fit[n_w:]
        sines = _filon_weights(t, w_tail, "sin") @ k_pairs  # (n_tail, n_pairs)
    for p, (i, j) in enumerate(pairs):
        f = h_sym[:, i, j]
        if tail is not None:
            f = np.concatenate((f, b_sym[-1, i, j] * (omega[-1] / w_tail) ** tails[p] - 1j * sines[:, p]))
        targets.append(f)
    d = 1.0 / np.sqrt(np.where(np.diag(b_max) > 0.0, np.diag(b_max), 1.0))  # D: passivity, weights without units

    # orders are raised past r2_min toward r2_goal: R^2 0.995 leaves ~2 % of K(iw) off at
    # single frequencies, 1.4-1.9 % off the regular-wave yaw response at T = 5-15 s
    r2_goal = max(r2_min, 1.0 - R2_GOAL_FACTOR * (1.0 - r2_min)) if r2_goal is None else r2_goal
    groups = _groups(pairs)
    order_of, r2_of, blocks = {}, {}, []
    for group in groups:
        m = len(group)
        members = [p for p, (i, j) in enumerate(pairs) if i in group]
        elements = [(group.index(pairs[p][0]), group.index(pairs[p][1])) for p in members]
        f = np.stack([targets[p] * d[pairs[p][0]] * d[pairs[p][1]] for p in members], axis=1)
        best = None
        for order in range(1, max_order + 1):
            k0 = np.array([k_pairs[0, p] * d[pairs[p][0]] * d[pairs[p][1]] for p in members])
            poles, coef = _fit_group(s, f, weight, order, band, elements, m, k0)
            per = {}
            for p, x in zip(members, coef):
                i, j = pairs[p]
                a, b, c = _modal_block(poles, _residues(poles, x / (d[i] * d[j])))
                r2 = (_r2(_block_kernel(a, b, c, t), k_pairs[:, p]),
                      _r2(_block_response(a, b, c, omega).real, b_sym[:, i, j]))
                per[p] = ((a, b, c), r2)
            scaled = [[None] * m for _ in range(m)]
            for (pl, ql), x in zip(elements, coef):
                scaled[pl][ql] = scaled[ql][pl] = _modal_block(poles, _residues(poles, x))
            if _min_eigenvalue(scaled, band[1], poles) < -PASSIVITY_TOLERANCE:
                continue  # a fit that feeds energy into the group's motion is not acceptable
            worst = min(min(r2) for _, r2 in per.values())
            if best is None or worst > best[1]:
                best = (per, worst, order)
            if worst >= r2_goal:
                break
        if best is None:
            raise ValueError(f"group {group}: no passive fit of order <= {max_order}")
        per, worst, order = best
        if worst < r2_min:
            p = min(per, key=lambda q: min(per[q][1]))
            i, j = pairs[p]
            raise ValueError(f"pair ({i}, {j}) {DOF_NAMES[i]}-{DOF_NAMES[j]}: no fit of order <= {max_order} "
                             f"reaches R2 >= {r2_min}; best order {order}: R2 K(t) = {per[p][1][0]:.4f}, "
                             f"R2 B(w) = {per[p][1][1]:.4f}")
        for p in members:
            order_of[p], r2_of[p] = order, per[p][1]
            LOG.info("radiation pair (%d, %d): order %d, R2 K %.5f, B %.5f", *pairs[p], order, *per[p][1])
        (a, b, _), _ = per[members[0]]
        blocks.append((group, (a, b), {pairs[p]: per[p][0][2] for p in members}))

    # stacking: per group, one copy of the modal system per input DOF j, read by every i
    n_r = sum(len(group) * a.shape[0] for group, (a, _), _ in blocks)
    a_st, b_st, c_st = np.zeros((n_r, n_r)), np.zeros((n_r, 6)), np.zeros((6, n_r))
    k = 0
    for group, (a, b), outputs in blocks:
        for j in group:
            sl = slice(k, k + a.shape[0])
            a_st[sl, sl], b_st[sl, j] = a, b
            for i in group:
                if (min(i, j), max(i, j)) in outputs:
                    c_st[i, sl] = outputs[min(i, j), max(i, j)]
            k += a.shape[0]
    for arr in (a_st, b_st, c_st):
        arr.setflags(write=False)
    return RadiationRealisation(a_st, b_st, c_st, tuple(pairs), tuple(order_of[p] for p in range(len(pairs))),
                                tuple(r2_of[p][0] for p in range(len(pairs))),
                                tuple(r2_of[p][1] for p in range(len(pairs))), float(t[-1]), groups)
