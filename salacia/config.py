"""Typed, validated parameters of a Salacia run, read from ``config.ini``.

Each section of ``config.ini`` maps onto one frozen dataclass below; each key maps
onto one field (the key ``waveHeight`` onto the field ``wave_height``).  A field's
metadata carries its unit, its allowed range or choices and a one-line doc; the
dataclass defaults are the thesis base case (Tables 5.1-5.5, B.3) plus our own design
of the withheld interfaces and control (docs/theory/).

Every problem in a file is collected and reported at once in one `InputError`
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

from salacia.errors import InputError, InputWarning, camel_to_snake, format_value, snake_to_camel

__all__ = [
    "InputError",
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
    "issue_warnings",
    "output_rate_problem",
    "min_step_problems",
    "read_text_utf8",
    "overridden_keys",
    "default_config",
    "snake_to_camel",
]






_python_formatwarning = warnings.formatwarning
#: Salacia's input warnings besides `InputWarning` (defined where the model needs them)
_ONE_LINE_WARNINGS = ("salacia.sea.waves.SeaDiscretisationWarning",)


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


def issue_warnings(notes, refused: bool) -> None:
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
    (`salacia.sea.waves.IrregularSea.from_config`); the hull sees them through the Cummins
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
    hydrodynamics: str = param("frequency", "-", "hull radiation: frequency (the thesis: added mass and damping at the wave frequency, one BEM frequency; regular waves only) or cummins (A∞ plus the radiation memory of the BEM damping over radiationOmegaMax as state-space states; any sea; one BEM sweep per hull and draught, 2-3 min at 1 m panels, cached in bemCacheDir; salacia/hull/radiation.py, docs/hull-bem.md; examples/extended_physics.ini)", choices=("frequency", "cummins"))
    radiation_omega_min: float = param(0.1, "rad/s", "lowest BEM frequency of the Cummins grid (B is taken linear to 0 below; finite depth: Capytaine's Green function fails below K d ~ 0.03, 0.05 rad/s at 40 m); also the lowest wave component of an irregular sea", lo=0.01, hi=1.0)
    radiation_omega_step: float = param(0.05, "rad/s", "BEM frequency step of the Cummins grid (radiationOmegaMin..radiationOmegaMax; the memory is resolved up to π/step s)", lo=0.005, hi=0.5)
    radiation_omega_max: float = param(2.0, "rad/s", "highest BEM frequency of the Cummins grid (above it B is continued as ω⁻³ and the hull feels no wave excitation; docs/hull-bem.md: 1 m panels are unreliable above ~2.4 rad/s); must exceed the JONSWAP peak", lo=0.5, hi=8.0)
    radiation_max_order: int = param(10, "-", "largest state-space order per coupled pair of the radiation fit (R² >= 0.995 on K(t) and B(ω) required, salacia.hull.model.RADIATION_R2_MIN)", lo=2, hi=20)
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
    spudcan_radius: float = param(8.0, "m", "radius of the spudcan (its largest plan section)", lo=0.0, lo_open=True)
    spudcan_height: float = param(2.5, "m", "height of the spudcan (its conical underside and body)", lo=0.0, lo_open=True)
    spudcan_mass: float = param(3.0e5, "kg", "mass of the spudcan (steel, lumped at its node)", lo=0.0, lo_open=True)
    spudcan_clearance: float = param(1.4, "m", "Δz_spudcan, seabed to spudcan tip at t = 0 (eq. 5.4)", lo=0.0)
    youngs_modulus: float = param(210e9, "Pa", "E_steel", lo=0.0, lo_open=True)
    poisson_ratio: float = param(0.3, "-", "ν_steel", lo=0.0, hi=0.5, hi_open=True)
    density: float = param(7900.0, "kg/m^3", "ρ_steel", lo=0.0, lo_open=True)
    chord_outer_radius: float = param(0.300, "m", "r1 chord", lo=0.0, lo_open=True)
    chord_inner_radius: float = param(0.225, "m", "r2 chord (0: solid)", lo=0.0)
    brace_outer_radius: float = param(0.150, "m", "r1 brace", lo=0.0, lo_open=True)
    brace_inner_radius: float = param(0.115, "m", "r2 brace (0: solid)", lo=0.0)
    buoyancy: str = param("none", "-", "buoyancy of submerged members", choices=("none", "flooded", "sealed"))
    hydrodynamics: str = param("none", "-", "hydrodynamic loads on the leg: none (thesis) or morison (members: relative-velocity Morison drag and wave inertia, added mass in the mass matrix; spudcan per spudcanHydrodynamics; salacia/leg/hydro.py)", choices=("none", "morison"))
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
    model: str = param("virgin", "-", "contact law: virgin (the thesis: virgin soil at every impact), yield_surface (combined V-H-M strain-hardening plasticity, Martin & Houlsby 2001 Model B for clay, Cassidy et al. 2002 Model C for sand; the crater remembered; salacia/seabed/yield_surface.py, docs/seabed-yield-surface.md; examples/extended_physics.ini) or memory (plastic penetration remembered, per-axis lateral springs)", choices=("virgin", "memory", "yield_surface"))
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
    loss_torque_ratio: float = param(0.02, "-", "iron, friction and windage losses as a shaft loss torque / rated torque, opposing the rotor's rotation (smoothed through zero speed); the data-sheet fit assumes it, so the rated efficiency holds (salacia.drives.machine.estimate_parameters; 0: a lossless shaft)", lo=0.0, hi=0.5, hi_open=True)


@dataclass(frozen=True)
class InverterConfig:
    """[inverter]: two-level voltage source inverters (docs/theory/control.md)."""

    dc_voltage: float = param(560.0, "V", "DC-link voltage v_DC: the ideal source's voltage (dcLink = ideal) or the diode front end's no-load DC voltage V_0 (dcLink = chopper)", lo=0.0, lo_open=True)
    modulation: str = param("sinusoidal", "-", "V/Hz output: ideal sine (thesis) or sine-triangle carrier PWM", choices=("sinusoidal", "pwm"))
    carrier_frequency: float = param(5000.0, "Hz", "PWM carrier frequency", lo=1.0)
    dc_link: str = param("ideal", "-", "the inverters' shared DC bus: ideal (thesis: a stiff source that takes the regenerated energy back) or chopper (diode front end, capacitor bank and brake chopper: the regenerated energy charges the bus and is burnt in the brake resistor; salacia/drives/dclink.py)", choices=("ideal", "chopper"))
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
    speed_kp: float = param(0.0, "N m s/rad", "speed PI proportional gain at the rotor (0: tuned default, see salacia/drives/control/controllers.py)", lo=0.0)
    speed_ki: float = param(0.0, "N m/rad", "speed PI integral gain at the rotor (0: tuned default)", lo=0.0)
    torque_limit_ratio: float = param(2.0, "-", "torque setpoint limit / rated torque (dtc)", lo=0.0, lo_open=True)
    current_limit_ratio: float = param(2.0, "-", "stator current limit / rated peak current √2·ratedCurrent: the torque limit (dtc) and the slip clamp (vhz_closed) are at most the steady-state torque and slip at this current and the flux reference (vhz_open has no current feedback)", lo=0.0, lo_open=True, hi=100.0)
    flux_reference_ratio: float = param(1.0, "-", "stator flux reference / rated flux (dtc)", lo=0.1, hi=2.0)
    flux_band_ratio: float = param(0.02, "-", "flux hysteresis band / flux reference (dtc)", lo=0.0, lo_open=True, hi=0.5)
    torque_band_ratio: float = param(0.05, "-", "torque hysteresis band / rated torque (dtc)", lo=0.0, lo_open=True, hi=1.0)
    vhz_boost_ratio: float = param(0.02, "-", "V/Hz low-speed voltage boost / rated voltage", lo=0.0, hi=0.5)
    slip_limit_ratio: float = param(0.9, "-", "vhz_closed slip clamp / breakdown slip", lo=0.0, lo_open=True, hi=1.0)
    speed_bandwidth: float = param(2.0, "Hz", "speed-loop bandwidth of the tuned default gains (double pole at -2π·f on the rotor inertia, see salacia/drives/control/controllers.py)", lo=0.0, lo_open=True, hi=1000.0)
    flux_estimator_crossover: float = param(2.0, "Hz", "dtc stator-flux estimator: current model below, voltage model above this frequency", lo=0.0, lo_open=True, hi=1000.0)


@dataclass(frozen=True)
class ProtectionConfig:
    """[protection]: drive trips checked at every output sample (salacia.drives.protection)."""

    overcurrent_ratio: float = param(5.0, "-", "trip when a machine's stator current peak (space-vector magnitude) exceeds this × the rated peak √2·ratedCurrent (5: 693 A, between the current at breakdown slip 518 A and at locked rotor 765 A; salacia.drives.protection)", lo=0.0, lo_open=True, hi=100.0)
    overspeed_ratio: float = param(1.5, "-", "trip when a rotor's |speed| exceeds this × the synchronous speed 4π·ratedFrequency/poles", lo=0.0, lo_open=True, hi=100.0)
    overtorque_ratio: float = param(1.2, "-", "trip when a machine's |electromagnetic torque| exceeds this × its breakdown torque at rated voltage and frequency", lo=0.0, lo_open=True, hi=100.0)
    jack_house_check: bool = param(True, "-", "stop when a pinion or guide contact leaves the chords' rack (rack end reached, leg out of the jack house)")
    dc_overvoltage: float = param(800.0, "V", "trip when the inverters' shared DC bus exceeds this at a controller sample ([inverter] dcLink = chopper: an undersized brake chopper; 400 V drives trip at 800-850 V)", lo=0.0, lo_open=True)


@dataclass(frozen=True)
class VesselConfig:
    """[vessel]: the legs on the hull: positions, per-leg soil and seabed height."""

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
        # nan/inf parse as floats but no length, height or time is one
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
                  "(salacia.drives.inverter.pwm_segments exists); allowed here: sinusoidal"))
    inv = cfg.inverter
    if inv.dc_link == "chopper" and not inv.chopper_on_voltage < cfg.protection.dc_overvoltage:
        p.append(("protection", "dcOvervoltage", cfg.protection.dc_overvoltage,
                  f"allowed: above [inverter] chopperOnVoltage {inv.chopper_on_voltage:g} V (the chopper acts first)"))
    if inv.dc_link == "chopper" and not inv.dc_voltage < inv.chopper_off_voltage < inv.chopper_on_voltage:
        p.append(("inverter", "chopperOffVoltage", inv.chopper_off_voltage,
                  f"allowed: between dcVoltage {inv.dc_voltage:g} V and chopperOnVoltage {inv.chopper_on_voltage:g} V "
                  "(the chopper must not burn the supply's energy at no load)"))
    hull = cfg.hull
    if hull.draught_sets > 1 and (hull.hydrodynamics != "cummins" or hull.hydrostatics != "wetted_box"):
        p.append(("hull", "draughtSets", hull.draught_sets,
                  "draught-dependent hydrodynamics need hydrodynamics = cummins and hydrostatics = wetted_box "
                  f"(here {hull.hydrodynamics}, {hull.hydrostatics})"))
    if not cfg.seabed.curves.strip():
        p.append(("seabed", "curves", cfg.seabed.curves,
                  "required: a folder holding seabedVertical.csv, seabedHorizontal.csv and "
                  "seabedRotational.csv (e.g. seabed_curves/medium_dense_sand)"))
    for t0, t1 in cfg.output.full_rate_windows:
        if t1 <= t0:
            p.append(("output", "fullRateWindows", f"{t0}-{t1}", "each window needs t1 > t0"))
    p.extend(_output_checks(cfg))
    p.extend(_vessel_checks(cfg))
    return p








def _output_checks(cfg: Config) -> list[tuple[str, str, Any, str]]:
    """[output]: a folder to write in (the rate against f_s: `output_rate_problem`)."""
    p = []
    out = cfg.output
    if not out.directory.strip():
        p.append(("output", "directory", out.directory,
                  "required: the folder that holds the run folders (e.g. output); empty would write them "
                  "into the current folder"))
    return p


def output_rate_problem(cfg: Config) -> tuple[str, str, Any, str] | None:
    """``[output] rate`` above the controller sampling frequency f_s: an output sample is taken
    at a controller sample (every round(f_s/rate) samples), so results.nc would get f_s."""
    out, f_s = cfg.output, cfg.control.sampling_frequency
    if out.rate <= f_s:
        return None
    return ("output", "rate", out.rate,
            f"above the controller sampling frequency [control] samplingFrequency = {f_s:g} Hz, the fastest "
            f"results.nc can be written (one sample per controller sample); allowed (0, {f_s:g}] Hz")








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











#: [simulation] minStep at most this fraction of the shortest time scale the integrator
#: resolves (the controller period 1/f_s, the period of the highest retained leg mode): a
#: sound step may fall two decades below it (contact kinks, each rejection shrinks a step to
#: >= 0.2 x) before the run counts it as a step-size collapse
MIN_STEP_FRACTION = 0.01


def min_step_problems(cfg: Config) -> list[tuple[str, str, Any, str]]:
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
        raise InputError(problems, source, overridden)
    cfg = Config(**sections)
    problems = _cross_checks(cfg, overridden)
    if problems:
        raise InputError(problems, source, overridden)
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
    same way.  Raises `InputError` listing every problem.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError([("-", "", str(path), "configuration file not found")], str(path))
    parser = configparser.ConfigParser(inline_comment_prefixes=(";", "#"), interpolation=None,
                                       empty_lines_in_values=False)
    parser.optionxform = str  # keys are case-sensitive camelCase
    try:
        text = read_text_utf8(path)
        parser.read_string(text, source=str(path))
    except UnicodeError as exc:
        raise InputError([("-", "", None, str(exc))], str(path)) from None
    except OSError as exc:
        raise InputError([("-", "", None, f"cannot read: {exc.strerror or exc}")], str(path)) from None
    except configparser.Error as exc:
        raise InputError([("-", "", None, "not a valid ini file: " + " ".join(str(exc).split()))],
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
