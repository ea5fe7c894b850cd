"""Validation figures of the sub-models (thesis Appendix C, Figures C.1-C.8 equivalents).

    python tools/validation_figures.py [--out DIR] [--format png|pdf] [--dpi DPI] [--fast]
                                 [--only krause hull fe ...] [--cache-dir DIR]
                                 [--panel-size M] [--n-omega N]

- Krause et al. (2013) 2250 hp machine, direct-on-line free acceleration then a step of
  the base torque T_B (thesis C.2.1): torque (C.1), speed (C.2), rotor currents (C.3),
  stator currents (C.4), torque-speed (C.5) with the equivalent-circuit curve and the
  quasi-static points of the dynamic model.
- Hull BEM (Capytaine, thesis C.3): diagonal added mass (C.6), radiation damping (C.7)
  with the Haskind far-field damping as an independent check, excitation amplitude (C.8)
  with the long-wave limit |X_3| → ρ g L B.  ``--fast``: 2 m panels, 15 frequencies;
  results are cached (netCDF) so a second call does not solve again.
- FE cantilever (thesis C.1): tip-loaded vertical Timoshenko cantilever against the exact
  Timoshenko deflection, and bending frequencies against Euler-Bernoulli.

Each figure is written to ``<out>/<name>.<format>`` (default ``output/validation``);
``checks.csv`` lists each model number next to its reference (printed too).
"""

from __future__ import annotations

import argparse
import logging
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.linalg
import scipy.sparse.linalg
from matplotlib import rc_context
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from salacia.hull import model as hull
from salacia.leg import truss as leg
from salacia.drives import machine
from salacia.config import default_config
from salacia.post.neptunus import STYLE, THESIS_WIDTH_IN, clarke_to_abc

log = logging.getLogger("validation_figures")

PARTS = ("krause", "hull", "fe")
KRAUSE_T_STEP = 3.5  # s; free acceleration settles at ≈ 3.2 s (J = 63.87 kg m²)
KRAUSE_T_END = 5.5   # s; 2 s after the step, the speed has settled to < 0.1 rpm
EB_BETA_L = np.array([1.87510407, 4.69409113, 7.85475744])  # cantilever roots of cos βL cosh βL = -1


@dataclass(frozen=True)
class Check:
    """One model number against its reference."""

    figure: str
    quantity: str
    model: float
    reference: float
    reference_name: str

    @property
    def rel_error(self) -> float:
        return abs(self.model - self.reference) / abs(self.reference) if self.reference else math.nan


def _figure(height: float, n: int = 1, sharex: bool = True):
    fig = Figure(figsize=(THESIS_WIDTH_IN, height), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(n, 1, sharex=sharex, squeeze=False)[:, 0]
    return fig, axes


# =========================================================================== Krause (C.1-C.5)


def krause_data(fast: bool = False):
    """Load-step run of Krause's machine and its references.

    Returns ``(ds, ref)``: ``ds`` from `machine.krause_load_step`; ``ref`` a dict with the
    equivalent-circuit operating point at T_B (``slip``, ``speed_rpm``, ``current_rms``),
    the static curve (``curve_rpm``, ``curve_torque``) and quasi-static points of the
    dynamic model (``qs_rpm``, ``qs_torque``).
    """
    tol = 1e-7 if fast else 1e-9
    ds = machine.krause_load_step(t_step=KRAUSE_T_STEP, t_end=KRAUSE_T_END, load=machine.KRAUSE_T_B,
                                  rtol=tol, atol=tol)
    params = machine.krause_2250hp()
    n_sync = 120.0 * machine.KRAUSE_F / params.poles  # rpm
    # operating point at T_B: bisection on the monotonic stable branch (slip below breakdown)
    s_lo, s_hi = 1e-6, 0.05
    for _ in range(80):
        s_mid = 0.5 * (s_lo + s_hi)
        tau = machine.steady_state(params, machine.KRAUSE_V_LL, machine.KRAUSE_F, s_mid).torque
        s_lo, s_hi = (s_mid, s_hi) if tau < machine.KRAUSE_T_B else (s_lo, s_mid)
    op = machine.steady_state(params, machine.KRAUSE_V_LL, machine.KRAUSE_F, 0.5 * (s_lo + s_hi))
    curve_rpm = np.linspace(0.0, n_sync * 1.0, 400)
    curve = machine.steady_state(params, machine.KRAUSE_V_LL, machine.KRAUSE_F, 1.0 - curve_rpm / n_sync)
    # above ~10 % speed the flux transient decays at ≈ 18 1/s, so 0.6 s settles it (salacia/drives/machine.py)
    qs_rpm = np.linspace(0.15, 0.99, 8 if fast else 16) * n_sync
    qs_torque = machine.torque_speed_quasi_static(params, machine.KRAUSE_V_LL, machine.KRAUSE_F,
                                                  qs_rpm * math.pi / 30.0, t_settle=0.6)
    ref = {"slip": float(op.slip), "speed_rpm": float((1.0 - op.slip) * n_sync),
           "current_rms": float(op.stator_current), "curve_rpm": curve_rpm,
           "curve_torque": np.asarray(curve.torque), "qs_rpm": qs_rpm, "qs_torque": qs_torque,
           "qs_curve_torque": np.asarray(machine.steady_state(
               params, machine.KRAUSE_V_LL, machine.KRAUSE_F, 1.0 - qs_rpm / n_sync).torque)}
    return ds, ref


def _settled(ds, name: str, t_from: float) -> float:
    t = ds["time"].values
    return float(np.mean(ds[name].values[t >= t_from]))


def krause_checks(ds, ref) -> list[Check]:
    """Settled speed and current after the step against the equivalent circuit at T_B, and the
    quasi-static torque of the dynamic model against the equivalent-circuit torque."""
    t_tail = KRAUSE_T_END - 0.25  # last 15 supply periods, well after the step transient
    i_qs = int(np.argmax(np.abs(ref["qs_torque"] - ref["qs_curve_torque"])))
    return [
        Check("krause_speed", "settled speed after the T_B step (rpm)", _settled(ds, "rotor_speed_rpm", t_tail),
              ref["speed_rpm"], "equivalent circuit at T_B"),
        Check("krause_stator_current", "settled stator current (A rms)",
              _settled(ds, "stator_current_rms", t_tail), ref["current_rms"], "equivalent circuit at T_B"),
        Check("krause_torque", "settled torque (N m)", _settled(ds, "torque", t_tail), machine.KRAUSE_T_B,
              "load torque T_B"),
        Check("krause_torque_speed", f"quasi-static torque, worst point {ref['qs_rpm'][i_qs]:.0f} rpm (N m)",
              float(ref["qs_torque"][i_qs]), float(ref["qs_curve_torque"][i_qs]), "equivalent circuit"),
    ]


def _step_line(ax):
    ax.axvline(KRAUSE_T_STEP, color="0.5", linewidth=0.7, linestyle=":")


def figure_krause_torque(ds, ref) -> Figure:
    """C.1: electromagnetic torque and load torque against time."""
    fig, (ax,) = _figure(2.8)
    t = ds["time"].values
    ax.plot(t, ds["torque"].values * 1e-3, color="C0", label="electromagnetic torque $T_e$ (dynamic model)")
    ax.plot(t, ds["load_torque"].values * 1e-3, color="C3", linestyle="--", label="load torque $T_L$")
    _step_line(ax)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("torque (kN m)")
    ax.legend(loc="upper right")
    fig.suptitle(f"Krause 2250 hp machine: electromagnetic torque (cf. thesis Fig. C.1)\n"
                 f"direct-on-line start, step of $T_B$ = {machine.KRAUSE_T_B * 1e-3:g} kN m at {KRAUSE_T_STEP:g} s")
    return fig


def figure_krause_speed(ds, ref) -> Figure:
    """C.2: rotor speed (rpm), with the equivalent-circuit speed at T_B."""
    fig, (ax1, ax2) = _figure(4.0, 2, sharex=False)
    t, n = ds["time"].values, ds["rotor_speed_rpm"].values
    for ax in (ax1, ax2):
        ax.plot(t, n, color="C0", label="rotor speed (dynamic model)")
        ax.axhline(ref["speed_rpm"], color="C3", linestyle="--", linewidth=0.8,
                   label=f"equivalent circuit at $T_B$: {ref['speed_rpm']:.1f} rpm")
        _step_line(ax)
        ax.set_ylabel("rotor speed (rpm)")
        ax.set_xlabel("time (s)")
    ax1.legend(loc="lower right")
    window = t >= KRAUSE_T_STEP - 0.3
    ax2.set_xlim(t[window][0], t[-1])
    lo, hi = n[window].min(), n[window].max()
    ax2.set_ylim(lo - 0.1 * (hi - lo), hi + 0.1 * (hi - lo))
    ax2.set_title("around the load step (zoom)", fontsize=8)
    fig.suptitle("Krause 2250 hp machine: rotor speed (cf. thesis Fig. C.2)")
    return fig


def _currents_figure(ds, var: str, what: str, fig_no: str) -> Figure:
    fig, (ax1, ax2) = _figure(4.4, 2, sharex=False)
    t = ds["time"].values
    abc = clarke_to_abc(ds[var].values) * 1e-3
    zoom = (t >= KRAUSE_T_STEP - 0.05) & (t <= KRAUSE_T_STEP + 0.2)
    for ax, mask in ((ax1, slice(None)), (ax2, zoom)):
        for p, phase in enumerate("abc"):
            ax.plot(t[mask], abc[mask, p], color=f"C{p}", linewidth=0.6 if ax is ax1 else 1.0,
                    label=f"$i_{{{phase}{what[0]}}}$")
        _step_line(ax)
        ax.set_ylabel(f"{what} current (kA)")
        ax.set_xlabel("time (s)")
    ax2.set_title("around the load step (zoom)", fontsize=8)
    ax1.legend(loc="upper right", ncols=3)
    label = "referred rotor" if what == "rotor" else "stator"
    fig.suptitle(f"Krause 2250 hp machine: {label} phase currents (cf. thesis Fig. {fig_no})")
    return fig


def figure_krause_rotor_current(ds, ref) -> Figure:
    """C.3: referred rotor phase currents."""
    return _currents_figure(ds, "rotor_current_ab", "rotor", "C.3")


def figure_krause_stator_current(ds, ref) -> Figure:
    """C.4: stator phase currents."""
    return _currents_figure(ds, "stator_current_ab", "stator", "C.4")


def figure_krause_torque_speed(ds, ref) -> Figure:
    """C.5: torque against speed: the run's trajectory, the static curve, quasi-static points."""
    fig, (ax,) = _figure(3.4)
    ax.plot(ds["rotor_speed_rpm"].values, ds["torque"].values * 1e-3, color="C0", linewidth=0.6,
            label="dynamic model, start and load step")
    ax.plot(ref["curve_rpm"], ref["curve_torque"] * 1e-3, color="k", linestyle="--",
            label="equivalent circuit (steady state)")
    ax.plot(ref["qs_rpm"], ref["qs_torque"] * 1e-3, "o", color="C1", markersize=3.5, mfc="none",
            label="dynamic model at held speed (quasi-static)")
    ax.axhline(machine.KRAUSE_T_B * 1e-3, color="C3", linestyle=":", linewidth=0.8, label="load $T_B$")
    ax.set_xlabel("rotor speed (rpm)")
    ax.set_ylabel("electromagnetic torque (kN m)")
    ax.legend(loc="upper left")
    fig.suptitle("Krause 2250 hp machine: torque-speed characteristic (cf. thesis Fig. C.5)")
    return fig


# =========================================================================== hull (C.6-C.8)


HASKIND_HEADINGS_DEG = np.linspace(0.0, 90.0, 7)  # quarter circle; the box has two symmetry planes


# below the box's first irregular frequency (≈ 1.58 rad/s, Capytaine's estimate for the base
# case), so no lid is needed; with salacia/hull/model.py's automatic lid the sweep to 2 rad/s gave a
# negative heave damping at 2 rad/s (reported), so the lid is left off here.
OMEGA_RANGE = (0.1, 1.5)  # rad/s


def hull_data(panel_size: float = 1.0, n_omega: int = 29, omega_range=OMEGA_RANGE,
              cache_dir: str | Path | None = None):
    """BEM sweep of the base-case hull (config defaults) and the Haskind damping.

    The box floats at the draught of eq. 5.2 with the leg mass.  Returns ``(ds, info)``:
    ``ds`` the `hull.box_frequency_sweep` dataset at the config heading;
    ``info`` a dict with ``haskind`` (n_omega, 6) N s/m (N m s/rad) from the excitation at
    `HASKIND_HEADINGS_DEG`, ``k33`` = ρ g L B, ``draught``, ``heading``, ``panel_size``.
    """
    cfg = default_config()
    h, s = cfg.hull, cfg.sea
    m_leg = leg.leg_mass(leg.LegParameters.from_config(cfg))
    t_draught = hull.draught(h.mass, m_leg, s.water_density, h.length, h.width)
    omegas = np.linspace(omega_range[0], omega_range[1], n_omega)
    headings = np.unique(np.concatenate([[s.wave_direction], HASKIND_HEADINGS_DEG]))
    t0 = time.perf_counter()
    ds_all = hull.box_frequency_sweep(h.length, h.width, t_draught, s.water_depth, omegas, headings,
                                      rho=s.water_density, g=s.gravity, panel_size=panel_size,
                                      height=h.height, lid=False, cache_dir=cache_dir)
    log.info("hull BEM sweep: %d frequencies, %d headings, %.3g m panels, %.1f s (cache %s)",
             n_omega, headings.size, panel_size, time.perf_counter() - t0, cache_dir)
    beta = np.radians(HASKIND_HEADINGS_DEG)
    x_quarter = ds_all["excitation_force"].sel(wave_direction=beta, method="nearest").values
    haskind = np.stack([hull.haskind_damping(x_quarter[k], beta, omegas[k], s.water_depth,
                                             rho=s.water_density, g=s.gravity)
                        for k in range(omegas.size)])  # per frequency: a post-processing loop
    ds = ds_all.sel(wave_direction=math.radians(s.wave_direction), method="nearest")
    info = {"haskind": np.asarray(haskind), "k33": s.water_density * s.gravity * h.length * h.width,
            "draught": t_draught, "heading": s.wave_direction, "panel_size": panel_size,
            "water_depth": s.water_depth}
    return ds, info


def _diag(ds, var: str) -> np.ndarray:
    return np.stack([ds[var].sel(influenced_dof=d, radiating_dof=d).values for d in hull.DOF_NAMES], axis=1)


def _hull_grid(title: str):
    fig = Figure(figsize=(THESIS_WIDTH_IN, 5.6), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(3, 2, sharex=True)
    for ax in axes[-1]:
        ax.set_xlabel(r"wave frequency $\omega$ (rad/s)")
    fig.suptitle(title)
    return fig, axes.T.ravel()  # column-major: translations left, rotations right


def _hull_subtitle(info) -> str:
    return (f"box 60 × 20 m, draught {info['draught']:.3f} m, depth {info['water_depth']:g} m, "
            f"{info['panel_size']:g} m panels")


def figure_hull_added_mass(ds, info) -> Figure:
    """C.6: diagonal added mass against ω."""
    fig, axes = _hull_grid("Hull added mass, diagonal terms (cf. thesis Fig. C.6)\n" + _hull_subtitle(info))
    a = _diag(ds, "added_mass")
    w = ds["omega"].values
    for j, ax in enumerate(axes):
        scale, unit = (1e-6, "10$^6$ kg") if j < 3 else (1e-9, "10$^9$ kg m$^2$")
        ax.plot(w, a[:, j] * scale, "o-", color="C0", markersize=2.5)
        ax.set_ylabel(f"$A_{{{j + 1}{j + 1}}}$ {hull.DOF_NAMES[j].lower()} ({unit})", fontsize=8)
    return fig


def figure_hull_damping(ds, info) -> Figure:
    """C.7: diagonal radiation damping against ω, with the Haskind far-field damping."""
    fig, axes = _hull_grid("Hull radiation damping, diagonal terms (cf. thesis Fig. C.7)\n"
                           + _hull_subtitle(info))
    b = _diag(ds, "radiation_damping")
    w = ds["omega"].values
    for j, ax in enumerate(axes):
        scale, unit = (1e-6, "10$^6$ N s/m") if j < 3 else (1e-9, "10$^9$ N m s/rad")
        ax.plot(w, b[:, j] * scale, "o-", color="C0", markersize=2.5, label="radiation problem (BEM)")
        ax.plot(w, info["haskind"][:, j] * scale, "x", color="C3", markersize=4,
                label="Haskind: far field of the excitation")
        ax.set_ylabel(f"$B_{{{j + 1}{j + 1}}}$ {hull.DOF_NAMES[j].lower()} ({unit})", fontsize=8)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=2)
    return fig


def figure_hull_excitation(ds, info) -> Figure:
    """C.8: excitation force amplitude per metre of wave amplitude against ω."""
    fig, axes = _hull_grid(f"Hull wave excitation amplitude, heading {info['heading']:g}° "
                           "(cf. thesis Fig. C.8)\n" + _hull_subtitle(info))
    x = np.abs(ds["excitation_force"].values)
    fk = np.abs(ds["Froude_Krylov_force"].values)
    w = ds["omega"].values
    for j, ax in enumerate(axes):
        scale, unit = (1e-6, "MN/m") if j < 3 else (1e-6, "MN m/m")
        ax.plot(w, x[:, j] * scale, "o-", color="C0", markersize=2.5, label="total (BEM)")
        ax.plot(w, fk[:, j] * scale, "--", color="C2", label="Froude-Krylov part")
        if j == 2:
            ax.axhline(info["k33"] * scale, color="C3", linestyle=":", label=r"long-wave limit $\rho g L B$")
        ax.set_ylabel(f"$|X_{j + 1}|$ {hull.DOF_NAMES[j].lower()} ({unit})", fontsize=8)
    handles, labels = axes[2].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=3)
    return fig


def hull_checks(ds, info) -> list[Check]:
    """Long-wave heave excitation against ρ g L B; heave and pitch damping against Haskind at the
    frequency of largest damping."""
    x3 = np.abs(ds["excitation_force"].sel(influenced_dof="Heave").values)
    b = _diag(ds, "radiation_damping")
    w = ds["omega"].values
    out = [Check("hull_excitation", f"|X3| at ω = {w[0]:.3g} rad/s (N/m)", float(x3[0]), info["k33"],
                 "ρ g L B (long-wave limit)")]
    for j in (2, 4):
        k = int(np.argmax(b[:, j]))
        out.append(Check("hull_damping", f"B{j + 1}{j + 1} at ω = {w[k]:.3g} rad/s", float(b[k, j]),
                         float(info["haskind"][k, j]), "Haskind relation"))
    return out


# =========================================================================== FE cantilever (C.1)


def cantilever_data(length: float = 5.0, n_static: int = 10, n_elements=(1, 2, 4, 8, 16, 32),
                    load: float = 1.0e5):
    """Vertical cantilever of the leg's chord tube (r 300/225 mm, steel), fixed at z = 0.

    Static: tip load ``load`` [N] in x on ``n_static`` Timoshenko elements; the exact
    Timoshenko deflection is u(z) = P z²(3L − z)/(6EI) + P z/(G A_s), Euler-Bernoulli
    without the shear term.  Dynamic: first three bending frequencies of the same beam
    with shear and rotary inertia off (consistent mass) against Euler-Bernoulli
    f_n = (β_n L)²/(2π L²) √(EI/ρA), for each count in ``n_elements``.
    """
    cfg = default_config()
    p = leg.LegParameters.from_config(cfg)
    sec = p.chord_section
    E, G, rho = p.youngs_modulus, p.G, p.density

    def beam(n, **kw):
        z = np.linspace(0.0, length, n + 1)
        nodes = np.column_stack([np.zeros_like(z), np.zeros_like(z), z])
        elements = np.column_stack([np.arange(n), np.arange(1, n + 1)])
        K, M = leg.frame_matrices(nodes, elements, E, G, rho, sec.A, sec.A_s, sec.I_y, sec.I_z, sec.J, **kw)
        free = np.arange(6, 6 * (n + 1))  # node 0 clamped
        return z, K[free][:, free], M[free][:, free]

    z, K, _ = beam(n_static)
    f = np.zeros(K.shape[0])
    f[6 * (n_static - 1) + 0] = load  # tip node, u direction
    u = scipy.sparse.linalg.spsolve(K.tocsc(), f)
    u_fe = np.concatenate([[0.0], u[0::6]])
    z_fine = np.linspace(0.0, length, 200)
    bend = load * z_fine**2 * (3.0 * length - z_fine) / (6.0 * E * sec.I_y)
    shear = load * z_fine / (G * sec.A_s)

    f_eb = EB_BETA_L**2 / (2.0 * math.pi * length**2) * math.sqrt(E * sec.I_y / (rho * sec.A))
    f_fe = []
    for n in n_elements:
        _, K_n, M_n = beam(n, mass="consistent", rotary_inertia=False, shear=False)
        lam, vec = scipy.linalg.eigh(K_n.toarray(), M_n.toarray())
        share_u = np.sum(vec[0::6] ** 2 * np.diag(M_n.toarray())[0::6, None], axis=0)
        total = np.sum(vec**2 * np.diag(M_n.toarray())[:, None], axis=0)
        in_x = np.flatnonzero(share_u / total > 0.5)  # bending in the x-z plane
        freq = np.sqrt(np.maximum(lam[in_x], 0.0)) / (2.0 * math.pi)
        f_fe.append(np.pad(freq[:3], (0, max(0, 3 - freq.size)), constant_values=np.nan))
    return {"z": z, "u_fe": u_fe, "z_fine": z_fine, "u_timoshenko": bend + shear, "u_eb": bend,
            "length": length, "load": load, "n_elements": np.asarray(n_elements),
            "f_fe": np.array(f_fe), "f_eb": f_eb}


def figure_fe_cantilever(data) -> Figure:
    """FE cantilever against the analytic Timoshenko and Euler-Bernoulli solutions."""
    fig = Figure(figsize=(THESIS_WIDTH_IN, 3.3), layout="constrained")
    FigureCanvasAgg(fig)
    ax1, ax2 = fig.subplots(1, 2)
    ax1.plot(data["u_timoshenko"] * 1e3, data["z_fine"], color="k", label="Timoshenko, exact")
    ax1.plot(data["u_eb"] * 1e3, data["z_fine"], color="0.5", linestyle="--", label="Euler-Bernoulli, exact")
    ax1.plot(data["u_fe"] * 1e3, data["z"], "o", color="C0", markersize=4, mfc="none",
             label=f"FE, {len(data['z']) - 1} Timoshenko elements")
    ax1.set_xlabel("deflection $u$ (mm)")
    ax1.set_ylabel("height $z$ (m)")
    ax1.set_title(f"tip load {data['load'] * 1e-3:g} kN, chord tube, L = {data['length']:g} m", fontsize=8)
    ax1.legend(loc="upper left", fontsize=7)
    err = np.abs(data["f_fe"] / data["f_eb"][None, :] - 1.0)
    for k in range(3):
        ax2.loglog(data["n_elements"], err[:, k], "o-", color=f"C{k}", markersize=3,
                   label=f"mode {k + 1} ({data['f_eb'][k]:.3g} Hz)")
    ax2.set_xlabel("number of elements")
    ax2.set_ylabel("|f$_{FE}$/f$_{EB}$ − 1| (-)")
    ax2.set_title("bending frequencies, Euler-Bernoulli element", fontsize=8)
    ax2.legend(loc="lower left", fontsize=7)
    fig.suptitle("FE leg model: cantilever against the analytic solutions (cf. thesis C.1)")
    return fig


def fe_checks(data) -> list[Check]:
    """Tip deflection against Timoshenko; mode 1 at the finest mesh against Euler-Bernoulli."""
    return [Check("fe_cantilever", "tip deflection (m)", float(data["u_fe"][-1]), float(data["u_timoshenko"][-1]),
                  "Timoshenko, exact"),
            Check("fe_cantilever", f"f1 with {data['n_elements'][-1]} elements (Hz)", float(data["f_fe"][-1, 0]),
                  float(data["f_eb"][0]), "Euler-Bernoulli")]


# =========================================================================== command


def make_validation_figures(out_dir: str | Path, parts=PARTS, fmt: str = "png", dpi: int = 150,
                            fast: bool = False, cache_dir: str | Path | None = None,
                            panel_size: float | None = None, n_omega: int | None = None):
    """Write the figures of ``parts`` (``krause``, ``hull``, ``fe``) into ``out_dir``.

    Returns ``(written paths, checks)``; ``checks.csv`` is written next to the figures.
    """
    if fmt not in ("png", "pdf"):
        raise ValueError(f"format {fmt!r} not supported; allowed: png, pdf")
    unknown = set(parts) - set(PARTS)
    if unknown:
        raise ValueError(f"unknown part(s) {sorted(unknown)}; allowed: {', '.join(PARTS)}")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written, checks = [], []

    def save(name, fig):
        path = out_dir / f"{name}.{fmt}"
        fig.savefig(path, format=fmt, dpi=dpi)
        written.append(path)

    with rc_context(STYLE):
        if "krause" in parts:
            ds, ref = krause_data(fast)
            for name, draw in (("C1_krause_torque", figure_krause_torque), ("C2_krause_speed", figure_krause_speed),
                               ("C3_krause_rotor_current", figure_krause_rotor_current),
                               ("C4_krause_stator_current", figure_krause_stator_current),
                               ("C5_krause_torque_speed", figure_krause_torque_speed)):
                save(name, draw(ds, ref))
            checks += krause_checks(ds, ref)
        if "hull" in parts:
            panel = panel_size if panel_size is not None else (2.0 if fast else 1.0)
            n_w = n_omega if n_omega is not None else (15 if fast else 29)
            ds, info = hull_data(panel, n_w, cache_dir=cache_dir)
            for name, draw in (("C6_hull_added_mass", figure_hull_added_mass),
                               ("C7_hull_damping", figure_hull_damping),
                               ("C8_hull_excitation", figure_hull_excitation)):
                save(name, draw(ds, info))
            checks += hull_checks(ds, info)
        if "fe" in parts:
            data = cantilever_data()
            save("C_fe_cantilever", figure_fe_cantilever(data))
            checks += fe_checks(data)
    lines = ["figure,quantity,model,reference,reference_name,rel_error"]
    lines += [f"{c.figure},{c.quantity.replace(',', ';')},{c.model:.8g},{c.reference:.8g},"
              f"{c.reference_name.replace(',', ';')},{c.rel_error:.3g}" for c in checks]
    (out_dir / "checks.csv").write_text("\n".join(lines) + "\n")
    return written, checks


def parse_args(argv=None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default="output/validation", help="folder of the figures")
    parser.add_argument("--format", choices=("png", "pdf"), default="png")
    parser.add_argument("--dpi", type=int, default=150, help="resolution of PNG figures")
    parser.add_argument("--fast", action="store_true",
                        help="coarse settings: 2 m BEM panels, 15 frequencies, looser ODE tolerances")
    parser.add_argument("--only", nargs="+", choices=PARTS, default=list(PARTS), help="parts to draw")
    parser.add_argument("--cache-dir", default=None,
                        help="BEM cache folder (default: [hull] bemCacheDir of the default config)")
    parser.add_argument("--no-cache", action="store_true", help="solve the BEM again, write no cache")
    parser.add_argument("--panel-size", type=float, default=None, help="BEM panel size (m), overrides --fast")
    parser.add_argument("--n-omega", type=int, default=None, help="number of BEM frequencies, overrides --fast")
    return parser.parse_args(argv)


def main(argv=None) -> int:
    args = parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    if not 10 <= args.dpi <= 1200:
        print(f"validation_figures: error: --dpi {args.dpi} out of range; allowed 10-1200", file=sys.stderr)
        return 2
    if args.n_omega is not None and args.n_omega < 2:
        print(f"validation_figures: error: --n-omega {args.n_omega}; allowed >= 2", file=sys.stderr)
        return 2
    cache = None if args.no_cache else (args.cache_dir or default_config().hull.bem_cache_dir)
    try:
        written, checks = make_validation_figures(args.out, args.only, args.format, args.dpi, args.fast,
                                                  cache, args.panel_size, args.n_omega)
    except ValueError as exc:
        print(f"validation_figures: error: {exc}", file=sys.stderr)
        return 2
    sys.stdout.write((Path(args.out) / "checks.csv").read_text())
    log.info("%d figure(s) written to %s", len(written), args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
