"""Typed, validated parameters of a Salacia run, read from ``config.ini``.

Each section of ``config.ini`` maps onto one frozen dataclass below; each key maps
onto one field (the key ``waveHeight`` onto the field ``wave_height``).  A field's
metadata carries its unit, its allowed range or choices and a one-line doc; the
dataclass defaults are the thesis base case (Tables 5.1-5.5, B.3) plus our own design
of the withheld interfaces and control (docs/theory/).

Every problem in a file is collected and reported at once in one `ConfigError`
that names section, key, value and what is allowed.  Unknown sections or keys and
missing keys are errors.  Values are SI, except where a key's comment says degrees
(angles are converted to radians by the sub-models, not here).

Programmatic overrides, for tests and sweeps, go through `load_config(...,
overrides=...)` or `Config.with_overrides(...)`; both validate like the file.
"""

from __future__ import annotations

import configparser
import math
import re
import warnings
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Mapping

__all__ = [
    "ConfigError",
    "Config",
    "SimulationConfig",
    "OutputConfig",
    "SeaConfig",
    "HullConfig",
    "LegConfig",
    "JackingConfig",
    "GuidesConfig",
    "SeabedConfig",
    "MachineConfig",
    "InverterConfig",
    "ControlConfig",
    "ProtectionConfig",
    "VesselConfig",
    "load_config",
    "drive_problems",
    "check_run",
    "read_text_utf8",
    "overridden_keys",
    "default_config",
    "snake_to_camel",
]


class ConfigError(ValueError):
    """One or more invalid entries of a configuration.

    ``problems`` is a list of ``(section, key, value, message)`` tuples.
    """

    def __init__(self, problems: list[tuple[str, str, Any, str]], source: str = "config",
                 overridden=frozenset()):
        self.problems = list(problems)
        self.source = source
        items = []
        for section, key, value, message in self.problems:
            where = f"[{section}] {key}" if key else f"[{section}]"
            if (section, key) in overridden:
                where += " (override)"
            shown = "" if value is None else f" = {value!r}"
            items.append(f"{where}{shown}: {message}")
        # one problem: one line naming the file, section, key and value (issue 16)
        if len(items) == 1:
            text = f"{source}: {items[0]}"
        else:
            text = "\n".join([f"{len(items)} problems in {source}:"] + [f"  {s}" for s in items])
        super().__init__(text)


class InputWarning(UserWarning):
    """An input that runs but is doubtful (e.g. a wave shorter than the hull's BEM panels
    resolve): shown as one line ``warning: ...`` on stderr (`_one_line_warning`)."""


_python_formatwarning = warnings.formatwarning
#: Salacia's input warnings besides `InputWarning` (defined where the model needs them)
_ONE_LINE_WARNINGS = ("salacia.sea.SeaDiscretisationWarning",)


def _one_line_warning(message, category, filename, lineno, line=None):
    """``warning: <message>`` for Salacia's input warnings, Python's own format (file, line
    and source line) for every other warning."""
    if issubclass(category, InputWarning) or f"{category.__module__}.{category.__qualname__}" in _ONE_LINE_WARNINGS:
        return f"warning: {message}\n"
    return _python_formatwarning(message, category, filename, lineno, line)


warnings.formatwarning = _one_line_warning
#: module name under which the warnings of a config that is refused anyway are issued: they
#: are ignored by default (the refusal is the one line on stderr) but still seen by
#: ``pytest.warns`` and ``python -W always``
_REFUSED_MODULE = "salacia.config.refused"
warnings.filterwarnings("ignore", module=re.escape(_REFUSED_MODULE) + "$")


#: where the config checks' warnings are issued from: one registry, so that a check made
#: twice (solver.py and the runner call `check_run`) says it once
_WARNING_REGISTRY: dict = {}


def _issue_warnings(notes, refused: bool) -> None:
    """Issue the ``(message, category)`` warnings of a check, each once per process; as
    `_REFUSED_MODULE` (not printed) when the config is refused."""
    for message, category in notes:
        warnings.warn_explicit(message, category, "salacia/config.py", 0,
                               module=_REFUSED_MODULE if refused else __name__,
                               registry=None if refused else _WARNING_REGISTRY)


# --------------------------------------------------------------------------- schema


def param(default, unit: str = "-", doc: str = "", *, lo=None, hi=None,
          lo_open: bool = False, hi_open: bool = False, choices=None, kind: str = ""):
    """A config field: default, unit, doc and the allowed range or choices.

    ``lo``/``hi`` are inclusive bounds unless ``lo_open``/``hi_open``; ``kind="windows"``
    marks a list of ``t0-t1`` time windows, ``kind="strings"`` a comma-separated list of
    text items (folders).
    """
    meta = dict(unit=unit, doc=doc, lo=lo, hi=hi, lo_open=lo_open, hi_open=hi_open,
                choices=tuple(choices) if choices is not None else None, kind=kind)
    if isinstance(default, (list, tuple)):
        return field(default=tuple(default), metadata=meta)
    return field(default=default, metadata=meta)


def snake_to_camel(name: str) -> str:
    head, *rest = name.split("_")
    return head + "".join(part[:1].upper() + part[1:] for part in rest)


@dataclass(frozen=True)
class SimulationConfig:
    """[simulation]: the run and its integration (thesis Table B.3)."""

    duration: float = param(300.0, "s", "simulated time; thesis simulationDuration", lo=0.0, lo_open=True)
    use_consistent_mass_method: bool = param(True, "-", "consistent (A.33) or lumped (2.11) leg mass")
    allow_rotary_inertia: bool = param(True, "-", "rotary inertia in the consistent mass")
    allow_shear: bool = param(True, "-", "Timoshenko shear in stiffness and consistent mass")
    leg_handling_velocity: float = param(0.01, "m/s", "leg speed setpoint, positive lowering (0.01 m/s = 0.6 m/min)", lo=-0.1, hi=0.1)
    setpoint_ramp_time: float = param(5.0, "s", "time to ramp the leg speed setpoint from 0", lo=0.0)
    allow_wave_oscillations: bool = param(True, "-", "False: still water")
    excitation_ramp_time: float = param(0.0, "s", "smooth ramp of the wave excitation (0: off, as in the thesis)", lo=0.0)
    structural_damping_ratio: float = param(0.02, "-", "Rayleigh damping ratio ζ (eq. 2.14)", lo=0.0, hi=1.0)
    max_modal_damping_ratio: float = param(1.0, "-", "cap on the modal damping ratio of the Rayleigh damping (a0 + a1 ω²)/(2ω), which exceeds 1 above ≈ 166 Hz for the default leg (triton.modal_damping)", lo=0.0, lo_open=True, hi=1e6)
    initial_state: str = param("equilibrium", "-", "start from static equilibrium or from the thesis' trivial state", choices=("equilibrium", "trivial"))
    integrator: str = param("fast", "-", "rk45: SciPy reference; fast: compiled Dormand-Prince with exact electrical ZOH", choices=("rk45", "fast"))
    rtol: float = param(1e-6, "-", "relative tolerance of the integrator", lo=1e-12, hi=1e-2)
    atol: float = param(1e-9, "-", "absolute tolerance of the integrator", lo=1e-15, hi=1e-2)
    min_step: float = param(1e-9, "s", "a step below this stops the run (step-size collapse)", lo=0.0, lo_open=True)
    modal_cutoff_frequency: float = param(200.0, "Hz", "leg modes above this are dropped in the fast path (0: keep all)", lo=0.0)


@dataclass(frozen=True)
class OutputConfig:
    """[output]: what a run writes (docs/user-guide/outputs.md)."""

    directory: str = param("output", "-", "folder holding output/<run-id>/")
    rate: float = param(20.0, "Hz", "output sample rate of results.nc", lo=0.0, lo_open=True, hi=1e6)
    full_rate_windows: tuple = param((), "s", "comma-separated t0-t1 windows written at every controller sample, e.g. '100-101, 200-200.5'", kind="windows")
    flush_interval: float = param(5.0, "s", "simulated time between flushes of results.nc to disk", lo=0.0, lo_open=True)


@dataclass(frozen=True)
class SeaConfig:
    """[sea]: regular oblique Airy wave (thesis Table 5.1) or irregular sea (docs/sea-states.md).

    ``model = jonswap | spectrum`` draw ``nComponents`` Airy waves from a spectrum
    (`salacia.sea.IrregularSea.from_config`); the hull sees them through the Cummins
    equation (``[hull] hydrodynamics = cummins``), the legs through their Morison loads.
    """

    water_density: float = param(1025.0, "kg/m^3", "ρ_w", lo=0.0, lo_open=True)
    water_depth: float = param(40.0, "m", "d", lo=0.0, lo_open=True)
    wave_height: float = param(2.5, "m", "H (crest to trough)", lo=0.0)
    wave_period: float = param(8.0, "s", "T", lo=0.0, lo_open=True)
    wave_phase: float = param(0.0, "deg", "α_h", lo=-360.0, hi=360.0)
    wave_direction: float = param(30.0, "deg", "ψ_h, from the x axis towards y (irregular seas: the mean direction)", lo=-360.0, hi=360.0)
    gravity: float = param(9.81, "m/s^2", "g", lo=0.0, lo_open=True)
    model: str = param("regular", "-", "sea state: one regular wave (waveHeight, wavePeriod; the thesis), jonswap (DNV-RP-C205 §3.5.5) or spectrum (S(ω) from spectrumFile); irregular seas need [hull] hydrodynamics = cummins", choices=("regular", "jonswap", "spectrum"))
    significant_wave_height: float = param(2.5, "m", "Hs = 4√m0 (jonswap)", lo=0.0)
    peak_period: float = param(8.0, "s", "Tp = 2π/ω_p (jonswap; ω_p must lie in [omegaMin, omegaMax])", lo=0.0, lo_open=True)
    peak_enhancement: float = param(0.0, "-", "JONSWAP γ in [1, 10], or 0: DNV-RP-C205 §3.5.5.5 rule from Tp/√Hs (jonswap)", lo=0.0, hi=10.0)
    spectrum_file: str = param("", "-", "CSV of ω [rad/s], S [m² s/rad], two columns, one header line allowed; relative to the working directory, then the repository root (spectrum)")
    omega_min: float = param(0.2, "rad/s", "lowest component frequency (jonswap, spectrum)", lo=0.0, lo_open=True)
    omega_max: float = param(3.0, "rad/s", "highest component frequency (jonswap, spectrum)", lo=0.0, lo_open=True)
    n_components: int = param(200, "-", "wave components, one random frequency in each of n equal bins; the record repeats after 2π n/(omegaMax − omegaMin), which should exceed the duration (warned)", lo=1, hi=100000)
    seed: int = param(1, "-", "integer seed of the component frequencies, phases and directions", lo=0)
    spreading: str = param("none", "-", "directional spreading about waveDirection: none (long-crested) or cos2s", choices=("none", "cos2s"))
    spreading_exponent: float = param(10.0, "-", "s of the cos-2s spreading D ∝ cos^(2s)(θ/2) (spreading = cos2s)", lo=0.0, lo_open=True, hi=1000.0)


@dataclass(frozen=True)
class HullConfig:
    """[hull]: rigid rectangular barge (thesis Table 5.2)."""

    mass: float = param(5.0e6, "kg", "m_hull, uniformly distributed", lo=0.0, lo_open=True)
    length: float = param(60.0, "m", "l_hull (along x)", lo=0.0, lo_open=True)
    width: float = param(20.0, "m", "b_hull (along y)", lo=0.0, lo_open=True)
    height: float = param(8.0, "m", "h_hull", lo=0.0, lo_open=True)
    mooring_period: float = param(25.0, "s", "T_moor (eq. 5.3)", lo=0.0, lo_open=True)
    panel_size: float = param(1.0, "m", "BEM panel size (convergence study: docs/hull-bem.md)", lo=0.05, hi=10.0)
    bem_cache_dir: str = param(".cache/bem", "-", "folder of cached BEM results (netCDF), outside git")
    hydrodynamics: str = param("frequency", "-", "hull radiation: frequency (the thesis: added mass and damping at the wave frequency, one BEM frequency; regular waves only) or cummins (A∞ plus the radiation memory of the BEM damping over radiationOmegaMax as state-space states; any sea; one BEM sweep per hull and draught, 2-3 min at 1 m panels, cached in bemCacheDir; salacia/radiation.py, docs/hull-bem.md; examples/extended_physics.ini)", choices=("frequency", "cummins"))
    radiation_omega_min: float = param(0.1, "rad/s", "lowest BEM frequency of the Cummins grid (B is taken linear to 0 below; finite depth: Capytaine's Green function fails below K d ~ 0.03, 0.05 rad/s at 40 m); also the lowest wave component of an irregular sea", lo=0.01, hi=1.0)
    radiation_omega_step: float = param(0.05, "rad/s", "BEM frequency step of the Cummins grid (radiationOmegaMin..radiationOmegaMax; the memory is resolved up to π/step s)", lo=0.005, hi=0.5)
    radiation_omega_max: float = param(2.0, "rad/s", "highest BEM frequency of the Cummins grid (above it B is continued as ω⁻³ and the hull feels no wave excitation; docs/hull-bem.md: 1 m panels are unreliable above ~2.4 rad/s); must exceed the JONSWAP peak", lo=0.5, hi=8.0)
    radiation_max_order: int = param(10, "-", "largest state-space order per coupled pair of the radiation fit (R² >= 0.995 on K(t) and B(ω) required, salacia.hull.RADIATION_R2_MIN)", lo=2, hi=20)
    hydrostatics: str = param("linear", "-", "heave, roll and pitch restoring: linear (thesis, K_h at the initial draught) or wetted_box (buoyancy and metacentric restoring of the instantaneous wetted box: the buoyancy falls to zero as the keel leaves the water)", choices=("linear", "wetted_box"))
    draught_sets: int = param(1, "-", "BEM sets of the Cummins hull at draughts from the initial one down to minimumDraught (equal steps), plus an empty set at zero draught: A∞, the radiation memory and the wave excitation interpolated linearly in the current draught T − heave (1: the initial draught only; > 1 needs hydrodynamics = cummins and hydrostatics = wetted_box; each set is one BEM sweep, cached)", lo=1, hi=10)
    minimum_draught: float = param(1.5, "m", "smallest draught of the BEM sets (draughtSets > 1); below it A∞, memory and excitation fall linearly to zero at zero draught (default hull, 1 m panels: at 1.0 m the sway-roll radiation fit misses R² 0.995 at any order)", lo=0.1)


@dataclass(frozen=True)
class LegConfig:
    """[leg]: triangular truss leg and spudcan (thesis Tables 5.3-5.5)."""

    n_bay: int = param(15, "-", "number of leg bays", lo=1, hi=200)
    h_bay: float = param(5.0, "m", "height of a bay", lo=0.0, lo_open=True)
    b_bay: float = param(9.0, "m", "width of a bay (side of the chord triangle)", lo=0.0, lo_open=True)
    chord_subdivisions: int = param(1, "-", "elements per chord member between two levels", lo=1, hi=20)
    spudcan_radius: float = param(8.0, "m", "r_spudcan", lo=0.0, lo_open=True)
    spudcan_height: float = param(2.5, "m", "h_spudcan", lo=0.0, lo_open=True)
    spudcan_mass: float = param(3.0e5, "kg", "m_spudcan", lo=0.0, lo_open=True)
    spudcan_clearance: float = param(1.4, "m", "Δz_spudcan, seabed to spudcan tip at t = 0 (eq. 5.4)", lo=0.0)
    youngs_modulus: float = param(210e9, "Pa", "E_steel", lo=0.0, lo_open=True)
    poisson_ratio: float = param(0.3, "-", "ν_steel", lo=0.0, hi=0.5, hi_open=True)
    density: float = param(7900.0, "kg/m^3", "ρ_steel", lo=0.0, lo_open=True)
    chord_outer_radius: float = param(0.300, "m", "r1 chord", lo=0.0, lo_open=True)
    chord_inner_radius: float = param(0.225, "m", "r2 chord (0: solid)", lo=0.0)
    brace_outer_radius: float = param(0.150, "m", "r1 brace", lo=0.0, lo_open=True)
    brace_inner_radius: float = param(0.115, "m", "r2 brace (0: solid)", lo=0.0)
    buoyancy: str = param("none", "-", "buoyancy of submerged members", choices=("none", "flooded", "sealed"))
    hydrodynamics: str = param("none", "-", "hydrodynamic loads on the leg: none (thesis) or morison (members: relative-velocity Morison drag and wave inertia, added mass in the mass matrix; spudcan per spudcanHydrodynamics; salacia/leg_hydro.py)", choices=("none", "morison"))
    chord_drag_coefficient: float = param(1.05, "-", "C_D of the chords (DNV-RP-C205 §6.7.2: 1.05 rough, racks and marine growth; 0.65 smooth)", lo=0.0, hi=5.0)
    chord_inertia_coefficient: float = param(2.0, "-", "C_M = 1 + C_A of the chords (DNV-RP-C205 Table A-1, §6.7.3: C_A = 1 for KC < 3)", lo=1.0, hi=5.0)
    brace_drag_coefficient: float = param(0.65, "-", "C_D of the braces (DNV-RP-C205 §6.7.2: 0.65 smooth, 1.05 rough)", lo=0.0, hi=5.0)
    brace_inertia_coefficient: float = param(2.0, "-", "C_M = 1 + C_A of the braces (DNV-RP-C205 Table A-1)", lo=1.0, hi=5.0)
    morison_gauss_points: int = param(2, "-", "Gauss points per element for the Morison loads (2: exact for cubic load variations)", lo=1, hi=8)
    morison_cutoff_frequency: float = param(20.0, "Hz", "the member loads act on the leg coordinates below this frequency (0: all): wave and current loads are slow, the drag of faster vibrations negligible (README: 0.4 % of the chord-load range against 0, 1.26x faster)", lo=0.0)
    spudcan_hydrodynamics: str = param("seabed", "-", "spudcan with hydrodynamics = morison: seabed (added mass growing near the seabed, drag, wave inertia), far_field (added mass of unbounded fluid) or none", choices=("seabed", "far_field", "none"))
    spudcan_heave_drag_coefficient: float = param(1.17, "-", "spudcan heave C_D on π r² (disc normal to the flow, Hoerner 1965)", lo=0.0, hi=5.0)
    spudcan_lateral_drag_coefficient: float = param(0.63, "-", "spudcan surge/sway C_D on 2 r h (cylinder across the flow, l/d = 1, Hoerner 1965)", lo=0.0, hi=5.0)
    spudcan_minimum_gap: float = param(0.1, "m", "the near-seabed added mass is held below this gap (potential flow grows as 1/gap)", lo=0.0)
    current_speed: float = param(0.0, "m/s", "current at the still-water level (hydrodynamics = morison)", lo=0.0, hi=5.0)
    current_direction: float = param(0.0, "deg", "direction the current flows towards, from the x axis towards y", lo=-360.0, hi=360.0)
    current_profile: str = param("uniform", "-", "current profile: uniform, or power U (z/d)^exponent (DNV-RP-C205 §4.1.4)", choices=("uniform", "power"))
    current_exponent: float = param(1.0 / 7.0, "-", "exponent of the power-law current profile", lo=0.0, lo_open=True, hi=1.0)
    geometric_stiffness: str = param("none", "-", "gravity's geometric stiffness: none (thesis), pendulum (the hanging leg's weight in the hull's roll/pitch restoring, rigid leg) or axial_preload (P-delta K_G of the hanging state's axial forces on the leg, and the pinion load's lever on the hull)", choices=("none", "pendulum", "axial_preload"))
    rigid_body_rayleigh_damping: bool = param(True, "-", "true (thesis): the Rayleigh mass term a0 M also damps the leg's rigid-body motion (a dashpot to ground); false: the deformation only")


@dataclass(frozen=True)
class JackingConfig:
    """[jacking]: rack-and-pinion jacking systems (docs/theory/jack-house.md)."""

    n_levels: int = param(3, "-", "pinion levels per chord (2 opposed pinions each)", lo=1, hi=10)
    level_heights: tuple = param((9.0, 10.5, 12.0), "m", "height of each pinion level above the keel, ascending")
    pitch_radius: float = param(0.35, "m", "r_p", lo=0.0, lo_open=True)
    n_teeth: int = param(7, "-", "pinion teeth (angle-dependent mesh stiffness)", lo=3, hi=200)
    pinion_inertia: float = param(100.0, "kg m^2", "J_p, pinion + output stage", lo=0.0, lo_open=True)
    mesh_stiffness: float = param(2.0e9, "N/m", "k_m, mean rack-pinion mesh stiffness (ISO 6336 c_γ·b)", lo=0.0, lo_open=True)
    mesh_stiffness_variation: float = param(0.0, "-", "ε in k_m(θ) = k̄(1 + ε cos(z θ_p))", lo=0.0, hi=1.0, hi_open=True)
    mesh_damping_ratio: float = param(0.05, "-", "mesh damping ratio on the pinion's reflected mass", lo=0.0, hi=2.0)
    backlash: float = param(0.002, "m", "total backlash b at the pitch line", lo=0.0)
    gear_ratio: float = param(3250.0, "-", "n_g, rotor speed / pinion speed", lo=1.0)
    gearbox_stiffness: float = param(2.0e8, "N m/rad", "k_g at the pinion side", lo=0.0, lo_open=True)
    gear_efficiency: float = param(1.0, "-", "gearbox efficiency η_g with an overhauling load: tooth friction (1 - η_g)|r_p F| on each pinion opposing its rotation, smoothed through zero speed; lowering a hanging leg then needs η_g x its holding torque, raising (2 - η_g) x (1: lossless, the thesis; multi-stage planetary jacking gearboxes ≈ 0.85-0.95)", lo=0.5, hi=1.0)
    gearbox_damping_ratio: float = param(0.05, "-", "gearbox damping ratio (pinion inertia on k_g)", lo=0.0, hi=2.0)
    rotor_inertia: float = param(1.0, "kg m^2", "J_r, machine rotor + brake + input stage", lo=0.0, lo_open=True)


@dataclass(frozen=True)
class GuidesConfig:
    """[guides]: upper and lower leg guides (docs/theory/jack-house.md)."""

    lower_height: float = param(0.0, "m", "lower guide above the keel", lo=-50.0, hi=100.0)
    upper_height: float = param(16.0, "m", "upper guide above the keel", lo=-50.0, hi=100.0)
    clearance: float = param(0.0, "m", "clearance per side (0: guides in contact, observed beta 0.71 as the thesis 0.6; 0.01 makes the pinions carry ~all of the leg moment, docs/jacking.md)", lo=0.0)
    stiffness: float = param(0.0, "N/m", "k_guide per chord and direction (0: derive from design_beta)", lo=0.0)
    design_beta: float = param(0.6, "-", "design jacking share of the leg moment β (DNV 0.4-0.8)", lo=0.0, lo_open=True, hi=1.0, hi_open=True)
    beta_basis: str = param("rigid_leg", "-", "k_guide from designBeta on a rigid leg (rigid-leg estimate, docs/theory/jack-house.md) or calibrated on the FE leg in the jack house (fe_leg; see docs/jacking.md)", choices=("rigid_leg", "fe_leg"))
    damping_ratio: float = param(0.02, "-", "guide contact damping ratio (contact only, never pulls)", lo=0.0, hi=2.0)


@dataclass(frozen=True)
class SeabedConfig:
    """[seabed]: spudcan-seabed interface (docs/theory/seabed.md)."""

    curves: str = param("seabed_curves/medium_dense_sand", "-", "folder with seabedVertical.csv, seabedHorizontal.csv, seabedRotational.csv")
    model: str = param("virgin", "-", "contact law: virgin (the thesis: virgin soil at every impact), yield_surface (combined V-H-M strain-hardening plasticity, Martin & Houlsby 2001 Model B for clay, Cassidy et al. 2002 Model C for sand; the crater remembered; salacia/seabed_yield.py, docs/seabed-yield-surface.md; examples/extended_physics.ini) or memory (plastic penetration remembered, per-axis lateral springs)", choices=("virgin", "memory", "yield_surface"))
    origin: str = param("touchdown", "-", "horizontal/rotational curves from the touchdown point or the global origin (thesis)", choices=("touchdown", "global"))
    velocity_band: float = param(0.005, "m/s", "regularisation band of the virgin law's velocity switch", lo=0.0, lo_open=True)
    shear_modulus: float = param(20.0e6, "Pa", "soil shear modulus G (elastic stiffness of the yield_surface and memory laws, K_V = 2GD/(1-ν))", lo=0.0, lo_open=True)
    poisson_ratio: float = param(0.3, "-", "soil Poisson ratio", lo=0.0, hi=0.5, hi_open=True)
    radiation_damping: str = param("none", "-", "yield_surface only: foundation radiation damping beside the elastic spring K_V while the spudcan bears: none, or lysmer (vertical dashpot of the contact disc c_V = 3.4 R² √(ρ_s G)/(1-ν) = 0.85 K_V R/V_s, Lysmer & Richart 1966 = Gazetas 1991 ρ_s V_La A; the load kept inside the yield surface; docs/seabed-yield-surface.md)", choices=("none", "lysmer"))
    soil_density: float = param(0.0, "kg/m^3", "saturated bulk density ρ_s of the soil for the radiation dashpot (0: from the seabed curves' submerged unit weight, γ'/g + [sea] waterDensity: 2044 on the shipped sands)", lo=0.0, hi=5000.0)


@dataclass(frozen=True)
class MachineConfig:
    """[machine]: induction machine data sheet (docs/theory/machine.md), one machine per pinion."""

    rated_power: float = param(55.0e3, "W", "rated shaft power", lo=0.0, lo_open=True)
    rated_voltage: float = param(400.0, "V", "rated line-to-line rms voltage", lo=0.0, lo_open=True)
    rated_current: float = param(98.0, "A", "rated line current rms", lo=0.0, lo_open=True)
    power_factor: float = param(0.86, "-", "rated power factor", lo=0.0, lo_open=True, hi=1.0)
    efficiency: float = param(0.944, "-", "rated efficiency", lo=0.0, lo_open=True, hi=1.0)
    rated_speed: float = param(1480.0, "rpm", "rated speed", lo=0.0, lo_open=True)
    rated_frequency: float = param(50.0, "Hz", "rated supply frequency", lo=0.0, lo_open=True)
    poles: int = param(4, "-", "number of poles p (even)", lo=2, hi=64)
    breakdown_torque_ratio: float = param(2.8, "-", "T_max/T_n", lo=1.0, lo_open=True)
    starting_torque_ratio: float = param(2.3, "-", "T_st/T_n (0: not given)", lo=0.0)
    starting_current_ratio: float = param(7.2, "-", "I_st/I_n (0: not given)", lo=0.0)
    loss_torque_ratio: float = param(0.02, "-", "iron, friction and windage losses as a shaft loss torque / rated torque, opposing the rotor's rotation (smoothed through zero speed); the data-sheet fit assumes it, so the rated efficiency holds (salacia.machine.estimate_parameters; 0: a lossless shaft)", lo=0.0, hi=0.5, hi_open=True)


@dataclass(frozen=True)
class InverterConfig:
    """[inverter]: two-level voltage source inverters (docs/theory/control.md)."""

    dc_voltage: float = param(560.0, "V", "DC-link voltage v_DC: the ideal source's voltage (dcLink = ideal) or the diode front end's no-load DC voltage V_0 (dcLink = chopper)", lo=0.0, lo_open=True)
    modulation: str = param("sinusoidal", "-", "V/Hz output: ideal sine (thesis) or sine-triangle carrier PWM", choices=("sinusoidal", "pwm"))
    carrier_frequency: float = param(5000.0, "Hz", "PWM carrier frequency", lo=1.0)
    dc_link: str = param("ideal", "-", "the inverters' shared DC bus: ideal (thesis: a stiff source that takes the regenerated energy back) or chopper (diode front end, capacitor bank and brake chopper: the regenerated energy charges the bus and is burnt in the brake resistor; salacia/dclink.py)", choices=("ideal", "chopper"))
    dc_capacitance_per_machine: float = param(2.0e-3, "F", "dcLink = chopper: bus capacitance per machine (the bus has every inverter's bank)", lo=0.0, hi=1.0, lo_open=True)
    supply_droop_ratio: float = param(0.03, "-", "dcLink = chopper: DC voltage drop of the diode front end at the machines' rated input power / dcVoltage (sets its DC-side resistance)", lo=0.0, hi=0.5, lo_open=True, hi_open=True)
    chopper_on_voltage: float = param(650.0, "V", "dcLink = chopper: bus voltage at which the brake chopper connects its resistor", lo=0.0, lo_open=True)
    chopper_off_voltage: float = param(630.0, "V", "dcLink = chopper: bus voltage at which it disconnects it (hysteresis; dcVoltage < off < on)", lo=0.0, lo_open=True)
    chopper_power_ratio: float = param(2.0, "-", "dcLink = chopper: the brake resistor's power at chopperOnVoltage / the machines' total rated power (2: the torque limit's 2 T_n at rated speed)", lo=0.0, hi=100.0, lo_open=True)


@dataclass(frozen=True)
class ControlConfig:
    """[control]: jacking control law and multi-machine strategy (docs/theory/control.md)."""

    law: str = param("dtc", "-", "control law", choices=("vhz_open", "vhz_closed", "dtc"))
    strategy: str = param("common_chord", "-", "which machines share a speed loop: single_inverter (one V/Hz inverter feeds every machine), common_vessel (one loop), common_leg (one per leg), common_chord (one per chord), individual (one per machine); with one leg common_vessel = common_leg", choices=("single_inverter", "common_vessel", "common_leg", "common_chord", "individual"))
    levelling_gain: float = param(0.0, "1/s", "levelling loop on top of the strategy (0: off): each leg's speed setpoint is corrected by -gain x (hull height at the leg - mean over the legs), |correction| <= |legHandlingVelocity|; needs >= 2 legs and a strategy with one loop per leg or finer", lo=0.0, hi=10.0)
    levelling_filter_time: float = param(30.0, "s", "time constant of the levelling loop's first-order inclinometer filter on the hull's roll and pitch (0: unfiltered, the loop then follows the waves)", lo=0.0, hi=1000.0)
    sampling_frequency: float = param(25000.0, "Hz", "controller sampling frequency f_s (zero-order hold)", lo=1.0, hi=1e6)
    speed_kp: float = param(0.0, "N m s/rad", "speed PI proportional gain at the rotor (0: tuned default, see control.py)", lo=0.0)
    speed_ki: float = param(0.0, "N m/rad", "speed PI integral gain at the rotor (0: tuned default)", lo=0.0)
    torque_limit_ratio: float = param(2.0, "-", "torque setpoint limit / rated torque (dtc)", lo=0.0, lo_open=True)
    current_limit_ratio: float = param(2.0, "-", "stator current limit / rated peak current √2·ratedCurrent: the torque limit (dtc) and the slip clamp (vhz_closed) are at most the steady-state torque and slip at this current and the flux reference (vhz_open has no current feedback)", lo=0.0, lo_open=True, hi=100.0)
    flux_reference_ratio: float = param(1.0, "-", "stator flux reference / rated flux (dtc)", lo=0.1, hi=2.0)
    flux_band_ratio: float = param(0.02, "-", "flux hysteresis band / flux reference (dtc)", lo=0.0, lo_open=True, hi=0.5)
    torque_band_ratio: float = param(0.05, "-", "torque hysteresis band / rated torque (dtc)", lo=0.0, lo_open=True, hi=1.0)
    vhz_boost_ratio: float = param(0.02, "-", "V/Hz low-speed voltage boost / rated voltage", lo=0.0, hi=0.5)
    slip_limit_ratio: float = param(0.9, "-", "vhz_closed slip clamp / breakdown slip", lo=0.0, lo_open=True, hi=1.0)
    speed_bandwidth: float = param(2.0, "Hz", "speed-loop bandwidth of the tuned default gains (double pole at -2π·f on the rotor inertia, see control.py)", lo=0.0, lo_open=True, hi=1000.0)
    flux_estimator_crossover: float = param(2.0, "Hz", "dtc stator-flux estimator: current model below, voltage model above this frequency", lo=0.0, lo_open=True, hi=1000.0)


@dataclass(frozen=True)
class ProtectionConfig:
    """[protection]: drive trips checked at every output sample (salacia.protection)."""

    overcurrent_ratio: float = param(5.0, "-", "trip when a machine's stator current peak (space-vector magnitude) exceeds this × the rated peak √2·ratedCurrent (5: 693 A, between the current at breakdown slip 518 A and at locked rotor 765 A; salacia.protection)", lo=0.0, lo_open=True, hi=100.0)
    overspeed_ratio: float = param(1.5, "-", "trip when a rotor's |speed| exceeds this × the synchronous speed 4π·ratedFrequency/poles", lo=0.0, lo_open=True, hi=100.0)
    overtorque_ratio: float = param(1.2, "-", "trip when a machine's |electromagnetic torque| exceeds this × its breakdown torque at rated voltage and frequency", lo=0.0, lo_open=True, hi=100.0)
    jack_house_check: bool = param(True, "-", "stop when a pinion or guide contact leaves the chords' rack (rack end reached, leg out of the jack house)")
    dc_overvoltage: float = param(800.0, "V", "trip when the inverters' shared DC bus exceeds this at a controller sample ([inverter] dcLink = chopper: an undersized brake chopper; 400 V drives trip at 800-850 V)", lo=0.0, lo_open=True)


@dataclass(frozen=True)
class VesselConfig:
    """[vessel]: the legs on the hull (issue 14): positions, per-leg soil and seabed height."""

    leg_x: tuple = param((0.0,), "m", "x of every leg's axis from the hull centroid (along the length), comma-separated, one per leg (the thesis: one leg at 0)")
    leg_y: tuple = param((0.0,), "m", "y of every leg's axis from the hull centroid (across), one per leg")
    leg_seabed_curves: tuple = param((), "-", "per-leg seabed curve folders, one per leg (empty: [seabed] curves under every leg)", kind="strings")
    leg_clearances: tuple = param((), "m", "per-leg spudcan tip to seabed at t = 0, one per leg (empty: [leg] spudcanClearance under every leg; an uneven seabed)")
    detail_leg: int = param(0, "-", "the leg whose members, pinions and machines results.nc and the figures describe in full (every leg's loads, penetration and rack phase are written for all legs)", lo=0)


SECTIONS: dict[str, type] = {
    "simulation": SimulationConfig,
    "output": OutputConfig,
    "sea": SeaConfig,
    "hull": HullConfig,
    "leg": LegConfig,
    "jacking": JackingConfig,
    "guides": GuidesConfig,
    "seabed": SeabedConfig,
    "machine": MachineConfig,
    "inverter": InverterConfig,
    "control": ControlConfig,
    "protection": ProtectionConfig,
    "vessel": VesselConfig,
}


@dataclass(frozen=True)
class Config:
    """All parameters of a run, one frozen dataclass per ``config.ini`` section."""

    simulation: SimulationConfig = field(default_factory=SimulationConfig)
    output: OutputConfig = field(default_factory=OutputConfig)
    sea: SeaConfig = field(default_factory=SeaConfig)
    hull: HullConfig = field(default_factory=HullConfig)
    leg: LegConfig = field(default_factory=LegConfig)
    jacking: JackingConfig = field(default_factory=JackingConfig)
    guides: GuidesConfig = field(default_factory=GuidesConfig)
    seabed: SeabedConfig = field(default_factory=SeabedConfig)
    machine: MachineConfig = field(default_factory=MachineConfig)
    inverter: InverterConfig = field(default_factory=InverterConfig)
    control: ControlConfig = field(default_factory=ControlConfig)
    protection: ProtectionConfig = field(default_factory=ProtectionConfig)
    vessel: VesselConfig = field(default_factory=VesselConfig)

    @property
    def n_legs(self) -> int:
        """Legs on the hull (``[vessel] legX``)."""
        return len(self.vessel.leg_x)

    def with_overrides(self, overrides: Mapping[str, Any]) -> "Config":
        """A new, validated config with ``{"section.key": value}`` replaced.

        Keys may be written as in the file (``sea.waveHeight``) or as fields
        (``sea.wave_height``); values may be typed or strings as in the file.
        """
        raw = self.to_raw()
        return _build(raw, "config", _merge_overrides(raw, overrides), overridden_keys(overrides))

    def to_raw(self) -> dict[str, dict[str, str]]:
        """The config as ``{section: {camelKey: text}}``, exactly as a file holds it."""
        return {name: {snake_to_camel(f.name): format_value(getattr(getattr(self, name), f.name))
                       for f in fields(cls)}
                for name, cls in SECTIONS.items()}

    def to_ini(self) -> str:
        """The config as ``config.ini`` text with units in comments (for output/<run-id>/)."""
        return default_ini_text(self)


# --------------------------------------------------------------------------- parsing


def format_value(value) -> str:
    """A value as config.ini writes it (booleans true/false, lists and windows comma-separated)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, tuple):
        if value and isinstance(value[0], tuple):
            return ", ".join(f"{format_value(a)}-{format_value(b)}" for a, b in value)
        return ", ".join(format_value(v) for v in value)
    return str(value)


_TRUE = {"true", "yes", "on", "1"}
_FALSE = {"false", "no", "off", "0"}


def _parse_value(cls_field, text: str):
    """Text → typed value of a field; raises ValueError with what is allowed."""
    typ = cls_field.type
    text = text.strip()
    if typ in ("bool", bool):
        low = text.lower()
        if low in _TRUE:
            return True
        if low in _FALSE:
            return False
        raise ValueError("expected a boolean (true/false)")
    if typ in ("int", int):
        try:
            return int(text)
        except ValueError:
            raise ValueError("expected an integer") from None
    if typ in ("float", float):
        try:
            value = float(text)
        except ValueError:
            raise ValueError("expected a number") from None
        if not math.isfinite(value):
            raise ValueError("expected a finite number")
        return value
    if typ in ("tuple", tuple):
        if not text:
            return ()
        parts = [part.strip() for part in text.split(",")]
        if cls_field.metadata.get("kind") == "strings":
            if any(not part for part in parts):
                raise ValueError("expected comma-separated non-empty items")
            return tuple(parts)
        try:
            if cls_field.metadata.get("kind") == "windows":
                value = tuple(tuple(float(t) for t in re.fullmatch(r"([^-]+)-([^-]+)", part).groups())
                              for part in parts)
            else:
                value = tuple(float(part) for part in parts)
        except (ValueError, AttributeError):
            if cls_field.metadata.get("kind") == "windows":
                raise ValueError("expected time windows 't0-t1' separated by commas, t0, t1 >= 0") from None
            raise ValueError("expected comma-separated numbers") from None
        # nan/inf parse as floats but no length, height or time is one (issue 16)
        for i, item in enumerate(value, start=1):
            numbers = item if isinstance(item, tuple) else (item,)
            if not all(math.isfinite(x) for x in numbers):
                what = "window" if isinstance(item, tuple) else "element"
                raise ValueError(f"{what} {i} ({parts[i - 1]!r}) is not finite; expected finite numbers")
        return value
    return text


def _check_range(cls_field, value) -> str | None:
    meta = cls_field.metadata
    if meta.get("choices") is not None and value not in meta["choices"]:
        return f"expected one of {', '.join(meta['choices'])}"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    lo, hi = meta.get("lo"), meta.get("hi")
    too_low = lo is not None and (value <= lo if meta["lo_open"] else value < lo)
    too_high = hi is not None and (value >= hi if meta["hi_open"] else value > hi)
    if too_low or too_high:
        left = "(" if meta["lo_open"] else "["
        right = ")" if meta["hi_open"] else "]"
        lo_text = "-inf" if lo is None else f"{lo:g}"
        hi_text = "inf" if hi is None else f"{hi:g}"
        unit = meta.get("unit", "-")
        return f"out of range: allowed {left}{lo_text}, {hi_text}{right} {unit}"
    return None


def _cross_checks(cfg: Config, overridden=frozenset()) -> list[tuple[str, str, Any, str]]:
    """Checks that involve more than one key; ``overridden`` (the ``(section, camelKey)``
    pairs set by overrides) picks which of the keys of a relation a problem names.  The
    warnings found on the way are issued at the end, not printed when there are problems."""
    p = []
    notes = []  # (message, warning category)
    leg = cfg.leg
    if leg.chord_inner_radius >= leg.chord_outer_radius:
        p.append(("leg", "chordInnerRadius", leg.chord_inner_radius,
                  f"must be smaller than chordOuterRadius = {leg.chord_outer_radius}"))
    if leg.brace_inner_radius >= leg.brace_outer_radius:
        p.append(("leg", "braceInnerRadius", leg.brace_inner_radius,
                  f"must be smaller than braceOuterRadius = {leg.brace_outer_radius}"))
    jk = cfg.jacking
    if len(jk.level_heights) != jk.n_levels:
        p.append(("jacking", "levelHeights", format_value(jk.level_heights),
                  f"expected nLevels = {jk.n_levels} heights"))
    elif any(b <= a for a, b in zip(jk.level_heights, jk.level_heights[1:])):
        p.append(("jacking", "levelHeights", format_value(jk.level_heights), "heights must be strictly ascending"))
    gd = cfg.guides
    if gd.upper_height <= gd.lower_height:
        p.append(("guides", "upperHeight", gd.upper_height,
                  f"must be above lowerHeight = {gd.lower_height}"))
    leg_length = leg.n_bay * leg.h_bay
    if jk.level_heights and max(list(jk.level_heights) + [gd.upper_height]) - gd.lower_height > leg_length:
        p.append(("guides", "upperHeight", gd.upper_height,
                  f"jack house spans more than the leg length {leg_length:g} m"))
    if cfg.machine.poles % 2:
        p.append(("machine", "poles", cfg.machine.poles, "must be even"))
    else:
        p.extend(_machine_checks(cfg, overridden))
    ctl = cfg.control
    if ctl.strategy == "single_inverter" and ctl.law == "dtc":
        p.append(("control", "strategy", ctl.strategy,
                  "single_inverter feeds all machines in parallel and allows V/Hz only "
                  "(law = vhz_open or vhz_closed), not dtc"))
    if ctl.levelling_gain > 0.0 and (cfg.n_legs < 2 or ctl.strategy in ("single_inverter", "common_vessel")):
        p.append(("control", "levellingGain", ctl.levelling_gain,
                  f"levelling corrects each leg's speed: it needs >= 2 legs ([vessel] has {cfg.n_legs}) and a "
                  f"strategy with a speed loop per leg (common_leg, common_chord, individual), not {ctl.strategy}"))
    if cfg.inverter.modulation == "pwm" and ctl.law != "dtc":
        p.append(("inverter", "modulation", cfg.inverter.modulation,
                  "carrier PWM of the V/Hz output is not yet coupled into the time integration "
                  "(salacia.inverter.pwm_segments exists); allowed here: sinusoidal"))
    inv = cfg.inverter
    if inv.dc_link == "chopper" and not inv.chopper_on_voltage < cfg.protection.dc_overvoltage:
        p.append(("protection", "dcOvervoltage", cfg.protection.dc_overvoltage,
                  f"allowed: above [inverter] chopperOnVoltage {inv.chopper_on_voltage:g} V (the chopper acts first)"))
    if inv.dc_link == "chopper" and not inv.dc_voltage < inv.chopper_off_voltage < inv.chopper_on_voltage:
        p.append(("inverter", "chopperOffVoltage", inv.chopper_off_voltage,
                  f"allowed: between dcVoltage {inv.dc_voltage:g} V and chopperOnVoltage {inv.chopper_on_voltage:g} V "
                  "(the chopper must not burn the supply's energy at no load)"))
    hull, sea = cfg.hull, cfg.sea
    draught = _draught(cfg)
    if draught is None:
        pass  # the leg itself is invalid (listed above): no draught to check
    elif draught >= hull.height:
        p.append(("hull", "mass", hull.mass,
                  f"hull sinks: draught {draught:.2f} m >= height {hull.height} m"))
    elif draught >= sea.water_depth:
        p.append(("sea", "waterDepth", sea.water_depth, f"shallower than the draught {draught:.2f} m"))
    if hull.draught_sets > 1:
        if hull.hydrodynamics != "cummins" or hull.hydrostatics != "wetted_box":
            p.append(("hull", "draughtSets", hull.draught_sets,
                      "draught-dependent hydrodynamics need hydrodynamics = cummins and hydrostatics = wetted_box "
                      f"(here {hull.hydrodynamics}, {hull.hydrostatics})"))
        elif draught is not None and not hull.minimum_draught < draught:
            p.append(("hull", "minimumDraught", hull.minimum_draught,
                      f"allowed: below the initial draught {draught:.3f} m"))
    if not cfg.seabed.curves.strip():
        p.append(("seabed", "curves", cfg.seabed.curves,
                  "required: a folder holding seabedVertical.csv, seabedHorizontal.csv and "
                  "seabedRotational.csv (e.g. seabed_curves/medium_dense_sand)"))
    for t0, t1 in cfg.output.full_rate_windows:
        if t1 <= t0:
            p.append(("output", "fullRateWindows", f"{t0}-{t1}", "each window needs t1 > t0"))
    p.extend(_output_checks(cfg))
    if draught is not None and draught < min(hull.height, sea.water_depth):
        p.extend(_bem_input_checks(cfg, overridden))
    p.extend(_sea_checks(cfg, notes))
    p.extend(_vessel_checks(cfg))
    _issue_warnings(notes, refused=bool(p))
    return p


def _pick(section: str, candidates, default: str, overridden) -> str:
    """The key of ``candidates`` an override set, else ``default``: a relation between keys
    is refused under the key the user changed."""
    return next((key for key in candidates if (section, key) in overridden), default)


def _down(x: float) -> str:
    """``x`` to 4 significant digits, rounded down (an upper bound stated as allowed)."""
    if not (math.isfinite(x) and x > 0.0):
        return f"{x:g}"
    scale = 10.0 ** (math.floor(math.log10(x)) - 3)
    return f"{math.floor(x / scale * (1 + 1e-12)) * scale:.6g}"


def _up(x: float) -> str:
    """``x`` to 4 significant digits, rounded up (a lower bound stated as allowed)."""
    if not (math.isfinite(x) and x > 0.0):
        return f"{x:g}"
    scale = 10.0 ** (math.floor(math.log10(x)) - 3)
    return f"{math.ceil(x / scale * (1 - 1e-12)) * scale:.6g}"


def _output_checks(cfg: Config) -> list[tuple[str, str, Any, str]]:
    """[output]: a folder to write in (the rate against f_s: `_output_rate_problem`)."""
    p = []
    out = cfg.output
    if not out.directory.strip():
        p.append(("output", "directory", out.directory,
                  "required: the folder that holds the run folders (e.g. output); empty would write them "
                  "into the current folder"))
    return p


def _output_rate_problem(cfg: Config) -> tuple[str, str, Any, str] | None:
    """``[output] rate`` above the controller sampling frequency f_s: an output sample is taken
    at a controller sample (every round(f_s/rate) samples), so results.nc would get f_s."""
    out, f_s = cfg.output, cfg.control.sampling_frequency
    if out.rate <= f_s:
        return None
    return ("output", "rate", out.rate,
            f"above the controller sampling frequency [control] samplingFrequency = {f_s:g} Hz, the fastest "
            f"results.nc can be written (one sample per controller sample); allowed (0, {f_s:g}] Hz")


def _machine_checks(cfg: Config, overridden=frozenset()) -> list[tuple[str, str, Any, str]]:
    """[machine]: a data sheet that fits a single-cage machine (`salacia.machine`).

    In order, each refusal stating the range of its key that fits the other data:

    1. the rated input power from the electrical data, √3 V_n I_n cos φ_n, and from the
       shaft power, P_n/η_n, agree within `salacia.machine.INPUT_POWER_TOLERANCE` (5 %);
    2. the rated speed lies below the synchronous speed n_s = 120 f/p with a rated slip
       s_n = 1 − n_n/n_s whose losses the efficiency covers: η_n < `salacia.machine.
       efficiency_limit` = 1 / ((1 + ρ)/(1 − s_n) + P_cu,s,min/P_n) (the rotor copper loss
       s_n P_ag, the shaft loss torque ρ T_n and at least `STATOR_RESISTANCE_MIN_PU` of stator
       copper loss);
    3. the least-squares fit gives a physical circuit that reproduces the sheet
       (`salacia.machine.estimate_parameters`, `DataSheetError`).
    """
    from salacia import machine as machine_model

    mc = cfg.machine
    p_n, v_n, i_n, cos_phi, eta = (mc.rated_power, mc.rated_voltage, mc.rated_current, mc.power_factor,
                                   mc.efficiency)
    rho, f_e, poles, n_n = mc.loss_torque_ratio, mc.rated_frequency, mc.poles, mc.rated_speed
    tol = machine_model.INPUT_POWER_TOLERANCE
    s_in = math.sqrt(3.0) * v_n * i_n  # rated apparent input [VA]
    p_in_el, p_in_eta = s_in * cos_phi, p_n / eta  # rated input power two ways [W]
    eta_el = p_n / p_in_el
    stator_loss_ratio = machine_model.STATOR_RESISTANCE_MIN_PU * s_in / p_n  # P_cu,s,min / P_n

    def slip(n_poles: int) -> float:
        return 1.0 - n_n * n_poles / (120.0 * f_e)  # eq. 4.1

    def eta_limit(n_poles: int) -> float:
        return machine_model.efficiency_limit(slip(n_poles), rho, stator_loss_ratio)

    s_n, n_sync, eta_max = slip(poles), 120.0 * f_e / poles, eta_limit(poles)
    eta_lo, eta_hi = eta_el / (1.0 + tol), min(eta_el / (1.0 - tol), 1.0)
    if eta_max > 0.0:
        eta_hi = min(eta_hi, eta_max)
    efficiency_range = (f"[{_up(eta_lo)}, {_down(eta_hi)}{')' if eta_hi == eta_max else ']'}" if eta_hi > eta_lo
                        else "none")
    # 1. the two rated input powers
    mismatch = p_in_eta / p_in_el - 1.0
    if abs(mismatch) > tol:
        key = _pick("machine", ("ratedPower", "ratedCurrent", "ratedVoltage", "powerFactor", "efficiency"),
                    "efficiency" if eta_hi > eta_lo else "ratedPower", overridden)
        lo, hi = 1.0 / (1.0 + tol), 1.0 / (1.0 - tol)
        allowed = {
            "ratedPower": f"[{_up(eta * p_in_el * (1.0 - tol))}, {_down(eta * p_in_el * (1.0 + tol))}] W",
            "ratedCurrent": f"[{_up(p_in_eta / (math.sqrt(3.0) * v_n * cos_phi) * lo)}, "
                            f"{_down(p_in_eta / (math.sqrt(3.0) * v_n * cos_phi) * hi)}] A",
            "ratedVoltage": f"[{_up(p_in_eta / (math.sqrt(3.0) * i_n * cos_phi) * lo)}, "
                            f"{_down(p_in_eta / (math.sqrt(3.0) * i_n * cos_phi) * hi)}] V",
            "powerFactor": (f"[{_up(p_in_eta / s_in * lo)}, {_down(min(1.0, p_in_eta / s_in * hi))}]"
                            if p_in_eta / s_in * lo < 1.0 else "none (the current and voltage are too small)"),
            "efficiency": efficiency_range,
        }[key]
        return [("machine", key, getattr(mc, _field_name(key)),
                 f"the rated input power from the electrical data √3 V_n I_n cos φ_n = {p_in_el / 1e3:.4g} kW and "
                 f"from the shaft power P_n/η_n = {p_in_eta / 1e3:.4g} kW differ by {100.0 * mismatch:+.1f} %: more "
                 f"than ±{100.0 * tol:g} % (the IEC 60034-1 tolerances of η and cos φ, "
                 f"salacia.machine.INPUT_POWER_TOLERANCE); allowed {key} {allowed} with the other rated data")]
    # 2. the rated speed below the synchronous speed, with a slip the efficiency covers
    if not eta < eta_max:
        alternatives = [q for q in range(2, 66, 2) if q != poles and eta < eta_limit(q)]
        x = 1.0 / eta - stator_loss_ratio
        s_max = 1.0 - (1.0 + rho) / x if x > 1.0 + rho else 0.0  # η < efficiency_limit(s) ⇔ s < s_max
        if s_n <= 0.0:
            reason = (f"ratedSpeed {n_n:g} rpm is at or above the synchronous speed n_s = 120 f/p = {n_sync:g} rpm "
                      f"(ratedFrequency {f_e:g} Hz, poles {poles}): an induction machine motors below it (rated "
                      f"slip s_n = 1 − n_n/n_s = {s_n:.4g}, must be > 0)")
        else:
            reason = (f"the rated slip s_n = 1 − n_n/n_s = {s_n:.4g} (ratedSpeed {n_n:g} rpm, synchronous "
                      f"{n_sync:g} rpm) loses s_n/(1 − s_n) P_n in the rotor; with the shaft loss torque "
                      f"lossTorqueRatio {rho:g} T_n and a stator copper loss of at least "
                      f"{100.0 * machine_model.STATOR_RESISTANCE_MIN_PU:g} % of √3 V_n I_n the efficiency is below "
                      f"1/((1 + ρ)/(1 − s_n) + P_cu,s/P_n) = {eta_max:.4f} (salacia.machine.efficiency_limit), "
                      f"not {eta:g}")
        speeds = (f"({_up(n_sync * (1.0 - s_max))}, {_down(n_sync)}) rpm" if s_max > 0.0 else
                  "none at this efficiency")
        key = _pick("machine", ("poles", "ratedSpeed", "ratedFrequency", "efficiency", "lossTorqueRatio"),
                    "poles" if alternatives else ("ratedSpeed" if s_n <= 0.0 else "efficiency"), overridden)
        allowed = {
            "poles": (f"poles = {', '.join(map(str, alternatives))} for ratedSpeed {n_n:g} rpm at {f_e:g} Hz"
                      if alternatives else f"none for ratedSpeed {n_n:g} rpm at {f_e:g} Hz"),
            "ratedSpeed": f"ratedSpeed {speeds}",
            "ratedFrequency": (f"ratedFrequency ({_up(n_n * poles / 120.0)}, "
                               f"{_down(n_n * poles / 120.0 / (1.0 - s_max))}) Hz" if s_max > 0.0
                               else "none at this efficiency"),
            "efficiency": f"efficiency {efficiency_range}",
            "lossTorqueRatio": (f"lossTorqueRatio [0, {_down((1.0 - s_n) * x - 1.0)})"
                                if 0.0 < s_n < 1.0 and (1.0 - s_n) * x > 1.0 else "none at this slip and efficiency"),
        }
        also = "" if key == "ratedSpeed" or s_max <= 0.0 else f", or ratedSpeed {speeds}"
        return [("machine", key, getattr(mc, _field_name(key)), f"{reason}; allowed {allowed[key]}{also}")]
    # 3. the fitted circuit
    try:
        machine_model.MachineParameters.from_config(cfg)
    except machine_model.DataSheetError as exc:
        # the key the fit blames, or one the user changed (each rated quantity shapes the fit)
        key = _pick("machine", ("breakdownTorqueRatio", "powerFactor", "efficiency", "ratedCurrent", "ratedSpeed",
                                "ratedPower", "ratedVoltage", "lossTorqueRatio", "startingTorqueRatio",
                                "startingCurrentRatio"),
                    "ratedSpeed" if exc.field == "rated_speed_rpm" else snake_to_camel(exc.field), overridden)
        return [("machine", key, getattr(mc, _field_name(key)),
                 f"the data sheet fits no single-cage machine: {exc.message}")]
    except (ValueError, ArithmeticError, RuntimeError) as exc:
        return [("machine", "", None, f"the data sheet cannot be fitted: {exc}")]
    return []


def _field_name(camel: str) -> str:
    """camelCase key → snake_case field name."""
    return re.sub(r"([A-Z])", lambda m: "_" + m.group(1).lower(), camel)


def _bem_input_checks(cfg: Config, overridden=frozenset()) -> list[tuple[str, str, Any, str]]:
    """The hull BEM's inputs that Capytaine refuses or fails on, before meshing.

    * ``[hull] panelSize`` at most the hull's length and width (`salacia.hull.box_hydrodynamics`).
    * The frequencies solved in finite depth d: the regular wave's 2π/wavePeriod (every sea
      model: the frequency-domain terms) and, with hydrodynamics = cummins, the grid's
      radiationOmegaMin, each with K d >= `salacia.hull.BEM_MIN_KD` (K from the linear
      dispersion ω² = g K tanh K d): below it Capytaine's finite-depth Green function has
      no Prony decomposition and the solve fails.
    """
    from salacia import hull as hull_model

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
           f"salacia.hull.BEM_MIN_KD)")
    omega = 2.0 * math.pi / sea.wave_period
    kd = hull_model.bem_kd(omega, d, g)
    if kd < kd_min:
        key = _pick("sea", ("wavePeriod", "waterDepth"), "wavePeriod", overridden)
        allowed = (f"allowed (0, {_down(2.0 * math.pi / omega_lo)}) s in waterDepth {d:g} m" if key == "wavePeriod"
                   else f"allowed waterDepth >= {_up(hull_model.bem_shallowest_depth(omega, g))} m at wavePeriod "
                        f"{sea.wave_period:g} s")
        p.append(("sea", key, getattr(sea, _field_name(key)),
                  f"the hull BEM solves the regular wave's ω = 2π/wavePeriod = {omega:.4g} rad/s (every sea model): "
                  f"K d = {kd:.3g} in waterDepth {d:g} m; {why}; {allowed}"))
    if hc.hydrodynamics == "cummins":
        kd = hull_model.bem_kd(hc.radiation_omega_min, d, g)
        if kd < kd_min:
            p.append(("hull", "radiationOmegaMin", hc.radiation_omega_min,
                      f"the Cummins BEM grid's lowest frequency gives K d = {kd:.3g} in waterDepth {d:g} m; {why}; "
                      f"allowed [{_up(max(omega_lo, 0.01))}, 1] rad/s here"))
    return p


#: most legs a vessel may have (six-legged WTIVs exist; more is a typo)
MAX_LEGS = 8


def _vessel_checks(cfg: Config) -> list[tuple[str, str, Any, str]]:
    """[vessel]: one position per leg, inside the hull's footprint, spudcans apart; the
    per-leg lists empty or one entry per leg."""
    p = []
    vs, hull, leg = cfg.vessel, cfg.hull, cfg.leg
    n = len(vs.leg_x)
    if not 1 <= n <= MAX_LEGS:
        p.append(("vessel", "legX", format_value(vs.leg_x), f"expected 1 to {MAX_LEGS} leg positions"))
        return p
    if len(vs.leg_y) != n:
        p.append(("vessel", "legY", format_value(vs.leg_y), f"expected one y per leg: legX has {n}"))
        return p
    for key, values in (("legSeabedCurves", vs.leg_seabed_curves), ("legClearances", vs.leg_clearances)):
        if values and len(values) != n:
            p.append(("vessel", key, format_value(values), f"expected empty or one entry per leg ({n})"))
    if any(c < 0.0 for c in vs.leg_clearances):
        p.append(("vessel", "legClearances", format_value(vs.leg_clearances), "clearances must be >= 0 m"))
    if vs.detail_leg >= n:
        p.append(("vessel", "detailLeg", vs.detail_leg, f"out of range: allowed [0, {n - 1}] (legs 0..{n - 1})"))
    # the chords (b_bay/√3 from the axis) pass through the hull's leg wells
    r_chord = leg.b_bay / math.sqrt(3.0)
    for k, (x, y) in enumerate(zip(vs.leg_x, vs.leg_y)):
        if abs(x) + r_chord > 0.5 * hull.length or abs(y) + r_chord > 0.5 * hull.width:
            p.append(("vessel", "legX" if abs(x) + r_chord > 0.5 * hull.length else "legY",
                      f"leg {k}: ({x:g}, {y:g})",
                      f"the leg's chords ({r_chord:.2f} m from its axis) leave the hull's footprint "
                      f"{hull.length:g} m x {hull.width:g} m centred at 0"))
    for i in range(n):
        for j in range(i + 1, n):
            d = math.hypot(vs.leg_x[i] - vs.leg_x[j], vs.leg_y[i] - vs.leg_y[j])
            if d < 2.0 * leg.spudcan_radius:
                p.append(("vessel", "legX", format_value(vs.leg_x),
                          f"legs {i} and {j} are {d:.2f} m apart: their spudcans (radius "
                          f"{leg.spudcan_radius:g} m) overlap"))
    return p


# Sea models each hull radiation model can be coupled to: the frequency-domain constants
# hold for one steady regular wave only; the Cummins equation for any sea.
HULL_COUPLED_SEA_MODELS = {"frequency": ("regular",), "cummins": ("regular", "jonswap", "spectrum")}

_SEA_ENERGY_CAPTURE = 0.99  # warn when [omegaMin, omegaMax] holds less of m0 than this


def _sea_checks(cfg: Config, notes: list | None = None) -> list[tuple[str, str, Any, str]]:
    """[sea] checks of the irregular-sea keys (docs/sea-states.md).

    Errors: peakEnhancement in (0, 1); omegaMin >= omegaMax; for ``model = spectrum`` a
    missing or malformed spectrumFile (`salacia.sea.read_spectrum_file`: two numeric
    columns, ω strictly increasing, S >= 0 finite, >= 2 rows; the message names the file
    and line) or one without energy in [omegaMin, omegaMax]; an irregular sea without
    ``[hull] hydrodynamics = cummins``; omegaMin below the hull's BEM grid
    (radiationOmegaMin); a JONSWAP ω_p outside the band or the grid.  Components above
    radiationOmegaMax excite the legs but not the hull (`salacia.hull.ExcitationTable`).  Warnings
    (`salacia.sea.SeaDiscretisationWarning`): the record repeats within the duration
    (2π/Δω < duration, Δω = (omegaMax − omegaMin)/nComponents), or the band holds < 99 %
    of the spectrum's m0; appended to ``notes`` as ``(message, category)`` (issued at once
    when ``notes`` is None).
    """
    p = []
    sea = cfg.sea
    own_notes = notes is None
    notes = [] if own_notes else notes
    if 0.0 < sea.peak_enhancement < 1.0:
        p.append(("sea", "peakEnhancement", sea.peak_enhancement,
                  "JONSWAP γ must be >= 1 (1: Pierson-Moskowitz), or 0 for the DNV-RP-C205 rule"))
    if sea.omega_min >= sea.omega_max:
        p.append(("sea", "omegaMin", sea.omega_min, f"must be below omegaMax = {sea.omega_max} rad/s"))
    if sea.model == "regular":
        return p
    import numpy as np

    from salacia import sea as sea_model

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
        from scipy.integrate import quad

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
    if own_notes:
        _issue_warnings(notes, refused=bool(p))
    return p


#: V/Hz: controller samples per period of the rated electrical frequency (the command's
#: frequency and amplitude are updated at f_s; 20 keeps its update within 1/20 period)
VHZ_SAMPLES_PER_PERIOD = 20.0


def drive_problems(cfg: Config) -> list[tuple[str, str, Any, str]]:
    """Checks of a run whose machines are driven by the controller (not a braked run).

    * ``[control] samplingFrequency`` against the machine's electrical time constants.
      DTC applies one inverter voltage vector per sample: with an active vector
      (|u| = 2/3 v_DC) the stator current moves by about (2/3 v_DC) T_s / (σ L_s) in one
      sample (σ L_s the transient inductance, σ = 1 − L_m²/(L_s L_r)).  Keeping that step
      within the rated peak current √2 I_n needs f_s >= (2/3 v_DC) / (σ L_s √2 I_n): 2.0 kHz
      for the default machine (σ L_s = 1.33 mH, √2 I_n = 138.6 A, v_DC = 560 V).  Measured
      (default case, 1 s of lowering): peak current 86 A at 25 kHz, 200 A at 2 kHz, 351 A
      at 1 kHz (2.5 × the rated peak), at 100 Hz 2 700 A and 13.7 × the breakdown torque.
      The weaker bound f_s >= 10/τ'_s (τ'_s = σ L_s/R_s = 23.8 ms, 421 Hz) would let 1 kHz
      through.  V/Hz updates a rotating sinusoid's frequency and amplitude once per sample:
      f_s >= 20 × ratedFrequency (1 kHz at 50 Hz).
    * ``[simulation] legHandlingVelocity`` against what the drive can do at rated speed
      (no field weakening): v_max = r_p ω_n / n_g = 0.0167 m/s for the default drive
      (r_p 0.35 m, ω_n = 1480 rpm = 155.0 rad/s, n_g 3250).

    Returns ``(section, key, value, message)`` problems (`check_run` raises them).
    """
    from salacia.machine import MachineParameters

    p = []
    ctl, mc = cfg.control, cfg.machine
    try:
        mp = MachineParameters.from_config(cfg)
    except (ValueError, RuntimeError, ArithmeticError):
        mp = None  # the data sheet cannot be fitted: refused by the load's checks (_machine_checks)
    f_s = ctl.sampling_frequency
    if ctl.law == "dtc" and mp is not None:
        sigma_ls = (1.0 - mp.L_m ** 2 / (mp.L_s * mp.L_r)) * mp.L_s
        u_active = 2.0 / 3.0 * cfg.inverter.dc_voltage
        i_peak = math.sqrt(2.0) * mc.rated_current
        f_min = u_active / (sigma_ls * i_peak)
        if f_s < f_min:
            p.append(("control", "samplingFrequency", f_s,
                      f"too low for DTC on this machine: one sample of an active voltage vector "
                      f"(2/3 v_DC = {u_active:.0f} V) moves the stator current by (2/3 v_DC)/(σ L_s f_s) "
                      f"= {u_active / (sigma_ls * f_s):.4g} A; within the rated peak √2 I_n = {i_peak:.1f} A "
                      f"needs f_s >= {math.ceil(f_min):d} Hz (σ L_s = {1e3 * sigma_ls:.3g} mH, "
                      f"τ'_s = σ L_s/R_s = {1e3 * sigma_ls / mp.R_s:.3g} ms)"))
    elif ctl.law in ("vhz_open", "vhz_closed"):
        f_min = VHZ_SAMPLES_PER_PERIOD * mc.rated_frequency
        if f_s < f_min:
            p.append(("control", "samplingFrequency", f_s,
                      f"too low for V/Hz: needs f_s >= {VHZ_SAMPLES_PER_PERIOD:g} × ratedFrequency = "
                      f"{f_min:g} Hz ({VHZ_SAMPLES_PER_PERIOD:g} samples per electrical period)"))
    jk = cfg.jacking
    omega_n = mc.rated_speed * 2.0 * math.pi / 60.0
    v_max = jk.pitch_radius * omega_n / jk.gear_ratio
    v = cfg.simulation.leg_handling_velocity
    if abs(v) > v_max:
        p.append(("simulation", "legHandlingVelocity", v,
                  f"more than the drive can do at rated speed: v_max = r_p ω_n / n_g = "
                  f"{jk.pitch_radius:g} m × {omega_n:.1f} rad/s / {jk.gear_ratio:g} = {v_max:.4g} m/s "
                  f"(no field weakening); allowed |v| <= {v_max:.4g} m/s"))
    return p


#: [simulation] minStep at most this fraction of the shortest time scale the integrator
#: resolves (the controller period 1/f_s, the period of the highest retained leg mode): a
#: sound step may fall two decades below it (contact kinks, each rejection shrinks a step to
#: >= 0.2 x) before the run counts it as a step-size collapse
MIN_STEP_FRACTION = 0.01


def _min_step_checks(cfg: Config) -> list[tuple[str, str, Any, str]]:
    """``[simulation] minStep`` against the model's own time scales (`MIN_STEP_FRACTION`): the
    controller period 1/f_s and, on the fast path with a modal cutoff, the period of the
    highest retained leg mode (at most ``modalCutoffFrequency``, so its period is at least
    1/cutoff; without a cutoff the highest mode is known only after the eigen-analysis)."""
    sim, f_s = cfg.simulation, cfg.control.sampling_frequency
    scales = [(f"the controller period 1/f_s ([control] samplingFrequency = {f_s:g} Hz)", 1.0 / f_s)]
    cutoff = sim.modal_cutoff_frequency
    if sim.integrator == "fast" and cutoff > 0.0:
        scales.append((f"the period of the highest retained leg mode (at most [simulation] modalCutoffFrequency "
                       f"= {cutoff:g} Hz)", 1.0 / cutoff))
    what, scale = min(scales, key=lambda item: item[1])
    bound = MIN_STEP_FRACTION * scale
    if sim.min_step > bound:
        return [("simulation", "minStep", sim.min_step,
                 f"too coarse to resolve the model: the integrator's steps must resolve {what}, {scale:.4g} s, "
                 f"and a sound step may fall far below it; allowed (0, {bound:.4g}] s "
                 f"({100.0 * MIN_STEP_FRACTION:g} % of it)")]
    return []


def _breaking_wave_checks(cfg: Config, overridden=frozenset()) -> list[tuple[str, str, Any, str]]:
    """Refuse a sea whose waves break: linear (Airy) waves of permanent form exist only below
    the Miche (1944) steepness H/L <= 0.142 tanh(K d) (L, K from the linear dispersion) and
    the depth limit H/d <= 0.78 (McCowan 1894), `salacia.sea.breaking_wave_height`.

    * ``regular``: the wave height H at wavePeriod.
    * ``jonswap``: the significant wave height Hs at the peak period Tp, against both limits
      at the wavelength of Tp and against the limiting average steepness of a sea state,
      S_p = 2π Hs/(g Tp²) <= 1/15 (Tp <= 8 s) ... 1/25 (Tp >= 15 s) (DNV-RP-C205 §3.5.5,
      `salacia.sea.sea_state_steepness_limit`): waves of the significant height must not
      break, and the spectrum must describe a sea that exists.
    * ``spectrum``: Hs = 4√m0 and Tp = 2π/ω at the peak of spectrumFile, as jonswap.
    """
    from salacia import sea as sea_model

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
            return []  # refused at load (_sea_checks)
        import numpy as np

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
    key = _pick("sea", (height_key, period_key, "waterDepth"), height_key, overridden)
    allowed = None
    if key == period_key and key != height_key:
        t_min = least(lambda t: height <= limit(t, d, steepness), 1e-3, 1e4)
        allowed = f"{period_key} >= {_up(t_min)} s for {what.split(' at ')[0]}" if t_min else None
    elif key == "waterDepth":
        d_min = least(lambda depth: height <= sea_model.breaking_wave_height(period, depth, g), 1e-3, 1e6)
        if d_min is not None and not (steepness and height > limit(period, 1e6, True)):
            allowed = f"waterDepth >= {_up(d_min)} m"
    if allowed is None:
        key = height_key
        allowed = (f"{height_key} [0, {_down(h_max)}] m at this period and depth" if height_key != "spectrumFile"
                   else f"a spectrum with Hs <= {_down(h_max)} m at this Tp and depth")
    return [("sea", key, getattr(sea, _field_name(key)),
             f"a breaking sea ({what}, waterDepth {d:g} m): {'; '.join(reasons)}; linear waves do not hold; "
             f"allowed {allowed}")]


def _mesh_resolution_notes(cfg: Config) -> list:
    """Warnings (`InputWarning`) for the frequencies the hull BEM solves whose wavelength is
    shorter than Capytaine's mesh-resolution rule, λ >= 8 × the largest panel radius
    (`salacia.hull.BEM_WAVELENGTH_PER_PANEL_RADIUS`): the regular wave's 2π/wavePeriod
    (every sea model) and, with hydrodynamics = cummins, radiationOmegaMax."""
    from salacia import hull as hull_model
    from salacia import sea as sea_model

    hc, sea = cfg.hull, cfg.sea
    t = _draught(cfg)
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
               f"a wavePeriod >= {_up(2.0 * math.pi / omega_max)} s")]
    if hc.hydrodynamics == "cummins":
        solved.append(("hull", "radiationOmegaMax", hc.radiation_omega_max, hc.radiation_omega_max,
                       f"radiationOmegaMax <= {_down(omega_max)} rad/s"))
    for section, key, value, omega, fix in solved:
        wavelength = 2.0 * math.pi / float(sea_model.wave_number(omega, d, g))
        if wavelength < shortest:
            notes.append((f"[{section}] {key} = {value:g}: the hull BEM solves ω = {omega:.4g} rad/s, wavelength "
                          f"{wavelength:.3g} m, {rule}; use {fix} or a finer panelSize (panel radius <= "
                          f"{wavelength / hull_model.BEM_WAVELENGTH_PER_PANEL_RADIUS:.3g} m)", InputWarning))
    return notes


def check_run(cfg: Config, controlled: bool = True, source: str = "config", overridden=frozenset()) -> None:
    """Raise `ConfigError` if ``cfg`` cannot be run as configured: `drive_problems` when the
    controller drives the machines (``controlled``; a braked run has no controller), an
    ``[output] rate`` above the sampling frequency (a braked run: warned), a ``minStep``
    too coarse for the model's time scales (`_min_step_checks`), a breaking sea
    (`_breaking_wave_checks`) and an unusable ``[hull] bemCacheDir``
    (`salacia.hull.bem_cache_dir_problem`), all before anything is built or written.  Warns
    (`InputWarning`, one line) when the hull's panels do not resolve a solved wavelength
    (`_mesh_resolution_notes`)."""
    from salacia import hull as hull_model

    problems = drive_problems(cfg) if controlled else []
    notes = _mesh_resolution_notes(cfg)
    rate = _output_rate_problem(cfg)
    if rate and controlled:
        problems.append(rate)
    elif rate:  # a braked run (no controller; tests, diagnostics): said, not refused
        notes.append((f"[output] rate = {rate[2]:g} Hz: {rate[3]}; written at that rate", InputWarning))
    problems.extend(_min_step_checks(cfg))
    problems.extend(_breaking_wave_checks(cfg, overridden))
    cache_problem = hull_model.bem_cache_dir_problem(cfg.hull.bem_cache_dir)
    if cache_problem:
        problems.append(("hull", "bemCacheDir", cfg.hull.bem_cache_dir, cache_problem))
    _issue_warnings(notes, refused=bool(problems))
    if problems:
        raise ConfigError(problems, source, overridden)


def _draught(cfg: Config) -> float | None:
    """Draught of the hull carrying the configured legs [m]: `salacia.hull.draught` of
    ``n_legs`` × `salacia.leg.leg_mass` (eq. 5.2); None when the leg parameters themselves are invalid.

    The model modules are imported here, when a config is validated, not with this
    module: reading and printing a config needs no NumPy.
    """
    from salacia.hull import draught
    from salacia.leg import LegParameters, leg_mass

    try:
        params = LegParameters.from_config(cfg)
    except ValueError:
        return None
    hull, sea = cfg.hull, cfg.sea
    return draught(hull.mass, cfg.n_legs * leg_mass(params), sea.water_density, hull.length, hull.width)


def _build(raw: Mapping[str, Mapping[str, str]], source: str,
           problems: list[tuple[str, str, Any, str]] | None = None, overridden=frozenset()) -> Config:
    """Raw text ``{section: {camelKey: text}}`` → validated `Config`.

    ``problems`` found earlier (e.g. in overrides) are reported together with these;
    ``overridden``: the ``(section, camelKey)`` pairs set by overrides (marked in the message).
    """
    if overridden:
        source = f"{source} with overrides"
    problems = list(problems or [])
    for section in raw:
        if section not in SECTIONS:
            problems.append((section, "", None, f"unknown section; expected one of {', '.join(SECTIONS)}"))
    sections = {}
    for name, cls in SECTIONS.items():
        given = dict(raw.get(name, {}))
        known = {snake_to_camel(f.name): f for f in fields(cls)}
        if name not in raw:
            problems.append((name, "", None, "missing section"))
            continue
        for key in given:
            if key not in known:
                close = [k for k in known if k.lower() == key.lower()]
                hint = f" (did you mean {close[0]}?)" if close else ""
                problems.append((name, key, given[key], f"unknown key{hint}"))
        values = {}
        for key, f in known.items():
            if key not in given:
                problems.append((name, key, None, f"missing key ({f.metadata['doc']}, {f.metadata['unit']})"))
                continue
            text = given[key]
            try:
                value = _parse_value(f, str(text))
            except ValueError as exc:
                problems.append((name, key, text, str(exc)))
                continue
            message = _check_range(f, value)
            if message:
                problems.append((name, key, text, message))
                continue
            values[f.name] = value
        if len(values) == len(known):
            sections[name] = cls(**values)
    if problems:
        raise ConfigError(problems, source, overridden)
    cfg = Config(**sections)
    problems = _cross_checks(cfg, overridden)
    if problems:
        raise ConfigError(problems, source, overridden)
    return cfg


def _merge_overrides(raw: dict[str, dict[str, str]], overrides: Mapping[str, Any]):
    problems = []
    for dotted, value in overrides.items():
        if "." not in dotted:
            problems.append((dotted, "", value, "override keys are 'section.key'"))
            continue
        section, key = dotted.split(".", 1)
        if section not in SECTIONS:
            problems.append((section, key, value, f"unknown section; expected one of {', '.join(SECTIONS)}"))
            continue
        camel = snake_to_camel(key) if "_" in key else key
        raw.setdefault(section, {})[camel] = value if isinstance(value, str) else format_value(
            tuple(value) if isinstance(value, list) else value)
    return problems


def overridden_keys(overrides: Mapping[str, Any]) -> frozenset:
    """``(section, camelKey)`` of every override (for the error messages)."""
    out = set()
    for dotted in overrides:
        if "." in dotted:
            section, key = dotted.split(".", 1)
            out.add((section, snake_to_camel(key) if "_" in key else key))
    return frozenset(out)


def load_config(path: str | Path = "config.ini", overrides: Mapping[str, Any] | None = None) -> Config:
    """Read, validate and return the configuration in ``path``.

    ``overrides``: ``{"section.key": value}`` applied on top of the file, validated the
    same way.  Raises `ConfigError` listing every problem.
    """
    path = Path(path)
    if not path.is_file():
        raise ConfigError([("-", "", str(path), "configuration file not found")], str(path))
    parser = configparser.ConfigParser(inline_comment_prefixes=(";", "#"), interpolation=None,
                                       empty_lines_in_values=False)
    parser.optionxform = str  # keys are case-sensitive camelCase
    try:
        text = read_text_utf8(path)
        parser.read_string(text, source=str(path))
    except UnicodeError as exc:
        raise ConfigError([("-", "", None, str(exc))], str(path)) from None
    except OSError as exc:
        raise ConfigError([("-", "", None, f"cannot read: {exc.strerror or exc}")], str(path)) from None
    except configparser.Error as exc:
        raise ConfigError([("-", "", None, "not a valid ini file: " + " ".join(str(exc).split()))],
                          str(path)) from None
    raw = {section: dict(parser.items(section)) for section in parser.sections()}
    overrides = overrides or {}
    return _build(raw, str(path), _merge_overrides(raw, overrides), overridden_keys(overrides))


#: the UTF-8 byte-order mark that Windows editors (Notepad) write at the start of a file
_UTF8_BOM = b"\xef\xbb\xbf"


def read_text_utf8(path) -> str:
    """The UTF-8 text of ``path``, without a leading byte-order mark; a byte that is not
    UTF-8 raises `UnicodeError` naming the file, line, column and byte (Python's own error
    names none of them)."""
    data = Path(path).read_bytes()
    skip = len(_UTF8_BOM) if data.startswith(_UTF8_BOM) else 0
    try:
        return data[skip:].decode("utf-8")
    except UnicodeDecodeError as exc:
        start = exc.start + skip
        line = data.count(b"\n", 0, start) + 1
        column = start - (data.rfind(b"\n", 0, start) + 1) + 1
        raise UnicodeError(f"{path}, line {line}, column {column}: byte 0x{data[start]:02x} is not "
                           f"UTF-8; save the file as UTF-8") from None


def default_config() -> Config:
    """The thesis base case, without reading a file."""
    return Config()


def _allowed(meta) -> str:
    if meta.get("choices"):
        return " | ".join(meta["choices"])
    lo, hi = meta.get("lo"), meta.get("hi")
    if lo is None and hi is None:
        return ""
    left = "(" if meta["lo_open"] else "["
    right = ")" if meta["hi_open"] else "]"
    return f"{left}{'-inf' if lo is None else f'{lo:g}'}, {'inf' if hi is None else f'{hi:g}'}{right}"


def default_ini_text(cfg: Config | None = None) -> str:
    """``config.ini`` text of ``cfg`` (default: the base case) with unit, doc and range of every key."""
    cfg = cfg or Config()
    out = ["; Salacia configuration: the thesis model (Tables 5.1-5.5, B.3), every extension off;",
           "; the extensions are in examples/ (extended_physics.ini, jonswap.ini, four_leg_wtiv.ini).",
           "; The leg-hull interface, seabed interface and control are our design (docs/architecture.md).",
           "; SI units unless a comment says otherwise; each comment: unit, meaning, allowed range.",
           "; Regenerate this file from the schema with: python -m salacia.config > config.ini", ""]
    for name, cls in SECTIONS.items():
        out.append(f"[{name}]")
        out.append(f"; {cls.__doc__.strip().splitlines()[0]}")
        for f in fields(cls):
            meta = f.metadata
            allowed = _allowed(meta)
            comment = f"{meta['unit']}; {meta['doc']}" + (f"; allowed {allowed}" if allowed else "")
            out.append(f"{snake_to_camel(f.name)} = {format_value(getattr(getattr(cfg, name), f.name))}"
                       f"    ; {comment}")
        out.append("")
    return "\n".join(out)


if __name__ == "__main__":
    print(default_ini_text(), end="")
