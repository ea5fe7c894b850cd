"""Spudcan-and-seabed contact law: the seabed reaction on the spudcan node (docs/theory/seabed.md).

One job: the reaction the time integration applies, from penetration curves read by
`salacia.seabed.curves` (ISO 19905-1 A.9.3 / SNAME T&R 5-5A bearing capacity and
footing stiffness; generation, file format and ``python -m salacia.seabed.curves
generate`` live there).

* `seabed_reaction` is a kernel (numba-compilable unchanged: arrays, floats and its
  `SeabedArrays`) returning the reaction on the spudcan for the laws ``virgin``
  (thesis: force only while moving into the soil) and ``memory`` (plastic penetration
  and slip remembered, elastic unload/reload with K_V = 2GB/(1−ν), SNAME 5-5A §5.5).
* `update_history` advances the history after each *accepted* step, never inside the
  right-hand side; `initial_history` is the untouched seabed.
* `SeabedParams` (``from_config``, ``from_curves``) gathers the curves and law settings
  and builds the kernels' compiled arguments, one `SeabedArrays` (``arrays``) read by name.

Conventions (docs/architecture.md): global z up, seabed at z = 0; penetration p is the
depth of the spudcan *tip* below the seabed, p = max(0, -z_tip), z_tip = z_node - h/2.
The reaction is the force on the spudcan: F_z >= 0 (compression only), horizontal force
opposing the displacement from the origin, moments opposing the rotation.  SI units.

Regularisation of the virgin switch (docs/theory/seabed.md): the thesis' law switches a component
on when its displacement and velocity agree; here the switch is `smooth_switch`, C¹ over
a band of the speed into the soil (``[seabed] velocityBand``, 5 mm/s; rotations
band/R).  It is exactly 0 while moving out, so the law stays purely dissipative.
Measured (tests/test_seabed.py): on the thesis' kinematics (0.5 m heave, 8 s, lowering
0.6 m/min) the default band changes the dissipated energy by 7e-5 and the vertical
impulse by 0.8 % against the band → 0 law, both falling with the band.  Side effect: under
a *sustained* load W < V(p) the spudcan never rests but creeps at
v = band · s⁻¹(W/V(p)) (1.4 mm/s for 30 MN on the default sand, +0.12 m in 80 s), where
the band → 0 law would stop.  For settled or preloading phases use the ``memory`` law
(no velocity switch below p_max) or a smaller band.
"""

from __future__ import annotations

import logging
import math
from collections import namedtuple
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from salacia.checks import check_range as _check
from salacia.errors import InputError
from salacia.jit import jitable as _jitable
from salacia.seabed.yield_surface import YieldSurfaceParams, interp_clamped, soil_density_from_curves
from salacia.seabed.curves import (
    SeabedCurveError,
    SeabedCurves,
    Spudcan,
    bearing_geometry,
    elastic_stiffness,
    load_curves,
)

logger = logging.getLogger(__name__)

__all__ = [
    "SeabedParams",
    "SeabedArrays",
    "LAW_VIRGIN",
    "LAW_MEMORY",
    "ORIGIN_TOUCHDOWN",
    "ORIGIN_GLOBAL",
    "HISTORY_SIZE",
    "row_yield",
    "smooth_switch",
    "seabed_reaction",
    "update_history",
    "initial_history",
]

LAW_VIRGIN = 0
LAW_MEMORY = 1
ORIGIN_TOUCHDOWN = 0
ORIGIN_GLOBAL = 1
LAW_YIELD_SURFACE = 2  # the V–H–M yield surface of `salacia.seabed.yield_surface`
LAWS = {"virgin": LAW_VIRGIN, "memory": LAW_MEMORY, "yield_surface": LAW_YIELD_SURFACE}
RADIATION_DAMPING = ("none", "lysmer")   # [seabed] radiationDamping (yield_surface only)
ORIGINS = {"touchdown": ORIGIN_TOUCHDOWN, "global": ORIGIN_GLOBAL}

# history array layout (float64, length HISTORY_SIZE): the deepest penetration [m], the
# origin of the lateral springs (base x0, y0 [m], rotations rx0, ry0 [rad]), touched (0/1)
H_P_MAX, H_X0, H_Y0, H_RX0, H_RY0, H_TOUCHED = range(6)
HISTORY_SIZE = 6

SeabedArrays = namedtuple("SeabedArrays", [
    "p_v", "v_v", "k_v", "p_h", "u_h", "h_h", "p_r", "th_r", "m_r", "u_yield", "th_yield",
    "law", "origin", "v_band", "omega_band", "arm"])
SeabedArrays.__doc__ = """The compiled arguments of `seabed_reaction` and `update_history` (SI units;
a numba namedtuple, read by name), built by `SeabedParams.arrays`.

- ``p_v``, ``v_v``, ``k_v``: (n_v,) penetration axis [m], virgin capacity V(p) [N], unload
  stiffness K_V(p) [N/m]
- ``p_h``, ``u_h``, ``h_h``: (n_h,), (n_u,), (n_h, n_u) horizontal table H(u, p) [m, m, N]
- ``p_r``, ``th_r``, ``m_r``: (n_r,), (n_t,), (n_r, n_t) rotational table M(θ, p) [m, rad, N m]
- ``u_yield``, ``th_yield``: (n_h,), (n_r,) slip thresholds of the memory law on p_h, p_r [m, rad]
- ``law``: `LAW_VIRGIN` or `LAW_MEMORY`; ``origin``: `ORIGIN_TOUCHDOWN` or `ORIGIN_GLOBAL`
- ``v_band``: band of the virgin switch [m/s]; ``omega_band``: its rotational band [rad/s]
- ``arm``: distance from the node down to the point where the soil reaction acts [m] (h/2)
"""


# --------------------------------------------------------------------------- slip threshold


def row_yield(axis: np.ndarray, table: np.ndarray) -> np.ndarray:
    """Per row, the first column value where the row reaches its maximum [m or rad].

    The displacement (rotation) beyond which the curve is flat: the slip threshold of
    the memory law's spring-slider.
    """
    peak = table.max(axis=1, keepdims=True)
    first = np.argmax(table >= peak * (1.0 - 1e-12), axis=1)
    return axis[first].astype(float)


# --------------------------------------------------------------------------- kernels
# Kernels: numpy arrays, floats and a `SeabedArrays` namedtuple in, no exceptions, so
# that numba.njit compiles them unchanged.


@_jitable
def _interp_extrapolate(x_axis, y, x):
    """Linear interpolation; constant below x_axis[0], linear extrapolation above the end."""
    n = x_axis.shape[0]
    if x <= x_axis[0]:
        return y[0]
    k = np.searchsorted(x_axis, x) - 1
    if k > n - 2:
        k = n - 2
    t = (x - x_axis[k]) / (x_axis[k + 1] - x_axis[k])
    return y[k] + t * (y[k + 1] - y[k])


@_jitable
def _interp_table(p_axis, c_axis, table, p, c):
    """Bilinear table value at (p, c), c >= 0; constant beyond both axes' ends."""
    n_p = p_axis.shape[0]
    n_c = c_axis.shape[0]
    if p <= p_axis[0]:
        i, s = 0, 0.0
    elif p >= p_axis[n_p - 1]:
        i, s = n_p - 2, 1.0
    else:
        i = np.searchsorted(p_axis, p) - 1
        s = (p - p_axis[i]) / (p_axis[i + 1] - p_axis[i])
    if c >= c_axis[n_c - 1]:
        j, t = n_c - 2, 1.0
    else:
        j = np.searchsorted(c_axis, c) - 1
        if j < 0:
            j = 0
        t = (c - c_axis[j]) / (c_axis[j + 1] - c_axis[j])
    lo = table[i, j] + t * (table[i, j + 1] - table[i, j])
    hi = table[i + 1, j] + t * (table[i + 1, j + 1] - table[i + 1, j])
    return lo + s * (hi - lo)


@_jitable
def smooth_switch(rate, band):
    """C¹ switch of the virgin law: 0 for rate <= 0, 3t² − 2t³ for t = rate/band in (0, 1), 1 above.

    ``rate`` is the speed *into* the soil (m/s or rad/s) and ``band`` > 0 its
    regularisation band.  Exactly zero while moving out, so the law never does work on
    the spudcan.
    """
    if rate <= 0.0:
        return 0.0
    t = rate / band
    if t >= 1.0:
        return 1.0
    return t * t * (3.0 - 2.0 * t)


@_jitable
def _sign(x):
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return 0.0


@_jitable
def _lateral(e, e_dot, p, p_axis, c_axis, table, law, band):
    """Reaction of one horizontal or rotational component against its offset ``e`` from the origin."""
    mag = _interp_table(p_axis, c_axis, table, p, abs(e))
    if law == LAW_VIRGIN:
        mag *= smooth_switch(_sign(e) * e_dot, band)
    return -_sign(e) * mag


def seabed_reaction(z_tip, w_dot, x, y, u_dot, v_dot, rot_x, rot_y, rot_x_dot, rot_y_dot,
                    history, arrays):
    """Seabed reaction on the spudcan node (kernel for the right-hand side).

    Parameters
    ----------
    z_tip : height of the spudcan tip [m] (seabed at 0); w_dot its vertical velocity [m/s]
    x, y, u_dot, v_dot : horizontal displacement and velocity of the spudcan node [m, m/s]
    rot_x, rot_y, rot_x_dot, rot_y_dot : node rotations and rates about x, y [rad, rad/s]
    history : (6,) ``p_max, x0, y0, rx0, ry0, touched`` from `update_history` (``H_*``)
    arrays : `SeabedArrays` of the soil and law; the reaction acts ``arm`` below the node
          (the base, h/2): the base moves by (−arm θy, +arm θx) and the horizontal force
          adds arm × F to the node moment

    Returns
    -------
    force : (3,) on the spudcan [N], +z up; moment : (2,) about x, y at the node [N m];
    penetration : p [m] (0 above the seabed)
    """
    force = np.zeros(3)
    moment = np.zeros(2)
    p = -z_tip
    if p <= 0.0:
        return force, moment, 0.0
    law, arm = arrays.law, arrays.arm
    p_v, v_v, k_v = arrays.p_v, arrays.v_v, arrays.k_v
    # vertical (docs/theory/seabed.md): virgin V(p) while moving down; memory elastic below p_max
    p_max = history[H_P_MAX]
    if law == LAW_MEMORY and p < p_max:
        v_peak = _interp_extrapolate(p_v, v_v, p_max)
        k_unload = _interp_extrapolate(p_v, k_v, p_max)
        fz = v_peak - k_unload * (p_max - p)
        if fz < 0.0:
            fz = 0.0
    else:
        fz = _interp_extrapolate(p_v, v_v, p)
        if law == LAW_VIRGIN:
            fz *= smooth_switch(-w_dot, arrays.v_band)
    force[2] = fz
    # horizontal and rotational from the origin (touchdown point, slipped for memory)
    x_b = x - arm * rot_y
    y_b = y + arm * rot_x
    xd_b = u_dot - arm * rot_y_dot
    yd_b = v_dot + arm * rot_x_dot
    if history[H_TOUCHED] > 0.5 or arrays.origin == ORIGIN_GLOBAL:
        x0, y0, rx0, ry0 = history[H_X0], history[H_Y0], history[H_RX0], history[H_RY0]
    else:
        x0, y0, rx0, ry0 = x_b, y_b, rot_x, rot_y
    p_h, u_h, h_h, v_band = arrays.p_h, arrays.u_h, arrays.h_h, arrays.v_band
    p_r, th_r, m_r, omega_band = arrays.p_r, arrays.th_r, arrays.m_r, arrays.omega_band
    fx = _lateral(x_b - x0, xd_b, p, p_h, u_h, h_h, law, v_band)
    fy = _lateral(y_b - y0, yd_b, p, p_h, u_h, h_h, law, v_band)
    mx = _lateral(rot_x - rx0, rot_x_dot, p, p_r, th_r, m_r, law, omega_band)
    my = _lateral(rot_y - ry0, rot_y_dot, p, p_r, th_r, m_r, law, omega_band)
    force[0] = fx
    force[1] = fy
    # moment at the node: soil moment + (0, 0, −arm) × F
    moment[0] = mx + arm * fy
    moment[1] = my - arm * fx
    return force, moment, p


@_jitable
def _slip(e_origin, value, limit):
    """Origin of a spring-slider after slip: |value − origin| <= limit."""
    if value - e_origin > limit:
        return value - limit
    if value - e_origin < -limit:
        return value + limit
    return e_origin


def update_history(history, z_tip, x, y, rot_x, rot_y, arrays):
    """History after an accepted step (kernel; never call inside the right-hand side).

    * p_max = max(p_max, p) (both laws; the memory law uses it).
    * Touchdown (p > 0, not yet touched): origin = base position and rotations
      (``origin`` touchdown) or 0 (global).  virgin: lifting clear (p <= 0) clears the
      touchdown, so every impact starts from its own touchdown point; memory: kept.
    * memory: spring-slider slip, the origin follows so that |offset| <= the yield
      displacement of the current row (`SeabedArrays` ``u_yield``/``th_yield``, `row_yield`).

    ``arrays``: the `SeabedArrays` of `seabed_reaction`.  Returns a new (6,) array.
    """
    law, arm = arrays.law, arrays.arm
    new = history.copy()
    p = -z_tip
    x_b = x - arm * rot_y
    y_b = y + arm * rot_x
    if p <= 0.0:
        if law == LAW_VIRGIN:
            new[H_TOUCHED] = 0.0
        return new
    if new[H_TOUCHED] < 0.5:
        new[H_TOUCHED] = 1.0
        if arrays.origin == ORIGIN_TOUCHDOWN:
            new[H_X0] = x_b
            new[H_Y0] = y_b
            new[H_RX0] = rot_x
            new[H_RY0] = rot_y
        else:
            new[H_X0] = 0.0
            new[H_Y0] = 0.0
            new[H_RX0] = 0.0
            new[H_RY0] = 0.0
    if p > new[H_P_MAX]:
        new[H_P_MAX] = p
    if law == LAW_MEMORY:
        uy = interp_clamped(arrays.p_h, arrays.u_yield, p)
        ty = interp_clamped(arrays.p_r, arrays.th_yield, p)
        new[H_X0] = _slip(new[H_X0], x_b, uy)
        new[H_Y0] = _slip(new[H_Y0], y_b, uy)
        new[H_RX0] = _slip(new[H_RX0], rot_x, ty)
        new[H_RY0] = _slip(new[H_RY0], rot_y, ty)
    return new


def initial_history() -> np.ndarray:
    """History of an untouched seabed: p_max 0, origin 0, not touched."""
    return np.zeros(HISTORY_SIZE)


# --------------------------------------------------------------------------- parameters


def _search_text(folder: str, base_dir=None) -> str:
    places = ([str(base_dir)] if base_dir is not None else []) + ["the working directory", "the repository root"]
    return "looked for in " + ", then ".join(places)


def resolve_folder(folder: str, base_dir=None) -> Path:
    path = Path(folder)
    if path.is_absolute():
        return path
    candidates = ([Path(base_dir) / path] if base_dir is not None else []) + [
        Path.cwd() / path, Path(__file__).resolve().parents[2] / path]
    for candidate in candidates:
        if candidate.is_dir():
            return candidate
    return candidates[0]


@dataclass(frozen=True, eq=False)
class SeabedParams:
    """Everything the seabed kernels need, SI units (built once by the geometry builder).

    ``law``/``origin`` are the integer codes of the kernels; ``k_v`` = 2 G B(p)/(1−ν) on
    ``curves.p_vertical``; ``u_yield``/``th_yield`` from `row_yield`; ``arm`` = h/2 (the
    node is at the spudcan centre, the reaction acts at the tip level).
    """

    curves: SeabedCurves
    spudcan: Spudcan
    law: int
    origin: int
    v_band: float
    omega_band: float
    shear_modulus: float
    poisson_ratio: float
    k_v: np.ndarray
    u_yield: np.ndarray
    th_yield: np.ndarray
    arm: float
    z_tip_reference: float
    yield_surface: YieldSurfaceParams | None = None

    @classmethod
    def from_curves(cls, curves: SeabedCurves, law: str = "virgin", origin: str = "touchdown",
                    velocity_band: float = 0.005, spudcan: Spudcan | None = None,
                    shear_modulus: float | None = None, poisson_ratio: float | None = None,
                    z_tip_reference: float = 0.0, radiation_damping: str = "none",
                    soil_density: float | None = None,
                    water_density: float = 1025.0, gravity: float = 9.81) -> "SeabedParams":
        """Parameters from curves; the spudcan, G and ν default to the curves' header.

        ``radiation_damping`` ``lysmer``: the yield surface's vertical radiation dashpot
        (`seabed_yield.radiation_dashpot`) with ``soil_density`` ρ_s [kg/m^3] (None or 0:
        γ'/g + ``water_density`` from the header, `seabed_yield.soil_density_from_curves`).
        """
        if law not in LAWS:
            raise ValueError(f"seabed law = {law!r}: allowed {' | '.join(LAWS)}")
        if radiation_damping not in RADIATION_DAMPING:
            raise ValueError(f"seabed radiation damping = {radiation_damping!r}: allowed "
                             f"{' | '.join(RADIATION_DAMPING)}")
        if origin not in ORIGINS:
            raise ValueError(f"seabed origin = {origin!r}: allowed {' | '.join(ORIGINS)}")
        _check("velocity_band", velocity_band, 0.0, None, lo_open=True, unit="m/s")
        meta = curves.metadata
        try:
            head_spudcan = Spudcan(float(meta["spudcan_radius_m"]), float(meta["spudcan_height_m"]),
                                   math.radians(float(meta["spudcan_underside_angle_deg"])))
            g_head = float(meta["soil_shear_modulus"])
            nu_head = float(meta["soil_poisson_ratio"])
        except (KeyError, ValueError) as exc:
            raise SeabedCurveError(curves.folder or "curves", None,
                                   f"header metadata lacks or garbles {exc}; needed: spudcan_radius_m, "
                                   f"spudcan_height_m, spudcan_underside_angle_deg, soil_shear_modulus, "
                                   f"soil_poisson_ratio") from None
        spudcan = spudcan or head_spudcan
        g = g_head if shear_modulus is None else shear_modulus
        nu = nu_head if poisson_ratio is None else poisson_ratio
        b, _, _ = bearing_geometry(spudcan, curves.p_vertical)
        k_v, _, _ = elastic_stiffness(g, nu, b)
        # the V–H–M yield surface on the same soil (used by law = yield_surface; built for
        # every law, its arrays are cheap and keep the compiled arguments one type)
        rho_s = None
        if radiation_damping == "lysmer":
            rho_s = soil_density if soil_density else soil_density_from_curves(curves, water_density, gravity)
        surface = YieldSurfaceParams.from_curves(curves, shear_modulus=g, poisson_ratio=nu,
                                                 diameter=2.0 * spudcan.radius, soil_density=rho_s)
        return cls(curves, spudcan, LAWS[law], ORIGINS[origin], velocity_band,
                   velocity_band / spudcan.radius, g, nu, k_v,
                   row_yield(curves.u_horizontal, curves.h_horizontal),
                   row_yield(curves.theta_rotational, curves.m_rotational),
                   0.5 * spudcan.height, z_tip_reference, surface)

    @classmethod
    def from_config(cls, cfg, base_dir=None, leg_index: int | None = None) -> "SeabedParams":
        """Read ``[seabed] curves`` and check it against ``[leg]`` and ``[seabed]``.

        ``leg_index``: the soil under that leg of ``[vessel]``: its ``legSeabedCurves``
        folder and ``legClearances`` tip height when those are given (errors then name
        ``[vessel] legSeabedCurves``).

        The curve header's spudcan radius and height must equal ``[leg] spudcanRadius``,
        ``spudcanHeight`` and its G, ν must equal ``[seabed] shearModulus``,
        ``poissonRatio`` (relative 1e-9): the curves and the memory law's K_V come from
        one soil.  A mismatch raises `salacia.errors.InputError` naming both values.
        ``base_dir``: folder relative curve paths are resolved against first (else the
        working directory, then the repository root).
        """
        sb = cfg.seabed
        vs = getattr(cfg, "vessel", None)
        section, key, curves_path = "seabed", "curves", sb.curves
        z_tip = cfg.leg.spudcan_clearance
        if leg_index is not None and vs is not None:
            if vs.leg_seabed_curves:
                section, key, curves_path = "vessel", "legSeabedCurves", vs.leg_seabed_curves[leg_index]
            if vs.leg_clearances:
                z_tip = float(vs.leg_clearances[leg_index])
        if not curves_path.strip():
            raise InputError([(section, key, curves_path, "required: a folder holding the three curve files")])
        folder = resolve_folder(curves_path, base_dir)
        try:
            curves = load_curves(folder)
            params = cls.from_curves(curves, sb.model, sb.origin, sb.velocity_band, z_tip_reference=z_tip,
                                     radiation_damping=sb.radiation_damping, soil_density=sb.soil_density,
                                     water_density=cfg.sea.water_density, gravity=cfg.sea.gravity)
        except (SeabedCurveError, ValueError) as exc:
            # a bad curve file is bad input: one line naming the file and line
            tried = "" if Path(curves_path).is_absolute() else f" (relative paths: {_search_text(curves_path, base_dir)})"
            where = "" if section == "seabed" else f" (leg {leg_index})"
            raise InputError([(section, key, curves_path, f"{exc}{tried}{where}")]) from None
        logger.info("seabed curves from %s", folder)
        problems = []
        checks = [("leg", "spudcanRadius", cfg.leg.spudcan_radius, params.spudcan.radius, "spudcan_radius_m"),
                  ("leg", "spudcanHeight", cfg.leg.spudcan_height, params.spudcan.height, "spudcan_height_m"),
                  ("seabed", "shearModulus", sb.shear_modulus, params.shear_modulus, "soil_shear_modulus"),
                  ("seabed", "poissonRatio", sb.poisson_ratio, params.poisson_ratio, "soil_poisson_ratio")]
        for section, key, value, header, name in checks:
            if not math.isclose(value, header, rel_tol=1e-9, abs_tol=1e-12):
                problems.append((section, key, value,
                                 f"the seabed curves in {folder} were generated with {name}={header!r}; "
                                 f"set {key} = {header!r} or regenerate the curves "
                                 f"(python -m salacia.seabed.curves generate ...)"))
        if sb.radiation_damping != "none" and sb.model != "yield_surface":
            problems.append(("seabed", "radiationDamping", sb.radiation_damping,
                             f"the radiation dashpot belongs to model = yield_surface, not {sb.model}"))
        if problems:
            raise InputError(problems, "config vs seabed curves")
        return params

    def arrays(self) -> SeabedArrays:
        """The compiled arguments of `seabed_reaction` and `update_history`."""
        c = self.curves
        return SeabedArrays(
            p_v=c.p_vertical, v_v=c.v_vertical, k_v=self.k_v, p_h=c.p_horizontal, u_h=c.u_horizontal,
            h_h=c.h_horizontal, p_r=c.p_rotational, th_r=c.theta_rotational, m_r=c.m_rotational,
            u_yield=self.u_yield, th_yield=self.th_yield, law=int(self.law), origin=int(self.origin),
            v_band=float(self.v_band), omega_band=float(self.omega_band), arm=float(self.arm))

    def yield_arrays(self):
        """The compiled arguments of the yield-surface kernels (`YieldSurfaceArrays`, with the
        dashpot c_v [N s/m], 0 unless ``radiationDamping = lysmer``)."""
        return self.yield_surface.arrays()
