"""Time-independent work: assemble the static model of a run (thesis B.2).

`build_model(cfg)` turns a validated `Config` into one immutable `Model`: the leg's
FE matrices and loads, the hull's BEM coefficients (cached on disk), the jack house
and its kernel arrays, the seabed curves, the machine parameters, the eigen-analysis
of the leg held by the jack house with the Rayleigh coefficients (eq. 2.12-2.14), and
the static hanging equilibrium the run starts from.  Nothing here knows about time
integration; `salacia.triton` owns the state layout.

`leg_modes(cfg)` is the eigen-analysis part alone (leg, jack house, interface springs,
hull at its hydrostatic height, no BEM), with the same steps as `build_model`; its CLI:

    python -m salacia.geometrybuilder modes [--config config.ini] [--n-modes 6] [--free]
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from salacia.hull import model as hull_model
from salacia.jackhouse import contacts as jacking
from salacia.leg import truss as leg
from salacia.leg import hydro as leg_hydro
from salacia.seabed import laws as seabed
from salacia.jackhouse import linear as jack_house_linear
from salacia.config import Config, issue_warnings, load_config, min_step_problems, output_rate_problem
from salacia.drives import checks as drive_checks
from salacia.errors import InputError, InputWarning
from salacia.hull import checks as hull_checks
from salacia.sea import checks as sea_checks
from salacia.drives import dclink
from salacia.drives.control.controllers import ControlParameters, DrivePlant
from salacia.drives.machine import DataSheet, MachineParameters

log = logging.getLogger(__name__)

__all__ = ["Model", "LegInstance", "build_model", "drive_plant", "static_model_inputs", "check_model", "check_inputs", "check_run", "input_problems", "leg_modes", "modes_table", "main", "N_REPORTED_MODES"]

#: modes in the report and the results file (thesis Figure 5.6)
N_REPORTED_MODES = 6


@dataclass(frozen=True, eq=False)
class LegInstance:
    """One leg of the vessel with its jack house and seabed (SI units): the per-leg part of
    the model, which `salacia.triton` gives a block of the state.

    Attributes
    ----------
    leg_params, geometry : `leg.LegParameters`, `leg.LegGeometry` (reference at t = 0).
    K_leg, M_leg : (n_dof, n_dof) sparse free-leg stiffness and mass (incl. spudcan; with
        ``K_geometric`` and ``M_added`` when those options are on).
    f_leg_static : (n_dof,) gravity (+ buoyancy) on the leg [N, N m].
    m_leg : leg steel + spudcan mass [kg].
    jacking_params, guide_params, house : jack house parameters and contact points.
    interface_arrays : `jacking.InterfaceArrays`, the compiled arguments of `jacking.interface_forces`.
    K_interface : linearised interface stiffness on the leg DOFs (eigen-analysis).
    seabed_params : `seabed.SeabedParams` of the soil under this leg.
    hanging : `jack_house_linear.HangingState`, the leg hanging in its pinions at t = 0.
    ea_element : (n_elements,) axial stiffness EA of every element [N].
    K_geometric : gravity's geometric stiffness K_G, already in ``K_leg``
        (``[leg] geometricStiffness = axial_preload``; None otherwise).
    M_added : hydrodynamic added mass (members, spudcan at its initial gap, trapped water),
        already in ``M_leg`` (``hydrodynamics = morison``; None otherwise); ``f_leg_static``
        and ``m_leg`` are the steel's.
    hydro, morison, spudcan_hydro : `leg_hydro.LegHydroParameters`, `leg_hydro.MorisonElements`,
        `leg_hydro.SpudcanHydro` (None when off).
    rigid_body_damping : the Rayleigh mass term also damps the rigid-body coordinates (thesis).
    """

    leg_params: leg.LegParameters
    geometry: leg.LegGeometry
    K_leg: sp.csr_matrix
    M_leg: sp.csr_matrix
    f_leg_static: np.ndarray
    m_leg: float
    jacking_params: jacking.JackingParameters
    guide_params: jacking.GuideParameters
    house: jacking.JackHouse
    interface_arrays: jacking.InterfaceArrays
    K_interface: sp.csr_matrix
    seabed_params: seabed.SeabedParams
    hanging: jack_house_linear.HangingState
    ea_element: np.ndarray = field(repr=False)
    K_geometric: sp.csr_matrix | None = field(default=None, repr=False, kw_only=True)
    M_added: sp.csr_matrix | None = field(default=None, repr=False, kw_only=True)
    hydro: leg_hydro.LegHydroParameters | None = field(default=None, kw_only=True)
    morison: leg_hydro.MorisonElements | None = field(default=None, repr=False, kw_only=True)
    spudcan_hydro: leg_hydro.SpudcanHydro | None = field(default=None, repr=False, kw_only=True)
    rigid_body_damping: bool = field(default=True, kw_only=True)

    @property
    def n_pinions(self) -> int:
        return self.house.n_pinions

    @property
    def chord_node_z(self) -> np.ndarray:
        return self.geometry.nodes[self.geometry.chord_nodes, 2]

    @property
    def axis_xy(self) -> np.ndarray:
        """(x, y) of the leg's axis (its spudcan node) on the hull at t = 0 [m]."""
        return self.geometry.nodes[self.geometry.spudcan_node, :2].copy()


@dataclass(frozen=True, eq=False)
class Model(LegInstance):
    """The static model of one run (SI units): the thesis' one-leg vessel, so the model
    carries its leg's attributes (`LegInstance`) and the vessel's below.

    Attributes
    ----------
    cfg : the configuration it was built from.
    a0, a1 : Rayleigh coefficients [1/s], [s] (C = a0 M + a1 K; `triton` applies it in modal
        form, capped at ``maxModalDampingRatio``).
    hull : `hull.HullModel` (BEM at the initial draught).
    modes : `leg.Modes`, the first modes of the leg held by the jack house, hull fixed.
    machine : `machine.MachineParameters` of every jacking machine.
    control : `salacia.drives.control.controllers.ControlParameters` of the run (``[control]``).
    drives : `salacia.drives.control.controllers.DrivePlant`, what the controller drives.
    dc_link : `salacia.drives.dclink.DcLinkParameters` of the shared bus
        (``[inverter] dcLink = chopper``; None: an ideal bus).

    The static part (with ``drives``) depends on `static_model_inputs` of ``cfg`` alone;
    `for_run` gives the model of a config that differs only in the rest (``control`` and
    ``dc_link`` are rebuilt).
    """

    cfg: Config
    a0: float
    a1: float
    hull: hull_model.HullModel
    modes: leg.Modes
    machine: MachineParameters
    control: ControlParameters = field(default=None, kw_only=True)
    drives: DrivePlant = field(default=None, repr=False, kw_only=True)
    dc_link: dclink.DcLinkParameters | None = field(default=None, repr=False, kw_only=True)
    leg_instances: tuple = field(default=(), repr=False, kw_only=True)

    def for_run(self, cfg: Config) -> "Model":
        """This model for a run of ``cfg``: the static part shared (no new BEM or
        eigen-analysis; the same ``drives``), the run's part (`run_parts`) built from ``cfg``.
        ``cfg`` may differ from the model's own config only outside `static_model_inputs`
        (wave height and phase, the run's settings, ``[control]``, ``[inverter]``,
        ``[output]``, the detailed leg); ValueError otherwise."""
        if cfg is self.cfg:
            return self
        if static_model_inputs(cfg) != static_model_inputs(self.cfg):
            raise ValueError("the model was built from a config that differs from the run's in a "
                             "section the static model depends on; build the model from this config")
        return replace(self, cfg=cfg, **run_parts(cfg, self.drives))

    @cached_property
    def legs(self) -> tuple[LegInstance, ...]:
        """The vessel's legs (``[vessel]``), each with its own state block in `salacia.plant`;
        the model's own leg attributes are leg 0's (the thesis: one leg at the hull centroid)."""
        if self.leg_instances:
            return tuple(self.leg_instances)
        return (LegInstance(**{f: getattr(self, f) for f in LegInstance.__dataclass_fields__}),)

    @property
    def n_legs(self) -> int:
        return len(self.legs)

    def describe(self) -> str:
        """Text report of the static model: masses, draught, interface, modes."""
        g = self.geometry
        h = self.hull
        jp, gp = self.jacking_params, self.guide_params
        at = ", ".join(f"({lg.axis_xy[0]:g}, {lg.axis_xy[1]:g})" for lg in self.legs)
        lines = [
            "Salacia static model",
            f"  {self.n_legs} leg(s) at (x, y) = {at} m from the hull centroid",
            f"  leg: {g.n_nodes} nodes, {g.n_elements} elements, {g.n_dof} DOF; "
            f"mass {self.m_leg / 1e3:.1f} t (incl. spudcan {self.leg_params.spudcan_mass / 1e3:.0f} t)",
            f"  hull: draught {h.draught:.3f} m, centroid z = {h.z_hull:.3f} m, "
            f"keel z = {self.house.z_keel:.3f} m",
            f"  hull BEM at T = {2 * math.pi / h.omega:.2f} s: A33 = {h.added_mass[2, 2]:.4g} kg, "
            f"B33 = {h.radiation_damping[2, 2]:.4g} N s/m, K33 = {h.hydrostatic_stiffness[2, 2]:.4g} N/m, "
            f"|f3| = {abs(h.f_hat[2]):.4g} N/m",
            *([f"  hull radiation (Cummins): A33(inf) = {h.added_mass_inf[2, 2]:.4g} kg, "
               f"{h.radiation.n_states} memory states over {len(h.radiation.pairs)} coupled pairs"]
              if h.hydrodynamics == "cummins" else []),
            *([f"  draught-dependent hull: {len(h.draught_sets) - 1} BEM sets at "
               + ", ".join(f"{st.draught:.2f}" for st in h.draught_sets[1:])
               + f" m (and none at 0 m), {h.n_radiation_states} memory states in all"]
              if h.draught_sets else []),
            f"  jack house: {self.n_pinions} pinions (k_mesh {jp.k_mesh:.3g} N/m, k_gear {jp.k_gear:.3g} N m/rad, "
            f"n_g {jp.n_gear:g}), guides k = {gp.k_guide:.3g} N/m per chord and direction "
            f"(design beta {gp.design_beta:g})",
            f"  hanging: weight {self.hanging.weight / 1e6:.4f} MN, {self.hanging.F_pinion / 1e3:.2f} kN per pinion, "
            f"machine torque {self.hanging.tau_machine[0]:.2f} N m",
            f"  Rayleigh damping zeta = {self.cfg.simulation.structural_damping_ratio:g}: "
            f"a0 = {self.a0:.5g} 1/s, a1 = {self.a1:.5g} s",
            "  modes of the leg held by the jack house (hull fixed, interface springs in contact):",
        ]
        for k, (f, d) in enumerate(zip(self.modes.frequency_hz, self.modes.descriptions), start=1):
            lines.append(f"    mode {k}: {f:8.3f} Hz  {d}")
        return "\n".join(lines)


# --------------------------------------------------------------------------- shared steps


def _leg_fe(cfg: Config):
    """The leg sub-model of ``cfg``: ``(leg_params, geometry, K_leg, M_leg, m_leg)``.

    `leg.LegParameters`, the reference `leg.LegGeometry` at t = 0, the free leg's sparse
    stiffness and mass (incl. the spudcan) and its mass [kg].
    """
    leg_params = leg.LegParameters.from_config(cfg)
    geometry = leg.build_leg_geometry(leg_params)
    K_leg, M_leg = leg.leg_matrices(leg_params, geometry)
    m_leg = leg.leg_mass(leg_params)
    return leg_params, geometry, K_leg, M_leg, m_leg


def _jack_house(cfg: Config, geometry: leg.LegGeometry, K_leg, m_leg: float, z_hull: float):
    """The jack house around the leg, hull centroid at ``z_hull`` [m]: ``(jp, gp, house, K_interface)``.

    With ``betaBasis = fe_leg`` and ``[guides] stiffness = 0`` the guide stiffness is
    calibrated on the FE leg (`jack_house_linear.calibrate_guide_stiffness`).  ``K_interface`` is
    `jack_house_linear.interface_stiffness_matrix` (every pinion in contact, mesh and gearbox in
    series, rotor held; every guide spring in contact), for the eigen-analysis.
    """
    jp = jacking.JackingParameters.from_config(cfg)
    gp = jacking.GuideParameters.from_config(cfg, jp, m_leg)
    chord_xy = geometry.nodes[geometry.chord_nodes[:, 0], :2]
    house = jacking.build_jack_house(jp, gp, z_hull, cfg.hull.height, chord_xy=chord_xy)
    check_jack_house_geometry(cfg, geometry, house)
    chord_node_z = geometry.nodes[geometry.chord_nodes, 2]
    if gp.beta_basis == "fe_leg" and cfg.guides.stiffness == 0.0:
        # k_guide from design β on the FE leg in the jack house (jack_house_linear.calibrate_guide_stiffness)
        try:
            k_fe = jack_house_linear.calibrate_guide_stiffness(gp.design_beta, K_leg, jp, gp, house, geometry.chord_nodes,
                                                     chord_node_z, geometry.n_nodes)
        except ValueError as exc:
            raise InputError([("guides", "designBeta", gp.design_beta,
                                f"not reachable with betaBasis = fe_leg on this leg: {exc}; "
                                "use betaBasis = rigid_leg or give [guides] stiffness")]) from None
        gp = replace(gp, k_guide=k_fe)
        log.info("guide stiffness calibrated on the FE leg for beta %.3f: %.4g N/m", gp.design_beta, k_fe)
    K_interface = jack_house_linear.interface_stiffness_matrix(jp, gp, house, geometry.chord_nodes,
                                                     chord_node_z, geometry.n_nodes)
    return jp, gp, house, K_interface


def _eigen_analysis(K_leg, M_leg, K_interface, geometry: leg.LegGeometry, n_modes: int) -> leg.Modes:
    """Lowest ``n_modes`` modes of the leg on ``K_interface`` (None: the free leg), classified (docs/theory/leg.md)."""
    return leg.eigen_analysis(K_leg, M_leg, K_interface, n_modes=n_modes, geometry=geometry)


# --------------------------------------------------------------------------- static model


def check_jack_house_geometry(cfg: Config, geometry: leg.LegGeometry, house: jacking.JackHouse) -> None:
    """Raise `InputError` if a pinion or guide contact lies outside the leg's chords at t = 0
    (the jack house does not hold the leg), naming ``[jacking] levelHeights`` or the guide's
    height and the range that would fit (heights above the keel)."""
    z = geometry.nodes[geometry.chord_nodes, 2]
    z_lo, z_hi = float(np.max(z[:, 0])), float(np.min(z[:, -1]))
    keel = house.z_keel
    allowed = f"allowed heights above the keel [{z_lo - keel:.3f}, {z_hi - keel:.3f}] m"
    # the pinions sit in the jack house on the hull: not below the keel, nor below the lower
    # guide (the leg passes the lower guide before it reaches the pinions)
    h_floor = max(0.0, cfg.guides.lower_height)
    level_allowed = (f"allowed pinion heights above the keel [{max(h_floor, z_lo - keel):.3f}, {z_hi - keel:.3f}] m "
                     f"(at or above the keel and [guides] lowerHeight, below the chords' top)")
    heights = ", ".join(f"{v:g}" for v in cfg.jacking.level_heights)
    problems = []
    for level, h in enumerate(cfg.jacking.level_heights):
        zp = keel + h
        if not z_lo <= zp <= z_hi:
            side = "below the lowest" if zp < z_lo else "above the highest"
            problems.append(("jacking", "levelHeights", heights,
                             f"pinion level {level} at z = {zp:.3f} m ({h:g} m above the keel at z = {keel:.3f} m) "
                             f"lies {side} chord node of the leg (z = {z_lo:.3f}-{z_hi:.3f} m); {level_allowed}"))
            break
    else:
        low = min(cfg.jacking.level_heights, default=h_floor)
        if low < h_floor:
            where = ("the keel: outside the hull" if h_floor == 0.0 else
                     f"the lower guide ([guides] lowerHeight = {h_floor:g} m): outside the guides")
            problems.append(("jacking", "levelHeights", heights,
                             f"the lowest pinion level, {low:g} m above the keel, lies below {where}; {level_allowed}"))
    for key, h in (("lowerHeight", cfg.guides.lower_height), ("upperHeight", cfg.guides.upper_height)):
        zg = keel + h
        if not z_lo <= zg <= z_hi:
            side = "below the lowest" if zg < z_lo else "above the highest"
            problems.append(("guides", key, h, f"guide at z = {zg:.3f} m lies {side} chord node of the leg "
                                               f"(z = {z_lo:.3f}-{z_hi:.3f} m); {allowed}"))
    if problems:
        raise InputError(problems)


def input_problems(cfg: Config, overridden=frozenset(), notes: list | None = None) -> list:
    """The sub-models' own checks of a config the schema accepted (`salacia.config`): the
    machine's data sheet (`salacia.drives.checks.machine_problems`), the hull afloat with its
    legs and its BEM inputs (`salacia.hull.checks.hull_problems`) and the sea
    (`salacia.sea.checks.sea_problems`).  ``(section, key, value, message)`` problems; the
    warnings found on the way are appended to ``notes``."""
    problems = []
    if cfg.machine.poles % 2 == 0:  # odd: refused by the schema's rules
        problems.extend(drive_checks.machine_problems(cfg, overridden))
    problems.extend(hull_checks.hull_problems(cfg, overridden))
    problems.extend(sea_checks.sea_problems(cfg, [] if notes is None else notes))
    return problems


def check_inputs(cfg: Config, source: str = "config", overridden=frozenset()) -> None:
    """Raise `InputError` with the sub-models' problems of ``cfg`` (`input_problems`), worded
    for ``source`` and the keys ``overridden``; issue the warnings found on the way.  The
    checks of a model that is built but not run (`check_run` adds those of the run)."""
    notes = []
    problems = input_problems(cfg, overridden, notes)
    issue_warnings(notes, refused=bool(problems))
    if problems:
        raise InputError(problems, source, overridden)


def check_run(cfg: Config, controlled: bool = True, source: str = "config", overridden=frozenset()) -> None:
    """Raise `InputError` if ``cfg`` cannot be run as configured, before anything is built
    or written: the sub-models' checks (`input_problems`); `drive_problems` when the
    controller drives the machines (``controlled``; a braked run has no controller); an
    ``[output] rate`` above the sampling frequency (a braked run: warned); a ``minStep`` too
    coarse for the model's time scales; a breaking sea
    (`salacia.sea.checks.breaking_wave_problems`) and an unusable ``[hull] bemCacheDir``
    (`salacia.hull.model.bem_cache_dir_problem`).  Warns (`InputWarning`, one line) when the
    hull's panels do not resolve a solved wavelength
    (`salacia.hull.checks.mesh_resolution_notes`).  ``source`` and ``overridden`` (the
    ``(section, camelKey)`` pairs set by overrides) word the error."""
    notes = []
    problems = input_problems(cfg, overridden, notes)
    if controlled:
        problems.extend(drive_checks.drive_problems(cfg))
    notes.extend(hull_checks.mesh_resolution_notes(cfg))
    rate = output_rate_problem(cfg)
    if rate and controlled:
        problems.append(rate)
    elif rate:  # a braked run (no controller; tests, diagnostics): said, not refused
        notes.append((f"[output] rate = {rate[2]:g} Hz: {rate[3]}; written at that rate", InputWarning))
    problems.extend(min_step_problems(cfg))
    problems.extend(sea_checks.breaking_wave_problems(cfg, overridden))
    cache_problem = hull_model.bem_cache_dir_problem(cfg.hull.bem_cache_dir)
    if cache_problem:
        problems.append(("hull", "bemCacheDir", cfg.hull.bem_cache_dir, cache_problem))
    issue_warnings(notes, refused=bool(problems))
    if problems:
        raise InputError(problems, source, overridden)


def check_bem_resources(cfg: Config, m_leg: float, cache_dir=None) -> hull_model.BemEstimate:
    """Estimate the hull BEM (``m_leg`` the mass of all the legs it carries [kg]) before
    meshing it (`hull.bem_resource_estimate`) and raise
    `InputError` naming ``[hull] panelSize`` and the finest panel size that fits when it
    needs more than `hull.BEM_MEMORY_FRACTION` of the available memory, or naming ``[hull]
    bemCacheDir`` when the BEM cache folder (``cache_dir``, default ``bemCacheDir``) cannot
    take its results (`hull.bem_cache_dir_problem`)."""
    hc, sea = cfg.hull, cfg.sea
    cache = hc.bem_cache_dir if cache_dir is None else cache_dir
    cache_problem = hull_model.bem_cache_dir_problem(cache)
    if cache_problem:
        raise InputError([("hull", "bemCacheDir", str(cache), cache_problem)])
    t = hull_model.draught(hc.mass, m_leg, sea.water_density, hc.length, hc.width)
    est = hull_model.bem_resource_estimate(hc.length, hc.width, t, hc.panel_size)
    budget = hull_model.BEM_MEMORY_FRACTION * hull_model.available_memory()
    log.info("hull BEM: %d panels %s, estimated %.3g GB and %.3g s per frequency", est.panels,
             est.resolution, est.memory_bytes / 1e9, est.time_s)
    if est.memory_bytes > budget:
        finest = hull_model.finest_panel_size(hc.length, hc.width, t, budget)
        hint = (f"the finest panelSize that fits is {finest:g} m" if finest is not None
                else "no panel size fits")
        raise InputError([("hull", "panelSize", hc.panel_size,
                            f"the BEM would not fit this machine: {est.panels} panels {est.resolution}, "
                            f"≈ {est.memory_bytes / 1e9:.3g} GB (memory ≈ {hull_model.BEM_BYTES_PER_PANEL2:g} N² B "
                            f"+ {hull_model.BEM_MEMORY_BASE / 1e6:g} MB: two dense N × N complex matrices and "
                            f"workspace) and ≈ {est.time_s:.3g} s, with "
                            f"{budget / 1e9:.3g} GB usable ({100 * hull_model.BEM_MEMORY_FRACTION:g} % of the "
                            f"available memory); {hint}")])
    return est


def build_model(cfg: Config, bem_cache_dir=None) -> Model:
    """Assemble the static model for ``cfg`` (once per run): the hull, and every leg of
    ``[vessel]`` with its jack house and seabed (`LegInstance`).

    The checks of the inputs come first and are cheap (the seabed curve files, the jack
    house around the leg, the BEM's size), so that bad input is a `InputError` within
    a second or two, before the BEM and the eigen-analysis.
    """
    problems = input_problems(cfg)
    if problems:
        raise InputError(problems)
    sim = cfg.simulation
    fe = _leg_fe(cfg)
    leg_params, geometry, K_leg, M_leg, m_leg = fe
    seabeds = [seabed.SeabedParams.from_config(cfg, leg_index=k) for k in range(cfg.n_legs)]
    machine = MachineParameters.from_config(cfg)
    hc, sea = cfg.hull, cfg.sea
    m_legs = cfg.n_legs * m_leg
    z_h = hull_model.z_hull(sea.water_depth, hc.height, hc.mass, m_legs, sea.water_density, hc.length, hc.width)
    legs = tuple(_leg_instance(cfg, fe, _placed(geometry, x, y), z_h, seabeds[k])
                 for k, (x, y) in enumerate(zip(cfg.vessel.leg_x, cfg.vessel.leg_y)))
    check_bem_resources(cfg, m_legs, cache_dir=bem_cache_dir)

    hull = hull_model.build_hull_model(cfg, m_legs, cache_dir=bem_cache_dir)
    if hull.z_hull != z_h:
        raise RuntimeError(f"hull centroid {hull.z_hull!r} m differs from the jack house's {z_h!r} m")
    if cfg.leg.geometric_stiffness != "none":
        # the hull carries every leg's weight where it acts (hull.hanging_leg_restoring)
        restoring = sum(_leg_weight_restoring(cfg.leg.geometric_stiffness, lg.f_leg_static, lg.geometry,
                                              lg.house, hull) for lg in legs)
        hull = replace(hull, leg_restoring=restoring)

    # eigen-analysis of the held leg (docs/theory/leg.md; leg 0, the legs are alike) and Rayleigh
    # damping (eq. 2.12-2.14)
    l0 = legs[0]
    n_modes = max(N_REPORTED_MODES, 12)
    modes_all = _eigen_analysis(l0.K_leg, l0.M_leg, l0.K_interface, l0.geometry, n_modes)
    omega_1, omega_2 = leg.first_two_distinct_frequencies(modes_all.omega)
    zeta = sim.structural_damping_ratio
    a0, a1 = leg.rayleigh_coefficients(omega_1, omega_2, zeta) if zeta > 0 else (0.0, 0.0)
    modes = leg.Modes(frequency_hz=modes_all.frequency_hz[:N_REPORTED_MODES],
                      omega=modes_all.omega[:N_REPORTED_MODES],
                      shapes=modes_all.shapes[:, :N_REPORTED_MODES],
                      descriptions=modes_all.descriptions[:N_REPORTED_MODES],
                      kinds=modes_all.kinds[:N_REPORTED_MODES])
    own = {f: getattr(l0, f) for f in LegInstance.__dataclass_fields__}
    drives = drive_plant(cfg)
    return Model(cfg=cfg, a0=a0, a1=a1, hull=hull, modes=modes, machine=machine,
                 leg_instances=legs if len(legs) > 1 else (), drives=drives, **run_parts(cfg, drives), **own)


def static_model_inputs(cfg: Config):
    """The part of a config the static model depends on (not the wave height/phase/ramp,
    the run, output, control and inverter settings, nor the leg the results detail)."""
    sim = cfg.simulation
    return (cfg.leg, cfg.jacking, cfg.guides, cfg.seabed, cfg.machine, cfg.hull,
            replace(cfg.sea, wave_height=0.0, wave_phase=0.0), replace(cfg.vessel, detail_leg=0),
            (sim.use_consistent_mass_method, sim.allow_rotary_inertia, sim.allow_shear,
             sim.structural_damping_ratio))


def drive_plant(cfg: Config) -> DrivePlant:
    """What the controller of ``cfg`` drives (`DrivePlant`): the machines' circuit and data
    sheet, the pinion array of every leg, the gear, the pinion's inertia and the legs' steel
    mass (``[machine]``, ``[jacking]``, ``[leg]``, ``[vessel]``); cheap (no FE model)."""
    jp = jacking.JackingParameters.from_config(cfg)
    n_legs = cfg.n_legs
    return DrivePlant(machine=MachineParameters.from_config(cfg), sheet=DataSheet.from_config(cfg.machine),
                      n_chords=jacking.N_CHORDS * n_legs, n_levels=jp.n_levels, gear_ratio=jp.n_gear,
                      r_pinion=jp.r_pinion, J_pinion=float(cfg.jacking.pinion_inertia),
                      m_legs=n_legs * leg.leg_mass(leg.LegParameters.from_config(cfg)),
                      leg_xy=tuple((float(x), float(y)) for x, y in zip(cfg.vessel.leg_x, cfg.vessel.leg_y)))


def run_parts(cfg: Config, drives: DrivePlant) -> dict:
    """The run's part of a `Model` from ``cfg``: ``control`` (`ControlParameters`) and
    ``dc_link`` (``[inverter] dcLink = chopper``, else None) for the machines of ``drives``
    (the model's `drive_plant`)."""
    dc_link = (dclink.parameters_from_config(cfg.inverter, drives.n_machines, cfg.machine.rated_power,
                                             cfg.machine.efficiency)
               if cfg.inverter.dc_link == "chopper" else None)
    return {"control": ControlParameters.from_config(cfg), "dc_link": dc_link}


def check_model(cfg: Config) -> None:
    """The checks `build_model` makes before the hull BEM, without the BEM (≈ 0.1 s): the
    leg, every leg's seabed curves against ``[leg]``/``[seabed]``, the machine data sheet,
    every leg's jack house and hanging state, the BEM's size.  Raises `InputError` as
    `build_model` would; a study runs it on every case before the first one starts."""
    fe = _leg_fe(cfg)
    geometry, m_leg = fe[1], fe[4]
    seabeds = [seabed.SeabedParams.from_config(cfg, leg_index=k) for k in range(cfg.n_legs)]
    MachineParameters.from_config(cfg)
    hc, sea = cfg.hull, cfg.sea
    m_legs = cfg.n_legs * m_leg
    z_h = hull_model.z_hull(sea.water_depth, hc.height, hc.mass, m_legs, sea.water_density, hc.length, hc.width)
    for k, (x, y) in enumerate(zip(cfg.vessel.leg_x, cfg.vessel.leg_y)):
        _leg_instance(cfg, fe, _placed(geometry, x, y), z_h, seabeds[k])
    check_bem_resources(cfg, m_legs)


def _placed(geometry: leg.LegGeometry, x: float, y: float) -> leg.LegGeometry:
    """The leg's reference geometry with its axis at (x, y) on the hull [m] (the FE
    matrices do not change with a translation)."""
    if x == 0.0 and y == 0.0:
        return geometry
    return replace(geometry, nodes=geometry.nodes + np.array([float(x), float(y), 0.0]))


def _leg_instance(cfg: Config, fe, geometry: leg.LegGeometry, z_h: float, seabed_params) -> LegInstance:
    """One leg (its FE model ``fe`` of `_leg_fe`, placed as ``geometry``) in its jack
    house with the hull centroid at ``z_h`` [m], hanging in its pinions, on its soil."""
    leg_params, _, K_leg, M_leg, m_leg = fe
    g_acc = cfg.sea.gravity
    jp, gp, house, K_interface = _jack_house(cfg, geometry, K_leg, m_leg, z_h)
    f_static = leg.gravity_load(M_leg, g_acc)
    if leg_params.buoyancy != "none":
        f_static = f_static + leg.buoyancy_load(leg_params, geometry, cfg.sea.water_depth,
                                                cfg.sea.water_density, g_acc)
    # hydrodynamics (salacia/leg/hydro.py): the wetted members' and the spudcan's
    # added mass join the leg's mass matrix, so the modes and the basis include them; the
    # weight above is the steel's alone
    hydro = leg_hydro.LegHydroParameters.from_config(cfg)
    morison, spud_hydro, M_added = _leg_hydrodynamics(leg_params, geometry, hydro, house)
    if M_added is not None:
        M_leg = (M_leg + M_added).tocsr()

    chord_node_z = geometry.nodes[geometry.chord_nodes, 2]
    interface_arrays = jacking.interface_arrays(jp, gp, house, geometry.chord_nodes, chord_node_z)

    hanging = _hanging_state(cfg, K_leg, f_static, geometry, jp, gp, house)
    # gravity's geometric stiffness: the P-delta K_G of the hanging state's
    # axial forces joins K_leg (the modes, the basis and the equilibrium include it)
    K_geometric = None
    if cfg.leg.geometric_stiffness == "axial_preload":
        K_geometric = _gravity_geometric_stiffness(leg_params, geometry, hanging)
        K_leg = (K_leg + K_geometric).tocsr()
        hanging = _hanging_state(cfg, K_leg, f_static, geometry, jp, gp, house)
    sections = leg.element_sections(leg_params, geometry)
    return LegInstance(leg_params=leg_params, geometry=geometry, K_leg=K_leg, M_leg=M_leg, f_leg_static=f_static,
                       m_leg=m_leg, jacking_params=jp, guide_params=gp, house=house,
                       interface_arrays=interface_arrays, K_interface=K_interface, seabed_params=seabed_params,
                       hanging=hanging, ea_element=sections.E * sections.A, K_geometric=K_geometric,
                       M_added=M_added, hydro=hydro, morison=morison, spudcan_hydro=spud_hydro,
                       rigid_body_damping=cfg.leg.rigid_body_rayleigh_damping)


def _hanging_state(cfg: Config, K_leg, f_static, geometry: leg.LegGeometry, jp, gp,
                   house) -> jack_house_linear.HangingState:
    """The leg hanging in its pinions at t = 0 (`jack_house_linear.static_hanging_state`) on stiffness ``K_leg``."""
    chord_node_z = geometry.nodes[geometry.chord_nodes, 2]
    try:
        hanging = jack_house_linear.static_hanging_state(K_leg, f_static, geometry.nodes, jp, house,
                                               geometry.chord_nodes, chord_node_z,
                                               reference_node=geometry.spudcan_node)
        if gp.clearance == 0.0:
            # guides in contact without clearance: their springs take part in the hanging
            # equilibrium (the chords' radial pinch and the truss' gravity twist), linear at
            # the guide contact points of the hanging pinion angles
            _, N_g = jack_house_linear.contact_rows(jp, house, geometry.chord_nodes, chord_node_z, geometry.n_nodes,
                                          theta_p=hanging.theta_pinion)
            hanging = jack_house_linear.static_hanging_state(K_leg + gp.k_guide * (N_g.T @ N_g), f_static, geometry.nodes,
                                                   jp, house, geometry.chord_nodes, chord_node_z,
                                                   reference_node=geometry.spudcan_node, constrained_modes=(2,))
    except jacking.JackHouseError as exc:
        # contacts within millimetres of a chord end: the hanging leg's stretch takes them off
        raise InputError([("jacking", "levelHeights", ", ".join(f"{v:g}" for v in cfg.jacking.level_heights),
                            f"the hanging leg's contacts leave the rack: {exc}")]) from None
    return hanging


def _leg_hydrodynamics(leg_params, geometry: leg.LegGeometry, hydro, house):
    """``(morison, spudcan_hydro, M_added)`` of `salacia.leg.hydro` (all None when
    ``hydrodynamics = none``): the Morison elements wetted below ``min(d, z_keel)`` (the leg
    passes through the hull's leg well, sheltered above the keel), their added mass and the
    spudcan's (at its initial gap, with the trapped water of a flooded spudcan)."""
    if not hydro.on:
        return None, None, None
    z_top = min(hydro.depth, float(house.z_keel))
    morison = leg_hydro.morison_elements(leg_params, geometry, hydro, z_top)
    M_added = leg_hydro.member_added_mass_matrix(geometry, morison, hydro.rho)
    spud = None
    if hydro.spudcan != "none":
        spud = leg_hydro.spudcan_hydro(leg_params, hydro)
        M_added = (M_added + leg_hydro.spudcan_added_mass_matrix(geometry, spud)).tocsr()
    return morison, spud, M_added


def _gravity_geometric_stiffness(leg_params, geometry: leg.LegGeometry, hanging):
    """K_G (`leg.geometric_stiffness_matrix`) of the axial forces of the hanging state."""
    s = leg.element_sections(leg_params, geometry)
    N = leg.axial_force_kernel(hanging.leg_q.ravel(), geometry.nodes, geometry.elements, s.E * s.A)
    return leg.geometric_stiffness_matrix(geometry.nodes, geometry.elements, N, s.A, s.I_y + s.I_z)


def _leg_weight_restoring(kind: str, f_static, geometry: leg.LegGeometry, house, hull):
    """`hull.hanging_leg_restoring` of the leg's weight W (−Σ f_z): at its centre of gravity
    (``pendulum``, a rigid leg) or at the pinions (``axial_preload``, the leg's K_G holds
    W (z_P − z_G)); the hull rotates about its node."""
    fz = np.asarray(f_static).reshape(-1, 6)[:, 2]
    weight = -float(np.sum(fz))
    z_load = float(np.sum(fz * geometry.nodes[:, 2]) / np.sum(fz)) if kind == "pendulum" else \
        float(np.mean(house.pinion_z0))
    return hull_model.hanging_leg_restoring(weight, float(hull.rotation_centre[2]), z_load)


# --------------------------------------------------------------------------- leg modes alone


def leg_modes(cfg: Config, n_modes: int = 6, held: bool = True):
    """Lowest modes of the configured leg held by the jack house, hull fixed (docs/theory/leg.md).

    The steps of `build_model` (`_leg_fe`, `_jack_house`, `_eigen_analysis`) without the
    hull's BEM: the hull sits at its hydrostatic height (eq. 5.2, `hull.z_hull`).
    ``held=False``: the free leg (its six rigid-body modes come first).  Returns
    ``(modes, geometry, leg_params)``.
    """
    leg_params, geometry, K_leg, M_leg, m_leg = _leg_fe(cfg)
    K_interface = None
    if held:
        hc, sea = cfg.hull, cfg.sea
        z_hull = hull_model.z_hull(sea.water_depth, hc.height, hc.mass, cfg.n_legs * m_leg, sea.water_density,
                                   hc.length, hc.width)
        *_, K_interface = _jack_house(cfg, geometry, K_leg, m_leg, z_hull)
    modes = _eigen_analysis(K_leg, M_leg, K_interface, geometry, n_modes)
    return modes, geometry, leg_params


def modes_table(modes: leg.Modes) -> str:
    """Markdown table: mode number, frequency [Hz], kind, description."""
    lines = ["| mode | f [Hz] | kind | description |", "|---:|---:|---|---|"]
    for i, (f, kind, text) in enumerate(zip(modes.frequency_hz, modes.kinds, modes.descriptions)):
        lines.append(f"| {i + 1} | {f:.4f} | {kind} | {text} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    """``python -m salacia.geometrybuilder modes [--config config.ini] [--n-modes 6] [--free]``: print the mode table."""
    import argparse
    import sys

    parser = argparse.ArgumentParser(prog="python -m salacia.geometrybuilder",
                                     description="Eigen-analysis of the leg (thesis Figure 5.6).")
    sub = parser.add_subparsers(dest="command", required=True)
    p_modes = sub.add_parser("modes", help="lowest modes of the leg held by the jack house (hull fixed)")
    p_modes.add_argument("--config", default="config.ini", help="configuration file")
    p_modes.add_argument("--n-modes", type=int, default=6, help="number of modes (1 .. the leg's DOFs - 1)")
    p_modes.add_argument("--free", action="store_true", help="free leg (no jack house)")
    args = parser.parse_args(argv)
    try:
        cfg = load_config(args.config)
        check_inputs(cfg, source=args.config)
        # eigsh finds at most n_dof - 1 modes of the n_dof-DOF leg (cheap: no eigen-analysis yet)
        n_dof = _leg_fe(cfg)[2].shape[0]
        if not 1 <= args.n_modes <= n_dof - 1:
            print(f"error: --n-modes {args.n_modes}: allowed 1 .. {n_dof - 1} (the leg of {args.config} "
                  f"has {n_dof} DOFs)", file=sys.stderr)
            return 2
        modes, _, _ = leg_modes(cfg, n_modes=args.n_modes, held=not args.free)
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(modes_table(modes))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
