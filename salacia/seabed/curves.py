"""Seabed penetration curves of a spudcan: generation, CSV files, command line (docs/theory/seabed.md).

One job: turn soil parameters into the three curves the contact law reads, and read and
write them.  Run once, offline; a simulation uses this module only while building
`salacia.seabed.laws.SeabedParams` (`load_curves`, `bearing_geometry`, `elastic_stiffness`),
never during the time integration.

* **Vertical** bearing capacity V(p) of a spudcan with a conical underside (ISO 19905-1
  A.9.3 / SNAME T&R 5-5A §6.2): sand with N_q, N_γ, shape and depth factors; clay with
  Skempton's N_c and its depth factor; sand over clay with the Hanna & Meyerhof
  punching-shear check.
* **Horizontal and rotational** branches H(u, p), M(θ, p) from the elastic stiffnesses
  of a rigid circular footing (SNAME 5-5A §5.5) capped by the sliding and moment
  capacities (SNAME 5-5A §6.3).
* `generate_curves`, `write_curves`, `load_curves` (validating reader, raises
  `SeabedCurveError` naming file and line);
  ``python -m salacia.seabed.curves generate --soil NAME --out DIR``.

Conventions: p is the depth of the spudcan *tip* below the seabed; forces and moments
in the curves are magnitudes >= 0; SI units (angles of the soil in degrees, as in soil
reports).  Formulas, file format, shipped soils and the regeneration commands:
seabed_curves/README.md.  The contact law that uses the curves: `salacia.seabed.laws`.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from salacia.checks import check_range as _check

__all__ = [
    "SeabedCurveError",
    "Soil",
    "Spudcan",
    "SeabedCurves",
    "SOILS",
    "FILE_NAMES",
    "bearing_geometry",
    "sand_bearing_factors",
    "clay_bearing_factor",
    "vertical_capacity",
    "horizontal_capacity",
    "moment_capacity",
    "elastic_stiffness",
    "default_displacement_axis",
    "default_rotation_axis",
    "generate_curves",
    "write_curves",
    "load_curves",
    "main",
]

FORMAT_LINE = "# salacia seabed curves v1"
FILE_NAMES = {"vertical": "seabedVertical.csv",
              "horizontal": "seabedHorizontal.csv",
              "rotational": "seabedRotational.csv"}
HEADERS = {"vertical": "penetration_m,vertical_force_N",
           "horizontal": "penetration_m|horizontal_displacement_m:horizontal_force_N",
           "rotational": "penetration_m|rotation_rad:moment_Nm"}


class SeabedCurveError(ValueError):
    """A seabed curve file that cannot be used; names the file and, where known, the line."""

    def __init__(self, path, line: int | None, message: str):
        self.path = str(path)
        self.line = line
        where = f"{self.path}, line {line}" if line is not None else self.path
        super().__init__(f"{where}: {message}")


# --------------------------------------------------------------------------- soil, spudcan


@dataclass(frozen=True)
class Soil:
    """Soil profile for the curve generator (SI units, angles in degrees as in soil reports).

    ``kind``: ``sand`` (drained, φ'), ``clay`` (undrained, s_u = s_u0 + k z) or
    ``sand_over_clay`` (a sand layer of ``sand_thickness`` on clay; z of the clay
    strength measured from the top of the clay).

    Attributes
    ----------
    friction_angle_deg : sand φ' [deg]
    interface_friction_angle_deg : spudcan-sand sliding angle δ [deg] (SNAME: φ' − 5°)
    unit_weight_sand : submerged unit weight γ'_s [N/m^3]
    shear_strength : clay s_u at the top of the clay [Pa]
    shear_strength_gradient : k [Pa/m]
    unit_weight_clay : γ'_c [N/m^3]
    sand_thickness : sand layer thickness h_s [m] (sand_over_clay)
    punching_coefficient : K_s tanφ' of Hanna & Meyerhof (1980) punching shear [-]
    moment_factor_sand, moment_factor_clay : m_0 in M_max = m_0 B V [-]
    shear_modulus : G of the foundation's elastic response [Pa]
    poisson_ratio : ν of the foundation's elastic response [-]
    """

    name: str
    kind: str
    friction_angle_deg: float = 0.0
    interface_friction_angle_deg: float = 0.0
    unit_weight_sand: float = 0.0
    shear_strength: float = 0.0
    shear_strength_gradient: float = 0.0
    unit_weight_clay: float = 0.0
    sand_thickness: float = 0.0
    punching_coefficient: float = 0.0
    moment_factor_sand: float = 0.075
    moment_factor_clay: float = 0.083
    shear_modulus: float = 20.0e6
    poisson_ratio: float = 0.3

    def __post_init__(self):
        if self.kind not in ("sand", "clay", "sand_over_clay"):
            raise ValueError(f"soil kind = {self.kind!r}: allowed sand | clay | sand_over_clay")
        if self.kind in ("sand", "sand_over_clay"):
            _check("friction_angle_deg", self.friction_angle_deg, 0.0, 50.0, lo_open=True, unit="deg")
            _check("interface_friction_angle_deg", self.interface_friction_angle_deg, 0.0,
                   self.friction_angle_deg, lo_open=True, unit="deg")
            _check("unit_weight_sand", self.unit_weight_sand, 0.0, 3.0e4, lo_open=True, unit="N/m^3")
            _check("moment_factor_sand", self.moment_factor_sand, 0.0, 1.0, lo_open=True)
        if self.kind in ("clay", "sand_over_clay"):
            _check("shear_strength", self.shear_strength, 0.0, 1.0e7, lo_open=True, unit="Pa")
            _check("shear_strength_gradient", self.shear_strength_gradient, 0.0, 1.0e6, unit="Pa/m")
            _check("unit_weight_clay", self.unit_weight_clay, 0.0, 3.0e4, lo_open=True, unit="N/m^3")
            _check("moment_factor_clay", self.moment_factor_clay, 0.0, 1.0, lo_open=True)
        if self.kind == "sand_over_clay":
            _check("sand_thickness", self.sand_thickness, 0.0, 1.0e3, lo_open=True, unit="m")
            _check("punching_coefficient", self.punching_coefficient, 0.0, 20.0, lo_open=True)
        _check("shear_modulus", self.shear_modulus, 0.0, None, lo_open=True, unit="Pa")
        _check("poisson_ratio", self.poisson_ratio, 0.0, 0.5, hi_open=True)

    def metadata(self) -> dict[str, str]:
        """Header metadata (``key=value``) of a curve set generated from this soil."""
        keys = ["kind", "shear_modulus", "poisson_ratio"]
        if self.kind in ("sand", "sand_over_clay"):
            keys += ["friction_angle_deg", "interface_friction_angle_deg", "unit_weight_sand",
                     "moment_factor_sand"]
        if self.kind in ("clay", "sand_over_clay"):
            keys += ["shear_strength", "shear_strength_gradient", "unit_weight_clay",
                     "moment_factor_clay"]
        if self.kind == "sand_over_clay":
            keys += ["sand_thickness", "punching_coefficient"]
        out = {"soil": self.name}
        out.update({f"soil_{k}": _fmt(getattr(self, k)) for k in keys})
        return out


@dataclass(frozen=True)
class Spudcan:
    """Spudcan geometry: radius R [m], height h [m], underside cone angle α [rad] from horizontal.

    The underside is a cone of height R tanα (13° default: 1.85 m for R = 8 m) with its
    tip on the leg axis; the node of the leg model sits at the spudcan's centre, h/2
    above the tip.
    """

    radius: float = 8.0
    height: float = 2.5
    underside_angle: float = math.radians(13.0)

    def __post_init__(self):
        _check("spudcan radius", self.radius, 0.0, None, lo_open=True, unit="m")
        _check("spudcan height", self.height, 0.0, None, lo_open=True, unit="m")
        _check("spudcan underside angle", math.degrees(self.underside_angle), 0.0, 60.0,
               lo_open=True, unit="deg")
        if self.cone_height > self.height:
            raise ValueError(f"spudcan underside cone height R tanα = {self.cone_height:.3f} m "
                             f"exceeds the spudcan height {self.height} m; allowed α <= "
                             f"{math.degrees(math.atan(self.height / self.radius)):.2f} deg")

    @property
    def cone_height(self) -> float:
        """Height of the conical underside R tanα [m]."""
        return self.radius * math.tan(self.underside_angle)

    @property
    def diameter(self) -> float:
        return 2.0 * self.radius

    @classmethod
    def from_config(cls, cfg, underside_angle_deg: float = 13.0) -> "Spudcan":
        return cls(cfg.leg.spudcan_radius, cfg.leg.spudcan_height, math.radians(underside_angle_deg))

    def metadata(self) -> dict[str, str]:
        return {"spudcan_radius_m": _fmt(self.radius), "spudcan_height_m": _fmt(self.height),
                "spudcan_underside_angle_deg": _fmt(math.degrees(self.underside_angle))}


# The shipped soils (seabed_curves/README.md gives the sources of the numbers).
SOILS: dict[str, Soil] = {
    # medium dense silica sand; docs/theory/seabed.md: φ' 30°, γ' 10 kN/m^3; δ = φ' − 5° (SNAME 5-5A)
    "medium_dense_sand": Soil("medium_dense_sand", "sand", friction_angle_deg=30.0,
                              interface_friction_angle_deg=25.0, unit_weight_sand=10.0e3,
                              moment_factor_sand=0.075, shear_modulus=20.0e6, poisson_ratio=0.3),
    # normally consolidated soft clay, s_u = 10 kPa + 1.5 kPa/m, G ≈ 250 s_u, undrained ν ≈ 0.49
    "soft_clay": Soil("soft_clay", "clay", shear_strength=10.0e3, shear_strength_gradient=1.5e3,
                      unit_weight_clay=6.0e3, moment_factor_clay=0.083, shear_modulus=2.5e6,
                      poisson_ratio=0.49),
    # 5 m dense sand over soft clay: the punch-through case
    "sand_over_soft_clay": Soil("sand_over_soft_clay", "sand_over_clay", friction_angle_deg=35.0,
                                interface_friction_angle_deg=30.0, unit_weight_sand=10.0e3,
                                shear_strength=15.0e3, shear_strength_gradient=1.5e3,
                                unit_weight_clay=6.0e3, sand_thickness=5.0,
                                punching_coefficient=2.5, moment_factor_sand=0.075,
                                moment_factor_clay=0.083, shear_modulus=10.0e6, poisson_ratio=0.35),
}


# --------------------------------------------------------------------------- bearing capacity


def bearing_geometry(spudcan: Spudcan, p):
    """Bearing diameter B, area A and bearing depth D at tip penetration ``p``.

    While the cone enters (p <= R tanα) the widest section in contact is at the seabed:
    B = 2p/tanα, D = 0 (ISO 19905-1 A.9.3.2.1: B at the uppermost part of the bearing
    area in contact, D the depth of the maximum bearing area).  Then B = 2R and
    D = p − R tanα.  Returns arrays ``(B [m], A [m^2], D [m])`` shaped like ``p``.
    """
    p = np.maximum(np.asarray(p, dtype=float), 0.0)
    h_cone = spudcan.cone_height
    r = np.where(p < h_cone, p / math.tan(spudcan.underside_angle), spudcan.radius)
    depth = np.maximum(p - h_cone, 0.0)
    return 2.0 * r, math.pi * r**2, depth


def sand_bearing_factors(phi: float):
    """N_q = e^{π tanφ} tan²(45° + φ/2), N_γ = 2(N_q + 1) tanφ (SNAME 5-5A eq. 6.4-6.5).

    ``phi`` in radians; returns ``(N_q, N_γ)``.
    """
    nq = math.exp(math.pi * math.tan(phi)) * math.tan(math.pi / 4 + phi / 2) ** 2
    return nq, 2.0 * (nq + 1.0) * math.tan(phi)


def _sand_pressure(phi: float, gamma: float, b, depth):
    """Sand bearing pressure q = 0.5γ'B N_γ s_γ d_γ + p'_0 N_q s_q d_q [Pa] (SNAME 5-5A eq. 6.3).

    Circular footing: s_γ = 0.6, s_q = 1 + tanφ, d_γ = 1,
    d_q = 1 + 2tanφ(1 − sinφ)² κ with κ = D/B (D <= B) or arctan(D/B) (D > B);
    p'_0 = γ'D (Brinch Hansen / Vesić factors as adopted by SNAME and ISO 19905-1 A.9.3.2.3).
    """
    nq, ng = sand_bearing_factors(phi)
    b = np.asarray(b, dtype=float)
    depth = np.asarray(depth, dtype=float)
    ratio = np.divide(depth, b, out=np.zeros_like(b + depth), where=b > 0)
    kappa = np.where(ratio <= 1.0, ratio, np.arctan(ratio))
    d_q = 1.0 + 2.0 * math.tan(phi) * (1.0 - math.sin(phi)) ** 2 * kappa
    s_q = 1.0 + math.tan(phi)
    return 0.5 * gamma * b * ng * 0.6 + gamma * depth * nq * s_q * d_q


def clay_bearing_factor(depth, b):
    """Skempton's N_c of a circular footing, 6(1 + 0.2 D/B) <= 9 (SNAME 5-5A eq. 6.1).

    Includes the shape factor (6 ≈ 5.14·1.17 at the surface) and the depth factor.
    """
    depth = np.asarray(depth, dtype=float)
    b = np.asarray(b, dtype=float)
    ratio = np.divide(depth, b, out=np.zeros_like(b + depth), where=b > 0)
    return np.minimum(6.0 * (1.0 + 0.2 * ratio), 9.0)


def vertical_capacity(soil: Soil, spudcan: Spudcan, p):
    """Vertical bearing capacity V(p) [N] at tip penetration ``p`` [m] (vectorised).

    sand: V = q_sand A.  clay: V = (s_u N_c + p'_0) A, s_u at the bearing depth
    (SNAME 5-5A eq. 6.1, gross capacity, no backflow).  sand over clay: while the bearing
    depth D is in the sand, V = min(V_sand, V_punch) with the punching-shear capacity
    (Hanna & Meyerhof 1980; SNAME 5-5A eq. 6.8; ISO 19905-1 A.9.3.2.6)
    ``V_punch = A [s_u N_c(h_s) + γ'_s D + 2 (H/B)(H γ'_s + 2 p'_0) K_s tanφ]``,
    H = h_s − D the sand below the bearing level, p'_0 = γ'_s D; once D >= h_s, the clay
    capacity with overburden γ'_s h_s + γ'_c (D − h_s).  V_punch at H = 0 equals the clay
    capacity, so the curve is continuous through the interface.
    """
    b, area, depth = bearing_geometry(spudcan, p)
    if soil.kind == "sand":
        return _sand_pressure(math.radians(soil.friction_angle_deg), soil.unit_weight_sand,
                              b, depth) * area
    if soil.kind == "clay":
        s_u = soil.shear_strength + soil.shear_strength_gradient * depth
        return (s_u * clay_bearing_factor(depth, b) + soil.unit_weight_clay * depth) * area
    h_s, g_s, g_c = soil.sand_thickness, soil.unit_weight_sand, soil.unit_weight_clay
    v_sand = _sand_pressure(math.radians(soil.friction_angle_deg), g_s, b, depth) * area
    h = np.maximum(h_s - depth, 0.0)
    ratio = np.divide(h, b, out=np.zeros_like(b), where=b > 0)
    q_punch = (soil.shear_strength * clay_bearing_factor(h_s, b) + g_s * depth
               + 2.0 * ratio * (h * g_s + 2.0 * g_s * depth) * soil.punching_coefficient)
    v_two_layer = np.minimum(v_sand, q_punch * area)
    z_clay = np.maximum(depth - h_s, 0.0)
    q_clay = ((soil.shear_strength + soil.shear_strength_gradient * z_clay)
              * clay_bearing_factor(depth, b) + g_s * h_s + g_c * z_clay)
    return np.where(depth < h_s, v_two_layer, q_clay * area)


def _base_in_sand(soil: Soil, spudcan: Spudcan, p):
    _, _, depth = bearing_geometry(spudcan, p)
    if soil.kind == "sand":
        return np.ones_like(depth, dtype=bool)
    if soil.kind == "clay":
        return np.zeros_like(depth, dtype=bool)
    return depth < soil.sand_thickness


def horizontal_capacity(soil: Soil, spudcan: Spudcan, p):
    """Sliding capacity H_max(p) [N]: V(p) tanδ on sand, s_u A on clay (SNAME 5-5A §6.3.4)."""
    b, area, depth = bearing_geometry(spudcan, p)
    v = vertical_capacity(soil, spudcan, p)
    h_sand = v * math.tan(math.radians(soil.interface_friction_angle_deg or 0.0))
    if soil.kind == "sand_over_clay":
        z_clay = np.maximum(depth - soil.sand_thickness, 0.0)
    else:
        z_clay = depth
    h_clay = (soil.shear_strength + soil.shear_strength_gradient * z_clay) * area
    return np.where(_base_in_sand(soil, spudcan, p), h_sand, h_clay)


def moment_capacity(soil: Soil, spudcan: Spudcan, p):
    """Moment capacity M_max(p) = m_0 B V(p) [N m]; m_0 = 0.075 sand (SNAME 5-5A), 0.083 clay (our choice)."""
    b, _, _ = bearing_geometry(spudcan, p)
    v = vertical_capacity(soil, spudcan, p)
    m0 = np.where(_base_in_sand(soil, spudcan, p), soil.moment_factor_sand, soil.moment_factor_clay)
    return m0 * b * v


def elastic_stiffness(shear_modulus: float, poisson_ratio: float, b):
    """Rigid circular footing on an elastic half-space, diameter B (SNAME 5-5A eq. 5.5-5.7).

    Returns ``(K_V, K_H, K_R)``: K_V = 2GB/(1−ν) [N/m], K_H = 16GB(1−ν)/(7−8ν) [N/m],
    K_R = GB³/(3(1−ν)) [N m/rad].
    """
    g, nu = shear_modulus, poisson_ratio
    b = np.asarray(b, dtype=float)
    return (2.0 * g * b / (1.0 - nu), 16.0 * g * b * (1.0 - nu) / (7.0 - 8.0 * nu),
            g * b**3 / (3.0 * (1.0 - nu)))


# --------------------------------------------------------------------------- curves


@dataclass(frozen=True, eq=False)
class SeabedCurves:
    """The three penetration curves of a soil (arrays; SI units).

    Attributes
    ----------
    p_vertical : (n_v,) penetration axis of V [m], strictly increasing from 0
    v_vertical : (n_v,) vertical force V(p) [N]
    p_horizontal, u_horizontal, h_horizontal : (n_h,), (n_u,), (n_h, n_u) H(u, p) [N], u >= 0
    p_rotational, theta_rotational, m_rotational : (n_r,), (n_t,), (n_r, n_t) M(θ, p) [N m], θ >= 0
    metadata : header ``key=value`` pairs (soil, spudcan, generator arguments)
    folder : where they were read from ('' if generated)
    """

    p_vertical: np.ndarray
    v_vertical: np.ndarray
    p_horizontal: np.ndarray
    u_horizontal: np.ndarray
    h_horizontal: np.ndarray
    p_rotational: np.ndarray
    theta_rotational: np.ndarray
    m_rotational: np.ndarray
    metadata: dict = field(default_factory=dict)
    folder: str = ""

    def equals(self, other: "SeabedCurves") -> bool:
        """Same arrays (bit for bit) and same metadata."""
        names = ["p_vertical", "v_vertical", "p_horizontal", "u_horizontal", "h_horizontal",
                 "p_rotational", "theta_rotational", "m_rotational"]
        return (all(np.array_equal(getattr(self, n), getattr(other, n)) for n in names)
                and self.metadata == other.metadata)


def _fmt(x) -> str:
    if isinstance(x, str):
        return x
    return repr(float(x))


def default_displacement_axis(n_columns: int = 41, u_min: float = 1e-5, u_max: float = 1.0):
    """Column axis of H: 0 then geometric from u_min to u_max [m] (resolves small yield displacements)."""
    return np.concatenate([[0.0], np.geomspace(u_min, u_max, n_columns - 1)])


def default_rotation_axis(n_columns: int = 41, theta_min: float = 1e-6, theta_max: float = 0.2):
    """Column axis of M: 0 then geometric from theta_min to theta_max [rad]."""
    return np.concatenate([[0.0], np.geomspace(theta_min, theta_max, n_columns - 1)])


def generate_curves(soil: Soil, spudcan: Spudcan, p_max: float = 20.0, n_points: int = 401,
                    n_columns: int = 41, command: str = "") -> SeabedCurves:
    """Penetration curves of ``soil`` for ``spudcan`` on ``n_points`` penetrations in [0, p_max].

    V(p) from `vertical_capacity`; H(u, p) = min(K_H(p) u, H_max(p)) and
    M(θ, p) = min(K_R(p) θ, M_max(p)): the elastic footing stiffness of the current
    bearing diameter B(p), capped by the sliding and moment capacities (elastic-perfectly
    plastic, docs/theory/seabed.md).  ``command`` is recorded in the header.

    The columns are one geometric axis shared by all rows (ratio 1.34 at 41 columns), so
    the interpolated row rises along a secant from the last elastic column to the first
    column at the cap: its yield (`salacia.seabed.laws.row_yield`) is up to 1.34 × H_max/K_H
    and the memory law's unloading right after slip starts on that softer secant.  More
    columns shrink it.
    """
    _check("p_max", p_max, 0.0, 1.0e3, lo_open=True, unit="m")
    if not (isinstance(n_points, (int, np.integer)) and 2 <= n_points <= 100_000):
        raise ValueError(f"n_points = {n_points!r} out of range: allowed integers [2, 100000]")
    if not (isinstance(n_columns, (int, np.integer)) and 3 <= n_columns <= 1000):
        raise ValueError(f"n_columns = {n_columns!r} out of range: allowed integers [3, 1000]")
    p = np.linspace(0.0, p_max, n_points)
    b, _, _ = bearing_geometry(spudcan, p)
    _, k_h, k_r = elastic_stiffness(soil.shear_modulus, soil.poisson_ratio, b)
    u = default_displacement_axis(n_columns)
    th = default_rotation_axis(n_columns)
    h = np.minimum(k_h[:, None] * u[None, :], horizontal_capacity(soil, spudcan, p)[:, None])
    m = np.minimum(k_r[:, None] * th[None, :], moment_capacity(soil, spudcan, p)[:, None])
    meta = {**soil.metadata(), **spudcan.metadata(), "p_max_m": _fmt(p_max),
            "n_points": str(int(n_points)), "n_columns": str(int(n_columns))}
    if command:
        meta["command"] = command
    return SeabedCurves(p, vertical_capacity(soil, spudcan, p), p, u, h, p, th, m, meta)


def write_curves(folder, curves: SeabedCurves) -> list[Path]:
    """Write seabedVertical.csv, seabedHorizontal.csv, seabedRotational.csv into ``folder``.

    Format (seabed_curves/README.md): line 1 ``# salacia seabed curves v1``; comment lines
    ``# key=value; key=value`` (the same metadata in all three files, plus ``file=``); the
    units header; data rows.  Numbers are written with 17 significant digits so a
    written set reloads bit for bit.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    meta_lines = _meta_lines(curves.metadata)
    paths = []
    tables = {
        "vertical": (None, np.column_stack([curves.p_vertical, curves.v_vertical])),
        "horizontal": (curves.u_horizontal, np.column_stack([curves.p_horizontal, curves.h_horizontal])),
        "rotational": (curves.theta_rotational, np.column_stack([curves.p_rotational, curves.m_rotational])),
    }
    for kind, (columns, rows) in tables.items():
        header = HEADERS[kind]
        if columns is not None:
            header += "," + ",".join(_fmt(c) for c in columns)
        text = [FORMAT_LINE, f"# file={kind}", *meta_lines, header]
        text += [",".join(_fmt(v) for v in row) for row in rows]
        path = folder / FILE_NAMES[kind]
        path.write_text("\n".join(text) + "\n", encoding="utf-8")
        paths.append(path)
    return paths


def _meta_lines(meta: dict[str, str]) -> list[str]:
    items = [f"{k}={v}" for k, v in meta.items()]
    for item in items:
        if ";" in item or "\n" in item:
            raise ValueError(f"metadata entry {item!r} may not contain ';' or a newline")
    return ["# " + "; ".join(items[i:i + 4]) for i in range(0, len(items), 4)]


def _parse_number(path, line_no: int, text: str, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise SeabedCurveError(path, line_no, f"{what} {text.strip()!r} is not a number") from None
    if not math.isfinite(value):
        raise SeabedCurveError(path, line_no, f"{what} {text.strip()!r} is not finite")
    return value


#: Plausibility bounds of the curve axes and values (SI units; a value beyond one is
#: almost surely in other units): penetration [m] (mm would give thousands), horizontal
#: displacement [m], rotation [rad] (degrees would exceed π/2), and the deepest vertical
#: capacity [N] (kN or MN would give a spudcan that cannot carry a tonne).
PLAUSIBLE_MAX_PENETRATION = 200.0
PLAUSIBLE_MAX_DISPLACEMENT = 10.0
PLAUSIBLE_MAX_ROTATION = math.pi / 2.0
PLAUSIBLE_MIN_VERTICAL_CAPACITY = 1.0e4


def _declared_count(path, meta, meta_line, key: str) -> int:
    if key not in meta:
        raise SeabedCurveError(path, None, f"metadata {key}= missing: the header must declare the number "
                                           f"of {'rows' if key == 'n_points' else 'columns'} (format v1, "
                                           f"seabed_curves/README.md), so that a truncated file cannot load")
    try:
        n = int(meta[key])
    except ValueError:
        n = -1
    if n < 2:
        raise SeabedCurveError(path, meta_line[key], f"metadata {key}={meta[key]!r}: expected an integer >= 2")
    return n


def _read_file(path: Path, kind: str):
    """One curve file → (metadata, column axis or None, rows array (n, 1 + n_cols)).

    Besides the row format: the header's declared ``n_points`` (rows) and, for the
    tables, ``n_columns`` must match what the file holds (a truncated file cannot load),
    ``p_max_m`` (when given) must be the last penetration, and the axes and values must be
    plausible in SI units (`PLAUSIBLE_MAX_PENETRATION` ...).
    """
    if not path.is_file():
        raise SeabedCurveError(path, None, "file not found")
    data = path.read_bytes()
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise SeabedCurveError(path, line, f"byte 0x{data[exc.start]:02x} is not UTF-8") from None
    lines = text.splitlines()
    if not lines or lines[0].strip() != FORMAT_LINE:
        found = lines[0].strip() if lines else "an empty file"
        raise SeabedCurveError(path, 1, f"expected the format line {FORMAT_LINE!r}, found {found!r}")
    meta: dict[str, str] = {}
    meta_line: dict[str, int] = {}
    i = 1
    while i < len(lines) and lines[i].lstrip().startswith("#"):
        body = lines[i].lstrip()[1:].strip()
        for item in filter(None, (s.strip() for s in body.split(";"))):
            if "=" not in item:
                raise SeabedCurveError(path, i + 1, f"metadata item {item!r} is not key=value")
            key, value = item.split("=", 1)
            meta[key.strip()] = value.strip()
            meta_line[key.strip()] = i + 1
        i += 1
    if meta.get("file") != kind:
        raise SeabedCurveError(path, None, f"metadata file={meta.get('file')!r}, expected file={kind}")
    if i >= len(lines):
        raise SeabedCurveError(path, i, f"missing units header {HEADERS[kind]!r}")
    header_no = i + 1
    cells = [c.strip() for c in lines[i].split(",")]
    expected = HEADERS[kind]
    columns = None
    if kind == "vertical":
        if ",".join(cells) != expected:
            raise SeabedCurveError(path, header_no, f"expected units header {expected!r}, found {lines[i].strip()!r}")
        n_fields = 2
    else:
        if cells[0] != expected:
            raise SeabedCurveError(path, header_no, f"expected units header starting {expected!r}, "
                                                    f"found {cells[0]!r}")
        if len(cells) < 3:
            raise SeabedCurveError(path, header_no, "a table needs at least 2 displacement columns")
        columns = np.array([_parse_number(path, header_no, c, "column value") for c in cells[1:]])
        if columns[0] != 0.0:
            raise SeabedCurveError(path, header_no, f"the first column must be at 0, found {columns[0]!r}")
        bad = np.nonzero(np.diff(columns) <= 0.0)[0]
        if bad.size:
            raise SeabedCurveError(path, header_no, f"column axis not strictly increasing at column "
                                                    f"{bad[0] + 2} ({columns[bad[0]]!r} then {columns[bad[0] + 1]!r})")
        n_fields = 1 + columns.size
    rows, numbers = [], []
    for j in range(i + 1, len(lines)):
        text = lines[j].strip()
        if not text:
            continue
        if text.startswith("#"):
            raise SeabedCurveError(path, j + 1, "comment line after the units header")
        fields_ = text.split(",")
        if len(fields_) != n_fields:
            raise SeabedCurveError(path, j + 1, f"malformed row: {len(fields_)} fields, expected {n_fields}")
        values = [_parse_number(path, j + 1, f, "value") for f in fields_]
        if values[0] < 0.0:
            raise SeabedCurveError(path, j + 1, f"negative penetration {values[0]!r}")
        if rows and values[0] <= rows[-1][0]:
            raise SeabedCurveError(path, j + 1, f"penetration axis not strictly increasing: "
                                                f"{values[0]!r} after {rows[-1][0]!r}")
        negative = [v for v in values[1:] if v < 0.0]
        if negative:
            raise SeabedCurveError(path, j + 1, f"negative force/moment {negative[0]!r}; the curves "
                                                f"hold magnitudes >= 0")
        if columns is not None and values[1] != 0.0:
            raise SeabedCurveError(path, j + 1, f"force at zero displacement must be 0, found {values[1]!r}")
        rows.append(values)
        numbers.append(j + 1)
    if len(rows) < 2:
        raise SeabedCurveError(path, None, f"needs at least 2 data rows, found {len(rows)}")
    if rows[0][0] != 0.0:
        raise SeabedCurveError(path, numbers[0], f"the penetration axis must start at 0, found {rows[0][0]!r}")
    last_line = len(lines)
    n_points = _declared_count(path, meta, meta_line, "n_points")
    if len(rows) != n_points:
        what = "truncated" if len(rows) < n_points else "longer than declared"
        raise SeabedCurveError(path, last_line, f"{what}: {len(rows)} data rows (last at line {numbers[-1]}), "
                                                f"the header declares n_points={n_points} "
                                                f"(line {meta_line['n_points']})")
    if columns is not None:
        n_columns = _declared_count(path, meta, meta_line, "n_columns")
        if columns.size != n_columns:
            raise SeabedCurveError(path, header_no, f"{columns.size} columns in the units header, the "
                                                    f"metadata declares n_columns={n_columns} "
                                                    f"(line {meta_line['n_columns']})")
    if "p_max_m" in meta:
        try:
            p_max = float(meta["p_max_m"])
        except ValueError:
            raise SeabedCurveError(path, meta_line["p_max_m"], f"metadata p_max_m={meta['p_max_m']!r} "
                                                               f"is not a number") from None
        if not math.isclose(rows[-1][0], p_max, rel_tol=1e-9, abs_tol=1e-12):
            raise SeabedCurveError(path, numbers[-1], f"last penetration {rows[-1][0]!r} m, the header "
                                                      f"declares p_max_m={meta['p_max_m']} (line "
                                                      f"{meta_line['p_max_m']}): truncated or edited")
    if rows[-1][0] > PLAUSIBLE_MAX_PENETRATION:
        raise SeabedCurveError(path, numbers[-1], f"penetration {rows[-1][0]!r} m is implausible (> "
                                                  f"{PLAUSIBLE_MAX_PENETRATION:g} m): the curves are in metres, not mm")
    if kind == "horizontal" and columns[-1] > PLAUSIBLE_MAX_DISPLACEMENT:
        raise SeabedCurveError(path, header_no, f"displacement column {columns[-1]!r} m is implausible (> "
                                                f"{PLAUSIBLE_MAX_DISPLACEMENT:g} m): the columns are in metres, not mm")
    if kind == "rotational" and columns[-1] > PLAUSIBLE_MAX_ROTATION:
        raise SeabedCurveError(path, header_no, f"rotation column {columns[-1]!r} rad is implausible (> π/2): "
                                                f"the columns are in radians, not degrees")
    if kind == "vertical" and max(r[1] for r in rows) < PLAUSIBLE_MIN_VERTICAL_CAPACITY:
        raise SeabedCurveError(path, None, f"largest vertical force {max(r[1] for r in rows)!r} N is implausible "
                                           f"(< {PLAUSIBLE_MIN_VERTICAL_CAPACITY:g} N): the forces are in newtons, "
                                           f"not kN or MN")
    return meta, columns, np.array(rows)


def load_curves(folder) -> SeabedCurves:
    """Read and validate the three curve files in ``folder``; raises `SeabedCurveError`.

    Checks: format line, ``key=value`` metadata, the units header, row lengths, finite
    numbers, strictly increasing penetration (from 0) and column axes (from 0),
    non-negative values, zero force at zero displacement, the declared row and column
    counts (``n_points``, ``n_columns``) and ``p_max_m``, plausible SI magnitudes, and
    identical metadata in the three files.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise SeabedCurveError(folder, None, "seabed curve folder not found")
    data = {kind: _read_file(folder / name, kind) for kind, name in FILE_NAMES.items()}
    metas = {kind: {k: v for k, v in d[0].items() if k != "file"} for kind, d in data.items()}
    ref = metas["vertical"]
    for kind in ("horizontal", "rotational"):
        for key in sorted(set(ref) | set(metas[kind])):
            if ref.get(key) != metas[kind].get(key):
                raise SeabedCurveError(folder / FILE_NAMES[kind], None,
                                       f"metadata {key}={metas[kind].get(key)!r} differs from "
                                       f"{FILE_NAMES['vertical']} ({key}={ref.get(key)!r}); the three "
                                       f"files must come from one generation")
    v, h, r = data["vertical"][2], data["horizontal"], data["rotational"]
    return SeabedCurves(v[:, 0], v[:, 1], h[2][:, 0], h[1], h[2][:, 1:], r[2][:, 0], r[1],
                        r[2][:, 1:], ref, str(folder))


# --------------------------------------------------------------------------- command line


def main(argv=None) -> int:
    """``python -m salacia.seabed.curves generate --soil NAME --out DIR [...]``."""
    parser = argparse.ArgumentParser(prog="python -m salacia.seabed.curves",
                                     description="Seabed penetration curves (docs/theory/seabed.md).")
    sub = parser.add_subparsers(dest="command", required=True)
    gen = sub.add_parser("generate", help="generate and write a curve set")
    gen.add_argument("--soil", required=True, choices=sorted(SOILS))
    gen.add_argument("--out", required=True, help="output folder")
    gen.add_argument("--radius", type=float, default=8.0, help="spudcan radius [m] ([leg] spudcanRadius)")
    gen.add_argument("--height", type=float, default=2.5, help="spudcan height [m] ([leg] spudcanHeight)")
    gen.add_argument("--underside-angle", type=float, default=13.0, help="underside cone angle [deg]")
    gen.add_argument("--p-max", type=float, default=20.0, help="deepest penetration [m]")
    gen.add_argument("--n-points", type=int, default=401, help="penetration rows")
    gen.add_argument("--n-columns", type=int, default=41, help="displacement/rotation columns")
    args = parser.parse_args(argv)
    try:
        spudcan = Spudcan(args.radius, args.height, math.radians(args.underside_angle))
        command = "python -m salacia.seabed.curves " + " ".join(argv if argv is not None else sys.argv[1:])
        curves = generate_curves(SOILS[args.soil], spudcan, args.p_max, args.n_points,
                                 args.n_columns, command=command)
    except ValueError as exc:
        parser.error(str(exc))
    for path in write_curves(args.out, curves):
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
