"""Reading Salacia results and drawing the Chapter 6 figures (docs/development/index.md, docs/user-guide/outputs.md).

A run folder ``output/<run-id>/`` holds ``results.nc`` (docs/architecture.md,
"Results"), ``summary.json`` (docs/user-guide/outputs.md) and ``config.ini``.  `load_run` reads one
into a `Run`; `build_figures` / `make_figures` draw the thesis Chapter 6 figures
(5.6, 6.1-6.14 and the jacking dynamics) of one run or of several runs overlaid;
`salacia.post.animation` writes the 3D animation from a `Run`.  `visualiser.py` and
`animator.py` are thin command lines over these.

Figures are drawn on `matplotlib.figure.Figure` objects with the Agg canvas (no
pyplot state), 6.3 in wide (thesis text width), one quantity per panel, time in s on
x, SI units (with SI prefixes: kN, MN, MN m) in the labels.  A figure whose variables
are missing from a run is skipped with a logged note; a run that did not finish is
drawn up to its last written time, with "incomplete: <stop_reason>" in the title.

Post-processing here is plain NumPy on whole arrays.  Quantities that ``summary.json``
also reports (β, load-sharing spread, rack phase difference, ...) come from
`salacia.post.metrics`, the one definition the summary uses too.  Nothing in this module is
called from the time-integration right-hand side.
"""

from __future__ import annotations

import configparser
import json
import logging
import math
import textwrap
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
import xarray as xr
from matplotlib import cm, colors, rc_context
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from mpl_toolkits.mplot3d.art3d import Line3DCollection

from salacia.leg import truss as leg
from salacia.post import metrics
from salacia.io import results
from salacia.sea import waves as sea

log = logging.getLogger(__name__)

__all__ = [
    "RunNotFoundError", "Run", "find_run", "load_run", "select_time",
    "SUMMARY_KEYS", "summary_table",
    "clarke_to_abc", "chord_node_indices", "spudcan_node_index", "leg_centreline",
    "hull_reference_height", "leg_geometry", "THESIS_WIDTH_IN", "STYLE",
    "FigureSpec", "FIGURES", "build_figures", "make_figures", "FigureReport",
]

THESIS_WIDTH_IN = 6.3  # text width of the thesis (A4, 2.5 cm margins), inch
CHORD_NAMES = ("A", "B", "C")
HULL_DOFS = ("surge", "sway", "heave", "roll", "pitch", "yaw")
STYLE = {"font.size": 9, "axes.labelsize": 9, "axes.titlesize": 9, "legend.fontsize": 7.5,
         "xtick.labelsize": 8, "ytick.labelsize": 8, "axes.grid": True, "grid.alpha": 0.3,
         "lines.linewidth": 1.0, "figure.titlesize": 10}

# docs/user-guide/outputs.md, in its table order
SUMMARY_KEYS = (
    "complete", "stop_reason", "t_end_s", "wall_time_s", "simulated_per_wall",
    "first_impact_time_s", "impact_count", "settlement_time_s",
    "bearing_episode_count", "last_bearing_start_s", "max_penetration_m", "peak_seabed_vertical_N", "peak_seabed_horizontal_N",
    "peak_seabed_moment_Nm", "peak_impact_velocity_m_s", "peak_chord_tension_N", "peak_chord_compression_N", "q2_max",
    "peak_pinion_force_N", "pinion_contact_losses", "load_sharing_spread",
    "rack_phase_difference_max_m", "beta_observed", "peak_leg_moment_roll_Nm",
    "peak_leg_moment_pitch_Nm", "peak_machine_torque_Nm", "peak_torque_over_breakdown",
    "leg_speed_rms_error_m_s", "energy_regenerated_J", "energy_consumed_J",
    "energy_supplied_J", "energy_chopper_J", "energy_copper_loss_J", "energy_shaft_loss_J",
    "energy_gear_friction_J", "peak_dc_link_voltage_V",
    "hull_heave_initial_amplitude_m", "hull_heave_final_amplitude_m", "hull_lift_m",
)


# =========================================================================== reading


class RunNotFoundError(FileNotFoundError):
    """A run id with no readable ``results.nc`` under the output folder."""


@dataclass(frozen=True)
class Run:
    """One run's results, in memory.

    Attributes
    ----------
    run_id : the folder name under the output folder.
    path : the run folder.
    ds : the results (`xarray.Dataset`, loaded; time trimmed to written records).
    summary : ``summary.json`` as a dict (empty when the run left none).
    complete : whether the run reached its duration.
    stop_reason : why it stopped ("duration reached", "killed ...", "unknown").
    config : the config as run (`configparser.ConfigParser` of ``attrs["config"]``).
    hanging_pinion_force : force of each pinion on its rack with the leg hanging in the
        jack house [N]: the mean ``pinion_force`` of the first record (a run starts from
        the static hanging state, every pinion carrying the same share of the weight);
        None without pinion forces.  Kept by `select_time`.
    """

    run_id: str
    path: Path
    ds: xr.Dataset
    summary: dict
    complete: bool
    stop_reason: str
    config: configparser.ConfigParser = field(repr=False)
    hanging_pinion_force: float | None = None

    @property
    def note(self) -> str:
        """``""`` for a complete run, else ``"incomplete: <stop_reason>"``."""
        return "" if self.complete else f"incomplete: {self.stop_reason}"

    @property
    def label(self) -> str:
        """Legend label: the run id, marked when incomplete."""
        return self.run_id if self.complete else f"{self.run_id} (incomplete)"

    def has(self, *names: str) -> bool:
        """Whether every variable in ``names`` is present with some finite data."""
        for name in names:
            if name not in self.ds.variables:
                return False
            values = np.asarray(self.ds[name].values)
            if values.size == 0 or (values.dtype.kind == "f" and not np.isfinite(values).any()):
                return False
        return True

    def value(self, section: str, key: str, default: float) -> float:
        """A number of the config as run (``[section] key``), ``default`` if absent."""
        try:
            text = self.config.get(section, key)
            return float(text.split(",")[0])
        except (configparser.Error, ValueError):
            return float(default)

    def values(self, section: str, key: str, default: Sequence[float]) -> np.ndarray:
        """A comma-separated list of numbers of the config as run."""
        try:
            return np.array([float(v) for v in self.config.get(section, key).split(",")])
        except (configparser.Error, ValueError):
            return np.asarray(default, dtype=float)

    def text(self, section: str, key: str, default: str = "") -> str:
        try:
            return self.config.get(section, key).strip()
        except configparser.Error:
            return default

    @property
    def time(self) -> np.ndarray:
        return np.asarray(self.ds["time"].values, dtype=float)


def find_run(run_id: str, output_dir: str | Path = "output") -> Path:
    """The folder of ``run_id`` under ``output_dir``; `RunNotFoundError` if absent.

    ``run_id`` may also be a path to a run folder.  The message names the id, the folder
    searched and the runs that are there.
    """
    output_dir = Path(output_dir)
    direct = Path(run_id)
    if direct.is_dir() and (direct / "results.nc").is_file() and direct.parent != Path("."):
        return direct
    folder = output_dir / run_id
    if (folder / "results.nc").is_file():
        return folder
    if output_dir.is_dir():
        found = sorted(p.parent.name for p in output_dir.glob("*/results.nc"))
        there = (f"runs there: {', '.join(found[:20])}{' ...' if len(found) > 20 else ''}"
                 if found else "no runs there")
    else:
        there = "that folder does not exist"
    what = "no results.nc in" if folder.is_dir() else "no folder"
    raise RunNotFoundError(f"unknown run id {run_id!r}: {what} {folder} "
                           f"(searched {output_dir.resolve()}; {there})")


def load_run(run_id: str, output_dir: str | Path = "output") -> Run:
    """Read a run folder (results.nc, summary.json, config) into a `Run`.

    Time records that were never written (non-finite times at the end of a killed run)
    are dropped.  A run is complete when ``summary.json`` says so, or, without a
    summary, when ``attrs["complete"]`` is 1.
    """
    folder = find_run(run_id, output_dir)
    try:
        # a damaged file (truncated, time not increasing) comes back up to its last valid
        # sample with attrs["damaged"], or raises ResultsDamagedError (a ValueError)
        with results.open_results(folder / "results.nc") as ds_file:
            ds = ds_file.load()
    except results.ResultsDamagedError as exc:
        raise results.ResultsDamagedError(f"run {run_id!r}: {exc}") from None
    except (OSError, ValueError) as exc:
        raise RunNotFoundError(f"run {run_id!r}: cannot read {folder / 'results.nc'} ({exc}); "
                               "is it still being created?") from None
    summary = {}
    summary_path = folder / "summary.json"
    if summary_path.is_file():
        try:
            summary = json.loads(summary_path.read_text())
        except json.JSONDecodeError as exc:
            log.warning("run %s: summary.json unreadable (%s); ignored", run_id, exc)
    damaged = str(ds.attrs.get("damaged", ""))
    if damaged:
        # the summary describes the run, not the damaged file: never report it complete
        said = summary.get("stop_reason")
        summary = {**summary, "complete": False,
                   "stop_reason": f"{damaged} (the run said: {said})" if said else damaged}
    attrs_complete = bool(int(ds.attrs.get("complete", 0)))
    complete = bool(summary.get("complete", attrs_complete)) if summary else attrs_complete
    reason = summary.get("stop_reason") or str(ds.attrs.get("stop_reason", "")).strip() or "unknown"
    if not complete and reason == results.RUNNING_STOP_REASON.strip():
        t_last = float(ds["time"].values[-1]) if ds.sizes.get("time", 0) else float("nan")
        reason = f"stopped without closing its results (last time written {t_last:.3g} s)"
    parser = configparser.ConfigParser(inline_comment_prefixes=(";", "#"), interpolation=None)
    parser.optionxform = str
    text = ds.attrs.get("config")
    if not text and (folder / "config.ini").is_file():
        text = (folder / "config.ini").read_text()
    try:
        parser.read_string(text or "")
    except configparser.Error as exc:
        log.warning("run %s: config as run unreadable (%s); defaults used for drawing", run_id, exc)
    f_hanging = None
    if "pinion_force" in ds.variables and ds.sizes.get("time", 0):
        f_hanging = float(np.mean(np.asarray(ds["pinion_force"].values[0], dtype=float)))
    return Run(Path(folder).name, Path(folder), ds, summary, complete, str(reason), parser, f_hanging)


def select_time(run: Run, t0: float | None = None, t1: float | None = None) -> Run:
    """The run restricted to ``t0 <= time <= t1`` (either may be None)."""
    if t0 is None and t1 is None:
        return run
    t = run.time
    lo = -np.inf if t0 is None else t0
    hi = np.inf if t1 is None else t1
    if hi < lo:
        raise ValueError(f"--t0 {t0} is after --t1 {t1}")
    mask = (t >= lo) & (t <= hi)
    if not mask.any():
        span = f"{t[0]:g}-{t[-1]:g} s" if t.size else "no times written"
        raise ValueError(f"run {run.run_id!r}: no output between t0 = {t0} and t1 = {t1} s "
                         f"(the run holds {span})")
    return replace(run, ds=run.ds.isel(time=np.flatnonzero(mask)))


def _format_cell(value) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value).replace(",", ";").replace("\n", " ")


def summary_table(runs: Sequence[Run]) -> str:
    """CSV of the summary metrics side by side: one row per key, one column per run.

    Rows follow the table of docs/user-guide/outputs.md, then any further keys in any summary; an empty
    cell is a null (the quantity did not occur) or a key the run did not write.
    """
    summaries = [_flat_legs(run.summary) for run in runs]
    keys = list(SUMMARY_KEYS)
    for flat in summaries:
        keys += [k for k in flat if k not in keys]
    lines = ["metric," + ",".join(run.run_id for run in runs)]
    for key in keys:
        lines.append(key + "," + ",".join(_format_cell(flat.get(key)) for flat in summaries))
    return "\n".join(lines) + "\n"


def _flat_legs(summary: dict) -> dict:
    """A summary with its ``legs`` list (several legs) as rows ``leg<k>.<key>`` and its
    nested records (``sea``, ``trip``) as rows ``<record>.<key>``."""
    flat = {}
    for k, v in summary.items():
        if k == "legs":
            continue
        if isinstance(v, dict):
            flat.update({f"{k}.{key}": value for key, value in v.items()})
        else:
            flat[k] = v
    for k, entry in enumerate(summary.get("legs") or []):
        for key, value in entry.items():
            flat[f"leg{k}.{key}"] = value if not isinstance(value, list) else " ".join(f"{v:g}" for v in value)
    return flat


# =========================================================================== derived


def clarke_to_abc(x_ab: np.ndarray) -> np.ndarray:
    """Phase quantities from αβ: the inverse of the amplitude-invariant Clarke
    transform (eq. 4.2).  ``x_ab`` (..., 2) → (..., 3) [a, b, c]."""
    x_ab = np.asarray(x_ab, dtype=float)
    alpha, beta = x_ab[..., 0], x_ab[..., 1]
    h = 0.5 * math.sqrt(3.0)
    return np.stack([alpha, -0.5 * alpha + h * beta, -0.5 * alpha - h * beta], axis=-1)


def chord_node_indices(ref: np.ndarray) -> list[np.ndarray]:
    """Indices of the nodes of chords A, B, C, each sorted bottom to top.

    Chord nodes are the nodes far from the leg axis (radius > half the largest); each
    goes to the chord whose angle around the axis (docs/architecture.md: 90°, 210°,
    330°) is nearest.  ``ref`` (n_node, 3) m.
    """
    ref = np.asarray(ref, dtype=float)
    xy = ref[:, :2] - ref[:, :2].mean(axis=0)
    radius = np.hypot(xy[:, 0], xy[:, 1])
    is_chord = radius > 0.5 * radius.max()
    angle = np.arctan2(xy[:, 1], xy[:, 0])
    diff = np.angle(np.exp(1j * (angle[:, None] - leg.CHORD_ANGLES[None, :])))
    which = np.argmin(np.abs(diff), axis=1)
    out = []
    for c in range(3):
        idx = np.flatnonzero(is_chord & (which == c))
        out.append(idx[np.argsort(ref[idx, 2], kind="stable")])
    return out


def spudcan_node_index(ref: np.ndarray, element_nodes: np.ndarray | None = None,
                       element_type: np.ndarray | None = None) -> int:
    """The spudcan node: the node shared by the spudcan links (element type 3), else
    the lowest node near the leg axis."""
    if element_nodes is not None and element_type is not None:
        links = np.asarray(element_nodes)[np.asarray(element_type) == 3]
        if links.size:
            nodes, counts = np.unique(links, return_counts=True)
            return int(nodes[np.argmax(counts)])
    ref = np.asarray(ref, dtype=float)
    xy = ref[:, :2] - ref[:, :2].mean(axis=0)
    radius = np.hypot(xy[:, 0], xy[:, 1])
    near = np.flatnonzero(radius <= 0.5 * radius.max()) if radius.max() > 0 else np.arange(len(ref))
    return int(near[np.argmin(ref[near, 2])]) if near.size else int(np.argmin(ref[:, 2]))


def leg_centreline(ref: np.ndarray, disp: np.ndarray, chords: list[np.ndarray]) -> np.ndarray:
    """Position of the leg axis (mean of chords A, B, C) at each chord level.

    ``ref`` (n_node, 3), ``disp`` (n_t, n_node, 3) m → (n_t, n_lev, 3) m.  The chords must
    have the same number of nodes (they share their levels).
    """
    idx = np.stack(chords, axis=0)  # (3, n_lev)
    pos = np.asarray(ref)[None, :, :] + np.asarray(disp)
    return pos[:, idx, :].mean(axis=1)


def hull_reference_height(run: Run) -> float:
    """z of the hull centroid at rest, ``z_hull`` (eq. 5.2), in m: the run's own
    ``hull_reference_position`` (xyz; `salacia.runner` writes it) or ``attrs["z_hull"]``.

    Raises ValueError for a run written before results.nc carried either: the figures do not
    re-derive the model from the config's keys."""
    ds = run.ds
    if "hull_reference_position" in ds.variables:
        return float(np.asarray(ds["hull_reference_position"].values).reshape(-1)[2])
    if "z_hull" in ds.attrs:
        return float(ds.attrs["z_hull"])
    raise ValueError(f"run {run.run_id}: results.nc has no hull_reference_position (written by a version "
                     "before the hull's rest position was stored); run the config again to draw it")


# =========================================================================== figures


@dataclass(frozen=True)
class FigureSpec:
    """One figure: file stem, variables it needs, how many panels, how it is drawn.

    ``per_run``: not overlaid; with several runs one file per run (``<name>_<run-id>``).
    ``available``: extra condition on a run, returning None or the reason to skip.
    """

    name: str
    title: str
    requires: tuple[str, ...]
    draw: Callable[[Figure, Sequence[Run]], None]
    panels: int | Callable[[Sequence[Run]], int] = 1
    per_run: bool = False
    height: float | None = None
    available: Callable[[Run], str | None] | None = None

    def n_panels(self, runs: Sequence[Run]) -> int:
        return self.panels(runs) if callable(self.panels) else self.panels

    def size(self, runs: Sequence[Run]) -> tuple[float, float]:
        if self.height is not None:
            return THESIS_WIDTH_IN, self.height
        return THESIS_WIDTH_IN, max(2.6, 0.75 + 1.75 * self.n_panels(runs))


def _prefix(values: np.ndarray, unit: str) -> tuple[float, str]:
    """SI prefix for force/moment units so tick labels stay short."""
    if unit not in ("N", "N m"):
        return 1.0, unit
    vals = np.asarray(values, dtype=float)
    peak = float(np.nanmax(np.abs(vals))) if vals.size and np.isfinite(vals).any() else 0.0
    if peak >= 1e6:
        return 1e-6, "M" + unit
    if peak >= 1e3:
        return 1e-3, "k" + unit
    return 1.0, unit


def _axes(fig: Figure, n: int, sharey: bool = False):
    axes = fig.subplots(n, 1, sharex=True, sharey=sharey, squeeze=False)[:, 0]
    axes[-1].set_xlabel("time (s)")
    return axes


_LINESTYLES = ("-", "--", ":", "-.")


def _components(ax, runs: Sequence[Run], get: Callable[[Run], np.ndarray],
                names: Sequence[str], ylabel: str, unit: str, legend: bool = True) -> None:
    """Plot components (n_t, n_comp) of every run in one panel.

    One run: a colour per component.  Several: a colour per run and a line style per
    component.
    """
    data = [np.asarray(get(run), dtype=float).reshape(len(run.time), -1) for run in runs]
    factor, unit_p = _prefix(np.concatenate([d.ravel() for d in data]), unit)
    single = len(runs) == 1
    for i, (run, y) in enumerate(zip(runs, data)):
        for j in range(y.shape[1]):
            if single:
                label = names[j] if len(names) > 1 else None
                ax.plot(run.time, y[:, j] * factor, color=f"C{j}", label=label)
            else:
                name = f" {names[j]}" if len(names) > 1 else ""
                ax.plot(run.time, y[:, j] * factor, color=f"C{i}",
                        linestyle=_LINESTYLES[j % len(_LINESTYLES)], label=f"{run.label}{name}")
    ax.set_ylabel(f"{ylabel} ({unit_p})")
    if legend and (not single or len(names) > 1):
        ax.legend(loc="best", ncols=min(3, max(1, len(names))) if single else 1)


def _band(ax, runs: Sequence[Run], get: Callable[[Run], np.ndarray], ylabel: str,
          unit: str, what: str = "machines") -> None:
    """Mean over machines (line) and min-max band, per run."""
    data = [np.asarray(get(run), dtype=float).reshape(len(run.time), -1) for run in runs]
    factor, unit_p = _prefix(np.concatenate([d.ravel() for d in data]), unit)
    for i, (run, y) in enumerate(zip(runs, data)):
        y = y * factor
        # several runs: short labels (the legend must not crowd the panel); the count goes in the title
        band = f"{run.label} min-max" if len(runs) > 1 else f"min-max of {y.shape[1]} {what}"
        ax.fill_between(run.time, np.nanmin(y, axis=1), np.nanmax(y, axis=1), color=f"C{i}",
                        alpha=0.25, linewidth=0, label=band)
        ax.plot(run.time, np.nanmean(y, axis=1), color=f"C{i}",
                label=f"{run.label} mean" if len(runs) > 1 else "mean")
    if len(runs) > 1:
        counts = sorted({d.shape[1] for d in data})
        ax.set_title(f"mean and min-max over the {'/'.join(map(str, counts))} {what}", fontsize=8)
    ax.set_ylabel(f"{ylabel} ({unit_p})")
    ax.legend(loc="best")


def _var(name: str, *index):
    def get(run: Run) -> np.ndarray:
        values = np.asarray(run.ds[name].values, dtype=float)
        return values[(slice(None),) + index] if index else values
    return get


# -- hull (thesis 6.1-6.4)

def _hull_variable(k: int) -> tuple[str, int, str]:
    """results.nc variable, its component and unit of hull DOF ``k`` (`HULL_DOFS`)."""
    return ("hull_translation", k, "m") if k < 3 else ("hull_rotation", k - 3, "rad")


def _hull_draw(k: int):
    name, j, unit = _hull_variable(k)

    def draw(fig, runs):
        ax = _axes(fig, 1)[0]
        _components(ax, runs, _var(name, j), [HULL_DOFS[k]], f"hull {HULL_DOFS[k]}", unit)
    return draw


# -- leg (6.5-6.8, 5.6)

def _leg_node_heave(fig, runs):
    ax = _axes(fig, 1)[0]
    for i, run in enumerate(runs):
        w = np.asarray(run.ds["node_displacement"].values[:, :, 2], dtype=float)
        z0 = np.asarray(run.ds["node_reference_position"].values[:, 2], dtype=float)
        segs = np.stack([np.broadcast_to(run.time[:, None], w.shape), w], axis=-1).transpose(1, 0, 2)
        if len(runs) == 1:
            norm = colors.Normalize(z0.min(), z0.max())
            lc = LineCollection(segs, array=z0, cmap="viridis", norm=norm, linewidths=0.7)
            ax.add_collection(lc)
            fig.colorbar(lc, ax=ax, label="node height at rest $z_0$ (m)")
        else:
            ax.add_collection(LineCollection(segs, colors=f"C{i}", linewidths=0.6, alpha=0.6,
                                             label=f"{run.label} ({w.shape[1]} nodes)"))
    ax.autoscale_view()
    ax.set_ylabel("leg node heave $w$ (m)")
    if len(runs) > 1:
        ax.legend(loc="best")


def _leg_extension(fig, runs):
    ax1, ax2 = _axes(fig, 2)
    _components(ax1, runs, _var("leg_extension"), ["extension"], "leg extension (lowering +)", "m")
    for i, run in enumerate(runs):
        t, ext = run.time, np.asarray(run.ds["leg_extension"].values, dtype=float)
        speed = np.gradient(ext, t) if t.size > 1 else np.zeros_like(ext)
        prefix = f"{run.label}: " if len(runs) > 1 else ""
        ax2.plot(t, speed, color=f"C{i}", label=f"{prefix}d(extension)/dt")
        if run.has("leg_speed_setpoint"):
            ax2.plot(t, run.ds["leg_speed_setpoint"].values, color="k" if len(runs) == 1 else f"C{i}",
                     linestyle="--", label=f"{prefix}setpoint")
    ax2.set_ylabel("leg speed (m/s)")
    ax2.legend(loc="best")


def leg_geometry(run: Run):
    """Reference node positions (n, 3) m, element end nodes (m, 2) and element types (m,)
    of a run's leg (None where the run lacks them)."""
    ref = np.asarray(run.ds["node_reference_position"].values, dtype=float)
    ends = np.asarray(run.ds["element_nodes"].values, dtype=int) if run.has("element_nodes") else None
    kind = np.asarray(run.ds["element_type"].values, dtype=int) if run.has("element_type") else None
    return ref, ends, kind


def _leg_trace_3d(fig, runs):
    run = runs[0]
    ref, ends, kind = leg_geometry(run)
    disp = np.asarray(run.ds["node_displacement"].values, dtype=float)
    chords = chord_node_indices(ref)
    if len({len(c) for c in chords}) == 1 and len(chords[0]) >= 2:
        line = leg_centreline(ref, disp, chords)
        what = "leg axis (mean of chords A, B, C)"
    else:  # chords without common levels: trace chord A
        line = (ref[None] + disp)[:, chords[0], :]
        what = "chord A"
    spud = spudcan_node_index(ref, ends, kind)
    bottom = (ref[spud] + disp[:, spud, :])[:, None, :]
    line = np.concatenate([bottom, line], axis=1)
    n_t = len(run.time)
    pick = np.unique(np.linspace(0, n_t - 1, min(n_t, 40)).round().astype(int))
    ax = fig.add_subplot(projection="3d")
    norm = colors.Normalize(run.time[0], run.time[-1] if n_t > 1 else run.time[0] + 1.0)
    cmap = colors.LinearSegmentedColormap.from_list("greens", cm.Greens(np.linspace(0.3, 1.0, 256)))
    lc = Line3DCollection(line[pick], array=run.time[pick], cmap=cmap, norm=norm, linewidths=0.9)
    ax.add_collection3d(lc)
    pts = line[pick].reshape(-1, 3)
    ax.set_xlim(pts[:, 0].min() - 1e-3, pts[:, 0].max() + 1e-3)
    ax.set_ylim(pts[:, 1].min() - 1e-3, pts[:, 1].max() + 1e-3)
    ax.set_zlim(pts[:, 2].min(), pts[:, 2].max())
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_title(f"{what} and spudcan node, {len(pick)} instants", fontsize=8)
    ax.view_init(elev=18, azim=-60)
    fig.colorbar(lc, ax=ax, label="time (s)", shrink=0.6, pad=0.12)


def _chord_axial_force(fig, runs):
    axes = _axes(fig, 3)
    for c, ax in enumerate(axes):
        _components(ax, runs, _var("chord_axial_force", c), [CHORD_NAMES[c]],
                    f"chord {CHORD_NAMES[c]} force", "N")


def _mode_shapes(fig, runs):
    run = runs[0]
    ref, ends, kind = leg_geometry(run)
    shapes = np.asarray(run.ds["mode_shape"].values, dtype=float)
    freq = np.asarray(run.ds["modal_frequency"].values, dtype=float)
    n = min(6, shapes.shape[0])
    height = float(np.ptp(ref[:, 2])) or 1.0
    if ends is None:
        chords = chord_node_indices(ref)
        ends = np.concatenate([np.stack([c[:-1], c[1:]], 1) for c in chords if len(c) > 1])
    for k in range(n):
        ax = fig.add_subplot(2, 3, k + 1, projection="3d")
        amp = 0.12 * height / max(float(np.abs(shapes[k]).max()), 1e-30)
        ax.add_collection3d(Line3DCollection(ref[ends], colors="0.75", linewidths=0.5))
        ax.add_collection3d(Line3DCollection((ref + amp * shapes[k])[ends], colors="C0", linewidths=0.7))
        pts = np.concatenate([ref, ref + amp * shapes[k]])
        mid = 0.5 * (pts.max(axis=0) + pts.min(axis=0))
        half = 0.5 * float(np.ptp(pts, axis=0).max())
        ax.set_xlim(mid[0] - half / 3, mid[0] + half / 3)
        ax.set_ylim(mid[1] - half / 3, mid[1] + half / 3)
        ax.set_zlim(mid[2] - half, mid[2] + half)
        ax.set_box_aspect((1, 1, 3))
        ax.set_title(f"mode {k + 1}: {freq[k]:.3g} Hz", fontsize=8, pad=0)
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_zticks([])
        ax.view_init(elev=15, azim=-60)
    fig.text(0.5, 0.01, "grey: leg at rest; blue: mode shape (exaggerated); z up, x right",
             ha="center", fontsize=7.5)


# -- seabed (6.9-6.12)

def _spudcan_displacement(fig, runs):
    with_pen = all(run.has("penetration") for run in runs)
    axes = _axes(fig, 4 if with_pen else 3)
    for k, name in enumerate(("surge", "sway", "heave")):
        _components(axes[k], runs, _var("spudcan_displacement", k), [name], f"spudcan {name}", "m")
    if with_pen:
        _components(axes[3], runs, _var("penetration"), ["penetration"], "penetration", "m")


def _seabed_force(fig, runs):
    axes = _axes(fig, 3)
    for k, name in enumerate(("surge $F_x$", "sway $F_y$", "heave $F_z$")):
        _components(axes[k], runs, _var("seabed_force", k), [name], f"seabed {name}", "N")


def _seabed_moment(fig, runs):
    axes = _axes(fig, 2)
    for k, name in enumerate(("roll $M_x$", "pitch $M_y$")):
        _components(axes[k], runs, _var("seabed_moment", k), [name], f"seabed {name}", "N m")


# -- the vessel's legs (a run with several legs)

def _leg_names(run: Run) -> list[str]:
    pos = run.ds["leg_position"].values if "leg_position" in run.ds else None
    n = run.ds.sizes.get("leg", 1)
    if pos is None:
        return [f"leg {k}" for k in range(n)]
    return [f"leg {k} ({pos[k, 0]:+g}, {pos[k, 1]:+g}) m" for k in range(n)]


def _vessel_legs(fig, runs):
    axes = _axes(fig, 4)
    names = _leg_names(runs[0])
    _components(axes[0], runs, _var("leg_load"), names, "load on the pinions", "N")
    _components(axes[1], runs, _var("leg_seabed_force"), names, "seabed $F_z$", "N", legend=False)
    _components(axes[2], runs, _var("leg_penetration"), names, "penetration", "m", legend=False)
    _components(axes[3], runs, _var("hull_height_at_leg"), names, "hull heave at leg", "m", legend=False)


def _several_legs(run: Run) -> str | None:
    return None if run.ds.sizes.get("leg", 1) > 1 else "one leg (the leg's own figures describe it)"


# -- leg bending moment (6.13-6.14)

def _beta_text(runs: Sequence[Run]) -> str:
    parts = []
    for run in runs:
        beta = metrics.beta_observed(run.ds["leg_moment_jacking"].values, run.ds["leg_moment_guides"].values)
        text = f"β = {beta:.2f}"
        if run.summary.get("beta_observed") is not None:
            text += f" (summary {float(run.summary['beta_observed']):.2f})"
        parts.append(text if len(runs) == 1 else f"{run.run_id}: {text}")
    return "; ".join(parts)


def _leg_moment(fig, runs):
    axes = _axes(fig, 2)
    for k, name in enumerate(("roll $m_x$", "pitch $m_y$")):
        def get(run, k=k):
            j = np.asarray(run.ds["leg_moment_jacking"].values[:, k], dtype=float)
            g = np.asarray(run.ds["leg_moment_guides"].values[:, k], dtype=float)
            return np.stack([j + g, j, g], axis=1)
        _components(axes[k], runs, get, ["total", "jacking", "guides"], f"leg {name}", "N m")
    axes[0].set_title("observed jacking share " + _beta_text(runs), fontsize=8)


def _guide_force(fig, runs):
    axes = _axes(fig, 4)
    for g, gname in enumerate(("lower", "upper")):
        for d, dname in enumerate(("x", "y")):
            _components(axes[2 * g + d], runs, _var("guide_force", g, slice(None), d),
                        list(CHORD_NAMES), f"{gname} guide $F_{dname}$", "N")


# -- jacking dynamics (6.2)

def _pinion_force(fig, runs):
    run = runs[0]
    force = np.asarray(run.ds["pinion_force"].values, dtype=float)
    contact = (np.asarray(run.ds["pinion_in_contact"].values, dtype=float)
               if run.has("pinion_in_contact") else np.ones_like(force))
    n_levels = force.shape[2]
    factor, unit = _prefix(force, "N")
    axes = fig.subplots(n_levels, 3, sharex=True, sharey=True, squeeze=False)
    t = run.time
    for lev in range(n_levels):
        row = n_levels - 1 - lev  # highest level on top, as in the jack house
        for c in range(3):
            ax = axes[row, c]
            lost = (contact[:, c, lev, :] < 0.5).any(axis=1)
            if lost.any():
                ax.fill_between(t, 0, 1, where=lost, transform=ax.get_xaxis_transform(),
                                color="C3", alpha=0.18, linewidth=0, step="mid", label="in backlash")
            for side in range(2):
                ax.plot(t, force[:, c, lev, side] * factor, color=f"C{side}", label=f"side {side}")
                drops = np.flatnonzero(np.diff(contact[:, c, lev, side]) < -0.5) + 1
                if drops.size:
                    ax.plot(t[drops], np.zeros(drops.size), "v", color="C3", markersize=3,
                            label="contact lost" if side == 0 else None)
            if row == 0:
                ax.set_title(f"chord {CHORD_NAMES[c]}")
            if c == 0:
                ax.set_ylabel(f"level {lev + 1}\n$F_p$ ({unit})")
            if row == n_levels - 1:
                ax.set_xlabel("time (s)")
    handles = {}
    for ax in axes.ravel():
        for h, lab in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(lab, h)
    fig.legend(list(handles.values()), list(handles.keys()), loc="outside lower center",
               ncols=len(handles))


def _rack_phase(run: Run) -> np.ndarray:
    """`salacia.post.metrics.rack_phase_difference` of the run's ``rack_displacement``, (n_t,) m."""
    return metrics.rack_phase_difference(run.ds["rack_displacement"].values)


def _rack_phase_difference(fig, runs):
    ax = _axes(fig, 1)[0]
    _components(ax, runs, _rack_phase, ["spread"], "rack phase difference", "m")
    ax.set_title("max − min over chords of the rack displacement relative to the hull at the lowest "
                 "pinion level", fontsize=8)


def _load_sharing_spread(run: Run) -> np.ndarray:
    """`salacia.post.metrics.load_sharing_spread` (n_t, 3), floor from the hanging pinion force."""
    floor = metrics.load_sharing_floor(abs(run.hanging_pinion_force or 0.0))
    return metrics.load_sharing_spread(run.ds["pinion_force"].values, floor)


def _load_sharing(fig, runs):
    ax = _axes(fig, 1)[0]
    _components(ax, runs, _load_sharing_spread, list(CHORD_NAMES), "load-sharing spread (max − min)/mean", "-")
    ax.set_title(f"pinion forces within each chord; blank while |chord mean| ≤ "
                 f"{metrics.LOAD_SHARING_MIN_SHARE:g} × the hanging load per pinion", fontsize=8)


def _band_figure(var: str, ylabel: str, unit: str, what: str = "machines",
                 transform: Callable[[np.ndarray], np.ndarray] | None = None):
    def draw(fig, runs):
        ax = _axes(fig, 1)[0]

        def get(run):
            values = np.asarray(run.ds[var].values, dtype=float)
            values = transform(values) if transform else values
            return values.reshape(len(run.time), -1)
        _band(ax, runs, get, ylabel, unit, what)
    return draw


def _stator_current(fig, runs):
    ax1, ax2 = _axes(fig, 2)
    _band(ax1, runs, lambda run: np.hypot(*np.moveaxis(run.ds["stator_current_ab"].values, -1, 0)),
          "amplitude $|i_s|$", "A")
    ax1.legend(loc="center left", bbox_to_anchor=(1.0, 0.5))  # outside, like the phase legend below
    for i, run in enumerate(runs):
        abc = clarke_to_abc(run.ds["stator_current_ab"].values[:, 0, :])
        for p, phase in enumerate("abc"):
            color = f"C{p}" if len(runs) == 1 else f"C{i}"
            style = "-" if len(runs) == 1 else _LINESTYLES[p]
            prefix = f"{run.label} " if len(runs) > 1 else ""
            ax2.plot(run.time, abc[:, p], color=color, linestyle=style, label=f"{prefix}$i_{phase}$")
    ax2.set_ylabel("machine 1 $i_{abc}$ (A)")
    ax2.legend(loc="center left", bbox_to_anchor=(1.0, 0.5))
    f_e = runs[0].value("machine", "ratedFrequency", 50.0)
    dt = float(np.median(np.diff(runs[0].time))) if len(runs[0].time) > 1 else 0.0
    if dt > 1.0 / (10.0 * f_e):
        ax2.set_title(f"output every {dt:.3g} s: {f_e:g} Hz phase currents undersampled "
                      "(use fullRateWindows)", fontsize=7.5)


def _dtc_only(run: Run) -> str | None:
    law = run.text("control", "law", "dtc")
    return None if law == "dtc" else f"control law is {law!r}, switching rate is a DTC quantity"


def _flux_magnitude(values: np.ndarray) -> np.ndarray:
    return np.hypot(values[..., 0], values[..., 1])


def _dc_link(fig, runs):
    """The shared DC bus's voltage (output samples) with the chopper's thresholds."""
    ax = _axes(fig, 1)[0]
    _components(ax, runs, _var("dc_link_voltage"), ["bus"], "DC bus voltage", "V")
    run = runs[0]
    for key, label, style in (("chopperOnVoltage", "chopper on", "--"), ("chopperOffVoltage", "chopper off", ":"),
                              ("dcVoltage", "no-load $V_0$", "-.")):
        value = float(run.text("inverter", key, "nan"))
        if np.isfinite(value):
            ax.axhline(value, color="0.4", linestyle=style, linewidth=0.8, label=label)
    ax.legend(loc="best")


def _chopper_only(run: Run) -> str | None:
    link = run.text("inverter", "dcLink", "ideal")
    if link != "chopper" or not run.has("dc_link_voltage"):
        return f"DC link is {link!r}: its voltage is constant"
    return None


def _irregular_only(run: Run) -> str | None:
    model = run.text("sea", "model", "regular")
    return None if model != "regular" else "regular wave: one spectral line"


def _record_after_ramp(run: Run, values: np.ndarray, t_end: float | None = None):
    """The samples after the excitation ramp (and before ``t_end``) and their spacing [s];
    the whole record when fewer than 16 samples are left."""
    t = np.asarray(run.time, dtype=float)
    ramp = float(run.text("simulation", "excitationRampTime", "0") or 0.0)
    keep = (t >= ramp) & (t <= (t_end if t_end is not None else np.inf))
    if keep.sum() < 16:
        keep = np.ones(t.size, dtype=bool)
    return np.asarray(values)[keep], float(np.median(np.diff(t))) if t.size > 1 else 1.0


def _target_spectrum(run: Run, omega: np.ndarray):
    """The configured S(w) [m^2 s/rad] of an irregular run (None if it cannot be rebuilt)."""
    cfg = run.config
    try:
        model = cfg.get("sea", "model").strip()
        if model == "jonswap":
            hs, tp = cfg.getfloat("sea", "significantWaveHeight"), cfg.getfloat("sea", "peakPeriod")
            gamma = cfg.getfloat("sea", "peakEnhancement")
            return sea.jonswap(omega, hs, tp, None if gamma == 0.0 else gamma), f"JONSWAP Hs {hs:g} m, Tp {tp:g} s"
        w, s = sea.read_spectrum_file(sea.resolve_spectrum_path(cfg.get("sea", "spectrumFile").strip()))
        return np.interp(omega, w, s, left=0.0, right=0.0), "spectrum file"
    except (configparser.Error, ValueError, OSError):
        return None, None


def _sea_spectrum(fig, runs):
    """Realised spectrum of the hull centre's wave record against the target."""
    ax = _axes(fig, 1)[0]
    w_max = 0.0
    for i, run in enumerate(runs):
        eta, dt = _record_after_ramp(run, run.ds["wave_elevation"].values)
        w, s_w = sea.realised_spectrum(eta, dt, nperseg=min(eta.size, 2048))
        hs = 4.0 * float(np.std(eta))
        ax.plot(w, s_w, color=f"C{i}", label=f"{run.label + ' ' if len(runs) > 1 else ''}realised, 4σ = {hs:.2f} m")
        grid = np.linspace(0.01, 3.5, 700)
        target, what = _target_spectrum(run, grid)
        if target is not None:
            ax.plot(grid, target, color=f"C{i}", linestyle="--", label=f"target ({what})")
            w_max = max(w_max, float(grid[np.flatnonzero(target > 1e-3 * target.max())[-1]]))
    ax.set_xlim(0.0, max(w_max, 2.0))
    ax.set_xlabel("ω (rad/s)")
    ax.set_ylabel("S(ω) (m² s/rad)")
    ax.legend(loc="best")


def _hull_spectra(fig, runs):
    """Hull heave, roll and pitch response spectra while the hull floats free (from the
    ramp to the first spudcan impact), or over the run after the ramp."""
    from scipy.signal import welch

    axes = _axes(fig, 3)
    for k, (dof, unit) in enumerate((("Heave", "m"), ("Roll", "rad"), ("Pitch", "rad"))):
        ax = axes[k]
        for i, run in enumerate(runs):
            j = HULL_DOFS.index(dof.lower())
            first = run.summary.get("first_impact_time_s")
            q = results.hull_displacement(run.ds)[:, j]
            x, dt = _record_after_ramp(run, q, first)
            if x.size < 64:
                x, dt = _record_after_ramp(run, q)
            f_hz, p_hz = welch(x, fs=1.0 / dt, window="hann", nperseg=min(x.size, 2048), detrend="linear")
            span = "before the first impact" if first and x.size >= 64 else "whole run"
            w, s_w = 2 * np.pi * f_hz, p_hz / (2 * np.pi)
            ax.semilogy(w, s_w, color=f"C{i}", label=f"{run.label + ' ' if len(runs) > 1 else ''}{span}")
            shown = s_w[(w > 0.0) & (w <= 2.5)]
            if shown.size and shown.max() > 0.0:  # six decades below the peak: the wave band
                ax.set_ylim(shown.max() * 1e-6, shown.max() * 3.0)
        ax.set_xlim(0.0, 2.5)
        ax.set_ylabel(f"S_{dof.lower()} ({unit}² s/rad)")
        ax.legend(loc="best")
    axes[-1].set_xlabel("ω (rad/s)")


def _cummins_only(run: Run) -> str | None:
    return None if run.has("radiation_kernel_bem") else "hull hydrodynamics is not cummins"


def _radiation_fit(fig, runs):
    """Retardation functions and damping: BEM (solid) and the state-space fit (dashed)."""
    run = runs[0]
    ax_k, ax_b = fig.subplots(2, 1, squeeze=True)  # time and frequency: no shared axis
    ds = run.ds
    names = [str(n) for n in ds["radiation_pair"].values]
    r2 = ds["radiation_fit_r2"].values
    for p, name in enumerate(names):
        c = f"C{p % 10}"
        ax_k.plot(ds["radiation_time"].values, ds["radiation_kernel_bem"].values[p], color=c, label=name)
        ax_k.plot(ds["radiation_time"].values, ds["radiation_kernel_fit"].values[p], color=c, linestyle="--")
        ax_b.plot(ds["radiation_frequency"].values, ds["radiation_damping_bem"].values[p], color=c,
                  label=f"{name}: R² {r2[p, 0]:.4f}, {r2[p, 1]:.4f}")
        ax_b.plot(ds["radiation_frequency"].values, ds["radiation_damping_fit"].values[p], color=c, linestyle="--")
    ax_k.set_xlabel("t (s)")
    ax_k.set_ylabel("K(t) / max|K| (-)")
    ax_k.legend(loc="best", ncols=2, fontsize=7)
    ax_b.set_xlabel("ω (rad/s)")
    ax_b.set_ylabel("B(ω) / max|B| (-)")
    ax_b.legend(loc="best", fontsize=7, title="solid BEM, dashed fit; R² of K(t), B(ω)", title_fontsize=7)


FIGURES: tuple[FigureSpec, ...] = (
    *(FigureSpec(f"hull_{dof}", f"Hull {dof}", (_hull_variable(k)[0],), _hull_draw(k))
      for k, dof in enumerate(HULL_DOFS)),
    FigureSpec("leg_node_heave", "Heave of the leg nodes", ("node_displacement", "node_reference_position"),
               _leg_node_heave),
    FigureSpec("leg_extension", "Leg extension from rotor rotation", ("leg_extension",), _leg_extension, 2),
    FigureSpec("leg_trace_3d", "Three-dimensional time trace of the leg",
               ("node_displacement", "node_reference_position"), _leg_trace_3d, per_run=True, height=5.6),
    FigureSpec("chord_axial_force", "Axial loads of the chords (tension +)", ("chord_axial_force",),
               _chord_axial_force, 3),
    FigureSpec("spudcan_displacement", "Spudcan displacement and penetration", ("spudcan_displacement",),
               _spudcan_displacement, lambda runs: 4 if all(r.has("penetration") for r in runs) else 3),
    FigureSpec("seabed_force", "Seabed reaction force on the spudcan", ("seabed_force",), _seabed_force, 3),
    FigureSpec("seabed_moment", "Seabed reaction moment on the spudcan", ("seabed_moment",), _seabed_moment, 2),
    FigureSpec("leg_moment", "Leg bending moment: jacking and guide shares",
               ("leg_moment_jacking", "leg_moment_guides"), _leg_moment, 2),
    FigureSpec("guide_force", "Guide forces on the chords", ("guide_force",), _guide_force, 4),
    FigureSpec("pinion_force", "Pinion forces on the racks (+z up)", ("pinion_force",), _pinion_force,
               per_run=True, height=5.2),
    FigureSpec("rack_phase_difference", "Rack phase difference", ("rack_displacement",),
               _rack_phase_difference),
    FigureSpec("load_sharing_spread", "Load-sharing spread within each chord", ("pinion_force",),
               _load_sharing),
    FigureSpec("pinion_speed", "Pinion speed", ("pinion_speed",),
               _band_figure("pinion_speed", "pinion speed", "rad/s", "pinions")),
    FigureSpec("machine_torque", "Machine electromagnetic torque (lowering +)", ("machine_torque",),
               _band_figure("machine_torque", "machine torque", "N m")),
    FigureSpec("rotor_speed", "Rotor speed (mechanical)", ("rotor_speed",),
               _band_figure("rotor_speed", "rotor speed", "rad/s")),
    FigureSpec("slip", "Machine slip", ("slip",), _band_figure("slip", "slip", "-")),
    FigureSpec("stator_current", "Stator currents", ("stator_current_ab",), _stator_current, 2),
    FigureSpec("stator_flux", "Stator flux magnitude", ("stator_flux_ab",),
               _band_figure("stator_flux_ab", "stator flux $|\\lambda_s|$", "Wb",
                            transform=_flux_magnitude)),
    FigureSpec("switching_rate", "Inverter switching rate (DTC)", ("switching_rate",),
               _band_figure("switching_rate", "switching rate", "1/s"), available=_dtc_only),
    FigureSpec("dc_link", "Shared DC bus of the inverters (diode front end, brake chopper)", ("dc_link_voltage",),
               _dc_link, available=_chopper_only),
    FigureSpec("vessel_legs", "Every leg: pinion load, seabed reaction, penetration, hull heave",
               ("leg_load", "leg_seabed_force", "leg_penetration", "hull_height_at_leg"), _vessel_legs, 4,
               available=_several_legs),
    FigureSpec("sea_spectrum", "Wave spectrum at the hull centre: realised and target", ("wave_elevation",),
               _sea_spectrum, available=_irregular_only),
    FigureSpec("hull_response_spectra", "Hull response spectra", ("hull_translation", "hull_rotation"),
               _hull_spectra, 3,
               available=_irregular_only),
    FigureSpec("radiation_fit", "Hull radiation memory: BEM and state-space fit (Cummins)",
               ("radiation_kernel_bem",), _radiation_fit, 2, per_run=True, height=6.0, available=_cummins_only),
    FigureSpec("mode_shapes", "First six mode shapes of the leg", ("mode_shape", "modal_frequency",
                                                                   "node_reference_position"),
               _mode_shapes, per_run=True, height=6.0),
)


def _merge_legends(fig: Figure) -> None:
    """Panels whose legends are identical share one legend below the figure."""
    axes = [ax for ax in fig.axes if ax.get_legend() is not None]
    if len(axes) < 2:
        return
    entries = [ax.get_legend_handles_labels() for ax in axes]
    if any(labels != entries[0][1] for _, labels in entries[1:]):
        return
    for ax in axes:
        ax.get_legend().remove()
    handles, labels = entries[0]
    fig.legend(handles, labels, loc="outside lower center", ncols=min(len(labels), 3))


def _title(spec: FigureSpec, runs: Sequence[Run]) -> str:
    title = spec.title + (f" — run {runs[0].run_id}" if spec.per_run or len(runs) == 1 else "")
    notes = [run.note if len(runs) == 1 else f"{run.run_id} {run.note}" for run in runs if run.note]
    if notes:
        title += "\n" + textwrap.fill("; ".join(notes), 95)
    return title


def build_figures(runs: Sequence[Run], names: Sequence[str] | None = None):
    """Draw every figure the runs' results allow.

    Returns ``(figures, skipped)``: ``figures`` a list of ``(file stem, Figure)``;
    ``skipped`` a list of ``(name, reason)``, each also logged.  With several runs the
    time series are overlaid (runs without the variables are left out of that figure,
    with a note) and per-run figures get the run id in their stem.
    """
    if not runs:
        raise ValueError("no runs given")
    wanted = set(names) if names is not None else None
    if wanted is not None:
        unknown = wanted - {spec.name for spec in FIGURES}
        if unknown:
            raise ValueError(f"unknown figure(s) {sorted(unknown)}; known: {[s.name for s in FIGURES]}")
    figures, skipped = [], []
    for spec in FIGURES:
        if wanted is not None and spec.name not in wanted:
            continue
        usable = []
        for run in runs:
            missing = [v for v in spec.requires if not run.has(v)]
            reason = (f"variable(s) {', '.join(missing)} absent from {run.run_id}" if missing
                      else spec.available(run) if spec.available else None)
            if len(run.time) < 1 and not spec.name == "mode_shapes":
                reason = f"no time written in {run.run_id}"
            if reason:
                skipped.append((spec.name if len(runs) == 1 else f"{spec.name} [{run.run_id}]", reason))
                log.info("figure %s skipped for run %s: %s", spec.name, run.run_id, reason)
            else:
                usable.append(run)
        if not usable:
            continue
        groups = [[run] for run in usable] if spec.per_run else [usable]
        for group in groups:
            stem = spec.name + (f"_{group[0].run_id}" if spec.per_run and len(runs) > 1 else "")
            with rc_context(STYLE):
                fig = Figure(figsize=spec.size(group), layout="constrained")
                FigureCanvasAgg(fig)
                spec.draw(fig, group)
                _merge_legends(fig)
                fig.suptitle(_title(spec, group))
            figures.append((stem, fig))
    return figures, skipped


@dataclass(frozen=True)
class FigureReport:
    """What `make_figures` wrote and skipped."""

    written: tuple[Path, ...]
    skipped: tuple[tuple[str, str], ...]
    titles: dict


def make_figures(runs: Sequence[Run], out_dir: str | Path, fmt: str = "png", dpi: int = 150,
                 names: Sequence[str] | None = None) -> FigureReport:
    """Draw the figures of ``runs`` and save them as ``out_dir/<stem>.<fmt>``.

    ``fmt``: ``png`` or ``pdf``; ``dpi`` for raster output.  Figures are saved at their
    full size (6.3 in wide, no tight cropping) so a PNG is 6.3·dpi pixels wide.
    """
    if fmt not in ("png", "pdf"):
        raise ValueError(f"format {fmt!r} not supported; allowed: png, pdf")
    if not (10 <= dpi <= 1200):
        raise ValueError(f"dpi {dpi} out of range; allowed 10-1200")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    figures, skipped = build_figures(runs, names)
    written, titles = [], {}
    for stem, fig in figures:
        path = out_dir / f"{stem}.{fmt}"
        with rc_context(STYLE):
            fig.savefig(path, format=fmt, dpi=dpi)
        titles[stem] = fig.get_suptitle()
        written.append(path)
    return FigureReport(tuple(written), tuple(skipped), titles)
