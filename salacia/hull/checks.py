"""Input checks of the hull: the draught of the hull carrying its legs, the BEM's inputs that
Capytaine refuses, and the panel size against the wavelengths solved.

Each function takes the run's parameters (a `salacia.config.Config`, read by attribute) and
returns ``(section, key, value, message)`` problems for `salacia.errors.InputError` (or
``(message, category)`` warnings); `salacia.geometrybuilder.check_run` calls them.
"""

from __future__ import annotations

import math
from typing import Any

from salacia.errors import InputWarning, camel_to_snake, pick_key, round_down, round_up
from salacia.hull import model as hull_model
from salacia.leg.truss import LegParameters, leg_mass
from salacia.sea import waves as sea_model

__all__ = ["hull_problems", "bem_input_problems", "mesh_resolution_notes", "loaded_draught"]


def hull_problems(cfg, overridden=frozenset()) -> list[tuple[str, str, Any, str]]:
    """The hull afloat with its legs: a draught below the hull's height and the water depth,
    the draught sets' smallest draught below the initial one, and the BEM's inputs
    (`bem_input_problems`) of a hull that floats."""
    p = []
    hull, sea = cfg.hull, cfg.sea
    draught = loaded_draught(cfg)
    if draught is None:
        return p  # the leg itself is invalid (refused by the config's rules): no draught to check
    if draught >= hull.height:
        p.append(("hull", "mass", hull.mass,
                  f"hull sinks: draught {draught:.2f} m >= height {hull.height} m"))
    elif draught >= sea.water_depth:
        p.append(("sea", "waterDepth", sea.water_depth, f"shallower than the draught {draught:.2f} m"))
    if hull.draught_sets > 1 and not hull.minimum_draught < draught:
        p.append(("hull", "minimumDraught", hull.minimum_draught,
                  f"allowed: below the initial draught {draught:.3f} m"))
    if draught < min(hull.height, sea.water_depth):
        p.extend(bem_input_problems(cfg, overridden))
    return p


def bem_input_problems(cfg, overridden=frozenset()) -> list[tuple[str, str, Any, str]]:
    """The hull BEM's inputs that Capytaine refuses or fails on, before meshing.

    * ``[hull] panelSize`` at most the hull's length and width (`salacia.hull.model.box_hydrodynamics`).
    * The frequencies solved in finite depth d: the regular wave's 2π/wavePeriod (every sea
      model: the frequency-domain terms) and, with hydrodynamics = cummins, the grid's
      radiationOmegaMin, each with K d >= `salacia.hull.model.BEM_MIN_KD` (K from the linear
      dispersion ω² = g K tanh K d): below it Capytaine's finite-depth Green function has
      no Prony decomposition and the solve fails.
    """
    p = []
    hc, sea = cfg.hull, cfg.sea
    if hc.panel_size > min(hc.length, hc.width):
        p.append(("hull", "panelSize", hc.panel_size,
                  f"larger than the hull ({hc.length:g} m x {hc.width:g} m): allowed [0.05, "
                  f"{min(hc.length, hc.width, 10.0):g}] m"))
    d, g = sea.water_depth, sea.gravity
    kd_min = hull_model.BEM_MIN_KD
    omega_lo = hull_model.bem_lowest_omega(d, g)
    why = (f"below K d = {kd_min:g} Capytaine's finite-depth Green function fails (no Prony decomposition; "
           f"salacia.hull.model.BEM_MIN_KD)")
    omega = 2.0 * math.pi / sea.wave_period
    kd = hull_model.bem_kd(omega, d, g)
    if kd < kd_min:
        key = pick_key("sea", ("wavePeriod", "waterDepth"), "wavePeriod", overridden)
        allowed = (f"allowed (0, {round_down(2.0 * math.pi / omega_lo)}) s in waterDepth {d:g} m" if key == "wavePeriod"
                   else f"allowed waterDepth >= {round_up(hull_model.bem_shallowest_depth(omega, g))} m at wavePeriod "
                        f"{sea.wave_period:g} s")
        p.append(("sea", key, getattr(sea, camel_to_snake(key)),
                  f"the hull BEM solves the regular wave's ω = 2π/wavePeriod = {omega:.4g} rad/s (every sea model): "
                  f"K d = {kd:.3g} in waterDepth {d:g} m; {why}; {allowed}"))
    if hc.hydrodynamics == "cummins":
        kd = hull_model.bem_kd(hc.radiation_omega_min, d, g)
        if kd < kd_min:
            p.append(("hull", "radiationOmegaMin", hc.radiation_omega_min,
                      f"the Cummins BEM grid's lowest frequency gives K d = {kd:.3g} in waterDepth {d:g} m; {why}; "
                      f"allowed [{round_up(max(omega_lo, 0.01))}, 1] rad/s here"))
    return p


def mesh_resolution_notes(cfg) -> list:
    """Warnings (`InputWarning`) for the frequencies the hull BEM solves whose wavelength is
    shorter than Capytaine's mesh-resolution rule, λ >= 8 × the largest panel radius
    (`salacia.hull.model.BEM_WAVELENGTH_PER_PANEL_RADIUS`): the regular wave's 2π/wavePeriod
    (every sea model) and, with hydrodynamics = cummins, radiationOmegaMax."""
    hc, sea = cfg.hull, cfg.sea
    t = loaded_draught(cfg)
    if t is None or not 0.0 < t < min(hc.height, sea.water_depth):
        return []
    d, g = sea.water_depth, sea.gravity
    radius = hull_model.box_max_panel_radius(hc.length, hc.width, t, hc.panel_size)
    shortest = hull_model.BEM_WAVELENGTH_PER_PANEL_RADIUS * radius
    k_short = 2.0 * math.pi / shortest
    omega_max = math.sqrt(g * k_short * math.tanh(k_short * d))  # the frequency of that wavelength
    rule = (f"shorter than {hull_model.BEM_WAVELENGTH_PER_PANEL_RADIUS:g} x the largest panel radius "
            f"{radius:.3g} m of [hull] panelSize = {hc.panel_size:g} m (Capytaine's mesh-resolution rule): the hull's "
            f"BEM loads there are unreliable")
    notes = []
    solved = [("sea", "wavePeriod", sea.wave_period, 2.0 * math.pi / sea.wave_period,
               f"a wavePeriod >= {round_up(2.0 * math.pi / omega_max)} s")]
    if hc.hydrodynamics == "cummins":
        solved.append(("hull", "radiationOmegaMax", hc.radiation_omega_max, hc.radiation_omega_max,
                       f"radiationOmegaMax <= {round_down(omega_max)} rad/s"))
    for section, key, value, omega, fix in solved:
        wavelength = 2.0 * math.pi / float(sea_model.wave_number(omega, d, g))
        if wavelength < shortest:
            notes.append((f"[{section}] {key} = {value:g}: the hull BEM solves ω = {omega:.4g} rad/s, wavelength "
                          f"{wavelength:.3g} m, {rule}; use {fix} or a finer panelSize (panel radius <= "
                          f"{wavelength / hull_model.BEM_WAVELENGTH_PER_PANEL_RADIUS:.3g} m)", InputWarning))
    return notes


def loaded_draught(cfg) -> float | None:
    """Draught of the hull carrying the configured legs [m]: `salacia.hull.model.draught` of
    ``n_legs`` × `salacia.leg.truss.leg_mass` (eq. 5.2); None when the leg parameters themselves are invalid."""
    try:
        params = LegParameters.from_config(cfg)
    except ValueError:
        return None
    hull, sea = cfg.hull, cfg.sea
    return hull_model.draught(hull.mass, cfg.n_legs * leg_mass(params), sea.water_density, hull.length, hull.width)
