"""Sea model: a regular oblique Airy wave (thesis 3.5.2.2, 5.2.1; docs/theory/sea.md) and an
irregular sea, the linear superposition of many such waves drawn from a spectrum
(JONSWAP/Pierson-Moskowitz of DNV-RP-C205 §3.5.5, or a user's S(omega) table);
docs/sea-states.md.

Coordinates are global (docs/architecture.md): origin on the seabed, ``z`` up, so
the still-water level is at ``z = d``.  The thesis writes the potential with ``z``
measured from the still-water level; ``z_thesis = z - d`` turns one into the other,
and ``cosh(K (d + z_thesis)) = cosh(K z)``.

Potential, eq. 3.9 (``A = H/2``)::

    phi = (omega A / K) cosh(K z) / sinh(K d) cos(theta)
    theta = omega t - K x cos(psi_h) - K y sin(psi_h) + alpha_h

so the wave travels *towards* ``psi_h`` (measured from the x axis towards y) and
``alpha_h`` is the phase of the potential at the origin at ``t = 0``.  With
``u = grad phi`` (eq. 3.11) and the linear Bernoulli pressure ``p = -rho dphi/dt``
it follows that::

    eta = -(1/g) dphi/dt |_(z=d) = A sin(theta)      (zero up-crossing at theta = 0)
    p_dyn = rho g A cosh(K z)/cosh(K d) sin(theta)

The irregular sea (`IrregularSea`) sums components i with the same conventions::

    eta = sum_i a_i sin(omega_i t - k_i (x cos psi_i + y sin psi_i) + phi_i)

so one component with ``phi_i = alpha_h`` is the regular wave exactly.

All kernels (functions ending in ``_kernel``) take plain NumPy arrays and floats,
contain no Python loops, dataclasses or exceptions, and compile unchanged with
``numba.njit``.  The regular-wave kernels broadcast over points and times; the
irregular-sea kernels take one point and one time and are vectorised over the
components (for compiled callers such as Morison loads, which loop over nodes).
`SeaState` and `IrregularSea` are the convenience wrappers.
"""

from __future__ import annotations

import functools
import logging
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from salacia.jit import jitable

__all__ = [
    "SeaState",
    "wave_number",
    "wave_number_kernel",
    "group_velocity",
    "airy_potential_kernel",
    "airy_elevation_kernel",
    "airy_velocity_kernel",
    "airy_acceleration_kernel",
    "airy_dynamic_pressure_kernel",
    "IrregularSea",
    "sea_state_description",
    "SeaDiscretisationWarning",
    "pierson_moskowitz",
    "jonswap",
    "dnv_peak_enhancement",
    "cos2s_spreading",
    "read_spectrum_file",
    "resolve_spectrum_path",
    "realised_spectrum",
    "significant_wave_height",
    "irregular_potential_kernel",
    "irregular_elevation_kernel",
    "irregular_velocity_kernel",
    "irregular_acceleration_kernel",
    "irregular_dynamic_pressure_kernel",
    "MICHE_STEEPNESS",
    "DEPTH_LIMITED_BREAKING_RATIO",
    "breaking_wave_height",
    "sea_state_steepness_limit",
]

LOG = logging.getLogger(__name__)

_N_NEWTON = 8  # Newton steps on x tanh x = y after Guo's start: quadratic, 3-4 suffice


# --------------------------------------------------------------------------- dispersion


def wave_number_kernel(omega, depth, g):
    """Wave number K [1/m] solving omega^2 = g K tanh(K d) (eq. 3.10), vectorised.

    Parameters
    ----------
    omega : ndarray
        Angular frequencies [rad/s], > 0.
    depth, g : float
        Water depth d [m] > 0 and gravity [m/s^2] > 0.

    Notes
    -----
    Solves x tanh(x) = y, x = K d, y = omega^2 d / g, by Newton's method from Guo's
    (2002) explicit approximation x0 = y (1 - exp(-y^(5/4)))^(-2/5), which is within
    0.75 % everywhere; a fixed number of steps makes the kernel branch-free.  For
    y > 30, tanh x = 1 in double precision and x = y is exact.
    """
    y = omega * omega * depth / g
    x = y * (-np.expm1(-(y ** 1.25))) ** (-0.4)
    for _ in range(_N_NEWTON):
        t = np.tanh(x)
        f = x * t - y
        fp = t + x * (1.0 - t * t)
        x = x - f / fp
    return x / depth


def wave_number(omega, depth, g=9.81):
    """Wave number K [1/m] of angular frequency ``omega`` [rad/s] in depth ``depth`` [m].

    Scalar in, float out; array in, array out.  Raises ValueError for omega <= 0,
    depth <= 0 or g <= 0.
    """
    omega_arr = np.asarray(omega, dtype=float)
    if not np.all(np.isfinite(omega_arr)) or np.any(omega_arr <= 0.0):
        raise ValueError(f"omega = {omega!r} rad/s: allowed (0, inf)")
    if not (math.isfinite(depth) and depth > 0.0):
        raise ValueError(f"depth = {depth!r} m: allowed (0, inf)")
    if not (math.isfinite(g) and g > 0.0):
        raise ValueError(f"g = {g!r} m/s^2: allowed (0, inf)")
    k = wave_number_kernel(np.atleast_1d(omega_arr), float(depth), float(g))
    return float(k[0]) if omega_arr.ndim == 0 else k.reshape(omega_arr.shape)


def group_velocity(omega, depth, g=9.81):
    """Group velocity C_g = (omega/K)/2 (1 + 2Kd/sinh 2Kd) [m/s] of linear waves."""
    k = np.asarray(wave_number(omega, depth, g))
    kd2 = 2.0 * k * depth
    # 2Kd/sinh(2Kd) written with exp so deep water does not overflow
    ratio = np.where(kd2 < 700.0, kd2 / np.sinh(np.minimum(kd2, 700.0)), 0.0)
    c_g = 0.5 * np.asarray(omega) / k * (1.0 + ratio)
    return float(c_g) if np.ndim(c_g) == 0 else c_g


# --------------------------------------------------------------------------- breaking limits

#: Miche (1944) limiting steepness of a progressive wave of permanent form in depth d:
#: H/L <= 0.142 tanh(K d) (0.142 ≈ 1/7 in deep water, Stokes' limit)
MICHE_STEEPNESS = 0.142
#: depth-limited breaking of a wave of height H in depth d: H/d <= 0.78 (McCowan 1894,
#: the solitary wave; the shallow-water limit of the surf zone)
DEPTH_LIMITED_BREAKING_RATIO = 0.78


def breaking_wave_height(period, depth, g=9.81) -> float:
    """Highest wave [m] of ``period`` [s] in ``depth`` [m] that does not break: the smaller of
    the Miche limit 0.142 tanh(K d) L (L = 2π/K of the linear dispersion, eq. 3.10) and the
    depth limit 0.78 d."""
    k = float(wave_number(2.0 * math.pi / period, depth, g))
    return min(MICHE_STEEPNESS * math.tanh(k * depth) * 2.0 * math.pi / k, DEPTH_LIMITED_BREAKING_RATIO * depth)


def sea_state_steepness_limit(peak_period) -> float:
    """Limiting average steepness S_p = 2π Hs/(g Tp²) [-] of a sea state of peak period
    ``peak_period`` [s] (Hs over the deep-water wavelength at Tp): 1/15 for Tp <= 8 s, 1/25
    for Tp >= 15 s, linear between (DNV-RP-C205 §3.5.5, the steepness bound of the
    JONSWAP sea states)."""
    t = min(max((peak_period - 8.0) / 7.0, 0.0), 1.0)
    return 1.0 / 15.0 + t * (1.0 / 25.0 - 1.0 / 15.0)


# --------------------------------------------------------------------------- kernels


# The kernels below repeat two short expressions instead of calling helpers, so that
# numba.njit(kernel) compiles each of them on its own:
#   theta = omega t - K (x cos psi + y sin psi) + alpha                      (eq. 3.9)
#   cosh(K z)/sinh(K d) = (e^{K(z-d)} + e^{-K(z+d)}) / (1 - e^{-2Kd}), z from the seabed,
#   overflow-free for any K d (likewise sinh(K z)/sinh(K d) with a minus sign).


def airy_potential_kernel(x, y, z, t, amplitude, omega, k, depth, psi, alpha):
    """Velocity potential phi [m^2/s] of eq. 3.9 at points (x, y, z) [m] and times t [s].

    ``amplitude`` = H/2 [m], ``omega`` [rad/s], ``k`` [1/m] from `wave_number_kernel`,
    ``depth`` d [m], ``psi`` wave direction psi_h [rad], ``alpha`` phase alpha_h [rad];
    z from the seabed.  Arrays broadcast.
    """
    den = -np.expm1(-2.0 * k * depth)
    e1 = np.exp(k * (z - depth))
    e2 = np.exp(-k * (z + depth))
    theta = omega * t - k * (x * math.cos(psi) + y * math.sin(psi)) + alpha
    return omega * amplitude / k * (e1 + e2) / den * np.cos(theta)


def airy_elevation_kernel(x, y, t, amplitude, omega, k, psi, alpha):
    """Free-surface elevation eta = A sin(theta) [m] above the still-water level z = d."""
    return amplitude * np.sin(omega * t - k * (x * math.cos(psi) + y * math.sin(psi)) + alpha)


def airy_velocity_kernel(x, y, z, t, amplitude, omega, k, depth, psi, alpha):
    """Particle velocity (u_x, u_y, u_z) [m/s] = grad phi (eq. 3.11a-c)."""
    den = -np.expm1(-2.0 * k * depth)
    e1 = np.exp(k * (z - depth))
    e2 = np.exp(-k * (z + depth))
    theta = omega * t - k * (x * math.cos(psi) + y * math.sin(psi)) + alpha
    u_h = omega * amplitude * (e1 + e2) / den * np.sin(theta)
    return u_h * math.cos(psi), u_h * math.sin(psi), omega * amplitude * (e1 - e2) / den * np.cos(theta)


def airy_acceleration_kernel(x, y, z, t, amplitude, omega, k, depth, psi, alpha):
    """Local particle acceleration du/dt (a_x, a_y, a_z) [m/s^2] (linear theory)."""
    den = -np.expm1(-2.0 * k * depth)
    e1 = np.exp(k * (z - depth))
    e2 = np.exp(-k * (z + depth))
    theta = omega * t - k * (x * math.cos(psi) + y * math.sin(psi)) + alpha
    a_h = omega * omega * amplitude * (e1 + e2) / den * np.cos(theta)
    return (a_h * math.cos(psi), a_h * math.sin(psi),
            -omega * omega * amplitude * (e1 - e2) / den * np.sin(theta))


def airy_dynamic_pressure_kernel(x, y, z, t, amplitude, omega, k, depth, psi, alpha, rho, g):
    """Dynamic pressure p = -rho dphi/dt [Pa] (linear Bernoulli), excluding -rho g (z - d).

    Written as rho g A cosh(K z)/cosh(K d) sin(theta), equal to -rho dphi/dt through
    the dispersion relation (eq. 3.10).
    """
    e1 = np.exp(k * (z - depth))
    e2 = np.exp(-k * (z + depth))
    theta = omega * t - k * (x * math.cos(psi) + y * math.sin(psi)) + alpha
    return rho * g * amplitude * (e1 + e2) / (1.0 + np.exp(-2.0 * k * depth)) * np.sin(theta)


# --------------------------------------------------------------------------- wrapper


@dataclass(frozen=True)
class SeaState:
    """A regular oblique Airy wave in water of constant depth (thesis Table 5.1).

    Parameters
    ----------
    water_density : float
        rho_w [kg/m^3].
    water_depth : float
        d [m]; the still-water level is at global z = d.
    wave_height : float
        H [m], crest to trough (0: still water).
    wave_period : float
        T [s].
    wave_phase : float
        alpha_h [rad].
    wave_direction : float
        psi_h [rad], direction of propagation from the x axis towards y.
    gravity : float
        g [m/s^2].

    ``omega`` [rad/s], ``wave_number`` K [1/m] and ``wave_amplitude`` H/2 [m] are
    derived on construction.
    """

    water_density: float = 1025.0
    water_depth: float = 40.0
    wave_height: float = 2.5
    wave_period: float = 8.0
    wave_phase: float = 0.0
    wave_direction: float = math.radians(30.0)
    gravity: float = 9.81
    omega: float = field(init=False)
    wave_number: float = field(init=False)
    wave_amplitude: float = field(init=False)

    def __post_init__(self):
        checks = (("water_density", self.water_density, "kg/m^3", True),
                  ("water_depth", self.water_depth, "m", True),
                  ("wave_height", self.wave_height, "m", False),
                  ("wave_period", self.wave_period, "s", True),
                  ("gravity", self.gravity, "m/s^2", True))
        for name, value, unit, strict in checks:
            bad = not math.isfinite(value) or (value <= 0.0 if strict else value < 0.0)
            if bad:
                allowed = "(0, inf)" if strict else "[0, inf)"
                raise ValueError(f"SeaState.{name} = {value!r} {unit}: allowed {allowed}")
        for name in ("wave_phase", "wave_direction"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"SeaState.{name} = {getattr(self, name)!r} rad: must be finite")
        omega = 2.0 * math.pi / self.wave_period
        object.__setattr__(self, "omega", omega)
        object.__setattr__(self, "wave_number", wave_number(omega, self.water_depth, self.gravity))
        object.__setattr__(self, "wave_amplitude", 0.5 * self.wave_height)

    @classmethod
    def from_config(cls, cfg) -> "SeaState":
        """From ``cfg.sea`` (angles in degrees there); ``simulation.allowWaveOscillations
        = false`` gives still water (H = 0)."""
        sea = cfg.sea
        height = sea.wave_height if cfg.simulation.allow_wave_oscillations else 0.0
        return cls(water_density=sea.water_density, water_depth=sea.water_depth,
                   wave_height=height, wave_period=sea.wave_period,
                   wave_phase=math.radians(sea.wave_phase),
                   wave_direction=math.radians(sea.wave_direction), gravity=sea.gravity)

    @property
    def wavelength(self) -> float:
        """lambda = 2 pi / K [m]."""
        return 2.0 * math.pi / self.wave_number

    @property
    def group_velocity(self) -> float:
        """C_g [m/s]."""
        return group_velocity(self.omega, self.water_depth, self.gravity)

    def _args(self):
        return (self.wave_amplitude, self.omega, self.wave_number, self.water_depth,
                self.wave_direction, self.wave_phase)

    @staticmethod
    def _xyzt(points, t):
        p = np.asarray(points, dtype=float)
        if p.shape[-1:] != (3,):
            raise ValueError(f"points must have shape (..., 3), got {p.shape}")
        tt = np.asarray(t, dtype=float)
        x, y, z, tt = np.broadcast_arrays(p[..., 0], p[..., 1], p[..., 2], tt)
        return x, y, z, tt

    def potential(self, points, t):
        """phi [m^2/s] at ``points`` (..., 3) [m, global] and times ``t`` broadcast
        against ``points[..., 0]``; e.g. all points at all times:
        ``potential(points[None], t[:, None])`` -> (n_t, n_points)."""
        return airy_potential_kernel(*self._xyzt(points, t), *self._args())

    def elevation(self, xy, t):
        """Surface elevation eta [m] above z = d at horizontal points ``xy`` (..., 2)."""
        p = np.asarray(xy, dtype=float)
        if p.shape[-1:] != (2,):
            raise ValueError(f"xy must have shape (..., 2), got {p.shape}")
        x, y, tt = np.broadcast_arrays(p[..., 0], p[..., 1], np.asarray(t, dtype=float))
        a, w, k, _, psi, alpha = self._args()
        return airy_elevation_kernel(x, y, tt, a, w, k, psi, alpha)

    def velocity(self, points, t):
        """Particle velocity [m/s], shape (..., 3), broadcasting as in `potential`."""
        return np.stack(airy_velocity_kernel(*self._xyzt(points, t), *self._args()), axis=-1)

    def acceleration(self, points, t):
        """Local particle acceleration [m/s^2], shape (..., 3)."""
        return np.stack(airy_acceleration_kernel(*self._xyzt(points, t), *self._args()), axis=-1)

    def dynamic_pressure(self, points, t):
        """Dynamic pressure -rho dphi/dt [Pa] (hydrostatic part excluded)."""
        return airy_dynamic_pressure_kernel(*self._xyzt(points, t), *self._args(),
                                            self.water_density, self.gravity)


# =========================================================================== irregular sea
#
# Spectra: DNV-RP-C205 §3.5.5 (Pierson-Moskowitz and JONSWAP; paragraph numbers as in
# the 2010 edition); S(omega) is one-sided, in m^2 s/rad, with m0 = int S domega = Hs^2/16.


_SIGMA_BELOW_PEAK = 0.07  # DNV-RP-C205 §3.5.5: spectral width parameter for omega <= omega_p
_SIGMA_ABOVE_PEAK = 0.09  # ... and for omega > omega_p
_CHUNK_ELEMENTS = 1 << 16  # samples x components per block in the wrappers (512 kB arrays: cache-sized, 2x faster than 8 MB)


class SeaDiscretisationWarning(UserWarning):
    """A discretised irregular sea that may not represent its spectrum over the run:
    the record repeats within the duration, or the frequency band cuts off energy."""


def _check_positive(name, value, unit, strict=True):
    if not (math.isfinite(value) and (value > 0.0 if strict else value >= 0.0)):
        raise ValueError(f"{name} = {value!r} {unit}: allowed {'(0, inf)' if strict else '[0, inf)'}")


def dnv_peak_enhancement(hs, tp):
    """JONSWAP peak-enhancement factor gamma [-] from DNV-RP-C205 §3.5.5.5.

    ``hs`` Hs [m], ``tp`` Tp [s] (the rule is dimensional: Tp in s over sqrt(Hs in m))::

        gamma = 5                           for Tp/sqrt(Hs) <= 3.6
        gamma = exp(5.75 - 1.15 Tp/sqrt(Hs))  for 3.6 < Tp/sqrt(Hs) < 5
        gamma = 1                           for Tp/sqrt(Hs) >= 5

    ``hs = 0`` (no sea) gives 1.
    """
    _check_positive("hs", hs, "m", strict=False)
    _check_positive("tp", tp, "s")
    if hs == 0.0:
        return 1.0
    ratio = tp / math.sqrt(hs)
    if ratio <= 3.6:
        return 5.0
    if ratio >= 5.0:
        return 1.0
    return math.exp(5.75 - 1.15 * ratio)


def pierson_moskowitz(omega, hs, tp):
    """Pierson-Moskowitz spectrum S_PM(omega) [m^2 s/rad], DNV-RP-C205 §3.5.5.1::

        S_PM = 5/16 Hs^2 omega_p^4 omega^-5 exp(-5/4 (omega/omega_p)^-4),  omega_p = 2 pi/Tp

    ``omega`` [rad/s] (S = 0 for omega <= 0, the limit), ``hs`` Hs [m] >= 0, ``tp`` Tp
    [s] > 0.  int_0^inf S domega = Hs^2/16 exactly.  Scalar in, float out.
    """
    _check_positive("hs", hs, "m", strict=False)
    _check_positive("tp", tp, "s")
    w = np.asarray(omega, dtype=float)
    omega_p = 2.0 * math.pi / tp
    x = omega_p / np.where(w > 0.0, w, 1.0)  # omega_p/omega
    with np.errstate(over="ignore"):  # x^4 -> inf for omega -> 0: exp(-inf) = 0, the limit
        s = np.where(w > 0.0, 5.0 / 16.0 * hs * hs / omega_p * np.exp(5.0 * np.log(x) - 1.25 * x**4), 0.0)
    return float(s) if s.ndim == 0 else s


def _jonswap_shape(x, gamma):
    """gamma^r of DNV-RP-C205 §3.5.5.2 at x = omega/omega_p (sigma 0.07 below, 0.09 above)."""
    sigma = np.where(x <= 1.0, _SIGMA_BELOW_PEAK, _SIGMA_ABOVE_PEAK)
    return gamma ** np.exp(-0.5 * ((x - 1.0) / sigma) ** 2)


@functools.lru_cache(maxsize=256)
def _jonswap_exact_normaliser(gamma: float) -> float:
    """1 / int S_PM gamma^r domega * 16/Hs^2, a function of gamma only (x = omega/omega_p)."""
    if gamma == 1.0:
        return 1.0  # Pierson-Moskowitz is normalised analytically
    from scipy.integrate import quad

    def integrand(x):  # 16/Hs^2 * omega_p * S_PM gamma^r as a function of x = omega/omega_p
        return 5.0 * math.exp(-5.0 * math.log(x) - 1.25 / x**4) * float(_jonswap_shape(x, gamma))

    # below x = 0.2 the integrand is < exp(-781): nothing to integrate; the kink of sigma at x = 1
    lower = quad(integrand, 0.2, 1.0, epsabs=0.0, epsrel=1e-12, limit=200)[0]
    upper = quad(integrand, 1.0, math.inf, epsabs=0.0, epsrel=1e-12, limit=200)[0]
    return 1.0 / (lower + upper)


def jonswap(omega, hs, tp, gamma=None, normalisation="exact"):
    """JONSWAP spectrum S_J(omega) [m^2 s/rad] of DNV-RP-C205 §3.5.5.2::

        S_J = A S_PM(omega) gamma^exp(-(omega - omega_p)^2 / (2 sigma^2 omega_p^2))
        sigma = 0.07 (omega <= omega_p), 0.09 (omega > omega_p),  omega_p = 2 pi/Tp

    Parameters
    ----------
    omega : float or ndarray
        Angular frequency [rad/s] (S = 0 for omega <= 0).
    hs, tp : float
        Significant wave height Hs [m] >= 0 and peak period Tp [s] > 0.
    gamma : float, optional
        Peak-enhancement factor >= 1; None: the Tp/sqrt(Hs) rule of DNV-RP-C205 §3.5.5.5
        (`dnv_peak_enhancement`).  gamma = 1 is `pierson_moskowitz`.
    normalisation : {"exact", "dnv"}
        ``"exact"`` (default): A makes int_0^inf S domega = Hs^2/16 exactly (to 1e-12, by
        quadrature in omega/omega_p, once per gamma), so the record's 4 sigma is the Hs
        asked for at any gamma.  ``"dnv"``: DNV's A_gamma = 1 - 0.287 ln(gamma)
        (§3.5.5.4), whose m0 is within 0.33 % of Hs^2/16 for gamma <= 5 (-0.33 % at
        gamma = 1.5, +0.28 % at 4) but 1.75 % low at gamma = 7 (6.9 % at 10).  The shape
        is the same; only A differs.

    The peak is at omega_p exactly.  Scalar in, float out.
    """
    _check_positive("hs", hs, "m", strict=False)
    _check_positive("tp", tp, "s")
    g = dnv_peak_enhancement(hs, tp) if gamma is None else float(gamma)
    if not (math.isfinite(g) and g >= 1.0):
        raise ValueError(f"gamma = {gamma!r}: allowed [1, inf) or None (DNV-RP-C205 rule)")
    if normalisation == "exact":
        scale = _jonswap_exact_normaliser(g)
    elif normalisation == "dnv":
        scale = 1.0 - 0.287 * math.log(g)
        if scale <= 0.0:
            raise ValueError(f"gamma = {g!r}: DNV's A_gamma = 1 - 0.287 ln(gamma) <= 0; use normalisation='exact'")
    else:
        raise ValueError(f"normalisation = {normalisation!r}: allowed 'exact' or 'dnv'")
    w = np.asarray(omega, dtype=float)
    s = scale * np.asarray(pierson_moskowitz(w, hs, tp)) * _jonswap_shape(w * tp / (2.0 * math.pi), g)
    return float(s) if s.ndim == 0 else s


def cos2s_spreading(theta, s):
    """cos-2s directional spreading function D(theta) [1/rad] (Longuet-Higgins et al. 1963;
    DNV-RP-C205 §3.5.8 gives spreading functions of this family)::

        D = Gamma(s + 1) / (2 sqrt(pi) Gamma(s + 1/2)) cos^(2s)(theta/2),  |theta| <= pi

    ``theta`` [rad]: direction relative to the mean direction (wrapped to [-pi, pi]);
    ``s`` > 0 [-], larger is narrower.  ``∫ D dθ = 1`` over [−π, π]; the mean of cos(theta)
    is s/(s + 1).
    """
    if not (math.isfinite(s) and s > 0.0):
        raise ValueError(f"s = {s!r}: allowed (0, inf)")
    wrapped = np.mod(np.asarray(theta, dtype=float) + math.pi, 2.0 * math.pi) - math.pi
    norm = math.exp(math.lgamma(s + 1.0) - math.lgamma(s + 0.5)) / (2.0 * math.sqrt(math.pi))
    d = norm * np.cos(0.5 * wrapped) ** (2.0 * s)
    return float(d) if d.ndim == 0 else d


def _cos2s_deviations(n, s, rng):
    """n directions relative to the mean [rad], stratified samples of `cos2s_spreading`:
    one in each of n equal-probability strata (inverse CDF), in random order."""
    theta = np.linspace(-math.pi, math.pi, 8193)
    pdf = cos2s_spreading(theta, s)
    cdf = np.concatenate([[0.0], np.cumsum(0.5 * (pdf[1:] + pdf[:-1]) * np.diff(theta))])
    cdf /= cdf[-1]
    keep = np.concatenate([[True], np.diff(cdf) > 0.0])  # np.interp needs increasing abscissae
    u = (rng.permutation(n) + rng.random(n)) / n
    return np.interp(u, cdf[keep], theta[keep])


# --------------------------------------------------------------------------- spectrum files


def resolve_spectrum_path(name) -> Path:
    """A spectrum file name from ``[sea] spectrumFile`` as a path: absolute as given, else
    relative to the working directory, then to the repository root (as the seabed curves)."""
    path = Path(name)
    if path.is_absolute():
        return path
    candidates = [Path.cwd() / path, Path(__file__).resolve().parents[2] / path]
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    return candidates[0]


def _check_spectrum_table(omega, density, where=lambda i: f"row {i + 1}"):
    """Raises ValueError (naming the row) unless omega >= 0 strictly increasing, S >= 0,
    all finite, >= 2 rows."""
    if omega.ndim != 1 or omega.shape != density.shape:
        raise ValueError(f"omega and S must be 1-D of one length, got {omega.shape} and {density.shape}")
    if omega.size < 2:
        raise ValueError(f"needs at least 2 rows (omega, S), got {omega.size}")
    for i in range(omega.size):
        w, s = float(omega[i]), float(density[i])
        if not (math.isfinite(w) and w >= 0.0):
            raise ValueError(f"{where(i)}: omega = {w!r} rad/s, expected finite and >= 0")
        if not (math.isfinite(s) and s >= 0.0):
            raise ValueError(f"{where(i)}: S = {s!r} m^2 s/rad, expected finite and >= 0")
        if i and w <= omega[i - 1]:
            raise ValueError(f"{where(i)}: omega = {w!r} rad/s does not increase "
                             f"(previous {float(omega[i - 1])!r}); omega must be strictly increasing")


def read_spectrum_file(path):
    """Read a spectrum table: (omega [rad/s], S [m^2 s/rad]) as float arrays.

    Format: comma-separated, exactly two numeric columns omega, S per line; the first
    line may be a header (any non-numeric field makes it one); blank lines and lines
    starting with ``#`` are skipped.  Checks: omega >= 0 and strictly increasing, S >= 0,
    all finite, at least 2 rows.  Raises ValueError ``"<path>, line <n>: ..."``.
    """
    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except OSError as exc:
        raise ValueError(f"{path}: cannot read the spectrum file ({exc.strerror or exc})") from None
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not a UTF-8 text file") from None
    rows, line_numbers = [], []
    first = True
    for number, line in enumerate(lines, start=1):
        text = line.strip()
        if not text or text.startswith("#"):
            continue
        fields_ = [part.strip() for part in text.split(",")]
        try:
            values = [float(part) for part in fields_]
        except ValueError:
            if first:  # the header line
                first = False
                continue
            raise ValueError(f"{path}, line {number}: {text!r} is not two numbers omega, S") from None
        first = False
        if len(values) != 2:
            raise ValueError(f"{path}, line {number}: expected exactly two comma-separated columns "
                             f"omega [rad/s], S [m^2 s/rad], got {len(values)}")
        rows.append(values)
        line_numbers.append(number)
    table = np.array(rows, dtype=float).reshape(-1, 2)
    if table.shape[0] < 2:
        raise ValueError(f"{path}: needs at least 2 data rows (omega, S), got {table.shape[0]}")
    _check_spectrum_table(table[:, 0], table[:, 1], lambda i: f"{path}, line {line_numbers[i]}")
    return table[:, 0].copy(), table[:, 1].copy()


# --------------------------------------------------------------------------- record analysis


def significant_wave_height(eta):
    """Hs = 4 sigma [m] of a surface-elevation record ``eta`` [m] (sigma about its mean;
    DNV-RP-C205 §3.5.5: Hs = 4 sqrt(m0))."""
    return 4.0 * float(np.std(np.asarray(eta, dtype=float)))


def realised_spectrum(eta, dt, nperseg=None):
    """One-sided spectral density of a record, by Welch's method (scipy.signal.welch).

    ``eta`` [m] sampled every ``dt`` [s]; Hann segments of ``nperseg`` samples (default:
    the largest power of two <= len/8, i.e. >= 15 averages with 50 % overlap), mean
    removed.  Returns ``(omega [rad/s], S [m^2 s/rad])``; the resolution is
    domega = 2 pi/(nperseg dt), and int S domega = var(eta) (Parseval).
    """
    from scipy.signal import welch

    x = np.asarray(eta, dtype=float)
    if nperseg is None:
        nperseg = max(8, 1 << int(math.floor(math.log2(max(x.size // 8, 1)))))
    f_hz, s_hz = welch(x, fs=1.0 / dt, window="hann", nperseg=min(int(nperseg), x.size),
                       detrend="constant", return_onesided=True, scaling="density")
    return 2.0 * math.pi * f_hz, s_hz / (2.0 * math.pi)


# --------------------------------------------------------------------------- irregular kernels
#
# One point (x, y, z) [m] and one time t [s] (floats), vectorised over the n components
# (arrays (n,)): a amplitudes [m], omega [rad/s], k wave numbers [rad/m], psi directions
# [rad], phase [rad]; depth d [m]; z from the seabed.  Each repeats the regular kernels'
# expressions so that numba.njit compiles it on its own and one component is the regular
# wave to rounding.  Linear theory: valid up to the still-water level z = d; above it
# exp(k (z - d)) over-predicts the short components (a Morison model should stretch,
# e.g. Wheeler, before calling these at z > d).


@jitable
def irregular_potential_kernel(x, y, z, t, a, omega, k, depth, psi, phase):
    """Velocity potential phi [m^2/s] = sum_i (omega_i a_i/k_i) cosh(k_i z)/sinh(k_i d) cos(theta_i)."""
    theta = omega * t - k * (x * np.cos(psi) + y * np.sin(psi)) + phase
    den = -np.expm1(-2.0 * k * depth)
    e1 = np.exp(k * (z - depth))
    e2 = np.exp(-k * (z + depth))
    return np.sum(omega * a / k * (e1 + e2) / den * np.cos(theta))


@jitable
def irregular_elevation_kernel(x, y, t, a, omega, k, psi, phase):
    """Surface elevation eta [m] above z = d: sum_i a_i sin(theta_i)."""
    return np.sum(a * np.sin(omega * t - k * (x * np.cos(psi) + y * np.sin(psi)) + phase))


@jitable
def _irregular_terms(x, y, z, t, a, omega, k, depth, psi, phase):
    """Per component: phase θ_i, cos ψ_i, sin ψ_i and the depth factors of the horizontal and
    vertical kinematics a_i cosh(k_i z)/sinh(k_i d), a_i sinh(k_i z)/sinh(k_i d) (z above the
    seabed), written with exponentials of non-positive arguments (no overflow in deep water)."""
    cos_psi = np.cos(psi)
    sin_psi = np.sin(psi)
    theta = omega * t - k * (x * cos_psi + y * sin_psi) + phase
    den = -np.expm1(-2.0 * k * depth)
    e1 = np.exp(k * (z - depth))
    e2 = np.exp(-k * (z + depth))
    return theta, cos_psi, sin_psi, a * (e1 + e2) / den, a * (e1 - e2) / den


@jitable
def irregular_velocity_kernel(x, y, z, t, a, omega, k, depth, psi, phase):
    """Particle velocity (u_x, u_y, u_z) [m/s] = grad phi, shape (3,)."""
    theta, cos_psi, sin_psi, c_h, c_v = _irregular_terms(x, y, z, t, a, omega, k, depth, psi, phase)
    u_h = omega * c_h * np.sin(theta)
    out = np.empty(3)
    out[0] = np.sum(u_h * cos_psi)
    out[1] = np.sum(u_h * sin_psi)
    out[2] = np.sum(omega * c_v * np.cos(theta))
    return out


@jitable
def irregular_acceleration_kernel(x, y, z, t, a, omega, k, depth, psi, phase):
    """Local particle acceleration du/dt (a_x, a_y, a_z) [m/s^2], shape (3,)."""
    theta, cos_psi, sin_psi, c_h, c_v = _irregular_terms(x, y, z, t, a, omega, k, depth, psi, phase)
    a_h = omega * omega * c_h * np.cos(theta)
    out = np.empty(3)
    out[0] = np.sum(a_h * cos_psi)
    out[1] = np.sum(a_h * sin_psi)
    out[2] = -np.sum(omega * omega * c_v * np.sin(theta))
    return out


@jitable
def irregular_dynamic_pressure_kernel(x, y, z, t, a, omega, k, depth, psi, phase, rho, g):
    """Dynamic pressure -rho dphi/dt [Pa] = sum_i rho g a_i cosh(k_i z)/cosh(k_i d) sin(theta_i)."""
    theta = omega * t - k * (x * np.cos(psi) + y * np.sin(psi)) + phase
    e1 = np.exp(k * (z - depth))
    e2 = np.exp(-k * (z + depth))
    return np.sum(rho * g * a * (e1 + e2) / (1.0 + np.exp(-2.0 * k * depth)) * np.sin(theta))


# --------------------------------------------------------------------------- IrregularSea


def _readonly(values, name):
    arr = np.array(values, dtype=float).reshape(-1)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"IrregularSea.{name} must be finite")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class IrregularSea:
    """A short- or long-crested irregular sea: n linear Airy components in depth d (the
    arrays shaped (n_components,)).

    Parameters
    ----------
    amplitude : ndarray
        a_i [m] >= 0 (a_i = sqrt(2 S(omega_i) domega) when built from a spectrum).
    omega : ndarray
        omega_i [rad/s] > 0.
    direction : ndarray
        psi_i [rad], direction of propagation from the x axis towards y.
    phase : ndarray
        phi_i [rad], the phase of component i at the origin at t = 0 (as alpha_h).
    water_depth : float
        d [m]; the still-water level is at global z = d.
    gravity : float
        g [m/s^2].
    water_density : float
        rho_w [kg/m^3] (dynamic pressure only).
    bin_width : float
        domega [rad/s] of the frequency bins the components were drawn from (0: not
        from a discretised spectrum); `repeat_period` = 2 pi/domega.

    ``wave_number`` k_i [rad/m] is derived on construction from the exact finite-depth
    dispersion relation omega^2 = g k tanh(k d) (eq. 3.10, `wave_number`).

    Kinematics are the linear superposition of the regular wave's (eqs. 3.9-3.11), with
    theta_i = omega_i t - k_i (x cos psi_i + y sin psi_i) + phi_i and
    eta = sum_i a_i sin(theta_i); the wrappers broadcast like `SeaState`'s and are
    evaluated in chunks of samples x components (vectorised NumPy).  Compiled callers use
    the ``irregular_*_kernel`` functions with ``kernel_args``.
    """

    amplitude: np.ndarray
    omega: np.ndarray
    direction: np.ndarray
    phase: np.ndarray
    water_depth: float = 40.0
    gravity: float = 9.81
    water_density: float = 1025.0
    bin_width: float = 0.0
    wave_number: np.ndarray = field(init=False)

    def __post_init__(self):
        arrays = {name: _readonly(getattr(self, name), name)
                  for name in ("amplitude", "omega", "direction", "phase")}
        n = arrays["amplitude"].size
        if n == 0:
            raise ValueError("IrregularSea needs at least one component")
        for name, arr in arrays.items():
            if arr.size != n:
                raise ValueError(f"IrregularSea.{name} has {arr.size} components, amplitude has {n}")
        if np.any(arrays["amplitude"] < 0.0):
            raise ValueError("IrregularSea.amplitude must be >= 0 m")
        if np.any(arrays["omega"] <= 0.0):
            raise ValueError("IrregularSea.omega must be > 0 rad/s")
        _check_positive("IrregularSea.water_depth", self.water_depth, "m")
        _check_positive("IrregularSea.gravity", self.gravity, "m/s^2")
        _check_positive("IrregularSea.water_density", self.water_density, "kg/m^3")
        _check_positive("IrregularSea.bin_width", self.bin_width, "rad/s", strict=False)
        for name, arr in arrays.items():
            object.__setattr__(self, name, arr)
        for name in ("water_depth", "gravity", "water_density", "bin_width"):
            object.__setattr__(self, name, float(getattr(self, name)))
        k = wave_number(arrays["omega"], self.water_depth, self.gravity)
        k.setflags(write=False)
        object.__setattr__(self, "wave_number", k)

    # ------------------------------------------------------------------ construction

    @classmethod
    def from_density(cls, density, omega_min, omega_max, n_components, *, seed=0, water_depth=40.0,
                     mean_direction=0.0, spreading="none", spreading_exponent=10.0,
                     gravity=9.81, water_density=1025.0) -> "IrregularSea":
        """Discretise a spectral density function ``density(omega) -> S [m^2 s/rad]``.

        Frequencies: [omega_min, omega_max] [rad/s] in ``n_components`` equal bins of
        width domega; one frequency drawn uniformly at random in each bin (so no two
        records share a common period and the record does not repeat after 2 pi/domega
        exactly as with equal spacing; its autocorrelation still revives near
        2 pi/domega, `repeat_period`, which should exceed the run).  Amplitudes
        a_i = sqrt(2 S(omega_i) domega) (deterministic; the sum is a stratified estimate
        of m0 over the band), phases uniform in [0, 2 pi).  Directions: ``spreading =
        "none"``: all ``mean_direction`` [rad]; ``"cos2s"``: one direction per
        component, stratified samples of `cos2s_spreading` with s =
        ``spreading_exponent`` in random order about ``mean_direction``.

        ``seed`` (int >= 0) seeds three independent streams (numpy SeedSequence.spawn):
        frequencies, phases, directions, so switching the spreading keeps frequencies
        and phases.
        """
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f"seed = {seed!r}: expected an integer >= 0")
        if isinstance(n_components, bool) or not isinstance(n_components, (int, np.integer)) or n_components < 1:
            raise ValueError(f"n_components = {n_components!r}: expected an integer >= 1")
        _check_positive("omega_min", omega_min, "rad/s")
        _check_positive("omega_max", omega_max, "rad/s")
        if omega_min >= omega_max:
            raise ValueError(f"omega_min = {omega_min!r} rad/s must be below omega_max = {omega_max!r} rad/s")
        if spreading not in ("none", "cos2s"):
            raise ValueError(f"spreading = {spreading!r}: allowed 'none' or 'cos2s'")
        rng_omega, rng_phase, rng_direction = (np.random.default_rng(s)
                                               for s in np.random.SeedSequence(int(seed)).spawn(3))
        n = int(n_components)
        d_omega = (omega_max - omega_min) / n
        omega = omega_min + (np.arange(n) + rng_omega.random(n)) * d_omega
        s = np.asarray(density(omega), dtype=float)
        if s.shape != omega.shape or not np.all(np.isfinite(s)) or np.any(s < 0.0):
            raise ValueError("density(omega) must return finite values >= 0 of omega's shape")
        phase = 2.0 * math.pi * rng_phase.random(n)
        direction = np.full(n, float(mean_direction))
        if spreading == "cos2s":
            direction = direction + _cos2s_deviations(n, float(spreading_exponent), rng_direction)
        return cls(amplitude=np.sqrt(2.0 * s * d_omega), omega=omega, direction=direction, phase=phase,
                   water_depth=water_depth, gravity=gravity, water_density=water_density,
                   bin_width=d_omega)

    @classmethod
    def from_jonswap(cls, hs, tp, gamma=None, *, omega_min=0.2, omega_max=3.0, n_components=200,
                     **kwargs) -> "IrregularSea":
        """JONSWAP sea (`jonswap`, exact normalisation) discretised by `from_density`;
        ``hs`` Hs [m], ``tp`` Tp [s], ``gamma`` (None: DNV-RP-C205 rule)."""
        jonswap(1.0, hs, tp, gamma)  # validates hs, tp, gamma before drawing
        return cls.from_density(lambda w: jonswap(w, hs, tp, gamma), omega_min, omega_max,
                                n_components, **kwargs)

    @classmethod
    def from_spectrum(cls, omega, spectral_density, *, omega_min=None, omega_max=None,
                      n_components=200, **kwargs) -> "IrregularSea":
        """A tabulated one-sided spectrum ``spectral_density`` S [m^2 s/rad] at ``omega``
        [rad/s] (>= 2 points, strictly increasing), interpolated linearly and zero outside
        the table, discretised by `from_density` over [omega_min, omega_max] (default: the
        table's range, omega_min at least its first positive frequency)."""
        w = np.asarray(omega, dtype=float)
        s = np.asarray(spectral_density, dtype=float)
        _check_spectrum_table(w, s)
        lo = float(w[w > 0.0][0]) if omega_min is None and np.any(w > 0.0) else omega_min
        hi = float(w[-1]) if omega_max is None else omega_max
        return cls.from_density(lambda x: np.interp(x, w, s, left=0.0, right=0.0), lo, hi,
                                n_components, **kwargs)

    @classmethod
    def from_config(cls, cfg) -> "IrregularSea":
        """From ``cfg.sea`` (angles in degrees there; docs/sea-states.md).

        ``model = jonswap``: `from_jonswap` (peakEnhancement 0 -> the DNV rule);
        ``model = spectrum``: `from_spectrum` of `read_spectrum_file(spectrumFile)`; both
        over [omegaMin, omegaMax] with nComponents, seed, spreading about waveDirection.
        ``model = regular``: the single component of `SeaState.from_config` (a = H/2,
        omega = 2 pi/T, psi_h, alpha_h), so code written for IrregularSea runs the thesis
        case.  ``simulation.allowWaveOscillations = false``: all amplitudes 0.

        The config checks (salacia.config) reject bad keys and warn when the record
        repeats within the run (`repeat_period`) or the band cuts off > 1 % of m0.
        """
        sea = cfg.sea
        common = dict(water_depth=sea.water_depth, gravity=sea.gravity, water_density=sea.water_density)
        if sea.model == "regular":
            reg = SeaState.from_config(cfg)
            irregular = cls(amplitude=[reg.wave_amplitude], omega=[reg.omega],
                            direction=[reg.wave_direction], phase=[reg.wave_phase], **common)
        else:
            draw = dict(n_components=sea.n_components, seed=sea.seed,
                        mean_direction=math.radians(sea.wave_direction), spreading=sea.spreading,
                        spreading_exponent=sea.spreading_exponent, **common)
            if sea.model == "jonswap":
                gamma = None if sea.peak_enhancement == 0.0 else sea.peak_enhancement
                irregular = cls.from_jonswap(sea.significant_wave_height, sea.peak_period, gamma,
                                             omega_min=sea.omega_min, omega_max=sea.omega_max, **draw)
            elif sea.model == "spectrum":
                w, s = read_spectrum_file(resolve_spectrum_path(sea.spectrum_file))
                irregular = cls.from_spectrum(w, s, omega_min=sea.omega_min, omega_max=sea.omega_max, **draw)
            else:
                raise ValueError(f"sea.model = {sea.model!r}: allowed regular, jonswap, spectrum")
        if not cfg.simulation.allow_wave_oscillations:
            irregular = replace(irregular, amplitude=np.zeros(irregular.n_components))
        return irregular

    # ------------------------------------------------------------------ properties

    @property
    def n_components(self) -> int:
        return int(self.amplitude.size)

    @property
    def variance(self) -> float:
        """m0 = sum a_i^2 / 2 [m^2], the variance of eta over a long record."""
        return float(0.5 * np.sum(self.amplitude**2))

    @property
    def significant_wave_height(self) -> float:
        """Hs = 4 sqrt(m0) [m] of the discretised sea."""
        return 4.0 * math.sqrt(self.variance)

    @property
    def repeat_period(self) -> float:
        """2 pi/domega [s] (inf when not built from frequency bins)."""
        return 2.0 * math.pi / self.bin_width if self.bin_width > 0.0 else math.inf

    def kernel_args(self):
        """``(a, omega, k, depth, psi, phase)`` for the ``irregular_*_kernel`` functions."""
        return (self.amplitude, self.omega, self.wave_number, self.water_depth, self.direction, self.phase)

    # ------------------------------------------------------------------ evaluation

    def _blocks(self, n_samples):
        step = max(1, _CHUNK_ELEMENTS // self.n_components)
        return (slice(i, min(i + step, n_samples)) for i in range(0, n_samples, step))

    def _theta(self, x, y, t, sl):
        """theta (samples, components): the kernels' expression in their rounding order,
        omega t - k (x cos psi + y sin psi) + phi, computed in place."""
        theta = np.multiply.outer(x[sl], np.cos(self.direction))
        theta += np.multiply.outer(y[sl], np.sin(self.direction))
        theta *= self.wave_number
        np.subtract(np.multiply.outer(t[sl], self.omega), theta, out=theta)
        theta += self.phase
        return theta

    def _depth_terms(self, z, sl):
        """(e1, e2, den) of the kernels: cosh(kz)/sinh(kd) = (e1 + e2)/den, z from the seabed."""
        k, d = self.wave_number, self.water_depth
        zz = z[sl, None]
        return np.exp(k * (zz - d)), np.exp(-k * (zz + d)), -np.expm1(-2.0 * k * d)

    def _evaluate(self, points, t, quantity):
        x, y, z, tt = SeaState._xyzt(points, t)
        shape = x.shape
        x, y, z, tt = (np.ascontiguousarray(v).reshape(-1) for v in (x, y, z, tt))
        m = x.size
        width = 3 if quantity in ("velocity", "acceleration") else 1
        out = np.empty((m, width))
        a, w, k = self.amplitude, self.omega, self.wave_number
        cos_psi, sin_psi = np.cos(self.direction), np.sin(self.direction)
        for sl in self._blocks(m):  # blocks of samples only: components are vectorised
            theta = self._theta(x, y, tt, sl)
            e1, e2, den = self._depth_terms(z, sl)
            if quantity == "potential":
                out[sl, 0] = (w * a / k * (e1 + e2) / den * np.cos(theta)).sum(axis=1)
            elif quantity == "pressure":
                out[sl, 0] = (self.water_density * self.gravity * a * (e1 + e2)
                              / (1.0 + np.exp(-2.0 * k * self.water_depth)) * np.sin(theta)).sum(axis=1)
            elif quantity == "velocity":
                u_h = w * a * (e1 + e2) / den * np.sin(theta)
                out[sl, 0] = u_h @ cos_psi
                out[sl, 1] = u_h @ sin_psi
                out[sl, 2] = (w * a * (e1 - e2) / den * np.cos(theta)).sum(axis=1)
            else:
                a_h = w * w * a * (e1 + e2) / den * np.cos(theta)
                out[sl, 0] = a_h @ cos_psi
                out[sl, 1] = a_h @ sin_psi
                out[sl, 2] = -(w * w * a * (e1 - e2) / den * np.sin(theta)).sum(axis=1)
        return out.reshape(shape + (3,)) if width == 3 else out.reshape(shape)

    def potential(self, points, t):
        """phi [m^2/s] at ``points`` (..., 3) [m, global] and times ``t`` [s] broadcast
        against ``points[..., 0]`` (as `SeaState.potential`)."""
        return self._evaluate(points, t, "potential")

    def elevation(self, xy, t):
        """Surface elevation eta [m] above z = d at horizontal points ``xy`` (..., 2) [m]
        and times ``t`` [s], broadcast; e.g. a record at one point: ``elevation([0, 0], t)``."""
        p = np.asarray(xy, dtype=float)
        if p.shape[-1:] != (2,):
            raise ValueError(f"xy must have shape (..., 2), got {p.shape}")
        x, y, tt = np.broadcast_arrays(p[..., 0], p[..., 1], np.asarray(t, dtype=float))
        shape = x.shape
        x, y, tt = (np.ascontiguousarray(v).reshape(-1) for v in (x, y, tt))
        out = np.empty(x.size)
        for sl in self._blocks(x.size):
            theta = self._theta(x, y, tt, sl)
            out[sl] = np.sin(theta, out=theta) @ self.amplitude
        return out.reshape(shape)

    def velocity(self, points, t):
        """Particle velocity [m/s], shape (..., 3)."""
        return self._evaluate(points, t, "velocity")

    def acceleration(self, points, t):
        """Local particle acceleration du/dt [m/s^2], shape (..., 3)."""
        return self._evaluate(points, t, "acceleration")

    def dynamic_pressure(self, points, t):
        """Dynamic pressure -rho dphi/dt [Pa] (hydrostatic part excluded)."""
        return self._evaluate(points, t, "pressure")


def sea_state_description(cfg, t=None, eta=None) -> dict:
    """summary.json's ``sea``: the configured sea state and, for an
    irregular sea, the discretised Hs = 4 sqrt(m0) of its components and the realised
    Hs = 4 std(eta) of the record ``eta`` [m] at times ``t`` [s] (the hull centre's
    elevation, `IrregularSea.elevation`) after the excitation ramp.

    Keys: ``model``; regular: ``wave_height_m``, ``wave_period_s``; irregular:
    ``significant_wave_height_m``, ``peak_period_s`` (jonswap), ``peak_enhancement``
    (the gamma used: the DNV rule's when the key is 0), ``seed``, ``n_components``,
    ``spreading``, ``mean_direction_deg``, ``discretised_hs_m``, ``realised_hs_m``
    (None for a record shorter than two peak periods).
    """
    sea = cfg.sea
    out = {"model": sea.model, "mean_direction_deg": float(sea.wave_direction)}
    if sea.model == "regular":
        out.update(wave_height_m=float(sea.wave_height), wave_period_s=float(sea.wave_period))
        return out
    irregular = IrregularSea.from_config(cfg)
    out.update(significant_wave_height_m=float(sea.significant_wave_height) if sea.model == "jonswap" else None,
               peak_period_s=float(sea.peak_period) if sea.model == "jonswap" else None,
               spectrum_file=sea.spectrum_file if sea.model == "spectrum" else None,
               seed=int(sea.seed), n_components=int(sea.n_components), spreading=sea.spreading,
               discretised_hs_m=irregular.significant_wave_height, realised_hs_m=None)
    if sea.model == "jonswap":
        out["peak_enhancement"] = (float(sea.peak_enhancement) if sea.peak_enhancement > 0.0
                                   else dnv_peak_enhancement(sea.significant_wave_height, sea.peak_period))
    if t is not None and eta is not None:
        t, eta = np.asarray(t, dtype=float), np.asarray(eta, dtype=float)
        keep = t >= cfg.simulation.excitation_ramp_time
        if keep.sum() > 1 and t[keep][-1] - t[keep][0] >= 2.0 * sea.peak_period:
            out["realised_hs_m"] = float(4.0 * np.std(eta[keep]))
    return out
