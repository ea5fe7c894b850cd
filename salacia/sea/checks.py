"""Input checks of the sea: the irregular sea's spectrum, band and coupling to the hull, and
waves that would break (linear waves do not hold).

Each function takes the run's parameters (a `salacia.config.Config`, read by attribute) and
returns ``(section, key, value, message)`` problems for `salacia.errors.InputError`;
`salacia.geometrybuilder.check_run` calls them.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.integrate import quad

from salacia.errors import camel_to_snake, pick_key, round_down, round_up
from salacia.sea import waves as sea_model

__all__ = ["sea_problems", "breaking_wave_problems", "HULL_COUPLED_SEA_MODELS"]


# Sea models each hull radiation model can be coupled to: the frequency-domain constants
# hold for one steady regular wave only; the Cummins equation for any sea.
HULL_COUPLED_SEA_MODELS = {"frequency": ("regular",), "cummins": ("regular", "jonswap", "spectrum")}


_SEA_ENERGY_CAPTURE = 0.99  # warn when [omegaMin, omegaMax] holds less of m0 than this


def sea_problems(cfg, notes: list) -> list[tuple[str, str, Any, str]]:
    """[sea] checks of the irregular-sea keys (docs/sea-states.md).

    Errors: peakEnhancement in (0, 1); omegaMin >= omegaMax; for ``model = spectrum`` a
    missing or malformed spectrumFile (`salacia.sea.waves.read_spectrum_file`: two numeric
    columns, ω strictly increasing, S >= 0 finite, >= 2 rows; the message names the file
    and line) or one without energy in [omegaMin, omegaMax]; an irregular sea without
    ``[hull] hydrodynamics = cummins``; omegaMin below the hull's BEM grid
    (radiationOmegaMin); a JONSWAP ω_p outside the band or the grid.  Components above
    radiationOmegaMax excite the legs but not the hull (`salacia.hull.model.ExcitationTable`).  Warnings
    (`salacia.sea.waves.SeaDiscretisationWarning`): the record repeats within the duration
    (2π/Δω < duration, Δω = (omegaMax − omegaMin)/nComponents), or the band holds < 99 %
    of the spectrum's m0; appended to ``notes`` as ``(message, category)``.
    """
    p = []
    sea = cfg.sea
    if 0.0 < sea.peak_enhancement < 1.0:
        p.append(("sea", "peakEnhancement", sea.peak_enhancement,
                  "JONSWAP γ must be >= 1 (1: Pierson-Moskowitz), or 0 for the DNV-RP-C205 rule"))
    if sea.omega_min >= sea.omega_max:
        p.append(("sea", "omegaMin", sea.omega_min, f"must be below omegaMax = {sea.omega_max} rad/s"))
    if sea.model == "regular":
        return p
    captured = None
    if sea.model == "spectrum":
        if not sea.spectrum_file.strip():
            p.append(("sea", "spectrumFile", sea.spectrum_file, "required for model = spectrum"))
        else:
            try:
                omega, density = sea_model.read_spectrum_file(sea_model.resolve_spectrum_path(sea.spectrum_file))
            except ValueError as exc:
                p.append(("sea", "spectrumFile", sea.spectrum_file, str(exc)))
            else:
                total = float(np.trapezoid(density, omega))
                band = np.linspace(sea.omega_min, sea.omega_max, 4001)
                inside = float(np.trapezoid(np.interp(band, omega, density, left=0.0, right=0.0), band))
                if total <= 0.0 or inside <= 0.0:
                    p.append(("sea", "spectrumFile", sea.spectrum_file,
                              f"no energy between omegaMin = {sea.omega_min} and omegaMax = {sea.omega_max} rad/s "
                              f"(table {omega[0]:g}-{omega[-1]:g} rad/s)"))
                elif sea.omega_min < sea.omega_max:
                    captured = inside / total
    elif sea.omega_min < sea.omega_max and sea.significant_wave_height > 0.0:
        gamma = None if sea.peak_enhancement == 0.0 else max(sea.peak_enhancement, 1.0)
        omega_p = 2.0 * math.pi / sea.peak_period
        inside = quad(lambda w: sea_model.jonswap(w, sea.significant_wave_height, sea.peak_period, gamma),
                      sea.omega_min, sea.omega_max, points=[omega_p] if sea.omega_min < omega_p < sea.omega_max else None,
                      limit=200)[0]
        captured = inside / (sea.significant_wave_height ** 2 / 16.0)
    if sea.omega_min < sea.omega_max:
        repeat = 2.0 * math.pi * sea.n_components / (sea.omega_max - sea.omega_min)
        if repeat < cfg.simulation.duration:
            needed = math.ceil(cfg.simulation.duration * (sea.omega_max - sea.omega_min) / (2.0 * math.pi))
            notes.append((f"[sea] nComponents = {sea.n_components} over omegaMin-omegaMax = {sea.omega_min}-"
                          f"{sea.omega_max} rad/s: the record repeats after 2π/Δω = {repeat:.0f} s, within "
                          f"[simulation] duration = {cfg.simulation.duration:g} s; use nComponents >= {needed}",
                          sea_model.SeaDiscretisationWarning))
    if captured is not None and captured < _SEA_ENERGY_CAPTURE:
        notes.append((f"[sea] omegaMin-omegaMax = {sea.omega_min}-{sea.omega_max} rad/s holds "
                      f"{100.0 * captured:.1f} % of the spectrum's m0 (Hs {100.0 * (math.sqrt(captured) - 1.0):+.1f} %); "
                      f"widen the band", sea_model.SeaDiscretisationWarning))
    if sea.model not in HULL_COUPLED_SEA_MODELS[cfg.hull.hydrodynamics]:
        p.append(("sea", "model", sea.model,
                  f"an irregular sea needs [hull] hydrodynamics = cummins (now {cfg.hull.hydrodynamics}: added mass "
                  f"and damping at one frequency hold for one regular wave only)"))
    hc = cfg.hull
    if sea.omega_min < hc.radiation_omega_min:
        p.append(("sea", "omegaMin", sea.omega_min,
                  f"below the hull's BEM grid: allowed [[hull] radiationOmegaMin = {hc.radiation_omega_min} "
                  f"rad/s, omegaMax)"))
    if sea.model == "jonswap":
        omega_p = 2.0 * math.pi / sea.peak_period
        lo, hi = max(sea.omega_min, hc.radiation_omega_min), min(sea.omega_max, hc.radiation_omega_max)
        if not (lo < omega_p < hi):
            p.append(("sea", "peakPeriod", sea.peak_period,
                      f"ω_p = 2π/Tp = {omega_p:.3f} rad/s outside the sea's band and the hull's BEM grid "
                      f"({lo:g}-{hi:g} rad/s): allowed {2.0 * math.pi / hi:.3f}-{2.0 * math.pi / lo:.3f} s"))
    return p


def breaking_wave_problems(cfg, overridden=frozenset()) -> list[tuple[str, str, Any, str]]:
    """Refuse a sea whose waves break: linear (Airy) waves of permanent form exist only below
    the Miche (1944) steepness H/L <= 0.142 tanh(K d) (L, K from the linear dispersion) and
    the depth limit H/d <= 0.78 (McCowan 1894), `salacia.sea.waves.breaking_wave_height`.

    * ``regular``: the wave height H at wavePeriod.
    * ``jonswap``: the significant wave height Hs at the peak period Tp, against both limits
      at the wavelength of Tp and against the limiting average steepness of a sea state,
      S_p = 2π Hs/(g Tp²) <= 1/15 (Tp <= 8 s) ... 1/25 (Tp >= 15 s) (DNV-RP-C205 §3.5.5,
      `salacia.sea.waves.sea_state_steepness_limit`): waves of the significant height must not
      break, and the spectrum must describe a sea that exists.
    * ``spectrum``: Hs = 4√m0 and Tp = 2π/ω at the peak of spectrumFile, as jonswap.
    """
    sea, sim = cfg.sea, cfg.simulation
    if not sim.allow_wave_oscillations:
        return []
    d, g = sea.water_depth, sea.gravity

    def limit(period: float, depth: float, steepness: bool) -> float:  # highest non-breaking height [m]
        h = sea_model.breaking_wave_height(period, depth, g)
        if steepness:
            h = min(h, sea_model.sea_state_steepness_limit(period) * g * period ** 2 / (2.0 * math.pi))
        return h

    def least(fits, lo: float, hi: float) -> float | None:  # smallest x in [lo, hi] with fits(x) (monotone)
        if not fits(hi):
            return None
        for _ in range(200):
            mid = math.sqrt(lo * hi)
            lo, hi = (lo, mid) if fits(mid) else (mid, hi)
        return hi

    if sea.model == "regular":
        height, period, keys, steepness = sea.wave_height, sea.wave_period, ("waveHeight", "wavePeriod"), False
        what = f"H = {height:g} m at T = {period:g} s"
    elif sea.model == "jonswap":
        height, period, steepness = sea.significant_wave_height, sea.peak_period, True
        keys = ("significantWaveHeight", "peakPeriod")
        what = f"Hs = {height:g} m at Tp = {period:g} s"
    else:
        try:
            omega, density = sea_model.read_spectrum_file(sea_model.resolve_spectrum_path(sea.spectrum_file))
        except ValueError:
            return []  # refused at load (sea_problems)
        height = 4.0 * math.sqrt(max(float(np.trapezoid(density, omega)), 0.0))
        period = 2.0 * math.pi / float(omega[int(np.argmax(density))])
        keys, steepness = ("spectrumFile", "spectrumFile"), True
        what = f"Hs = 4√m0 = {height:.3g} m at Tp = {period:.3g} s of spectrumFile"
    h_max = limit(period, d, steepness)
    if height <= h_max:
        return []
    k = float(sea_model.wave_number(2.0 * math.pi / period, d, g))
    wavelength = 2.0 * math.pi / k
    reasons = []
    miche = sea_model.MICHE_STEEPNESS * math.tanh(k * d)
    if height / wavelength > miche:
        reasons.append(f"steepness H/L = {height / wavelength:.3g} (L = {wavelength:.4g} m of the linear dispersion in "
                       f"waterDepth {d:g} m) above the Miche (1944) limit 0.142 tanh(K d) = {miche:.3g}")
    if height / d > sea_model.DEPTH_LIMITED_BREAKING_RATIO:
        reasons.append(f"H/d = {height / d:.3g} above the depth-limited breaking "
                       f"{sea_model.DEPTH_LIMITED_BREAKING_RATIO:g} (McCowan 1894)")
    if steepness:
        s_p = 2.0 * math.pi * height / (g * period ** 2)
        s_max = sea_model.sea_state_steepness_limit(period)
        if s_p > s_max:
            reasons.append(f"sea-state steepness S_p = 2π Hs/(g Tp²) = {s_p:.3g} above 1/{1.0 / s_max:.3g} "
                           f"(DNV-RP-C205 §3.5.5: 1/15 for Tp <= 8 s to 1/25 for Tp >= 15 s)")
    height_key, period_key = keys
    key = pick_key("sea", (height_key, period_key, "waterDepth"), height_key, overridden)
    allowed = None
    if key == period_key and key != height_key:
        t_min = least(lambda t: height <= limit(t, d, steepness), 1e-3, 1e4)
        allowed = f"{period_key} >= {round_up(t_min)} s for {what.split(' at ')[0]}" if t_min else None
    elif key == "waterDepth":
        d_min = least(lambda depth: height <= sea_model.breaking_wave_height(period, depth, g), 1e-3, 1e6)
        if d_min is not None and not (steepness and height > limit(period, 1e6, True)):
            allowed = f"waterDepth >= {round_up(d_min)} m"
    if allowed is None:
        key = height_key
        allowed = (f"{height_key} [0, {round_down(h_max)}] m at this period and depth" if height_key != "spectrumFile"
                   else f"a spectrum with Hs <= {round_down(h_max)} m at this Tp and depth")
    return [("sea", key, getattr(sea, camel_to_snake(key)),
             f"a breaking sea ({what}, waterDepth {d:g} m): {'; '.join(reasons)}; linear waves do not hold; "
             f"allowed {allowed}")]
