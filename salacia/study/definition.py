"""Study definitions: a study file read, validated and expanded into cases (``study.py``).

This module's one job is the *definition* of a study; nothing here runs or writes.  A
*study file* (INI, like ``config.ini``) names a base config, the axes (config keys and
their values) and the criteria; `load_study` turns it into a validated `Study` whose
`Case` s are ordinary run configs, every one checked with `salacia.config.load_config`,
`salacia.geometrybuilder.check_run` and `salacia.geometrybuilder.check_model` (the model checks
that need no BEM) before any case starts.  The criteria (`Criterion`,
`DEFAULT_CRITERIA`) and the summary metrics they apply to (`summary_metric_names`,
`metric_units`) are defined here too.

Running a study (locks, one case, serial and Dask execution, resume) is
`salacia.study.runner`; its results, ``output/<study-id>/study.nc`` with the criteria
evaluated and the workability, are `salacia.study.results`; its figures are
`salacia.study.figures`.

Study file
----------
::

    [study]
    base = ../config.ini            ; base config, relative to this file
    description = DTC vs V/Hz       ; free text (optional)
    id = my-study                   ; optional; default <file stem>-<hash of the content>
    retries = 2                     ; re-attempts of a case whose worker died (default 2)
    variations = -20%, +20%         ; default variations of [one_at_a_time] (default ±20 %)
    skipInvalidCombinations = true  ; [grid]: skip combinations the config refuses
    scatterDiagram = scatter.csv    ; Hs x Tp occurrence table (Hs x Tp studies; salacia.study.scatter)

    [set]                           ; applied to every case (after the base, before the axes)
    simulation.duration = 60

    [grid]                          ; one of [grid], [cases], [one_at_a_time]
    control.law = vhz_open, vhz_closed, dtc
    control.strategy = common_leg, individual

    [linked]                        ; a key that follows a [grid] axis
    control.samplingFrequency[control.law] = vhz_open: 2000, vhz_closed: 2000, dtc: 25000

    [criteria]                      ; metric = limit (<= limit), '>= x' or 'default'
    q2_max = default
    peak_pinion_force_N = 5.0e6     ; a number overrides the (derived) default

* ``[grid]``: the cartesian product; study.nc dims = the keys, coords = their values.
  Values are separated by ``,`` (or by ``|`` when a value itself holds commas).
* ``[cases]``: ``name = key=value | key=value``, one line per case; dim ``case``.
* ``[one_at_a_time]``: each key varied alone around the base: ``key =`` (the
  ``variations`` of ``[study]``), ``key = -10%, +10%`` (relative to the base value) or
  ``key = 1.5, 3.0`` (absolute); dims ``parameter`` × ``variation``, variation
  ``base`` being the base case (one run, shared by every parameter).
* Axis values and case configs are validated before anything runs: an unknown
  section or key, a value outside its range, an empty axis or a criterion on a metric
  that ``summary.json`` does not have stops the study with one line naming the key
  (`StudyError`).  In a ``[grid]`` with ``skipInvalidCombinations = true`` a case the
  config refuses although each of its values is valid in another case (e.g. ``dtc`` ×
  ``single_inverter``) is skipped and listed in study.nc's ``skipped_cases`` attribute.

Seeds of irregular seas: ``sea.seed`` is an ordinary key, an axis like any other
(irregular seas need ``hull.hydrodynamics = cummins``; studies/workability.ini).
``[study] scatterDiagram`` (a file relative to the study file, `salacia.study.scatter`)
needs the axes ``sea.significantWaveHeight`` × ``sea.peakPeriod``; study.nc then holds the
workable fraction of time.  It only weighs the results: it is not part of the study's
content hash, so a new table is applied to the same cases.

Criteria (`DEFAULT_CRITERIA`; limits and sources, docs/user-guide/studies.md "Criteria")
----------------------------------------------------------------------------------------
===============================  ==========================  ====================================
metric                           default (default config)    source
===============================  ==========================  ====================================
``q2_max``                       ≤ 1                         derived: chord compression over its
                                                             Euler load P/P_cr (P_cr = 90.1 MN)
``peak_pinion_force_N``          ≤ T_lim n_g / r_p           derived: the drive's torque limit
                                 (6.59e6 N)                  through the gear to the pinion
``peak_torque_over_breakdown``   ≤ 1                         derived: the machine's breakdown torque
``peak_seabed_vertical_N``       ≤ first peak of V(p)        derived: the seabed curves' vertical
                                 (1.415e9 N, sand)           bearing capacity (punch-through)
``rack_phase_difference_max_m``  ≤ 0.025 m                   assumption: typical jack-up RPD limit
``peak_impact_velocity_m_s``     ≤ 0.5 m/s                   assumption: no standard gives one
===============================  ==========================  ====================================

A *derived* limit (`Criterion.derivation`, `DERIVATIONS`) is computed from **each case's
own config** (`Criterion.for_config`): a case that changes the gear ratio, the machine,
the drive's torque limit or the soil is held to its own limit; study.nc keeps it as
``limit_<metric>``, and its ``criteria`` attribute the base config's value.

* ``peak_pinion_force_N``: the pinion force the drivetrain can hold, F_p = T_lim n_g / r_p
  with T_lim the drive's torque limit, min([control] torqueLimitRatio × T_n, the torque at
  the current limit [control] currentLimitRatio; `salacia.drives.control.controllers.design_controller`),
  T_n = P_n / (2π n_n/60) ([machine] ratedPower, ratedSpeed), n_g [jacking] gearRatio,
  r_p [jacking] pitchRadius: 2 × 354.9 N m × 3250 / 0.35 m = 6.59 MN by default.  The
  same capacity holds for every control law (the pinions and gearboxes are rated for the
  drive's limit; a V/Hz drive that exceeds it overloads them).  The config has no brake
  holding torque (the brake is only in [jacking] rotorInertia), so the drive's limit governs.
* ``q2_max``: q² = P/P_cr ≤ 1, P_cr = π² E I / (2 h_bay)² of the chord's tube section
  ([leg] chordOuterRadius, chordInnerRadius, youngsModulus, hBay; `salacia.leg.truss.chord_buckling_load`).
  The config has no yield stress, so the chord's squash load A f_y is not checked.
* ``peak_seabed_vertical_N``: the first peak of the vertical bearing capacity V(p) of the
  case's seabed curves (``[seabed] curves``, or the detail leg's ``[vessel] legSeabedCurves``;
  `salacia.seabed.curves.load_curves`), its deepest value where V(p) rises throughout: a
  load above it pushes the spudcan through the peak (punch-through on a softening profile,
  e.g. sand over clay: 36.5 MN at 3.45 m) or below the tabulated depth.  V at the
  penetration reached would be no check: the contact laws never exceed V(p) there.

The rack phase difference and the impact velocity have no code value: ISO 19905-1 and
DNV-OS-C104 leave both to the unit's design documentation (HSE Offshore Information
Sheet 4/2007 on RPD: the limit is the designer's), so their defaults are stated
assumptions to be replaced by the unit's manual.  The impact velocity is the spudcan's
downward speed at the first integration step of each seabed contact episode
(`salacia.extremes`), the largest over the run.  A numeric ``[criteria]`` limit
overrides a default, derived or not, for every case.
A case passes when it completed and every utilisation (metric / limit) is ≤ 1; a
quantity that did not occur (``null`` in a complete case, e.g. no seabed contact) has
utilisation 0; a failed case fails (`salacia.study.results.evaluate_criteria`).
"""

from __future__ import annotations

import configparser
import functools
import hashlib
import itertools
import json
import math
import re
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Mapping, NamedTuple, Sequence

import numpy as np

__all__ = [
    "StudyError", "Criterion", "DEFAULT_CRITERIA", "DERIVATIONS", "Case", "Study", "load_study", "metric_units",
    "summary_metric_names", "TIMING_KEYS", "pinion_drive_capacity", "chord_buckling_source",
    "seabed_bearing_capacity", "first_peak",
]

#: summary.json entries that depend on the machine and its load, not on the case: kept
#: in status.json, left out of study.nc (serial and parallel runs give identical files)
TIMING_KEYS = ("wall_time_s", "simulated_per_wall")
_SECTIONS = ("study", "set", "grid", "cases", "one_at_a_time", "linked", "criteria")
_STUDY_KEYS = ("id", "base", "description", "retries", "variations", "skipInvalidCombinations",
               "scatterDiagram")
_KINDS = ("grid", "cases", "one_at_a_time")
_NAME_OK = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._=,+-]*$")
_RESERVED = {"figures", "study.nc", "study.ini", "study.json", "status.json", "study.lock", ".running"}


# =========================================================================== errors


class StudyError(ValueError):
    """A study file, or an option, that cannot run; the message is one line naming the key."""


def _one_line(exc) -> str:
    """`salacia.errors.InputError` (or any error) as one line."""
    problems = getattr(exc, "problems", None)
    if problems:
        parts = []
        for section, key, value, message in problems:
            where = f"[{section}] {key}" if key else f"[{section}]"
            shown = "" if value is None else f" = {value!r}"
            parts.append(f"{where}{shown}: {message}")
        return "; ".join(parts)
    return " ".join(str(exc).split())


# =========================================================================== criteria


@dataclass(frozen=True)
class Criterion:
    """A limit on one ``summary.json`` metric.

    Attributes
    ----------
    metric : the summary key (e.g. ``peak_pinion_force_N``).
    limit : the limit, in the metric's unit (`metric_units`); NaN for a derived limit not
        yet computed for a config (`for_config`).
    sense : ``"<="`` (the metric must not exceed the limit) or ``">="``.
    source : where the limit comes from (docs/user-guide/studies.md, "Criteria"); for a
        derived limit computed for a config, the derivation with its numbers.
    derivation : name in `DERIVATIONS` when the limit is derived from each case's config,
        else ``""``.
    """

    metric: str
    limit: float
    sense: str = "<="
    source: str = ""
    derivation: str = ""

    def for_config(self, cfg) -> "Criterion":
        """This criterion with its limit derived from ``cfg`` (a `salacia.config.Config`
        as the case runs it); itself when the limit is not derived.

        Raises
        ------
        StudyError
            The derivation cannot be computed from ``cfg`` (e.g. unreadable seabed curves),
            naming the config key.
        """
        if not self.derivation:
            return self
        limit, source = DERIVATIONS[self.derivation](cfg)
        return Criterion(self.metric, float(limit), self.sense, source, self.derivation)

    def utilisation(self, value: float, limit: float | None = None) -> float:
        """Utilisation [-]: value/limit (``<=``) or limit/value (``>=``); ≤ 1 passes.

        ``limit``: the case's own limit (a derived one, `for_config`), default `limit`.
        NaN in (the quantity did not occur) gives 0: no seabed contact, no seabed load.
        """
        limit = self.limit if limit is None else limit
        if value is None or not math.isfinite(value):
            return 0.0
        if not math.isfinite(limit):
            raise ValueError(f"criterion {self.metric}: limit {limit!r} not derived for this case "
                             "(Criterion.for_config)")
        if self.sense == "<=":
            return value / limit if limit > 0 else (math.inf if value > 0 else 0.0)
        return limit / value if value > 0 else math.inf


# ---------------------------------------------------------------- derived limits


def pinion_drive_capacity(cfg) -> tuple[float, str]:
    """The pinion force the drivetrain can hold [N] and its derivation (one line).

    F_p = T_lim n_g / r_p: the drive's torque limit T_lim = min(torqueLimitRatio × T_n, the
    torque at the current limit) as the controller applies it
    (`salacia.drives.control.controllers.design_controller`), T_n = P_n / (2π n_n/60), through
    the gear ratio n_g to the pinion pitch radius r_p.  The config has no brake holding
    torque, so the drive's limit governs.
    """
    from salacia.drives.control.controllers import ControlParameters, design_controller
    from salacia.drives.machine import DataSheet
    from salacia.geometrybuilder import drive_plant

    m, jk, ctl = cfg.machine, cfg.jacking, cfg.control
    try:
        t_rated = DataSheet.from_config(m).rated_torque
        design = design_controller(ControlParameters.from_config(cfg), drive_plant(cfg))
    except (ValueError, ArithmeticError) as exc:
        raise StudyError(f"[criteria] peak_pinion_force_N = default: the drive's torque limit cannot be "
                         f"derived from [machine] / [control]: {_one_line(exc)}") from None
    t_ratio = ctl.torque_limit_ratio * t_rated
    t_limit = design.tau_limit
    if t_limit >= t_ratio * (1.0 - 1e-9):
        governs = f"[control] torqueLimitRatio {ctl.torque_limit_ratio:g} x T_n"
    else:
        governs = (f"the torque at the current limit [control] currentLimitRatio {ctl.current_limit_ratio:g} "
                   f"(below torqueLimitRatio {ctl.torque_limit_ratio:g} x T_n = {t_ratio:.1f} N m)")
    force = t_limit * jk.gear_ratio / jk.pitch_radius
    return force, (f"derived: pinion capacity of the drivetrain F_p = T_lim n_g / r_p = {t_limit:.1f} N m x "
                   f"{jk.gear_ratio:g} / {jk.pitch_radius:g} m = {force / 1e6:.3f} MN; T_lim = {governs}, "
                   f"T_n = P_n / (2 pi n_n / 60) = {m.rated_power:g} W / (2 pi {m.rated_speed:g}/60 1/s) = "
                   f"{t_rated:.1f} N m ([machine] ratedPower, ratedSpeed; [jacking] gearRatio, pitchRadius); "
                   "the same for every control law; no brake holding torque in the config")


def chord_buckling_source(cfg) -> tuple[float, str]:
    """q² ≤ 1 and its derivation: P_cr = π² E I / (2 h_bay)² of the chord's tube section."""
    from salacia.leg.truss import LegParameters, chord_buckling_load

    leg = cfg.leg
    p_cr = chord_buckling_load(LegParameters.from_config(cfg))
    return 1.0, (f"derived: chord axial compression over its Euler buckling load, q^2 = P/P_cr <= 1, "
                 f"P_cr = pi^2 E I / (2 h_bay)^2 = {p_cr / 1e6:.1f} MN for the tube r = {leg.chord_outer_radius:g}/"
                 f"{leg.chord_inner_radius:g} m, E = {leg.youngs_modulus:g} Pa, h_bay = {leg.h_bay:g} m "
                 "([leg] chordOuterRadius, chordInnerRadius, youngsModulus, hBay; thesis 3.2.1, effective "
                 "length 2 h_bay); no yield stress in the config, so the squash load is not checked")


@functools.lru_cache(maxsize=16)
def _vertical_curve(folder: str):
    from salacia.seabed.curves import load_curves

    curves = load_curves(folder)
    return curves.p_vertical.copy(), curves.v_vertical.copy()


def first_peak(p_m: np.ndarray, v_n: np.ndarray) -> tuple[float, float, bool]:
    """``(V, p, peaked)``: the first local maximum of a load-penetration curve V(p) [N] and
    its penetration [m]; its last point (``peaked`` False) where V never falls."""
    p_m, v_n = np.asarray(p_m, dtype=float), np.asarray(v_n, dtype=float)
    falls = np.flatnonzero(np.diff(v_n) < 0.0)
    i = int(falls[0]) if falls.size else len(v_n) - 1
    return float(v_n[i]), float(p_m[i]), bool(falls.size)


def seabed_bearing_capacity(cfg) -> tuple[float, str]:
    """The spudcan's vertical bearing capacity [N] from the case's seabed curves and its
    derivation: the first peak of V(p) (`first_peak`) of ``[seabed] curves`` (the detail
    leg's ``[vessel] legSeabedCurves`` when given)."""
    from salacia.seabed.curves import FILE_NAMES, SeabedCurveError
    from salacia.seabed.laws import resolve_folder

    vs = cfg.vessel
    if vs.leg_seabed_curves:
        folder, key = vs.leg_seabed_curves[min(vs.detail_leg, len(vs.leg_seabed_curves) - 1)], \
            "[vessel] legSeabedCurves"
    else:
        folder, key = cfg.seabed.curves, "[seabed] curves"
    path = resolve_folder(folder)
    try:
        p, v = _vertical_curve(str(path))
    except (SeabedCurveError, OSError) as exc:
        raise StudyError(f"[criteria] peak_seabed_vertical_N = default: {key} = {folder!r}: "
                         f"{_one_line(exc)}") from None
    cap, p_cap, peaked = first_peak(p, v)
    where = (f"its first peak at p = {p_cap:g} m (V falls beyond it)" if peaked else
             f"its deepest value at p = {p_cap:g} m (V rises over the whole curve)")
    return cap, (f"derived: spudcan vertical bearing capacity {cap / 1e6:.4g} MN from the seabed curve "
                 f"{Path(path).name}/{FILE_NAMES['vertical']} ({key}), {where}; V at the penetration reached "
                 "is no check (the contact law never exceeds V(p))")


#: derived limits: ``name -> f(cfg) -> (limit, source)`` (`Criterion.for_config`)
DERIVATIONS = {"pinion_drive_capacity": pinion_drive_capacity, "chord_buckling": chord_buckling_source,
               "seabed_bearing_capacity": seabed_bearing_capacity}

#: default limits (docs/user-guide/studies.md "Criteria"); ``[criteria] metric = default``
#: picks one; a derived one is computed for each case's config (`Criterion.for_config`)
DEFAULT_CRITERIA: dict[str, Criterion] = {c.metric: c for c in (
    Criterion("q2_max", 1.0, "<=", "derived: chord axial compression over its Euler buckling load, "
              "q^2 = P/P_cr <= 1, P_cr = pi^2 E I / (2 h_bay)^2 of the chord's tube section", "chord_buckling"),
    Criterion("peak_pinion_force_N", math.nan, "<=", "derived: pinion capacity of the drivetrain "
              "F_p = T_lim n_g / r_p (the drive's torque limit through the gear)", "pinion_drive_capacity"),
    Criterion("peak_torque_over_breakdown", 1.0, "<=", "derived: machine torque over its breakdown "
              "(pull-out) torque (salacia.drives.machine.breakdown); above 1 the drive stalls"),
    Criterion("peak_seabed_vertical_N", math.nan, "<=", "derived: spudcan vertical bearing capacity, the "
              "first peak of the seabed curve V(p)", "seabed_bearing_capacity"),
    Criterion("rack_phase_difference_max_m", 0.025, "<=", "assumption (no thesis or code value; "
              "HSE OIS 4/2007: the limit is the unit designer's): typical jack-up rack phase "
              "difference limit, about 1 in; replace with the unit's manual"),
    Criterion("peak_impact_velocity_m_s", 0.5, "<=", "assumption (no thesis or code value; "
              "ISO 19905-1 and DNV-OS-C104 leave going-on-location limits to the unit): the "
              "spudcan's downward speed at touchdown, of the order of the hull's heave velocity "
              "amplitude in Hs 1.5-2 m at Tp 8 s; replace with the unit's limit"),
)}


def metric_units(name: str) -> str:
    """Unit of a summary metric from its key suffix (``_N`` → N, ``_Nm`` → N m, ``_m`` → m,
    ``_s`` → s, ``_J`` → J, ``_m_s`` → m/s, ``_rad`` → rad, ``_V`` → V, else 1)."""
    for suffix, unit in (("_m_s", "m/s"), ("_Nm", "N m"), ("_N", "N"), ("_J", "J"), ("_m", "m"),
                         ("_s", "s"), ("_rad", "rad"), ("_V", "V")):
        if name.endswith(suffix):
            return unit
    return "1"


def summary_metric_names() -> tuple[str, ...]:
    """The numeric ``summary.json`` metrics of a run (the order of docs/user-guide/outputs.md), timings excluded.

    From `salacia.post.neptunus.SUMMARY_KEYS`, the table the figures read too.
    """
    from salacia.post.neptunus import SUMMARY_KEYS

    return tuple(k for k in SUMMARY_KEYS if k not in ("complete", "stop_reason") + TIMING_KEYS)


# =========================================================================== the study


@dataclass(frozen=True)
class Case:
    """One run of a study.

    Attributes
    ----------
    name : its folder name under ``output/<study-id>/``.
    positions : its index tuples in the study.nc dims (the base case of a one-at-a-time
        study sits at ``variation = base`` of every parameter).
    overrides : ``((section.key, value text), ...)`` of its axes (and linked keys), on
        top of the base config, ``[set]`` and the command line.
    """

    name: str
    positions: tuple[tuple[int, ...], ...]
    overrides: tuple[tuple[str, str], ...]


@dataclass(frozen=True)
class Study:
    """A validated study (`load_study`).

    Attributes
    ----------
    path, text : the study file and its text.
    study_id : folder name under the output folder; content_hash : of the study text,
        the base config text and the command-line overrides.
    base_config : the base config file; output_root : parent of the study folder.
    kind : ``grid``, ``cases`` or ``one_at_a_time``.
    dims, coords : study.nc dimensions and their coordinate values.
    extra_coords : non-dimension coordinates ``{name: (dims, values)}``.
    common_overrides : ``[set]`` and the command line, applied to every case.
    cases : the cases to run; skipped : ``((case, reason), ...)`` refused combinations.
    configs : ``{case name: Config}`` as each case runs (paths made absolute).
    criteria : the limits, derived ones computed for the base config (with ``[set]`` and
        the command line); case_criteria : ``{case name: (Criterion, ...)}``, the limits each
        case is held to (derived ones from its own config, `Criterion.for_config`).
    retries : re-attempts of a case whose worker died.
    scatter : the Hs × Tp occurrence table of ``[study] scatterDiagram``
        (`salacia.study.scatter.ScatterDiagram`), or None.
    base_text : the base config file's text.
    """

    path: Path
    text: str
    study_id: str
    content_hash: str
    base_config: Path
    output_root: Path
    description: str
    kind: str
    dims: tuple[str, ...]
    coords: dict
    extra_coords: dict
    common_overrides: dict
    cases: tuple[Case, ...]
    skipped: tuple[tuple[Case, str], ...]
    configs: dict = field(repr=False)
    criteria: tuple[Criterion, ...]
    retries: int
    case_criteria: dict = field(default_factory=dict, repr=False)
    scatter: object = field(default=None, repr=False)
    base_text: str = field(default="", repr=False)

    @property
    def study_dir(self) -> Path:
        return self.output_root / self.study_id

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(self.coords[d]) for d in self.dims)


def _read_ini(path: Path) -> configparser.ConfigParser:
    parser = configparser.ConfigParser(inline_comment_prefixes=(";", "#"), interpolation=None,
                                       empty_lines_in_values=False, allow_no_value=True)
    parser.optionxform = str
    try:
        parser.read(path, encoding="utf-8")
    except configparser.Error as exc:
        raise StudyError(f"{path}: not a valid ini file: {_one_line(exc)}") from None
    return parser


def _schema_field(key: str, where: str):
    """The config field of ``section.camelKey``; `StudyError` naming the key otherwise."""
    from salacia.config import SECTIONS, snake_to_camel

    if key.count(".") != 1:
        raise StudyError(f"{where} {key}: expected a config key 'section.key', e.g. sea.waveHeight")
    section, name = key.split(".")
    if section not in SECTIONS:
        raise StudyError(f"{where} {key}: unknown config section [{section}]; expected one of "
                         f"{', '.join(SECTIONS)}")
    known = {snake_to_camel(f.name): f for f in fields(SECTIONS[section])}
    if name not in known:
        close = [k for k in known if k.lower() == name.lower()]
        hint = f" (did you mean {section}.{close[0]}?)" if close else ""
        raise StudyError(f"{where} {key}: unknown config key{hint}")
    return known[name]


def _split_values(text: str) -> list[str]:
    sep = "|" if "|" in text else ","
    return [v.strip() for v in text.split(sep)]


def _coord_values(f, texts: Sequence[str]):
    """Coordinate values of an axis: floats for numeric keys, else the texts."""
    if f.type in ("float", "int", float, int):
        try:
            return np.array([float(t) for t in texts])
        except ValueError:
            pass
    return np.array(list(texts), dtype=object)


def _base_value(cfg, key: str):
    from salacia.config import snake_to_camel

    section, name = key.split(".")
    sec = getattr(cfg, section)
    for f in fields(sec):
        if snake_to_camel(f.name) == name:
            return f, getattr(sec, f.name)
    raise KeyError(key)


def _relative_value(cfg, key: str, label: str, where: str) -> tuple[str, float]:
    """``-20%`` of the base value of ``key`` as config text, and the relative change."""
    f, base = _base_value(cfg, key)
    try:
        change = float(label.rstrip("%")) / 100.0
    except ValueError:
        raise StudyError(f"{where} {key} = {label}: expected a variation like -20% or +20%") from None
    if isinstance(base, bool) or not isinstance(base, (int, float)):
        raise StudyError(f"{where} {key} = {label}: a relative variation needs a numeric key; "
                         "give absolute values")
    if base == 0:
        raise StudyError(f"{where} {key} = {label}: a relative variation of the base value 0 is 0; "
                         "give absolute values")
    value = base * (1.0 + change)
    if isinstance(base, int):
        value = int(round(value))
        if value == base:
            raise StudyError(f"{where} {key} = {label}: rounds to the base value {base} of this integer key")
        return str(value), value / base - 1.0
    return repr(float(value)), change


def _case_name(parts: Sequence[tuple[str, str]], short: Mapping[str, str]) -> str:
    name = ",".join(f"{short[k]}={v}" for k, v in parts)
    return re.sub(r"[^A-Za-z0-9._=,+-]", "_", name.replace("%", "pct"))


def _short_names(keys: Sequence[str]) -> dict[str, str]:
    """Camel key alone where unique among ``keys``, else section.key."""
    tails = [k.split(".")[1] for k in keys]
    return {k: (t if tails.count(t) == 1 else k) for k, t in zip(keys, tails)}


def _hash(text: str, base_text: str, cli: Mapping[str, str]) -> str:
    payload = json.dumps({"study": text, "base": base_text, "overrides": sorted(cli.items())})
    return hashlib.sha256(payload.encode()).hexdigest()[:10]



# =========================================================================== load_study


class _Expansion(NamedTuple):
    """The cases of a study's axes and the study.nc layout they fill."""

    dims: tuple[str, ...]
    coords: dict
    extra_coords: dict
    cases: list[Case]


def load_study(path: str | Path, overrides: Mapping[str, str] | None = None,
               output_root: str | Path | None = None) -> Study:
    """Read and validate a study file; nothing runs and nothing is written.

    Parameters
    ----------
    path : the study file.
    overrides : ``{"section.key": value}`` applied to every case (``--set``, ``--duration``),
        on top of ``[set]``; a key that is an axis of the study is an error.
    output_root : parent of the study folder (default: the base config's ``[output] directory``).

    Raises
    ------
    StudyError
        One line naming the study section and config key, before any case starts.
    """
    path = Path(path)
    src = str(path)
    text, ini = _read_study_file(path)
    head = _study_section(ini, src)
    kind = _study_kind(ini, src)
    base_path, retries, skip_invalid = _study_options(head, path, src)
    cli = {k: str(v) for k, v in (overrides or {}).items()}
    common, base_cfg = _common_overrides(ini, cli, base_path, src)
    if kind == "grid":
        expansion = _grid_expansion(ini, cli, src)
    elif kind == "cases":
        expansion = _listed_expansion(ini, cli, base_cfg, src)
    else:
        expansion = _one_at_a_time_expansion(ini, head, cli, base_cfg, src)
    _check_case_names(expansion.cases, src)
    criteria = _study_criteria(ini, src)
    scatter = _scatter_diagram(head, path, expansion.dims, src)
    cases, skipped, configs = _validated_cases(expansion.cases, base_path, common, kind, skip_invalid, src)
    case_criteria = {name: _criteria_for(criteria, cfg, f"{src}: case {name!r}") for name, cfg in configs.items()}
    criteria = _criteria_for(criteria, _absolute_paths(base_cfg), f"{src}: base {base_path.name}")

    base_text = base_path.read_text(encoding="utf-8")
    content_hash = _hash(text, base_text, cli)
    study_id = (head.get("id") or "").strip() or f"{path.stem}-{content_hash}"
    if not _NAME_OK.match(study_id):
        raise StudyError(f"{src}: [study] id = {study_id!r}: use letters, digits and . _ = , + -")
    root = Path(output_root) if output_root is not None else Path(base_cfg.output.directory)
    return Study(path=path, text=text, study_id=study_id, content_hash=content_hash, base_config=base_path,
                 output_root=root.resolve(), description=(head.get("description") or "").strip(),
                 kind=kind, dims=expansion.dims, coords=expansion.coords, extra_coords=expansion.extra_coords,
                 common_overrides=common, cases=tuple(cases), skipped=tuple(skipped), configs=configs,
                 criteria=criteria, retries=retries, case_criteria=case_criteria, scatter=scatter,
                 base_text=base_text)


# ---------------------------------------------------------------- the file, [study] and [set]


def _read_study_file(path: Path) -> tuple[str, configparser.ConfigParser]:
    """The study file's text and its parsed sections, every section a known one."""
    if not path.is_file():
        raise StudyError(f"{path}: study file not found")
    text = path.read_text(encoding="utf-8")
    ini = _read_ini(path)
    for section in ini.sections():
        if section not in _SECTIONS:
            raise StudyError(f"{path}: [{section}]: unknown section; expected one of {', '.join(_SECTIONS)}")
    return text, ini


def _study_section(ini: configparser.ConfigParser, src: str) -> dict:
    """``[study]`` as a dict (empty when absent), every key a known one."""
    head = dict(ini.items("study")) if ini.has_section("study") else {}
    for key in head:
        if key not in _STUDY_KEYS:
            raise StudyError(f"{src}: [study] {key}: unknown key; expected one of {', '.join(_STUDY_KEYS)}")
    return head


def _study_kind(ini: configparser.ConfigParser, src: str) -> str:
    """``grid``, ``cases`` or ``one_at_a_time``: the one axes section of the file."""
    kinds = [k for k in _KINDS if ini.has_section(k)]
    if len(kinds) != 1:
        raise StudyError(f"{src}: expected exactly one of [grid], [cases], [one_at_a_time]; found "
                         f"{', '.join(f'[{k}]' for k in kinds) or 'none'}")
    return kinds[0]


def _study_options(head: Mapping[str, str], path: Path, src: str) -> tuple[Path, int, bool]:
    """``[study]`` base config (resolved, existing), retries and skipInvalidCombinations."""
    base_path = (path.parent / (head.get("base") or "../config.ini")).resolve()
    if not base_path.is_file():
        raise StudyError(f"{src}: [study] base = {head.get('base')!r}: base config {base_path} not found")
    try:
        retries = int(head.get("retries") or 2)
        if retries < 0:
            raise ValueError
    except ValueError:
        raise StudyError(f"{src}: [study] retries = {head.get('retries')!r}: expected an integer >= 0") from None
    skip_text = (head.get("skipInvalidCombinations") or "false").lower()
    if skip_text not in ("true", "false", "yes", "no", "1", "0", "on", "off"):
        raise StudyError(f"{src}: [study] skipInvalidCombinations = {skip_text!r}: expected true or false")
    return base_path, retries, skip_text in ("true", "yes", "1", "on")


def _common_overrides(ini: configparser.ConfigParser, cli: Mapping[str, str], base_path: Path, src: str):
    """``[set]`` then the command line: the overrides of every case, and the base config with them."""
    from salacia.config import load_config
    from salacia.errors import InputError

    common = {}
    for key, value in (ini.items("set") if ini.has_section("set") else []):
        _schema_field(key, f"{src}: [set]")
        common[key] = (value or "").strip()
    for key in cli:
        _schema_field(key, "--set")
    common.update(cli)
    try:
        base_cfg = load_config(base_path, common)
    except InputError as exc:
        raise StudyError(f"{src}: base {base_path.name} with [set]/--set: {_one_line(exc)}") from None
    return common, base_cfg


# ---------------------------------------------------------------- [grid] and [linked]


def _grid_axes(ini: configparser.ConfigParser, cli: Mapping[str, str], src: str) -> list:
    """``[grid]`` as ``[(key, config field, value texts), ...]``."""
    axes = []
    for key, value in ini.items("grid"):
        f = _schema_field(key, f"{src}: [grid]")
        values = _split_values(value or "")
        if not value or any(v == "" for v in values):
            raise StudyError(f"{src}: [grid] {key}: empty axis (or an empty value); give values like a, b, c")
        if len(set(values)) != len(values):
            raise StudyError(f"{src}: [grid] {key} = {value}: repeated value")
        if key in cli:
            raise StudyError(f"--set {key}: is an axis of the study ([grid] {key})")
        axes.append((key, f, values))
    return axes


def _linked_keys(ini: configparser.ConfigParser, axes: Sequence, src: str) -> list:
    """``[linked]`` as ``[(key, axis key, {axis value: value text}), ...]``."""
    linked = []
    for lkey, value in (ini.items("linked") if ini.has_section("linked") else []):
        m = re.fullmatch(r"([^\[\]]+)\[([^\[\]]+)\]", lkey)
        if not m:
            raise StudyError(f"{src}: [linked] {lkey}: expected key[axis key] = axis value: value, ...")
        key, axis_key = m.groups()
        _schema_field(key, f"{src}: [linked]")
        axis = next((a for a in axes if a[0] == axis_key), None)
        if axis is None:
            raise StudyError(f"{src}: [linked] {lkey}: {axis_key} is not a [grid] axis")
        mapping = {}
        for item in _split_values(value or ""):
            if ":" not in item:
                raise StudyError(f"{src}: [linked] {lkey}: expected 'axis value: value' items, got {item!r}")
            a, b = (s.strip() for s in item.split(":", 1))
            mapping[a] = b
        missing = [v for v in axis[2] if v not in mapping]
        if missing:
            raise StudyError(f"{src}: [linked] {lkey}: no value for {axis_key} = {', '.join(missing)}")
        linked.append((key, axis_key, mapping))
    return linked


def _grid_expansion(ini: configparser.ConfigParser, cli: Mapping[str, str], src: str) -> _Expansion:
    """``[grid]`` (with ``[linked]``): the cartesian product of the axes, dims = the keys."""
    axes = _grid_axes(ini, cli, src)
    linked = _linked_keys(ini, axes, src)
    dims = tuple(a[0] for a in axes)
    coords = {a[0]: _coord_values(a[1], a[2]) for a in axes}
    short = _short_names(dims)
    cases = []
    for idx in itertools.product(*(range(len(a[2])) for a in axes)):
        parts = tuple((a[0], a[2][i]) for a, i in zip(axes, idx))
        chosen = dict(parts)
        links = tuple((key, mapping[chosen[axis_key]]) for key, axis_key, mapping in linked)
        cases.append(Case(_case_name(parts, short), (tuple(idx),), parts + links))
    return _Expansion(dims, coords, {}, cases)


# ---------------------------------------------------------------- [cases]


def _listed_case_overrides(name: str, value: str | None, cli: Mapping[str, str], src: str) -> list:
    """One ``[cases]`` line ``name = key=value | key=value`` as ``[(key, value text), ...]``."""
    parts = []
    for item in [s.strip() for s in (value or "").split("|") if s.strip()]:
        if "=" not in item:
            raise StudyError(f"{src}: [cases] {name}: expected key=value | key=value, got {item!r}")
        k, v = (s.strip() for s in item.split("=", 1))
        _schema_field(k, f"{src}: [cases] {name}:")
        if k in cli:
            raise StudyError(f"--set {k}: is set by [cases] {name}")
        parts.append((k, v))
    return parts


def _listed_expansion(ini: configparser.ConfigParser, cli: Mapping[str, str], base_cfg, src: str) -> _Expansion:
    """``[cases]``: one case per line, dim ``case``; each key set by a case is a coordinate."""
    if ini.has_section("linked"):
        raise StudyError(f"{src}: [linked]: only with [grid]; write the keys into each case")
    names, keys_seen, cases = [], [], []
    for name, value in ini.items("cases"):
        parts = _listed_case_overrides(name, value, cli, src)
        keys_seen += [k for k in dict(parts) if k not in keys_seen]
        names.append(name)
        cases.append(Case(name, ((len(names) - 1,),), tuple(parts)))
    if not cases:
        raise StudyError(f"{src}: [cases]: empty; give one 'name = key=value | key=value' per case")
    base_raw = base_cfg.to_raw()
    extra = {}
    for k in keys_seen:
        s, n = k.split(".")
        extra[k] = (("case",), np.array([dict(c.overrides).get(k, base_raw[s][n]) for c in cases], dtype=object))
    return _Expansion(("case",), {"case": np.array(names, dtype=object)}, extra, cases)


# ---------------------------------------------------------------- [one_at_a_time]


def _variation_values(base_cfg, key: str, labels: Sequence[str], src: str) -> list[tuple[str, float]]:
    """``(value text, relative change)`` of each variation label (``-20%`` or absolute) of ``key``."""
    vals = []
    for label in labels:
        if label.endswith("%"):
            vals.append(_relative_value(base_cfg, key, label, f"{src}: [one_at_a_time]"))
        else:
            _, b = _base_value(base_cfg, key)
            try:
                rel = float(label) / float(b) - 1.0 if b else math.nan
            except (TypeError, ValueError):
                rel = math.nan
            vals.append((label, rel))
    return vals


def _one_at_a_time_rows(ini: configparser.ConfigParser, head: Mapping[str, str], cli: Mapping[str, str],
                        base_cfg, src: str) -> tuple[list[str], list]:
    """``[one_at_a_time]`` as its keys and ``[(labels, [(value text, change), ...]), ...]``."""
    default_var = _split_values(head.get("variations") or "-20%, +20%")
    params, rows = [], []
    for key, value in ini.items("one_at_a_time"):
        _schema_field(key, f"{src}: [one_at_a_time]")
        if key in cli:
            raise StudyError(f"--set {key}: is a parameter of [one_at_a_time]")
        labels = _split_values(value) if value else default_var
        if any(v == "" for v in labels):
            raise StudyError(f"{src}: [one_at_a_time] {key} = {value}: empty variation")
        rows.append((labels, _variation_values(base_cfg, key, labels, src)))
        params.append(key)
    if not params:
        raise StudyError(f"{src}: [one_at_a_time]: empty; name the keys to vary")
    n_var = {len(r[0]) for r in rows}
    if len(n_var) != 1:
        raise StudyError(f"{src}: [one_at_a_time]: every key needs the same number of variations "
                         f"(found {', '.join(map(str, sorted(n_var)))})")
    return params, rows


def _one_at_a_time_expansion(ini: configparser.ConfigParser, head: Mapping[str, str], cli: Mapping[str, str],
                             base_cfg, src: str) -> _Expansion:
    """``[one_at_a_time]``: each key varied alone around the base; dims parameter × variation."""
    if ini.has_section("linked"):
        raise StudyError(f"{src}: [linked]: only with [grid]")
    params, rows = _one_at_a_time_rows(ini, head, cli, base_cfg, src)
    n = len(rows[0][0])
    same = all(r[0] == rows[0][0] for r in rows)
    labels = rows[0][0] if same else (["low", "high"] if n == 2 else [f"v{i + 1}" for i in range(n)])
    dims = ("parameter", "variation")
    coords = {"parameter": np.array(params, dtype=object),
              "variation": np.array(["base"] + list(labels), dtype=object)}
    base_raw = base_cfg.to_raw()
    value_text = np.empty((len(params), n + 1), dtype=object)
    rel = np.full((len(params), n + 1), np.nan)
    cases = [Case("base", tuple((p, 0) for p in range(len(params))), ())]
    short = _short_names(params)
    for p, (key, (labs, vals)) in enumerate(zip(params, rows)):
        s, nm = key.split(".")
        value_text[p, 0] = base_raw[s][nm]
        rel[p, 0] = 0.0
        for j, (lab, (vtext, change)) in enumerate(zip(labs, vals), start=1):
            value_text[p, j] = vtext
            rel[p, j] = change
            cases.append(Case(_case_name([(key, lab)], short), ((p, j),), ((key, vtext),)))
    return _Expansion(dims, coords, {"value": (dims, value_text), "relative_change": (dims, rel)}, cases)


# ---------------------------------------------------------------- case names, [criteria], validation


def _check_case_names(cases: Sequence[Case], src: str) -> None:
    """Every case name a usable, unreserved folder name, and no name twice."""
    names = [c.name for c in cases]
    for name in names:
        if not _NAME_OK.match(name) or name in _RESERVED or re.search(r"\.failed-\d+$", name):
            raise StudyError(f"{src}: case name {name!r}: use letters, digits and . _ = , + - "
                             "(not a reserved name)")
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise StudyError(f"{src}: case name {dup[0]!r} occurs twice")


def _study_criteria(ini: configparser.ConfigParser, src: str) -> list[Criterion]:
    """``[criteria]`` (`DEFAULT_CRITERIA` when the section is absent)."""
    if not ini.has_section("criteria"):
        return list(DEFAULT_CRITERIA.values())
    known = summary_metric_names()
    return [_criterion(metric, value, known, src) for metric, value in ini.items("criteria")]


def _criterion(metric: str, value: str | None, known: Sequence[str], src: str) -> Criterion:
    """One ``[criteria]`` line: ``metric = default``, ``= 3.5e6``, ``= <= 3.5e6`` or ``= >= 0.1``."""
    if metric not in known:
        raise StudyError(f"{src}: [criteria] {metric}: no such summary.json metric (README "
                         "'Studies' lists them)")
    text_v = (value or "").strip()
    if text_v in ("", "default"):
        if metric not in DEFAULT_CRITERIA:
            raise StudyError(f"{src}: [criteria] {metric}: has no default limit; give one")
        return DEFAULT_CRITERIA[metric]
    m = re.fullmatch(r"(<=|>=)?\s*(\S+)", text_v)
    try:
        limit = float(m.group(2)) if m else math.nan
    except ValueError:
        limit = math.nan
    if not math.isfinite(limit):
        raise StudyError(f"{src}: [criteria] {metric} = {text_v}: expected a limit like 3.5e6, "
                         "'<= 3.5e6', '>= 0.1' or 'default'")
    return Criterion(metric, limit, m.group(1) or "<=", "study file")


def _criteria_for(criteria: Sequence[Criterion], cfg, where: str) -> tuple[Criterion, ...]:
    """``criteria`` with their derived limits computed for ``cfg`` (`Criterion.for_config`)."""
    try:
        return tuple(c.for_config(cfg) for c in criteria)
    except StudyError as exc:
        raise StudyError(f"{where}: {exc}") from None


def _scatter_diagram(head: Mapping[str, str], path: Path, dims: Sequence[str], src: str):
    """``[study] scatterDiagram`` (relative to the study file) read, or None; it needs the
    irregular-sea axes sea.significantWaveHeight x sea.peakPeriod."""
    from salacia.study.scatter import ScatterDiagramError, read_scatter_diagram

    name = (head.get("scatterDiagram") or "").strip()
    if not name:
        return None
    if not ("sea.significantWaveHeight" in dims and "sea.peakPeriod" in dims):
        raise StudyError(f"{src}: [study] scatterDiagram = {name}: needs [grid] axes sea.significantWaveHeight "
                         "and sea.peakPeriod (an Hs x Tp table weighs irregular sea states)")
    try:
        return read_scatter_diagram((path.parent / name).resolve())
    except ScatterDiagramError as exc:
        raise StudyError(f"{src}: [study] scatterDiagram = {name}: {exc}") from None


def _validated_cases(candidates: Sequence[Case], base_path: Path, common: Mapping[str, str], kind: str,
                     skip_invalid: bool, src: str) -> tuple[list[Case], list[tuple[Case, str]], dict]:
    """Every case's config through `salacia.config.load_config`, the run checks of
    `salacia.geometrybuilder.check_run` (those solver.py applies before a run, e.g. a DTC sampling
    frequency too low for the machine) and the model checks that need no BEM
    (`salacia.geometrybuilder.check_model`: seabed curves against ``[seabed]``, the jack
    house, the machine data sheet, ...), all before the first case starts: the valid
    cases, the skipped ``(case, reason)`` refused combinations of a ``[grid]``, and
    ``{case name: Config}``."""
    from salacia.config import load_config
    from salacia.errors import InputError
    from salacia.geometrybuilder import check_run
    from salacia.geometrybuilder import check_model

    configs, cases, failed = {}, [], []
    for case in candidates:
        try:
            cfg = _absolute_paths(load_config(base_path, {**common, **dict(case.overrides)}))
            check_run(cfg)  # study cases always run driven (study_runner: no braked runs)
        except InputError as exc:
            failed.append((case, exc))
            continue
        try:
            check_model(cfg)  # the config as the case runs it (paths absolute)
        except InputError as exc:
            failed.append((case, exc))
            continue
        except Exception as exc:  # noqa: BLE001 - a model the builder cannot build: refuse, one line
            raise StudyError(f"{src}: case {case.name!r}: the model cannot be built: "
                             f"{type(exc).__name__}: {_one_line(exc)}") from None
        configs[case.name] = cfg
        cases.append(case)
    skipped = []
    if failed:
        valid_values = {p for c in cases for p in c.overrides}
        for case, exc in failed:
            alone_ok = all(p in valid_values for p in case.overrides)
            if kind == "grid" and skip_invalid and alone_ok:
                skipped.append((case, _one_line(exc)))
                continue
            hint = ("" if kind != "grid" or not alone_ok else
                    " (each value is valid in another case: set [study] skipInvalidCombinations = true "
                    "to skip such combinations)")
            raise StudyError(f"{src}: case {case.name!r}: {_one_line(exc)}{hint}")
    if not cases:
        raise StudyError(f"{src}: no valid case")
    return cases, skipped, configs


def _absolute_paths(cfg):
    """The case's config with the BEM cache and seabed curve folders absolute (workers may
    run elsewhere: README "Studies", shared output).  Seabed curve folders are found as a
    run finds them (the working directory, then the repository root: shipped data)."""
    from salacia.seabed.laws import resolve_folder

    over = {}
    if not Path(cfg.hull.bem_cache_dir).is_absolute():
        over["hull.bemCacheDir"] = str(Path(cfg.hull.bem_cache_dir).resolve())
    if cfg.seabed.curves.strip() and not Path(cfg.seabed.curves).is_absolute():
        over["seabed.curves"] = str(resolve_folder(cfg.seabed.curves).resolve())
    leg_curves = tuple(getattr(getattr(cfg, "vessel", None), "leg_seabed_curves", ()) or ())
    if any(not Path(c).is_absolute() for c in leg_curves):
        over["vessel.legSeabedCurves"] = ", ".join(str(resolve_folder(c).resolve()) for c in leg_curves)
    return cfg.with_overrides(over) if over else cfg
