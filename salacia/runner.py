"""A run on disk: run folder, run.log, streamed results.nc, progress bar, summary.json.

`run_simulation` wraps a `salacia.triton.Simulation` with everything a run leaves behind
(docs/user-guide/outputs.md): ``output/<run-id>/config.ini`` (as run), ``run.log``, ``results.nc``
(streamed at the output rate, readable after a kill), ``summary.json`` (the metrics an
engineer checks first, `summarise`).

Order: the run checks (`salacia.geometrybuilder.check_run`) and the run folder's
availability first, then the model build, and only then the run folder, so that bad
input (a `InputError`, wherever it is found) and an interrupt during the build leave
nothing behind.  Ctrl-C / SIGTERM (`salacia.io.interrupts`), a diverging integration, a
drive trip (`salacia.drives.protection`) and a failed write (disk full) stop the run cleanly:
results.nc stays readable up to its last flush and ``summary.json`` says why it is
incomplete.  `RunResult.exit_code` is solver.py's exit status.
"""

from __future__ import annotations

import functools
import logging
import logging.handlers
import math
import os
import shutil
import sys
import time as _time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from salacia.drives import energy as drive_energy
from salacia.hull import model as hull
from salacia.jackhouse import contacts as jacking
from salacia.leg import truss as leg
from salacia.drives import machine
from salacia.post import metrics
from salacia.io import progress as feedback
from salacia import triton
from salacia.drives import protection
from salacia.config import Config
from salacia.extremes import WORK_GEAR_FRICTION, WORK_SHAFT_LOSS, summary_values
from salacia.geometrybuilder import build_model, check_run
from salacia.plant import RunOptions
from salacia.io.interrupts import Interrupted, SignalGuard, exit_status
from salacia.io.results import (RUN_SERIES, OutputWriteError, run_series, ResultsWriter, RunFolderError, check_run_dir,
                             new_run_dir, release_space, reserve_space, write_json_atomic)
from salacia.sea.waves import sea_state_description
from salacia.triton import DriveTrip, Simulation, SimulationError, StopRequested

log = logging.getLogger(__name__)

__all__ = ["run_simulation", "RunResult", "summarise", "SummaryAccumulator", "Interrupted", "RunFolderError",
           "check_run_path", "EXIT_COMPLETE", "EXIT_BAD_INPUT", "EXIT_STOPPED", "EXIT_OUTPUT"]

#: exit status of solver.py (README): the run completed; bad input (config, curve files,
#: geometry, BEM size, run folder) and nothing written; the integration diverged or a drive
#: protection tripped; the output could not be written (disk full); signals: 128 + signum
#: (130 SIGINT, 143 SIGTERM)
EXIT_COMPLETE, EXIT_BAD_INPUT, EXIT_STOPPED, EXIT_OUTPUT = 0, 2, 3, 4

#: bytes held in the run folder for the summary of a run stopped by a full disk
SUMMARY_RESERVE_BYTES = 65536
_RESERVE_NAME = ".summary-reserve"
#: bytes the longest file name in a run folder adds to its path (``/`` and, e.g., a
#: temporary ``summary.json.<random>.tmp``), with room to spare
_RUN_FILE_NAME_BYTES = 64
#: limits where ``os.pathconf`` cannot tell (POSIX systems without it, Windows): bytes of
#: one file name (NAME_MAX) and of a path (PATH_MAX) on Linux
_NAME_MAX_DEFAULT, _PATH_MAX_DEFAULT = 255, 4096


def _path_limit(folder: Path, name: str, default: int) -> int:
    try:
        limit = os.pathconf(folder, name)
    except (AttributeError, ValueError, OSError):  # no pathconf, unknown name, not supported
        return default
    return default if limit is None or limit <= 0 else int(limit)


def _exists(path: Path) -> bool:
    try:
        return path.exists()
    except OSError:  # e.g. its name too long (ENAMETOOLONG): not there
        return False


def _shown(text: str, n_chars: int = 40) -> str:
    return repr(text) if len(text) <= n_chars else f"{text[:n_chars]!r}... ({len(text)} characters)"


def check_run_path(output_dir, run_id: str | None = None) -> None:
    """Raise `RunFolderError` if the run folder ``output_dir/<run-id>/`` cannot be named on
    its file system: a run id, or a folder of ``output_dir`` still to be created, longer
    than a file name may be (NAME_MAX bytes, 255 on Linux's file systems), or the folder's
    path with its files longer than a path may be (PATH_MAX bytes, 4096); both from
    ``os.pathconf`` of the nearest existing folder where available.  Before the model is
    built, so that such a name costs no build.  Default run id (None): seconds since 1970."""
    output_dir = Path(output_dir)
    probe = output_dir
    missing = []  # the folders of output_dir to be created, outermost last
    while not _exists(probe) and probe.parent != probe:
        missing.append(probe.name)
        probe = probe.parent
    if not probe.is_dir():
        return  # not a folder: `check_run_dir` says so
    name_max = _path_limit(probe, "PC_NAME_MAX", _NAME_MAX_DEFAULT)
    path_max = _path_limit(probe, "PC_PATH_MAX", _PATH_MAX_DEFAULT)
    names = [("--run-id", run_id)] if run_id is not None else []
    names += [(f"output folder {_shown(str(output_dir))}: folder", m) for m in reversed(missing)]
    for what, name in names:
        n_bytes = len(os.fsencode(name))
        if n_bytes > name_max:
            raise RunFolderError(f"{what} {_shown(name)} is {n_bytes} bytes long; a file name on the file "
                                 f"system of {probe} may have at most {name_max} bytes")
    run_dir = output_dir / (run_id if run_id is not None else str(int(_time.time())) + "-9999")
    n_bytes = len(os.fsencode(str(run_dir))) + _RUN_FILE_NAME_BYTES
    if n_bytes > path_max:
        raise RunFolderError(f"run folder {_shown(str(run_dir))}: its files' paths would be up to {n_bytes} "
                             f"bytes long; a path on the file system of {probe} may have at most {path_max}")


@dataclass
class RunResult:
    """What `run_simulation` returns.

    ``outcome``: completed | interrupted | diverged | tripped | output_failed;
    ``signum`` the signal of an interrupted run; ``trip`` the `protection.Trip` of a
    tripped one.
    """

    run_id: str
    run_dir: Path
    complete: bool
    stop_reason: str
    t_end: float
    wall_time: float
    summary: dict = field(default_factory=dict)
    outcome: str = "completed"
    signum: int | None = None
    trip: object = None

    @property
    def exit_code(self) -> int:
        """solver.py's exit status of this run (`EXIT_COMPLETE` ..., 128 + signum)."""
        if self.outcome == "interrupted" and self.signum is not None:
            return exit_status(self.signum)
        return {"completed": EXIT_COMPLETE, "diverged": EXIT_STOPPED, "tripped": EXIT_STOPPED,
                "output_failed": EXIT_OUTPUT}.get(self.outcome, EXIT_STOPPED)


class _RunLogHandler(logging.FileHandler):
    """run.log; a write that fails (disk full) is said once on stderr, not as a traceback
    per log line."""

    failed = False

    def handleError(self, record):
        if not self.failed:
            self.failed = True
            exc = sys.exc_info()[1]
            try:
                sys.stderr.write(f"run.log: cannot write ({exc}); later log lines are lost\n")
            except Exception:  # noqa: BLE001 - nothing more can be said
                pass


class SummaryAccumulator:
    """Keeps the few output series the summary needs (output rate, small).

    The series of `KEYS` (and ``rack_displacement``) are kept whole for `summarise`; the
    per-element chord forces and the contact-state transitions, large or only available
    in the state, are reduced on the fly.
    """

    KEYS = ("penetration", "seabed_force", "seabed_moment", "chord_axial_force", "pinion_force",
            "leg_moment_jacking", "leg_moment_guides", "machine_torque", "leg_speed_setpoint",
            "rotor_speed", "hull_translation", "hull_rotation", "rack_displacement", "leg_load",
            "leg_seabed_force", "leg_penetration", "leg_rack_phase", "wave_elevation")

    def __init__(self):
        self.t = []
        self.data = {k: [] for k in self.KEYS}
        self.q2_max = 0.0
        self.el_max = -math.inf
        self.el_min = math.inf
        self.contact_losses = 0
        self._cs_prev = None
        self.energy = drive_energy.new_books()

    def add(self, t, out, p_cr, chord_elements, rack_displacement=None):
        """One output instant; ``rack_displacement`` (3,) m defaults to ``out["rack_displacement"]``."""
        self.t.append(t)
        for k in self.KEYS:
            value = rack_displacement if k == "rack_displacement" and rack_displacement is not None else out[k]
            self.data[k].append(np.array(value, dtype=float))
        n_chord = out["element_axial_force"][chord_elements]
        self.el_max = max(self.el_max, float(np.max(n_chord)))
        self.el_min = min(self.el_min, float(np.min(n_chord)))
        self.q2_max = max(self.q2_max, float(np.max(np.maximum(-n_chord, 0.0)) / p_cr))
        cs = out["_contact_state"]
        if self._cs_prev is not None:
            losses, _ = jacking.count_contact_transitions(self._cs_prev, cs)
            self.contact_losses += int(np.sum(losses))
        self._cs_prev = cs
        self.energy = out["_energy"]

    def arrays(self):
        return np.array(self.t), {k: np.array(v) for k, v in self.data.items()}


def _finite_or_none(value: float):
    return value if np.isfinite(value) else None


def summarise(acc: SummaryAccumulator, model, cfg: Config, complete: bool, stop_reason: str,
              wall_time: float, extremes=None) -> dict:
    """summary.json (docs/user-guide/outputs.md): SI units, null where a quantity did not occur.

    The derived quantities are those of `salacia.post.metrics`, which the figures use too.
    ``extremes``: the run's `salacia.extremes.Extremes`, tracked at every accepted step;
    its peaks and counts (each with its time, ``<key>_at_s``) replace the ones of the
    output samples, which are lower bounds (the sampled values remain in results.nc).
    """
    t, d = acc.arrays()
    out = {"complete": bool(complete), "stop_reason": stop_reason,
           "t_end_s": float(t[-1]) if t.size else 0.0, "wall_time_s": wall_time,
           "simulated_per_wall": (float(t[-1]) / wall_time) if t.size and wall_time > 0 else None}
    if t.size == 0:
        return out
    pen = d["penetration"]
    contact = pen > 0.0
    n_impacts = metrics.impact_count(contact)
    out["first_impact_time_s"] = metrics.first_impact_time(t, contact)
    out["impact_count"] = n_impacts
    out["settlement_time_s"] = metrics.settlement_time(t, contact, complete)
    out["max_penetration_m"] = float(np.max(pen))
    sf, sm = d["seabed_force"], d["seabed_moment"]
    out["peak_seabed_vertical_N"] = float(np.max(sf[:, 2])) if n_impacts else None
    out["peak_seabed_horizontal_N"] = float(np.max(np.hypot(sf[:, 0], sf[:, 1]))) if n_impacts else None
    out["peak_seabed_moment_Nm"] = float(np.max(np.hypot(sm[:, 0], sm[:, 1]))) if n_impacts else None
    out["peak_chord_tension_N"] = acc.el_max if acc.el_max > 0 else None
    out["peak_chord_compression_N"] = -acc.el_min if acc.el_min < 0 else None
    out["q2_max"] = acc.q2_max
    F = d["pinion_force"]
    out["peak_pinion_force_N"] = float(np.max(np.abs(F)))
    out["pinion_contact_losses"] = acc.contact_losses
    out["load_sharing_spread"] = metrics.peak_load_sharing_spread(
        F, metrics.load_sharing_floor(model.hanging.F_pinion))
    out["rack_phase_difference_max_m"] = float(np.max(metrics.rack_phase_difference(d["rack_displacement"])))
    m_j, m_g = d["leg_moment_jacking"], d["leg_moment_guides"]
    out["beta_observed"] = _finite_or_none(metrics.beta_observed(m_j, m_g))
    m_t = m_j + m_g
    out["peak_leg_moment_roll_Nm"] = float(np.max(np.abs(m_t[:, 0])))
    out["peak_leg_moment_pitch_Nm"] = float(np.max(np.abs(m_t[:, 1])))
    tau = d["machine_torque"]
    out["peak_machine_torque_Nm"] = float(np.max(np.abs(tau)))
    mp = model.machine
    _, tau_max = machine.breakdown(mp, cfg.machine.rated_voltage, cfg.machine.rated_frequency)
    out["peak_torque_over_breakdown"] = out["peak_machine_torque_Nm"] / tau_max
    jp = model.jacking_params
    v_leg = metrics.leg_speed(d["rotor_speed"], jp.r_pinion, jp.n_gear)
    out["leg_speed_rms_error_m_s"] = metrics.rms_error(v_leg, d["leg_speed_setpoint"])
    work = extremes.work.sum(axis=0) if extremes is not None else np.zeros(2)
    out.update(drive_energy.balance(acc.energy, gear_friction=work[WORK_GEAR_FRICTION],
                                    shaft_loss=work[WORK_SHAFT_LOSS]))
    heave = d["hull_translation"][:, 2]
    period = cfg.sea.wave_period if cfg.sea.model == "regular" else cfg.sea.peak_period
    out["hull_heave_initial_amplitude_m"] = metrics.window_amplitude(t, heave, t[0], t[0] + period)
    out["hull_heave_final_amplitude_m"] = metrics.window_amplitude(t, heave, t[-1] - period, t[-1])
    out["hull_lift_m"] = metrics.window_mean(t, heave, t[-1] - period, t[-1])
    k_detail = cfg.vessel.detail_leg
    if extremes is not None:
        exact = summary_values(extremes, k_detail, p_cr=leg.chord_buckling_load(model.leg_params),
                               complete=complete, tau_breakdown=tau_max)
        out.update({k: v for k, v in exact.items() if k != "peak_machine_torque_Nm" or v is not None})
        out["peak_torque_over_breakdown"] = out["peak_machine_torque_Nm"] / tau_max
        # each peak's time right after it
        ordered = {}
        for k, v in out.items():
            if not k.endswith("_at_s"):
                ordered[k] = v
                if f"{k}_at_s" in out:
                    ordered[f"{k}_at_s"] = out[f"{k}_at_s"]
        out = ordered
    if model.n_legs > 1:
        out.update(_vessel_summary(t, d, model, extremes, complete, tau_max))
    out["sea"] = sea_state_description(cfg, t, d["wave_elevation"])
    return out


#: per-leg keys of summary.json's ``legs`` (from the exact tracker, `extremes.summary_values`)
_LEG_KEYS = ("first_impact_time_s", "impact_count", "settlement_time_s", "bearing_episode_count",
             "last_bearing_start_s", "max_penetration_m",
             "peak_seabed_vertical_N", "peak_seabed_horizontal_N", "peak_seabed_moment_Nm", "peak_impact_velocity_m_s",
             "peak_chord_tension_N",
             "peak_chord_compression_N", "q2_max", "peak_pinion_force_N", "pinion_contact_losses",
             "peak_leg_moment_roll_Nm", "peak_leg_moment_pitch_Nm")


def _vessel_summary(t, d, model, extremes, complete: bool, tau_max: float) -> dict:
    """summary.json's vessel part: ``legs`` (one entry per leg: position, the
    exact peaks and counts, sampled rack phase and final load), which leg touched the
    seabed first, the leg-load unbalance and the hull's inclination (output samples)."""
    p_cr = leg.chord_buckling_load(model.leg_params)
    legs_out = []
    for k, lm in enumerate(model.legs):
        entry = {"position_m": [float(v) for v in lm.axis_xy]}
        if extremes is not None:
            exact = summary_values(extremes, k, p_cr=p_cr, complete=complete, tau_breakdown=tau_max)
            for key in _LEG_KEYS:
                entry[key] = exact[key]
                if f"{key}_at_s" in exact:
                    entry[f"{key}_at_s"] = exact[f"{key}_at_s"]
        entry["rack_phase_difference_max_m"] = float(np.max(d["leg_rack_phase"][:, k]))
        entry["leg_load_final_N"] = float(d["leg_load"][-1, k])
        entry["seabed_force_final_N"] = float(d["leg_seabed_force"][-1, k])
        legs_out.append(entry)
    first = [e.get("first_impact_time_s") for e in legs_out]
    touched = [(v, k) for k, v in enumerate(first) if v is not None]
    load = d["leg_load"]
    mean = np.mean(np.abs(load), axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        unbalance = np.where(mean > 0.0, (np.max(load, axis=1) - np.min(load, axis=1)) / mean, 0.0)
    roll, pitch = d["hull_rotation"][:, 0], d["hull_rotation"][:, 1]
    incl = np.hypot(roll, pitch)
    return {"n_legs": model.n_legs, "first_touchdown_leg": min(touched)[1] if touched else None,
            "leg_load_unbalance_max": float(np.max(unbalance)),
            "leg_load_unbalance_max_at_s": float(t[int(np.argmax(unbalance))]),
            "hull_inclination_max_rad": float(np.max(incl)),
            "hull_inclination_max_rad_at_s": float(t[int(np.argmax(incl))]),
            "hull_inclination_final_rad": float(incl[-1]),
            "legs": legs_out}


@functools.lru_cache(maxsize=4)
def _radiation_fit_data(hull_model) -> tuple[dict, dict]:
    """results.nc's record of the Cummins fit (coords, static data): per retained pair the
    BEM's K(t) and B(w) and the realisation's, each over the BEM's max|.| (so that one
    variable holds the pairs of different units), on 0..t_max and the BEM grid.  Cached:
    `_coords` and `_static_data` both ask for it."""
    from salacia.hull import radiation

    rad = hull_model.radiation
    sw = hull_model.sweep
    w, b_w = sw["omega"].values, sw["radiation_damping"].values
    t = np.linspace(0.0, rad.t_max, 241)
    k_bem = radiation.retardation_functions(w, 0.5 * (b_w + b_w.transpose(0, 2, 1)), t, tail_exponent="local")
    k_fit, b_fit = rad.kernel(t), rad.damping(w)
    names = [hull.DOF_NAMES[i] if i == j else f"{hull.DOF_NAMES[i]}-{hull.DOF_NAMES[j]}" for i, j in rad.pairs]
    rows = [(i, j) for i, j in rad.pairs]

    def norm(a, ref):
        return np.array([a[:, i, j] / max(np.abs(ref[:, i, j]).max(), 1e-300) for i, j in rows])

    b_sym = 0.5 * (b_w + b_w.transpose(0, 2, 1))
    coords = {"radiation_pair": np.array(names)}
    static = {
        "radiation_time": (("radiation_lag",), t, "s", "time lag of the retardation functions K(t)"),
        "radiation_frequency": (("radiation_omega",), w, "rad/s", "BEM frequencies of the Cummins sweep"),
        "radiation_kernel_bem": (("radiation_pair", "radiation_lag"), norm(k_bem, k_bem), "1",
                                 "K(t) from the BEM damping (Ogilvie), over its max |K|"),
        "radiation_kernel_fit": (("radiation_pair", "radiation_lag"), norm(k_fit, k_bem), "1",
                                 "K(t) of the state-space realisation, over the BEM's max |K|"),
        "radiation_damping_bem": (("radiation_pair", "radiation_omega"), norm(b_sym, b_sym), "1",
                                  "BEM radiation damping B(w), over its max |B|"),
        "radiation_damping_fit": (("radiation_pair", "radiation_omega"), norm(b_fit, b_sym), "1",
                                  "Re K(iw) of the state-space realisation, over the BEM's max |B|"),
        "radiation_fit_r2": (("radiation_pair", "radiation_quantity"),
                             np.column_stack((rad.r2_kernel, rad.r2_damping)), "1",
                             "R² of the fit: K(t), B(w)"),
    }
    return coords | {"radiation_quantity": np.array(["kernel", "damping"])}, static


def _static_data(sim):
    m = sim.model
    g = sim.ctx.leg.geometry
    shapes = m.modes.shapes.T.reshape(len(m.modes.frequency_hz), g.n_nodes, 6)[:, :, :3]
    norm = np.max(np.abs(shapes), axis=(1, 2), keepdims=True)
    extra = _radiation_fit_data(m.hull)[1] if m.hull.hydrodynamics == "cummins" else {}
    return extra | {
        "node_reference_position": (("node", "xyz"), g.nodes, "m", "leg node position at t = 0"),
        "element_nodes": (("element", "end"), g.elements, "1", "element end nodes"),
        "element_type": (("element",), g.element_type, "1", "0 chord, 1 horizontal, 2 diagonal, 3 spudcan link"),
        "modal_frequency": (("mode",), m.modes.frequency_hz, "Hz", "natural frequency of the leg held by the jack house"),
        "mode_shape": (("mode", "node", "xyz"), shapes / np.where(norm > 0, norm, 1.0), "1", "mode shape (max 1)"),
        "leg_position": (("leg", "direction"), np.array([lg.axis_xy for lg in m.legs]), "m",
                         "leg axis (x, y) on the hull from its centroid"),
        "detail_leg": ((), np.array(sim.ctx.k), "1", "the leg the node, element, pinion and machine series describe"),
        "hull_reference_position": (("xyz",), np.array([0.0, 0.0, float(m.hull.z_hull)]), "m",
                                    "hull centroid at rest, the origin of hull_displacement (eq. 5.2)"),
    }


def _coords(sim):
    m = sim.model
    g = m.geometry
    n_l = m.jacking_params.n_levels
    return {"node": np.arange(g.n_nodes), "xyz": np.array(["x", "y", "z"]),
            "element": np.arange(g.n_elements), "end": np.arange(2), "chord": np.array(["A", "B", "C"]),
            "level": np.arange(n_l), "side": np.arange(2), "machine": np.arange(m.n_pinions),
            "ab": np.array(["alpha", "beta"]), "guide": np.array(["lower", "upper"]),
            "direction": np.array(["x", "y"]), "axis": np.array(["roll", "pitch"]),
            "mode": np.arange(1, len(m.modes.frequency_hz) + 1), "leg": np.arange(m.n_legs),
            **(_radiation_fit_data(m.hull)[0] if m.hull.hydrodynamics == "cummins" else {})}


def run_simulation(cfg: Config, run_id: str | None = None, output_dir=None, progress: bool = True,
                   model=None, options: RunOptions = RunOptions()) -> RunResult:
    """Run ``cfg`` into a new run folder ``output_dir/<run-id>/`` (docs/user-guide/outputs.md).

    ``model``: the built `geometrybuilder.Model` (built here from ``cfg`` if None, BEM from
    ``[hull] bemCacheDir``); ``options``: `plant.RunOptions`.

    Raises, before anything is written: `salacia.config.InputError` (bad input: the run
    checks, the seabed curve files, the jack-house geometry, the BEM's size),
    `RunFolderError` (invalid, too long or existing run id, unusable output folder), `Interrupted`
    (SIGINT/SIGTERM during the build).  Every stop after the run folder exists is a
    `RunResult` (``complete`` False, ``stop_reason``, ``outcome``).
    """
    t_wall0 = _time.perf_counter()
    progress_on = bool(progress)
    check_run(cfg, controlled=not options.brake)
    parent = Path(output_dir or cfg.output.directory)
    check_run_path(parent, run_id)
    check_run_dir(parent, run_id)
    guard = SignalGuard(raising=True, what="during the model build; nothing was written").install()
    root = logging.getLogger()
    old_level = root.level
    if root.level > logging.INFO or root.level == logging.NOTSET:
        root.setLevel(logging.INFO)
    # the build's log lines are kept until run.log exists (no folder before the build is done)
    early = logging.handlers.MemoryHandler(capacity=1_000_000, flushLevel=logging.CRITICAL + 1)
    early.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
    root.addHandler(early)
    handler = None
    try:
        log.info("building the static model")
        if model is None:
            with feedback.console_progress(progress_on):
                model = build_model(cfg, bem_cache_dir=cfg.hull.bem_cache_dir)
        sim = Simulation(model.for_run(cfg), options)
        guard.raising = False  # from here a first signal stops the run within `triton.STOP_POLL_SPAN`
        try:
            run_id, run_dir = new_run_dir(parent, run_id)
        except (FileExistsError, ValueError) as exc:  # taken since check_run_dir, or invalid
            raise RunFolderError(str(exc)) from None
        try:
            (run_dir / "config.ini").write_text(cfg.to_ini())
            handler = _RunLogHandler(run_dir / "run.log")
        except OSError as exc:  # e.g. the disk is full: take the empty folder away again
            shutil.rmtree(run_dir, ignore_errors=True)
            raise OutputWriteError(exc.errno or 0, f"run folder {run_dir}: cannot write in it "
                                                   f"({exc.strerror or exc}); nothing was kept") from None
        handler.setFormatter(early.formatter)
        early.setTarget(handler)
        early.flush()
    except BaseException:
        guard.restore()
        root.setLevel(old_level)
        raise
    finally:
        root.removeHandler(early)
        early.close()
    root.addHandler(handler)
    reserve = run_dir / _RESERVE_NAME
    reserve_space(reserve, SUMMARY_RESERVE_BYTES)

    acc = SummaryAccumulator()
    writer = None
    complete, reason, outcome, trip = False, "not started", "diverged", None
    output_error = None
    last = {}
    bar = None
    try:
        log.info("run %s", run_id)
        log.info("%s", sim.model.describe())
        series = run_series(cfg.leg.hydrodynamics == "morison")
        writer = ResultsWriter(run_dir / "results.nc", _coords(sim), _static_data(sim), series,
                               {"config": cfg.to_ini(), "run_id": run_id, "integrator": sim.integrator,
                                "leg_basis": f"{sim.basis.kind} ({sim.basis.n_x} coordinates)"})
        stream = _OutputStream(writer, acc, sim, cfg.output.flush_interval, last)
        flush = stream.flush
        t_end = cfg.simulation.duration
        kernels_note(progress_on)
        bar, on_progress = _progress_bar(t_end, run_id) if progress_on else (None, None)
        try:
            sim.run(t_end, stream.on_output, should_stop=lambda: guard.reason, progress=on_progress,
                    interruptible=guard.raising_now)
            complete, reason, outcome = True, "completed", "completed"
        except StopRequested as exc:
            reason, outcome = exc.reason, "interrupted"
            log.warning("run stopped: %s", reason)
        except DriveTrip as exc:
            reason, outcome, trip = f"drive trip: {exc}", "tripped", exc.trip
            log.error("%s", reason)
        except SimulationError as exc:
            reason = f"integration failed: {exc}"
            if "out" in last:
                reason += f"; {protection.describe_sample(last['t'], last['out'], sim_limits(sim))}"
            log.error("%s", reason)
        except OSError as exc:
            output_error = exc
        finally:
            if output_error is None:
                try:
                    flush()
                except OSError as exc:
                    output_error = exc
            if output_error is not None:
                complete, outcome = False, "output_failed"
                reason = f"output could not be written: {output_error}"
                log.error("%s", reason)
    except OSError as exc:  # results.nc could not even be created (disk full, folder gone)
        complete, outcome = False, "output_failed"
        reason = f"output could not be written: {exc}"
        log.error("%s", reason)
    except Exception as exc:  # keep what was written, say why, then re-raise
        reason = f"error: {type(exc).__name__}: {exc}"
        log.exception("run failed")
        raise
    finally:
        if bar is not None:
            bar.close()
        wall = _time.perf_counter() - t_wall0
        if writer is not None:
            try:
                writer.close(complete, reason)
            except OSError as exc:
                log.error("results.nc not closed: %s", exc)
        try:
            summary = summarise(acc, sim.model, cfg, complete, reason, wall, sim.extremes)
        except Exception as exc:  # noqa: BLE001 - the run's own status must still be written
            log.exception("summary metrics failed")
            summary = {"complete": complete, "stop_reason": reason, "t_end_s": float(acc.t[-1]) if acc.t else 0.0,
                       "wall_time_s": wall, "summary_error": f"{type(exc).__name__}: {exc}"}
        if trip is not None:
            summary["trip"] = trip.as_dict()
        try:
            write_json_atomic(run_dir / "summary.json", summary, reserve=reserve)
        except OSError as exc:
            sys.stderr.write(f"summary.json could not be written ({exc}); the run: "
                             f"complete = {complete}, {reason}\n")
        release_space(reserve)
        log.info("run %s: %s after %.1f s wall", run_id, reason, wall)
        guard.restore()
        root.removeHandler(handler)
        handler.close()
        root.setLevel(old_level)
    return RunResult(run_id=run_id, run_dir=run_dir, complete=complete, stop_reason=reason,
                     t_end=summary.get("t_end_s", 0.0), wall_time=wall, summary=summary, outcome=outcome,
                     signum=guard.signum if outcome == "interrupted" else None, trip=trip)


class _OutputStream:
    """Buffers the output samples, appends them to results.nc every ``flush_every``
    simulated seconds, and feeds the summary accumulator; ``last`` keeps the latest
    sample (``t``, ``out``) for a failure's diagnosis."""

    def __init__(self, writer: ResultsWriter, acc: SummaryAccumulator, sim, flush_every: float, last: dict):
        self.writer, self.acc, self.last = writer, acc, last
        self.flush_every = flush_every
        self.last_flush = 0.0
        self.buf_t, self.buf = [], {k: [] for k in writer.series}
        self.chord_el = np.flatnonzero(sim.ctx.leg.geometry.element_type == leg.CHORD)
        self.p_cr = sim.ctx.p_cr

    def flush(self) -> None:
        if self.buf_t:
            self.writer.append(np.array(self.buf_t), {k: np.array(v) for k, v in self.buf.items()})
            self.buf_t.clear()
            for v in self.buf.values():
                v.clear()
        self.writer.flush()

    def on_output(self, t, out) -> None:
        self.buf_t.append(t)
        for k, values in self.buf.items():
            values.append(out[k])
        self.acc.add(t, out, self.p_cr, self.chord_el, out["rack_displacement"])
        self.last["t"], self.last["out"] = t, out
        if t - self.last_flush >= self.flush_every:
            self.flush()
            self.last_flush = t


def _progress_bar(t_end: float, run_id: str):
    """A tqdm bar over the simulated time and its callback, which also shows the speed.

    The bar starts at the first callback, after the first compiled call: its clock and ETA
    then leave out the kernels' compilation of a first run (`kernels_note`)."""
    holder = []
    start = []

    def on_progress(t):
        if not holder:
            holder.append(feedback.bar(t_end, f"run {run_id}", "s", show=True, bar_format=(
                "{l_bar}{bar}| {n:.2f}/{total:.1f} s simulated [{elapsed}<{remaining}{postfix}]")))
            start.append((_time.perf_counter(), t))
        bar = holder[0]
        bar.update(t - bar.n)
        dt_wall = _time.perf_counter() - start[0][0]
        if dt_wall > 0:
            bar.set_postfix_str(f"{(t - start[0][1]) / dt_wall:.2f} sim s/wall s", refresh=False)

    class _Bar:  # closes the bar if it was started
        def close(self):
            if holder:
                holder[0].close()

    return _Bar(), on_progress


def kernels_note(show: bool) -> None:
    """Say that the model's kernels are being compiled when numba's cache has none for this
    version of the sources (the first run of a version: minutes, then loaded in seconds)."""
    if not triton.kernels_cached():
        feedback.note("compiling the model's kernels, first run of this version only "
                      "(a few minutes; later runs load them in seconds)", show=show)


#: wall seconds between progress lines when stderr is not a terminal (a log file)


def sim_limits(sim) -> "protection.ProtectionLimits":
    """The protection limits of a `Simulation` (for the diagnosis of a diverged run)."""
    return protection.limits_from_config(sim.cfg, sim.model, sim.layout)
